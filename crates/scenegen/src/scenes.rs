//! The named scenes of `scenes/`, each a function returning a [`GltfBuilder`].

use crate::{CameraDef, GltfBuilder, MaterialDef};

/// Every scene written to `scenes/`, by file name.
pub fn all() -> Vec<(&'static str, GltfBuilder)> {
    vec![
        ("cornell.glb", cornell()),
        ("furnace.glb", furnace(0.5, 1.0)),
        ("parallel-plates.glb", parallel_plates()),
        ("perpendicular-plates.glb", perpendicular_plates()),
        ("translucent-screen.glb", translucent_screen()),
        ("cornell-mirror-glass.glb", cornell_mirror_glass()),
        ("cornell-mirror-box.glb", cornell_mirror_box()),
        ("cornell-glossy.glb", cornell_glossy()),
        ("cornell-punctual.glb", cornell_punctual()),
        ("window-room.glb", window_room()),
        ("sunlit-room.glb", sunlit_room()),
        ("specular-furnace.glb", specular_furnace()),
        ("glass-furnace.glb", glass_furnace()),
        ("office.glb", crate::office::office()),
        ("office-floor.glb", crate::office::office_floor()),
        ("office-extended.glb", crate::office::office_extended()),
    ]
}

fn mm(points: [[f32; 3]; 4]) -> [[f32; 3]; 4] {
    points.map(|p| p.map(|c| c * 0.001))
}

/// The Cornell box as published by the Cornell Program of Computer Graphics
/// (graphics.cornell.edu/online/box/data.html), millimetres converted to metres.
///
/// Reflectances are the RGB set used by Mitsuba's and pbrt-v4's Cornell box scenes
/// (white 0.725 0.71 0.68, red 0.63 0.065 0.05, green 0.14 0.45 0.091), and the light's radiance
/// is (17, 12, 4), as in those scenes. The published light lies in the ceiling plane; so that the
/// two do not overlap, the ceiling is four quads around a hole the light's size (which is how the
/// real box is built: the lamp shines through an opening in the ceiling).
pub fn cornell() -> GltfBuilder {
    let mut b = cornell_shell();
    let white = 0;
    short_block(&mut b, white);
    tall_block(&mut b, white);
    cornell_camera(&mut b);
    b
}

/// The Cornell box with a mirror and a glass sphere ([`cornell_mirror_glass`]) and its camera
/// walking in: from the published view 0.4 m forward over 2 s while it turns 15 degrees towards
/// the green wall (to the right) and back (linear translation, slerped rotation, three keys).
pub fn cornell_walk() -> GltfBuilder {
    let mut b = cornell_mirror_glass();
    let key = |time: f32, z: f32, x_look: f32| crate::WalkKey { time, position: [0.278, 0.273, z], target: [0.278 + x_look, 0.273, z + 1.0] };
    b.walk_camera("walk in", 0, &[key(0.0, -0.8, 0.0), key(1.0, -0.6, -0.27), key(2.0, -0.4, 0.0)]);
    b
}

/// The Cornell box of [`cornell`] with its short block replaced by a glass sphere (index 1.5,
/// radius 100 mm, resting on the floor where the block stood) and a mirror of reflectance 0.9
/// hung 1 mm in front of the green wall: the scene of Wallace, Cohen and Greenberg's two-pass
/// method, with caustics, a virtual image and refraction.
pub fn cornell_mirror_glass() -> GltfBuilder {
    let mut b = cornell_shell();
    let white = 0;
    tall_block(&mut b, white);
    let glass = b.material(MaterialDef::glass("glass", 1.5));
    let (positions, indices) = uv_sphere([0.186, 0.1, 0.169], 0.1, 32, 16);
    let normals = sphere_normals([0.186, 0.1, 0.169], &positions);
    b.mesh_with_normals("glass_sphere", positions, normals, indices, Some(glass));
    green_wall_mirror(&mut b);
    cornell_camera(&mut b);
    b
}

/// The Cornell box of [`cornell`] with [`cornell_mirror_glass`]'s mirror and no sphere: what the
/// mirror-image method is checked on against ray casting, with nothing else specular.
pub fn cornell_mirror() -> GltfBuilder {
    let mut b = cornell_shell();
    let white = 0;
    short_block(&mut b, white);
    tall_block(&mut b, white);
    green_wall_mirror(&mut b);
    cornell_camera(&mut b);
    b
}

/// The Cornell box of [`cornell`] whose tall block is a mirror-faced box (one mesh, five planar
/// faces, reflectance 0.9): a mirror of many faces, carried plane by plane by mirror images.
pub fn cornell_mirror_box() -> GltfBuilder {
    let mut b = cornell_shell();
    let white = 0;
    short_block(&mut b, white);
    let mirror = b.material(MaterialDef::mirror("mirror", [0.9, 0.9, 0.9]));
    tall_block(&mut b, mirror);
    cornell_camera(&mut b);
    b
}

/// The Cornell box lit by punctual lights (`KHR_lights_punctual`) instead of its ceiling light:
/// a point light under the ceiling (intensity (0.06, 0.042, 0.014) W/sr: the area light's power)
/// and a spot from the front left corner aimed at the tall block (inner 15, outer 25 degrees),
/// whose shadows are sharp.
pub fn cornell_punctual() -> GltfBuilder {
    let mut b = cornell_shell_lit(false);
    let white = 0;
    short_block(&mut b, white);
    tall_block(&mut b, white);
    b.light(crate::LightDef { name: "bulb".into(), kind: "point", color: [1.0, 0.7, 0.24], intensity: 0.06, position: [0.278, 0.50, 0.28], direction: [0.0, -1.0, 0.0], cones: (0.0, 0.0), range: None });
    b.light(crate::LightDef { name: "spot".into(), kind: "spot", color: [0.6, 0.8, 1.0], intensity: 0.3, position: [0.52, 0.45, 0.05], direction: [-0.15, -0.3, 0.3], cones: (15f32.to_radians(), 25f32.to_radians()), range: None });
    cornell_camera(&mut b);
    b
}

/// The Cornell box of [`cornell`] with a rough metal panel (GGX, roughness 0.45, so alpha 0.2;
/// reflectance 0.9) hung where [`cornell_mirror_glass`]'s mirror is: a glossy reflector beside
/// diffuse walls, carried by ray casting through its lobe in pass one and the frustum gather in
/// pass two.
pub fn cornell_glossy() -> GltfBuilder {
    let mut b = cornell_shell();
    let white = 0;
    short_block(&mut b, white);
    tall_block(&mut b, white);
    let metal = b.material(MaterialDef::glossy_metal("rough_metal", [0.9, 0.9, 0.9], 0.45));
    b.quads("glossy_panel", &[facing(mm([[1.0, 60.0, 80.0], [1.0, 60.0, 480.0], [1.0, 440.0, 480.0], [1.0, 440.0, 80.0]]), [0.3, 0.3, 0.3])], Some(metal));
    cornell_camera(&mut b);
    b
}

/// The mirror of reflectance 0.9 hung 1 mm in front of the Cornell box's green wall.
fn green_wall_mirror(b: &mut GltfBuilder) {
    let mirror = b.material(MaterialDef::mirror("mirror", [0.9, 0.9, 0.9]));
    b.quads("mirror", &[facing(mm([[1.0, 60.0, 80.0], [1.0, 60.0, 480.0], [1.0, 440.0, 480.0], [1.0, 440.0, 80.0]]), [0.3, 0.3, 0.3])], Some(mirror));
}

/// The unit outward normals of a sphere about `centre` at `positions`: its shading normals.
pub fn sphere_normals(centre: [f32; 3], positions: &[[f32; 3]]) -> Vec<[f32; 3]> {
    positions
        .iter()
        .map(|p| {
            let d = [p[0] - centre[0], p[1] - centre[1], p[2] - centre[2]];
            let l = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            [d[0] / l, d[1] / l, d[2] / l]
        })
        .collect()
}

/// A sphere of `segments` x `rings` quads (triangles at the poles), counter-clockwise seen from
/// outside.
pub fn uv_sphere(centre: [f32; 3], radius: f32, segments: u32, rings: u32) -> (Vec<[f32; 3]>, Vec<u32>) {
    let mut positions = Vec::new();
    for r in 0..=rings {
        let theta = std::f32::consts::PI * r as f32 / rings as f32;
        for s in 0..segments {
            let phi = 2.0 * std::f32::consts::PI * s as f32 / segments as f32;
            let (st, ct, sp, cp) = (theta.sin(), theta.cos(), phi.sin(), phi.cos());
            positions.push([centre[0] + radius * st * cp, centre[1] + radius * ct, centre[2] + radius * st * sp]);
        }
    }
    let at = |r: u32, s: u32| r * segments + s % segments;
    let mut indices = Vec::new();
    for r in 0..rings {
        for s in 0..segments {
            let (a, b, c, d) = (at(r, s), at(r, s + 1), at(r + 1, s + 1), at(r + 1, s));
            if r > 0 {
                indices.extend_from_slice(&[a, b, d]);
            }
            if r + 1 < rings {
                indices.extend_from_slice(&[b, c, d]);
            }
        }
    }
    (positions, indices)
}

/// The Cornell box's walls, floor, ceiling and light; material 0 is its white.
fn cornell_shell() -> GltfBuilder {
    cornell_shell_lit(true)
}

/// The Cornell box's walls, with its ceiling light emitting or (`lit` false) a plain white
/// panel closing the ceiling.
fn cornell_shell_lit(lit: bool) -> GltfBuilder {
    let mut b = GltfBuilder::new();
    let white = b.material(MaterialDef::diffuse("white", [0.725, 0.71, 0.68]));
    let red = b.material(MaterialDef::diffuse("red", [0.63, 0.065, 0.05]));
    let green = b.material(MaterialDef::diffuse("green", [0.14, 0.45, 0.091]));
    let light = b.material(MaterialDef::emitter("light", [0.78, 0.78, 0.78], [17.0, 12.0, 4.0]));

    b.quads("floor", &[mm([[552.8, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 559.2], [549.6, 0.0, 559.2]])], Some(white));
    // Ceiling, seen from below (front faces down): a 3 x 3 grid of quads around the light's
    // opening x 213..343, z 227..332, so that no vertex lies inside a coplanar neighbour's edge.
    let y = 548.8;
    let xs = [0.0, 213.0, 343.0, 556.0];
    let zs = [0.0, 227.0, 332.0, 559.2];
    let mut ceiling = Vec::new();
    for i in 0..3 {
        for j in 0..3 {
            if (i, j) != (1, 1) {
                let (x0, x1, z0, z1) = (xs[i], xs[i + 1], zs[j], zs[j + 1]);
                ceiling.push(mm([[x1, y, z0], [x1, y, z1], [x0, y, z1], [x0, y, z0]]));
            }
        }
    }
    b.quads("ceiling", &ceiling, Some(white));
    let panel = [mm([[343.0, y, 227.0], [343.0, y, 332.0], [213.0, y, 332.0], [213.0, y, 227.0]])];
    if lit {
        b.quads("light", &panel, Some(light));
    } else {
        b.quads("ceiling_panel", &panel, Some(white));
    }
    b.quads("back_wall", &[mm([[549.6, 0.0, 559.2], [0.0, 0.0, 559.2], [0.0, 548.8, 559.2], [556.0, 548.8, 559.2]])], Some(white));
    b.quads("green_wall", &[mm([[0.0, 0.0, 559.2], [0.0, 0.0, 0.0], [0.0, 548.8, 0.0], [0.0, 548.8, 559.2]])], Some(green));
    b.quads("red_wall", &[mm([[552.8, 0.0, 0.0], [549.6, 0.0, 559.2], [556.0, 548.8, 559.2], [556.0, 548.8, 0.0]])], Some(red));
    b
}

fn short_block(b: &mut GltfBuilder, white: usize) {
    b.quads(
        "short_block",
        &[
            mm([[130.0, 165.0, 65.0], [82.0, 165.0, 225.0], [240.0, 165.0, 272.0], [290.0, 165.0, 114.0]]),
            mm([[290.0, 0.0, 114.0], [290.0, 165.0, 114.0], [240.0, 165.0, 272.0], [240.0, 0.0, 272.0]]),
            mm([[130.0, 0.0, 65.0], [130.0, 165.0, 65.0], [290.0, 165.0, 114.0], [290.0, 0.0, 114.0]]),
            mm([[82.0, 0.0, 225.0], [82.0, 165.0, 225.0], [130.0, 165.0, 65.0], [130.0, 0.0, 65.0]]),
            mm([[240.0, 0.0, 272.0], [240.0, 165.0, 272.0], [82.0, 165.0, 225.0], [82.0, 0.0, 225.0]]),
        ],
        Some(white),
    );
}

fn tall_block(b: &mut GltfBuilder, white: usize) {
    b.quads(
        "tall_block",
        &[
            mm([[423.0, 330.0, 247.0], [265.0, 330.0, 296.0], [314.0, 330.0, 456.0], [472.0, 330.0, 406.0]]),
            mm([[423.0, 0.0, 247.0], [423.0, 330.0, 247.0], [472.0, 330.0, 406.0], [472.0, 0.0, 406.0]]),
            mm([[472.0, 0.0, 406.0], [472.0, 330.0, 406.0], [314.0, 330.0, 456.0], [314.0, 0.0, 456.0]]),
            mm([[314.0, 0.0, 456.0], [314.0, 330.0, 456.0], [265.0, 330.0, 296.0], [265.0, 0.0, 296.0]]),
            mm([[265.0, 0.0, 296.0], [265.0, 330.0, 296.0], [423.0, 330.0, 247.0], [423.0, 0.0, 247.0]]),
        ],
        Some(white),
    );
}

fn cornell_camera(b: &mut GltfBuilder) {
    // Published camera: at (278, 273, -800) mm looking down +z, focal length 35 mm, 25 mm film.
    b.camera(CameraDef {
        name: "camera".into(),
        position: [0.278, 0.273, -0.8],
        forward: [0.0, 0.0, 1.0],
        up: [0.0, 1.0, 0.0],
        yfov: 2.0 * (12.5f32 / 35.0).atan(),
        aspect_ratio: 1.0,
    });
}

/// The six inward-facing faces of the axis-aligned cube [-h, h]^3, counter-clockwise seen from
/// inside, in the order -x, +x, -y, +y, -z, +z.
pub fn inward_cube_faces(h: f32) -> [[[f32; 3]; 4]; 6] {
    let faces = [
        [[-h, -h, -h], [-h, -h, h], [-h, h, h], [-h, h, -h]],
        [[h, -h, -h], [h, -h, h], [h, h, h], [h, h, -h]],
        [[-h, -h, -h], [h, -h, -h], [h, -h, h], [-h, -h, h]],
        [[-h, h, -h], [h, h, -h], [h, h, h], [-h, h, h]],
        [[-h, -h, -h], [h, -h, -h], [h, h, -h], [-h, h, -h]],
        [[-h, -h, h], [h, -h, h], [h, h, h], [-h, h, h]],
    ];
    faces.map(|f| facing(f, [0.0; 3]))
}

/// The quad `q`, reversed if need be so that its front (counter-clockwise) side faces `towards`.
pub fn facing(q: [[f32; 3]; 4], towards: [f32; 3]) -> [[f32; 3]; 4] {
    let sub = |a: [f32; 3], b: [f32; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    let (e1, e2, d) = (sub(q[1], q[0]), sub(q[2], q[0]), sub(towards, q[0]));
    let n = [e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]];
    if n[0] * d[0] + n[1] * d[1] + n[2] * d[2] >= 0.0 {
        q
    } else {
        [q[3], q[2], q[1], q[0]]
    }
}

/// The white furnace: a closed unit cube, every face of reflectance `reflectance` emitting radiance
/// `radiance`, so that every pixel seen from inside has radiance `radiance / (1 - reflectance)`.
pub fn furnace(reflectance: f32, radiance: f32) -> GltfBuilder {
    let mut b = GltfBuilder::new();
    let wall = b.material(MaterialDef::emitter("furnace_wall", [reflectance; 3], [radiance; 3]));
    let names = ["wall_-x", "wall_+x", "floor", "ceiling", "wall_-z", "wall_+z"];
    for (face, name) in inward_cube_faces(0.5).iter().zip(names) {
        b.quads(name, &[*face], Some(wall));
    }
    b.camera(CameraDef {
        name: "camera".into(),
        position: [0.0, 0.0, 0.3],
        forward: [0.0, -0.2, -1.0],
        up: [0.0, 1.0, 0.0],
        yfov: 1.4,
        aspect_ratio: 1.0,
    });
    b
}

/// Two directly opposed unit squares one metre apart: `emitter` (radiance 1, black) facing down
/// onto `receiver` (black). The receiver's irradiance divided by pi is the form factor 0.199825.
pub fn parallel_plates() -> GltfBuilder {
    let mut b = GltfBuilder::new();
    let emitter = b.material(MaterialDef::emitter("emitter", [0.0; 3], [1.0; 3]));
    let black = b.material(MaterialDef::diffuse("receiver", [0.0; 3]));
    b.quads("receiver", &[[[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [1.0, 0.0, 0.0]]], Some(black));
    b.quads("emitter", &[[[0.0, 1.0, 0.0], [1.0, 1.0, 0.0], [1.0, 1.0, 1.0], [0.0, 1.0, 1.0]]], Some(emitter));
    b.camera(CameraDef {
        name: "camera".into(),
        position: [0.5, 0.5, 3.0],
        forward: [0.0, 0.0, -1.0],
        up: [0.0, 1.0, 0.0],
        yfov: 0.6,
        aspect_ratio: 1.0,
    });
    b
}

/// Two unit squares sharing an edge at right angles: the floor `receiver` (black) and the wall
/// `emitter` (radiance 1, black). The receiver's irradiance over pi is the form factor 0.200044.
pub fn perpendicular_plates() -> GltfBuilder {
    let mut b = GltfBuilder::new();
    let emitter = b.material(MaterialDef::emitter("emitter", [0.0; 3], [1.0; 3]));
    let black = b.material(MaterialDef::diffuse("receiver", [0.0; 3]));
    b.quads("receiver", &[[[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [1.0, 0.0, 0.0]]], Some(black));
    b.quads("emitter", &[[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]]], Some(emitter));
    b.camera(CameraDef {
        name: "camera".into(),
        position: [2.5, 1.5, 2.5],
        forward: [-2.0, -1.2, -2.0],
        up: [0.0, 1.0, 0.0],
        yfov: 0.7,
        aspect_ratio: 1.0,
    });
    b
}

/// A closed white room 3 x 2.5 x 3 m lit by a ceiling panel hidden from the floor by a
/// translucent screen (`KHR_materials_diffuse_transmission`: reflects 0.8 x 0.4, transmits
/// 0.6 warm-tinted) hung below it: the floor is lit only through the screen and by the walls.
pub fn translucent_screen() -> GltfBuilder {
    let mut b = GltfBuilder::new();
    let white = b.material(MaterialDef::diffuse("white", [0.75, 0.75, 0.75]));
    let floor = b.material(MaterialDef::diffuse("floor", [0.55, 0.45, 0.35]));
    let lamp = b.material(MaterialDef::emitter("lamp", [0.8; 3], [30.0, 30.0, 30.0]));
    let mut ext = serde_json::Map::new();
    ext.insert("KHR_materials_diffuse_transmission".into(), serde_json::json!({"diffuseTransmissionFactor": 0.6, "diffuseTransmissionColorFactor": [1.0, 0.85, 0.6]}));
    let screen = b.material(MaterialDef { extensions: ext, ..MaterialDef::diffuse("paper", [0.8, 0.8, 0.8]) });
    let (w, h, d) = (1.5f32, 2.5f32, 1.5f32);
    let centre = [0.0, h / 2.0, 0.0];
    let room = [
        [[-w, 0.0, -d], [w, 0.0, -d], [w, 0.0, d], [-w, 0.0, d]],
        [[-w, h, -d], [-w, h, d], [w, h, d], [w, h, -d]],
        [[-w, 0.0, -d], [-w, 0.0, d], [-w, h, d], [-w, h, -d]],
        [[w, 0.0, -d], [w, h, -d], [w, h, d], [w, 0.0, d]],
        [[-w, 0.0, -d], [-w, h, -d], [w, h, -d], [w, 0.0, -d]],
        [[-w, 0.0, d], [w, 0.0, d], [w, h, d], [-w, h, d]],
    ]
    .map(|q| facing(q, centre));
    b.quads("floor", &room[0..1], Some(floor));
    // The ceiling with a 0.6 m square opening for the lamp, as a 3 x 3 grid without its centre.
    let (xs, zs) = ([-w, -0.3, 0.3, w], [-d, -0.3, 0.3, d]);
    let mut ceiling = Vec::new();
    for i in 0..3 {
        for j in 0..3 {
            if (i, j) != (1, 1) {
                ceiling.push(facing([[xs[i], h, zs[j]], [xs[i + 1], h, zs[j]], [xs[i + 1], h, zs[j + 1]], [xs[i], h, zs[j + 1]]], centre));
            }
        }
    }
    b.quads("ceiling", &ceiling, Some(white));
    b.quads("walls", &room[2..6], Some(white));
    b.quads("lamp", &[facing([[-0.3, h, -0.3], [0.3, h, -0.3], [0.3, h, 0.3], [-0.3, h, 0.3]], centre)], Some(lamp));
    b.quads("screen", &[facing([[-0.8, 2.0, -0.8], [0.8, 2.0, -0.8], [0.8, 2.0, 0.8], [-0.8, 2.0, 0.8]], [0.0, 0.0, 0.0])], Some(screen));
    b.camera(CameraDef { name: "camera".into(), position: [0.0, 1.2, 1.45], forward: [0.0, 0.05, -1.0], up: [0.0, 1.0, 0.0], yfov: 1.3, aspect_ratio: 1.0 });
    b
}

/// A closed room 4 x 2.6 x 4 m lit only through a thin window pane (index 1.5) in its north wall
/// by a bright panel 1 m outside; a box stands on the floor. Nothing else emits, so every bit of
/// light in the room came through the glass (window form factors, T'(theta) = (1-R)/(1+R)).
pub fn window_room() -> GltfBuilder {
    room_with_window(true)
}

/// [`window_room`] lit by the sun instead of its sky: a directional light of 25 W/m^2 (warm
/// white), 40 degrees up, from the north and a little west, through the pane (T'(theta) at
/// about 50 degrees from its normal) onto the floor and the blue box, a sharp patch that lights
/// the room indirectly.
pub fn sunlit_room() -> GltfBuilder {
    let mut b = room_with_window(false);
    // Looking down from the south-west corner at the patch, the box and the window.
    b.camera(CameraDef { name: "camera".into(), position: [-1.7, 2.0, 1.8], forward: [0.55, -0.5, -0.75], up: [0.0, 1.0, 0.0], yfov: 1.1, aspect_ratio: 1.0 });
    let direction = [0.3f32, -0.64, 0.71];
    b.light(crate::LightDef { name: "sun".into(), kind: "directional", color: [1.0, 0.93, 0.8], intensity: 25.0, position: [0.0, 4.0, -5.0], direction, cones: (0.0, 0.0), range: None });
    b
}

/// The room of [`window_room`], with its sky panel and camera or without.
fn room_with_window(sky_panel: bool) -> GltfBuilder {
    let mut b = GltfBuilder::new();
    let white = b.material(MaterialDef::diffuse("white", [0.75, 0.75, 0.72]));
    let floor = b.material(MaterialDef::diffuse("floor", [0.6, 0.45, 0.3]));
    let blue = b.material(MaterialDef::diffuse("blue", [0.2, 0.3, 0.6]));
    let pane = b.material(MaterialDef::thin_window("pane", 1.5));
    let sky = sky_panel.then(|| b.material(MaterialDef::emitter("sky_panel", [0.0; 3], [8.0, 9.0, 10.0])));
    let (w, h, d) = (2.0f32, 2.6f32, 2.0f32);
    let centre = [0.0, h / 2.0, 0.0];
    b.quads("floor", &[facing([[-w, 0.0, -d], [w, 0.0, -d], [w, 0.0, d], [-w, 0.0, d]], centre)], Some(floor));
    b.quads(
        "walls",
        &[
            facing([[-w, h, -d], [-w, h, d], [w, h, d], [w, h, -d]], centre),
            facing([[-w, 0.0, -d], [-w, 0.0, d], [-w, h, d], [-w, h, -d]], centre),
            facing([[w, 0.0, -d], [w, h, -d], [w, h, d], [w, 0.0, d]], centre),
            facing([[-w, 0.0, d], [w, 0.0, d], [w, h, d], [-w, h, d]], centre),
        ],
        Some(white),
    );
    // The north wall (z = -d) as a 3 x 3 grid around the window opening.
    let (xs, ys) = ([-w, -0.8, 0.8, w], [0.0, 0.8, 2.0, h]);
    let mut north = Vec::new();
    for i in 0..3 {
        for j in 0..3 {
            if (i, j) != (1, 1) {
                north.push(facing([[xs[i], ys[j], -d], [xs[i + 1], ys[j], -d], [xs[i + 1], ys[j + 1], -d], [xs[i], ys[j + 1], -d]], centre));
            }
        }
    }
    b.quads("north_wall", &north, Some(white));
    b.quads("window", &[facing([[-0.8, 0.8, -d], [0.8, 0.8, -d], [0.8, 2.0, -d], [-0.8, 2.0, -d]], centre)], Some(pane));
    if let Some(sky) = sky {
        b.quads("sky_panel", &[facing([[-1.6, 0.2, -d - 1.0], [1.6, 0.2, -d - 1.0], [1.6, 2.6, -d - 1.0], [-1.6, 2.6, -d - 1.0]], centre)], Some(sky));
    }
    let (x0, x1, z0, z1, top) = (0.3f32, 0.9f32, -0.5f32, 0.1f32, 0.6f32);
    let cube = [x0, x1, z0, z1, top];
    let box_centre = [(cube[0] + cube[1]) / 2.0, top / 2.0, (cube[2] + cube[3]) / 2.0];
    let away = |q: [[f32; 3]; 4]| {
        // Faces look away from the box's centre: reverse a quad that faces it.
        let toward = facing(q, box_centre);
        [toward[3], toward[2], toward[1], toward[0]]
    };
    b.quads(
        "box",
        &[
            away([[x0, top, z0], [x1, top, z0], [x1, top, z1], [x0, top, z1]]),
            away([[x0, 0.0, z0], [x1, 0.0, z0], [x1, top, z0], [x0, top, z0]]),
            away([[x0, 0.0, z1], [x1, 0.0, z1], [x1, top, z1], [x0, top, z1]]),
            away([[x0, 0.0, z0], [x0, 0.0, z1], [x0, top, z1], [x0, top, z0]]),
            away([[x1, 0.0, z0], [x1, 0.0, z1], [x1, top, z1], [x1, top, z0]]),
        ],
        Some(blue),
    );
    if sky_panel {
        b.camera(CameraDef { name: "camera".into(), position: [1.4, 1.5, 1.7], forward: [-0.55, -0.12, -1.0], up: [0.0, 1.0, 0.0], yfov: 1.2, aspect_ratio: 1.0 });
    }
    b
}

/// The white furnace of [`furnace`] with the lossless extended materials floating inside: a
/// translucent panel (reflects 0.5, transmits 0.5), a thin pane (index 1.5) and a double-sided
/// mirror of reflectance 1. None absorbs, so every pixel still shows radiance 2.
pub fn specular_furnace() -> GltfBuilder {
    let mut b = furnace(0.5, 1.0);
    let paper = b.material(MaterialDef::translucent("lossless_paper", [1.0; 3], 0.5, [1.0; 3]));
    let pane = b.material(MaterialDef::thin_window("pane", 1.5));
    let mirror = b.material(MaterialDef::mirror("perfect_mirror", [1.0; 3]).double_sided());
    b.quads("paper", &[[[-0.35, -0.3, -0.3], [-0.05, -0.3, -0.3], [-0.05, 0.2, -0.35], [-0.35, 0.2, -0.35]]], Some(paper));
    b.quads("pane", &[[[0.05, -0.35, -0.25], [0.35, -0.35, -0.2], [0.35, 0.15, -0.2], [0.05, 0.15, -0.25]]], Some(pane));
    b.quads("mirror", &[[[-0.2, -0.45, 0.2], [0.2, -0.45, 0.2], [0.2, -0.3, -0.1], [-0.2, -0.3, -0.1]]], Some(mirror));
    b
}

/// Lossless glass in the white furnace: a sphere (smooth, with shading normals) and a cube of
/// index 1.5, so every pixel still shows radiance 2 (pass two's Fresnel splits and pass one's
/// ray-cast extended form factors).
pub fn glass_furnace() -> GltfBuilder {
    let mut b = furnace(0.5, 1.0);
    let glass = b.material(MaterialDef::glass("glass", 1.5));
    let (positions, indices) = uv_sphere([-0.15, -0.1, -0.2], 0.12, 24, 12);
    let normals = sphere_normals([-0.15, -0.1, -0.2], &positions);
    b.mesh_with_normals("sphere", positions, normals, indices, Some(glass));
    let cube: Vec<[[f32; 3]; 4]> = inward_cube_faces(0.1).iter().map(|f| [f[3], f[2], f[1], f[0]]).map(|q| q.map(|p| [p[0] + 0.18, p[1] - 0.1, p[2] - 0.2])).collect();
    b.quads("cube", &cube, Some(glass));
    b
}
