//! Quadrature shared by the form factors and the extended factors: receiver points of an
//! element, source points of a patch (both seeded from what they sample), and the
//! point-to-point kernel cos(theta_x) cos(theta_y) / (pi r^2).

use glam::DVec3;
use radray_optics::{stratified, Rng};

use crate::mesh::Mesh;

/// The seed of element `e`'s random streams: its geometric identity (polygon and lattice
/// rectangle), not its index, so that the same element gets the same samples, and so the same
/// form factors, whatever order refinement created it in (which lets rows be cached).
pub fn element_seed(mesh: &Mesh, e: u32) -> u64 {
    let el = &mesh.elements[e as usize];
    // Seed 0 leaves the hash as it always was.
    let mut h = 0xcbf2_9ce4_8422_2325u64 ^ mesh.seed.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    for v in [el.polygon, el.rect[0], el.rect[1], el.rect[2], el.rect[3]] {
        h = (h ^ v as u64).wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// Receiver quadrature of element `e`: points, their normal-space weights (summing to 1).
pub fn receiver_points(mesh: &Mesh, e: u32, n: u32, salt: u64) -> Vec<(DVec3, f64)> {
    let el = &mesh.elements[e as usize];
    let poly = &mesh.polygons[el.polygon as usize];
    let [u0, v0, u1, v1] = mesh.uv_rect(el.polygon, el.rect);
    let mut rng = Rng::new(element_seed(mesh, e), 0, salt);
    let pts: Vec<(DVec3, f64)> = stratified(n, &mut rng)
        .into_iter()
        .map(|s| {
            let (u, v) = (u0 + s.x * (u1 - u0), v0 + s.y * (v1 - v0));
            (poly.point(u, v), poly.jacobian(u, v))
        })
        .collect();
    let total: f64 = pts.iter().map(|p| p.1).sum();
    if total > 0.0 {
        pts.into_iter().map(|(p, w)| (p, w / total)).collect()
    } else {
        let k = pts.len() as f64;
        pts.into_iter().map(|(p, _)| (p, 1.0 / k)).collect()
    }
}

/// Source quadrature of patch `j` for receiver point `k` of the element whose
/// [`element_seed`] is `seed`: `n` x `n` points and their areas (summing to the patch's area),
/// written into `out`.
///
/// With `receivers` x `receivers` receiver points (`k` row-major among them), the patch is cut
/// into `(n receivers)^2` strata and receiver point (i, j) takes the strata offset by
/// `((i + j) mod receivers, i)` within each of its `n` x `n` cells: together the receiver points
/// put one ray in every stratum (a Latin square of offsets), so an element's visibility of a
/// partly hidden patch is measured across the whole patch, not at four independent points.
pub fn source_points_into(mesh: &Mesh, j: u32, n: u32, receivers: u32, seed: u64, k: u32, out: &mut Vec<(DVec3, f64)>) {
    let patch = &mesh.patches[j as usize];
    let poly = &mesh.polygons[patch.polygon as usize];
    let [u0, v0, u1, v1] = mesh.uv_rect(patch.polygon, patch.rect);
    let mut rng = Rng::new(seed, ((j as u64) << 8) ^ k as u64, 0x5EED_0002);
    out.clear();
    let m = receivers.max(1);
    let (i, jj) = (k % m, (k / m) % m);
    let offset = [((i + jj) % m) as f64, i as f64];
    let inv = 1.0 / (n * m) as f64;
    let stratum = |s: u32, axis: usize, r: f64| ((s * m) as f64 + offset[axis] + r) * inv;
    if n == 1 {
        // One point carries the whole area: no Jacobian to weigh it by (the common case, run
        // for every receiver point of every occluded pair).
        let (a, b) = (stratum(0, 0, rng.next_f64()), stratum(0, 1, rng.next_f64()));
        out.push((poly.point(u0 + a * (u1 - u0), v0 + b * (v1 - v0)), patch.area));
        return;
    }
    let mut total = 0.0;
    for sj in 0..n {
        for si in 0..n {
            let (a, b) = (stratum(si, 0, rng.next_f64()), stratum(sj, 1, rng.next_f64()));
            let (u, v) = (u0 + a * (u1 - u0), v0 + b * (v1 - v0));
            let w = poly.jacobian(u, v);
            total += w;
            out.push((poly.point(u, v), w));
        }
    }
    let count = (n * n) as f64;
    for p in out.iter_mut() {
        p.1 = if total > 0.0 { p.1 / total * patch.area } else { patch.area / count };
    }
}

/// The radiometric point-to-point kernel cos(theta_x) cos(theta_y) / (pi r^2), with the
/// cosines clamped at zero; and r^2.
#[inline]
pub fn kernel(x: DVec3, nx: DVec3, y: DVec3, ny: DVec3) -> (f64, f64) {
    let d = y - x;
    let r2 = d.length_squared();
    if r2 <= 0.0 {
        return (0.0, 0.0);
    }
    let cx = nx.dot(d);
    let cy = -ny.dot(d);
    if cx <= 0.0 || cy <= 0.0 {
        return (0.0, r2);
    }
    (cx * cy / (std::f64::consts::PI * r2 * r2), r2)
}

/// The corners of a patch as a polygon, without the repeated apex of a triangle.
pub fn patch_polygon(corners: &[DVec3; 4]) -> Vec<DVec3> {
    let mut out: Vec<DVec3> = Vec::with_capacity(4);
    for &c in corners {
        if out.last().map_or(true, |l: &DVec3| *l != c) {
            out.push(c);
        }
    }
    if out.len() > 1 && out[0] == out[out.len() - 1] {
        out.pop();
    }
    out
}
