//! Issue 13's large room with everything: scenes/office-extended.glb (51,666 triangles: three
//! rooms of shelves and plants; in the middle one a window with a thin pane and the sky outside,
//! a wall mirror, a glass sphere on the desk and a free-standing translucent screen), solved by
//! the hierarchy at default quality (`auto` picks it) and rendered with the final gather,
//! against its Mitsuba 3 reference (reference/office-extended.exr; its noise in the JSON).
//!
//! Judged on 4x4 blocks outside those that show an emitter (the ceiling lights, and the sky
//! through the pane; `Frame::emitter_seen`, by geometry), and on the summed radiance of the
//! pixels that do.

mod common;

use glam::Vec3;
use radray_image::metrics::compare;
use radray_trace::RenderSettings;

#[test]
#[ignore = "about 2 minutes on 2 cores, more than CI's 20 minutes can spare beside the rest: cargo test --release --test office_extended_reference -- --ignored"]
fn office_with_every_extended_effect_matches_mitsuba_reference() {
    let scene = radray_scene::load(&common::repo_path("scenes/office-extended.glb")).expect("scenes/office-extended.glb");
    let reference = radray_image::exr_io::read_layer(&common::repo_path("reference/office-extended.exr"), "").expect("reference/office-extended.exr");
    let (frame, solution) = common::render(&scene, &radray_radiosity::Settings::default(), 256, 256, &RenderSettings { raytrace: false, ..RenderSettings::default() });
    assert_eq!(solution.stats.strategy, "hierarchy", "auto picks the hierarchy at this size");
    for effect in ["diffuse transmission: on", "window form factors: on", "mirror images: on", "ray-cast extended form factors: on (glass_sphere"] {
        assert!(solution.stats.plan.iter().any(|l| l.starts_with(effect)), "{effect}: {:?}", solution.stats.plan);
    }
    let not_emitter: Vec<bool> = frame.emitter_seen.iter().map(|e| !e).collect();
    let blocks = compare(&frame.combined, &reference, 4, Some(&not_emitter)).unwrap();
    let seen = |img: &radray_image::Image| -> Vec3 { img.pixels.iter().zip(&frame.emitter_seen).filter(|(_, e)| **e).map(|(p, _)| *p).sum() };
    let bright = seen(&frame.combined) / seen(&reference);
    println!(
        "office with every effect: relative RMSE {:.4} on {} blocks, mean ratio {:?}; the emitters' pixels ({}): summed radiance ratio {bright:?}; {} links, {} leaves",
        blocks.relative_rmse_all,
        blocks.compared,
        blocks.mean_ratio,
        frame.emitter_seen.iter().filter(|e| **e).count(),
        solution.stats.links,
        solution.leaves().len()
    );
    if std::env::var_os("RADRAY_KEEP_IMAGES").is_some() {
        let dir = common::scratch("office_extended");
        radray_image::png::write(&dir.join("radray.png"), &frame.combined, 1.0).unwrap();
    }
    // Issue 13's target is 8% on blocks: measured 5.2%, means 0.978, 0.984 and 0.991, the
    // emitters' pixels 0.9997 (the reference's own noise is 0.76%; 8.3% before the hierarchy's
    // leaf gather, 6.9% before its gradient splits). Much of what is left is grain: the final gather's shadow rays to the sky
    // mostly hit the wall around the window (the sky is sampled by its area, not through the
    // opening), which leaves the ceiling and the floor grainy.
    assert!(blocks.relative_rmse_all <= 0.08, "relative RMSE {}", blocks.relative_rmse_all);
    assert!((blocks.mean_ratio - Vec3::ONE).abs().max_element() <= 0.03, "mean ratio {:?}", blocks.mean_ratio);
    assert!((bright - Vec3::ONE).abs().max_element() <= 0.03, "the emitters' pixels {bright:?}");
}
