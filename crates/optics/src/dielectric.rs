//! Smooth dielectric interfaces and thin slabs, as ../shared/SCENES.md defines them.

use glam::Vec3;

/// The unpolarised Fresnel reflectance of a smooth dielectric interface, for light arriving at
/// `cos_i` (> 0) to the normal from the side of index 1 towards the side of relative index
/// `eta` = n_transmitted / n_incident. 1 under total internal reflection.
pub fn fresnel_dielectric(cos_i: f32, eta: f32) -> f32 {
    let cos_i = cos_i.clamp(0.0, 1.0);
    let sin2_t = (1.0 - cos_i * cos_i) / (eta * eta);
    if sin2_t >= 1.0 {
        return 1.0;
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    let rs = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    let rp = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    0.5 * (rs * rs + rp * rp)
}

/// A thin lossless slab of index `ior` at incidence `cos_i`: reflectance R' = 2R/(1+R) and
/// straight-through transmittance T' = (1-R)/(1+R), internal bounces summed (R' + T' = 1).
pub fn thin_slab(cos_i: f32, ior: f32) -> (f32, f32) {
    let r = fresnel_dielectric(cos_i.abs(), ior);
    (2.0 * r / (1.0 + r), (1.0 - r) / (1.0 + r))
}

/// `d` mirrored about the plane of unit normal `n` (either orientation).
pub fn reflect(d: Vec3, n: Vec3) -> Vec3 {
    d - 2.0 * d.dot(n) * n
}

/// `d` (unit) refracted through an interface of unit normal `n` facing against `d`, with
/// relative index `eta` = n_incident / n_transmitted; `None` under total internal reflection.
pub fn refract(d: Vec3, n: Vec3, eta: f32) -> Option<Vec3> {
    let cos_i = -d.dot(n);
    let sin2_t = eta * eta * (1.0 - cos_i * cos_i);
    if sin2_t >= 1.0 {
        return None;
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    Some((eta * d + (eta * cos_i - cos_t) * n).normalize())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normal_incidence_matches_closed_forms() {
        let n = 1.5f32;
        let r = ((n - 1.0) / (n + 1.0)).powi(2);
        assert!((fresnel_dielectric(1.0, n) - r).abs() < 1e-6);
        let (rs, ts) = thin_slab(1.0, n);
        assert!((ts - 2.0 * n / (n * n + 1.0)).abs() < 1e-6, "T' {ts}");
        assert!((rs + ts - 1.0).abs() < 1e-6);
    }

    #[test]
    fn total_internal_reflection_beyond_the_critical_angle() {
        // From glass (1.5) to air: relative index 1/1.5, critical angle asin(1/1.5) = 41.8 deg.
        let inside = 1.0 / 1.5;
        assert_eq!(fresnel_dielectric(45f32.to_radians().cos(), inside), 1.0);
        assert!(fresnel_dielectric(40f32.to_radians().cos(), inside) < 1.0);
        let d = Vec3::new(45f32.to_radians().sin(), -45f32.to_radians().cos(), 0.0);
        assert!(refract(d, Vec3::Y, 1.5).is_none());
        assert!(refract(d, Vec3::Y, inside).is_some());
    }

    #[test]
    fn refraction_obeys_snell() {
        let theta = 30f32.to_radians();
        let d = Vec3::new(theta.sin(), -theta.cos(), 0.0);
        let t = refract(d, Vec3::Y, 1.0 / 1.5).unwrap();
        assert!((t.x - theta.sin() / 1.5).abs() < 1e-6);
        assert!((t.length() - 1.0).abs() < 1e-6);
    }
}
