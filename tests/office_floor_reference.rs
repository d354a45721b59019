//! The 106,600-triangle office floor (scenes/office-floor.glb: six rooms, round tables under
//! lamps, chairs, shelves of books, plants as tessellated spheres, twelve ceiling lights),
//! solved hierarchically by default and rendered with the final gather, against its Mitsuba 3
//! reference (reference/office-floor.exr, two runs combined, 4x4-block noise in its JSON).
//!
//! The target is within 6% on blocks: measured 4.66%, means 2.1 to 3.4% low (7.0% and 3
//! to 5% before the leaf gather). The direct light is right (the final gather's layer is within
//! 1% of a direct-only Mitsuba render in the mean) and what is left is in the hierarchy's
//! indirect light.
//!
//! The reference was made before the doorways' lintels and thresholds were turned to face the
//! right way (commit 4037d15): those quads are outside this camera's view, and radray's figure
//! against it did not move with the fix (5.3% before and after), though the light they bounce
//! into the view may differ a little. Rendering it again takes Mitsuba about 34 minutes on 2 cores
//! (reference/office-floor.json); until then the bound is on today's figure against it.

mod common;

use glam::Vec3;
use radray_image::metrics::compare;
use radray_trace::RenderSettings;

#[test]
fn office_floor_matches_mitsuba_reference_within_six_percent() {
    let scene = radray_scene::load(&common::repo_path("scenes/office-floor.glb")).expect("scenes/office-floor.glb");
    let reference = radray_image::exr_io::read_layer(&common::repo_path("reference/office-floor.exr"), "").expect("reference/office-floor.exr");
    let (frame, solution) = common::render(&scene, &radray_radiosity::Settings::default(), 256, 256, &RenderSettings::default());
    assert_eq!(solution.stats.strategy, "hierarchy");
    // Every block but those holding a pixel whose camera path meets a lamp (chosen by
    // geometry, not brightness); those pixels are judged by their summed radiance.
    let mask: Vec<bool> = frame.emitter_seen.iter().map(|e| !e).collect();
    let lamps = common::emitter_ratio(&frame, &reference);
    println!("office floor: the lamps' pixels' summed radiance ratio {lamps:?}");
    // Measured 0.9983 (the lamps seen directly; 0.9972 while hierarchy links whose rays all fell
    // behind their receiver points were taken as wholly seen).
    common::bound::exact("office floor: the lamps' pixels", (lamps - Vec3::ONE).abs().max_element() as f64, 1.72e-3);
    let blocks = compare(&frame.combined, &reference, 4, Some(&mask)).unwrap();
    println!("office floor: relative RMSE {:.4} on {} blocks, mean ratio {:?}, {} links, {} leaves", blocks.relative_rmse_all, blocks.compared, blocks.mean_ratio, solution.stats.links, solution.leaves().len());
    // Measured: 4.66% with means 0.966, 0.972 and 0.979 (blocks that see the lamps themselves left
    // out; 5.4% and the same means while link pairs no ray could test were taken as wholly
    // seen; 5.3% and 0.971 to 0.984 before small receivers gathered by rays, 5.7% and 0.962 to
    // 0.978 with a gathering ray's hit taken at nodes as large as a quarter of its distance
    // instead of a tenth).
    common::bound::exact("office floor: blocks", blocks.relative_rmse_all as f64, 0.0466);
    common::bound::exact("office floor: means", (blocks.mean_ratio - Vec3::ONE).abs().max_element() as f64, 0.0337);
}
