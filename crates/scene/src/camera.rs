//! A perspective camera from glTF: a pinhole looking down its node's local -Z.

use glam::Vec3;

/// A perspective camera in world space with an orthonormal frame.
#[derive(Clone, Debug)]
pub struct Camera {
    /// The camera node's name (or `nodes[i]`).
    pub name: String,
    pub position: Vec3,
    /// Unit vectors: image right, image up, and the viewing direction.
    pub right: Vec3,
    pub up: Vec3,
    pub forward: Vec3,
    /// Vertical field of view in radians.
    pub yfov: f32,
    /// Width over height, where the file gives one.
    pub aspect_ratio: Option<f32>,
}

impl Camera {
    /// A camera that frames the box `(min, max)` from its front (+Z side), looking down -Z.
    pub fn framing(min: Vec3, max: Vec3) -> Camera {
        let center = (min + max) * 0.5;
        let radius = ((max - min).length() * 0.5).max(1e-6);
        let yfov = 45f32.to_radians();
        let distance = radius / (yfov * 0.5).sin();
        Camera {
            name: "automatic framing".into(),
            position: center + Vec3::new(0.0, 0.0, distance),
            right: Vec3::X,
            up: Vec3::Y,
            forward: -Vec3::Z,
            yfov,
            aspect_ratio: None,
        }
    }
}
