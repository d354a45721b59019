//! The Cornell box at default settings against the independent Mitsuba 3 path-traced reference
//! in reference/ (made by reference/mitsuba_reference.py; see reference/README.md).
//!
//! Measured as the issue says: relative RMSE (RMSE over the reference's mean) on 4x4-pixel block
//! averages, so the reference's own noise does not count, over blocks that see no emitter; the
//! directly seen emitter's pixels judged on their own by their summed radiance; and each
//! channel's image mean. On failure the images and a difference picture are written out.

mod common;

use glam::Vec3;
use radray_image::metrics::{compare, difference_image};
use radray_trace::RenderSettings;

#[test]
fn cornell_box_matches_mitsuba_reference() {
    let scene = common::scene_from(&radray_scenegen::scenes::cornell(), "cornell.glb");
    let reference = radray_image::exr_io::read_layer(&common::repo_path("reference/cornell.exr"), "").expect("reference/cornell.exr");
    let settings = radray_radiosity::Settings::default();
    let (frame, _) = common::render(&scene, &settings, 256, 256, &RenderSettings::default());
    let image = &frame.combined;

    let mask: Vec<bool> = frame.emitter.iter().map(|e| !e).collect();
    let diffuse = compare(image, &reference, 4, Some(&mask)).unwrap();
    let whole = compare(image, &reference, 1, None).unwrap();
    let sum = |img: &radray_image::Image| -> Vec3 { img.pixels.iter().zip(&frame.emitter).filter(|(_, e)| **e).map(|(p, _)| *p).sum() };
    let emitter_ratio = sum(image) / sum(&reference);
    println!("diffuse blocks: relative RMSE {:.4} (per channel {:?}), mean ratio {:?}, {} blocks", diffuse.relative_rmse_all, diffuse.relative_rmse, diffuse.mean_ratio, diffuse.compared);
    println!("whole image mean ratio {:?}; emitter pixels {} summed radiance ratio {:?}", whole.mean_ratio, frame.emitter.iter().filter(|e| **e).count(), emitter_ratio);

    let ok = diffuse.relative_rmse_all <= 0.05
        && (whole.mean_ratio - Vec3::ONE).abs().max_element() <= 0.02
        && (emitter_ratio - Vec3::ONE).abs().max_element() <= 0.03;
    if !ok {
        let dir = common::scratch("cornell_reference_failure");
        radray_image::png::write(&dir.join("radray.png"), image, 1.0).unwrap();
        radray_image::png::write(&dir.join("reference.png"), &reference, 1.0).unwrap();
        radray_image::png::write(&dir.join("difference.png"), &difference_image(image, &reference, 0.05), 1.0).unwrap();
        panic!("Cornell box differs from the reference beyond tolerance; images in {}", dir.display());
    }
}
