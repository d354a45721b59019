//! The ~15k-triangle office (scenes/office.glb, solved hierarchically by default) against its
//! Mitsuba 3 references, one per camera: `corner` (reference/office.exr, 8192 spp, 4x4-block
//! noise 0.37%), `along` and `last_room` (reference/office-along.exr and
//! reference/office-last_room.exr, 8192 spp each). One solve serves the three views, as a
//! walk-through does.
//!
//! The target is within 5% on blocks with the channel means within 2%; measured 4.0%,
//! 2.3% and 1.9% on the three views, means within 1% (3.1%, 2.5% and 1.7% before small
//! receivers gathered by rays, which the public interiors need to finish at all: the books'
//! light is now Monte Carlo's; 4.9%, 4.2% and 2.8% before the leaf gather). Each view is held a little above its figure, as a guard against regressions. With the final gather (what `radray render` does
//! after a hierarchical solve) the direct light is exact (its layer matches a direct-only
//! Mitsuba render within 0.03% in the mean), and what is left is in the hierarchy's indirect
//! light.

mod common;

use glam::Vec3;
use radray_image::metrics::{compare, difference_image};
use radray_trace::RenderSettings;

/// Each view with what it measured when its bounds were set (tests/common/bound.rs): relative
/// RMSE on 4x4 blocks, and the worst channel's mean ratio's distance from 1 (corner 3.71% and
/// 0.0109, along 2.29% and 0.0053, last room 1.95% and 0.0080, since the hierarchy's link rays
/// go to the part of a source in front of their receiver point and a pair none could test
/// carries nothing: 2.27/0.0031 and 1.70/0.0060 while such pairs were taken as wholly seen, a
/// leak through closed rooms; with the final gather's old ratio estimator, 3.98/0.0082,
/// 2.27/0.0030, 1.91/0.0055).
const VIEWS: [(&str, &str, f64, f64); 3] = [("corner", "reference/office.exr", 0.0371, 1.09e-2), ("along", "reference/office-along.exr", 0.0229, 5.3e-3), ("last_room", "reference/office-last_room.exr", 0.0195, 8.0e-3)];

#[test]
fn office_matches_mitsuba_references_within_five_percent() {
    let scene = radray_scene::load(&common::repo_path("scenes/office.glb")).expect("scenes/office.glb");
    let settings = radray_radiosity::Settings::default();
    let (solution, accel) = common::solve(&scene, &settings);
    assert_eq!(solution.stats.strategy, "hierarchy", "auto solves a 15k-triangle diffuse office hierarchically");
    let mut failed = Vec::new();
    for (name, file, measured_blocks, measured_mean) in VIEWS {
        let camera = scene.cameras.iter().find(|c| c.name == name).unwrap_or_else(|| panic!("scenes/office.glb has no camera '{name}'"));
        let reference = radray_image::exr_io::read_layer(&common::repo_path(file), "").unwrap_or_else(|e| panic!("{file}: {e}"));
        let view = radray_trace::View::new(camera, 256, 256);
        let render = |final_gather: bool| radray_trace::render(&scene, &accel, &solution, &view, &RenderSettings { final_gather, ..RenderSettings::default() }, &radray_radiosity::NoProgress);
        let (frame, without) = (render(true), render(false));
        // No view shows a lamp (asserted, so that a view changed to show one gets its lamps'
        // pixels judged, as the office floor's are): every block counts.
        assert!(!frame.emitter_seen.iter().any(|e| *e), "office '{name}' shows a lamp: judge its pixels by their summed radiance (common::emitter_ratio)");
        let mask: Vec<bool> = frame.emitter_seen.iter().map(|e| !e).collect();
        let blocks = compare(&frame.combined, &reference, 4, Some(&mask)).unwrap();
        let plain = compare(&without.combined, &reference, 4, Some(&mask)).unwrap();
        println!("office '{name}' with the final gather: relative RMSE {:.4} on {} blocks, mean ratio {:?}, {} links", blocks.relative_rmse_all, blocks.compared, blocks.mean_ratio, solution.stats.links);
        println!("office '{name}' without it: relative RMSE {:.4}, mean ratio {:?}", plain.relative_rmse_all, plain.mean_ratio);
        assert!(blocks.relative_rmse_all < plain.relative_rmse_all, "the final gather must make the office's '{name}' view better, not worse");
        let (max_blocks, max_mean) = (common::bound::of(measured_blocks, 0.0, common::bound::MARGIN), common::bound::of(measured_mean, 0.0, common::bound::MARGIN));
        let (today, today_mean) = (blocks.relative_rmse_all as f64, (blocks.mean_ratio - Vec3::ONE).abs().max_element() as f64);
        common::bound::report(&format!("office '{name}': blocks"), today, measured_blocks, max_blocks);
        common::bound::report(&format!("office '{name}': means"), today_mean, measured_mean, max_mean);
        if today > max_blocks || today_mean > max_mean {
            let dir = common::scratch(&format!("office_reference_failure_{name}"));
            radray_image::png::write(&dir.join("radray.png"), &frame.combined, 1.0).unwrap();
            radray_image::png::write(&dir.join("reference.png"), &reference, 1.0).unwrap();
            radray_image::png::write(&dir.join("difference.png"), &difference_image(&frame.combined, &reference, 0.05), 1.0).unwrap();
            failed.push(format!("'{name}': {:.4} on blocks (at most {max_blocks}), means {:?} (within {max_mean}); images in {}", blocks.relative_rmse_all, blocks.mean_ratio, dir.display()));
        }
    }
    assert!(failed.is_empty(), "the office differs from its references beyond tolerance: {}", failed.join("; "));
}
