//! Procedural offices, the scale pass one is for: rooms in a grid joined by doorways through
//! 0.1 m walls, desks and chairs on legs, shelves of books, round tables, lamps, plants as
//! finely tessellated spheres, and ceiling lights. [`office`] is about 15k triangles (three
//! rooms, about 1,200 books, six lights); [`office_floor`] is over 100k (six rooms, a dozen
//! lights); [`office_extended`] is over 50k with every extended effect (a window with a pane
//! and the sky outside, a wall mirror, a glass sphere, a translucent screen); [`office_with`]
//! builds any size, for scaling measurements.

use crate::scenes::uv_sphere;
use crate::{CameraDef, GltfBuilder, MaterialDef};

/// What an office holds.
#[derive(Clone, Copy, Debug)]
pub struct OfficeSpec {
    pub rooms_x: u32,
    pub rooms_z: u32,
    /// Book-shelf units per room (about 400 books each at the default density).
    pub shelves_per_room: u32,
    pub books_per_shelf: u32,
    pub desks_per_room: u32,
    /// Round tables with round-seated chairs, lamps and plants (the floor's furniture).
    pub round_tables: bool,
    pub plants_per_room: u32,
    /// The extended effects in the middle room of the last row: a window in its outer wall
    /// with a thin pane and a sky panel outside, a wall mirror, a glass sphere on the desk and
    /// a free-standing translucent screen.
    pub specular: bool,
}

const ROOM: f32 = 4.0;
const HEIGHT: f32 = 2.7;
const WALL: f32 = 0.1;
const DOOR_W: f32 = 0.9;
const DOOR_H: f32 = 2.1;
const FLOOR_GAP: f32 = 0.001;

/// The ~15k-triangle office of three rooms in a row.
pub fn office() -> GltfBuilder {
    office_with(OfficeSpec { rooms_x: 3, rooms_z: 1, shelves_per_room: 1, books_per_shelf: 400, desks_per_room: 1, round_tables: false, plants_per_room: 0, specular: false })
}

/// Three rooms of shelves and plants, over 50k triangles, with a window and pane, the sky
/// outside, a wall mirror, a glass sphere and a translucent screen in the middle room (its
/// camera `extended` shows them all).
pub fn office_extended() -> GltfBuilder {
    office_with(OfficeSpec { rooms_x: 3, rooms_z: 1, shelves_per_room: 2, books_per_shelf: 480, desks_per_room: 1, round_tables: false, plants_per_room: 2, specular: true })
}

/// The office floor of six rooms (3 x 2), over 100k triangles.
pub fn office_floor() -> GltfBuilder {
    office_with(OfficeSpec { rooms_x: 3, rooms_z: 2, shelves_per_room: 2, books_per_shelf: 480, desks_per_room: 2, round_tables: true, plants_per_room: 2, specular: false })
}

/// A small deterministic generator for the furniture's variety.
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f32 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((self.0 >> 40) as f32) / (1u64 << 24) as f32
    }
}

/// Quads gathered by surface, then written as one mesh each.
#[derive(Default)]
struct Parts {
    quads: Vec<[[f32; 3]; 4]>,
    tris: (Vec<[f32; 3]>, Vec<u32>),
}

impl Parts {
    /// The six faces of the box `lo`..`hi`, facing out; furniture standing on the floor is
    /// lifted off it by a millimetre, so that no two faces coincide.
    fn solid(&mut self, lo: [f32; 3], hi: [f32; 3]) {
        let lo = if lo[1] == 0.0 { [lo[0], FLOOR_GAP, lo[2]] } else { lo };
        self.quads.extend_from_slice(&box_faces(lo, hi));
    }

    /// A closed cylinder of `n` sides about the vertical axis at (`cx`, `cz`), facing out.
    fn cylinder(&mut self, cx: f32, cz: f32, r: f32, y0: f32, y1: f32, n: u32) {
        let y0 = if y0 == 0.0 { FLOOR_GAP } else { y0 };
        let (p, idx) = &mut self.tris;
        let base = p.len() as u32;
        for k in 0..n {
            let a = 2.0 * std::f32::consts::PI * k as f32 / n as f32;
            p.push([cx + r * a.cos(), y0, cz + r * a.sin()]);
            p.push([cx + r * a.cos(), y1, cz + r * a.sin()]);
        }
        let (bottom, top) = (p.len() as u32, p.len() as u32 + 1);
        p.push([cx, y0, cz]);
        p.push([cx, y1, cz]);
        for k in 0..n {
            let (a0, a1) = (base + 2 * k, base + 2 * ((k + 1) % n));
            // Side (outward), top (up), bottom (down).
            idx.extend_from_slice(&[a0, a0 + 1, a1 + 1, a0, a1 + 1, a1]);
            idx.extend_from_slice(&[top, a1 + 1, a0 + 1]);
            idx.extend_from_slice(&[bottom, a0, a1]);
        }
    }

    fn sphere(&mut self, centre: [f32; 3], r: f32, segments: u32, rings: u32) {
        let (sp, si) = uv_sphere(centre, r, segments, rings);
        let (p, idx) = &mut self.tris;
        let base = p.len() as u32;
        p.extend(sp);
        idx.extend(si.into_iter().map(|i| i + base));
    }

    fn write(self, b: &mut GltfBuilder, name: &str, material: usize) {
        if !self.quads.is_empty() {
            b.quads(name, &self.quads, Some(material));
        }
        if !self.tris.1.is_empty() {
            b.mesh(&format!("{name}_round"), self.tris.0, self.tris.1, Some(material));
        }
    }
}

/// The six faces of the box `lo`..`hi`, each counter-clockwise seen from outside.
pub fn box_faces(lo: [f32; 3], hi: [f32; 3]) -> [[[f32; 3]; 4]; 6] {
    let [x0, y0, z0] = lo;
    let [x1, y1, z1] = hi;
    [
        [[x0, y0, z0], [x0, y0, z1], [x0, y1, z1], [x0, y1, z0]],
        [[x1, y0, z0], [x1, y1, z0], [x1, y1, z1], [x1, y0, z1]],
        [[x0, y0, z0], [x1, y0, z0], [x1, y0, z1], [x0, y0, z1]],
        [[x0, y1, z0], [x0, y1, z1], [x1, y1, z1], [x1, y1, z0]],
        [[x0, y0, z0], [x0, y1, z0], [x1, y1, z0], [x1, y0, z0]],
        [[x0, y0, z1], [x1, y0, z1], [x1, y1, z1], [x0, y1, z1]],
    ]
}

/// An office of `spec`: see the module docs.
pub fn office_with(spec: OfficeSpec) -> GltfBuilder {
    let mut b = GltfBuilder::new();
    let wall = b.material(MaterialDef::diffuse("wall", [0.75, 0.73, 0.70]));
    let floor_m = b.material(MaterialDef::diffuse("carpet", [0.35, 0.33, 0.30]));
    let wood = b.material(MaterialDef::diffuse("wood", [0.55, 0.40, 0.25]));
    let metal = b.material(MaterialDef::diffuse("grey", [0.4, 0.4, 0.42]));
    let book_colours = [[0.6, 0.15, 0.1], [0.1, 0.25, 0.5], [0.15, 0.4, 0.2], [0.7, 0.6, 0.3], [0.3, 0.3, 0.3]];
    let books_m: Vec<usize> = book_colours.iter().enumerate().map(|(k, c)| b.material(MaterialDef::diffuse(&format!("book_{k}"), *c))).collect();
    let leaf = b.material(MaterialDef::diffuse("leaves", [0.15, 0.35, 0.1]));
    let light = b.material(MaterialDef::emitter("ceiling_light", [0.8; 3], [12.0, 11.5, 10.5]));
    let lamp_light = b.material(MaterialDef::emitter("lamp_light", [0.8; 3], [6.0, 5.0, 3.5]));
    let (mut walls, mut floors, mut woods, mut greys, mut leaves, mut lights, mut lamps) = (Parts::default(), Parts::default(), Parts::default(), Parts::default(), Parts::default(), Parts::default(), Parts::default());
    let mut books: Vec<Parts> = (0..books_m.len()).map(|_| Parts::default()).collect();
    let mut rng = Lcg(0x0FF1CE);
    let h = WALL / 2.0;
    for i in 0..spec.rooms_x {
        for j in 0..spec.rooms_z {
            // The room's interior.
            let (x0, x1) = (i as f32 * ROOM + h, (i + 1) as f32 * ROOM - h);
            let (z0, z1) = (j as f32 * ROOM + h, (j + 1) as f32 * ROOM - h);
            floors.quads.push([[x0, 0.0, z0], [x0, 0.0, z1], [x1, 0.0, z1], [x1, 0.0, z0]]);
            walls.quads.push([[x0, HEIGHT, z0], [x1, HEIGHT, z0], [x1, HEIGHT, z1], [x0, HEIGHT, z1]]);
            // Walls facing in, with a doorway towards the +x and +z neighbours (and from the
            // -x and -z ones).
            let door_x = |has: bool| has.then_some(0.5 * (z0 + z1));
            let door_z = |has: bool| has.then_some(0.5 * (x0 + x1));
            wall_x(&mut walls, x0, z0, z1, true, door_x(i > 0));
            wall_x(&mut walls, x1, z0, z1, false, door_x(i + 1 < spec.rooms_x));
            wall_z(&mut walls, z0, x0, x1, true, door_z(j > 0));
            let glazed = spec.specular && i == spec.rooms_x / 2 && j + 1 == spec.rooms_z;
            if glazed {
                window_wall(&mut walls, z1, x0, x1);
            } else {
                wall_z(&mut walls, z1, x0, x1, false, door_z(j + 1 < spec.rooms_z));
            }
            // Doorway reveals through the wall thickness towards +x and +z.
            if i + 1 < spec.rooms_x {
                let (a, c) = (0.5 * (z0 + z1) - DOOR_W / 2.0, 0.5 * (z0 + z1) + DOOR_W / 2.0);
                let (xa, xb) = (x1, x1 + WALL);
                walls.quads.push([[xa, 0.0, a], [xb, 0.0, a], [xb, DOOR_H, a], [xa, DOOR_H, a]]);
                walls.quads.push([[xa, 0.0, c], [xa, DOOR_H, c], [xb, DOOR_H, c], [xb, 0.0, c]]);
                walls.quads.push([[xa, DOOR_H, a], [xb, DOOR_H, a], [xb, DOOR_H, c], [xa, DOOR_H, c]]);
                floors.quads.push([[xa, 0.0, a], [xa, 0.0, c], [xb, 0.0, c], [xb, 0.0, a]]);
            }
            if j + 1 < spec.rooms_z {
                let (a, c) = (0.5 * (x0 + x1) - DOOR_W / 2.0, 0.5 * (x0 + x1) + DOOR_W / 2.0);
                let (za, zb) = (z1, z1 + WALL);
                walls.quads.push([[a, 0.0, za], [a, DOOR_H, za], [a, DOOR_H, zb], [a, 0.0, zb]]);
                walls.quads.push([[c, 0.0, za], [c, 0.0, zb], [c, DOOR_H, zb], [c, DOOR_H, za]]);
                // The lintel faces down and the threshold up, as those of the doorways along x.
                walls.quads.push([[a, DOOR_H, za], [c, DOOR_H, za], [c, DOOR_H, zb], [a, DOOR_H, zb]]);
                floors.quads.push([[a, 0.0, za], [a, 0.0, zb], [c, 0.0, zb], [c, 0.0, za]]);
            }
            // Two ceiling lights, facing down, 2 cm under the ceiling.
            for (fx, fz) in [(0.3, 0.5), (0.7, 0.5)] {
                let (cx, cz) = (x0 + fx * (x1 - x0), z0 + fz * (z1 - z0));
                let y = HEIGHT - 0.02;
                lights.quads.push([[cx - 0.15, y, cz - 0.6], [cx + 0.15, y, cz - 0.6], [cx + 0.15, y, cz + 0.6], [cx - 0.15, y, cz + 0.6]]);
                greys.solid([cx - 0.17, y + 0.002, cz - 0.62], [cx + 0.17, HEIGHT - 0.001, cz + 0.62]);
            }
            // Desks with legs and chairs, along the -z wall.
            for d in 0..spec.desks_per_room {
                let dx = x0 + 0.5 + d as f32 * 1.7;
                let (dz, w, depth) = (z0 + 0.3, 1.4, 0.7);
                woods.solid([dx, 0.72, dz], [dx + w, 0.75, dz + depth]);
                for (lx, lz) in [(dx + 0.03, dz + 0.03), (dx + w - 0.08, dz + 0.03), (dx + 0.03, dz + depth - 0.08), (dx + w - 0.08, dz + depth - 0.08)] {
                    greys.solid([lx, 0.0, lz], [lx + 0.05, 0.719, lz + 0.05]);
                }
                let (cx, cz) = (dx + 0.45, dz + depth + 0.25);
                chair(&mut greys, &mut woods, cx, cz, spec.round_tables);
            }
            // Shelves of books against the +x... -x wall.
            for s in 0..spec.shelves_per_room {
                let (sx, sz0) = (x0 + 0.02, z0 + 1.5 + s as f32 * 1.25);
                let (depth, width, boards) = (0.35, 1.2, 5u32);
                woods.solid([sx, 0.0, sz0], [sx + depth, 2.0, sz0 + 0.02]);
                woods.solid([sx, 0.0, sz0 + width - 0.02], [sx + depth, 2.0, sz0 + width]);
                let per_board = spec.books_per_shelf.div_ceil(boards);
                let mut placed = 0;
                for k in 0..boards {
                    let y = 0.05 + k as f32 * 0.38;
                    woods.solid([sx, y - 0.02, sz0 + 0.021], [sx + depth, y, sz0 + width - 0.021]);
                    // Books side by side along the board, as many as asked (thin ones if need be).
                    let room = width - 0.06;
                    let wide = room / per_board as f32;
                    let mut z = sz0 + 0.03;
                    for _ in 0..per_board {
                        if placed >= spec.books_per_shelf {
                            break;
                        }
                        let bw = wide * (0.75 + 0.2 * rng.next());
                        let bh = 0.18 + 0.12 * rng.next();
                        let bd = 0.2 + 0.1 * rng.next();
                        let colour = (rng.next() * books.len() as f32) as usize % books.len();
                        books[colour].solid([sx + 0.02, y + 0.001, z], [sx + 0.02 + bd, y + 0.001 + bh, z + bw]);
                        z += wide;
                        placed += 1;
                    }
                }
            }
            if spec.round_tables {
                // A round table with round-seated chairs and a lamp.
                let (tx, tz) = (x0 + 0.65 * (x1 - x0), z0 + 0.65 * (z1 - z0));
                woods.cylinder(tx, tz, 0.6, 0.72, 0.75, 48);
                greys.cylinder(tx, tz, 0.06, 0.0, 0.719, 16);
                for k in 0..3 {
                    let a = 2.0 * std::f32::consts::PI * k as f32 / 3.0;
                    chair(&mut greys, &mut woods, tx + 0.95 * a.cos() - 0.22, tz + 0.95 * a.sin() - 0.22, true);
                }
                greys.cylinder(tx + 0.3, tz, 0.08, 0.751, 0.77, 24);
                greys.cylinder(tx + 0.3, tz, 0.01, 0.771, 1.099, 8);
                lamps.cylinder(tx + 0.3, tz, 0.12, 1.1, 1.2, 32);
            }
            for p in 0..spec.plants_per_room {
                let (px, pz) = (x1 - 0.4, z0 + 0.5 + p as f32 * 1.5);
                greys.cylinder(px, pz, 0.15, 0.0, 0.35, 24);
                leaves.sphere([px, 0.71, pz], 0.35, 48, 24);
            }
        }
    }
    if spec.specular {
        extended_effects(&mut b, spec);
    }
    walls.write(&mut b, "walls", wall);
    floors.write(&mut b, "floor", floor_m);
    woods.write(&mut b, "wood", wood);
    greys.write(&mut b, "metal", metal);
    leaves.write(&mut b, "plants", leaf);
    lights.write(&mut b, "ceiling_lights", light);
    lamps.write(&mut b, "lamp", lamp_light);
    for (k, parts) in books.into_iter().enumerate() {
        parts.write(&mut b, &format!("books_{k}"), books_m[k]);
    }
    // Three views: from the first room's corner, along the row of rooms, and into the last room.
    let (w, d) = (spec.rooms_x as f32 * ROOM, spec.rooms_z as f32 * ROOM);
    let views = [
        ("corner", [ROOM - 0.4, 1.6, ROOM * 0.85], [-0.7, -0.25, -0.6]),
        ("along", [0.4, 1.5, ROOM * 0.5], [1.0, -0.12, 0.0]),
        ("last_room", [w - ROOM + 0.4, 1.7, d - 0.4], [0.6, -0.3, -0.7]),
    ];
    for (name, position, forward) in views {
        b.camera(CameraDef { name: name.into(), position, forward, up: [0.0, 1.0, 0.0], yfov: 1.1, aspect_ratio: 1.0 });
    }
    walk_camera(&mut b, spec, views.len());
    b
}

/// A fourth camera, `walk` (16:9), animated through the second room of the first row: where
/// there is a second row, 10 s from the room's desks through the doorway in its +z wall and
/// round the second row's table; in a single row, 5 s round the room (shelf, then desks). At
/// 1.6 m it clears every piece of furniture but the shelves, which it keeps away from. `index`
/// is the camera's.
fn walk_camera(b: &mut GltfBuilder, spec: OfficeSpec, index: usize) {
    if spec.rooms_x < 2 {
        return;
    }
    let key = |time: f32, position: [f32; 3], target: [f32; 3]| crate::WalkKey { time, position, target };
    let keys = if spec.rooms_z >= 2 {
        vec![
            key(0.0, [7.4, 1.6, 0.6], [6.0, 1.3, 4.0]),
            key(3.0, [6.0, 1.6, 3.5], [6.0, 1.4, 6.0]),
            key(5.0, [6.0, 1.6, 4.6], [5.0, 1.2, 7.0]),
            key(8.0, [6.8, 1.6, 5.2], [4.5, 1.0, 7.2]),
            key(10.0, [7.3, 1.6, 5.6], [4.2, 1.1, 6.2]),
        ]
    } else {
        vec![key(0.0, [7.5, 1.6, 3.5], [4.5, 1.0, 1.0]), key(2.5, [6.0, 1.5, 2.6], [4.2, 1.1, 2.2]), key(5.0, [5.0, 1.6, 3.3], [5.5, 0.9, 0.5])]
    };
    let (start, look) = (keys[0].position, keys[0].target);
    let forward = [look[0] - start[0], look[1] - start[1], look[2] - start[2]];
    b.camera(CameraDef { name: "walk".into(), position: start, forward, up: [0.0, 1.0, 0.0], yfov: 1.0, aspect_ratio: 16.0 / 9.0 });
    b.walk_camera("walk", index, &keys);
}

/// The window of the glazed room: its opening in the outer wall (x relative to the room's
/// `x0`, and height).
const WINDOW: (f32, f32, f32, f32) = (1.2, 2.8, 0.9, 2.1);

/// The outer wall at z = `z` (facing -z, into the room) from `x0` to `x1`, around the window
/// opening, with the opening's reveals through the wall's half thickness.
fn window_wall(walls: &mut Parts, z: f32, x0: f32, x1: f32) {
    let (wx0, wx1, wy0, wy1) = (x0 + WINDOW.0, x0 + WINDOW.1, WINDOW.2, WINDOW.3);
    for (a, c, y0, y1) in [(x0, wx0, 0.0, HEIGHT), (wx1, x1, 0.0, HEIGHT), (wx0, wx1, 0.0, wy0), (wx0, wx1, wy1, HEIGHT)] {
        walls.quads.push([[a, y0, z], [a, y1, z], [c, y1, z], [c, y0, z]]);
    }
    let z2 = z + WALL / 2.0;
    // Sill (up), head (down), jambs (facing into the opening).
    walls.quads.push([[wx0, wy0, z], [wx1, wy0, z], [wx1, wy0, z2], [wx0, wy0, z2]]);
    walls.quads.push([[wx0, wy1, z], [wx0, wy1, z2], [wx1, wy1, z2], [wx1, wy1, z]]);
    walls.quads.push([[wx0, wy0, z], [wx0, wy0, z2], [wx0, wy1, z2], [wx0, wy1, z]]);
    walls.quads.push([[wx1, wy0, z], [wx1, wy1, z], [wx1, wy1, z2], [wx1, wy0, z2]]);
}

/// The glazed room's specular and translucent surfaces, the sky outside its window and its
/// camera (see [`OfficeSpec::specular`]).
fn extended_effects(b: &mut GltfBuilder, spec: OfficeSpec) {
    let (i, j) = (spec.rooms_x / 2, spec.rooms_z - 1);
    let h = WALL / 2.0;
    let (x0, x1) = (i as f32 * ROOM + h, (i + 1) as f32 * ROOM - h);
    let (z0, z1) = (j as f32 * ROOM + h, (j + 1) as f32 * ROOM - h);
    let (wx0, wx1, wy0, wy1) = (x0 + WINDOW.0, x0 + WINDOW.1, WINDOW.2, WINDOW.3);
    let pane = b.material(MaterialDef::thin_window("window_pane", 1.5));
    b.quads("window_pane", &[[[wx0, wy0, z1 + h / 2.0], [wx0, wy1, z1 + h / 2.0], [wx1, wy1, z1 + h / 2.0], [wx1, wy0, z1 + h / 2.0]]], Some(pane));
    // The sky: a panel 0.6 m outside, facing the window, a metre wider than it on each side.
    let sky = b.material(MaterialDef::emitter("sky", [0.0; 3], [5.0, 5.6, 6.4]));
    let zs = z1 + h + 0.6;
    b.quads("sky", &[[[wx0 - 1.0, wy0 - 0.9, zs], [wx0 - 1.0, wy1 + 0.9, zs], [wx1 + 1.0, wy1 + 0.9, zs], [wx1 + 1.0, wy0 - 0.9, zs]]], Some(sky));
    // A mirror on the -x wall above the desk, 1 cm off it, facing +x.
    let mirror = b.material(MaterialDef::mirror("wall_mirror", [0.9, 0.9, 0.9]));
    let xm = x0 + 0.01;
    b.quads("wall_mirror", &[[[xm, 1.0, z0 + 0.2], [xm, 2.0, z0 + 0.2], [xm, 2.0, z0 + 1.3], [xm, 1.0, z0 + 1.3]]], Some(mirror));
    // A glass sphere on the desk (smooth, by its normals).
    let glass = b.material(MaterialDef::glass("glass_sphere", 1.5));
    let (r, centre) = (0.15, [x0 + 1.25, 0.75 + 0.15 + 0.002, z0 + 0.7]);
    let (p, idx) = uv_sphere(centre, r, 48, 24);
    let normals = crate::scenes::sphere_normals(centre, &p);
    b.mesh_with_normals("glass_sphere", p, normals, idx, Some(glass));
    // A free-standing translucent screen across the room, lit from both sides.
    let paper = b.material(MaterialDef::translucent("paper_screen", [0.85, 0.82, 0.75], 0.45, [1.0, 0.95, 0.85]));
    let xs = x0 + 1.0;
    b.quads("paper_screen", &[[[xs, 0.02, z0 + 1.8], [xs, 1.8, z0 + 1.8], [xs, 1.8, z0 + 3.1], [xs, 0.02, z0 + 3.1]]], Some(paper));
    b.camera(CameraDef { name: "extended".into(), position: [x1 - 0.25, 1.65, z0 + 0.3], forward: [-0.7, -0.14, 0.5], up: [0.0, 1.0, 0.0], yfov: 1.2, aspect_ratio: 1.0 });
}

/// A chair at (`x`, `z`) (its corner): four legs, a seat (round if `round`) and a back.
fn chair(greys: &mut Parts, woods: &mut Parts, x: f32, z: f32, round: bool) {
    for (lx, lz) in [(x, z), (x + 0.4, z), (x, z + 0.4), (x + 0.4, z + 0.4)] {
        greys.solid([lx, 0.0, lz], [lx + 0.04, 0.449, lz + 0.04]);
    }
    if round {
        woods.cylinder(x + 0.22, z + 0.22, 0.24, 0.45, 0.49, 24);
    } else {
        woods.solid([x, 0.45, z], [x + 0.44, 0.49, z + 0.44]);
    }
    woods.solid([x, 0.491, z + 0.4], [x + 0.44, 0.9, z + 0.44]);
}

/// The rectangles (along-wall from, to, height from, to) of a wall from `a0` to `a1` along
/// it, with a doorway centred at `door` if given: either side of it, and the lintel above.
fn wall_spans(a0: f32, a1: f32, door: Option<f32>) -> Vec<(f32, f32, f32, f32)> {
    match door {
        None => vec![(a0, a1, 0.0, HEIGHT)],
        Some(c) => vec![(a0, c - DOOR_W / 2.0, 0.0, HEIGHT), (c + DOOR_W / 2.0, a1, 0.0, HEIGHT), (c - DOOR_W / 2.0, c + DOOR_W / 2.0, DOOR_H, HEIGHT)],
    }
}

/// The wall at x = `x` from `z0` to `z1`, facing +x if `facing_plus` (else -x), with a doorway
/// centred at z = `door` if given.
fn wall_x(walls: &mut Parts, x: f32, z0: f32, z1: f32, facing_plus: bool, door: Option<f32>) {
    for (a, c, y0, y1) in wall_spans(z0, z1, door) {
        walls.quads.push(if facing_plus { [[x, y0, a], [x, y1, a], [x, y1, c], [x, y0, c]] } else { [[x, y0, a], [x, y0, c], [x, y1, c], [x, y1, a]] });
    }
}

/// The wall at z = `z` from `x0` to `x1`, facing +z if `facing_plus` (else -z), with a doorway
/// centred at x = `door` if given.
fn wall_z(walls: &mut Parts, z: f32, x0: f32, x1: f32, facing_plus: bool, door: Option<f32>) {
    for (a, c, y0, y1) in wall_spans(x0, x1, door) {
        walls.quads.push(if facing_plus { [[a, y0, z], [c, y0, z], [c, y1, z], [a, y1, z]] } else { [[a, y0, z], [a, y1, z], [c, y1, z], [c, y0, z]] });
    }
}
