//! Translucent diffuse transmission (KHR_materials_diffuse_transmission): light arriving on one
//! face is reflected with baseColor (1 - t) and transmitted to the other face with color t.

mod common;

use common::*;
use radray_radiosity::formfactor::Method;
use radray_radiosity::mesh::MeshSizes;
use radray_radiosity::solve::Solver;
use radray_scenegen::{scenes, GltfBuilder, MaterialDef};
use serde_json::json;

fn translucent(name: &str, base: f32, t: f32, color: f32) -> MaterialDef {
    let mut ext = serde_json::Map::new();
    ext.insert("KHR_materials_diffuse_transmission".into(), json!({"diffuseTransmissionFactor": t, "diffuseTransmissionColorFactor": [color, color, color]}));
    MaterialDef { extensions: ext, ..MaterialDef::diffuse(name, [base; 3]) }
}

#[test]
fn lossless_translucent_panel_keeps_the_furnace_uniform() {
    // Reflect 0.5, transmit 0.5: lossless, so every element of walls and panel stays at 2 pi.
    let mut b = scenes::furnace(0.5, 1.0);
    let paper = b.material(translucent("paper", 1.0, 0.5, 1.0));
    b.quads("panel", &[[[-0.3, -0.1, -0.3], [-0.3, -0.1, 0.3], [0.3, -0.1, 0.3], [0.3, -0.1, -0.3]]], Some(paper));
    for method in Method::ALL {
        for solver in Solver::ALL {
            let mut s = settings(method);
            s.sizes = MeshSizes { patch: 0.15, element: 0.07 };
            s.solve.solver = solver;
            s.solve.ambient = false;
            s.solve.tolerance = 1e-6;
            s.solve.max_iterations = 100_000;
            // A closed room with a free-standing panel: every row sums to 1, though the panel's
            // open edges keep `auto` from recognising the enclosure.
            s.renormalize = radray_radiosity::Renormalize::On;
            let (_, sol) = solve_scene(&b, &s);
            let worst = sol.leaves().iter().map(|&e| (sol.radiosity()[e as usize].x as f64 / (2.0 * std::f64::consts::PI) - 1.0).abs()).fold(0.0, f64::max);
            println!("furnace with a translucent panel, {} {}: worst {worst:.2e}", method.label(), solver.label());
            assert!(worst < 0.005, "{} {}: {worst}", method.label(), solver.label());
        }
    }
}

#[test]
fn light_below_a_screen_is_the_transmitted_share() {
    // A black lamp above a black-reflecting screen over a black floor: the floor is lit only
    // through the screen, so its irradiance is exactly proportional to the transmittance.
    let floor_irradiance = |t: f32| {
        let mut b = GltfBuilder::new();
        let lamp = b.material(MaterialDef::emitter("lamp", [0.0; 3], [1.0; 3]));
        let black = b.material(MaterialDef::diffuse("floor", [0.0; 3]));
        let screen = b.material(translucent("screen", 0.0, t, 1.0));
        b.quads("lamp", &[[[-0.2, 1.0, -0.2], [0.2, 1.0, -0.2], [0.2, 1.0, 0.2], [-0.2, 1.0, 0.2]]], Some(lamp));
        b.quads("screen", &[[[-0.6, 0.7, -0.6], [-0.6, 0.7, 0.6], [0.6, 0.7, 0.6], [0.6, 0.7, -0.6]]], Some(screen));
        b.quads("floor", &[[[-1.0, 0.0, -1.0], [-1.0, 0.0, 1.0], [1.0, 0.0, 1.0], [1.0, 0.0, -1.0]]], Some(black));
        let (scene, sol) = solve_scene(&b, &settings(Method::Analytic));
        let report = radray_radiosity::report::Report::new(&scene, &sol);
        report.surfaces.iter().find(|s| s.name == "floor").unwrap().irradiance[0]
    };
    let (opaque, a, b) = (floor_irradiance(0.0), floor_irradiance(0.3), floor_irradiance(0.6));
    println!("floor irradiance: t 0 {opaque:e}, t 0.3 {a:.6}, t 0.6 {b:.6}");
    assert!(opaque < 1e-6 * b, "an opaque black screen hides the lamp");
    assert!(a > 0.0 && (b / a - 2.0).abs() < 1e-4, "irradiance below must scale with t: {a} {b}");
}

#[test]
fn translucent_room_conserves_energy() {
    // A closed room of reflectance r with one emitting wall and a translucent partition whose
    // reflected plus transmitted share is also r: sum A B = sum A E / (1 - r), every method.
    let r = 0.7f32;
    let mut b = lit_cube(r, 0);
    let screen = b.material(translucent("screen", r, 0.5, r)); // r * 0.5 + r * 0.5 = r
    b.quads("screen", &[[[0.1, -0.5, -0.5], [0.1, 0.5, -0.5], [0.1, 0.5, 0.5], [0.1, -0.5, 0.5]]], Some(screen));
    for method in Method::ALL {
        let mut s = settings(method);
        s.renormalize = radray_radiosity::Renormalize::On;
        let (_, sol) = solve_scene(&b, &s);
        let ratio = energy_ratio(&sol, r as f64);
        println!("translucent room, {}: energy ratio {ratio:.5}", method.label());
        assert!((ratio - 1.0).abs() < 0.01, "{}: {ratio}", method.label());
    }
}

/// The hierarchy's settings for these tests: the link threshold pinned rather than the
/// preset's, so the tolerances stay calibrated when presets move.
fn hierarchical() -> radray_radiosity::Settings {
    let mut s = radray_radiosity::Settings::default();
    s.hierarchy.mode = radray_radiosity::HierarchyMode::On;
    s.solve.tolerance = 1e-5;
    s.hierarchy.link_threshold = 4e-5;
    s
}

/// Issue 13: the lossless panel in the furnace, solved by the hierarchy. Every element should
/// stay at 2 pi; the hierarchy renormalises nothing (the panel's open edges are where its
/// factors stray), so the mean is held to the tolerance of its furnace test at reflectance 0.9
/// (measured +0.36%; the panel's own mean +0.22%) and single leaves to the error its pushed-down
/// links allow.
#[test]
fn the_hierarchy_keeps_the_furnace_uniform_with_a_translucent_panel() {
    let mut b = scenes::furnace(0.5, 1.0);
    let paper = b.material(translucent("paper", 1.0, 0.5, 1.0));
    // Tilted, so rounding puts one face's points a hair in front of the other's plane: the
    // faces once linked to each other that way, the panel 35% bright.
    b.quads("panel", &[[[-0.3, -0.1, -0.3], [-0.3, -0.03, 0.3], [0.3, -0.03, 0.3], [0.3, -0.1, -0.3]]], Some(paper));
    let (scene, sol) = solve_scene(&b, &hierarchical());
    assert_eq!(sol.stats.strategy, "hierarchy");
    let expected = 2.0 * std::f64::consts::PI;
    let (mut sum, mut area, mut worst, mut panel_sum, mut panel_area) = (0.0, 0.0, 0.0f64, 0.0, 0.0);
    for &e in sol.leaves() {
        let el = &sol.mesh().elements[e as usize];
        let v = sol.radiosity()[e as usize].x as f64 / expected;
        sum += v * el.area;
        area += el.area;
        worst = worst.max((v - 1.0).abs());
        if scene.surfaces[sol.mesh().polygons[el.polygon as usize].surface as usize].name == "panel" {
            panel_sum += v * el.area;
            panel_area += el.area;
        }
    }
    let (mean, panel) = (sum / area - 1.0, panel_sum / panel_area - 1.0);
    println!("hierarchy, furnace with a translucent panel: mean off by {mean:.5}, panel's mean off by {panel:.5}, worst leaf {worst:.4}");
    // Measured: mean +0.246%, the panel's +0.128%, worst leaf 4.15%.
    bound::exact("hierarchy furnace with a translucent panel: mean", mean.abs(), 2.46e-3);
    // Without the coupling the panel's faces would sit at half (they reflect 0.5 only).
    bound::exact("hierarchy furnace with a translucent panel: the panel's mean", panel.abs(), 1.28e-3);
    bound::exact("hierarchy furnace with a translucent panel: worst leaf", worst, 0.0415);
}

/// Issue 13: the closed room with a translucent partition conserves energy in the hierarchy.
#[test]
fn the_hierarchy_conserves_energy_in_a_translucent_room() {
    let r = 0.7f32;
    let mut b = lit_cube(r, 0);
    let screen = b.material(translucent("screen", r, 0.5, r));
    b.quads("screen", &[[[0.1, -0.5, -0.5], [0.1, 0.5, -0.5], [0.1, 0.5, 0.5], [0.1, -0.5, 0.5]]], Some(screen));
    let (_, sol) = solve_scene(&b, &hierarchical());
    assert_eq!(sol.stats.strategy, "hierarchy");
    let ratio = energy_ratio(&sol, r as f64);
    println!("hierarchy, translucent room: energy ratio {ratio:.5}");
    // Measured 0.99340.
    bound::exact("hierarchy translucent room: energy ratio off 1", (ratio - 1.0).abs(), 6.60e-3);
}

/// Issue 13: under a screen lit from above, the hierarchy splits the dark face wherever the lit
/// one is split (a face's light is `rho H + tau H_twin`, and its own links never ask for the
/// lit face's detail), and the floor below gets what patch and element give it.
#[test]
fn the_hierarchy_matches_a_screens_faces_and_agrees_below_it() {
    let scene_with = |t: f32| {
        let mut b = GltfBuilder::new();
        let lamp = b.material(MaterialDef::emitter("lamp", [0.0; 3], [1.0; 3]));
        let grey = b.material(MaterialDef::diffuse("floor", [0.5; 3]));
        let screen = b.material(translucent("screen", 0.2, t, 1.0));
        b.quads("lamp", &[[[-0.2, 1.0, -0.2], [0.2, 1.0, -0.2], [0.2, 1.0, 0.2], [-0.2, 1.0, 0.2]]], Some(lamp));
        b.quads("screen", &[[[-0.6, 0.7, -0.6], [-0.6, 0.7, 0.6], [0.6, 0.7, 0.6], [0.6, 0.7, -0.6]]], Some(screen));
        b.quads("floor", &[[[-1.0, 0.0, -1.0], [-1.0, 0.0, 1.0], [1.0, 0.0, 1.0], [1.0, 0.0, -1.0]]], Some(grey));
        b
    };
    let floor = |b: &GltfBuilder, s: &radray_radiosity::Settings| {
        let (scene, sol) = solve_scene(b, s);
        let report = radray_radiosity::report::Report::new(&scene, &sol);
        (report.surfaces.iter().find(|s| s.name == "floor").unwrap().irradiance[0], sol)
    };
    let b = scene_with(0.6);
    let (hier, sol) = floor(&b, &hierarchical());
    assert_eq!(sol.stats.strategy, "hierarchy");
    let mesh = sol.mesh();
    let mut translucent_leaves = 0;
    for &e in sol.leaves() {
        let el = &mesh.elements[e as usize];
        if mesh.polygons[el.polygon as usize].transmittance.max_element() <= 0.0 {
            continue;
        }
        translucent_leaves += 1;
        let other = mesh.other_face(el.polygon).expect("a screen has two faces");
        let twin = &mesh.elements[mesh.element_over(other, el.rect) as usize];
        assert!(twin.rect == el.rect && twin.children.is_none(), "leaf {e} of the screen has no twin leaf");
    }
    let (patch_element, _) = floor(&b, &settings(Method::Analytic));
    println!("screen: {translucent_leaves} leaves on its faces; floor irradiance: hierarchy {hier:.5}, patch and element {patch_element:.5}");
    assert!(translucent_leaves > 8, "the lit face is split under the lamp");
    assert!((hier / patch_element - 1.0).abs() < 0.02, "{hier} vs {patch_element}");
}
