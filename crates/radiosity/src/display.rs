//! Smooth display of constant elements: radiosity at element vertices by area-weighted
//! averaging of the elements that meet there, interpolated bilinearly across each element
//! (Gouraud shading of the radiosity mesh, as Cohen & Greenberg 1985 display it).
//!
//! Vertices are shared only within one surface, one face and one plane, so light never bleeds
//! round a crease (the Cornell box's corners stay sharp), and not at all along a cut (a leg at
//! the floor it passes through, a floor under the foot of a wall). Where refinement leaves a vertex in the
//! middle of a coarser neighbour's edge (a T-junction), its value is replaced by the coarse edge's
//! interpolation, so the displayed function is continuous: no cracks.

use std::collections::HashMap;

use glam::{DVec3, Vec3};

use crate::mesh::{Face, Mesh, MAX_LEVEL};

#[derive(Clone, Copy, PartialEq, Eq, Hash)]
struct VertexKey {
    surface: u32,
    face: Face,
    normal: [i32; 3],
    position: [i64; 3],
    /// The polygon, at a vertex on a cut (else `u32::MAX`): a leg's side above a floor and below
    /// it meet there, lit by different rooms, as the ground outside a wall and the floor inside
    /// do, and must not be averaged.
    polygon: u32,
}

/// Each polygon's edges that lie along a cut ([`Mesh::cut_edges`]: a pierced face's, or a
/// floor's along the foot of a wall standing on it), as bits 0..4 for corner k to k + 1.
fn cut_edges(mesh: &Mesh) -> Vec<u8> {
    let keys = radray_scene::VertexKeys::new(mesh.diagonal);
    if mesh.cut_edges.is_empty() {
        return vec![0; mesh.polygons.len()];
    }
    mesh.polygons
        .iter()
        .map(|poly| {
            let c = poly.corners.map(|c| keys.key(c));
            (0..4).filter(|&k| c[k] != c[(k + 1) % 4] && mesh.cut_edges.contains(&radray_scene::edge_key(c[k], c[(k + 1) % 4]))).fold(0u8, |m, k| m | 1 << k)
        })
        .collect()
}

fn key(mesh: &Mesh, cuts: &[u8], polygon: u32, p: DVec3) -> VertexKey {
    let poly = &mesh.polygons[polygon as usize];
    let keys = radray_scene::VertexKeys::new(mesh.diagonal);
    let position = keys.key(p);
    // On a cut: along one of the polygon's edges on a cut, its ends too.
    // (From the key's position, so that every point with this key is judged alike.)
    let on_edge = || {
        let p = keys.position(position);
        (0..4).any(|k| {
            cuts[polygon as usize] & 1 << k != 0 && {
                let (a, b) = (poly.corners[k], poly.corners[(k + 1) % 4]);
                let d = b - a;
                let s = ((p - a).dot(d) / d.length_squared()).clamp(0.0, 1.0);
                p.distance(a + d * s) <= 4.0 * radray_scene::VERTEX_TOLERANCE * mesh.diagonal
            }
        })
    };
    let cut = cuts[polygon as usize] != 0 && on_edge();
    VertexKey {
        surface: poly.surface,
        face: poly.face,
        normal: (poly.normal * 1000.0).round().as_ivec3().to_array(),
        position,
        polygon: if cut { polygon } else { u32::MAX },
    }
}

/// Corner values `[c00, c10, c11, c01]` of every leaf (indexed like `leaves`).
pub fn corner_values(mesh: &Mesh, leaves: &[u32], radiosity: &[DVec3]) -> Vec<[Vec3; 4]> {
    let mut sums: HashMap<VertexKey, (DVec3, f64)> = HashMap::new();
    let cuts = cut_edges(mesh);
    let key = |mesh: &Mesh, polygon: u32, p: DVec3| key(mesh, &cuts, polygon, p);
    let corner_keys: Vec<[VertexKey; 4]> = leaves
        .iter()
        .map(|&e| {
            let el = &mesh.elements[e as usize];
            mesh.rect_corners(el.polygon, el.rect).map(|p| key(mesh, el.polygon, p))
        })
        .collect();
    for (k, keys) in corner_keys.iter().enumerate() {
        let area = mesh.elements[leaves[k] as usize].area;
        for key in keys {
            let s = sums.entry(*key).or_insert((DVec3::ZERO, 0.0));
            s.0 += radiosity[k] * area;
            s.1 += area;
        }
    }
    let mut values: HashMap<VertexKey, DVec3> = sums.into_iter().map(|(k, (s, a))| (k, if a > 0.0 { s / a } else { DVec3::ZERO })).collect();

    let max_level = leaves.iter().map(|&e| mesh.elements[e as usize].level).max().unwrap_or(0);
    if max_level > 0 {
        // Constrain T-junction vertices, coarsest edges first so chains of them resolve in order.
        let step = 1u32 << (MAX_LEVEL - max_level);
        let mut order: Vec<usize> = (0..leaves.len()).collect();
        order.sort_by_key(|&k| mesh.elements[leaves[k] as usize].level);
        for k in order {
            let el = &mesh.elements[leaves[k] as usize];
            if el.level == max_level {
                continue;
            }
            let [u0, v0, u1, v1] = el.rect;
            let edges = [((u0, v0), (u1, v0)), ((u1, v0), (u1, v1)), ((u0, v1), (u1, v1)), ((u0, v0), (u0, v1))];
            for ((au, av), (bu, bv)) in edges {
                let va = values[&key(mesh, el.polygon, mesh.lattice_point(el.polygon, au, av))];
                let vb = values[&key(mesh, el.polygon, mesh.lattice_point(el.polygon, bu, bv))];
                let len = (bu - au).max(bv - av);
                let mut s = step;
                while s < len {
                    let (iu, iv) = if bu > au { (au + s, av) } else { (au, av + s) };
                    let kk = key(mesh, el.polygon, mesh.lattice_point(el.polygon, iu, iv));
                    if let Some(v) = values.get_mut(&kk) {
                        let t = s as f64 / len as f64;
                        *v = va * (1.0 - t) + vb * t;
                    }
                    s += step;
                }
            }
        }
    }
    corner_keys.iter().map(|keys| keys.map(|k| values[&k].as_vec3())).collect()
}
