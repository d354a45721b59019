//! Shading normals on specular surfaces (glTF NORMAL, ../shared/SCENES.md): a coarse smooth
//! sphere looks like the true sphere, not a disco ball, in reflection and refraction; normals
//! that cannot shade fall back to the geometric normal with a warning naming the surface.

mod common;

use radray_scenegen::scenes::{sphere_normals, uv_sphere};
use radray_scenegen::MaterialDef;
use radray_trace::RenderSettings;

const CENTRE: [f32; 3] = [0.28, 0.3, 0.25];
const RADIUS: f32 = 0.12;
const MIRROR_CENTRE: [f32; 3] = CENTRE;

/// The Cornell box with one sphere of `material` floating in it, of `segments` x `segments / 2`
/// quads, with shading normals or flat.
fn sphere(material: MaterialDef, segments: u32, smooth: bool) -> radray_scene::Scene {
    let mut b = radray_scenegen::scenes::cornell();
    let m = b.material(material);
    let (positions, indices) = uv_sphere(CENTRE, RADIUS, segments, segments / 2);
    if smooth {
        let normals = sphere_normals(CENTRE, &positions);
        b.mesh_with_normals("sphere", positions, normals, indices, Some(m));
    } else {
        b.mesh("sphere", positions, indices, Some(m));
    }
    common::scene_from(&b, "sphere.glb")
}

/// The relative RMSE of `test` against `truth` on the 2x2 blocks that see the sphere in both.
fn sphere_error(test: &radray_trace::Frame, truth: &radray_trace::Frame) -> f64 {
    let (w, h) = (truth.width, truth.height);
    let (mut sum, mut norm, mut blocks) = (0.0f64, 0.0f64, 0);
    for y in (0..h).step_by(2) {
        for x in (0..w).step_by(2) {
            let px = [(x, y), (x + 1, y), (x, y + 1), (x + 1, y + 1)].map(|(i, j)| j * w + i);
            if !px.iter().all(|&i| truth.specular_hit[i] && test.specular_hit[i]) {
                continue;
            }
            let mean = |f: &radray_trace::Frame| px.iter().map(|&i| f.combined.pixels[i]).sum::<glam::Vec3>() / 4.0;
            let (a, b) = (mean(test).as_dvec3(), mean(truth).as_dvec3());
            sum += (a - b).length_squared();
            norm += b.length_squared();
            blocks += 1;
        }
    }
    assert!(blocks > 300, "only {blocks} blocks see the sphere");
    (sum / norm).sqrt()
}

/// A 32 x 16 UV sphere with shading normals against a smooth 64 x 32 one (as near the true
/// sphere as it matters here), in reflection (a mirror) and refraction (glass): much nearer it
/// than the same 32 x 16 shaded flat, the disco ball (measured: mirror 7.9% against 30.3% flat,
/// glass 10.2% against 31.8%, relative RMSE on 2x2 blocks of the sphere).
#[test]
fn a_coarse_sphere_with_shading_normals_renders_as_a_fine_one_does() {
    let settings = radray_radiosity::Settings::draft();
    let render = RenderSettings { samples: 4, raytrace: false, ..RenderSettings::preset(radray_radiosity::Quality::Draft) };
    for material in [MaterialDef::mirror("mirror", [0.9; 3]), MaterialDef::glass("glass", 1.5)] {
        let name = material.name.clone();
        let frame = |segments: u32, smooth: bool| common::render(&sphere(material.clone(), segments, smooth), &settings, 128, 128, &render).0;
        let fine = frame(64, true);
        let (smooth, flat) = (sphere_error(&frame(32, true), &fine), sphere_error(&frame(32, false), &fine));
        println!("{name}: 32 segments against 64: with shading normals {:.1}%, flat {:.1}%", 100.0 * smooth, 100.0 * flat);
        assert!(smooth < 0.4 * flat, "{name}: shading normals bring the coarse sphere near the fine one: {smooth} against {flat} flat");
        // Measured with shading normals 7.9% (mirror) and 5.6% (glass), flat 30.2% and 28.7%
        // (were held under 15%); printed to 0.1%.
        let measured = if name == "mirror" { 0.079 } else { 0.056 };
        common::bound::check(&format!("{name} sphere of 32 segments with shading normals against 64"), smooth, measured, 5e-4, common::bound::MARGIN);
    }
}

#[test]
fn normals_that_cannot_shade_fall_back_to_the_geometric_normal_with_a_warning() {
    let mut b = radray_scenegen::scenes::cornell();
    let mirror = b.material(MaterialDef::mirror("mirror", [0.9; 3]));
    let (positions, indices) = uv_sphere(MIRROR_CENTRE, RADIUS, 16, 8);
    let mut normals = sphere_normals(MIRROR_CENTRE, &positions);
    normals[40] = [0.0, 0.0, 0.0];
    normals[41] = [f32::NAN, 0.0, 1.0];
    b.mesh_with_normals("zero_normals", positions.clone(), normals, indices.clone(), Some(mirror));
    let inward: Vec<[f32; 3]> = sphere_normals(MIRROR_CENTRE, &positions).iter().map(|n| n.map(|c| -c)).collect();
    b.mesh_with_normals("inward_normals", positions, inward, indices, Some(mirror));
    let scene = common::scene_from(&b, "bad-normals.glb");
    let warned = |surface: &str, what: &str| scene.warnings.iter().any(|w| w.contains(&format!("'{surface}'")) && w.contains(what));
    assert!(warned("zero_normals", "zero length or not finite"), "{:?}", scene.warnings);
    assert!(warned("inward_normals", "against their winding"), "{:?}", scene.warnings);
    let of = |name: &str| scene.surfaces.iter().position(|s| s.name == name).unwrap() as u32;
    let tris = |s: u32| scene.triangles.iter().filter(move |t| t.surface == s);
    assert!(tris(of("inward_normals")).all(|t| t.normals.is_none()));
    let (with, without) = tris(of("zero_normals")).fold((0, 0), |(a, b), t| if t.normals.is_some() { (a + 1, b) } else { (a, b + 1) });
    assert!(with > 0 && (1..=12).contains(&without), "{with} with normals, {without} without");
    // Diffuse surfaces are shaded by pass one: their normals are not kept.
    assert!(tris(of("floor")).all(|t| t.normals.is_none()));
}
