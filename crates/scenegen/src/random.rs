//! Random rooms for the differential harness (`scripts/differential.py`): structurally different
//! scenes of what real files hold (double-sided and duplicated geometry, pierced floors, panes,
//! glass, mirrors, mixed lights, bad triangulations), each made from a seed and a list of
//! features, so that a failing case can be made again and reduced by hand.
//!
//! Every scene is one room (x in [-w, w], z in [-d, d], y in [0, h]) with a window in its north
//! wall (z = -d) where a feature needs one, seen from its south half looking north. Features are
//! independent, so they combine at random; [`FEATURES`] lists and explains them.

use crate::scenes::{facing, sphere_normals, uv_sphere};
use crate::{CameraDef, GltfBuilder, LightDef, MaterialDef, TextureDef};

/// Every feature the generator can put in a room: its name and what it builds.
pub const FEATURES: &[(&str, &str)] = &[
    ("double_sided", "every opaque material double-sided (as Blender exports); without it, about a third are"),
    ("duplicate_partition", "a second room east of the first, each room its own box: the wall between them is two coincident quads back to back, with a doorway cut in both"),
    ("coincident", "a rug coincident with the floor and a poster coincident with a wall"),
    ("overlap", "two coplanar wall panels that partly overlap"),
    ("partition", "a free-standing zero-thickness double-sided panel"),
    ("pierce", "a lit basement under the floor: a table's legs pierce the floor into it, its ceiling coincident with the floor (the same material, double-sided), and the camera may be down there"),
    ("shelf_through_wall", "a board that pierces the west wall"),
    ("ceiling_lamp", "an emitting panel under the ceiling"),
    ("reflecting_emitter", "the emitters reflect as well (base colour 0.7)"),
    ("emitter_away", "an emitting panel facing the ceiling (a cove light)"),
    ("lamp_box", "an emitter inside an open-bottomed box hanging from the ceiling (a shaded lamp)"),
    ("textured_emitter", "a wall panel with a striped emissive texture"),
    ("window_emitter", "an emitting panel 1 m outside the window, the whole inside a black box"),
    ("pane", "a flat thin pane (index 1.5) in the window"),
    ("curved_pane", "a curved thin-glass screen of 24 faces with NORMALs"),
    ("glass_flat", "a flat-shaded glass ball (KHR_materials_volume)"),
    ("glass_smooth", "a smooth glass ball (KHR_materials_volume, NORMALs)"),
    ("glass_panes", "a smooth closed ball of thin panes (transmission without volume, as Blender 3.4 exports glass)"),
    ("mirror", "a one-face mirror on the west wall"),
    ("mirror_many", "a faceted mirror pillar of 12 faces"),
    ("glossy", "a glossy metal panel (GGX, roughness 0.3)"),
    ("sun", "a sun shining in through the window"),
    ("point", "a point light 10 cm from a wall"),
    ("spot", "a spot light near a wall, aimed down it"),
    ("t_junctions", "the east wall split so that vertices lie inside its neighbours' edges"),
    ("slivers", "the west wall triangulated as a fan of slivers"),
    ("tiny", "a sculpture of about 4,600 tiny triangles"),
    ("textured", "a checkered floor texture"),
    ("mask", "an alpha-masked grille (alphaMode MASK)"),
    ("ground", "a sunlit ground 60 m across outside the open window, the room's floor the middle of its one quad (as the public classroom's floor is its 221 m ground); brings the sun unless a sky box lights it"),
    ("sky_box", "an emissive sky box 60 m across (a half box standing on the ground, with it) seen through the open window, as converted public interiors have"),
];

/// Features added after the harness's first rooms, each drawn (with the same probability, from
/// a stream of its own) only for seeds from the one given, so that every earlier seed still
/// makes the room its row in `docs/differential.md` was rendered from.
const LATER: &[(&str, u64)] = &[("ground", 200), ("sky_box", 200)];

/// The features that light a room: a scene has at least one.
const LIGHTS: &[&str] = &["ceiling_lamp", "emitter_away", "lamp_box", "textured_emitter", "window_emitter", "sun", "point", "spot"];

/// A generated scene and what it holds.
pub struct Generated {
    pub builder: GltfBuilder,
    /// The features it was built with, in [`FEATURES`]'s order.
    pub features: Vec<&'static str>,
}

/// Whether `name` is a feature.
pub fn is_feature(name: &str) -> bool {
    FEATURES.iter().any(|(f, _)| *f == name)
}

/// The scene of `seed`: each feature drawn with probability 0.22, then at least one light
/// (and the [`LATER`] features, drawn apart).
pub fn random_scene(seed: u64) -> Generated {
    let mut rng = Rng(seed ^ 0x5eed_0f_5ce9e5);
    let mut chosen: Vec<&'static str> = FEATURES.iter().map(|(f, _)| *f).filter(|f| !LATER.iter().any(|(g, _)| g == f)).filter(|_| rng.next() < 0.22).collect();
    if !chosen.iter().any(|f| LIGHTS.contains(f)) {
        chosen.push(LIGHTS[(rng.next() * LIGHTS.len() as f32) as usize % LIGHTS.len()]);
    }
    for (k, &(f, since)) in LATER.iter().enumerate() {
        if seed >= since && Rng(seed ^ 0x1a7e_f05c_e9e5 ^ (k as u64) << 56).next() < 0.22 {
            chosen.push(f);
        }
    }
    scene_with(seed, &chosen)
}

/// The scene of `seed` with exactly `features` (names from [`FEATURES`]; unknown ones are
/// ignored, and a scene with no light gets the ceiling lamp).
pub fn scene_with(seed: u64, features: &[&str]) -> Generated {
    let mut on: Vec<&'static str> = FEATURES.iter().map(|(f, _)| *f).filter(|f| features.contains(f)).collect();
    // Added features keep FEATURES' order.
    let add = |on: &mut Vec<&'static str>, f: &'static str| {
        on.push(f);
        on.sort_by_key(|f| FEATURES.iter().position(|(g, _)| g == f));
    };
    // The sun that lights the ground.
    if on.contains(&"ground") && !on.contains(&"sun") && !on.contains(&"sky_box") {
        add(&mut on, "sun");
    }
    if !on.iter().any(|f| LIGHTS.contains(f) || *f == "sky_box") {
        add(&mut on, "ceiling_lamp");
    }
    // The pane outside which the window's emitter stands.
    if on.contains(&"window_emitter") && !on.contains(&"pane") {
        add(&mut on, "pane");
    }
    let builder = Room::new(seed, &on).build();
    Generated { builder, features: on }
}

/// Half the side of the `ground` feature's ground.
const GROUND_HALF: f32 = 30.0;

/// SplitMix64, floats in [0, 1).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f32 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 40) as f32 / (1u64 << 24) as f32
    }

    fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.next()
    }
}

type P = [f32; 3];
type Quad = [P; 4];

struct Room<'a> {
    rng: Rng,
    on: &'a [&'static str],
    b: GltfBuilder,
    w: f32,
    d: f32,
    h: f32,
    /// The window opening in the north wall: x0, x1, y0, y1.
    window: [f32; 4],
    /// Points worth looking at.
    targets: Vec<P>,
    /// The material of both copies of a duplicated partition.
    partition_material: usize,
    floor_material: usize,
    /// The floor's material and texture coordinates (the basement's ceiling repeats them).
    floor: (usize, Option<Vec<[f32; 2]>>),
    wall_material: usize,
}

impl<'a> Room<'a> {
    fn new(seed: u64, on: &'a [&'static str]) -> Room<'a> {
        let mut rng = Rng(seed.wrapping_mul(0x2545_f491_4f6c_dd1d) ^ 0x0dd_ba11);
        let (w, d, h) = (rng.range(1.6, 2.8), rng.range(1.6, 2.8), rng.range(2.4, 3.2));
        let ww = rng.range(0.5, 0.9).min(w - 0.4);
        let window = [-ww, ww, rng.range(0.7, 1.0), rng.range(1.8, 2.1).min(h - 0.3)];
        Room { rng, on, b: GltfBuilder::new(), w, d, h, window, targets: Vec::new(), partition_material: 0, floor_material: 0, floor: (0, None), wall_material: 0 }
    }

    fn has(&self, f: &str) -> bool {
        self.on.contains(&f)
    }

    fn needs_window(&self) -> bool {
        self.has("pane") || self.has("sun") || self.has("window_emitter") || self.has("ground") || self.has("sky_box")
    }

    /// A diffuse material of a random colour (channels in `lo..hi`), double-sided where the
    /// feature says so or, without it, a third of the time.
    fn diffuse(&mut self, name: &str, lo: f32, hi: f32) -> usize {
        let c = [self.rng.range(lo, hi), self.rng.range(lo, hi), self.rng.range(lo, hi)];
        let two = self.has("double_sided") || self.rng.next() < 0.33;
        let m = MaterialDef { double_sided: two, ..MaterialDef::diffuse(name, c) };
        self.b.material(m)
    }

    fn emitter(&mut self, name: &str, radiance: [f32; 3]) -> usize {
        let base = if self.has("reflecting_emitter") { [0.7; 3] } else { [0.0; 3] };
        let two = self.has("double_sided");
        self.b.material(MaterialDef { double_sided: two, ..MaterialDef::emitter(name, base, radiance) })
    }

    /// The floor, facing into the room.
    fn floor_quad(&self) -> Quad {
        let (w, d) = (self.w, self.d);
        facing([[-w, 0.0, -d], [w, 0.0, -d], [w, 0.0, d], [-w, 0.0, d]], [0.0, self.h / 2.0, 0.0])
    }

    fn build(mut self) -> GltfBuilder {
        let (w, d, h) = (self.w, self.d, self.h);
        let centre = [0.0, h / 2.0, 0.0];
        let wall = self.diffuse("walls", 0.35, 0.8);
        let floor_colour = self.diffuse("floor", 0.2, 0.6);
        let ceiling = self.diffuse("ceiling", 0.6, 0.85);
        (self.floor_material, self.wall_material) = (floor_colour, wall);
        // Floor, textured or plain: the room's own, or the ground's quad around it.
        let floor_quad = if self.has("ground") {
            let g = GROUND_HALF;
            facing([[-g, 0.0, -g], [g, 0.0, -g], [g, 0.0, g], [-g, 0.0, g]], [0.0, self.h / 2.0, 0.0])
        } else {
            self.floor_quad()
        };
        if self.has("textured") {
            let n = 16u32;
            let mut rgb = Vec::new();
            for y in 0..n {
                for x in 0..n {
                    let v: [u8; 3] = if (x / 2 + y / 2) % 2 == 0 { [200, 170, 120] } else { [60, 40, 30] };
                    rgb.extend_from_slice(&v);
                }
            }
            let two = self.has("double_sided") || self.has("pierce");
            let m = self.b.material(MaterialDef { texture: Some(TextureDef { width: n, height: n, rgb }), double_sided: two, ..MaterialDef::diffuse("checker_floor", [1.0; 3]) });
            let uvs: Vec<[f32; 2]> = floor_quad.iter().map(|p| [(p[0] + w) / 1.5, (p[2] + d) / 1.5]).collect();
            self.b.mesh_with("floor", floor_quad.to_vec(), None, Some(uvs.clone()), vec![0, 1, 2, 0, 2, 3], Some(m));
            self.floor = (m, Some(uvs));
        } else {
            if self.has("pierce") {
                self.b.set_double_sided(floor_colour);
            }
            self.b.quads("floor", &[floor_quad], Some(floor_colour));
            self.floor = (floor_colour, None);
        }
        self.b.quads("ceiling", &[facing([[-w, h, -d], [w, h, -d], [w, h, d], [-w, h, d]], centre)], Some(ceiling));
        // North wall, with the window's opening where one is needed.
        let hole = self.needs_window().then_some(self.window);
        let north = grid_wall(|u, v| [u, v, -d], [-w, w], [0.0, h], hole, centre);
        self.b.quads("north_wall", &north, Some(wall));
        self.b.quads("south_wall", &[facing([[-w, 0.0, d], [w, 0.0, d], [w, h, d], [-w, h, d]], centre)], Some(wall));
        self.west_wall(wall, centre);
        self.east_wall(wall, centre);
        if self.needs_window() {
            let [x0, x1, y0, y1] = self.window;
            self.targets.push([0.0, (y0 + y1) / 2.0, -d]);
            if self.has("pane") {
                let pane = self.b.material(MaterialDef::thin_window("pane", 1.5));
                self.b.quads("window_pane", &[facing([[x0, y0, -d], [x1, y0, -d], [x1, y1, -d], [x0, y1, -d]], centre)], Some(pane));
            }
        }
        self.lights(centre);
        self.furniture(centre);
        self.camera();
        self.b
    }

    /// The west wall (x = -w): one quad, or a fan of slivers; a mirror or a shelf on it.
    fn west_wall(&mut self, wall: usize, centre: P) {
        let (w, d, h) = (self.w, self.d, self.h);
        if self.has("slivers") {
            // A fan from the bottom-south corner to 40 points along the far edges: long thin
            // triangles, as a careless triangulator makes.
            let apex = [-w, 0.0, d];
            let mut rim: Vec<P> = (0..=20).map(|k| [-w, h * k as f32 / 20.0, -d]).collect();
            rim.extend((1..=20).map(|k| [-w, h, -d + 2.0 * d * k as f32 / 20.0]));
            let mut positions = vec![apex];
            positions.extend(rim.iter().copied());
            let mut indices = Vec::new();
            for k in 1..positions.len() as u32 - 1 {
                let tri = [apex, positions[k as usize], positions[k as usize + 1]];
                // Front towards the room's centre (+x).
                let n = cross(sub(tri[1], tri[0]), sub(tri[2], tri[0]));
                if n[0] > 0.0 {
                    indices.extend_from_slice(&[0, k, k + 1]);
                } else {
                    indices.extend_from_slice(&[0, k + 1, k]);
                }
            }
            self.b.mesh("west_wall", positions, indices, Some(wall));
        } else {
            self.b.quads("west_wall", &[facing([[-w, 0.0, -d], [-w, 0.0, d], [-w, h, d], [-w, h, -d]], centre)], Some(wall));
        }
        if self.has("mirror") {
            let mirror = self.b.material(MaterialDef::mirror("mirror", [0.9, 0.9, 0.9]));
            let (z0, z1, y0, y1) = (-0.5 * d, 0.2 * d, 0.9, 1.9f32.min(h - 0.2));
            let x = -w + 0.01;
            self.b.quads("wall_mirror", &[facing([[x, y0, z0], [x, y0, z1], [x, y1, z1], [x, y1, z0]], centre)], Some(mirror));
            self.targets.push([x, (y0 + y1) / 2.0, (z0 + z1) / 2.0]);
        }
        if self.has("shelf_through_wall") {
            let board = self.diffuse("shelf", 0.4, 0.7);
            let (z0, z1) = (0.1 * d, 0.6 * d);
            let quads = box_quads([-w - 0.3, 1.2, z0], [-w + 0.35, 1.24, z1]);
            self.b.quads("shelf", &quads, Some(board));
            self.targets.push([-w + 0.2, 1.2, (z0 + z1) / 2.0]);
        }
    }

    /// The east wall (x = +w): one quad or a T-junction pattern, with a doorway into a second
    /// room modelled as its own box where the partition is duplicated.
    fn east_wall(&mut self, wall: usize, centre: P) {
        let (w, d, h) = (self.w, self.d, self.h);
        let door = [-0.2 * d - 0.45, -0.2 * d + 0.45, 0.0, 2.0f32.min(h - 0.2)];
        let duplicate = self.has("duplicate_partition");
        let mut quads: Vec<Quad> = if duplicate {
            grid_wall(|u, v| [w, v, u], [-d, d], [0.0, h], Some(door), centre)
        } else if self.has("t_junctions") {
            // Left half one quad, right half two stacked quads, then the top row split in three
            // against a bottom row of two: vertices inside neighbours' edges.
            let zm = 0.1 * d;
            vec![
                [[w, 0.0, -d], [w, 0.0, zm], [w, h, zm], [w, h, -d]],
                [[w, 0.0, zm], [w, 0.0, d], [w, h / 2.0, d], [w, h / 2.0, zm]],
                [[w, h / 2.0, zm], [w, h / 2.0, 0.6 * d], [w, h, 0.6 * d], [w, h, zm]],
                [[w, h / 2.0, 0.6 * d], [w, h / 2.0, d], [w, h, d], [w, h, 0.6 * d]],
            ]
            .into_iter()
            .map(|q| facing(q, centre))
            .collect()
        } else {
            vec![facing([[w, 0.0, -d], [w, 0.0, d], [w, h, d], [w, h, -d]], centre)]
        };
        if duplicate {
            let c = [0.6, 0.58, 0.5];
            self.partition_material = self.b.material(MaterialDef::diffuse("partition_wall", c).double_sided());
        }
        self.b.quads("east_wall", &quads, Some(if duplicate { self.partition_material } else { wall }));
        if duplicate {
            // The second room: x in [w, w + w2], its own box with its own west wall coincident
            // with the first room's east wall, facing the other way.
            // Both copies of the partition are of one double-sided material, so that a path
            // tracer, which meets either copy at random, shows the same sheet whichever it meets.
            let w2 = w + 2.0;
            let c2 = [(w + w2) / 2.0, h / 2.0, 0.0];
            let wall2 = self.diffuse("walls_east_room", 0.35, 0.8);
            quads = grid_wall(|u, v| [w, v, u], [-d, d], [0.0, h], Some(door), c2);
            self.b.quads("east_room_west_wall", &quads, Some(self.partition_material));
            let rest = vec![
                facing([[w, 0.0, -d], [w2, 0.0, -d], [w2, 0.0, d], [w, 0.0, d]], c2),
                facing([[w, h, -d], [w2, h, -d], [w2, h, d], [w, h, d]], c2),
                facing([[w2, 0.0, -d], [w2, 0.0, d], [w2, h, d], [w2, h, -d]], c2),
                facing([[w, 0.0, -d], [w2, 0.0, -d], [w2, h, -d], [w, h, -d]], c2),
                facing([[w, 0.0, d], [w2, 0.0, d], [w2, h, d], [w, h, d]], c2),
            ];
            self.b.quads("east_room", &rest, Some(wall2));
            self.targets.push([w, 1.0, (door[0] + door[1]) / 2.0]);
        }
    }

    fn lights(&mut self, centre: P) {
        let (w, d, h) = (self.w, self.d, self.h);
        let strength = self.rng.range(8.0, 20.0);
        let warm = [strength, strength * 0.9, strength * 0.75];
        if self.has("ceiling_lamp") {
            let lamp = self.emitter("ceiling_lamp", warm);
            let (x, z, s) = (self.rng.range(-0.3, 0.3) * w, self.rng.range(-0.2, 0.3) * d, self.rng.range(0.25, 0.5));
            let y = h - 0.01;
            self.b.quads("ceiling_lamp", &[facing([[x - s, y, z - s], [x + s, y, z - s], [x + s, y, z + s], [x - s, y, z + s]], [x, 0.0, z])], Some(lamp));
        }
        if self.has("emitter_away") {
            let lamp = self.emitter("cove_light", [strength * 0.8, strength * 0.85, strength]);
            let (x, z, y) = (-0.5 * w, 0.45 * d, (h - 0.6).max(1.8));
            self.b.quads("cove_light", &[facing([[x - 0.4, y, z - 0.3], [x + 0.4, y, z - 0.3], [x + 0.4, y, z + 0.3], [x - 0.4, y, z + 0.3]], [x, h, z])], Some(lamp));
        }
        if self.has("lamp_box") {
            let lamp = self.emitter("lamp_bulb", [strength * 2.0, strength * 1.8, strength * 1.4]);
            let shade = self.diffuse("lamp_shade", 0.5, 0.8);
            let (x, z) = (0.2 * w, -0.3 * d);
            let (top, bottom, s) = (h - 0.15, h - 0.55, 0.25);
            // The shade: four sides and a top, faces outward, open at the bottom.
            let sides: Vec<Quad> = box_quads([x - s, bottom, z - s], [x + s, top, z + s]).into_iter().filter(|q| !(q[0][1] == bottom && q[1][1] == bottom && q[2][1] == bottom)).collect();
            self.b.quads("lamp_shade", &sides, Some(shade));
            let y = top - 0.02;
            let e = 0.15;
            self.b.quads("lamp_bulb", &[facing([[x - e, y, z - e], [x + e, y, z - e], [x + e, y, z + e], [x - e, y, z + e]], [x, 0.0, z])], Some(lamp));
            self.targets.push([x, bottom, z]);
        }
        if self.has("textured_emitter") {
            let n = 8u32;
            let mut rgb = Vec::new();
            for _y in 0..n {
                for x in 0..n {
                    let v = if x % 2 == 0 { 255u8 } else { 40 };
                    rgb.extend_from_slice(&[v, v, v]);
                }
            }
            let base = if self.has("reflecting_emitter") { [0.7; 3] } else { [0.0; 3] };
            let m = self.b.material(MaterialDef { emissive_texture: Some(TextureDef { width: n, height: n, rgb }), ..MaterialDef::emitter("striped_panel", base, [strength * 0.8, strength * 0.7, strength * 0.5]) });
            let x = w - 0.02;
            let (z0, z1, y0, y1) = (0.25 * d, 0.75 * d, 1.3, 2.0f32.min(h - 0.3));
            let q = facing([[x, y0, z0], [x, y0, z1], [x, y1, z1], [x, y1, z0]], centre);
            let uvs = q.iter().map(|p| [(p[2] - z0) / (z1 - z0), (y1 - p[1]) / (y1 - y0)]).collect();
            self.b.mesh_with("striped_panel", q.to_vec(), None, Some(uvs), vec![0, 1, 2, 0, 2, 3], Some(m));
            self.targets.push([x, (y0 + y1) / 2.0, (z0 + z1) / 2.0]);
        }
        if self.has("window_emitter") {
            let sky = self.b.material(MaterialDef::emitter("sky_panel", [0.0; 3], [8.0, 9.0, 10.0]));
            let z = -d - 1.0;
            self.b.quads("sky_panel", &[facing([[-w, 0.2, z], [w, 0.2, z], [w, h, z], [-w, h, z]], centre)], Some(sky));
            // The black box around it all.
            let black = self.b.material(MaterialDef::diffuse("black_box", [0.0; 3]));
            let (lo, hi) = ([-w - 1.0, -1.0, -d - 2.0], [w + 4.0, h + 1.0, d + 1.0]);
            let inward: Vec<Quad> = box_quads(lo, hi).into_iter().map(|q| [q[3], q[2], q[1], q[0]]).collect();
            self.b.quads("black_box", &inward, Some(black));
        }
        if self.has("sky_box") {
            // Inward faces; standing on the ground (which is its floor), else closed below.
            let g = GROUND_HALF;
            let sky = self.b.material(MaterialDef { double_sided: false, ..MaterialDef::emitter("sky", [0.0; 3], [0.4, 0.55, 0.75]) });
            let lo = if self.has("ground") { 0.0 } else { -g };
            let inward: Vec<Quad> = box_quads([-g, lo, -g], [g, g, g]).into_iter().map(|q| [q[3], q[2], q[1], q[0]]).filter(|q| lo < 0.0 || q.iter().any(|p| p[1] > 0.0)).collect();
            self.b.quads("sky", &inward, Some(sky));
        }
        if self.has("sun") {
            // From the north, through the window, onto the floor.
            let elevation = self.rng.range(0.45, 0.95);
            let dx = self.rng.range(-0.3, 0.3);
            let dir = normalize([dx, -elevation.sin(), elevation.cos()]);
            let e = self.rng.range(10.0, 30.0);
            self.b.light(LightDef { name: "sun".into(), kind: "directional", color: [1.0, 0.93, 0.8], intensity: e, position: [0.0, h + 2.0, -d - 2.0], direction: dir, cones: (0.0, 0.0), range: None });
        }
        if self.has("point") {
            let p = [-w + 0.1, self.rng.range(1.2, 2.0), self.rng.range(-0.3, 0.4) * d];
            self.b.light(LightDef { name: "point".into(), kind: "point", color: [1.0, 0.9, 0.75], intensity: self.rng.range(3.0, 8.0), position: p, direction: [0.0, -1.0, 0.0], cones: (0.0, 0.0), range: None });
            self.targets.push([-w, 1.0, p[2]]);
        }
        if self.has("spot") {
            let p = [w - 0.15, h - 0.2, self.rng.range(-0.5, 0.0) * d];
            let dir = normalize([0.25, -1.0, 0.1]);
            self.b.light(LightDef { name: "spot".into(), kind: "spot", color: [0.9, 0.95, 1.0], intensity: self.rng.range(10.0, 25.0), position: p, direction: dir, cones: (0.25, 0.55), range: None });
            self.targets.push([w, 0.8, p[2]]);
        }
    }

    fn furniture(&mut self, centre: P) {
        let (w, d, h) = (self.w, self.d, self.h);
        let mut on_table = [-0.4 * w, 0.0, -0.25 * d];
        if self.has("pierce") {
            // A basement under the floor, lit by its own lamp, its ceiling coincident with the
            // floor (the two face away from each other); the table's legs go through both.
            let depth = 2.3;
            let c2 = [0.0, -depth / 2.0, 0.0];
            let basement = self.diffuse("basement", 0.4, 0.8);
            let quads: Vec<Quad> = box_quads([-w, -depth, -d], [w, 0.0, d]).into_iter().map(|q| facing(q, c2)).filter(|q| q.iter().any(|p| p[1] != 0.0)).collect();
            self.b.quads("basement", &quads, Some(basement));
            // Its ceiling is the floor again, wound the other way: the same material (made
            // double-sided for it), so the sheet is one whichever face a ray meets, as
            // SCENES.md's rule needs to be unambiguous. (Faces of different materials, or
            // one-sided faces back to back, make which one shows arbitrary: a reference could
            // not judge the floor.)
            let (material, uvs) = self.floor.clone();
            let mut ceiling = self.floor_quad();
            ceiling.reverse();
            let uvs = uvs.map(|mut uv| {
                uv.reverse();
                uv
            });
            self.b.mesh_with("basement_ceiling", ceiling.to_vec(), None, uvs, vec![0, 1, 2, 0, 2, 3], Some(material));
            let lamp = self.emitter("basement_lamp", [6.0, 6.0, 6.0]);
            let y = -0.01;
            let (x, z) = (0.3 * w, 0.3 * d);
            self.b.quads("basement_lamp", &[facing([[x - 0.25, y, z - 0.25], [x + 0.25, y, z - 0.25], [x + 0.25, y, z + 0.25], [x - 0.25, y, z + 0.25]], c2)], Some(lamp));
        }
        {
            let wood = self.diffuse("table", 0.3, 0.7);
            let [tx, _, tz] = on_table;
            let (hx, hz, top) = (0.5, 0.35, 0.72);
            let mut quads = box_quads([tx - hx, top - 0.04, tz - hz], [tx + hx, top, tz + hz]);
            let below = if self.has("pierce") { -0.3 } else { 0.0 };
            for (sx, sz) in [(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)] {
                let (lx, lz) = (tx + sx * (hx - 0.06), tz + sz * (hz - 0.06));
                let mut leg = box_quads([lx - 0.03, below, lz - 0.03], [lx + 0.03, top - 0.04, lz + 0.03]);
                if below == 0.0 {
                    // Legs standing on the floor have no bottom face.
                    leg.retain(|q| !(q.iter().all(|p| p[1] == 0.0)));
                }
                quads.extend(leg);
            }
            self.b.quads("table", &quads, Some(wood));
            on_table[1] = top;
            self.targets.push([tx, top, tz]);
        }
        if self.has("coincident") {
            // Of their hosts' materials: where coincident faces differ, which one shows is
            // arbitrary (SCENES.md), in a path tracer too, so only duplication is judged.
            // (A textured floor has no plain material to lend: its rug is left out.)
            let (x0, x1, z0, z1) = (-0.3 * w, 0.5 * w, -0.1 * d, 0.6 * d);
            if !self.has("textured") {
                let rug = self.floor_material;
                self.b.quads("rug", &[facing([[x0, 0.0, z0], [x1, 0.0, z0], [x1, 0.0, z1], [x0, 0.0, z1]], centre)], Some(rug));
            }
            let poster = if self.has("duplicate_partition") { self.partition_material } else { self.wall_material };
            let (z0, z1, y0, y1) = (0.3 * d, 0.75 * d, 1.1, 1.8);
            self.b.quads("poster", &[facing([[w, y0, z0], [w, y0, z1], [w, y1, z1], [w, y1, z0]], centre)], Some(poster));
            self.targets.push([w, 1.4, 0.5 * d]);
        }
        if self.has("overlap") {
            let a = self.diffuse("panel", 0.2, 0.9);
            let bm = a;
            let z = d - 0.02;
            let (xa, xb) = (-0.6 * w, -0.1 * w);
            self.b.quads("panel_a", &[facing([[xa, 0.8, z], [xa + 0.8 * w, 0.8, z], [xa + 0.8 * w, 1.8, z], [xa, 1.8, z]], centre)], Some(a));
            self.b.quads("panel_b", &[facing([[xb, 1.2, z], [xb + 0.6 * w, 1.2, z], [xb + 0.6 * w, 2.2, z], [xb, 2.2, z]], centre)], Some(bm));
        }
        if self.has("partition") {
            let panel = self.b.material(MaterialDef::diffuse("partition", [0.7, 0.65, 0.6]).double_sided());
            let x = 0.55 * w;
            self.b.quads("partition", &[[[x, 0.0, 0.0], [x, 0.0, 0.5 * d], [x, 1.7, 0.5 * d], [x, 1.7, 0.0]]], Some(panel));
            self.targets.push([x, 1.0, 0.25 * d]);
        }
        if self.has("glass_flat") || self.has("glass_smooth") || self.has("glass_panes") {
            let r = 0.25;
            let c = [0.35 * w, r + 0.001, -0.35 * d];
            let (kind, name) = if self.has("glass_panes") {
                (MaterialDef::thin_window("glass_ball", 1.5), "glass_ball")
            } else {
                (MaterialDef::glass("glass_ball", 1.5), "glass_ball")
            };
            let m = self.b.material(kind);
            let smooth = self.has("glass_smooth") || self.has("glass_panes");
            let (seg, rings) = if self.has("glass_panes") { (48, 24) } else if smooth { (32, 16) } else { (16, 8) };
            let (positions, indices) = uv_sphere(c, r, seg, rings);
            let normals = smooth.then(|| sphere_normals(c, &positions));
            self.b.mesh_with(name, positions, normals, None, indices, Some(m));
            self.targets.push(c);
        }
        if self.has("curved_pane") {
            let m = self.b.material(MaterialDef::thin_window("curved_screen", 1.5));
            let (cx, cz, r, top) = (0.1 * w, 0.15 * d, 0.5, 1.3);
            let (mut positions, mut normals, mut indices) = (Vec::new(), Vec::new(), Vec::new());
            for k in 0..=24 {
                let a = std::f32::consts::PI * (0.15 + 0.7 * k as f32 / 24.0);
                let (x, z) = (cx + r * a.cos(), cz - r * a.sin());
                positions.push([x, 0.0, z]);
                positions.push([x, top, z]);
                normals.push([a.cos(), 0.0, -a.sin()]);
                normals.push([a.cos(), 0.0, -a.sin()]);
            }
            for k in 0..24u32 {
                let (a, b2, c2, d2) = (2 * k, 2 * k + 2, 2 * k + 3, 2 * k + 1);
                indices.extend_from_slice(&[a, d2, c2, a, c2, b2]);
            }
            // Front faces outward (towards the normals).
            let tri = [positions[0], positions[1], positions[3]];
            if dot(cross(sub(tri[1], tri[0]), sub(tri[2], tri[0])), normals[0]) < 0.0 {
                for t in indices.chunks_mut(3) {
                    t.swap(1, 2);
                }
            }
            self.b.mesh_with("curved_screen", positions, Some(normals), None, indices, Some(m));
            self.targets.push([cx, 0.8, cz - r]);
        }
        if self.has("mirror_many") {
            let m = self.b.material(MaterialDef::mirror("mirror_pillar", [0.85, 0.85, 0.9]));
            let (cx, cz, r) = (0.5 * w, 0.1 * d, 0.18);
            let mut quads = Vec::new();
            for k in 0..12 {
                let (a0, a1) = (std::f32::consts::TAU * k as f32 / 12.0, std::f32::consts::TAU * (k + 1) as f32 / 12.0);
                let (p0, p1) = ([cx + r * a0.cos(), 0.0, cz + r * a0.sin()], [cx + r * a1.cos(), 0.0, cz + r * a1.sin()]);
                let q = [p0, p1, [p1[0], h, p1[2]], [p0[0], h, p0[2]]];
                let mid = 0.5 * (a0 + a1);
                let out = [cx + 2.0 * r * mid.cos(), h / 2.0, cz + 2.0 * r * mid.sin()];
                quads.push(facing(q, out));
            }
            self.b.quads("mirror_pillar", &quads, Some(m));
            self.targets.push([cx, 1.2, cz]);
        }
        if self.has("glossy") {
            let m = self.b.material(MaterialDef::glossy_metal("glossy_panel", [0.9, 0.8, 0.6], 0.3));
            let z = d - 0.05;
            let (x0, x1) = (0.2 * w, 0.8 * w);
            self.b.quads("glossy_panel", &[facing([[x0, 0.5, z], [x1, 0.5, z], [x1, 1.9, z], [x0, 1.9, z]], centre)], Some(m));
        }
        if self.has("tiny") {
            let m = self.diffuse("sculpture", 0.4, 0.8);
            let c = [on_table[0], on_table[1] + 0.2, on_table[2]];
            let (positions, indices) = uv_sphere(c, 0.18, 64, 37);
            self.b.mesh("sculpture", positions, indices, Some(m));
            self.targets.push(c);
        }
        if self.has("mask") {
            let n = 16u32;
            let mut rgb = Vec::new();
            for y in 0..n {
                for x in 0..n {
                    let a = if (x % 4 < 2) && (y % 4 < 2) { 0u8 } else { 255 };
                    rgb.extend_from_slice(&[220, 200, 160, a]);
                }
            }
            let two = true;
            let m = self.b.material(MaterialDef { texture: Some(TextureDef { width: n, height: n, rgb }), alpha_cutoff: Some(0.5), double_sided: two, ..MaterialDef::diffuse("grille", [1.0; 3]) });
            let (x0, x1, z) = (-0.5 * w, 0.1 * w, 0.25 * d);
            let q = [[x0, 0.2, z], [x1, 0.2, z], [x1, 1.9, z], [x0, 1.9, z]];
            let uvs = q.iter().map(|p| [(p[0] - x0) / 0.4, (1.9 - p[1]) / 0.4]).collect();
            self.b.mesh_with("grille", q.to_vec(), None, Some(uvs), vec![0, 1, 2, 0, 2, 3], Some(m));
        }
    }

    fn camera(&mut self) {
        let (w, d) = (self.w, self.d);
        let basement = self.has("pierce") && self.rng.next() < 0.35;
        let (position, target) = if basement {
            ([self.rng.range(-0.4, 0.4) * w, -0.9, 0.85 * d], [-0.4 * w, -0.8, -0.25 * d])
        } else {
            let position = [self.rng.range(-0.5, 0.5) * w, self.rng.range(1.2, 1.7), self.rng.range(0.6, 0.85) * d];
            let target = if self.targets.is_empty() { [0.0, 1.0, -d] } else { self.targets[(self.rng.next() * self.targets.len() as f32) as usize % self.targets.len()] };
            (position, target)
        };
        let forward = sub(target, position);
        let yfov = self.rng.range(1.0, 1.3);
        self.b.camera(CameraDef { name: "camera".into(), position, forward, up: [0.0, 1.0, 0.0], yfov, aspect_ratio: 1.0 });
    }
}

/// A wall in the plane `at(u, v)` over `us` x `vs`, as one quad or, with a hole (u0, u1, v0,
/// v1), the 3 x 3 grid around it without its centre; fronts towards `towards`.
fn grid_wall(at: impl Fn(f32, f32) -> P, us: [f32; 2], vs: [f32; 2], hole: Option<[f32; 4]>, towards: P) -> Vec<Quad> {
    let quad = |u0: f32, u1: f32, v0: f32, v1: f32| facing([at(u0, v0), at(u1, v0), at(u1, v1), at(u0, v1)], towards);
    let Some([u0, u1, v0, v1]) = hole else { return vec![quad(us[0], us[1], vs[0], vs[1])] };
    let (xs, ys) = ([us[0], u0, u1, us[1]], [vs[0], v0, v1, vs[1]]);
    let mut out = Vec::new();
    for i in 0..3 {
        for j in 0..3 {
            if (i, j) != (1, 1) && xs[i + 1] > xs[i] && ys[j + 1] > ys[j] {
                out.push(quad(xs[i], xs[i + 1], ys[j], ys[j + 1]));
            }
        }
    }
    out
}

/// The six faces of the box [lo, hi], fronts outward.
fn box_quads(lo: P, hi: P) -> Vec<Quad> {
    let c = [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0, (lo[2] + hi[2]) / 2.0];
    let faces = [
        [[lo[0], lo[1], lo[2]], [lo[0], lo[1], hi[2]], [lo[0], hi[1], hi[2]], [lo[0], hi[1], lo[2]]],
        [[hi[0], lo[1], lo[2]], [hi[0], hi[1], lo[2]], [hi[0], hi[1], hi[2]], [hi[0], lo[1], hi[2]]],
        [[lo[0], lo[1], lo[2]], [hi[0], lo[1], lo[2]], [hi[0], lo[1], hi[2]], [lo[0], lo[1], hi[2]]],
        [[lo[0], hi[1], lo[2]], [lo[0], hi[1], hi[2]], [hi[0], hi[1], hi[2]], [hi[0], hi[1], lo[2]]],
        [[lo[0], lo[1], lo[2]], [lo[0], hi[1], lo[2]], [hi[0], hi[1], lo[2]], [hi[0], lo[1], lo[2]]],
        [[lo[0], lo[1], hi[2]], [hi[0], lo[1], hi[2]], [hi[0], hi[1], hi[2]], [lo[0], hi[1], hi[2]]],
    ];
    faces
        .into_iter()
        .map(|q| {
            let toward = facing(q, c);
            [toward[3], toward[2], toward[1], toward[0]]
        })
        .collect()
}

fn sub(a: P, b: P) -> P {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn cross(a: P, b: P) -> P {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

fn dot(a: P, b: P) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn normalize(a: P) -> P {
    let n = dot(a, a).sqrt();
    a.map(|c| c / n)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_seed_makes_a_lit_scene_with_a_camera() {
        for seed in 0..50 {
            let g = random_scene(seed);
            assert!(g.features.iter().any(|f| LIGHTS.contains(f)), "seed {seed}: {:?}", g.features);
            let (doc, _) = g.builder.to_json_and_bin();
            assert!(doc["cameras"].as_array().is_some_and(|c| c.len() == 1));
        }
    }

    #[test]
    fn later_features_are_drawn_only_from_their_seed() {
        for &(f, since) in LATER {
            assert!((since.saturating_sub(40)..since).all(|seed| !random_scene(seed).features.contains(&f)), "{f} before seed {since}");
            assert!((since..since + 40).any(|seed| random_scene(seed).features.contains(&f)), "{f} never drawn from seed {since}");
        }
    }

    #[test]
    fn a_seed_always_makes_the_same_scene() {
        assert_eq!(random_scene(7).builder.to_glb(), random_scene(7).builder.to_glb());
        assert_ne!(random_scene(7).builder.to_glb(), random_scene(8).builder.to_glb());
    }
}
