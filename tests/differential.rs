//! The differential harness's failures, reduced and kept (issue 32): each a small room of
//! `radray-scenegen random SEED` with the fewest features that showed the fault, committed as
//! `scenes/differential/NAME.glb` with its Mitsuba reference `reference/differential/NAME.exr`
//! (128x128, 4096 samples a pixel, `reference/mitsuba_reference.py`, its JSON beside it),
//! rendered here at radray's defaults and judged on 4x4 blocks outside the pixels that show an
//! emitter (radray's own `emitter_seen`), and by the worst channel's mean ratio. Bounds are the
//! figures measured when each was set, with tests/common/bound.rs's margin (the reference's
//! noise, printed beside them, is in those figures).

mod common;

use radray_radiosity::Settings;
use radray_trace::RenderSettings;

/// A reduced case: its file name, the seed and features that build it, what it found, and
/// what it measured when its bounds were set (blocks, the worst mean's distance from 1).
struct Case {
    name: &'static str,
    seed: u64,
    features: &'static [&'static str],
    blocks: f64,
    means: f64,
}

const CASES: [Case; 6] = [
    // A room lit only by an emitter outside a glazed window. The final gather scaled each
    // emitter's exact unoccluded light by the ratio of its kernel-weighted rays that got
    // through, which at a pixel sample's 2 rays is biased where visibility and the kernel vary
    // together (the window's frame): 5-7% too dark in the mean. Now unbiased.
    Case { name: "window-pane", seed: 26, features: &["window_emitter", "pane"], blocks: 0.0644, means: 7.72e-3 },
    // A lit basement whose ceiling is the floor again, wound the other way: one sheet. Built
    // before with a second, one-sided material, the floor was ambiguous by SCENES.md and the
    // reference showed each face at random (the floor half black); radray shows the floor.
    Case { name: "pierced-floor", seed: 35, features: &["pierce", "ceiling_lamp"], blocks: 0.0106, means: 5.76e-3 },
    // The sun through a grille's alpha mask. Mitsuba's shadow rays stop at masks, so the
    // reference lit nothing through the holes (10.6 times off in a larger room); its path
    // tracer now sees the sun as a far disk wherever the scene has a mask.
    Case { name: "sun-mask", seed: 29, features: &["sun", "mask"], blocks: 0.0911, means: 1.36e-3 },
    // Table legs through a floor, seen from the basement below, the room above lit through a
    // window. The legs' faces are cut at the floor, but the display averaged the radiosity at
    // the cut's vertices with the part above, so the stubs below were 2.5-3.6 times too bright
    // (seed 48: 58% on blocks, seed 2: 80%). Vertices on a cut are shared no more (7.0%
    // then; 5.0% once the elements' corners along a cut were not shared either).
    Case { name: "pierced-legs", seed: 48, features: &["pierce", "window_emitter"], blocks: 0.0501, means: 7.21e-3 },
    // A shelf through a partition modelled twice (two coincident double-sided quads), lit by
    // an emitter facing away: a known limitation, kept so that it cannot get worse unseen.
    // Patch and element is dark here (at 128x128: 11.3% on blocks, means 0.955; at 256x256
    // against 256 samples: means 0.956, where one partition gives 1.02, and without the shelf
    // or the duplicate 2.3% on blocks); the hierarchy gives 1.013, and halving the patch and
    // element sizes 0.987: pass one's patches are coarse where the shelf pierces the doubled
    // sheet.
    Case { name: "doubled-partition-shelf", seed: 46, features: &["duplicate_partition", "shelf_through_wall", "emitter_away"], blocks: 0.1126, means: 4.54e-2 },
    // A room on a sunlit ground, its floor the middle of the ground's one quad (as the public
    // classroom's is). Pass one's floor patches ran under the walls, and the sunlit ground
    // outside lit the room inside: 80.1% on blocks, means 1.74. The floor is now cut along
    // the feet of the faces standing on it: 11.0%, means 1.029. What is left is smooth: the
    // room is a tenth of the scene's diagonal, and patch and element sizes are shares of it.
    Case { name: "sunlit-ground", seed: 301, features: &["ground"], blocks: 0.1104, means: 2.95e-2 },
];

#[test]
fn reduced_cases_match_their_mitsuba_references() {
    for case in &CASES {
        let built = radray_scenegen::random::scene_with(case.seed, case.features);
        let glb = built.builder.to_glb();
        let file = format!("scenes/differential/{}.glb", case.name);
        assert!(std::fs::read(common::repo_path(&file)).unwrap() == glb, "{file} is not the scene radray-scenegen builds (random {} {}): make it again, and its reference", case.seed, case.features.join(","));
        let scene = common::scene_from(&built.builder, &format!("{}.glb", case.name));
        let reference = radray_image::exr_io::read_layer(&common::repo_path(&format!("reference/differential/{}.exr", case.name)), "").expect("the reference");
        let meta: serde_json::Value = serde_json::from_slice(&std::fs::read(common::repo_path(&format!("reference/differential/{}.json", case.name))).unwrap()).unwrap();
        let noise = meta["noise_4x4_relative_rmse"].as_f64().expect("the reference's noise");
        let (frame, _) = common::render(&scene, &Settings::default(), reference.width, reference.height, &RenderSettings::default());
        radray_image::png::write(&common::scratch("differential").join(format!("{}.png", case.name)), &frame.combined, 1.0).unwrap();
        let outside: Vec<bool> = frame.emitter_seen.iter().map(|e| !e).collect();
        let c = radray_image::metrics::compare(&frame.combined, &reference, 4, Some(&outside)).unwrap();
        let means = (c.mean_ratio - glam::Vec3::ONE).abs().max_element() as f64;
        println!("{}: relative RMSE {:.4} on {} blocks (the reference's noise {noise:.4}), mean ratio {:?}", case.name, c.relative_rmse_all, c.compared, c.mean_ratio);
        assert!(c.compared > 500, "{}: {} blocks", case.name, c.compared);
        // A committed reference: its noise is in the measured figures already.
        common::bound::exact(&format!("{}: blocks", case.name), c.relative_rmse_all as f64, case.blocks);
        common::bound::exact(&format!("{}: means", case.name), means, case.means);
    }
}
