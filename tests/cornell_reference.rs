//! The Cornell box at default settings against the independent Mitsuba 3 path-traced reference
//! in reference/ (made by reference/mitsuba_reference.py; see reference/README.md).
//!
//! Measured as the issue says: relative RMSE (RMSE over the reference's mean) on 4x4-pixel block
//! averages, so the reference's own noise does not count, over blocks that see no emitter; the
//! directly seen emitter's pixels judged on their own by their summed radiance; and each
//! channel's image mean. On failure the images and a difference picture are written out.
//!
//! Each figure is held to what it measured (tests/common/bound.rs: the figure plus a quarter;
//! a committed reference's noise is already in the figure, since the reference is the same
//! every run), so that a change that doubles an error fails. The issues' targets, looser, are
//! named beside them.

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

    // Measured: 2.14% on blocks, the means within 5.9e-4 (target: 5%, 2%); the light's
    // pixels within 3.1e-4. 3.16% and 0.991 to 0.996 before Gauss-Seidel's stopping rule
    // measured the change against the scattered power (it stopped a few sweeps short).
    let off = |v: Vec3| (v - Vec3::ONE).abs().max_element() as f64;
    let ok = diffuse.relative_rmse_all as f64 <= common::bound::of(0.0214, 0.0, common::bound::MARGIN)
        && off(whole.mean_ratio) <= common::bound::of(5.9e-4, 0.0, common::bound::MARGIN)
        && off(emitter_ratio) <= common::bound::of(3.1e-4, 0.0, common::bound::MARGIN);
    for (what, today, measured) in [("blocks", diffuse.relative_rmse_all as f64, 0.0214), ("means", off(whole.mean_ratio), 5.9e-4), ("the light's pixels", off(emitter_ratio), 3.1e-4)] {
        common::bound::report(&format!("the Cornell box: {what}"), today, measured, common::bound::of(measured, 0.0, common::bound::MARGIN));
    }
    if !ok {
        let dir = common::scratch("cornell_reference_failure");
        radray_image::png::write(&dir.join("radray.png"), image, 1.0).unwrap();
        radray_image::png::write(&dir.join("reference.png"), &reference, 1.0).unwrap();
        radray_image::png::write(&dir.join("difference.png"), &difference_image(image, &reference, 0.05), 1.0).unwrap();
        panic!("Cornell box differs from the reference beyond tolerance; images in {}", dir.display());
    }
}

/// The Cornell box's figure is not one seed's luck: with `--seed` 1 to 3 (both passes' random
/// numbers), the error on the blocks outside the emitter stays within the 5% and within
/// half a point of seed 0's (measured 3.16% at seed 0, 3.21 to 3.27% at seeds 1 to 3), while the
/// solutions do differ.
#[test]
fn the_cornell_figure_holds_at_other_seeds() {
    let scene = common::scene_from(&radray_scenegen::scenes::cornell(), "cornell.glb");
    let reference = radray_image::exr_io::read_layer(&common::repo_path("reference/cornell.exr"), "").expect("reference/cornell.exr");
    let measure = |seed: u64| {
        let settings = radray_radiosity::Settings { seed, ..radray_radiosity::Settings::default() };
        let (frame, solution) = common::render(&scene, &settings, 256, 256, &RenderSettings { seed, ..RenderSettings::default() });
        let mask: Vec<bool> = frame.emitter.iter().map(|e| !e).collect();
        (compare(&frame.combined, &reference, 4, Some(&mask)).unwrap().relative_rmse_all, solution)
    };
    let (base, first) = measure(0);
    for seed in 1..4 {
        let (e, solution) = measure(seed);
        println!("seed {seed}: relative RMSE {e:.4} on blocks outside the emitter (seed 0: {base:.4})");
        common::bound::exact(&format!("the Cornell box at seed {seed}: blocks"), e as f64, 0.0327);
        assert!((e - base).abs() <= 0.005, "seed {seed}: {e} against {base}");
        assert!(solution.radiosity() != first.radiosity(), "seed {seed} drew other random numbers");
    }
}

/// The metrics of issues 3 and 4 for a scene with specular surfaces against its Mitsuba
/// reference: the `combined` layer over all non-emitter blocks, and pass one's `radiosity`
/// layer over the blocks whose every pixel first hits a diffuse surface.
struct SpecularMeasure {
    /// Over every block, the ones that see emitters through glass included.
    all_rmse: f32,
    /// Summed radiance over the pixels that show an emitter (directly or through specular
    /// surfaces, `Frame::emitter_seen`), radray over reference.
    /// The summed radiance ratio of the pixels that show an emitter; `None` where none does (a
    /// scene lit by punctual lights or the sun, a lamp hidden behind a screen).
    bright_ratio: Option<Vec3>,
    combined_rmse: f32,
    combined_means: Vec3,
    /// Summed radiance over the caustics (diffuse surfaces lit brighter than 1, and around
    /// them), radray over reference; None where there are none.
    caustic_ratio: Option<Vec3>,
    diffuse_rmse: f32,
    diffuse_means: Vec3,
}

/// The figures a view measured when its bounds were set (`None`: not judged). Patch and
/// element's views (and the hierarchy's mirror-glass and window-room) were set again when the
/// solvers' stopping rule came to measure the change against the scattered power: Gauss-Seidel
/// had stopped a few sweeps short (the mirror box's pass-one means 8.8e-3, now 1.8e-4; the
/// glossy box's blocks 4.15%, now 2.67%). The hierarchy's window room is the one figure that
/// grew (pass one's means 1.11% to 1.38%): converged, its light is a little over. Errors are
/// relative RMSE on 4x4 blocks; `*_means`, `bright` and `caustic` the worst channel's distance
/// of a ratio from 1.
#[derive(Default)]
struct Measured {
    all: Option<f64>,
    combined: Option<f64>,
    combined_means: Option<f64>,
    diffuse: Option<f64>,
    diffuse_means: Option<f64>,
    bright: Option<f64>,
    caustic: Option<f64>,
}

impl SpecularMeasure {
    /// Holds each figure of `measured` to its bound (tests/common/bound.rs).
    fn within(&self, view: &str, measured: Measured) {
        let off = |v: Vec3| (v - Vec3::ONE).abs().max_element() as f64;
        let figures = [
            ("every block", measured.all, Some(self.all_rmse as f64)),
            ("blocks outside the emitters", measured.combined, Some(self.combined_rmse as f64)),
            ("image means", measured.combined_means, Some(off(self.combined_means))),
            ("pass one on diffuse first hits", measured.diffuse, Some(self.diffuse_rmse as f64)),
            ("pass one's means", measured.diffuse_means, Some(off(self.diffuse_means))),
            ("the emitters' pixels", measured.bright, self.bright_ratio.map(off)),
            ("the caustics' pixels", measured.caustic, self.caustic_ratio.map(off)),
        ];
        for (what, measured, today) in figures {
            if let Some(measured) = measured {
                let today = today.unwrap_or_else(|| panic!("{view}: {what} were measured, but the view has none now"));
                common::bound::exact(&format!("{view}: {what}"), today, measured);
            }
        }
    }
}

fn measure_specular(builder: &radray_scenegen::GltfBuilder, name: &str, reference: &str) -> SpecularMeasure {
    measure_specular_with(builder, name, reference, &radray_radiosity::Settings::default())
}

/// [`measure_specular`] with pass one's `settings`.
fn measure_specular_with(builder: &radray_scenegen::GltfBuilder, name: &str, reference: &str, settings: &radray_radiosity::Settings) -> SpecularMeasure {
    let scene = common::scene_from(builder, name);
    let reference = radray_image::exr_io::read_layer(&common::repo_path(reference), "").expect("reference EXR");
    let (frame, solution) = common::render(&scene, settings, 256, 256, &RenderSettings { raytrace: false, ..RenderSettings::default() });
    println!("{name}: strategy {}", solution.stats.strategy);
    println!("{name}: plan {:?}", solution.stats.plan);
    // Blocks that show an emitter, directly, in a mirror or through glass (a pixel whose camera
    // path first meets a non-specular surface at an emitter: Frame::emitter_seen, decided by
    // geometry, not by brightness), are judged apart by their summed radiance; every other
    // block counts, caustics and highlights included.
    let not_emitter: Vec<bool> = frame.emitter_seen.iter().map(|e| !e).collect();
    let combined = compare(&frame.combined, &reference, 4, Some(&not_emitter)).unwrap();
    let whole = compare(&frame.combined, &reference, 1, None).unwrap();
    let all = compare(&frame.combined, &reference, 4, None).unwrap();
    let bright_ratio = frame.emitter_seen.iter().any(|e| *e).then(|| common::emitter_ratio(&frame, &reference));
    println!("{name}: every block: relative RMSE {:.4}; the pixels that show an emitter ({}): summed radiance ratio {bright_ratio:?}", all.relative_rmse_all, frame.emitter_seen.iter().filter(|e| **e).count());
    let diffuse_first: Vec<bool> = not_emitter.iter().zip(&frame.specular_hit).map(|(e, s)| *e && !s).collect();
    // Caustics: the diffuse first hits within 3 pixels of one that either image shows brighter
    // than 1 (no wall lit straight from the light is), by their summed radiance: a region
    // chosen from both, so that neither's noise selects it.
    let (w, h) = (reference.width, reference.height);
    let hot: Vec<bool> = (0..w * h).map(|i| diffuse_first[i] && (reference.pixels[i].max_element() > 1.0 || frame.combined.pixels[i].max_element() > 1.0)).collect();
    let near_hot = |i: usize| {
        let (x, y) = ((i % w) as i64, (i / w) as i64);
        (-3..=3).any(|dy: i64| (-3..=3).any(|dx: i64| {
            let (nx, ny) = (x + dx, y + dy);
            nx >= 0 && ny >= 0 && nx < w as i64 && ny < h as i64 && hot[ny as usize * w + nx as usize]
        }))
    };
    let caustic: Vec<bool> = (0..w * h).map(|i| diffuse_first[i] && near_hot(i)).collect();
    let caustic_pixels = caustic.iter().filter(|c| **c).count();
    let caustic_ratio = radray_image::metrics::summed_ratio(&frame.combined, &reference, &caustic);
    println!("{name}: caustic pixels {caustic_pixels}: summed radiance ratio {caustic_ratio:?}");
    let diffuse = compare(&frame.radiosity, &reference, 4, Some(&diffuse_first)).unwrap();
    println!(
        "{name}: combined: relative RMSE {:.4} over {} blocks, image means {:?}; radiosity on diffuse first hits: relative RMSE {:.4} over {} blocks, means {:?}",
        combined.relative_rmse_all, combined.compared, whole.mean_ratio, diffuse.relative_rmse_all, diffuse.compared, diffuse.mean_ratio
    );
    if std::env::var_os("RADRAY_KEEP_IMAGES").is_some() {
        let dir = common::scratch(&format!("reference_{name}"));
        radray_image::png::write(&dir.join("radray.png"), &frame.combined, 1.0).unwrap();
        radray_image::png::write(&dir.join("difference.png"), &difference_image(&frame.combined, &reference, 0.05), 1.0).unwrap();
    }
    SpecularMeasure { all_rmse: all.relative_rmse_all, bright_ratio, combined_rmse: combined.relative_rmse_all, combined_means: whole.mean_ratio, caustic_ratio, diffuse_rmse: diffuse.relative_rmse_all, diffuse_means: diffuse.mean_ratio }
}

/// Issues 3 and 4: the Cornell box with a mirror and a glass sphere. Expected differences: the
/// caustic under the sphere is finer than the elements, and paths beyond the mirror depth.
#[test]
fn cornell_mirror_glass_matches_mitsuba_reference() {
    let m = measure_specular(&radray_scenegen::scenes::cornell_mirror_glass(), "cornell-mirror-glass.glb", "reference/cornell-mirror-glass.exr");
    // Issue 14's targets: 8% on blocks outside the light, caustics within 5%, the light
    // within 3%. Measured: 4.89% (3.88% on every block), means 0.989 to 0.994, pass one
    // 5.25%, the caustics 0.959, the light 0.998.
    m.within("cornell-mirror-glass", Measured { all: Some(0.0308), combined: Some(0.0336), combined_means: Some(7.67e-3), diffuse: Some(0.0358), diffuse_means: Some(0.0108), bright: Some(9.64e-4), caustic: Some(0.0295) });
}

/// Issue 14: the Cornell box whose tall block is mirror-faced (five planar faces, carried plane
/// by plane by mirror images): issue 14's target, within 8% on 4x4 blocks outside the emitter
/// (seen directly or in the mirror), means within 2%.
#[test]
fn cornell_mirror_box_matches_mitsuba_reference() {
    let m = measure_specular(&radray_scenegen::scenes::cornell_mirror_box(), "cornell-mirror-box.glb", "reference/cornell-mirror-box.exr");
    // Measured: 3.49% (target 8%), means 0.994 to 0.996 (target 2%), pass one 2.93%.
    m.within("cornell-mirror-box", Measured { all: Some(0.0298), combined: Some(0.0227), combined_means: Some(6.25e-4), diffuse: Some(0.0229), diffuse_means: Some(1.84e-4), bright: Some(8.99e-5), ..Measured::default() });
}

/// Issue 14: a rough metal panel (GGX alpha 0.2) beside the Cornell box's diffuse walls: the
/// frustum gather through its lobe in pass two (with light sampling, weighed by multiple
/// importance), ray-cast rows through it in pass one.
///
/// Issue 14's target, 10% (measured 4.2%; 8.8% with the glossy caustic gathered, 10.6% before
/// light sampling, when the panel sparkled), means within 3%. The light the panel throws onto
/// the walls and floor (a glossy caustic) is shot from the light through the lobe: gathered by
/// rays cast from a receiver through the lobe, which rarely find the small light, it arrived
/// at half its strength (diffuse first hits 8.8%, means 3.8 to 4.8% low; now 4.1%, 1.4 to
/// 2.4% low).
#[test]
fn cornell_glossy_matches_mitsuba_reference() {
    let m = measure_specular(&radray_scenegen::scenes::cornell_glossy(), "cornell-glossy.glb", "reference/cornell-glossy.exr");
    // Measured: 4.15% outside the light (target 10%), means 0.987 to 0.993, pass one 4.14%
    // with means 0.976 to 0.986.
    m.within("cornell-glossy", Measured { all: Some(0.0292), combined: Some(0.0267), combined_means: Some(7.09e-3), diffuse: Some(0.0262), diffuse_means: Some(0.0123), bright: Some(4.61e-4), ..Measured::default() });
}

/// Issues 3 and 4: a room lit only through a thin pane, the pane's own pixels included (the sky
/// panel seen through it, and the room reflected in it).
#[test]
fn window_room_matches_mitsuba_reference() {
    let m = measure_specular(&radray_scenegen::scenes::window_room(), "window-room.glb", "reference/window-room.exr");
    // Measured: 1.62% on every block (target 10%), 3.22% outside the sky (2.70% before the
    // final gather's direct light was made unbiased, which this bound had not followed), means
    // 0.998 to 0.999, the sky through the pane 1.0005 (target 3%).
    m.within("window-room", Measured { all: Some(0.0160), combined: Some(0.0311), combined_means: Some(3.83e-4), diffuse: Some(0.0311), diffuse_means: Some(7.13e-4), bright: Some(4.67e-4), ..Measured::default() });
}

/// The default settings with the hierarchy forced on.
fn hierarchy_on() -> radray_radiosity::Settings {
    let mut s = radray_radiosity::Settings::default();
    s.hierarchy.mode = radray_radiosity::HierarchyMode::On;
    s
}

/// Issue 13: the window room solved by the hierarchy, its links through the pane carrying
/// T'(theta) and the pane's reflection R' in its leaves' mirror-image rows.
#[test]
fn window_room_in_the_hierarchy_matches_mitsuba_reference() {
    let m = measure_specular_with(&radray_scenegen::scenes::window_room(), "window-room.glb", "reference/window-room.exr", &hierarchy_on());
    // Issue 13's target: within 1 percentage point of patch and element. Measured 2.70% as
    // patch and element, pass one's means 1.010 to 1.011.
    m.within("window-room, hierarchy", Measured { all: Some(0.0164), combined: Some(0.0328), combined_means: Some(4.15e-3), diffuse: Some(0.0328), diffuse_means: Some(0.0138), bright: Some(5.12e-4), ..Measured::default() });
}

/// Issue 13: the Cornell box with a mirror and a glass sphere solved by the hierarchy: mirror
/// images and ray-cast rows gathered into its leaves, the caustic shot into them. Within 1
/// percentage point of patch and element's (measured 3.7% against 4.9%); the caustic's summed
/// radiance 0.98 (patch and element 0.96).
#[test]
fn cornell_mirror_glass_in_the_hierarchy_matches_mitsuba_reference() {
    let m = measure_specular_with(&radray_scenegen::scenes::cornell_mirror_glass(), "cornell-mirror-glass.glb", "reference/cornell-mirror-glass.exr", &hierarchy_on());
    // Measured 3.65% (patch and element 4.89%), the caustics 0.974.
    m.within("cornell-mirror-glass, hierarchy", Measured { all: Some(0.0302), combined: Some(0.0358), combined_means: Some(4.56e-3), diffuse: Some(0.0392), diffuse_means: Some(7.08e-3), bright: Some(1.31e-4), caustic: Some(0.0268) });
}

/// Issue 13: the mirror-faced block solved by the hierarchy: within issue 13's 1 percentage
/// point of patch and element (measured 3.63% against 3.49%; 5.5% when this test was
/// written).
#[test]
fn cornell_mirror_box_in_the_hierarchy_matches_mitsuba_reference() {
    let m = measure_specular_with(&radray_scenegen::scenes::cornell_mirror_box(), "cornell-mirror-box.glb", "reference/cornell-mirror-box.exr", &hierarchy_on());
    // Measured 3.63% (patch and element 3.49%).
    // (The means 2.96e-3 and 4.24e-3 before the floor was cut along the blocks' feet.)
    m.within("cornell-mirror-box, hierarchy", Measured { all: Some(0.0333), combined: Some(0.0363), combined_means: Some(7.4e-4), diffuse: Some(0.0343), diffuse_means: Some(2.86e-3), bright: Some(3.40e-4), ..Measured::default() });
}

/// Issue 13: the rough metal panel solved by the hierarchy: within 1 percentage point of patch
/// and element's (measured 3.0% against 4.2%, the glossy caustic shot into its leaves).
#[test]
fn cornell_glossy_in_the_hierarchy_matches_mitsuba_reference() {
    let m = measure_specular_with(&radray_scenegen::scenes::cornell_glossy(), "cornell-glossy.glb", "reference/cornell-glossy.exr", &hierarchy_on());
    // Measured 3.05% (patch and element 4.15%); pass one's means 1.92e-3 since the floor is
    // cut along the blocks' feet (1.28e-3 before, blocks 2.99%).
    m.within("cornell-glossy, hierarchy", Measured { all: Some(0.0305), combined: Some(0.0310), combined_means: Some(2.30e-3), diffuse: Some(0.0311), diffuse_means: Some(1.92e-3), bright: Some(2.46e-4), ..Measured::default() });
}

/// Issue 13: the translucent screen solved by the hierarchy (its two faces coupled by tau, the
/// dark face split wherever the lit one is), held to the target: within 1 percentage
/// point of patch and element's 1.32%. Measured 1.36% (in less time than patch and element).
/// It was 2.8% until the leaves were split where their indirect radiosity differs from a
/// neighbour's (`Hierarchy::refine_gradients`): the screen's dark face, bright under the lamp
/// and dim at its edges, rippled 8% between leaves the links' oracle found fine.
#[test]
fn translucent_screen_in_the_hierarchy_matches_mitsuba_reference() {
    let m = measure_specular_with(&radray_scenegen::scenes::translucent_screen(), "translucent-screen.glb", "reference/translucent-screen.exr", &hierarchy_on());
    // Measured 1.36%, means 1.004 to 1.006.
    m.within("translucent-screen, hierarchy", Measured { diffuse: Some(0.0136), diffuse_means: Some(5.54e-3), ..Measured::default() });
}

/// Issue 3: a ceiling light above a translucent panel that hides it from the floor, against a
/// Mitsuba reference whose diffuse-transmission BSDF is the reference script's own (Mitsuba 3
/// has none): every pixel's first hit is diffuse.
#[test]
fn translucent_screen_matches_mitsuba_reference() {
    let m = measure_specular(&radray_scenegen::scenes::translucent_screen(), "translucent-screen.glb", "reference/translucent-screen.exr");
    // Measured 1.29%, means 0.997 to 0.998.
    m.within("translucent-screen", Measured { diffuse: Some(0.0129), diffuse_means: Some(2.76e-3), ..Measured::default() });
}

/// Issue 16: the Cornell box lit by a point light and a spot (`scenes/cornell-punctual.glb`)
/// against Mitsuba (`point`, and `spot` with glTF's falloff by a projected texture: see
/// reference/README.md): 4x4 blocks within 5%, each channel's mean within 2%. Nothing emits
/// there to be seen, so every block counts.
#[test]
fn cornell_punctual_matches_mitsuba_reference() {
    let m = measure_specular(&radray_scenegen::scenes::cornell_punctual(), "cornell-punctual.glb", "reference/cornell-punctual.exr");
    // Measured 2.38% (target 5%), means 0.994 (target 2%).
    m.within("cornell-punctual", Measured { all: Some(0.0157), combined_means: Some(1.65e-4), ..Measured::default() });
}

/// The same in the hierarchy: the lights' direct share per leaf, refined where they change.
#[test]
fn cornell_punctual_in_the_hierarchy_matches_mitsuba_reference() {
    let m = measure_specular_with(&radray_scenegen::scenes::cornell_punctual(), "cornell-punctual.glb", "reference/cornell-punctual.exr", &hierarchy_on());
    // Measured 2.68%, means within 0.90% since the floor is cut along the blocks' feet, each
    // footprint its own polygons (3.01% and 0.04% before; 2.77% and 0.18% while link pairs no
    // ray could test were taken as wholly seen).
    m.within("cornell-punctual, hierarchy", Measured { all: Some(0.0268), combined_means: Some(8.97e-3), ..Measured::default() });
}

/// Issue 16: the window room lit by the sun through its pane (`scenes/sunlit-room.glb`)
/// against Mitsuba's particle tracer, the one of its integrators that carries a directional
/// light through a delta pane (its path tracer's shadow rays stop at the pane). A particle
/// cannot reach the camera by way of the pane either, so the pixels that see the pane (its
/// reflection of the room) have no reference and are left out: judged on the pixels whose
/// first hit is diffuse, 4x4 blocks within 5%, each channel's mean within 2%.
#[test]
fn sunlit_room_matches_mitsuba_reference() {
    let m = measure_specular(&radray_scenegen::scenes::sunlit_room(), "sunlit-room.glb", "reference/sunlit-room.exr");
    // Measured 2.97% (target 5%), means 0.993 (target 2%).
    m.within("sunlit-room", Measured { diffuse: Some(0.0261), diffuse_means: Some(1.41e-3), ..Measured::default() });
}
