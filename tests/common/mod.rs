//! Helpers shared by the end-to-end tests: scenes from the generator, solved and rendered through
//! the library crates exactly as the `radray` binary does.

#![allow(dead_code)]

pub mod bound;

use std::path::PathBuf;

use radray_accel::Accel;
use radray_radiosity::{RadiositySolution, Settings};
use radray_scene::Scene;
use radray_trace::{Frame, RenderSettings, View};

pub fn scene_from(builder: &radray_scenegen::GltfBuilder, name: &str) -> Scene {
    radray_scene::load_slice(&builder.to_glb(), name, None).expect("generated scenes load")
}

pub fn accel_for(scene: &Scene) -> Accel {
    radray_radiosity::accel_for(scene)
}

pub fn solve(scene: &Scene, settings: &Settings) -> (RadiositySolution, Accel) {
    let accel = accel_for(scene);
    let solution = radray_radiosity::solve(scene, &accel, settings, &radray_radiosity::NoProgress).expect("solve");
    (solution, accel)
}

pub fn render(scene: &Scene, settings: &Settings, width: usize, height: usize, render: &RenderSettings) -> (Frame, RadiositySolution) {
    let (solution, accel) = solve(scene, settings);
    let view = View::new(&scene.cameras[0], width, height);
    let frame = radray_trace::render(scene, &accel, &solution, &view, render, &radray_radiosity::NoProgress);
    (frame, solution)
}

pub fn repo_path(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(rel)
}

/// A fresh, empty folder under the target directory for a test's files.
pub fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The summed radiance of `frame`'s pixels that show an emitter (chosen by geometry:
/// `Frame::emitter_seen`) against the reference's over the same pixels. A view that shows no
/// emitter fails here: a check of the emitters' pixels needs some to judge.
pub fn emitter_ratio(frame: &Frame, reference: &radray_image::Image) -> glam::Vec3 {
    radray_image::metrics::summed_ratio(&frame.combined, reference, &frame.emitter_seen).expect("the view shows an emitter (a pixel of Frame::emitter_seen) with light in the reference")
}

/// The surface the ray through the centre of pixel (x, y) meets first: its name and the point.
#[allow(dead_code)]
pub fn first_surface(scene: &Scene, accel: &Accel, view: &View, x: usize, y: usize) -> Option<(String, glam::Vec3)> {
    let dir = view.direction(x as f32 + 0.5, y as f32 + 0.5);
    let hit = accel.intersect(view.position, dir, f32::INFINITY, |_| true)?;
    let tri = &scene.triangles[hit.triangle as usize];
    Some((scene.surfaces[tri.surface as usize].name.clone(), view.position + dir * hit.t))
}

/// A tool from Debian's packages. A test that needs one is built `#[ignore]` where it is
/// missing (build.rs), so this fails only where the test was asked for anyway: with
/// `RADRAY_REQUIRE_TOOLS` (CI) or `--include-ignored`.
pub fn tool(name: &str) -> PathBuf {
    let found = std::env::var_os("PATH").and_then(|paths| std::env::split_paths(&paths).map(|d| d.join(name)).find(|p| p.is_file()));
    found.unwrap_or_else(|| panic!("{name} is not installed (apt-get install openimageio-tools blender python3-numpy), and this test needs it"))
}
