//! Direct light from the punctual lights (`KHR_lights_punctual`) into pass one's elements: the
//! mean over an element's receiver points of what each light gives it (../shared/SCENES.md, by
//! [`radray_scene::Light::irradiance_at`]) times what one ray to the light lets through (panes
//! pass T'(theta)). The solve adds it to the element's irradiance as a constant, and counts it
//! in the direct share, since pass two's final gather takes it again per pixel, where a point
//! light's shadow is as sharp as the pixels (Chen, Rushmeier, Miller & Turner 1991): the
//! solution holds what the light does after its first diffuse bounce.
//!
//! Light from a punctual source by way of a flat mirror is direct light too, from the light's
//! mirror image ([`VirtualLight`], Wallace, Cohen & Greenberg's mirror-image environment for a
//! point): both passes evaluate it beside the real lights, so its shadows are as sharp as theirs.
//! Through glass and by curved or glossy mirrors a receiver's rays can never find a point, so
//! that light is shot from the lights ([`crate::extended::caustics`]).

use glam::{DVec3, Vec3};
use radray_accel::Accel;
use radray_scene::{Light, LightKind, MaterialKind, Scene};
use rayon::prelude::*;

use crate::mesh::Mesh;
use crate::quadrature::receiver_points;
use crate::visibility::{pass_off_surface, pass_skipping, Panes};

const SALT_PUNCTUAL: u64 = 0x9E4C_7A11;

/// The punctual lights' irradiance (W/m^2) of each of `elements`, in order.
pub fn irradiance(scene: &Scene, mesh: &Mesh, accel: &Accel, panes: &Panes, elements: &[u32], receiver_samples: u32) -> Vec<DVec3> {
    if scene.lights.is_empty() {
        return vec![DVec3::ZERO; elements.len()];
    }
    let far = 4.0 * mesh.diagonal.max(1e-9);
    let eps = mesh.diagonal * 1e-6;
    let images = virtual_lights(scene);
    elements
        .par_iter()
        .map(|&e| {
            let el = &mesh.elements[e as usize];
            let poly = &mesh.polygons[el.polygon as usize];
            if poly.specular {
                return DVec3::ZERO;
            }
            let own = poly.triangles;
            let n = poly.normal;
            let mut sum = DVec3::ZERO;
            for (x, w) in receiver_points(mesh, e, receiver_samples, SALT_PUNCTUAL) {
                let x = x + n * eps;
                for light in &scene.lights {
                    let Some((towards, r, h)) = light.irradiance_at(x.as_vec3(), n.as_vec3()) else { continue };
                    let y = x + towards.as_dvec3() * (r as f64).min(far);
                    let through = pass_off_surface(accel, panes, |t| own.contains(&t), x, y);
                    sum += h.as_dvec3() * (w * through);
                }
                for v in &images {
                    let Some((bounce, end, h)) = v.irradiance_at(x.as_vec3(), n.as_vec3(), far as f32) else { continue };
                    let first = pass_off_surface(accel, panes, |t| own.contains(&t) || t == v.mirror, x, bounce.as_dvec3());
                    if first > 0.0 {
                        sum += h.as_dvec3() * (w * first * pass_skipping(accel, panes, |t| t == v.mirror, bounce.as_dvec3(), end.as_dvec3()));
                    }
                }
            }
            if sum.is_finite() { sum } else { DVec3::ZERO }
        })
        .collect()
}

/// Lights are imaged in at most this many mirror triangles (faces); a scene with more flat
/// mirror faces (a mirror tiled into thousands of triangles) has none imaged, and says so in
/// its plan.
pub const MAX_MIRROR_FACES: usize = 4096;

/// A punctual light's image in one flat mirror face: it lights what sees it through that face,
/// by the mirror's colour.
#[derive(Clone, Debug)]
pub struct VirtualLight {
    /// The light mirrored in the face's plane.
    pub image: Light,
    /// The light itself, where the path's second leg goes.
    pub source: Light,
    /// The mirror's input triangle.
    pub mirror: u32,
    corners: [Vec3; 3],
    /// Unit normal of the reflecting face.
    normal: Vec3,
    /// The mirror's reflectance (base colour, no Fresnel: ../shared/SCENES.md).
    pub colour: Vec3,
}

/// Whether `scene`'s triangle `t` is a face of a flat mirror (no shading normal bent away from
/// it): what lights are imaged in.
pub fn is_flat_mirror(scene: &Scene, t: usize) -> bool {
    let tri = &scene.triangles[t];
    if scene.material_of(tri).kind != MaterialKind::Mirror {
        return false;
    }
    let n = tri.cross().normalize_or_zero();
    // The plan's rule for a curved mirror (whose light is shot, not imaged).
    tri.normals.is_none_or(|ns| ns.iter().all(|c| c.dot(n) as f64 > crate::extended::plan::FLAT_SHADING_COS))
}

/// Every light's image in every flat mirror face it lies in front of (both faces of a
/// double-sided mirror); none past [`MAX_MIRROR_FACES`].
pub fn virtual_lights(scene: &Scene) -> Vec<VirtualLight> {
    if scene.lights.is_empty() {
        return Vec::new();
    }
    let mirrors: Vec<usize> = (0..scene.triangles.len()).filter(|&t| is_flat_mirror(scene, t)).collect();
    if mirrors.len() > MAX_MIRROR_FACES {
        return Vec::new();
    }
    let mut out = Vec::new();
    for t in mirrors {
        let tri = &scene.triangles[t];
        let m = scene.material_of(tri);
        let n = tri.cross().normalize_or_zero();
        let faces: &[f32] = if m.double_sided { &[1.0, -1.0] } else { &[1.0] };
        for &side in faces {
            let normal = n * side;
            for light in &scene.lights {
                let in_front = match light.kind {
                    LightKind::Directional => light.direction.dot(normal) < 0.0,
                    _ => normal.dot(light.position - tri.positions[0]) > 0.0,
                };
                if in_front {
                    out.push(VirtualLight { image: light.mirrored(tri.positions[0], normal), source: light.clone(), mirror: t as u32, corners: tri.positions, normal, colour: m.base_color });
                }
            }
        }
    }
    out
}

impl VirtualLight {
    /// What the light gives `x` (unit normal `n`) by way of the mirror, before anything blocks
    /// it: the point where the path meets the mirror, where its second leg ends (the light, or
    /// `far` back along a directional light's way) and the irradiance, by the light's rule at
    /// the image (the whole path's length) times the mirror's colour. `None` where the way to
    /// the image does not cross the face, or the light gives `x` nothing.
    pub fn irradiance_at(&self, x: Vec3, n: Vec3, far: f32) -> Option<(Vec3, Vec3, Vec3)> {
        let a = self.corners[0];
        if self.normal.dot(x - a) <= 0.0 {
            return None;
        }
        let (towards, r, e) = self.image.irradiance_at(x, n)?;
        let approach = towards.dot(self.normal);
        if approach >= 0.0 {
            return None;
        }
        let t = self.normal.dot(a - x) / approach;
        if !(t > 0.0 && t < r) {
            return None;
        }
        let p = x + towards * t;
        let [_, b, c] = self.corners;
        let (e1, e2, d) = (b - a, c - a, p - a);
        let (d11, d12, d22) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
        let det = d11 * d22 - d12 * d12;
        let wb = (d22 * d.dot(e1) - d12 * d.dot(e2)) / det;
        let wc = (d11 * d.dot(e2) - d12 * d.dot(e1)) / det;
        if !(wb >= 0.0 && wc >= 0.0 && wb + wc <= 1.0) {
            return None;
        }
        let end = match self.source.kind {
            LightKind::Directional => p - self.source.direction * far,
            _ => self.source.position,
        };
        Some((p, end, e * self.colour))
    }
}
