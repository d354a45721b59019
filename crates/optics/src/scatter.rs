//! The specular scattering model of both passes: what a mirror, a glossy metal, a thin pane or
//! glass does to a ray that meets it (Whitted 1980 for the perfect kinds; Fresnel's equations
//! for glass; the thin slab's summed internal bounces for panes; GGX for glossy metals).
//!
//! Pass two follows every branch of a [`Scatter`], weighted; pass one follows one, chosen by
//! [`Scatter::pick`] with probability equal to its weight, so both estimate the same light.
//! Rules both passes get from here, and nowhere else:
//! - the back face of a one-sided mirror or metal scatters nothing (SCENES.md: one-sided
//!   materials are black behind);
//! - glass's front face looks out of it: entering, the relative index is 1 / ior;
//! - a pane reflects R' and passes T' straight on, for either face;
//! - total internal reflection loses nothing and does not branch, so it does not spend a path's
//!   depth (light trapped in faceted glass bounces many times); callers cap all events apart;
//! - what a branch carries depends on which way the light is followed ([`Transport`], Veach
//!   1996): radiance gathered from a receiver or the camera is scaled by `(n_here / n_there)^2`
//!   where it is refracted, and power shot from an emitter is not, but is corrected for the
//!   shading normal (the adjoint of a shaded BSDF is not the BSDF), so shot and gathered light
//!   agree.

use glam::{Vec2, Vec3};
use radray_scene::{Face, Material, MaterialKind};

use crate::dielectric::{fresnel_dielectric, reflect, refract, thin_slab};
use crate::ggx::sample_ggx;

/// What leaves a specular surface, for a ray that met it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Scatter {
    /// Nothing: the back of a one-sided metal, or a surface that is not specular.
    Absorbed,
    /// Perfect reflection into `dir`, tinted by `colour`.
    Mirror { dir: Vec3, colour: Vec3 },
    /// A GGX lobe of roughness `alpha` about the facing `normal` for light leaving towards `wo`,
    /// tinted by `colour`; directions are drawn by [`Scatter::sample_lobe`].
    Glossy { normal: Vec3, wo: Vec3, alpha: f32, colour: Vec3 },
    /// Reflected into `reflected` with weight `reflectance`, transmitted into `transmitted` with
    /// weight `transmittance` (the two sum to 1): Fresnel at glass, R' and T' at a pane (which
    /// passes light straight on). `eta` is the index of refraction on the ray's side over the
    /// other side's (1 at a pane): radiance transmitted is scaled by its square
    /// ([`Scatter::radiance_transmitted`]).
    Split { reflected: Vec3, transmitted: Vec3, reflectance: f32, transmittance: f32, eta: f32 },
    /// Total internal reflection into `dir`: lossless, and it spends no depth.
    TotalInternal { dir: Vec3 },
}

/// How `material` scatters a ray of unit direction `dir` that met its `face`, whose unit
/// geometric normal `n` points back against the ray.
pub fn scatter(material: &Material, face: Face, dir: Vec3, n: Vec3) -> Scatter {
    match material.kind {
        MaterialKind::Mirror | MaterialKind::GlossyMetal { .. } if face == Face::Back && !material.double_sided => Scatter::Absorbed,
        MaterialKind::Mirror => Scatter::Mirror { dir: reflect(dir, n), colour: material.base_color },
        MaterialKind::GlossyMetal { roughness } => Scatter::Glossy { normal: n, wo: -dir, alpha: roughness * roughness, colour: material.base_color },
        MaterialKind::ThinWindow { ior } => {
            let (r, t) = thin_slab(dir.dot(n), ior);
            Scatter::Split { reflected: reflect(dir, n), transmitted: dir, reflectance: r, transmittance: t, eta: 1.0 }
        }
        MaterialKind::Glass { ior } => {
            // The front face looks out of the glass.
            let eta = if face == Face::Front { 1.0 / ior } else { ior };
            let f = fresnel_dielectric(-dir.dot(n), 1.0 / eta);
            match refract(dir, n, eta).filter(|_| f < 1.0) {
                Some(t) => Scatter::Split { reflected: reflect(dir, n), transmitted: t, reflectance: f, transmittance: 1.0 - f, eta },
                None => Scatter::TotalInternal { dir: reflect(dir, n) },
            }
        }
        MaterialKind::Diffuse | MaterialKind::Translucent { .. } => Scatter::Absorbed,
    }
}

/// [`scatter`] at a surface with a shading normal (the interpolated NORMAL of a smooth mesh):
/// the face is the geometric one's (`geometric`, the unit geometric normal pointing back
/// against the ray), and reflection, refraction and Fresnel follow `shading` (turned to the
/// same side).
///
/// The rule where the two disagree is the geometric-side test that pbrt-v3 applies to every
/// scattered direction (`BSDF::f` decides reflection against transmission by the geometric
/// normal, Pharr, Jakob & Humphreys 2016, sec. 9.1): a direction the shading normal sends to the
/// wrong side of the geometric surface (a reflection into it, a transmission back out of it), or
/// a ray that meets the shading normal from behind, is not followed; the event is that of the
/// geometric normal instead. So no path crosses a surface the wrong way, and energy is
/// conserved: each event still splits its weight into branches that sum to one.
pub fn scatter_shaded(material: &Material, face: Face, dir: Vec3, geometric: Vec3, shading: Vec3) -> Scatter {
    shaded_event(material, face, dir, geometric, shading).0
}

/// [`scatter_shaded`]'s event and the normal it followed (`geometric` where the rule fell back
/// to it).
fn shaded_event(material: &Material, face: Face, dir: Vec3, geometric: Vec3, shading: Vec3) -> (Scatter, Vec3) {
    if shading == geometric || dir.dot(shading) >= 0.0 {
        return (scatter(material, face, dir, geometric), geometric);
    }
    let event = scatter(material, face, dir, shading);
    let above = |d: Vec3| d.dot(geometric) > 0.0;
    let right_side = match event {
        Scatter::Absorbed | Scatter::Glossy { .. } => true,
        Scatter::Mirror { dir, .. } | Scatter::TotalInternal { dir } => above(dir),
        Scatter::Split { reflected, transmitted, .. } => above(reflected) && !above(transmitted),
    };
    if right_side {
        (event, shading)
    } else {
        (scatter(material, face, dir, geometric), geometric)
    }
}

/// Which way light is followed through a specular event (Veach 1996, ch. 5).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Transport {
    /// A ray from a receiver or the camera gathering radiance: a refraction scales it by
    /// `(n_ray_side / n_other_side)^2`, since radiance over n^2 is what is conserved.
    Radiance,
    /// A particle shot from an emitter carrying power: no n^2 (power is conserved across the
    /// interface), but the shading normal's adjoint correction `|wi.ns| |wo.ng| / (|wi.ng|
    /// |wo.ns|)` (wi back along the arriving particle, wo where it goes), without which light
    /// shot through a smooth-shaded sphere would differ from light gathered through it.
    Power,
}

/// One branch of the event at a surface with shading normal `shading` (see [`scatter_shaded`]),
/// drawn from `u` with probability equal to its weight: its direction, what it carries for
/// `transport` and whether it spends a bounce of the path's depth. Pass one's paths, gathered
/// from receivers and shot from emitters, both draw here.
pub fn sample_shaded(material: &Material, face: Face, dir: Vec3, geometric: Vec3, shading: Vec3, u: Vec2, transport: Transport) -> Option<(Vec3, Vec3, bool)> {
    let (event, normal) = shaded_event(material, face, dir, geometric, shading);
    let (out, weight, spends) = event.pick(u)?;
    Some(match transport {
        Transport::Radiance => (out, weight * event.radiance_transmitted(out), spends),
        Transport::Power => {
            let (wi, ng, ns) = (-dir, geometric, normal);
            let denominator = wi.dot(ng).abs() * out.dot(ns).abs();
            let correction = if ns == ng || denominator <= 0.0 { 1.0 } else { wi.dot(ns).abs() * out.dot(ng).abs() / denominator };
            (out, weight * correction, spends)
        }
    })
}

impl Scatter {
    /// One direction of a glossy lobe and its estimator weight G1 (colour aside), from `u`;
    /// `None` below the surface or for other kinds.
    pub fn sample_lobe(&self, u: Vec2) -> Option<(Vec3, f32)> {
        match *self {
            Scatter::Glossy { normal, wo, alpha, .. } => sample_ggx(normal, wo, alpha, u),
            _ => None,
        }
    }

    /// The factor radiance gathered along `out` takes on: `eta^2` where `out` is a split's
    /// refracted direction, else 1 (across a closed object in air the two refractions' factors
    /// cancel; they matter where a path ends inside glass, a lamp in a glass shade).
    pub fn radiance_transmitted(&self, out: Vec3) -> f32 {
        match *self {
            Scatter::Split { transmitted, eta, .. } if out == transmitted => eta * eta,
            _ => 1.0,
        }
    }

    /// One branch chosen with probability equal to its weight (pass one's Russian roulette):
    /// its direction, the colour it carries (the n^2 factors of [`Transport`] aside) and
    /// whether it spends a bounce of the path's depth.
    pub fn pick(&self, u: Vec2) -> Option<(Vec3, Vec3, bool)> {
        match *self {
            Scatter::Absorbed => None,
            Scatter::Mirror { dir, colour } => Some((dir, colour, true)),
            Scatter::Glossy { colour, .. } => self.sample_lobe(u).map(|(d, g)| (d, colour * g, true)),
            Scatter::Split { reflected, transmitted, reflectance, .. } => Some((if u.x < reflectance { reflected } else { transmitted }, Vec3::ONE, true)),
            Scatter::TotalInternal { dir } => Some((dir, Vec3::ONE, false)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn material(kind: MaterialKind, double_sided: bool) -> Material {
        Material { kind, double_sided, base_color: Vec3::splat(0.9), ..Material::default_diffuse() }
    }

    #[test]
    fn one_sided_metals_are_black_behind() {
        let d = Vec3::new(0.0, -1.0, 0.0);
        for kind in [MaterialKind::Mirror, MaterialKind::GlossyMetal { roughness: 0.3 }] {
            assert_eq!(scatter(&material(kind, false), Face::Back, d, Vec3::Y), Scatter::Absorbed);
            assert_ne!(scatter(&material(kind, true), Face::Back, d, Vec3::Y), Scatter::Absorbed);
        }
    }

    #[test]
    fn glass_splits_by_fresnel_and_reflects_totally_beyond_the_critical_angle() {
        let glass = material(MaterialKind::Glass { ior: 1.5 }, false);
        let down = Vec3::new(0.0, -1.0, 0.0);
        match scatter(&glass, Face::Front, down, Vec3::Y) {
            Scatter::Split { reflectance, transmitted, .. } => {
                assert!((reflectance - 0.04).abs() < 1e-6);
                assert!((transmitted - down).length() < 1e-6);
            }
            other => panic!("{other:?}"),
        }
        // From inside (the back face) at 45 degrees: beyond asin(1/1.5) = 41.8 degrees.
        let d = Vec3::new(45f32.to_radians().sin(), -45f32.to_radians().cos(), 0.0);
        let tir = scatter(&glass, Face::Back, d, Vec3::Y);
        assert!(matches!(tir, Scatter::TotalInternal { .. }));
        assert_eq!(tir.pick(Vec2::new(0.5, 0.5)).map(|p| p.2), Some(false), "total internal reflection spends no depth");
    }

    #[test]
    fn shading_normals_steer_directions_but_never_through_the_geometric_surface() {
        let mirror = material(MaterialKind::Mirror, false);
        let glass = material(MaterialKind::Glass { ior: 1.5 }, false);
        let tilted = Vec3::new(0.3, 1.0, 0.0).normalize();
        // Straight down onto a tilted shading normal: reflected about it, still above.
        let down = Vec3::new(0.0, -1.0, 0.0);
        let Scatter::Mirror { dir, .. } = scatter_shaded(&mirror, Face::Front, down, Vec3::Y, tilted) else { panic!() };
        assert!((dir - reflect(down, tilted)).length() < 1e-6 && dir.y > 0.0);
        // Low, towards the tilt: about the shading normal the reflection would go below the
        // geometric surface, so the geometric normal's event is taken.
        let grazing = Vec3::new(0.9, -0.436, 0.0).normalize();
        assert!(reflect(grazing, tilted).y < 0.0);
        assert_eq!(scatter_shaded(&mirror, Face::Front, grazing, Vec3::Y, tilted), scatter(&mirror, Face::Front, grazing, Vec3::Y));
        // Glass: refracted about the shading normal, reflected and transmitted weights summing
        // to one, the transmitted ray going in.
        let Scatter::Split { transmitted, reflectance, transmittance, reflected, .. } = scatter_shaded(&glass, Face::Front, down, Vec3::Y, tilted) else { panic!() };
        assert!((reflectance + transmittance - 1.0).abs() < 1e-6);
        assert!(transmitted.y < 0.0 && reflected.y > 0.0);
        assert!((transmitted - refract(down, tilted, 1.0 / 1.5).unwrap()).length() < 1e-6);
        // The geometric normal as shading normal is plain `scatter`.
        assert_eq!(scatter_shaded(&glass, Face::Front, down, Vec3::Y, Vec3::Y), scatter(&glass, Face::Front, down, Vec3::Y));
    }

    #[test]
    fn a_pane_reflects_r_prime_and_passes_the_rest_straight_on() {
        let pane = material(MaterialKind::ThinWindow { ior: 1.5 }, false);
        let d = Vec3::new(0.6, -0.8, 0.0);
        let Scatter::Split { reflected, transmitted, reflectance, transmittance, .. } = scatter(&pane, Face::Back, d, Vec3::Y) else { panic!() };
        assert_eq!(transmitted, d);
        assert!((reflected - Vec3::new(0.6, 0.8, 0.0)).length() < 1e-6);
        assert!((reflectance - thin_slab(0.8, 1.5).0).abs() < 1e-7);
        assert!((reflectance + transmittance - 1.0).abs() < 1e-6);
        // Roulette: reflected below the reflectance, transmitted above it.
        let s = scatter(&pane, Face::Back, d, Vec3::Y);
        assert_eq!(s.pick(Vec2::new(reflectance * 0.5, 0.0)).unwrap().0, reflected);
        assert_eq!(s.pick(Vec2::new(0.99, 0.0)).unwrap().0, transmitted);
    }
}
