//! Sampling helpers of pass two: cones of directions (the diffuse-to-specular frustum) and a
//! small deterministic random stream (the GGX lobe is `radray_scene::optics::sample_ggx`).

use glam::{Vec2, Vec3};
use radray_scene::optics::frame;

/// A deterministic stream (splitmix64) per pixel sample: the same image at any thread count.
pub struct Rng(u64);

impl Rng {
    pub fn new(pixel: u64, sample: u64, salt: u64) -> Rng {
        Rng(pixel.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ sample.wrapping_mul(0xD1B5_4A32_D192_ED03) ^ salt.wrapping_mul(0x94D0_49BB_1331_11EB))
    }

    pub fn next_f32(&mut self) -> f32 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 40) as f32 / (1u64 << 24) as f32
    }

    pub fn next_2d(&mut self) -> Vec2 {
        Vec2::new(self.next_f32(), self.next_f32())
    }
}

/// The `k`-th of `count` stratified directions within the cone of half-angle `half_angle`
/// around `axis`, uniform in solid angle, jittered by `u`.
pub fn cone_direction(axis: Vec3, half_angle: f32, k: u32, count: u32, u: Vec2) -> Vec3 {
    if count <= 1 || half_angle <= 0.0 {
        return axis;
    }
    // Strata in (cos theta, phi): `count` sectors of phi, each jittered in both.
    let cos_max = half_angle.cos();
    let cos_t = 1.0 - u.x * (1.0 - cos_max);
    let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
    let phi = 2.0 * std::f32::consts::PI * (k as f32 + u.y) / count as f32;
    let (t, b) = frame(axis);
    (axis * cos_t + (t * phi.cos() + b * phi.sin()) * sin_t).normalize()
}

#[cfg(test)]
mod tests {
    use super::*;
    use radray_scene::optics::sample_ggx;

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
