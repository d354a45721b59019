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
    assert!((mean - 0.5).abs() < 0.01, "{mean}");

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
    assert!(dark > 0.0 && (bright / dark / ratio - 1.0).abs() < 0.03, "{} vs {ratio}", bright / dark);
}
