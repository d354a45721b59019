//! Direct light from the punctual lights (`KHR_lights_punctual`) into pass one's elements: the
//! mean over an element's receiver points of what each light gives it (../shared/SCENES.md, by
//! [`radray_scene::Light::irradiance_at`]) times what one ray to the light lets through (panes
//! pass T'(theta)). The solve adds it to the element's irradiance as a constant, and counts it
//! in the direct share, since pass two's final gather takes it again per pixel, where a point
//! light's shadow is as sharp as the pixels (Chen, Rushmeier, Miller & Turner 1991): the
//! solution holds what the light does after its first diffuse bounce.

use glam::DVec3;
use radray_accel::Accel;
use radray_scene::Scene;
use rayon::prelude::*;

use crate::mesh::Mesh;
use crate::quadrature::receiver_points;
use crate::visibility::{pass_skipping, Panes};

const SALT_PUNCTUAL: u64 = 0x9E4C_7A11;

/// The punctual lights' irradiance (W/m^2) of each of `elements`, in order.
pub fn irradiance(scene: &Scene, mesh: &Mesh, accel: &Accel, panes: &Panes, elements: &[u32], receiver_samples: u32) -> Vec<DVec3> {
    if scene.lights.is_empty() {
        return vec![DVec3::ZERO; elements.len()];
    }
    let far = 4.0 * mesh.diagonal.max(1e-9);
    let eps = mesh.diagonal * 1e-6;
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
                    let through = pass_skipping(accel, panes, |t| own.contains(&t), x, y);
                    sum += h.as_dvec3() * (w * through);
                }
            }
            if sum.is_finite() { sum } else { DVec3::ZERO }
        })
        .collect()
}

/// The most power the punctual lights can give off (W, per channel).
pub fn power(scene: &Scene) -> DVec3 {
    let reach = 0.5 * scene.diagonal();
    scene.lights.iter().map(|l| l.power(reach).as_dvec3()).sum()
}
