//! Topology checks run after loading: defects a modeller's export often has, each reported as
//! one warning naming a surface where it was found. None stops a render: radray's ray tests are
//! watertight, so T-junctions and non-manifold edges leave no cracks, and coincident faces only
//! make the visible one of the two arbitrary.

use std::collections::HashMap;

use glam::{DVec2, DVec3};

use crate::Scene;

/// Scenes with more triangles are not checked for coincident faces and T-junctions (the checks
/// are near-linear but not free); non-manifold edges are always checked.
const MAX_CHECKED_TRIANGLES: usize = 200_000;

type Key = (i64, i64, i64);

pub(crate) fn diagnose(scene: &Scene) -> Vec<String> {
    let mut out = Vec::new();
    if scene.triangles.is_empty() {
        return out;
    }
    let diag = (scene.diagonal() as f64).max(1e-30);
    let keys = scene.vertex_keys();
    let key = |p: DVec3| -> Key {
        let [x, y, z] = keys.key(p);
        (x, y, z)
    };
    let tris: Vec<[DVec3; 3]> = scene.triangles.iter().map(|t| t.positions.map(|p| p.as_dvec3())).collect();
    let name = |t: usize| scene.surfaces[scene.triangles[t].surface as usize].name.as_str();

    // Non-manifold edges: an undirected edge used by more than two triangles.
    let mut edges: HashMap<(Key, Key), Vec<usize>> = HashMap::new();
    for (i, t) in tris.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (key(t[k]), key(t[(k + 1) % 3]));
            edges.entry(if a < b { (a, b) } else { (b, a) }).or_default().push(i);
        }
    }
    // "First" is the lowest triangle index: the hash maps' order differs run to run, and a
    // warning must not.
    let non_manifold: Vec<&Vec<usize>> = edges.values().filter(|v| v.len() > 2).collect();
    if let Some(first) = non_manifold.iter().map(|v| v[0]).min() {
        out.push(format!("{} non-manifold edge(s), shared by more than two triangles (first in surface '{}')", non_manifold.len(), name(first)));
    }
    if tris.len() > MAX_CHECKED_TRIANGLES {
        return out;
    }

    // T-junctions: a vertex lying inside the edge of a coplanar neighbour (where surfaces meet at
    // a crease the edges are collinear and harmless). Vertices are bucketed in a grid, each with
    // the normals of the triangles that use it.
    let cell = diag / (tris.len() as f64).cbrt().max(1.0) * 0.5;
    let cell_of = |p: DVec3| -> Key { ((p.x / cell).floor() as i64, (p.y / cell).floor() as i64, (p.z / cell).floor() as i64) };
    let normal = |t: &[DVec3; 3]| (t[1] - t[0]).cross(t[2] - t[0]).normalize();
    let mut vertex_normals: HashMap<Key, (DVec3, Vec<DVec3>)> = HashMap::new();
    for t in &tris {
        for p in t {
            vertex_normals.entry(key(*p)).or_insert((*p, Vec::new())).1.push(normal(t));
        }
    }
    let mut grid: HashMap<Key, Vec<(DVec3, Vec<DVec3>)>> = HashMap::new();
    for (p, normals) in vertex_normals.into_values() {
        grid.entry(cell_of(p)).or_default().push((p, normals));
    }
    let mut t_junctions = 0usize;
    let mut t_example = None;
    let mut budget: usize = 20_000_000;
    // Boundary edges in triangle order, so that the budget ends the search at the same place
    // every run.
    let mut boundary: Vec<usize> = edges.values().filter(|v| v.len() == 1).map(|v| v[0]).collect();
    boundary.sort_unstable();
    'edges: for &user in &boundary {
        let t = &tris[user];
        let nt = normal(t);
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            let (lo, hi) = (cell_of(a.min(b)), cell_of(a.max(b)));
            let cells = ((hi.0 - lo.0 + 1) * (hi.1 - lo.1 + 1) * (hi.2 - lo.2 + 1)) as usize;
            if cells > budget {
                break 'edges;
            }
            budget -= cells;
            let len2 = (b - a).length_squared();
            for x in lo.0..=hi.0 {
                for y in lo.1..=hi.1 {
                    for z in lo.2..=hi.2 {
                        for (p, normals) in grid.get(&(x, y, z)).into_iter().flatten() {
                            if !normals.iter().any(|n| n.dot(nt).abs() > 0.9998) {
                                continue;
                            }
                            let s = (*p - a).dot(b - a) / len2;
                            if s <= 1e-6 || s >= 1.0 - 1e-6 {
                                continue;
                            }
                            if (a + (b - a) * s - *p).length() <= 1e-6 * diag {
                                t_junctions += 1;
                                t_example.get_or_insert(user);
                            }
                        }
                    }
                }
            }
        }
    }
    if let Some(t) = t_example {
        out.push(format!("{t_junctions} T-junction(s): vertices lying inside another triangle's edge (first in surface '{}')", name(t)));
    }

    // Coincident coplanar faces: two triangles in one plane whose areas overlap.
    let mut planes: HashMap<(i64, i64, i64, i64), Vec<usize>> = HashMap::new();
    for (i, t) in tris.iter().enumerate() {
        let n = (t[1] - t[0]).cross(t[2] - t[0]).normalize();
        // Orientation-free: make the largest normal component positive.
        let m = if n.abs().max_element() == n.x.abs() { n.x } else if n.abs().max_element() == n.y.abs() { n.y } else { n.z };
        let n = if m < 0.0 { -n } else { n };
        let d = n.dot(t[0]) / diag;
        planes.entry(((n.x * 1e4).round() as i64, (n.y * 1e4).round() as i64, (n.z * 1e4).round() as i64, (d * 1e6).round() as i64)).or_default().push(i);
    }
    let mut coincident = 0usize;
    let mut c_example = None;
    for members in planes.values().filter(|m| m.len() > 1) {
        let t0 = &tris[members[0]];
        let n = (t0[1] - t0[0]).cross(t0[2] - t0[0]).normalize();
        let (u, v) = n.any_orthonormal_pair();
        let flat: Vec<[DVec2; 3]> = members.iter().map(|&i| tris[i].map(|p| DVec2::new(p.dot(u), p.dot(v)))).collect();
        let mut order: Vec<usize> = (0..members.len()).collect();
        let min_x = |k: usize| flat[k].iter().map(|p| p.x).fold(f64::INFINITY, f64::min);
        let max_x = |k: usize| flat[k].iter().map(|p| p.x).fold(f64::NEG_INFINITY, f64::max);
        order.sort_by(|&a, &b| min_x(a).total_cmp(&min_x(b)));
        for (oi, &a) in order.iter().enumerate() {
            let ax = max_x(a);
            for &b in &order[oi + 1..] {
                if min_x(b) >= ax {
                    break;
                }
                if overlap_2d(&flat[a], &flat[b], 1e-6 * diag) {
                    coincident += 1;
                    let pair = (members[a].min(members[b]), members[a].max(members[b]));
                    c_example = Some(c_example.map_or(pair, |e: (usize, usize)| e.min(pair)));
                }
            }
        }
    }
    if let Some((a, b)) = c_example {
        out.push(format!("{coincident} pair(s) of coincident coplanar triangles overlap (first: surfaces '{}' and '{}'); which one shows is arbitrary", name(a), name(b)));
    }
    out
}

/// Whether two triangles in a plane overlap with positive area (separating-axis test on the six
/// edge normals, with a margin so that triangles sharing an edge do not count).
fn overlap_2d(a: &[DVec2; 3], b: &[DVec2; 3], margin: f64) -> bool {
    for tri in [a, b] {
        for k in 0..3 {
            let e = tri[(k + 1) % 3] - tri[k];
            let axis = DVec2::new(-e.y, e.x).normalize_or_zero();
            if axis == DVec2::ZERO {
                return false;
            }
            let project = |t: &[DVec2; 3]| t.iter().map(|p| p.dot(axis)).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| (lo.min(x), hi.max(x)));
            let (a0, a1) = project(a);
            let (b0, b1) = project(b);
            if a1 <= b0 + margin || b1 <= a0 + margin {
                return false;
            }
        }
    }
    true
}
