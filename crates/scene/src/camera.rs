//! A perspective camera from glTF: a pinhole looking down its node's local -Z.

use glam::{Mat4, Vec3};

use crate::animation::CameraAnimation;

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
    /// How the camera moves, where an animation moves its node or an ancestor; the fields
    /// above are the rest pose, and [`Camera::at`] poses it at a time.
    pub animation: Option<std::sync::Arc<CameraAnimation>>,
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
            animation: None,
        }
    }

    /// The camera of a node whose world transform is `world`: at its origin, looking down its
    /// local -Z with +Y up (orthonormalised, so a scaled or sheared node still gives a frame).
    pub fn from_world(name: String, world: Mat4, yfov: f32, aspect_ratio: Option<f32>) -> Camera {
        let position = world.transform_point3(Vec3::ZERO);
        let forward = world.transform_vector3(-Vec3::Z).normalize();
        let up_hint = world.transform_vector3(Vec3::Y);
        let right = forward.cross(up_hint).normalize();
        let up = right.cross(forward);
        Camera { name, position, right, up, forward, yfov, aspect_ratio, animation: None }
    }
}
