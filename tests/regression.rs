//! Regression tests named after what broke on scenes other people and tools made (issue 32),
//! each reduced to a small scene built here and judged against an oracle that does not come
//! from radray: the same room modelled another way, a conservation law, or zero.

mod common;

use glam::Vec3;
use radray_radiosity::{HierarchyMode, Settings};
use radray_scenegen::scenes::{facing, furnace, sphere_normals, uv_sphere};
use radray_scenegen::{CameraDef, GltfBuilder, LightDef, MaterialDef};
use radray_trace::RenderSettings;

type Quad = [[f32; 3]; 4];

fn hierarchy() -> Settings {
    let mut s = Settings::default();
    s.hierarchy.mode = HierarchyMode::On;
    s
}

fn mean(image: &radray_image::Image) -> Vec3 {
    image.pixels.iter().copied().sum::<Vec3>() / image.pixels.len() as f32
}

/// A wall in the plane x = `x` over z in [-d, d], y in [0, h], with a doorway (z0..z1, up to
/// `door_top`), as the grid of quads around it, fronts towards `towards`.
fn wall_with_door(x: f32, d: f32, h: f32, (z0, z1, door_top): (f32, f32, f32), towards: [f32; 3]) -> Vec<Quad> {
    let (zs, ys) = ([-d, z0, z1, d], [0.0, door_top, h]);
    let mut out = Vec::new();
    for i in 0..3 {
        for j in 0..2 {
            if (i, j) != (1, 0) {
                out.push(facing([[x, ys[j], zs[i]], [x, ys[j], zs[i + 1]], [x, ys[j + 1], zs[i + 1]], [x, ys[j + 1], zs[i]]], towards));
            }
        }
    }
    out
}

/// A room `w` x 2, `d` x 2 and `h` high about the y axis (x in [-w, w], z in [-d, d]), fronts
/// inward, as "walls", and its north wall (z = -d) as "north_wall" with an opening over x in
/// `ox` and y in `oy`, all of material `material`.
fn room_with_opening(b: &mut GltfBuilder, (w, d, h): (f32, f32, f32), (ox, oy): ([f32; 2], [f32; 2]), material: usize) {
    let c = [0.0, h / 2.0, 0.0];
    let (xs, ys) = ([-w, ox[0], ox[1], w], [0.0, oy[0], oy[1], h]);
    let mut north = Vec::new();
    for i in 0..3 {
        for j in 0..3 {
            if (i, j) != (1, 1) {
                north.push(facing([[xs[i], ys[j], -d], [xs[i + 1], ys[j], -d], [xs[i + 1], ys[j + 1], -d], [xs[i], ys[j + 1], -d]], c));
            }
        }
    }
    let shell = vec![
        facing([[-w, 0.0, -d], [w, 0.0, -d], [w, 0.0, d], [-w, 0.0, d]], c),
        facing([[-w, h, -d], [w, h, -d], [w, h, d], [-w, h, d]], c),
        facing([[-w, 0.0, -d], [-w, 0.0, d], [-w, h, d], [-w, h, -d]], c),
        facing([[w, 0.0, -d], [w, 0.0, d], [w, h, d], [w, h, -d]], c),
        facing([[-w, 0.0, d], [w, 0.0, d], [w, h, d], [-w, h, d]], c),
    ];
    b.quads("walls", &shell, Some(material));
    b.quads("north_wall", &north, Some(material));
}

/// Two rooms side by side (x in [-2, 0] and [0, 2]), a doorway between them and a lamp in the
/// west one; the partition at x = 0 is one double-sided wall, or (`duplicated`) two coincident
/// double-sided walls back to back, as a modeller who builds each room as its own box makes it.
fn two_rooms(duplicated: bool) -> GltfBuilder {
    let mut b = GltfBuilder::new();
    let (d, h) = (1.5f32, 2.5f32);
    let white = b.material(MaterialDef::diffuse("white", [0.7, 0.7, 0.68]).double_sided());
    let lamp = b.material(MaterialDef::emitter("lamp", [0.0; 3], [12.0, 11.0, 9.0]));
    let (west, east) = ([-1.0, h / 2.0, 0.0], [1.0, h / 2.0, 0.0]);
    for (name, c, x0, x1) in [("west_room", west, -2.0f32, 0.0f32), ("east_room", east, 0.0, 2.0)] {
        let shell = vec![
            facing([[x0, 0.0, -d], [x1, 0.0, -d], [x1, 0.0, d], [x0, 0.0, d]], c),
            facing([[x0, h, -d], [x1, h, -d], [x1, h, d], [x0, h, d]], c),
            facing([[x0, 0.0, -d], [x1, 0.0, -d], [x1, h, -d], [x0, h, -d]], c),
            facing([[x0, 0.0, d], [x1, 0.0, d], [x1, h, d], [x0, h, d]], c),
        ];
        b.quads(name, &shell, Some(white));
    }
    b.quads("west_end", &[facing([[-2.0, 0.0, -d], [-2.0, 0.0, d], [-2.0, h, d], [-2.0, h, -d]], west)], Some(white));
    b.quads("east_end", &[facing([[2.0, 0.0, -d], [2.0, 0.0, d], [2.0, h, d], [2.0, h, -d]], east)], Some(white));
    let door = (-0.4, 0.4, 2.0);
    b.quads("partition", &wall_with_door(0.0, d, h, door, west), Some(white));
    if duplicated {
        b.quads("partition_copy", &wall_with_door(0.0, d, h, door, east), Some(white));
    }
    b.quads("lamp", &[facing([[-1.3, h - 0.01, -0.3], [-0.7, h - 0.01, -0.3], [-0.7, h - 0.01, 0.3], [-1.3, h - 0.01, 0.3]], [-1.0, 0.0, 0.0])], Some(lamp));
    b.camera(CameraDef { name: "camera".into(), position: [1.8, 1.4, 1.3], forward: [-1.0, -0.25, -0.6], up: [0.0, 1.0, 0.0], yfov: 1.2, aspect_ratio: 1.0 });
    b
}

/// Issue 32: a partition modelled as two coincident double-sided quads back to back made the
/// two-room box 1.78 times brighter than the same partition as one quad (1.58 times in the
/// hierarchy), though a path tracer shows the same image for both. Coincident faces are one
/// sheet: both models now render alike, in both strategies (measured: means within 0.1%).
#[test]
fn a_partition_modelled_twice_is_one_sheet() {
    for (label, settings) in [("patch and element", Settings::default()), ("hierarchy", hierarchy())] {
        let render = |duplicated: bool| {
            let scene = common::scene_from(&two_rooms(duplicated), "two-rooms.glb");
            common::render(&scene, &settings, 64, 64, &RenderSettings { samples: 2, ..RenderSettings::default() }).0
        };
        let (once, twice) = (render(false), render(true));
        let ratio = mean(&twice.combined) / mean(&once.combined);
        println!("{label}: duplicated over single partition, mean ratio {ratio:?}");
        // Measured 1.0 exactly: one sheet either way, the same image (was held within 1%).
        common::bound::check(&format!("{label}: a partition modelled twice against once"), (ratio - Vec3::ONE).abs().max_element() as f64, 0.0, 1e-6, common::bound::MARGIN);
    }
}

/// A room lit by a lamp above a basement that nothing lights; a table's four legs go through
/// the floor into the basement (as furniture placed carelessly does). Unsplit, each leg's side
/// was one polygon above and below the floor, and carried the room's light down: about 1.4% of
/// the room's. Split where they pierce the floor, the legs carry none, and the basement stays
/// black: its surfaces receive nothing, in both strategies.
#[test]
fn legs_through_a_floor_leak_no_light_below_it() {
    let mut b = GltfBuilder::new();
    let (w, d, h, depth) = (1.5f32, 1.5f32, 2.5f32, 2.0f32);
    let white = b.material(MaterialDef::diffuse("white", [0.75; 3]).double_sided());
    let cellar = b.material(MaterialDef::diffuse("cellar", [0.75; 3]));
    let lamp = b.material(MaterialDef::emitter("lamp", [0.0; 3], [15.0; 3]));
    let room = [0.0, h / 2.0, 0.0];
    let quads_around = |lo: [f32; 3], hi: [f32; 3], towards: [f32; 3]| -> Vec<Quad> {
        let (x0, y0, z0, x1, y1, z1) = (lo[0], lo[1], lo[2], hi[0], hi[1], hi[2]);
        vec![
            facing([[x0, y0, z0], [x1, y0, z0], [x1, y0, z1], [x0, y0, z1]], towards),
            facing([[x0, y1, z0], [x1, y1, z0], [x1, y1, z1], [x0, y1, z1]], towards),
            facing([[x0, y0, z0], [x0, y0, z1], [x0, y1, z1], [x0, y1, z0]], towards),
            facing([[x1, y0, z0], [x1, y0, z1], [x1, y1, z1], [x1, y1, z0]], towards),
            facing([[x0, y0, z0], [x1, y0, z0], [x1, y1, z0], [x0, y1, z0]], towards),
            facing([[x0, y0, z1], [x1, y0, z1], [x1, y1, z1], [x0, y1, z1]], towards),
        ]
    };
    b.quads("room", &quads_around([-w, 0.0, -d], [w, h, d], room), Some(white));
    // The basement's ceiling is the room's floor seen from below (its own face, coincident).
    b.quads("basement", &quads_around([-w, -depth, -d], [w, 0.0, d], [0.0, -depth / 2.0, 0.0]), Some(cellar));
    b.quads("lamp", &[facing([[-0.3, h - 0.01, -0.3], [0.3, h - 0.01, -0.3], [0.3, h - 0.01, 0.3], [-0.3, h - 0.01, 0.3]], room)], Some(lamp));
    let mut table = Vec::new();
    for (x, z) in [(-0.5f32, -0.3f32), (0.5, -0.3), (-0.5, 0.3), (0.5, 0.3)] {
        // Each face turned away from the leg's axis.
        let leg = quads_around([x - 0.04, -0.4, z - 0.04], [x + 0.04, 0.7, z + 0.04], [x, 0.15, z]);
        table.extend(leg.into_iter().map(|q| [q[3], q[2], q[1], q[0]]));
    }
    b.quads("legs", &table, Some(white));
    b.camera(CameraDef { name: "camera".into(), position: [1.2, 1.6, 1.2], forward: [-1.0, -0.6, -1.0], up: [0.0, 1.0, 0.0], yfov: 1.2, aspect_ratio: 1.0 });
    let scene = common::scene_from(&b, "pierced.glb");
    assert!(scene.warnings.iter().any(|w| w.contains("pierce others")), "{:?}", scene.warnings);
    for (label, settings) in [("patch and element", Settings::default()), ("hierarchy", hierarchy())] {
        let (solution, _) = common::solve(&scene, &settings);
        let report = radray_radiosity::report::Report::new(&scene, &solution);
        let power = |name: &str| -> f64 { report.surfaces.iter().filter(|s| s.name == name).map(|s| s.area * s.irradiance.iter().sum::<f64>()).sum() };
        let (room, basement) = (power("room"), power("basement"));
        // What reaches the basement by the legs' lower pieces, over what the room receives.
        let below: f64 = report.surfaces.iter().filter(|s| s.name == "legs").map(|s| s.area * s.irradiance.iter().sum::<f64>()).sum::<f64>();
        println!("{label}: basement receives {basement:.3e} W against the room's {room:.3e} W (legs {below:.3e} W)");
        assert!(room > 0.0);
        // Measured: 5.7e-7 of the room's in patch and element (rounding), 1.06e-4 in the
        // hierarchy, whose clusters hold a leg's upper and lower pieces together and whose
        // links to them carry their mean where a bin holds both; before the split, 1.4%.
        let bound = if label == "hierarchy" { 1.5e-4 } else { 1e-6 };
        assert!(basement <= bound * room, "{label}: the basement receives {:.5}% of the room's light", 100.0 * basement / room);
    }
}

/// Issue 32: in scenes/sunlit-room.glb at 200x200, the pixel at (125, 21), where the north and
/// east walls meet, had direct light 0.536 where its eight neighbours had none: a shadow ray
/// from a point a micrometre beside the corner started past the other wall (the segment's
/// margin at its start was 1e-6 of its length, and a ray to the sun is four diagonals long).
/// No pixel of the direct layer is lit when all eight of its neighbours are dark.
#[test]
fn no_sunlight_through_the_corner_of_two_walls() {
    let scene = common::scene_from(&radray_scenegen::scenes::sunlit_room(), "sunlit-room.glb");
    let (frame, _) = common::render(&scene, &Settings::default(), 200, 200, &RenderSettings::default());
    let direct = frame.direct.as_ref().expect("the final gather's layer");
    let at = |x: i64, y: i64| -> f32 { if x < 0 || y < 0 || x >= 200 || y >= 200 { 0.0 } else { direct.pixels[(y * 200 + x) as usize].max_element() } };
    let mut isolated = Vec::new();
    for y in 0..200 {
        for x in 0..200 {
            let dark_around = (-1..=1).all(|dy| (-1..=1).all(|dx| (dx == 0 && dy == 0) || at(x + dx, y + dy) == 0.0));
            if at(x, y) > 0.0 && dark_around {
                isolated.push((x, y, at(x, y)));
            }
        }
    }
    println!("isolated lit pixels: {isolated:?}");
    assert_eq!(at(125, 21), 0.0);
    assert!(isolated.is_empty(), "{isolated:?}");
}

/// A closed ball of thin panes (glass exported without KHR_materials_volume, as Blender 3.4
/// does): a curved surface, ray-cast as glass is, not 2,000 planar reflectors (the plan made
/// 4,096 mirror-image chains of such a ball and dropped 2.6 million, and a room with it did not
/// finish in 10 minutes). Lossless in the white furnace, it keeps every pixel at 2.
#[test]
fn a_ball_of_thin_panes_is_ray_cast_and_keeps_the_furnace() {
    let mut b = furnace(0.5, 1.0);
    let pane = b.material(MaterialDef::thin_window("glass_ball", 1.5));
    let c = [0.05, -0.1, -0.15];
    let (positions, indices) = uv_sphere(c, 0.15, 48, 24);
    let normals = sphere_normals(c, &positions);
    b.mesh_with_normals("glass_ball", positions, normals, indices, Some(pane));
    let scene = common::scene_from(&b, "pane-ball-furnace.glb");
    let mut s = Settings::preset(radray_radiosity::Quality::Draft);
    s.solve.ambient = false;
    let (frame, solution) = common::render(&scene, &s, 48, 48, &RenderSettings { samples: 3, edge_samples: 3, raytrace: false, ..RenderSettings::default() });
    let plan = solution.stats.plan.join("\n");
    assert!(plan.contains("curved panes: glass_ball"), "{plan}");
    assert!(plan.contains("ray-cast extended form factors: on (glass_ball"), "{plan}");
    assert!(!plan.contains("glass_ball: "), "the ball is no reflector: {plan}");
    let through: usize = frame.specular_hit.iter().filter(|&&h| h).count();
    let m = mean(&frame.combined).x as f64;
    let off = frame.combined.pixels.iter().filter(|p| (p.x / 2.0 - 1.0).abs() > 0.03).count();
    println!("{through} pixels see the ball; mean {m:.4}; {off} pixels off by more than 3%");
    assert!(through > 100);
    // Measured 1.99961 (1.9988 before the solvers' stopping rule measured the change against
    // the scattered power; was held within 1% of 2).
    common::bound::check("a ball of panes in the furnace: mean against 2", (m / 2.0 - 1.0).abs(), 1.94e-4, 1e-4, common::bound::MARGIN);
    assert!(off * 50 < frame.combined.pixels.len(), "{off} pixels off by more than 3%");
}

/// A room lit only through a bay window of curved thin panes by a panel outside it: a slab
/// keeps a ray's direction whatever its shape, so pass one's visibility and pass two's shadow
/// rays pass the curved panes with T'(theta) as they do flat ones, and the ray-cast rows carry
/// only the panes' reflection (a path straight through counted there too would count the light
/// twice). With the final gather on and off, the room's mean agrees.
#[test]
fn the_final_gather_and_pass_one_agree_on_light_through_curved_panes() {
    let mut b = GltfBuilder::new();
    let (w, d, h) = (1.5f32, 1.5f32, 2.4f32);
    let c = [0.0, h / 2.0, 0.0];
    let white = b.material(MaterialDef::diffuse("white", [0.7; 3]));
    let sky = b.material(MaterialDef::emitter("sky", [0.0; 3], [6.0, 7.0, 8.0]));
    let pane = b.material(MaterialDef::thin_window("bay", 1.5));
    // The north wall with an opening x in [-0.6, 0.6], y in [0.6, 1.8], closed by a bay of 12
    // panes bowing outward, and a panel outside.
    room_with_opening(&mut b, (w, d, h), ([-0.6, 0.6], [0.6, 1.8]), white);
    let (mut positions, mut normals, mut indices) = (Vec::new(), Vec::new(), Vec::new());
    for k in 0..=12 {
        let a = std::f32::consts::PI * k as f32 / 12.0;
        let (x, z) = (-0.6 * a.cos(), -d - 0.35 * a.sin());
        let n = [-a.cos() / 0.6, 0.0, -a.sin() / 0.35];
        let l = (n[0] * n[0] + n[2] * n[2]).sqrt();
        for y in [0.6f32, 1.8] {
            positions.push([x, y, z]);
            normals.push([n[0] / l, 0.0, n[2] / l]);
        }
    }
    // Fronts outward, along the NORMALs (the loader drops normals against the winding).
    for k in 0..12u32 {
        let (a, b1, c1, d1) = (2 * k, 2 * k + 2, 2 * k + 3, 2 * k + 1);
        indices.extend_from_slice(&[a, c1, b1, a, d1, c1]);
    }
    // The bay's top and bottom are opaque: white half-discs closing it.
    let mut caps = Vec::new();
    for k in 0..12 {
        let (a0, a1) = (std::f32::consts::PI * k as f32 / 12.0, std::f32::consts::PI * (k + 1) as f32 / 12.0);
        for y in [0.6f32, 1.8] {
            let p0 = [-0.6 * a0.cos(), y, -d - 0.35 * a0.sin()];
            let p1 = [-0.6 * a1.cos(), y, -d - 0.35 * a1.sin()];
            caps.push(facing([[p0[0], y, -d], p0, p1, [p1[0], y, -d]], [0.0, 1.2, -d - 0.1]));
        }
    }
    b.quads("bay_caps", &caps, Some(white));
    b.mesh_with_normals("bay", positions, normals, indices, Some(pane));
    b.quads("sky", &[facing([[-1.5, 0.0, -d - 1.2], [1.5, 0.0, -d - 1.2], [1.5, 2.4, -d - 1.2], [-1.5, 2.4, -d - 1.2]], c)], Some(sky));
    b.camera(CameraDef { name: "camera".into(), position: [0.8, 1.5, 1.3], forward: [-0.5, -0.35, -1.0], up: [0.0, 1.0, 0.0], yfov: 1.2, aspect_ratio: 1.0 });
    let scene = common::scene_from(&b, "bay-window.glb");
    let settings = Settings::default();
    let (solution, accel) = common::solve(&scene, &settings);
    assert!(solution.stats.plan.iter().any(|l| l.contains("curved panes: bay")), "{:?}", solution.stats.plan);
    let view = radray_trace::View::new(&scene.cameras[0], 64, 64);
    let image = |final_gather: bool| {
        let r = RenderSettings { samples: 3, final_gather, raytrace: false, ..RenderSettings::default() };
        let frame = radray_trace::render(&scene, &accel, &solution, &view, &r, &radray_radiosity::NoProgress);
        // The room's diffuse pixels only: the bay itself shows the sky through it either way.
        let keep: Vec<bool> = frame.specular_hit.iter().zip(&frame.emitter_seen).map(|(s, e)| !s && !e).collect();
        let sum: Vec3 = frame.combined.pixels.iter().zip(&keep).filter(|(_, k)| **k).map(|(p, _)| *p).sum();
        sum / keep.iter().filter(|k| **k).count() as f32
    };
    let (on, off) = (image(true), image(false));
    println!("room's mean with the final gather {on:?}, without {off:?}");
    assert!(off.max_element() > 0.0);
    // Measured 1.0017 in every channel (was held within 3%).
    common::bound::check("a room behind a curved bay: the final gather on against off", (on / off - Vec3::ONE).abs().max_element() as f64, 1.71e-3, 1e-5, common::bound::MARGIN);
}

/// A directional light over a closed room reaches nothing inside, though every face of a
/// double-sided room faces it: patch and element gives no polygon finer patches (every
/// face did: a 2,300-triangle room's form factors took 271 s). The window room's sun reaches
/// its floor and box, whichever faces of the room are double-sided.
#[test]
fn only_the_polygons_the_sun_reaches_get_fine_patches() {
    // The sunlit polygons, and the polygons of the floor and the box (which the floor is cut
    // along the feet of).
    let sunlit = |b: &GltfBuilder| {
        let scene = common::scene_from(b, "sun.glb");
        let mesh = radray_radiosity::mesh::Mesh::build(&scene, Settings::default().sizes);
        let reached = mesh.polygons.iter().filter(|p| ["floor", "box"].contains(&scene.surfaces[p.surface as usize].name.as_str())).count();
        (mesh.sunlit_polygons, reached)
    };
    let mut closed = furnace(0.5, 0.0);
    closed.light(LightDef { name: "sun".into(), kind: "directional", color: [1.0; 3], intensity: 10.0, position: [0.0, 5.0, 0.0], direction: [0.3, -1.0, 0.2], cones: (0.0, 0.0), range: None });
    assert_eq!(sunlit(&closed).0, 0, "the sun cannot reach into a closed box");
    let room = radray_scenegen::scenes::sunlit_room();
    let (lit, reached) = sunlit(&room);
    assert!(lit >= 1 && lit <= reached, "the sun through the window reaches the floor and the box: {lit} polygons of their {reached}");
}

/// A room with an open window, the whole inside a box of inward-facing emitters (a sky box, as
/// the public living room and classroom are lit): every face of the sky box straddles the
/// horizon of every wall point. The final gather drew its shadow rays over whole emitter
/// triangles and took a triangle none of whose rays fell in front of the point as wholly seen,
/// so now and then a wall point got the whole sky: the final gather's direct light was 16
/// times too bright on average at a living room's wall (measured against cosine rays), this
/// room 3.5 times. Its rays are now drawn on the part in front of the point. Judged against
/// Mitsuba (reference/sky-box-room.exr, 4096 spp, of scenes/sky-box-room.glb, which this
/// builds) on 4x4 blocks outside the sky's pixels, solved by either strategy.
#[test]
fn the_final_gather_sees_a_sky_box_only_through_the_window() {
    let mut b = GltfBuilder::new();
    let (w, d, h) = (1.5f32, 1.5f32, 2.4f32);
    let white = b.material(MaterialDef::diffuse("white", [0.7; 3]).double_sided());
    let sky = b.material(MaterialDef::emitter("sky", [0.0; 3], [3.0, 3.5, 4.0]));
    room_with_opening(&mut b, (w, d, h), ([-0.5, 0.5], [0.8, 1.8]), white);
    // The sky box: 20 m a side around the room, its faces inward.
    let s = 10.0f32;
    let centre = [0.0, 0.0, 0.0];
    let sky_box = vec![
        facing([[-s, -s, -s], [s, -s, -s], [s, s, -s], [-s, s, -s]], centre),
        facing([[-s, -s, s], [s, -s, s], [s, s, s], [-s, s, s]], centre),
        facing([[-s, -s, -s], [-s, -s, s], [-s, s, s], [-s, s, -s]], centre),
        facing([[s, -s, -s], [s, -s, s], [s, s, s], [s, s, -s]], centre),
        facing([[-s, -s, -s], [s, -s, -s], [s, -s, s], [-s, -s, s]], centre),
        facing([[-s, s, -s], [s, s, -s], [s, s, s], [-s, s, s]], centre),
    ];
    b.quads("sky", &sky_box, Some(sky));
    b.camera(CameraDef { name: "camera".into(), position: [0.8, 1.5, 1.3], forward: [-0.5, -0.35, -1.0], up: [0.0, 1.0, 0.0], yfov: 1.2, aspect_ratio: 1.0 });
    let glb = b.to_glb();
    if let Some(path) = std::env::var_os("RADRAY_SAVE_SCENE") {
        std::fs::write(path, &glb).unwrap();
    }
    assert!(std::fs::read(common::repo_path("scenes/sky-box-room.glb")).unwrap() == glb, "scenes/sky-box-room.glb is not the scene built here: make it again (RADRAY_SAVE_SCENE) and its reference");
    let scene = common::scene_from(&b, "sky-box-room.glb");
    let reference = radray_image::exr_io::read_layer(&common::repo_path("reference/sky-box-room.exr"), "").expect("reference/sky-box-room.exr");
    for mode in [HierarchyMode::Auto, HierarchyMode::On] {
        let settings = Settings { hierarchy: radray_radiosity::HierarchySettings { mode, ..Settings::default().hierarchy }, ..Settings::default() };
        let (frame, solution) = common::render(&scene, &settings, 64, 64, &RenderSettings::default());
        let not_sky: Vec<bool> = frame.emitter_seen.iter().map(|e| !e).collect();
        let blocks = radray_image::metrics::compare(&frame.combined, &reference, 4, Some(&not_sky)).unwrap();
        let strategy = solution.stats.strategy;
        println!("sky-box room against Mitsuba ({strategy}): relative RMSE {:.4} on {} blocks, mean ratio {:?}", blocks.relative_rmse_all, blocks.compared, blocks.mean_ratio);
        // Measured: patch and element (auto) 8.40% on blocks, means 0.977; the hierarchy 8.13%
        // and 1.003. Before the solvers' stopping rule measured the change against the
        // scattered power (`a_room_in_a_sky_box_converges_as_the_direct_solve`), 21.15% and
        // 0.807 (patch and element): the room's light from the sky through the window stopped
        // after a few bounces. 3.5 times too bright before the final gather's rays were drawn
        // in front of the point. Most of what is left on blocks is the final gather's noise,
        // which shows as speckle on the walls the window lights: its 16 shadow rays a hit are
        // drawn over the sky box's faces and few pass the window (by an unmasked block measure
        // 12.6% at 16 rays, 6.8% at 64, 5.7% at 256; `--direct-rays`). Sampling such an
        // emitter by directions (cosine-weighted, with multiple importance) is the fix.
        let (measured_blocks, measured_means) = if mode == HierarchyMode::On { (0.0813, 3.28e-3) } else { (0.0840, 2.26e-2) };
        common::bound::check(&format!("sky-box room ({strategy}): blocks"), blocks.relative_rmse_all as f64, measured_blocks, 0.0, common::bound::MARGIN);
        common::bound::check(&format!("sky-box room ({strategy}): means"), (blocks.mean_ratio - Vec3::ONE).abs().max_element() as f64, measured_means, 0.0, common::bound::MARGIN);
    }
}

/// A closed room of double-sided sheets (walls, floor and ceiling each one quad thick, as the
/// public living room is modelled) inside a sky box: no light gets in, so every face inside
/// stays black in pass one, whichever strategy solves it. The hierarchy's clusters hold faces of
/// both sides of a sheet; light gathered at a cluster from the sky must not reach the faces
/// that look into the room.
#[test]
fn a_closed_room_of_double_sided_sheets_in_a_sky_box_stays_dark() {
    let mut b = GltfBuilder::new();
    let (w, d, h) = (2.0f32, 1.5f32, 2.5f32);
    let inside = [0.0, h / 2.0, 0.0];
    let white = b.material(MaterialDef::diffuse("white", [0.8; 3]).double_sided());
    let sky = b.material(MaterialDef::emitter("sky", [0.0; 3], [5.0, 6.0, 7.0]));
    let shell = [
        facing([[-w, 0.0, -d], [w, 0.0, -d], [w, 0.0, d], [-w, 0.0, d]], inside),
        facing([[-w, h, -d], [w, h, -d], [w, h, d], [-w, h, d]], inside),
        facing([[-w, 0.0, -d], [-w, 0.0, d], [-w, h, d], [-w, h, -d]], inside),
        facing([[w, 0.0, -d], [w, 0.0, d], [w, h, d], [w, h, -d]], inside),
        facing([[-w, 0.0, d], [w, 0.0, d], [w, h, d], [-w, h, d]], inside),
        facing([[-w, 0.0, -d], [w, 0.0, -d], [w, h, -d], [-w, h, -d]], inside),
    ];
    b.quads("room", &shell, Some(white));
    // Furniture, so that the room's clusters hold more than its shell.
    let mut boxes = Vec::new();
    for k in 0..6 {
        let x = -1.6 + 0.6 * k as f32;
        boxes.extend(radray_scenegen::office::box_faces([x, 0.02, -0.4], [x + 0.3, 0.4 + 0.2 * k as f32, 0.1]));
    }
    // And small cubes, small enough to gather the clusters around them by rays: a ray's hit
    // stands for a node small as seen, which may be a cluster of both faces of a sheet.
    for i in 0..10 {
        for j in 0..12 {
            let (x, z) = (-1.8 + 0.36 * i as f32, -1.3 + 0.22 * j as f32);
            let y = 1.2 + 0.05 * ((i + j) % 3) as f32;
            boxes.extend(radray_scenegen::office::box_faces([x, y, z], [x + 0.04, y + 0.04, z + 0.04]));
        }
    }
    b.quads("boxes", &boxes, Some(white));
    let s = 6.0f32;
    let sky_box = [
        facing([[-s, -s, -s], [s, -s, -s], [s, -s, s], [-s, -s, s]], inside),
        facing([[-s, s, -s], [s, s, -s], [s, s, s], [-s, s, s]], inside),
        facing([[-s, -s, -s], [-s, -s, s], [-s, s, s], [-s, s, -s]], inside),
        facing([[s, -s, -s], [s, -s, s], [s, s, s], [s, s, -s]], inside),
        facing([[-s, -s, s], [s, -s, s], [s, s, s], [-s, s, s]], inside),
        facing([[-s, -s, -s], [s, -s, -s], [s, s, -s], [-s, s, -s]], inside),
    ];
    b.quads("sky", &sky_box, Some(sky));
    let scene = common::scene_from(&b, "closed-room-in-sky.glb");
    for (name, settings) in [("patch and element", Settings::default()), ("hierarchy", hierarchy())] {
        let (solution, _) = common::solve(&scene, &settings);
        let surface = |n: &str| scene.surfaces.iter().position(|s| s.name == n).unwrap() as u32;
        let (room, boxes) = (surface("room"), surface("boxes"));
        // Every face looking into the room: the fronts of the shell (inward) and both faces of
        // the furniture; the shell's backs look out at the sky.
        let (mut brightest, mut outside) = (0.0f32, 0.0f32);
        for (t, tri) in scene.triangles.iter().enumerate() {
            let centroid = tri.positions.iter().copied().sum::<Vec3>() / 3.0;
            for face in [radray_scene::Face::Front, radray_scene::Face::Back] {
                let Some(point) = solution.surface(t as u32, centroid, face, false) else { continue };
                let b = point.radiosity.max_element();
                if tri.surface == boxes || (tri.surface == room && face == radray_scene::Face::Front) {
                    brightest = brightest.max(b);
                } else if tri.surface == room {
                    outside = outside.max(b);
                }
            }
        }
        println!("{name}: brightest face inside {brightest:.3e}, outside {outside:.3}; {:?} receivers gathered by rays", solution.stats.gathered_receivers);
        assert!(outside > 1.0, "{name}: the outside is lit");
        assert!(brightest <= 1e-6 * outside, "{name}: light inside a closed room, {brightest} (outside {outside})");
    }
}

/// A user is told where the light may be more than 10% off because the detail is small in the
/// scene: the sky-box room (8.4% on blocks against Mitsuba,
/// `the_final_gather_sees_a_sky_box_only_through_the_window`) and the reduced case sunlit-ground
/// (11%, tests/differential.rs) are warned of, by what the strategy that solves them does;
/// rooms whose detail fills them are not.
#[test]
fn a_room_small_in_its_scene_is_warned_of() {
    let settings = Settings::default();
    let warned = |file: &str| {
        let scene = radray_scene::load(&common::repo_path(file)).unwrap();
        radray_radiosity::scale_warning(&scene, &settings)
    };
    for file in ["scenes/sky-box-room.glb", "scenes/differential/sunlit-ground.glb"] {
        let w = warned(file).unwrap_or_else(|| panic!("{file}: no warning"));
        assert!(w.contains("more than 10% off") && w.contains("--element-size"), "{file}: {w}");
        let scene = radray_scene::load(&common::repo_path(file)).unwrap();
        let hierarchy = Settings { hierarchy: radray_radiosity::HierarchySettings { mode: HierarchyMode::On, ..settings.hierarchy }, ..settings };
        let w = radray_radiosity::scale_warning(&scene, &hierarchy).unwrap_or_else(|| panic!("{file}: no warning with the hierarchy"));
        assert!(w.contains("more than 10% off") && w.contains("at its own scale"), "{file}: {w}");
    }
    for file in ["scenes/cornell.glb", "scenes/window-room.glb", "scenes/sunlit-room.glb", "scenes/office-floor.glb"] {
        assert!(warned(file).is_none(), "{file}: {:?}", warned(file));
    }
}

/// Harness seed 85 (a partition, a sun, slivers, a textured floor and a sculpture of 4,600 tiny
/// triangles: 4,776 in all, under the 5,000 from which the hierarchy is chosen) stopped with
/// "too large: 53960 elements x 51109 patches" at defaults. Auto now takes the hierarchy where
/// patch and element would not fit, and says why; `--hierarchy off` still refuses it clearly.
#[test]
fn a_small_scene_patch_and_element_cannot_hold_takes_the_hierarchy() {
    let built = radray_scenegen::random::scene_with(85, &["partition", "sun", "slivers", "tiny", "textured"]);
    let scene = common::scene_from(&built.builder, "seed-85.glb");
    assert!(scene.triangles.len() < radray_radiosity::AUTO_HIERARCHY_TRIANGLES);
    let prepared = radray_radiosity::Prepared::new(&scene, &Settings::default()).unwrap();
    assert!(prepared.hierarchical && prepared.strategy_line.contains("more form factors than it holds"), "{}", prepared.strategy_line);
    let mut off = Settings::default();
    off.hierarchy.mode = radray_radiosity::HierarchyMode::Off;
    let err = radray_radiosity::Prepared::new(&scene, &off).err().expect("patch and element refuses it");
    assert!(err.to_string().contains("more form factors than radray will hold"), "{err}");
}

/// A room whose window looks out at a sky box: the sky's emission is most of every sum of B,
/// and its faces, which reflect nothing, most of the area. The iterative solvers stopped when
/// the last sweep's change over all of B, times 1 / (1 - the mean reflectance of every
/// surface), fell below the tolerance: after two or three sweeps here, with the room's
/// interreflection far from converged (the hierarchy's indirect light 36% short on a window
/// room like this one, patch and element's 3%; the sky-box room against Mitsuba 21% on blocks,
/// now 8.4%).
/// Judged against an exact oracle, the dense direct solve of the same form factors: Gauss-Seidel
/// must reach it to its tolerance on every interior leaf, and the hierarchy's interior must
/// scatter as much light as the direct solve's (its own links differ, so to what its
/// discretisation allows).
#[test]
fn a_room_in_a_sky_box_converges_as_the_direct_solve() {
    let scene = radray_scene::load(&common::repo_path("scenes/sky-box-room.glb")).expect("scenes/sky-box-room.glb");
    let solve = |solver: radray_radiosity::solve::Solver, mode: HierarchyMode| {
        let mut s = Settings::default();
        s.solve.solver = solver;
        s.hierarchy.mode = mode;
        s.refine.threshold = 0.0;
        // Elements of 0.04 of the diagonal: within the direct solve's 3000.
        s.sizes.element = 0.04;
        common::solve(&scene, &s).0
    };
    // The interior: faces inside the room's box turned into it; (scattered flux, per-leaf B).
    let interior = |sol: &radray_radiosity::RadiositySolution| {
        let mesh = sol.mesh();
        let centre = glam::DVec3::new(0.0, 1.2, 0.0);
        let mut leaves = Vec::new();
        let mut flux = 0.0f64;
        for &e in sol.leaves() {
            let el = &mesh.elements[e as usize];
            let poly = &mesh.polygons[el.polygon as usize];
            let c = mesh.rect_corners(el.polygon, el.rect).iter().sum::<glam::DVec3>() / 4.0;
            let inside = c.y > -1e-3 && c.y < 2.401 && c.x.abs() < 1.501 && c.z.abs() < 1.501;
            if poly.emission == Vec3::ZERO && inside && poly.normal.dot(centre - c) > 0.0 {
                let b = sol.radiosity()[e as usize];
                flux += b.y as f64 * el.area;
                leaves.push((e, b));
            }
        }
        (flux, leaves)
    };
    use radray_radiosity::solve::Solver;
    let (exact_flux, exact) = interior(&solve(Solver::Direct, HierarchyMode::Off));
    let (gs_flux, gs) = interior(&solve(Solver::GaussSeidel, HierarchyMode::Off));
    assert_eq!(exact.len(), gs.len());
    let worst = exact.iter().zip(&gs).map(|((e1, a), (e2, b))| {
        assert_eq!(e1, e2);
        ((*b - *a).abs().max_element() / a.max_element().max(1e-6)) as f64
    }).fold(0.0, f64::max);
    let (h_flux, _) = interior(&solve(Solver::GaussSeidel, HierarchyMode::On));
    println!("interior flux: direct solve {exact_flux:.4}, Gauss-Seidel {gs_flux:.4} (worst leaf {worst:.2e}), hierarchy {h_flux:.4}");
    // Measured: Gauss-Seidel's worst interior leaf 1.04% off the direct solve (its flux 0.7%
    // short: the tolerance is on all the light the surfaces scatter, the room's outside walls
    // in the sky's light most of it), the hierarchy's flux 1.34% over. Before, Gauss-Seidel's
    // interior flux was 26% short (17.85 against 24.15) and its worst leaf 39% off.
    common::bound::exact("sky-box room: Gauss-Seidel's worst interior leaf against the direct solve", worst, 1.04e-2);
    common::bound::exact("sky-box room: the hierarchy's interior flux against the direct solve's", (1.0 - h_flux / exact_flux).abs(), 1.34e-2);
}
