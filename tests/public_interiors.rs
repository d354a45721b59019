//! Issue 32's public interiors: two rooms from Benedikt Bitterli's Rendering Resources,
//! converted to glTF by the scene contract (scenes/living-room.glb, 'The Grey & White Room' by
//! Wig42; scenes/classroom.glb, 'Japanese Classroom' by NovaZeeke; both CC-BY 3.0, licences
//! beside them), rendered at radray's defaults (256x256, the hierarchy, the final gather, pass
//! two) against independent Mitsuba 3 references of the same files (reference/NAME.exr; their
//! samples and noise in the JSON beside). Judged on 4x4 blocks outside the pixels that show an
//! emitter (the sky box through the windows; `Frame::emitter_seen`), and on the means there.
//!
//! Both take about 9 minutes and 2 GB on 2 cores (measured 519 s together on a shared machine), more than CI can spare:
//! `cargo test --release --test public_interiors -- --ignored --nocapture`.

mod common;

use glam::Vec3;
use radray_image::metrics::compare;
use radray_trace::RenderSettings;

/// Renders scenes/NAME.glb at defaults and judges its relative RMSE on 4x4 blocks outside the
/// emitters' pixels, and the worst channel's mean ratio's distance from 1 there, by the bounds
/// set from `measured` (tests/common/bound.rs; the references are committed images, so their
/// noise is in the measured figures).
fn within_reference(name: &str, measured_blocks: f64, measured_means: f64) {
    let scene = radray_scene::load(&common::repo_path(&format!("scenes/{name}.glb"))).expect("the scene");
    let reference = radray_image::exr_io::read_layer(&common::repo_path(&format!("reference/{name}.exr")), "").expect("its reference");
    let (frame, solution) = common::render(&scene, &radray_radiosity::Settings::default(), 256, 256, &RenderSettings::default());
    let not_emitter: Vec<bool> = frame.emitter_seen.iter().map(|e| !e).collect();
    let blocks = compare(&frame.combined, &reference, 4, Some(&not_emitter)).unwrap();
    println!(
        "{name}: relative RMSE {:.4} on {} blocks, mean ratio {:?}; strategy {}, {} links",
        blocks.relative_rmse_all, blocks.compared, blocks.mean_ratio, solution.stats.strategy, solution.stats.links
    );
    if std::env::var_os("RADRAY_KEEP_IMAGES").is_some() {
        let dir = common::scratch("public_interiors");
        radray_image::png::write(&dir.join(format!("{name}.png")), &frame.combined, 0.3).unwrap();
    }
    common::bound::check(&format!("{name}: blocks"), blocks.relative_rmse_all as f64, measured_blocks, 0.0, common::bound::MARGIN);
    common::bound::check(&format!("{name}: means"), (blocks.mean_ratio - Vec3::ONE).abs().max_element() as f64, measured_means, 0.0, common::bound::MARGIN);
}

/// 'The Grey & White Room' under its sky box (143,000 triangles, 159,641 after the pierced
/// ones are split: sofas of ten thousand triangles, a mirror, a fireplace's glass, glossy
/// metal, a masked plant).
#[test]
#[ignore = "about 4.5 minutes and 2 GB on 2 cores: cargo test --release --test public_interiors -- --ignored"]
fn living_room_against_its_reference() {
    within_reference("living-room", LIVING_BLOCKS, LIVING_MEANS);
}

/// 'Japanese Classroom' lit by a sun through its open windows and a sky box, on a 221 m ground
/// plane (104,000 triangles).
#[test]
#[ignore = "about 2.5 minutes on 2 cores: cargo test --release --test public_interiors -- --ignored"]
fn classroom_against_its_reference() {
    within_reference("classroom", CLASSROOM_BLOCKS, CLASSROOM_MEANS);
}

// Measured at 256x256: 13.43% on blocks, means 0.996 / 0.996 / 0.999 outside the sky's pixels
// since every solve stops by the change in the scattered light, not in all of B with the sky's
// emission (its solve had stopped after 9 sweeps of a slow mode falling at 0.98 a sweep; now 35
// with Aitken's extrapolation); 13.55% and 0.989 / 0.990 / 0.993 since floors are cut along
// the feet of what stands on them (12.99% and 0.989 / 0.995 / 1.000
// before; 13.05% and 0.984 / 0.991 / 0.995 before the display stopped averaging across pierced
// cuts),
// since the hierarchy's link rays go to the part of a source in front of their receiver point
// (a pair whose rays all fell behind, as a sky box straddles every face's horizon, was taken as
// wholly seen: 39.7% and 1.249 / 1.185 / 1.155, the ceiling three times too bright in its
// indirect light) and clusters send what their faces turned towards a receiver give. Within
// issue 32's 3% on the means, not yet its 8% on blocks. Those are not the final gather's noise,
// as was thought: with 64 shadow rays a hit instead of 16 they do not change (`--direct-rays
// 64`, 9.5 minutes); their cause is open.
const LIVING_BLOCKS: f64 = 0.1343;
const LIVING_MEANS: f64 = 3.95e-3;
// Measured at 256x256: 22.6% on blocks, means 0.881 / 0.998 / 1.145 (still too little of the
// warm sun, too much of the blue sky, in the indirect light: the direct light agrees with
// Mitsuba's to 0.5%). Not issue 32's 8% and 3%: a known limitation, warned of
// (`scale_warning`). It was 33.3% and 0.811 / 1.051 / 1.408 until the hierarchy solved a room
// small in its scene at the room's own scale (`radray_radiosity::scope`: 28.7% and 0.921 /
// 1.058 / 1.229) and every solve stopped by the change in the scattered light, not in all of B
// with the sky's emission (22.6%); 34.9% before floors were cut along the feet of what stands
// on them. Bounded near what is measured so that it cannot get worse unseen.
const CLASSROOM_BLOCKS: f64 = 0.2259;
const CLASSROOM_MEANS: f64 = 0.1448;
