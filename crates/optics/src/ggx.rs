//! The GGX (Trowbridge-Reitz) lobe of glossy metals, alpha = roughness^2 (SCENES.md), sampled
//! by its distribution of visible normals (Heitz 2018, "Sampling the GGX Distribution of
//! Visible Normals"); single scattering, so a rough lobe keeps a little less than its colour.

use glam::{Vec2, Vec3};

use crate::sampling::frame;

/// Smith's masking term of the GGX distribution for a direction at `cos` to the normal.
fn smith_g1(cos: f32, alpha: f32) -> f32 {
    let c2 = (cos * cos).max(1e-12);
    let tan2 = (1.0 - c2) / c2;
    2.0 / (1.0 + (1.0 + alpha * alpha * tan2).sqrt())
}

/// The GGX normal distribution D(m) for a microfacet normal at `cos_m` to the macro normal.
fn distribution(cos_m: f32, alpha: f32) -> f32 {
    let a2 = alpha * alpha;
    let d = cos_m * cos_m * (a2 - 1.0) + 1.0;
    a2 / (std::f32::consts::PI * d * d)
}

/// A reflected direction of the GGX lobe of roughness `alpha` about normal `n` for light
/// leaving towards `wo` (unit, away from the surface), by sampling visible normals; returns it
/// with its estimator weight G1(wi) (the Fresnel term, the metal's colour, is the caller's).
/// `None` where the sample points below the surface. Its density is [`ggx_pdf`].
pub fn sample_ggx(n: Vec3, wo: Vec3, alpha: f32, u: Vec2) -> Option<(Vec3, f32)> {
    let (t, b) = frame(n);
    let local = Vec3::new(wo.dot(t), wo.dot(b), wo.dot(n));
    if local.z <= 0.0 {
        return None;
    }
    let vh = Vec3::new(alpha * local.x, alpha * local.y, local.z).normalize();
    let lensq = vh.x * vh.x + vh.y * vh.y;
    let t1 = if lensq > 0.0 { Vec3::new(-vh.y, vh.x, 0.0) / lensq.sqrt() } else { Vec3::X };
    let t2 = vh.cross(t1);
    let r = u.x.sqrt();
    let phi = 2.0 * std::f32::consts::PI * u.y;
    let p1 = r * phi.cos();
    let s = 0.5 * (1.0 + vh.z);
    let p2 = (1.0 - s) * (1.0 - p1 * p1).max(0.0).sqrt() + s * r * phi.sin();
    let nh = t1 * p1 + t2 * p2 + vh * (1.0 - p1 * p1 - p2 * p2).max(0.0).sqrt();
    let m = Vec3::new(alpha * nh.x, alpha * nh.y, nh.z.max(1e-6)).normalize();
    let wi_local = 2.0 * local.dot(m) * m - local;
    if wi_local.z <= 0.0 {
        return None;
    }
    let wi = (t * wi_local.x + b * wi_local.y + n * wi_local.z).normalize();
    Some((wi, smith_g1(wi_local.z, alpha)))
}

/// The density per unit solid angle with which [`sample_ggx`] returns `wi` (unit) for `wo`:
/// the visible-normal density of the half vector over the reflection's Jacobian,
/// G1(wo) D(m) / (4 wo.n). Directions below the surface have none (those samples are `None`).
pub fn ggx_pdf(n: Vec3, wo: Vec3, wi: Vec3, alpha: f32) -> f32 {
    let (cos_o, cos_i) = (wo.dot(n), wi.dot(n));
    if cos_o <= 0.0 || cos_i <= 0.0 {
        return 0.0;
    }
    let m = (wo + wi).normalize();
    smith_g1(cos_o, alpha) * distribution(m.dot(n), alpha) / (4.0 * cos_o)
}

/// The GGX lobe's BRDF times the cosine at `wi`, the colour (Fresnel) aside:
/// D(m) G1(wo) G1(wi) / (4 wo.n); zero below the surface. Over [`ggx_pdf`] it is the sampling
/// weight G1(wi) that [`sample_ggx`] returns, so light sampled by direction and by lobe weigh
/// alike.
pub fn ggx_cos_weighted(n: Vec3, wo: Vec3, wi: Vec3, alpha: f32) -> f32 {
    let cos_i = wi.dot(n);
    if cos_i <= 0.0 {
        return 0.0;
    }
    ggx_pdf(n, wo, wi, alpha) * smith_g1(cos_i, alpha)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::Rng;

    #[test]
    fn ggx_lobe_narrows_to_the_mirror_direction_and_keeps_its_energy() {
        let n = Vec3::Y;
        let wo = Vec3::new(0.5, 0.8, 0.0).normalize();
        let mirror = Vec3::new(-wo.x, wo.y, -wo.z);
        let mut rng = Rng::new(4, 5, 6);
        // Mean of 1 - cos(angle to the mirror direction), and the mean estimator weight: the
        // lobe's directional albedo, which is 1 for a smooth metal and drops a little with
        // roughness (single scattering).
        let stats = |alpha: f32, rng: &mut Rng| -> (f32, f32) {
            let (mut spread, mut albedo) = (0.0, 0.0);
            for _ in 0..4000 {
                if let Some((wi, g)) = sample_ggx(n, wo, alpha, rng.next_2d()) {
                    spread += 1.0 - wi.dot(mirror);
                    albedo += g;
                }
            }
            (spread / 4000.0, albedo / 4000.0)
        };
        let (narrow, albedo_narrow) = stats(0.01, &mut rng);
        let (wide, albedo_wide) = stats(0.2, &mut rng);
        assert!(narrow < 5e-3, "alpha 0.01 spreads {narrow}");
        assert!(wide > 10.0 * narrow, "alpha 0.2 spreads {wide} vs {narrow}");
        assert!(albedo_narrow > 0.995 && albedo_narrow <= 1.0, "{albedo_narrow}");
        assert!(albedo_wide > 0.9 && albedo_wide < albedo_narrow, "{albedo_wide}");
    }
}
