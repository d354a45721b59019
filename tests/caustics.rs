//! Caustics shot from the emitters (`--caustics`, `radray_radiosity::extended::caustics`): light
//! shot through glass agrees with light gathered through it, a lamp inside glass included (the
//! n^2 of radiance at refractions), and the walls beside a glass sphere and a mirror are quieter
//! between seeds for it.

mod common;

use glam::DVec2;
use radray_radiosity::extended::CausticMethod;
use radray_radiosity::{RadiositySolution, Settings};
use radray_scene::Scene;
use radray_scenegen::scenes::{inward_cube_faces, sphere_normals, uv_sphere};
use radray_scenegen::MaterialDef;

fn luminance(v: glam::Vec3) -> f64 {
    (0.2126 * v.x + 0.7152 * v.y + 0.0722 * v.z) as f64
}

fn surface(scene: &Scene, name: &str) -> u32 {
    scene.surfaces.iter().position(|s| s.name == name).expect("the surface") as u32
}

/// The radiosity (luminance) of surface `name`'s elements at an `n` x `n` grid of each of its
/// front polygons' (u, v) parameters, in [0.05, 0.95] of each axis.
fn samples(scene: &Scene, solution: &RadiositySolution, name: &str, n: usize) -> Vec<f64> {
    let s = surface(scene, name);
    let mesh = solution.mesh();
    let mut out = Vec::new();
    for (p, poly) in mesh.polygons.iter().enumerate().filter(|(_, p)| p.surface == s && p.face == radray_scene::Face::Front) {
        let _ = poly;
        for j in 0..n {
            for i in 0..n {
                let uv = DVec2::new(0.05 + 0.9 * (i as f64 + 0.5) / n as f64, 0.05 + 0.9 * (j as f64 + 0.5) / n as f64);
                out.push(luminance(solution.at_uv(p as u32, uv, false).radiosity));
            }
        }
    }
    out
}

/// The median and the RMS of the relative differences of `a` against `b`.
fn differences(a: &[f64], b: &[f64]) -> (f64, f64) {
    let mut rel: Vec<f64> = a.iter().zip(b).map(|(x, y)| ((x - y) / (0.5 * (x + y))).abs()).collect();
    let rms = (rel.iter().map(|r| r * r).sum::<f64>() / rel.len() as f64).sqrt();
    rel.sort_by(f64::total_cmp);
    (rel[rel.len() / 2], rms)
}

/// The power (W, luminance) surface `name`'s elements reflect and emit.
fn power(scene: &Scene, solution: &RadiositySolution, name: &str) -> f64 {
    let s = surface(scene, name);
    let mesh = solution.mesh();
    // The solution's values are by element id.
    let b = solution.radiosity();
    solution.leaves().iter().filter(|&&e| mesh.polygons[mesh.elements[e as usize].polygon as usize].surface == s).map(|&e| luminance(b[e as usize]) * mesh.elements[e as usize].area).sum()
}

/// Measured on the mirror-and-glass box at the default settings (patch and element, refinement
/// on), elements sampled at 24 x 24 points of each polygon, seeds 0 and 1: red wall median
/// 0.41%, RMS 1.19%; back wall 0.41%, 1.01%; ceiling 0.93%, 1.68% (1.07%, 2.31% since the floor
/// is cut along the feet of what stands on it); the ceiling with the caustics
/// gathered instead, 4.7% RMS. Before shooting and the emitters' finer visibility the walls
/// were 3.3% RMS (median 0.5%), the ceiling 1.75%. The remaining RMS is mostly the visibility
/// of patches partly hidden behind the block and the sphere, one ray a receiver point at this
/// preset: at `--quality high` (3x3 receiver points, 2x2 source points, 32 rays, 4 M
/// particles) the red wall is 0.13% median, 0.56% RMS; the back wall 0.13%, 0.43%; the ceiling
/// 0.33%, 0.68% (by hand, 2 minutes, so not a test).
#[test]
fn walls_beside_glass_and_a_mirror_are_quiet_between_seeds() {
    let scene = common::scene_from(&radray_scenegen::scenes::cornell_mirror_glass(), "cornell-mirror-glass.glb");
    let solve = |seed: u64, caustics: CausticMethod| {
        let mut s = Settings { seed, ..Settings::default() };
        s.extended.caustics = caustics;
        common::solve(&scene, &s).0
    };
    let (a, b) = (solve(0, CausticMethod::Auto), solve(1, CausticMethod::Auto));
    // Measured (median, RMS) with the floor cut along the block's and the sphere's feet (the
    // ceiling was 0.93%, 1.68% before: its light comes off the floor's smaller patches).
    for (wall, measured) in [("red_wall", (0.0037, 0.0124)), ("back_wall", (0.0036, 0.0101)), ("ceiling", (0.0107, 0.0231))] {
        let (median, rms) = differences(&samples(&scene, &a, wall, 24), &samples(&scene, &b, wall, 24));
        println!("{wall}: seeds 0 and 1 differ by {:.2}% (median), {:.2}% RMS", 100.0 * median, 100.0 * rms);
        // Two seeds of the same solve: the figure is the noise itself, measured.
        common::bound::exact(&format!("{wall}: median between seeds"), median, measured.0);
        common::bound::exact(&format!("{wall}: RMS between seeds"), rms, measured.1);
    }
    let (ga, gb) = (solve(0, CausticMethod::Gather), solve(1, CausticMethod::Gather));
    let (_, shot) = differences(&samples(&scene, &a, "ceiling", 24), &samples(&scene, &b, "ceiling", 24));
    let (_, gathered) = differences(&samples(&scene, &ga, "ceiling", 24), &samples(&scene, &gb, "ceiling", 24));
    println!("ceiling: {:.2}% RMS with the caustics shot, {:.2}% gathered", 100.0 * shot, 100.0 * gathered);
    assert!(shot < 0.6 * gathered, "shooting quiets the ceiling the sphere throws the light onto: {shot} against {gathered}");
}

/// Draft-sized meshes, refinement off: the two ways of carrying the caustic compared on the
/// same elements.
fn settings(caustics: CausticMethod, rays: u32) -> Settings {
    let mut s = Settings::draft();
    s.refine.max_rounds = 0;
    s.extended.caustics = caustics;
    s.extended.rays = rays;
    s.extended.photons = 2_000_000;
    s
}

/// What the ray-cast objects add to the power of surface `name` (against the same solve with
/// ray casting off), shot and gathered.
fn shot_and_gathered(scene: &Scene, name: &str) -> (f64, f64) {
    let none = power(scene, &common::solve(scene, &Settings { extended: radray_radiosity::extended::ExtendedSettings { ray_cast: false, ..settings(CausticMethod::Auto, 1).extended }, ..settings(CausticMethod::Auto, 1) }).0, name);
    let shot = power(scene, &common::solve(scene, &settings(CausticMethod::Shoot, 8)).0, name) - none;
    let gathered = power(scene, &common::solve(scene, &settings(CausticMethod::Gather, 512)).0, name) - none;
    (shot, gathered)
}

/// The light through the box's glass sphere (its caustic, the light it reflects, the room seen
/// through it) shot from the lamp and gathered by the floor's rays agree: the sphere is smooth
/// (shading normals), so the particles' adjoint correction is in play; a coarse sphere's bends
/// its normals far from its faces, where the correction matters. Measured, shot against
/// gathered (512 rays a receiver point): the box's sphere, floor -0.58%, ceiling -1.80%; an
/// 8 x 4 sphere, floor -0.63%, ceiling -1.40% (2026-12-24; +0.23%, +0.05%, -1.60% and -0.10%
/// when first measured; without the correction
/// the floor is +5.0%). Held within 3%: both sides are Monte Carlo estimates whose seed-to-seed
/// spread is not measured here.
#[test]
fn light_shot_through_a_smooth_glass_sphere_is_the_light_gathered_through_it() {
    let scene = common::scene_from(&radray_scenegen::scenes::cornell_mirror_glass(), "cornell-mirror-glass.glb");
    for name in ["floor", "ceiling"] {
        let (shot, gathered) = shot_and_gathered(&scene, name);
        println!("{name}: the sphere adds {shot:.5} W shot, {gathered:.5} W gathered ({:+.2}%)", 100.0 * (shot / gathered - 1.0));
        assert!(gathered > 0.0 && (shot / gathered - 1.0).abs() < 0.03, "{name}: {shot} shot against {gathered} gathered");
    }
    // A coarse sphere (8 x 4 faces) with shading normals: its normals bend far from its faces.
    let mut b = radray_scenegen::scenes::cornell();
    let glass = b.material(MaterialDef::glass("glass", 1.5));
    let (positions, indices) = uv_sphere([0.186, 0.3, 0.169], 0.1, 8, 4);
    let normals = sphere_normals([0.186, 0.3, 0.169], &positions);
    b.mesh_with_normals("coarse_sphere", positions, normals, indices, Some(glass));
    let scene = common::scene_from(&b, "coarse-sphere.glb");
    for name in ["floor", "ceiling"] {
        let (shot, gathered) = shot_and_gathered(&scene, name);
        println!("{name}: the sphere adds {shot:.5} W shot, {gathered:.5} W gathered ({:+.2}%)", 100.0 * (shot / gathered - 1.0));
        assert!(gathered > 0.0 && (shot / gathered - 1.0).abs() < 0.03, "{name}: {shot} shot against {gathered} gathered");
    }
}

/// A lamp inside a glass cube hung in the box (a lamp in a glass shade): its light reaches the
/// room only through the glass, shot from it or gathered by the room's rays, which agree only
/// with radiance scaled by n^2 at each refraction (without, the gathered light is 2.25 times
/// the shot). Measured: +0.12% (-0.01% when first measured; without the n^2: -33%).
#[test]
fn a_lamp_inside_glass_lights_the_room_alike_shot_and_gathered() {
    let mut b = radray_scenegen::scenes::cornell();
    let glass = b.material(MaterialDef::glass("shade_glass", 1.5));
    let lamp = b.material(MaterialDef::emitter("bulb", [0.0; 3], [20.0, 20.0, 20.0]));
    let at = [0.28f32, 0.42, 0.2];
    let cube: Vec<[[f32; 3]; 4]> = inward_cube_faces(0.05).iter().map(|f| [f[3], f[2], f[1], f[0]]).map(|q| q.map(|p| [p[0] + at[0], p[1] + at[1], p[2] + at[2]])).collect();
    b.quads("shade", &cube, Some(glass));
    let h = 0.02;
    b.quads("bulb", &[[[at[0] - h, at[1], at[2] - h], [at[0] + h, at[1], at[2] - h], [at[0] + h, at[1], at[2] + h], [at[0] - h, at[1], at[2] + h]]], Some(lamp));
    let scene = common::scene_from(&b, "glass-shade.glb");
    let (shot, gathered) = shot_and_gathered(&scene, "floor");
    println!("floor: the lamp in glass adds {shot:.5} W shot, {gathered:.5} W gathered ({:+.2}%)", 100.0 * (shot / gathered - 1.0));
    assert!(gathered > 0.0 && (shot / gathered - 1.0).abs() < 0.03, "{shot} shot against {gathered} gathered");
}

/// Issue 16: light from a punctual source through glass is shot from the light (a receiver's
/// rays can never find a point). A point light at the centre of a smooth glass ball leaves it
/// radially, unbent, whatever the Fresnel bounces inside: the plane below must receive what the
/// bare light gives it, I cos / r^2, all of it as caustic (the shadow ray meets glass).
#[test]
fn a_point_light_inside_a_glass_ball_lights_the_plane_as_the_bare_light_does() {
    use radray_scenegen::{scenes, GltfBuilder, LightDef};
    let at = [0.1f32, 0.6, -0.05];
    let intensity = 3.0;
    let build = |ball: bool| {
        let mut b = GltfBuilder::new();
        let grey = b.material(MaterialDef::diffuse("grey", [0.5; 3]));
        b.quads("plane", &[[[-1.0, 0.0, 1.0], [1.0, 0.0, 1.0], [1.0, 0.0, -1.0], [-1.0, 0.0, -1.0]]], Some(grey));
        b.light(LightDef { name: "bulb".into(), kind: "point", color: [1.0; 3], intensity, position: at, direction: [0.0, -1.0, 0.0], cones: (0.0, 0.0), range: None });
        if ball {
            let glass = b.material(MaterialDef::glass("ball", 1.5));
            let (p, i) = scenes::uv_sphere(at, 0.08, 24, 12);
            let n = scenes::sphere_normals(at, &p);
            b.mesh_with_normals("ball", p, n, i, Some(glass));
        }
        common::scene_from(&b, "ball.glb")
    };
    let (bare, ball) = (build(false), build(true));
    let settings = Settings::default();
    let (solved_bare, _) = common::solve(&bare, &settings);
    let (solved_ball, _) = common::solve(&ball, &settings);
    assert!(solved_ball.stats.caustic_landed > 0, "the light is shot");
    let irradiance = |scene: &Scene, s: &RadiositySolution| -> Vec<(f64, f64)> {
        let plane = surface(scene, "plane");
        let mesh = s.mesh();
        s.leaves().iter().filter(|&&e| mesh.polygons[mesh.elements[e as usize].polygon as usize].surface == plane).map(|&e| (s.irradiance()[e as usize].x as f64, mesh.elements[e as usize].area)).collect()
    };
    let (a, b) = (irradiance(&bare, &solved_bare), irradiance(&ball, &solved_ball));
    let total = |v: &[(f64, f64)]| v.iter().map(|(e, area)| e * area).sum::<f64>();
    let (pa, pb) = (total(&a), total(&b));
    // The two meshes differ (the ball's shadow refines the plane differently): compare the
    // power, and each element's irradiance against the bare light's at its place.
    println!("plane's irradiance power: bare light {pa:.5} W, through the glass ball {pb:.5} W ({:+.2}%)", 100.0 * (pb / pa - 1.0));
    // Measured -0.01%; the particles' own noise on a share of their power is at most
    // 1/sqrt(particles landed).
    let noise = 1.0 / (solved_ball.stats.caustic_landed as f64).sqrt();
    println!("{} particles landed: noise on the power at most {noise:.2e}", solved_ball.stats.caustic_landed);
    common::bound::check("a point light in a glass ball: the plane's power against the bare light's", (pb / pa - 1.0).abs(), 1.0e-4, noise, common::bound::MARGIN);
    // Each element's power into the 10 x 10 block of the plane its centre is in, against the
    // block's exact power (a 40 x 40 midpoint rule per block): particles are noisy per element
    // (the plane refines to thousands where the ball's caustic falls), not over a block.
    let n = 10usize;
    let block = |x: f64| (((x + 1.0) / 2.0 * n as f64) as usize).min(n - 1);
    let plane = surface(&ball, "plane");
    let mesh = solved_ball.mesh();
    let mut solved = vec![0.0f64; n * n];
    for &e in solved_ball.leaves() {
        let el = &mesh.elements[e as usize];
        if mesh.polygons[el.polygon as usize].surface != plane {
            continue;
        }
        // The element's power shared out over 8 x 8 points of it (elements straddle blocks).
        let [c00, c10, c11, c01] = mesh.rect_corners(el.polygon, el.rect);
        let share = solved_ball.irradiance()[e as usize].x as f64 * el.area / 64.0;
        for j in 0..8 {
            for i in 0..8 {
                let (u, v) = ((i as f64 + 0.5) / 8.0, (j as f64 + 0.5) / 8.0);
                let c = (c00 * (1.0 - u) + c10 * u) * (1.0 - v) + (c01 * (1.0 - u) + c11 * u) * v;
                solved[block(c.z) * n + block(c.x)] += share;
            }
        }
    }

    let light = glam::DVec3::from(at.map(|v| v as f64));
    let (m, cell) = (40usize, 2.0 / n as f64);
    let rel: Vec<f64> = (0..n * n)
        .map(|k| {
            let (bx, bz) = ((k % n) as f64, (k / n) as f64);
            let mut exact = 0.0;
            for j in 0..m {
                for i in 0..m {
                    let p = glam::DVec3::new(-1.0 + cell * (bx + (i as f64 + 0.5) / m as f64), 0.0, -1.0 + cell * (bz + (j as f64 + 0.5) / m as f64));
                    let d = light - p;
                    exact += intensity as f64 * d.y / d.length().powi(3) * (cell * cell) / (m * m) as f64;
                }
            }
            solved[k] / exact - 1.0
        })
        .collect();
    let rms = (rel.iter().map(|r| r * r).sum::<f64>() / rel.len() as f64).sqrt();
    let worst = rel.iter().fold(0.0f64, |w, r| w.max(r.abs()));
    println!("{} plane elements; on 10 x 10 blocks: RMS {:.2}%, worst {:.2}% from the integral of I cos / r^2", solved_ball.leaves().len(), 100.0 * rms, 100.0 * worst);
    // Measured: RMS 2.25%, worst block 6.49%.
    common::bound::exact("a point light in a glass ball: the plane's 10 x 10 blocks, RMS", rms, 0.0225);
    common::bound::exact("a point light in a glass ball: the plane's 10 x 10 blocks, worst", worst, 0.0649);
}
