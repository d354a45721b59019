//! The white furnace through the whole pipeline, as pbrt's integrator tests do: a closed cube of
//! reflectance 0.5 emitting radiance 1 shows radiance 2 in every pixel, for every form-factor
//! method and every solver (ambient term off: with it a uniform furnace is exact after one shot).

mod common;

use radray_radiosity::formfactor::Method;
use radray_radiosity::solve::Solver;
use radray_trace::RenderSettings;

/// A furnace image's figures: its worst pixel's largest channel distance from 2 (relative), and
/// the mean of its red channel.
fn furnace_figures(image: &radray_image::Image) -> (f32, f64) {
    let worst = image.pixels.iter().map(|p| p.to_array().iter().map(|c| (c / 2.0 - 1.0).abs()).fold(0.0f32, f32::max)).fold(0.0f32, f32::max);
    let mean = image.pixels.iter().map(|p| p.x as f64).sum::<f64>() / image.pixels.len() as f64;
    (worst, mean)
}

#[test]
fn every_pixel_of_the_furnace_is_two() {
    let scene = common::scene_from(&radray_scenegen::scenes::furnace(0.5, 1.0), "furnace.glb");
    for method in Method::ALL {
        for solver in Solver::ALL {
            let mut s = radray_radiosity::Settings::default();
            s.formfactor.method = method;
            s.solve.solver = solver;
            s.solve.ambient = false;
            s.sizes.element = 0.05;
            let (frame, _) = common::render(&scene, &s, 48, 48, &RenderSettings { samples: 2, edge_samples: 2, smooth: true, ..RenderSettings::default() });
            let (worst, _) = furnace_figures(&frame.combined);
            println!("{} {}: worst pixel deviation {worst:.2e}", method.label(), solver.label());
            // Measured 4.95e-5 (Gauss-Seidel), 1.32e-4 (progressive, 2.57e-4 before its stopping
            // rule measured the unshot power against the scattered; both stop at the solver's
            // tolerance) and 0 (direct; held to f32 rounding, 1e-6), for every method.
            let measured = match solver {
                Solver::GaussSeidel => 4.95e-5,
                Solver::Progressive => 1.32e-4,
                Solver::Direct => 1e-6,
            };
            common::bound::exact(&format!("white furnace, {} {}: worst pixel", method.label(), solver.label()), worst as f64, measured);
        }
    }
}

/// Issue 3's furnace: a lossless translucent panel, a lossless thin pane and a perfect
/// double-sided mirror inside the furnace absorb nothing, so every pixel, the ones that see them
/// included (pass two's reflections and transmissions), still shows 2. Pass one carries the
/// panel by diffuse transmission, the pane by window form factors and mirror images of R', the
/// mirror by mirror images; what is lost is only paths beyond the mirror depth of 2.
#[test]
fn the_furnace_stays_two_with_lossless_translucent_pane_and_mirror() {
    let scene = common::scene_from(&radray_scenegen::scenes::specular_furnace(), "specular-furnace.glb");
    let mut s = radray_radiosity::Settings::default();
    s.solve.ambient = false;
    s.sizes.element = 0.05;
    s.refine.threshold = 0.0;
    // Pass one's radiosity alone first (the final gather is judged below).
    let plain = RenderSettings { samples: 2, edge_samples: 2, smooth: true, raytrace: false, final_gather: false, ..RenderSettings::default() };
    let (frame, solution) = common::render(&scene, &s, 64, 64, &plain);
    assert!(solution.stats.plan.iter().any(|l| l.starts_with("mirror images: on")), "{:?}", solution.stats.plan);
    assert!(solution.stats.plan.iter().any(|l| l.starts_with("window form factors: on")));
    assert!(solution.stats.plan.iter().any(|l| l.starts_with("diffuse transmission: on")));
    let specular_pixels = frame.specular_hit.iter().filter(|&&s| s).count();
    assert!(specular_pixels > 200, "the camera must see the pane and the mirror ({specular_pixels} pixels)");
    let (worst, mean) = furnace_figures(&frame.combined);
    println!("worst pixel deviation {worst:.2e}, mean {mean:.5}, {specular_pixels} specular pixels");
    // Sampled visibility through the mirror (one unfolded ray per receiver point and patch at
    // this setting) leaves per-pixel noise: measured worst 2.45%, the mean 2.00118.
    common::bound::exact("lossless furnace with panel, pane and mirror: worst pixel", worst as f64, 0.0245);
    common::bound::exact("lossless furnace with panel, pane and mirror: mean off 2", (mean / 2.0 - 1.0).abs(), 5.9e-4);
    // The final gather replaces pass one's direct share by shadow rays (the pane passing T',
    // the mirror and the panel blocking, as pass one's form factors do; what comes by the mirror
    // and the panel stays pass one's): the furnace still holds, with the shadow rays' noise
    // where the mirror and the panel hide part of the walls.
    let view = radray_trace::View::new(&scene.cameras[0], 64, 64);
    let accel = common::accel_for(&scene);
    let gathered = radray_trace::render(&scene, &accel, &solution, &view, &RenderSettings { final_gather: true, ..plain }, &radray_radiosity::NoProgress);
    let (worst_fg, mean_fg) = furnace_figures(&gathered.combined);
    println!("with the final gather: worst pixel deviation {worst_fg:.2e}, mean {mean_fg:.5}");
    // Measured: worst 4.70%, mean 2.00273.
    common::bound::exact("lossless furnace with the final gather: worst pixel", worst_fg as f64, 0.0470);
    common::bound::exact("lossless furnace with the final gather: mean off 2", (mean_fg / 2.0 - 1.0).abs(), 1.37e-3);
    // Without the mirror images the elements that see the mirror lose light: the test can fail.
    s.extended.mirror_images = false;
    let (frame, _) = common::render(&scene, &s, 64, 64, &plain);
    let (worst_off, _) = furnace_figures(&frame.combined);
    println!("without mirror images: worst deviation {worst_off:.2e}");
    assert!(worst_off > 0.05);
}

/// The specular furnace's settings in the hierarchy at `link_threshold` (ambient off, a tight
/// tolerance), and pass one's radiosity rendered alone.
fn hierarchy_furnace(link_threshold: f64) -> (radray_radiosity::Settings, RenderSettings) {
    let mut s = radray_radiosity::Settings::default();
    s.solve.ambient = false;
    s.solve.tolerance = 1e-5;
    s.hierarchy.mode = radray_radiosity::HierarchyMode::On;
    s.hierarchy.link_threshold = link_threshold;
    (s, RenderSettings { samples: 2, edge_samples: 2, smooth: true, raytrace: false, final_gather: false, ..RenderSettings::default() })
}

/// Issue 13: the same furnace solved by the hierarchy: the panel by its two faces' coupling,
/// the pane by T'(theta) in every link ray and R' in its leaves' mirror-image rows, the mirror
/// by those rows. The hierarchy renormalises nothing and pushes each link's mean irradiance
/// down to a receiver's children: the mean is held within 0.8% (measured +0.5% at link
/// threshold 4e-5, +0.16% on the floor at 2e-5; patch and element +0.01%), single pixels within
/// the per-leaf error of pushed-down links (measured 9.9%). A screen's two faces once linked to
/// each other here (a tilted screen puts one face's points a rounding error in front of the
/// other): the paper came out 35% bright.
#[test]
fn the_hierarchy_keeps_the_furnace_with_lossless_translucent_pane_and_mirror() {
    let scene = common::scene_from(&radray_scenegen::scenes::specular_furnace(), "specular-furnace.glb");
    let (mut s, plain) = hierarchy_furnace(4e-5);
    let (frame, solution) = common::render(&scene, &s, 64, 64, &plain);
    assert_eq!(solution.stats.strategy, "hierarchy");
    let (worst, mean) = furnace_figures(&frame.combined);
    println!("hierarchy: worst pixel deviation {worst:.2e}, mean {mean:.5}");
    // Measured: worst 2.70%, mean 2.00783 (worst 2.06% while a link whose rays all fell behind
    // their receiver points was taken as wholly seen, which let light through closed rooms).
    common::bound::exact("lossless furnace in the hierarchy: mean off 2", (mean / 2.0 - 1.0).abs(), 3.92e-3);
    common::bound::exact("lossless furnace in the hierarchy: worst pixel", worst as f64, 0.0270);
    // Without the mirror images the walls that see the mirror lose light: the test can fail.
    s.extended.mirror_images = false;
    let (frame, _) = common::render(&scene, &s, 64, 64, &plain);
    let (_, mean_off) = furnace_figures(&frame.combined);
    println!("hierarchy without mirror images: mean {mean_off:.5}");
    assert!((mean_off / 2.0 - 1.0).abs() > 0.01, "mean without mirror images {mean_off}");
}

/// Issue 32: the same furnace with every receiver small beside the threshold, so that each
/// gathers the scene by rays instead of opening the clusters around it (as the sofas' tens of
/// thousands of triangles in a living room do): the rays pass the pane by T'(theta), reflect off
/// the mirror and the pane (R'(theta) by Russian roulette), and every diffuse face they reach
/// gives 2, so the furnace must still be 2 at every pixel but for the per-receiver noise of 64
/// rays through the pane's roulette; the receivers' mirror-image chains are left out, their
/// rays carry what the chains would. Without the reflections followed (mirror images off) the
/// walls facing the mirror lose light: the test can fail.
#[test]
fn receivers_that_gather_by_rays_keep_the_furnace() {
    let scene = common::scene_from(&radray_scenegen::scenes::specular_furnace(), "specular-furnace.glb");
    let (mut s, plain) = hierarchy_furnace(0.5);
    let (frame, solution) = common::render(&scene, &s, 64, 64, &plain);
    let [gathered, whole] = solution.stats.gathered_receivers;
    println!("{gathered} receivers gathered, {whole} the whole scene; {} links", solution.stats.links);
    assert!(gathered > 0 && whole > 0, "the receivers must gather: {gathered}, {whole}");
    let (worst, mean) = furnace_figures(&frame.combined);
    println!("gathering receivers: worst pixel deviation {worst:.2e}, mean {mean:.5}");
    // Measured: worst 6.5e-6, mean 1.99999 (held to f32 rounding over the solve, 1e-5).
    common::bound::exact("lossless furnace, receivers gathering by rays: mean off 2", (mean / 2.0 - 1.0).abs(), 1e-5);
    common::bound::exact("lossless furnace, receivers gathering by rays: worst pixel", worst as f64, 1e-5);
    s.extended.mirror_images = false;
    let (frame, _) = common::render(&scene, &s, 64, 64, &plain);
    let (_, mean_off) = furnace_figures(&frame.combined);
    println!("gathering without mirror images: mean {mean_off:.5}");
    assert!((mean_off / 2.0 - 1.0).abs() > 0.01, "mean without mirror images {mean_off}");
}
