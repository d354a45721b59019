//! Adaptive subdivision (Cohen, Greenberg, Immel & Brock 1986): after a solve, an element whose
//! radiosity or irradiance differs from a neighbour's by more than a threshold is split in four,
//! down to a minimum size. Irradiance is compared as well as radiosity so that black and dark
//! surfaces, whose radiosity hardly varies, still refine where a shadow edge crosses them.

use glam::DVec3;

use crate::luminance;
use crate::mesh::{Mesh, MAX_LEVEL};

/// When and how far to refine.
#[derive(Clone, Copy, Debug)]
pub struct RefineSettings {
    /// Relative difference (of the scene's mean) that triggers a split; 0 disables refinement.
    pub threshold: f64,
    /// Elements are not split below this size, relative to the scene's diagonal.
    pub min_element_size: f64,
    /// Rounds of refine-and-resolve at most.
    pub max_rounds: u32,
}


/// The leaf elements to split (ids), given each leaf's radiosity and irradiance.
pub fn select(mesh: &Mesh, leaves: &[u32], radiosity: &[DVec3], irradiance: &[DVec3], settings: &RefineSettings) -> Vec<u32> {
    if settings.threshold <= 0.0 {
        return Vec::new();
    }
    let mut position = vec![u32::MAX; mesh.elements.len()];
    for (k, &e) in leaves.iter().enumerate() {
        position[e as usize] = k as u32;
    }
    // References: area-weighted means over non-emitting leaves (emitters would dwarf them).
    let (mut area, mut b_sum, mut h_sum) = (0.0, 0.0, 0.0);
    for (k, &e) in leaves.iter().enumerate() {
        let el = &mesh.elements[e as usize];
        if el.emission.max_element() > 0.0 {
            continue;
        }
        area += el.area;
        b_sum += luminance(radiosity[k]) * el.area;
        h_sum += luminance(irradiance[k]) * el.area;
    }
    if area <= 0.0 {
        return Vec::new();
    }
    let b_tol = settings.threshold * b_sum / area;
    let h_tol = settings.threshold * h_sum / area;
    let min_len = settings.min_element_size * mesh.diagonal;
    let mut out = Vec::new();
    for (k, &e) in leaves.iter().enumerate() {
        let el = &mesh.elements[e as usize];
        if el.level >= MAX_LEVEL || el.emission.max_element() > 0.0 {
            continue;
        }
        let c = mesh.rect_corners(el.polygon, el.rect);
        let longest = (c[1] - c[0]).length().max((c[3] - c[0]).length()).max((c[2] - c[1]).length()).max((c[2] - c[3]).length());
        if longest * 0.5 < min_len {
            continue;
        }
        let [u0, v0, u1, v1] = el.rect.map(|x| x as i64);
        // Probe just outside each edge at its quarter points, to meet finer neighbours too.
        let mut probes = Vec::with_capacity(12);
        for q in [1, 2, 3] {
            let u = u0 + (u1 - u0) * q / 4;
            let v = v0 + (v1 - v0) * q / 4;
            probes.extend_from_slice(&[(u, v0 - 1), (u, v1), (u0 - 1, v), (u1, v)]);
        }
        let differs = probes.iter().any(|&(iu, iv)| {
            let Some(n) = mesh.leaf_at_lattice(el.polygon, iu, iv) else { return false };
            let nk = position[n as usize];
            if nk == u32::MAX || n == e {
                return false;
            }
            let nk = nk as usize;
            (luminance(radiosity[k]) - luminance(radiosity[nk])).abs() > b_tol || (luminance(irradiance[k]) - luminance(irradiance[nk])).abs() > h_tol
        });
        if differs {
            out.push(e);
        }
    }
    out
}
