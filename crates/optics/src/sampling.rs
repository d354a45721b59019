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
}
