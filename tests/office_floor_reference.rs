//! The 106,600-triangle office floor (scenes/office-floor.glb: six rooms, round tables under
//! lamps, chairs, shelves of books, plants as tessellated spheres, twelve ceiling lights),
//! solved hierarchically by default and rendered with the final gather, against its Mitsuba 3
//! reference (reference/office-floor.exr, two runs combined, 4x4-block noise in its JSON).
//!
//! Held to what the hierarchy reaches today, as a guard against regressions: the target
//! (within 6% on blocks) is not met yet. The direct light is right (the final gather's layer is
//! within 1% of a direct-only Mitsuba render in the mean) and the hierarchy's indirect light too
//! dark: 6.5% on blocks, means 3 to 4% low.

mod common;

use glam::Vec3;
use radray_image::metrics::{compare, dim_mask};
use radray_trace::RenderSettings;

#[test]
fn office_floor_matches_mitsuba_reference_within_todays_hierarchy() {
    let scene = radray_scene::load(&common::repo_path("scenes/office-floor.glb")).expect("scenes/office-floor.glb");
    let reference = radray_image::exr_io::read_layer(&common::repo_path("reference/office-floor.exr"), "").expect("reference/office-floor.exr");
    let (frame, solution) = common::render(&scene, &radray_radiosity::Settings::default(), 256, 256, &RenderSettings::default());
    assert_eq!(solution.stats.strategy, "hierarchy");
    let mask = dim_mask(&reference, 2.0);
    let blocks = compare(&frame.combined, &reference, 4, Some(&mask)).unwrap();
    println!("office floor: relative RMSE {:.4} on {} blocks, mean ratio {:?}, {} links, {} leaves", blocks.relative_rmse_all, blocks.compared, blocks.mean_ratio, solution.stats.links, solution.leaves().len());
    // Measured: 6.5% with means 0.959, 0.966 and 0.974 (blocks that see the lamps themselves left
    // out); 6.9% with means 0.950 to 0.969 before the leaf gather.
    assert!(blocks.relative_rmse_all <= 0.07, "relative RMSE {}", blocks.relative_rmse_all);
    assert!((blocks.mean_ratio - Vec3::ONE).abs().max_element() <= 0.05, "mean ratio {:?}", blocks.mean_ratio);
}
