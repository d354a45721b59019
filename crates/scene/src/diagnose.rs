//! Topology checks run after loading: defects a modeller's export often has, each reported as
//! one warning naming a surface where it was found. None stops a render: radray's ray tests are
//! watertight, so T-junctions and non-manifold edges leave no cracks (coincident faces are made one
//! sheet by `crate::geometry`, which reports them).

use std::collections::HashMap;

use glam::DVec3;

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

    out
}
