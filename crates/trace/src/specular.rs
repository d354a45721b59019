//! Sampling helpers of pass two: cones of directions (the diffuse-to-specular frustum); the
//! random streams are pass one's (`radray_radiosity::sampling::Rng`), the GGX lobe is
//! `radray_scene::optics::sample_ggx`.

use glam::{Vec2, Vec3};
use radray_scene::optics::frame;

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
    use radray_radiosity::sampling::Rng;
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
