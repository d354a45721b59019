//! Deterministic random numbers, stratified points, frames and cones of directions, for both
//! passes: every stream is seeded from the indices of what it samples (element, patch, pixel),
//! so results are identical at any thread count.

use glam::{DVec2, DVec3, Vec2, Vec3};

/// SplitMix64 (Steele, Lea & Flood 2014): tiny, fast, and good enough for stratified jitter.
#[derive(Clone, Debug)]
pub struct Rng(u64);

impl Rng {
    /// A stream seeded from up to three indices and a salt naming its purpose.
    pub fn new(a: u64, b: u64, salt: u64) -> Rng {
        let mut r = Rng(a.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ b.wrapping_mul(0xC2B2_AE3D_27D4_EB4F) ^ salt.wrapping_mul(0x1656_67B1_9E37_79F9));
        r.next_u64();
        r
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in [0, 1), single precision (24 bits, so never rounded up to 1).
    pub fn next_f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
    }

    /// A point uniform in the unit square, single precision.
    pub fn next_2d(&mut self) -> Vec2 {
        Vec2::new(self.next_f32(), self.next_f32())
    }
}

/// `n * n` jittered stratified points in the unit square.
pub fn stratified(n: u32, rng: &mut Rng) -> Vec<DVec2> {
    let mut out = Vec::with_capacity((n * n) as usize);
    let inv = 1.0 / n as f64;
    for j in 0..n {
        for i in 0..n {
            out.push(DVec2::new((i as f64 + rng.next_f64()) * inv, (j as f64 + rng.next_f64()) * inv));
        }
    }
    out
}

/// Two unit vectors completing `n` (unit) to a right-handed orthonormal frame (Duff et al. 2017).
pub fn frame(n: Vec3) -> (Vec3, Vec3) {
    let sign = 1.0f32.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x), Vec3::new(b, sign + n.y * n.y * a, -n.y))
}

/// [`frame`] of a double-precision axis (built in single precision, as both passes do).
fn frame_f64(axis: DVec3) -> (DVec3, DVec3) {
    let (a, b) = frame(axis.as_vec3());
    (a.as_dvec3(), b.as_dvec3())
}

/// The `k`-th of `count` stratified directions within the cone of half-angle `half_angle`
/// around `axis`, uniform in solid angle, jittered by `u`: pass two's frustum. Strata are
/// `count` sectors of phi, each jittered in both coordinates; one ray is the axis itself.
pub fn cone_direction(axis: Vec3, half_angle: f32, k: u32, count: u32, u: Vec2) -> Vec3 {
    if count <= 1 || half_angle <= 0.0 {
        return axis;
    }
    let cos_max = half_angle.cos();
    let cos_t = 1.0 - u.x * (1.0 - cos_max);
    let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
    let phi = 2.0 * std::f32::consts::PI * (k as f32 + u.y) / count as f32;
    let (t, b) = frame(axis);
    (axis * cos_t + (t * phi.cos() + b * phi.sin()) * sin_t).normalize()
}

/// A direction uniform in solid angle within the cone of directions at most `acos(cos_max)`
/// from `axis` (unit), from `(u1, u2)` in the unit square: density 1 / (2 pi (1 - cos_max)).
/// Pass one's rays towards a ray-cast object's bounding sphere.
pub fn uniform_cone(axis: DVec3, cos_max: f64, u1: f64, u2: f64) -> DVec3 {
    let (t1, t2) = frame_f64(axis);
    let cos_t = 1.0 - u1 * (1.0 - cos_max);
    let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
    let phi = 2.0 * std::f64::consts::PI * u2;
    axis * cos_t + (t1 * phi.cos() + t2 * phi.sin()) * sin_t
}

/// A direction of the cosine-weighted hemisphere about `axis` (unit), from `(u1, u2)`:
/// density cos(theta) / pi (Malley's method).
pub fn cosine_hemisphere(axis: DVec3, u1: f64, u2: f64) -> DVec3 {
    let (t1, t2) = frame_f64(axis);
    let (sr, phi) = (u1.sqrt(), 2.0 * std::f64::consts::PI * u2);
    t1 * (sr * phi.cos()) + t2 * (sr * phi.sin()) + axis * (1.0 - u1).max(0.0).sqrt()
}

/// The part of `parts` (each with its weight, `total` their sum) that `u` in [0, 1) falls in
/// when laid end to end by weight, and `u` stretched over that part's own weight, in [0, 1):
/// one number picks a piece by weight and still places a point within it.
pub fn pick_part<T: Copy>(parts: &[(T, f64)], total: f64, u: f64) -> (T, f64) {
    let mut at = u * total;
    let mut chosen = parts[parts.len() - 1];
    for part in parts {
        if at < part.1 {
            chosen = *part;
            break;
        }
        at -= part.1;
    }
    (chosen.0, (at / chosen.1).clamp(0.0, 1.0 - f64::EPSILON))
}

/// A point of the convex planar polygon `corners` uniform by area, from `(u, w)` in [0, 1)^2:
/// a triangle of its fan from the first corner picked by area with `u`, then a point of it.
/// `None` for a polygon of no area.
pub fn polygon_point(corners: &[DVec3], u: f64, w: f64) -> Option<DVec3> {
    if corners.len() < 3 {
        return None;
    }
    let mut parts = [(0usize, 0.0f64); 8];
    let count = (corners.len() - 2).min(parts.len());
    let mut total = 0.0;
    for (k, part) in parts.iter_mut().enumerate().take(count) {
        let area = 0.5 * (corners[k + 1] - corners[0]).cross(corners[k + 2] - corners[0]).length();
        *part = (k, area);
        total += area;
    }
    if !(total > 0.0) {
        return None;
    }
    let (k, u) = pick_part(&parts[..count], total, u);
    let su = u.sqrt();
    let (a, b, c) = (corners[0], corners[k + 1], corners[k + 2]);
    Some(a + (b - a) * (su * (1.0 - w)) + (c - a) * (su * w))
}

/// The solid angle (sr) the triangle `corners` subtends from `from` (Van Oosterom & Strackee
/// 1983, accurate for small triangles).
pub fn spherical_triangle_solid_angle(from: DVec3, corners: [DVec3; 3]) -> f64 {
    let [a, b, c] = corners.map(|p| (p - from).normalize_or_zero());
    let triple = a.dot(b.cross(c)).abs();
    let omega = 2.0 * triple.atan2(1.0 + a.dot(b) + b.dot(c) + c.dot(a));
    if omega.is_finite() { omega } else { 0.0 }
}

/// A direction drawn uniformly over the solid angle that the triangle `corners` subtends from
/// `from`, by `u` in the unit square (Arvo 1995, "Stratified sampling of spherical triangles":
/// `u.x` picks the sub-triangle of that share of the area, `u.y` the point along its far arc),
/// with the solid angle (sr). `None` for a triangle too small or too thin to sample this way
/// (under 1e-9 sr, or degenerate): the caller draws on its area instead.
pub fn spherical_triangle_sample(from: DVec3, corners: [DVec3; 3], u: DVec2) -> Option<(DVec3, f64)> {
    let [a, b, c] = corners.map(|p| (p - from).normalize_or_zero());
    if a == DVec3::ZERO || b == DVec3::ZERO || c == DVec3::ZERO {
        return None;
    }
    let omega = spherical_triangle_solid_angle(from, corners);
    if !(omega > 1e-9) {
        return None;
    }
    // The angle at A between the arcs to B and to C.
    let tangent = |from: DVec3, to: DVec3| (to - from * from.dot(to)).normalize_or_zero();
    let (tb, tc) = (tangent(a, b), tangent(a, c));
    if tb == DVec3::ZERO || tc == DVec3::ZERO {
        return None;
    }
    let alpha = tb.dot(tc).clamp(-1.0, 1.0).acos();
    let cos_c = a.dot(b);
    // The sub-triangle A B C' of area u.x Omega.
    let area = u.x * omega;
    let (s, t) = (area - alpha).sin_cos();
    let (uu, v) = (t - alpha.cos(), s + alpha.sin() * cos_c);
    let q = (((v * t - uu * s) * alpha.cos() - v) / ((v * s + uu * t) * alpha.sin())).clamp(-1.0, 1.0);
    let c_hat = a * q + tangent(a, c) * (1.0 - q * q).max(0.0).sqrt();
    // A point on the arc from B to C', uniform in the area it sweeps.
    let z = 1.0 - u.y * (1.0 - c_hat.dot(b));
    let dir = b * z + tangent(b, c_hat) * (1.0 - z * z).max(0.0).sqrt();
    let dir = dir.normalize_or_zero();
    (dir != DVec3::ZERO && dir.is_finite()).then_some((dir, omega))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_is_orthonormal() {
        for n in [Vec3::Z, -Vec3::Z, Vec3::new(0.3, -0.5, 0.8).normalize(), Vec3::X] {
            let (t, b) = frame(n);
            assert!(t.dot(n).abs() < 1e-6 && b.dot(n).abs() < 1e-6 && t.dot(b).abs() < 1e-6);
            assert!((t.cross(b) - n).length() < 1e-5);
        }
    }

    #[test]
    fn cone_directions_stay_in_the_cone() {
        let axis = Vec3::new(0.2, 0.3, -0.9).normalize();
        let mut rng = Rng::new(1, 2, 3);
        for k in 0..64 {
            let d = cone_direction(axis, 0.1, k % 8, 8, rng.next_2d());
            assert!(d.dot(axis) >= 0.1f32.cos() - 1e-6);
        }
    }

    /// Uniform by area over a convex pentagon (a quad clipped by a plane, as the hierarchy's
    /// link rays draw the part of a source in front of a receiver point): every point inside,
    /// and the part on each side of a line through it gets its area's share of 200k draws,
    /// within 4.5 standard deviations of the binomial count.
    #[test]
    fn polygon_points_are_uniform_by_area() {
        let p = [DVec3::new(0.0, 0.0, 0.0), DVec3::new(2.0, 0.0, 0.0), DVec3::new(2.5, 1.0, 0.0), DVec3::new(1.0, 2.0, 0.0), DVec3::new(-0.3, 1.2, 0.0)];
        let area: f64 = (1..4).map(|k| 0.5 * (p[k] - p[0]).cross(p[k + 1] - p[0]).length()).sum();
        // The part with x < 1 (exact: the pentagon clipped by the line, by the shoelace formula).
        let mut left = Vec::new();
        for i in 0..5 {
            let (a, b) = (p[i], p[(i + 1) % 5]);
            if a.x < 1.0 {
                left.push(a);
            }
            if (a.x < 1.0) != (b.x < 1.0) {
                left.push(a + (b - a) * ((1.0 - a.x) / (b.x - a.x)));
            }
        }
        let left_area = 0.5 * (0..left.len()).map(|i| left[i].x * left[(i + 1) % left.len()].y - left[(i + 1) % left.len()].x * left[i].y).sum::<f64>().abs();
        let (n, mut rng, mut count) = (200_000, Rng::new(4, 5, 6), 0);
        for _ in 0..n {
            let y = polygon_point(&p, rng.next_f64(), rng.next_f64()).unwrap();
            let inside = (0..5).all(|i| (p[(i + 1) % 5] - p[i]).cross(y - p[i]).z >= -1e-12);
            assert!(inside && y.z == 0.0, "{y:?} outside");
            count += (y.x < 1.0) as usize;
        }
        let share = left_area / area;
        let sigma = (n as f64 * share * (1.0 - share)).sqrt();
        assert!((count as f64 - n as f64 * share).abs() < 4.5 * sigma, "{count} of {n} on the left, expected {}", n as f64 * share);
        assert!(polygon_point(&p[..2], 0.5, 0.5).is_none());
    }

    /// Where the ray from `from` along `d` crosses triangle `t` (Moller-Trumbore), as the
    /// barycentric weights of its vertices 1 and 2.
    fn crossing(from: DVec3, d: DVec3, t: [DVec3; 3]) -> Option<(f64, f64)> {
        let (e1, e2) = (t[1] - t[0], t[2] - t[0]);
        let p = d.cross(e2);
        let det = e1.dot(p);
        let s = from - t[0];
        let (v, q) = (s.dot(p) / det, s.cross(e1));
        let w = d.dot(q) / det;
        (e2.dot(q) / det > 0.0 && v >= -1e-9 && w >= -1e-9 && v + w <= 1.0 + 1e-9).then_some((v, w))
    }

    /// Uniform over the solid angle: every direction meets the triangle, and each quarter of
    /// it (split at its edges' midpoints) gets its own solid angle's share of 400k draws,
    /// within 4.5 standard deviations of the binomial count; a wide, near, obtuse triangle.
    #[test]
    fn spherical_triangle_samples_are_uniform_in_solid_angle() {
        let from = DVec3::new(0.1, -0.2, 0.0);
        let t = [DVec3::new(-1.5, -1.0, 0.4), DVec3::new(2.0, -0.5, 0.7), DVec3::new(0.3, 1.8, 0.3)];
        let m = [(t[0] + t[1]) / 2.0, (t[1] + t[2]) / 2.0, (t[2] + t[0]) / 2.0];
        let quarters = [[t[0], m[0], m[2]], [m[0], t[1], m[1]], [m[2], m[1], t[2]], [m[0], m[1], m[2]]];
        let omega = |c: [DVec3; 3]| spherical_triangle_sample(from, c, DVec2::splat(0.5)).unwrap().1;
        let whole = omega(t);
        let parts: f64 = quarters.iter().map(|&q| omega(q)).sum();
        assert!((parts / whole - 1.0).abs() < 1e-12, "{parts} vs {whole}");
        let n = 400_000;
        let mut counts = [0usize; 4];
        let mut rng = Rng::new(5, 6, 7);
        for _ in 0..n {
            let (d, _) = spherical_triangle_sample(from, t, DVec2::new(rng.next_f64(), rng.next_f64())).unwrap();
            assert!(crossing(from, d, t).is_some(), "{d} misses the triangle");
            let k = quarters.iter().position(|&q| crossing(from, d, q).is_some()).unwrap();
            counts[k] += 1;
        }
        for (k, &q) in quarters.iter().enumerate() {
            let p = omega(q) / whole;
            let sigma = (n as f64 * p * (1.0 - p)).sqrt();
            let off = (counts[k] as f64 - n as f64 * p) / sigma;
            println!("quarter {k}: share {p:.4}, drawn {:.4}, {off:.2} sigma", counts[k] as f64 / n as f64);
            assert!(off.abs() < 4.5, "quarter {k}: {off} sigma");
        }
    }
}
