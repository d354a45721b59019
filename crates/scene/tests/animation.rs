//! Camera animation: the camera follows its node's animated world transform, ancestors
//! included, with glTF's step, linear (slerp) and cubic-spline interpolation, each checked
//! against the formula worked by hand; other nodes' channels are warned about; bad keys are
//! refused naming the sampler.

use glam::{Quat, Vec3};
use radray_scene::{load_slice, Camera, Scene};
use radray_scenegen::{AnimTarget, CameraDef, ChannelDef, GltfBuilder, MaterialDef};
use serde_json::{json, Value};

/// A lit floor and a camera at (0, 1, 5) looking down -Z.
fn room() -> GltfBuilder {
    let mut b = GltfBuilder::new();
    let lamp = b.material(MaterialDef::emitter("lamp", [0.8; 3], [1.0; 3]));
    b.quads("floor", &[[[-1.0, 0.0, 1.0], [1.0, 0.0, 1.0], [1.0, 0.0, -1.0], [-1.0, 0.0, -1.0]]], Some(lamp));
    b.camera(CameraDef { name: "walker".into(), position: [0.0, 1.0, 5.0], forward: [0.0, 0.0, -1.0], up: [0.0, 1.0, 0.0], yfov: 0.8, aspect_ratio: 1.0 });
    b
}

fn load(b: &GltfBuilder) -> Scene {
    load_slice(&b.to_glb(), "walk.glb", None).unwrap()
}

fn load_edited(b: &GltfBuilder, edit: impl FnOnce(&mut Value)) -> Result<Scene, radray_scene::Error> {
    let (mut doc, bin) = b.to_json_and_bin();
    edit(&mut doc);
    load_slice(&radray_scenegen::glb_from_parts(&doc, &bin), "walk.glb", None)
}

fn camera(scene: &Scene) -> &Camera {
    &scene.cameras[0]
}

fn close(a: Vec3, b: Vec3, tol: f32) -> bool {
    (a - b).length() <= tol
}

fn channel(target: AnimTarget, path: &'static str, interpolation: &'static str, times: &[f32], values: &[f32]) -> ChannelDef {
    ChannelDef { target, path, interpolation, times: times.to_vec(), values: values.to_vec() }
}

#[test]
fn linear_translation_and_slerped_rotation_follow_the_keys() {
    let mut b = room();
    let yaw = |deg: f32| Quat::from_rotation_y(deg.to_radians()).to_array();
    // The second key's quaternion negated: the same rotation, which must turn the short way.
    let q1 = yaw(90.0).map(|c| -c);
    b.animate(
        "walk",
        vec![
            channel(AnimTarget::Camera(0), "translation", "LINEAR", &[1.0, 3.0], &[0.0, 1.0, 5.0, 4.0, 1.0, 1.0]),
            channel(AnimTarget::Camera(0), "rotation", "LINEAR", &[1.0, 3.0], &[yaw(0.0), q1].concat()),
        ],
    );
    let scene = load(&b);
    assert!(scene.warnings.is_empty(), "{:?}", scene.warnings);
    let cam = camera(&scene);
    let a = cam.animation.as_ref().expect("the camera is animated");
    assert_eq!((a.name.as_str(), a.start, a.end), ("walk", 1.0, 3.0));
    // Before the first key and after the last: the end keys.
    assert!(close(cam.at(0.0).position, Vec3::new(0.0, 1.0, 5.0), 1e-6));
    assert!(close(cam.at(9.0).position, Vec3::new(4.0, 1.0, 1.0), 1e-6));
    // A quarter of the way: a quarter of the translation, a quarter of the 90 degree turn.
    let q = cam.at(1.5);
    assert!(close(q.position, Vec3::new(1.0, 1.0, 4.0), 1e-5), "{:?}", q.position);
    let turned = Quat::from_rotation_y(22.5f32.to_radians()) * -Vec3::Z;
    assert!(close(q.forward, turned, 1e-5), "{:?} against {turned:?}", q.forward);
    assert!(close(q.up, Vec3::Y, 1e-5));
    assert!(q.right.dot(q.forward).abs() < 1e-5);
    // The rest pose (the node's own transform) is what a still shows.
    assert!(close(cam.position, Vec3::new(0.0, 1.0, 5.0), 1e-6));
}

#[test]
fn step_holds_each_key_until_the_next() {
    let mut b = room();
    b.animate("steps", vec![channel(AnimTarget::Camera(0), "translation", "STEP", &[0.0, 1.0, 2.0], &[0.0, 1.0, 5.0, 1.0, 1.0, 5.0, 2.0, 1.0, 5.0])]);
    let cam = load(&b).cameras[0].clone();
    for (t, x) in [(0.0, 0.0), (0.99, 0.0), (1.0, 1.0), (1.7, 1.0), (2.0, 2.0), (5.0, 2.0)] {
        assert!(close(cam.at(t).position, Vec3::new(x, 1.0, 5.0), 1e-6), "t = {t}: {:?}", cam.at(t).position);
    }
}

#[test]
fn a_cubic_spline_is_the_hermite_curve_of_its_tangents() {
    let mut b = room();
    // Keys at 0 and 2 s, x from 0 to 1, out-tangent 3 at the first key, in-tangent -1 at the
    // second (glTF: in-tangent, value, out-tangent for each key).
    let values = [[9.0, 0.0, 0.0], [0.0, 1.0, 5.0], [3.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [1.0, 1.0, 5.0], [9.0, 0.0, 0.0]].concat();
    b.animate("spline", vec![channel(AnimTarget::Camera(0), "translation", "CUBICSPLINE", &[0.0, 2.0], &values)]);
    let cam = load(&b).cameras[0].clone();
    for s in [0.0f32, 0.25, 0.5, 0.8, 1.0] {
        let dt = 2.0;
        let (s2, s3) = (s * s, s * s * s);
        let x = (2.0 * s3 - 3.0 * s2 + 1.0) * 0.0 + dt * (s3 - 2.0 * s2 + s) * 3.0 + (-2.0 * s3 + 3.0 * s2) * 1.0 + dt * (s3 - s2) * -1.0;
        let p = cam.at(s * dt).position;
        assert!(close(p, Vec3::new(x, 1.0, 5.0), 1e-5), "s = {s}: {p:?}, want x = {x}");
    }
    // The tangents bend the path: at the middle it is not the straight line's 0.5.
    assert!((cam.at(1.0).position.x - 0.5).abs() > 0.2);
}

#[test]
fn an_animated_ancestor_carries_the_camera() {
    let mut b = room();
    // The camera's node sits at (0, 0, 2) in a rig at (0, 1, 3); the rig turns 90 degrees
    // about Y and moves 2 along X over 1 s.
    b.rig_camera(0, [0.0, 1.0, 3.0]);
    let yaw = |deg: f32| Quat::from_rotation_y(deg.to_radians()).to_array();
    b.animate(
        "dolly",
        vec![
            channel(AnimTarget::Rig(0), "translation", "LINEAR", &[0.0, 1.0], &[0.0, 1.0, 3.0, 2.0, 1.0, 3.0]),
            channel(AnimTarget::Rig(0), "rotation", "LINEAR", &[0.0, 1.0], &[yaw(0.0), yaw(90.0)].concat()),
        ],
    );
    let scene = load(&b);
    assert!(scene.warnings.is_empty(), "{:?}", scene.warnings);
    let cam = camera(&scene);
    assert!(close(cam.position, Vec3::new(0.0, 1.0, 5.0), 1e-6), "rest pose unchanged by the rig: {:?}", cam.position);
    let end = cam.at(1.0);
    // The offset (0, 0, 2) turned 90 degrees about Y is (2, 0, 0); the rig is at (2, 1, 3).
    assert!(close(end.position, Vec3::new(4.0, 1.0, 3.0), 1e-5), "{:?}", end.position);
    assert!(close(end.forward, -Vec3::X, 1e-5), "{:?}", end.forward);
    let half = cam.at(0.5);
    let offset = Quat::from_rotation_y(45f32.to_radians()) * Vec3::new(0.0, 0.0, 2.0);
    assert!(close(half.position, Vec3::new(1.0, 1.0, 3.0) + offset, 1e-5), "{:?}", half.position);
}

#[test]
fn other_nodes_channels_are_warned_about_and_left_at_rest() {
    let mut b = room();
    b.animate("floor moves", vec![channel(AnimTarget::Mesh(0), "translation", "LINEAR", &[0.0, 1.0], &[0.0, 0.0, 0.0, 0.0, 5.0, 0.0])]);
    let scene = load(&b);
    assert!(camera(&scene).animation.is_none());
    assert_eq!(scene.warnings.len(), 1, "{:?}", scene.warnings);
    assert!(scene.warnings[0].contains("'floor'") && scene.warnings[0].contains("rest pose"), "{}", scene.warnings[0]);
    // The floor is where its rest pose puts it.
    assert!(scene.triangles.iter().all(|t| t.positions.iter().all(|p| p.y == 0.0)));
}

#[test]
fn bad_keys_are_refused_naming_the_sampler() {
    let mut b = room();
    b.animate("walk", vec![channel(AnimTarget::Camera(0), "translation", "LINEAR", &[0.0, 1.0], &[0.0, 1.0, 5.0, 4.0, 1.0, 1.0])]);
    // Times that go back.
    let (doc, mut bin) = b.to_json_and_bin();
    let input = doc["animations"][0]["samplers"][0]["input"].as_u64().unwrap() as usize;
    let view = doc["accessors"][input]["bufferView"].as_u64().unwrap() as usize;
    let at = doc["bufferViews"][view]["byteOffset"].as_u64().unwrap() as usize;
    bin[at + 4..at + 8].copy_from_slice(&(-1.0f32).to_le_bytes());
    let e = load_slice(&radray_scenegen::glb_from_parts(&doc, &bin), "walk.glb", None).unwrap_err().to_string();
    assert!(e.contains("animations[0] 'walk'") && e.contains("samplers[0]") && e.contains("must increase"), "{e}");
    // A cubic spline without its tangents.
    let e = load_edited(&b, |d| d["animations"][0]["samplers"][0]["interpolation"] = json!("CUBICSPLINE")).unwrap_err().to_string();
    assert!(e.contains("2 values for 2 keys") && e.contains("needs 6"), "{e}");
}
