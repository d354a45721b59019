//! The scene contract's geometry rules (../shared/SCENES.md, "sides"): coincident faces are one
//! sheet, and faces that pierce others are split where they cross them.

use radray_scene::{load_slice, Face, Scene};
use radray_scenegen::{CameraDef, GltfBuilder, MaterialDef};

type Quad = [[f32; 3]; 4];

fn camera(b: &mut GltfBuilder) {
    b.camera(CameraDef { name: "c".into(), position: [3.0, 1.0, 0.0], forward: [-1.0, 0.0, 0.0], up: [0.0, 1.0, 0.0], yfov: 1.0, aspect_ratio: 1.0 });
}

fn load(b: &GltfBuilder) -> Scene {
    load_slice(&b.to_glb(), "sheets.glb", None).unwrap()
}

/// The quad x = 0, y in [0, 2], z in [-1, 1], its front facing +x or (reversed) -x.
fn partition(facing_plus_x: bool) -> Quad {
    // (q1 - q0) x (q2 - q0) = (0, 0, 2) x (0, 2, 2) = (-4, 0, 0): this order faces -x.
    let q = [[0.0, 0.0, -1.0], [0.0, 0.0, 1.0], [0.0, 2.0, 1.0], [0.0, 2.0, -1.0]];
    if facing_plus_x {
        [q[3], q[2], q[1], q[0]]
    } else {
        q
    }
}

fn area_of(scene: &Scene, surface: &str, face: Face) -> f32 {
    scene.triangles.iter().filter(|t| scene.surfaces[t.surface as usize].name == surface && t.shows(face)).map(|t| 0.5 * t.cross().length()).sum()
}

/// A partition modelled as two double-sided quads back to back, triangulated along different
/// diagonals (each room its own box): one sheet, each of its sides shown by one face.
#[test]
fn two_double_sided_quads_back_to_back_are_one_sheet() {
    let mut b = GltfBuilder::new();
    let m = b.material(MaterialDef::diffuse("paint", [0.5; 3]).double_sided());
    b.quads("room_a_wall", &[partition(true)], Some(m));
    b.quads("room_b_wall", &[partition(false)], Some(m));
    camera(&mut b);
    let scene = load(&b);
    for face in [Face::Front, Face::Back] {
        let shown = area_of(&scene, "room_a_wall", face) + area_of(&scene, "room_b_wall", face);
        assert!((shown - 4.0).abs() < 1e-4, "{face:?}: {shown} m^2 shown, the sheet is 4 m^2");
    }
    // Shown on each side exactly once: area facing +x and facing -x, 4 m^2 each.
    let facing = |sign: f32| -> f32 {
        scene.triangles.iter().map(|t| {
            let n = t.cross().normalize();
            let a = 0.5 * t.cross().length();
            let front = if t.shows(Face::Front) && n.x * sign > 0.0 { a } else { 0.0 };
            let back = if t.shows(Face::Back) && -n.x * sign > 0.0 { a } else { 0.0 };
            front + back
        }).sum()
    };
    assert!((facing(1.0) - 4.0).abs() < 1e-4 && (facing(-1.0) - 4.0).abs() < 1e-4, "{} {}", facing(1.0), facing(-1.0));
    assert!(scene.warnings.iter().any(|w| w.contains("one sheet")), "{:?}", scene.warnings);
}

/// Two one-sided quads back to back are already one sheet with a face on each side: each keeps
/// its front, and its black back is hidden by the other's front.
#[test]
fn two_one_sided_quads_back_to_back_keep_their_fronts() {
    let mut b = GltfBuilder::new();
    let m = b.material(MaterialDef::diffuse("paint", [0.5; 3]));
    b.quads("a", &[partition(true)], Some(m));
    b.quads("b", &[partition(false)], Some(m));
    camera(&mut b);
    let scene = load(&b);
    assert_eq!(scene.triangles.len(), 4);
    for t in &scene.triangles {
        assert_eq!(t.hidden, [false, true], "each front shows, each back is hidden by the other's front");
    }
}

/// A rug on a floor, coincident with it: the smaller face shows; the floor is split around it and
/// loses the part under the rug (hidden on both sides), so its area shown is the rest.
#[test]
fn a_rug_on_a_floor_shows_and_the_floor_gives_way() {
    let mut b = GltfBuilder::new();
    let floor = b.material(MaterialDef::diffuse("floor", [0.5; 3]).double_sided());
    let rug = b.material(MaterialDef::diffuse("rug", [0.2, 0.1, 0.1]).double_sided());
    b.quads("floor", &[[[-2.0, 0.0, -2.0], [-2.0, 0.0, 2.0], [2.0, 0.0, 2.0], [2.0, 0.0, -2.0]]], Some(floor));
    b.quads("rug", &[[[-0.5, 0.0, -1.0], [-0.5, 0.0, 0.5], [1.0, 0.0, 0.5], [1.0, 0.0, -1.0]]], Some(rug));
    camera(&mut b);
    let scene = load(&b);
    let floor_up = area_of(&scene, "floor", Face::Front);
    assert!((floor_up - (16.0 - 2.25)).abs() < 1e-3, "the floor shows {floor_up} m^2, 16 less the rug's 2.25");
    assert!((area_of(&scene, "rug", Face::Front) - 2.25).abs() < 1e-4);
    assert!(scene.warnings.iter().any(|w| w.contains("differ in material") && w.contains("'rug' shows over 'floor'")), "{:?}", scene.warnings);
}

/// A table leg through a floor: its sides are split where they cross the floor, so the part
/// above and the part below are different triangles; the floor, which the leg only pierces,
/// is left whole.
#[test]
fn a_leg_through_a_floor_is_split_at_the_floor() {
    let mut b = GltfBuilder::new();
    let m = b.material(MaterialDef::diffuse("wood", [0.5; 3]));
    b.quads("floor", &[[[-2.0, 0.0, -2.0], [-2.0, 0.0, 2.0], [2.0, 0.0, 2.0], [2.0, 0.0, -2.0]]], Some(m));
    let (x0, x1, y0, y1, z0, z1) = (-0.05f32, 0.05, -0.3, 0.7, -0.05, 0.05);
    let sides: Vec<Quad> = vec![
        [[x0, y0, z0], [x1, y0, z0], [x1, y1, z0], [x0, y1, z0]],
        [[x1, y0, z1], [x0, y0, z1], [x0, y1, z1], [x1, y1, z1]],
        [[x0, y0, z1], [x0, y0, z0], [x0, y1, z0], [x0, y1, z1]],
        [[x1, y0, z0], [x1, y0, z1], [x1, y1, z1], [x1, y1, z0]],
    ];
    b.quads("leg", &sides, Some(m));
    camera(&mut b);
    let scene = load(&b);
    let floor: Vec<_> = scene.triangles.iter().filter(|t| scene.surfaces[t.surface as usize].name == "floor").collect();
    assert_eq!(floor.len(), 2, "the floor is pierced, not cut");
    for t in scene.triangles.iter().filter(|t| scene.surfaces[t.surface as usize].name == "leg") {
        let (lo, hi) = t.positions.iter().fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), p| (lo.min(p.y), hi.max(p.y)));
        assert!(lo >= -1e-6 || hi <= 1e-6, "a leg triangle spans the floor: y from {lo} to {hi}");
    }
    let area: f32 = scene.triangles.iter().filter(|t| scene.surfaces[t.surface as usize].name == "leg").map(|t| 0.5 * t.cross().length()).sum();
    assert!((area - 0.4).abs() < 1e-5, "the leg's sides keep their area: {area}");
}

/// A wall standing on a floor that runs on under it (a building on its ground): the floor is
/// cut along the wall's foot, so that no floor triangle lies on both sides of it, and keeps its
/// area; the edges along the foot are cut edges (pass one merges no quad and the display shares
/// no vertex across them). A leg's foot, under a thousandth of the scene's diagonal long, cuts
/// nothing.
#[test]
fn a_floor_is_cut_along_the_foot_of_a_wall_standing_on_it() {
    let mut b = GltfBuilder::new();
    let m = b.material(MaterialDef::diffuse("concrete", [0.5; 3]));
    b.quads("ground", &[[[-20.0, 0.0, -20.0], [-20.0, 0.0, 20.0], [20.0, 0.0, 20.0], [20.0, 0.0, -20.0]]], Some(m));
    // A wall from z = -1 to 2 at x = 0.5, and a 2 cm leg's side at x = 5.
    b.quads("wall", &[[[0.5, 0.0, -1.0], [0.5, 0.0, 2.0], [0.5, 2.5, 2.0], [0.5, 2.5, -1.0]]], Some(m));
    b.quads("leg", &[[[5.0, 0.0, 0.0], [5.0, 0.0, 0.02], [5.0, 0.7, 0.02], [5.0, 0.7, 0.0]]], Some(m));
    camera(&mut b);
    let scene = load(&b);
    let ground: Vec<_> = scene.triangles.iter().filter(|t| scene.surfaces[t.surface as usize].name == "ground").collect();
    assert!(ground.len() > 2, "the ground is cut: {} triangles", ground.len());
    let area: f32 = ground.iter().map(|t| 0.5 * t.cross().length()).sum();
    assert!((area - 1600.0).abs() < 1e-2, "the ground keeps its area: {area}");
    for t in &ground {
        // No triangle reaches across the foot: where it spans x = 0.5 it lies beside the wall.
        let (lo, hi) = t.positions.iter().fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), p| (lo.min(p.x), hi.max(p.x)));
        let (zlo, zhi) = t.positions.iter().fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), p| (lo.min(p.z), hi.max(p.z)));
        let beside = zhi <= -1.0 + 1e-4 || zlo >= 2.0 - 1e-4;
        assert!(lo >= 0.5 - 1e-4 || hi <= 0.5 + 1e-4 || beside, "a ground triangle spans the wall's foot: x {lo}..{hi}, z {zlo}..{zhi}");
        // The leg's foot cut nothing.
        assert!(lo >= 5.0 - 1e-4 || hi <= 5.0 + 1e-4 || !(zlo < 0.01 && zhi > 0.01) || t.positions.iter().all(|p| (p.x - 5.0).abs() > 1e-4), "cut at the leg");
    }
    // The edges along the wall's foot (x = 0.5, over z from -1 to 2; they run on to where the
    // line leaves the ground's pieces) are cut edges, and no others are.
    let keys = scene.vertex_keys();
    let mut covered = Vec::new();
    for [a, b] in &scene.cut_edges {
        let (a, b) = (keys.position(*a), keys.position(*b));
        assert!((a.x - 0.5).abs() < 1e-4 && (b.x - 0.5).abs() < 1e-4 && a.z.max(b.z) > -1.0 && a.z.min(b.z) < 2.0, "a cut edge off the foot: {a} {b}");
        covered.push((a.z.min(b.z), a.z.max(b.z)));
    }
    covered.sort_by(|a, b| a.0.total_cmp(&b.0));
    assert!(!covered.is_empty() && covered[0].0 <= -1.0 && covered.iter().fold(-1.0f64, |reach, c| if c.0 <= reach + 1e-6 { reach.max(c.1) } else { reach }) >= 2.0, "the foot is covered by cut edges: {covered:?}");
    // Standing on a floor is how rooms are built: no warning.
    assert!(!scene.warnings.iter().any(|w| w.contains("pierce") || w.contains("split")), "{:?}", scene.warnings);
}
