//! Textured surfaces: pass one uses each element's mean reflectance, the image re-applies the
//! texture's detail (../shared/SCENES.md).

mod common;

use radray_scenegen::{CameraDef, GltfBuilder, MaterialDef, TextureDef};
use radray_trace::RenderSettings;

/// sRGB 8-bit code of a linear value (the writer stores sRGB, as glTF says).
fn srgb8(linear: f32) -> u8 {
    (radray_image::png::linear_to_srgb(linear) * 255.0).round() as u8
}

fn checker_room() -> GltfBuilder {
    // A 64x64 texture of 2x2 squares: dark (0.2) where the square indices differ in parity.
    let (n, dark, bright) = (64u32, srgb8(0.2), srgb8(0.8));
    let mut rgb = Vec::new();
    for y in 0..n {
        for x in 0..n {
            let v = if (x / 32 + y / 32) % 2 == 0 { bright } else { dark };
            rgb.extend_from_slice(&[v, v, v]);
        }
    }
    let mut b = GltfBuilder::new();
    let floor = b.material(MaterialDef { texture: Some(TextureDef { width: n, height: n, rgb }), ..MaterialDef::diffuse("checker", [1.0; 3]) });
    let lamp = b.material(MaterialDef::emitter("lamp", [0.0; 3], [5.0; 3]));
    let positions = vec![[-1.0, 0.0, -1.0], [-1.0, 0.0, 1.0], [1.0, 0.0, 1.0], [1.0, 0.0, -1.0]];
    let uvs = vec![[0.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, 0.0]];
    b.mesh_with_uvs("floor", positions, uvs, vec![0, 1, 2, 0, 2, 3], Some(floor));
    b.quads("lamp", &[[[-0.3, 1.0, -0.3], [0.3, 1.0, -0.3], [0.3, 1.0, 0.3], [-0.3, 1.0, 0.3]]], Some(lamp));
    b.camera(CameraDef { name: "top".into(), position: [0.0, 3.0, 0.0], forward: [0.0, -1.0, 0.0], up: [0.0, 0.0, -1.0], yfov: 0.7, aspect_ratio: 1.0 });
    b
}

#[test]
fn texture_detail_is_reapplied_over_the_mean_reflectance() {
    let scene = common::scene_from(&checker_room(), "checker.glb");
    let (frame, solution) = common::render(&scene, &radray_radiosity::Settings::default(), 96, 96, &RenderSettings::default());

    // Pass one sees the mean: area-weighted element reflectance of the floor is (0.2 + 0.8) / 2.
    let (mut area, mut refl) = (0.0f64, 0.0f64);
    for &e in solution.leaves() {
        let el = &solution.mesh().elements[e as usize];
        if scene.surfaces[solution.mesh().polygons[el.polygon as usize].surface as usize].name == "floor" {
            area += el.area;
            refl += el.area * el.reflectance.x as f64;
        }
    }
    let mean = refl / area;
    println!("floor mean element reflectance {mean:.4}");
    // Measured 0.5003 (was held within 0.01).
    common::bound::check("textured floor's mean element reflectance", (mean - 0.5).abs(), 3.3e-4, 1e-5, common::bound::MARGIN);

    // The image shows the texels: points of a bright and a dark square mirrored in x differ by the
    // reflectance ratio, as their irradiance is equal by symmetry. (The lamp's black back hides
    // the middle of the view; these pixels see the floor at u, v = 0.15 and 0.85, 0.15.)
    let img = &frame.combined;
    radray_image::png::write(&common::scratch("textures").join("checker.png"), img, 1.0).unwrap();
    let (bright, dark) = (img.get(15, 15).x, img.get(80, 15).x);
    let decode = |v: u8| {
        let c = v as f32 / 255.0;
        if c <= 0.04045 { c / 12.92 } else { ((c + 0.055) / 1.055).powf(2.4) }
    };
    let ratio = decode(srgb8(0.8)) / decode(srgb8(0.2));
    println!("bright {bright:.4}, dark {dark:.4}: ratio {:.3} (texels {ratio:.3})", bright / dark);
    // Measured 3.966 against the texels' 3.965 (was held within 3%).
    assert!(dark > 0.0);
    common::bound::check("texture detail over the mean reflectance: bright over dark", (bright / dark / ratio - 1.0).abs() as f64, 4.1e-4, 1e-5, common::bound::MARGIN);
}

/// The area-weighted mean over the leaves of surface `name` of `value(element id)`.
fn surface_mean(scene: &radray_scene::Scene, solution: &radray_radiosity::RadiositySolution, name: &str, value: impl Fn(u32) -> glam::Vec3) -> glam::Vec3 {
    let mesh = solution.mesh();
    let (mut area, mut sum) = (0.0f64, glam::DVec3::ZERO);
    for &e in solution.leaves() {
        let el = &mesh.elements[e as usize];
        if scene.surfaces[mesh.polygons[el.polygon as usize].surface as usize].name == name {
            area += el.area;
            sum += value(e).as_dvec3() * el.area;
        }
    }
    (sum / area).as_vec3()
}

/// A black wall whose emissive texture is a small lit window (a 4x4-texel square of a 16x16
/// texture, 1/16 of the wall), over a grey floor; or, with `as_geometry`, the same window as a
/// quad of its own in front of a plain black wall.
fn window_wall(as_geometry: bool) -> GltfBuilder {
    let mut b = GltfBuilder::new();
    let (n, radiance) = (16u32, 5.0f32);
    // Wall: x in [-1, 1], y in [0, 2], z = 1, facing -z; uv (0, 0) at its top-left (x = 1, y = 2
    // seen from the front). The window is texels 6..10 in u and 3..7 in v.
    let wall = [[1.0, 2.0, 1.0], [1.0, 0.0, 1.0], [-1.0, 0.0, 1.0], [-1.0, 2.0, 1.0]];
    let uvs = vec![[0.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, 0.0]];
    let at = |u: f32, v: f32| [1.0 - 2.0 * u, 2.0 - 2.0 * v, 0.999];
    if as_geometry {
        let m = b.material(MaterialDef::diffuse("black", [0.0; 3]));
        b.mesh_with_uvs("wall", wall.to_vec(), uvs, vec![0, 1, 2, 0, 2, 3], Some(m));
        let lit = b.material(MaterialDef::emitter("window", [0.0; 3], [radiance; 3]));
        let (u0, u1, v0, v1) = (6.0 / 16.0, 10.0 / 16.0, 3.0 / 16.0, 7.0 / 16.0);
        b.quads("window", &[[at(u0, v0), at(u0, v1), at(u1, v1), at(u1, v0)]], Some(lit));
    } else {
        let mut rgb = Vec::new();
        for y in 0..n {
            for x in 0..n {
                let v = if (6..10).contains(&x) && (3..7).contains(&y) { 255 } else { 0 };
                rgb.extend_from_slice(&[v, v, v]);
            }
        }
        let m = b.material(MaterialDef { texture: Some(TextureDef { width: n, height: n, rgb }), ..MaterialDef::emitter("wall", [0.0; 3], [radiance; 3]) });
        b.mesh_with_uvs("wall", wall.to_vec(), uvs, vec![0, 1, 2, 0, 2, 3], Some(m));
    }
    let floor = b.material(MaterialDef::diffuse("floor", [0.5; 3]));
    b.quads("floor", &[[[-1.0, 0.0, -1.0], [-1.0, 0.0, 1.0], [1.0, 0.0, 1.0], [1.0, 0.0, -1.0]]], Some(floor));
    b.camera(CameraDef { name: "front".into(), position: [0.0, 1.0, -1.5], forward: [0.0, 0.0, 1.0], up: [0.0, 1.0, 0.0], yfov: 0.9, aspect_ratio: 1.0 });
    b
}

/// Issue 16: an emissive texture modulates emission. Before, the whole wall emitted its factor
/// (mean radiance 16 times the window's share). Now pass one's elements emit the texture's
/// mean over them, the floor receives what a window of that size gives, and the image shows
/// the window, not the wall, lit.
#[test]
fn an_emissive_texture_modulates_emission_in_both_passes() {
    let settings = radray_radiosity::Settings::default();
    // The builder writes a base-colour texture; the wall's is its emissive texture.
    let (mut doc, bin) = window_wall(false).to_json_and_bin();
    let wall = doc["materials"].as_array().unwrap().iter().position(|m| m["name"] == "wall").unwrap();
    let info = doc["materials"][wall]["pbrMetallicRoughness"].as_object_mut().unwrap().remove("baseColorTexture").unwrap();
    doc["materials"][wall]["emissiveTexture"] = info;
    let textured = radray_scene::load_slice(&radray_scenegen::glb_from_parts(&doc, &bin), "window-wall.glb", None).unwrap();
    assert!(textured.warnings.is_empty(), "{:?}", textured.warnings);
    let geometric = common::scene_from(&window_wall(true), "window-quad.glb");
    let (frame, solution) = common::render(&textured, &settings, 64, 64, &RenderSettings::default());
    let (frame_g, solution_g) = common::render(&geometric, &settings, 64, 64, &RenderSettings::default());
    radray_image::png::write(&common::scratch("emissive-texture").join("wall.png"), &frame.combined, 0.2).unwrap();

    // Pass one: the wall's mean emitted radiosity is pi L / 16; the floor's irradiance matches
    // the geometric window's.
    let emitted = surface_mean(&textured, &solution, "wall", |e| solution.mesh().elements[e as usize].emission).x;
    let expected = std::f32::consts::PI * 5.0 / 16.0;
    println!("wall's mean emission {emitted:.4} (expected {expected:.4})");
    // Measured 0.9817 against 0.9817 (was held within 3%).
    common::bound::check("emissive texture: the wall's mean emission", (emitted / expected - 1.0).abs() as f64, 0.0, 1e-4, common::bound::MARGIN);
    let floor = surface_mean(&textured, &solution, "floor", |e| solution.irradiance()[e as usize]).x;
    let floor_g = surface_mean(&geometric, &solution_g, "floor", |e| solution_g.irradiance()[e as usize]).x;
    println!("floor's mean irradiance {floor:.4}, with the window as geometry {floor_g:.4}");
    // Measured 0.1300 against 0.1279 with the window as geometry (was held within 3%).
    common::bound::check("emissive texture: the floor's irradiance against the window as geometry", (floor / floor_g - 1.0).abs() as f64, 1.68e-2, 1e-4, common::bound::MARGIN);

    // Pass two: every wall pixel well inside the window shows L, every one well outside shows
    // nothing; the floor's pixels agree with the geometric window's within 5% on average.
    let view = radray_trace::View::new(&textured.cameras[0], 64, 64);
    let accel = common::accel_for(&textured);
    let (mut inside, mut outside, mut floor_px) = (Vec::new(), Vec::new(), (0.0f64, 0.0f64));
    for y in 0..64 {
        for x in 0..64 {
            let Some(hit) = common::first_surface(&textured, &accel, &view, x, y) else { continue };
            let (name, p) = hit;
            if name == "wall" {
                let (u, v) = ((1.0 - p.x) / 2.0, (2.0 - p.y) / 2.0);
                let texel = (u * 16.0, v * 16.0);
                let margin = 0.75;
                let within = texel.0 > 6.0 + margin && texel.0 < 10.0 - margin && texel.1 > 3.0 + margin && texel.1 < 7.0 - margin;
                let away = texel.0 < 6.0 - margin || texel.0 > 10.0 + margin || texel.1 < 3.0 - margin || texel.1 > 7.0 + margin;
                if within {
                    inside.push(frame.combined.get(x, y).x);
                } else if away {
                    outside.push(frame.combined.get(x, y).x);
                }
            } else if name == "floor" {
                floor_px.0 += frame.combined.get(x, y).x as f64;
                floor_px.1 += frame_g.combined.get(x, y).x as f64;
            }
        }
    }
    let worst_in = inside.iter().fold(0.0f32, |w, v| w.max((v / 5.0 - 1.0).abs()));
    let worst_out = outside.iter().fold(0.0f32, |w, v| w.max(*v));
    println!("{} pixels inside the window: worst {:.2}% from L; {} outside: brightest {worst_out:.4}; floor's pixels {:.4} vs {:.4}", inside.len(), 100.0 * worst_in, outside.len(), floor_px.0, floor_px.1);
    assert!(inside.len() > 20 && outside.len() > 500);
    // Measured 0.00% inside the window and 0 outside (were held under 1% and 1e-3); the floor's
    // pixels 4.1977 against 4.1339 (within 5%).
    common::bound::check("emissive texture: worst pixel inside the window", worst_in as f64, 0.0, 1e-4, common::bound::MARGIN);
    common::bound::check("emissive texture: brightest pixel outside the window", worst_out as f64, 0.0, 1e-4, common::bound::MARGIN);
    common::bound::check("emissive texture: the floor's pixels against the window as geometry", (floor_px.0 / floor_px.1 - 1.0).abs(), 1.54e-2, 1e-4, common::bound::MARGIN);
}

/// A lamp over a grille (a double-sided quad whose alpha mask cuts half of it away in an 8x8
/// checker) over a floor: `masked` false makes the grille whole.
fn grille_room(masked: bool, floor_reflectance: f32) -> GltfBuilder {
    let mut b = GltfBuilder::new();
    let n = 8u32;
    let mut rgb = Vec::new();
    for y in 0..n {
        for x in 0..n {
            let a = if (x + y) % 2 == 0 { 255 } else { 0 };
            rgb.extend_from_slice(&[255, 255, 255, a]);
        }
    }
    let mut grille = MaterialDef { texture: Some(TextureDef { width: n, height: n, rgb }), ..MaterialDef::diffuse("grille", [0.5; 3]).double_sided() };
    if !masked {
        grille.texture = None;
    }
    let g = b.material(grille);
    let positions = vec![[-1.0, 1.0, -1.0], [-1.0, 1.0, 1.0], [1.0, 1.0, 1.0], [1.0, 1.0, -1.0]];
    b.mesh_with_uvs("grille", positions, vec![[0.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, 0.0]], vec![0, 1, 2, 0, 2, 3], Some(g));
    let lamp = b.material(MaterialDef::emitter("lamp", [0.0; 3], [5.0; 3]));
    b.quads("lamp", &[[[-0.2, 2.0, -0.2], [0.2, 2.0, -0.2], [0.2, 2.0, 0.2], [-0.2, 2.0, 0.2]]], Some(lamp));
    let floor = b.material(MaterialDef::diffuse("floor", [floor_reflectance; 3]));
    b.quads("floor", &[[[-1.0, 0.0, -1.0], [-1.0, 0.0, 1.0], [1.0, 0.0, 1.0], [1.0, 0.0, -1.0]]], Some(floor));
    b.camera(CameraDef { name: "top".into(), position: [0.0, 3.0, 0.0], forward: [0.0, -1.0, 0.0], up: [0.0, 0.0, -1.0], yfov: 2.0 * 0.5f32.atan(), aspect_ratio: 1.0 });
    b
}

/// Issue 16: `alphaMode: MASK` cuts holes in both passes. Half the grille is cut away: the
/// floor gets half the lamp's direct light it would get with no grille in the way... and the
/// image shows the floor through the holes and the grille, at its own radiance, between them.
#[test]
fn an_alpha_mask_cuts_holes_in_both_passes() {
    let settings = radray_radiosity::Settings::default();
    let with_json = |masked: bool, floor: f32| {
        let (mut doc, bin) = grille_room(masked, floor).to_json_and_bin();
        if masked {
            doc["materials"][0]["alphaMode"] = serde_json::json!("MASK");
        }
        radray_scene::load_slice(&radray_scenegen::glb_from_parts(&doc, &bin), "grille.glb", None).unwrap()
    };
    // Pass one: the floor's direct irradiance through the grille, against an open room.
    let masked = with_json(true, 0.5);
    let mut open = with_json(false, 0.5);
    let grille = open.surfaces.iter().position(|s| s.name == "grille").unwrap() as u32;
    open.triangles.retain(|t| t.surface != grille);
    let (solution, _) = common::solve(&masked, &settings);
    let (solution_open, _) = common::solve(&open, &settings);
    let through = surface_mean(&masked, &solution, "floor", |e| solution.direct_irradiance()[e as usize]).x;
    let unblocked = surface_mean(&open, &solution_open, "floor", |e| solution_open.direct_irradiance()[e as usize]).x;
    let grille_reflectance = surface_mean(&masked, &solution, "grille", |e| solution.mesh().elements[e as usize].reflectance).x;
    println!("floor's direct irradiance through the grille {through:.4}, open {unblocked:.4}: ratio {:.4}; grille's mean element reflectance {grille_reflectance:.4}", through / unblocked);
    // Measured 0.4998 and 0.2500 (were held within 0.03 and 0.01).
    common::bound::check("alpha mask: the floor's direct light through the grille, half", (through / unblocked - 0.5).abs() as f64, 2.2e-4, 1e-5, common::bound::MARGIN);
    common::bound::check("alpha mask: the grille's mean reflectance, half of 0.5", (grille_reflectance - 0.25).abs() as f64, 0.0, 1e-4, common::bound::MARGIN);

    // Pass two, over a black floor: the holes show black; the grille's pixels show what a whole
    // grille's do there (its elements hold half the light over their whole area, shown on the
    // half that is there).
    let (w, h) = (64, 64);
    let (frame, _) = common::render(&with_json(true, 0.0), &settings, w, h, &RenderSettings::default());
    let (whole, _) = common::render(&with_json(false, 0.0), &settings, w, h, &RenderSettings::default());
    radray_image::png::write(&common::scratch("alpha-mask").join("grille.png"), &frame.combined, 1.0).unwrap();
    // The grille spans the view: texel (i, j) covers pixels 8i..8i+8, 8j..8j+8 (u along -x, the
    // image's right... checked by the pixels, not assumed: a hole is whatever is black).
    let (mut holes, mut solid, mut worst) = (0, 0, 0.0f32);
    for j in 0..8 {
        for i in 0..8 {
            let (x, y) = (8 * i + 4, 8 * j + 4);
            // The lamp's back hides the middle of the view.
            if (16..48).contains(&x) && (16..48).contains(&y) {
                continue;
            }
            let (v, full) = (frame.combined.get(x, y).x, whole.combined.get(x, y).x);
            if v < 1e-4 {
                holes += 1;
            } else {
                solid += 1;
                worst = worst.max((v / full - 1.0).abs());
            }
        }
    }
    println!("{holes} texel centres show the black floor through holes, {solid} the grille: worst {:.2}% from the whole grille's radiance", 100.0 * worst);
    assert!(holes == solid && holes >= 16, "{holes} holes, {solid} solid");
    // Measured 0.00% (was held under 5%).
    common::bound::check("alpha mask: worst texel centre against the whole grille's radiance", worst as f64, 0.0, 1e-4, common::bound::MARGIN);
}
