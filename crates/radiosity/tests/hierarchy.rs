//! Hierarchical radiosity (`--hierarchy on`) against oracles: the furnace identity, rooms that
//! must not leak light through their walls, determinism at any thread count, and agreement
//! with the patch-and-element method.

mod common;

use common::*;
use radray_radiosity::{HierarchyMode, NoProgress, RadiositySolution, Settings};
use radray_scenegen::scenes::{facing, furnace};
use radray_scenegen::{GltfBuilder, MaterialDef};

fn hierarchical() -> Settings {
    let mut s = Settings::default();
    s.hierarchy.mode = HierarchyMode::On;
    s.solve.tolerance = 1e-5;
    // Pinned rather than the preset's, so the tolerances below stay calibrated when presets move.
    s.hierarchy.link_threshold = 4e-5;
    s
}

/// The six faces of the box `lo`..`hi`, facing in (a room) or out (a solid).
fn box_faces(lo: [f32; 3], hi: [f32; 3], inward: bool) -> Vec<[[f32; 3]; 4]> {
    radray_scenegen::office::box_faces(lo, hi).iter().map(|&[a, b, c, d]| if inward { [a, d, c, b] } else { [a, b, c, d] }).collect()
}

/// Area-weighted mean luminance of the leaves on surfaces whose names start with `prefix`.
fn mean_on(scene: &radray_scene::Scene, sol: &RadiositySolution, prefix: &str) -> f64 {
    let (mut sum, mut area) = (0.0, 0.0);
    for &e in sol.leaves() {
        let el = &sol.mesh().elements[e as usize];
        let poly = &sol.mesh().polygons[el.polygon as usize];
        if scene.surfaces[poly.surface as usize].name.starts_with(prefix) && poly.emission.max_element() == 0.0 {
            let b = sol.radiosity()[e as usize];
            sum += (0.2126 * b.x + 0.7152 * b.y + 0.0722 * b.z) as f64 * el.area;
            area += el.area;
        }
    }
    sum / area
}

/// Area-weighted mean radiosity (red) over every leaf.
fn mean_red(sol: &RadiositySolution) -> f64 {
    let (mut sum, mut area) = (0.0, 0.0);
    for &e in sol.leaves() {
        let a = sol.mesh().elements[e as usize].area;
        sum += sol.radiosity()[e as usize].x as f64 * a;
        area += a;
    }
    sum / area
}

#[test]
fn the_hierarchy_meets_the_furnace_identity() {
    for (reflectance, tolerance, worst_allowed) in [(0.5f32, 2e-3, 0.06), (0.9, 5e-3, 0.1)] {
        let scene = load(&furnace(reflectance, 1.0));
        let accel = accel(&scene);
        let sol = radray_radiosity::solve(&scene, &accel, &hierarchical(), &NoProgress).unwrap();
        assert_eq!(sol.stats.strategy, "hierarchy");
        let expected = std::f64::consts::PI / (1.0 - reflectance as f64);
        let worst = sol.leaves().iter().map(|&e| (sol.radiosity()[e as usize].x as f64 / expected - 1.0).abs()).fold(0.0, f64::max);
        // The mean over every leaf (the walls all emit, so none is left out).
        let mean = mean_red(&sol) / expected - 1.0;
        println!("R {reflectance}: mean off by {mean:.5}, worst leaf {worst:.4}, {} links, {} leaves", sol.stats.links, sol.leaves().len());
        assert!(mean.abs() < tolerance, "R {reflectance}: mean off by {mean}");
        // A link's factor is its receiver's mean; pushed down as it is, it left the leaves
        // along the box's edges, where the factors of both walls change fastest and all err
        // high, 15% (R 0.5) and 19% (R 0.9) bright. The leaf gather retakes the factors at
        // the leaves: 4.3% and 7.4%.
        assert!(worst < worst_allowed, "R {reflectance}: worst leaf off by {worst}");
    }
}

/// Two rooms side by side, sharing a 0.1 m thick wall with no door: only the first is lit.
fn two_rooms() -> GltfBuilder {
    let mut b = GltfBuilder::new();
    let wall = b.material(MaterialDef::diffuse("wall", [0.8; 3]));
    let light = b.material(MaterialDef::emitter("light", [0.0; 3], [20.0; 3]));
    b.quads("lit_room", &box_faces([0.0, 0.0, 0.0], [3.0, 2.5, 3.0], true), Some(wall));
    b.quads("dark_room", &box_faces([3.1, 0.0, 0.0], [6.1, 2.5, 3.0], true), Some(wall));
    b.quads("light", &[facing([[1.0, 2.49, 1.0], [2.0, 2.49, 1.0], [2.0, 2.49, 2.0], [1.0, 2.49, 2.0]], [1.5, 0.0, 1.5])], Some(light));
    // A table in the lit room whose legs pierce the floor into the gap below it.
    b.quads("table", &box_faces([0.8, 0.7, 0.8], [2.2, 0.75, 2.2], false), Some(wall));
    for (x, z) in [(0.85, 0.85), (2.1, 0.85), (0.85, 2.1), (2.1, 2.1)] {
        b.quads("table_leg", &box_faces([x, -0.3, z], [x + 0.05, 0.7, z + 0.05], false), Some(wall));
    }
    // A closed dark box under the lit room's floor, which the legs reach into.
    b.quads("cellar", &box_faces([0.5, -0.5, 0.5], [2.5, -0.01, 2.5], true), Some(wall));
    b
}

#[test]
fn no_light_leaks_through_walls() {
    let scene = load(&two_rooms());
    let accel = accel(&scene);
    let sol = radray_radiosity::solve(&scene, &accel, &hierarchical(), &NoProgress).unwrap();
    let lit = mean_on(&scene, &sol, "lit_room");
    let dark = mean_on(&scene, &sol, "dark_room");
    let cellar = mean_on(&scene, &sol, "cellar");
    println!("lit {lit:.4}, dark {dark:.3e}, cellar {cellar:.3e}, {} links", sol.stats.links);
    assert!(lit > 0.1, "the lit room is lit: {lit}");
    assert!(dark <= 1e-4 * lit, "the dark room gets {dark} of the lit room's {lit}");
    // The legs' faces are split where they pierce the floor, so no element straddles it and is
    // lit above and shines below (2% of the room reached the cellar before); what the cellar
    // still gets was 0.144% of the lit room's mean (6.250e-3 of 4.3479), and is none at all
    // since faces are also cut along the feet of what stands on them: held to 1e-5.
    bound::check("pierced floor: the cellar's light over the lit room's", cellar / lit, 0.0, 1e-5, bound::MARGIN);
}

#[test]
fn the_hierarchy_is_bit_identical_at_any_thread_count() {
    let scene = load(&radray_scenegen::scenes::cornell());
    let accel = accel(&scene);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| radray_radiosity::solve(&scene, &accel, &hierarchical(), &NoProgress).unwrap())
    };
    let (one, two) = (run(1), run(2));
    assert_eq!(one.leaves(), two.leaves());
    assert!(one.radiosity().iter().zip(two.radiosity()).all(|(a, b)| a.to_array().map(f32::to_bits) == b.to_array().map(f32::to_bits)));
}

#[test]
fn the_hierarchy_agrees_with_patch_and_element_on_the_cornell_box() {
    let scene = load(&radray_scenegen::scenes::cornell());
    let accel = accel(&scene);
    let h = radray_radiosity::solve(&scene, &accel, &hierarchical(), &NoProgress).unwrap();
    let p = radray_radiosity::solve(&scene, &accel, &Settings::default(), &NoProgress).unwrap();
    for surface in ["floor", "ceiling", "back_wall", "red_wall", "green_wall", "short_block", "tall_block"] {
        let (a, b) = (mean_on(&scene, &h, surface), mean_on(&scene, &p, surface));
        println!("{surface}: hierarchy {a:.4}, patch and element {b:.4}");
        assert!((a / b - 1.0).abs() < 0.04, "{surface}: {a} against {b}");
    }
}

#[test]
fn a_hierarchical_solution_saves_and_loads_unchanged() {
    // A furnished room: receivers are split while links are first made, and after solves, so
    // the saved splits must keep the order they were made in.
    let spec = radray_scenegen::office::OfficeSpec { rooms_x: 1, rooms_z: 1, shelves_per_room: 1, books_per_shelf: 60, desks_per_room: 1, round_tables: false, plants_per_room: 0, specular: false };
    let scene = load(&radray_scenegen::office::office_with(spec));
    let accel = accel(&scene);
    let solved = radray_radiosity::solve(&scene, &accel, &hierarchical(), &NoProgress).unwrap();
    let loaded = RadiositySolution::from_bytes(&scene, &solved.to_bytes(&scene)).unwrap();
    assert_eq!(solved.leaves(), loaded.leaves());
    for &e in solved.leaves() {
        assert_eq!(solved.radiosity()[e as usize], loaded.radiosity()[e as usize]);
        assert_eq!(solved.corners()[e as usize], loaded.corners()[e as usize]);
        assert_eq!(solved.direct_irradiance()[e as usize], loaded.direct_irradiance()[e as usize]);
    }
    assert_eq!(loaded.stats.strategy, "hierarchy", "the strategy is saved (the final gather's auto setting reads it)");
    // The direct share is what the emitters give: the light's own leaves, facing away from it,
    // get none of it, and the floor most of its irradiance.
    let share: f64 = solved.leaves().iter().map(|&e| solved.direct_irradiance()[e as usize].y as f64).sum::<f64>() / solved.leaves().iter().map(|&e| solved.irradiance()[e as usize].y as f64).sum::<f64>();
    assert!(share > 0.3 && share < 0.95, "direct share of the irradiance {share}");
}

/// A furnished office room (a desk with legs, a chair, a shelf of 60 books, ceiling lights in
/// their fittings) where every surface emits and reflects alike: every point of the closed room
/// sees only such surfaces, so B = E / (1 - R) wherever light is shared, whatever the furniture
/// hides. Visibility that blocks too much (or lets too much through) breaks it. The exceptions
/// are geometric: a light's fitting sees the light's black back, and legs standing on the floor
/// hide a patch of it, so the identity is held on the area-weighted mean.
#[test]
fn the_hierarchy_meets_the_furnace_identity_among_furniture() {
    let spec = radray_scenegen::office::OfficeSpec { rooms_x: 1, rooms_z: 1, shelves_per_room: 1, books_per_shelf: 60, desks_per_room: 1, round_tables: false, plants_per_room: 0, specular: false };
    let mut scene = load(&radray_scenegen::office::office_with(spec));
    let reflectance = 0.5;
    for m in &mut scene.materials {
        m.base_color = glam::Vec3::splat(reflectance);
        m.emission = glam::Vec3::ONE;
        m.double_sided = false;
    }
    let expected = std::f64::consts::PI / (1.0 - reflectance as f64);
    let accel = accel(&scene);
    let sol = radray_radiosity::solve(&scene, &accel, &hierarchical(), &NoProgress).unwrap();
    assert_eq!(sol.stats.strategy, "hierarchy");
    let mean = mean_red(&sol) / expected - 1.0;
    println!("furnished furnace: {} triangles, mean off by {mean:+.5}, {} links, {} leaves", scene.triangles.len(), sol.stats.links, sol.leaves().len());
    // Patch and element: -0.48% on this room, the fittings' and legs' share of it.
    assert!(mean.abs() < 0.01, "mean off by {mean}");
}

#[test]
fn refinement_stops_at_the_memory_budget_and_still_solves() {
    let scene = load(&furnace(0.5, 1.0));
    let accel = accel(&scene);
    let free = radray_radiosity::solve(&scene, &accel, &hierarchical(), &NoProgress).unwrap();
    assert_eq!(free.stats.threshold_raised, 1.0);
    let mut settings = hierarchical();
    let budget = free.stats.footprint_bytes / 3;
    settings.hierarchy.memory_budget = Some(budget);
    let tight = radray_radiosity::solve(&scene, &accel, &settings, &NoProgress).unwrap();
    println!(
        "free: {} links, {} bytes; budget {budget}: {} links, {} bytes, threshold x{}, {} links stopped later",
        free.stats.links, free.stats.footprint_bytes, tight.stats.links, tight.stats.footprint_bytes, tight.stats.threshold_raised, tight.stats.budget_stopped_links
    );
    assert!(tight.stats.threshold_raised > 1.0 && tight.stats.footprint_bytes <= budget && tight.stats.links < free.stats.links);
    // Coarser, but the light is all there: the furnace's mean still holds.
    let expected = std::f64::consts::PI / (1.0 - 0.5);
    let mean = mean_red(&tight) / expected - 1.0;
    assert!(mean.abs() < 5e-3, "mean off by {mean}");
    // A budget the coarsest level does not fit in is an error before any link is made.
    settings.hierarchy.memory_budget = Some(1000);
    match radray_radiosity::solve(&scene, &accel, &settings, &NoProgress) {
        Err(radray_radiosity::Error::TooLarge(m)) => assert!(m.contains("memory budget"), "{m}"),
        other => panic!("expected a too-large error, got {:?}", other.map(|s| s.stats.links)),
    }
}

/// Issue 13: Howell's parallel and perpendicular rectangles through the hierarchy's links (the
/// receiver's irradiance over pi from an emitter of radiance 1): its element-to-element factor
/// is the contour integral at fixed receiver points, so it is exact up to that quadrature.
#[test]
fn the_hierarchy_meets_howells_plates() {
    let mut s = hierarchical();
    s.solve.ambient = false;
    let mut worst = 0.0f64;
    for (a, b, c) in [(1.0f32, 1.0f32, 1.0f32), (2.0, 1.0, 0.5), (1.0, 1.0, 3.0)] {
        let emitter = [[0.0, c, 0.0], [a, c, 0.0], [a, c, b], [0.0, c, b]];
        let receiver = [[0.0, 0.0, 0.0], [0.0, 0.0, b], [a, 0.0, b], [a, 0.0, 0.0]];
        let (f, exact) = (receiver_form_factor(&pair(emitter, receiver), &s), parallel_rectangles(a as f64, b as f64, c as f64));
        println!("hierarchy: parallel {a}x{b} at {c}: {f:.6} vs {exact:.6}");
        worst = worst.max(rel(f, exact));
    }
    for (w, h, l) in [(1.0f32, 1.0f32, 1.0f32), (2.0, 0.5, 1.0), (0.5, 2.0, 1.5)] {
        let emitter = [[0.0, 0.0, 0.0], [l, 0.0, 0.0], [l, h, 0.0], [0.0, h, 0.0]];
        let receiver = [[0.0, 0.0, 0.0], [0.0, 0.0, w], [l, 0.0, w], [l, 0.0, 0.0]];
        let (f, exact) = (receiver_form_factor(&pair(emitter, receiver), &s), perpendicular_rectangles(w as f64, h as f64, l as f64));
        println!("hierarchy: perpendicular w {w} h {h} l {l}: {f:.6} vs {exact:.6}");
        worst = worst.max(rel(f, exact));
    }
    // Measured: 0.36% at worst (the 1 x 1 plates 3 apart).
    assert!(worst < 0.01, "worst relative error {worst}");
}

/// Shafts (`--link-shafts on`) only cull what cannot block a link's rays, so the solution is
/// the one the whole BVH gives, bit for bit: a furnished room (books pressed together, a
/// desk's legs) and a room lit through a pane (rays that pass panes by their shaft's list).
#[test]
fn shafts_change_no_visibility() {
    let spec = radray_scenegen::office::OfficeSpec { rooms_x: 1, rooms_z: 1, shelves_per_room: 1, books_per_shelf: 20, desks_per_room: 1, round_tables: false, plants_per_room: 0, specular: false };
    for (name, builder) in [("furnished room", radray_scenegen::office::office_with(spec)), ("window room", radray_scenegen::scenes::window_room())] {
        let scene = load(&builder);
        let accel = accel(&scene);
        let mut with = hierarchical();
        with.hierarchy.shafts = true;
        let (a, b) = (radray_radiosity::solve(&scene, &accel, &hierarchical(), &NoProgress).unwrap(), radray_radiosity::solve(&scene, &accel, &with, &NoProgress).unwrap());
        let [built, listed, candidates, empty] = b.stats.shafts;
        println!("{name}: {built} shafts, {listed} listed ({candidates} candidates), {empty} empty");
        assert!(listed > empty && empty > 0, "{name}: the shafts should be listed, some empty, to test anything");
        assert_eq!(a.stats.shafts[0], 0, "{name}: shafts off builds none");
        assert_eq!(a.leaves(), b.leaves(), "{name}");
        assert!(a.radiosity().iter().zip(b.radiosity()).all(|(x, y)| x == y), "{name}: shafts changed the solution");
    }
}

/// Issue 13: a mirror shows a receiver a grid of small lamps it cannot see directly; the
/// hierarchy lumps the lamps' clusters seen through the mirror into single virtual sources
/// where the links' oracle finds them small enough, patch and element sums every lamp's exact
/// clipped image. The receiver's light (all of it through the mirror) agrees within 2%, and
/// the hierarchy did lump.
#[test]
fn clusters_seen_in_a_mirror_are_lumped_and_match_every_polygon_seen_there() {
    let mut b = GltfBuilder::new();
    let mirror = b.material(MaterialDef::mirror("mirror", [0.9; 3]));
    let lamp = b.material(MaterialDef::emitter("lamp", [0.0; 3], [4.0, 3.0, 2.0]));
    let white = b.material(MaterialDef::diffuse("white", [0.5; 3]));
    b.quads("mirror", &[facing([[-0.8, -0.6, 0.0], [0.4, -0.6, 0.0], [0.4, 0.6, 0.0], [-0.8, 0.6, 0.0]], [0.0, 0.0, 1.0])], Some(mirror));
    // 8 x 8 lamps of 6 cm at z = 3 facing the mirror, behind the receiver's plane.
    let mut lamps = Vec::new();
    for i in 0..8 {
        for j in 0..8 {
            let (x, y) = (0.68 + 0.08 * i as f32, -0.32 + 0.08 * j as f32);
            lamps.push(facing([[x, y, 3.0], [x + 0.06, y, 3.0], [x + 0.06, y + 0.06, 3.0], [x, y + 0.06, 3.0]], [0.0, 0.0, 0.0]));
        }
    }
    b.quads("lamps", &lamps, Some(lamp));
    b.quads("receiver", &[facing([[-1.25, -0.25, 2.0], [-0.75, -0.25, 2.0], [-0.75, 0.25, 2.0], [-1.25, 0.25, 2.0]], [0.0, 0.0, 0.0])], Some(white));
    let scene = load(&b);
    let accel = accel(&scene);
    let hierarchy = radray_radiosity::solve(&scene, &accel, &hierarchical(), &NoProgress).unwrap();
    let mut pe = Settings::default();
    pe.hierarchy.mode = HierarchyMode::Off;
    pe.solve.tolerance = 1e-5;
    let patches = radray_radiosity::solve(&scene, &accel, &pe, &NoProgress).unwrap();
    assert_eq!((hierarchy.stats.strategy.as_str(), patches.stats.strategy.as_str()), ("hierarchy", "patch-element"));
    let (h, p) = (mean_on(&scene, &hierarchy, "receiver"), mean_on(&scene, &patches, "receiver"));
    assert!(p > 5e-3, "the receiver is lit through the mirror: {p}");
    assert!((h / p - 1.0).abs() < 0.02, "hierarchy {h}, patch and element {p}");
    assert!(hierarchy.stats.virtual_clusters > 0, "no cluster was lumped ({} virtual patches)", hierarchy.stats.virtual_pairs);
    eprintln!("receiver through the mirror: hierarchy {h:.5}, patch and element {p:.5} ({:+.2}%); {} lumped virtual clusters, {} virtual patches", (h / p - 1.0) * 100.0, hierarchy.stats.virtual_clusters, hierarchy.stats.virtual_pairs);
}
