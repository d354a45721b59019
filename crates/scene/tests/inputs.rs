//! Every material input and accessor form of issue 16: each texture's own `texCoord` and
//! `KHR_texture_transform`, `COLOR_0`, alpha masks, `KHR_materials_unlit`, integer and
//! quantized attributes, compressed-geometry extensions, and required extensions the gltf
//! crate does not know.

use glam::{Vec2, Vec3};
use radray_scene::{load_slice, AlphaMode, ErrorKind, MaterialKind, Scene};
use radray_scenegen::{glb_from_parts, GltfBuilder, MaterialDef, TextureDef};
use serde_json::{json, Value};

/// A unit quad in z = 0 (two triangles) with TEXCOORD_0 = its xy, material `m`.
fn quad(m: MaterialDef) -> GltfBuilder {
    let mut b = GltfBuilder::new();
    let i = b.material(m);
    let p = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]];
    b.mesh_with_uvs("quad", p, vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]], vec![0, 1, 2, 0, 2, 3], Some(i));
    b
}

/// A 2x2 RGBA texture: alpha 0 in the left column, 1 in the right; colour grey 128.
fn half_alpha() -> TextureDef {
    let px = |a: u8| [128u8, 128, 128, a];
    TextureDef { width: 2, height: 2, rgb: [px(0), px(255), px(0), px(255)].concat() }
}

fn load(b: &GltfBuilder, edit: impl FnOnce(&mut Value, &mut Vec<u8>)) -> Result<Scene, radray_scene::Error> {
    let (mut doc, mut bin) = b.to_json_and_bin();
    edit(&mut doc, &mut bin);
    doc["buffers"][0]["byteLength"] = json!(bin.len());
    load_slice(&glb_from_parts(&doc, &bin), "inputs.glb", None)
}

/// Appends a VEC2 float accessor of `values` and returns its index.
fn add_vec2(doc: &mut Value, bin: &mut Vec<u8>, values: &[[f32; 2]]) -> usize {
    let at = bin.len();
    for v in values.iter().flatten() {
        bin.extend_from_slice(&v.to_le_bytes());
    }
    doc["bufferViews"].as_array_mut().unwrap().push(json!({"buffer": 0, "byteOffset": at, "byteLength": 8 * values.len()}));
    let view = doc["bufferViews"].as_array().unwrap().len() - 1;
    doc["accessors"].as_array_mut().unwrap().push(json!({"bufferView": view, "componentType": 5126, "count": values.len(), "type": "VEC2"}));
    doc["accessors"].as_array().unwrap().len() - 1
}

/// Appends an accessor of raw little-endian `bytes` (`count` elements) and returns its index.
fn add_raw(doc: &mut Value, bin: &mut Vec<u8>, bytes: &[u8], accessor: Value) -> usize {
    while bin.len() % 4 != 0 {
        bin.push(0);
    }
    let at = bin.len();
    bin.extend_from_slice(bytes);
    doc["bufferViews"].as_array_mut().unwrap().push(json!({"buffer": 0, "byteOffset": at, "byteLength": bytes.len()}));
    let mut accessor = accessor;
    accessor["bufferView"] = json!(doc["bufferViews"].as_array().unwrap().len() - 1);
    doc["accessors"].as_array_mut().unwrap().push(accessor);
    doc["accessors"].as_array().unwrap().len() - 1
}

#[test]
fn each_texture_reads_its_own_set_through_its_own_transform() {
    let b = quad(MaterialDef { texture: Some(half_alpha()), ..MaterialDef::emitter("panel", [1.0; 3], [2.0; 3]) });
    let (offset, rotation, scale) = ([0.25f32, -0.5], std::f32::consts::FRAC_PI_2, [2.0f32, 0.5]);
    let scene = load(&b, |doc, bin| {
        // TEXCOORD_1 = 1 - xy; the base colour reads it through a transform, the emission reads
        // TEXCOORD_0 as it is.
        let set1: Vec<[f32; 2]> = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]].iter().map(|p: &[f32; 2]| [1.0 - p[0], 1.0 - p[1]]).collect();
        let a = add_vec2(doc, bin, &set1);
        doc["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_1"] = json!(a);
        let m = &mut doc["materials"][0];
        m["pbrMetallicRoughness"]["baseColorTexture"] = json!({"index": 0, "texCoord": 0, "extensions": {"KHR_texture_transform": {"offset": offset, "rotation": rotation, "scale": scale, "texCoord": 1}}});
        m["emissiveTexture"] = json!({"index": 0, "texCoord": 0});
        doc["extensionsUsed"] = json!(["KHR_texture_transform"]);
        doc["extensionsRequired"] = json!(["KHR_texture_transform"]);
    })
    .unwrap();
    assert!(scene.warnings.is_empty(), "{:?}", scene.warnings);
    for t in &scene.triangles {
        let (uvs, emissive) = (t.uvs.unwrap(), t.emissive_uvs.unwrap());
        for k in 0..3 {
            let p = t.positions[k].truncate();
            assert!((emissive[k] - p).length() < 1e-6, "emissive uv {:?} at {p:?}", emissive[k]);
            // The transform by hand: scale, then the rotation glTF's sample model and viewers
            // use (u' = cos u + sin v, v' = -sin u + cos v), then the offset.
            let q = (Vec2::ONE - p) * Vec2::from(scale);
            let (s, c) = rotation.sin_cos();
            let expected = Vec2::from(offset) + Vec2::new(c * q.x + s * q.y, -s * q.x + c * q.y);
            assert!((uvs[k] - expected).length() < 1e-5, "base uv {:?}, expected {expected:?}", uvs[k]);
        }
    }
}

#[test]
fn vertex_colours_multiply_the_base_colour_in_every_form() {
    let b = quad(MaterialDef::diffuse("grey", [0.5; 3]));
    // VEC4 of normalized bytes (alpha read), VEC3 of normalized shorts, VEC3 of floats.
    let colours = [[255u8, 0, 0, 255], [0, 255, 0, 128], [0, 0, 255, 255], [255, 255, 255, 0]];
    let forms: Vec<(Vec<u8>, Value)> = vec![
        (colours.concat(), json!({"componentType": 5121, "normalized": true, "count": 4, "type": "VEC4"})),
        (colours.iter().flat_map(|c| c[..3].iter().flat_map(|&v| ((v as u16) * 257).to_le_bytes())).collect(), json!({"componentType": 5123, "normalized": true, "count": 4, "type": "VEC3"})),
        (colours.iter().flat_map(|c| c[..3].iter().flat_map(|&v| (v as f32 / 255.0).to_le_bytes())).collect(), json!({"componentType": 5126, "count": 4, "type": "VEC3"})),
    ];
    for (k, (bytes, accessor)) in forms.into_iter().enumerate() {
        let scene = load(&b, |doc, bin| {
            let a = add_raw(doc, bin, &bytes, accessor);
            doc["meshes"][0]["primitives"][0]["attributes"]["COLOR_0"] = json!(a);
        })
        .unwrap();
        // Vertex 1 of the first triangle is (1, 0): green.
        let t = &scene.triangles[0];
        let colour = scene.base_color_detail(t, Vec2::new(1.0, 0.0));
        assert!((colour - Vec3::new(0.0, 1.0, 0.0)).length() < 1e-4, "form {k}: {colour:?}");
        let mid = scene.base_color_detail(t, Vec2::new(0.5, 0.5));
        assert!((mid - Vec3::new(0.0, 0.5, 0.5)).length() < 1e-4, "form {k}: {mid:?}");
        if k == 0 {
            assert!((scene.alpha_at(t, Vec2::new(1.0, 0.0)) - 128.0 / 255.0).abs() < 1e-6);
        }
    }
    // Integers that are not normalized are not a colour glTF allows.
    let e = load(&b, |doc, bin| {
        let a = add_raw(doc, bin, &[1u8; 16], json!({"componentType": 5121, "count": 4, "type": "VEC4"}));
        doc["meshes"][0]["primitives"][0]["attributes"]["COLOR_0"] = json!(a);
    })
    .unwrap_err();
    assert!(e.to_string().contains("COLOR_0"), "{e}");
}

#[test]
fn alpha_masks_cut_where_alpha_is_below_the_cutoff_and_blend_is_read_as_mask() {
    let b = quad(MaterialDef { texture: Some(half_alpha()), ..MaterialDef::diffuse("leaf", [0.5; 3]) });
    for (mode, cutoff) in [("MASK", Some(0.25)), ("MASK", None), ("BLEND", None)] {
        let scene = load(&b, |doc, _| {
            doc["materials"][0]["alphaMode"] = json!(mode);
            if let Some(c) = cutoff {
                doc["materials"][0]["alphaCutoff"] = json!(c);
            }
        })
        .unwrap();
        let m = &scene.materials[0];
        assert_eq!(m.alpha_mode, AlphaMode::Mask { cutoff: cutoff.unwrap_or(0.5) });
        assert_eq!(scene.warnings.iter().any(|w| w.contains("BLEND is read as MASK")), mode == "BLEND", "{:?}", scene.warnings);
        // The texture's left column is transparent: u < 0.5 is cut (bilinear alpha crosses any
        // cutoff in (0, 1) between texel centres 0.25 and 0.75).
        let t = &scene.triangles[0]; // corners (0,0), (1,0), (1,1): u = b1 + b2
        assert!(!scene.present_at(t, Vec2::new(0.1, 0.05)), "{mode}: u 0.15 is cut");
        assert!(scene.present_at(t, Vec2::new(0.8, 0.1)), "{mode}: u 0.9 is there");
        let cut = scene.cutouts().expect("a masked material");
        assert!(!cut.present(0, Vec2::new(0.1, 0.05)) && cut.present(0, Vec2::new(0.8, 0.1)), "the ray queries' copy agrees");
    }
    // Opaque: nothing is cut, and no cutouts are made.
    let scene = load(&b, |_, _| {}).unwrap();
    assert!(scene.present_at(&scene.triangles[0], Vec2::new(0.1, 0.05)) && scene.cutouts().is_none());
}

#[test]
fn unlit_materials_emit_their_base_colour_and_reflect_nothing() {
    let b = quad(MaterialDef::diffuse("sign", [0.9, 0.3, 0.1]));
    let scene = load(&b, |doc, _| {
        doc["materials"][0]["extensions"] = json!({"KHR_materials_unlit": {}});
        doc["extensionsUsed"] = json!(["KHR_materials_unlit"]);
        doc["extensionsRequired"] = json!(["KHR_materials_unlit"]);
    })
    .unwrap();
    let m = &scene.materials[0];
    assert_eq!(m.kind, MaterialKind::Diffuse);
    assert!(m.unlit && (m.emission - Vec3::new(0.9, 0.3, 0.1)).length() < 1e-6 && m.base_color == Vec3::ZERO, "{m:?}");
    assert!(!scene.warnings.iter().any(|w| w.contains("no emitter")), "{:?}", scene.warnings);
}

/// The quad's POSITION as `ty` (`5120` i8, `5122` i16, ...) integers of its corners times
/// `unit`, normalized or not, with the node scaled back by `1 / unit` (or, normalized, by 1).
fn quantized(ty: u32, normalized: bool, used: bool) -> Result<Scene, radray_scene::Error> {
    let b = quad(MaterialDef::emitter("lamp", [0.5; 3], [1.0; 3]));
    load(&b, |doc, bin| {
        let (size, max) = match ty {
            5120 => (1, 127.0),
            5121 => (1, 255.0),
            5122 => (2, 32767.0),
            _ => (2, 65535.0),
        };
        let corners = [[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]];
        let mut bytes = Vec::new();
        for c in corners {
            for v in c {
                let q = (v * max) as i64;
                bytes.extend_from_slice(&q.to_le_bytes()[..size]);
            }
            // Each element is padded to 4-byte alignment, as glTF asks of vertex attributes.
            bytes.extend(std::iter::repeat_n(0u8, (4 - (3 * size) % 4) % 4));
        }
        let stride = 3 * size + (4 - (3 * size) % 4) % 4;
        let bound = if normalized { 1.0 } else { max };
        let a = add_raw(doc, bin, &bytes, json!({"componentType": ty, "normalized": normalized, "count": 4, "type": "VEC3", "min": [0, 0, 0], "max": [bound, bound, 0]}));
        let views = doc["bufferViews"].as_array_mut().unwrap();
        let last = views.len() - 1;
        views[last]["byteStride"] = json!(stride);
        doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = json!(a);
        if !normalized {
            doc["nodes"][0]["scale"] = json!([1.0 / max, 1.0 / max, 1.0]);
        }
        if used {
            doc["extensionsUsed"] = json!(["KHR_mesh_quantization"]);
            doc["extensionsRequired"] = json!(["KHR_mesh_quantization"]);
        }
    })
}

#[test]
fn quantized_positions_are_read_under_khr_mesh_quantization() {
    for ty in [5120, 5121, 5122, 5123] {
        for normalized in [true, false] {
            let scene = quantized(ty, normalized, true).unwrap_or_else(|e| panic!("type {ty} normalized {normalized}: {e}"));
            let t = &scene.triangles[0];
            let expected = [Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0)];
            for k in 0..3 {
                assert!((t.positions[k] - expected[k]).length() < 1e-5, "type {ty} normalized {normalized}: {:?}", t.positions);
            }
        }
    }
    let e = quantized(5122, true, false).unwrap_err();
    assert!(e.to_string().contains("POSITION") && e.to_string().contains("KHR_mesh_quantization"), "{e}");
}

#[test]
fn compressed_geometry_is_refused_when_required_and_warned_about_when_optional() {
    let b = quad(MaterialDef::emitter("lamp", [0.5; 3], [1.0; 3]));
    for ext in ["KHR_draco_mesh_compression", "EXT_meshopt_compression"] {
        let e = load(&b, |doc, _| {
            doc["extensionsUsed"] = json!([ext]);
            doc["extensionsRequired"] = json!([ext]);
        })
        .unwrap_err();
        assert_eq!(e.kind, ErrorKind::Unsupported);
        assert!(e.to_string().contains(ext) && e.to_string().contains("compressed geometry"), "{e}");
        let scene = load(&b, |doc, _| doc["extensionsUsed"] = json!([ext])).unwrap();
        assert!(scene.warnings.iter().any(|w| w.contains(ext) && w.contains("fallback")), "{:?}", scene.warnings);
    }
}

#[test]
fn required_extensions_the_gltf_crate_does_not_know_still_load() {
    let b = quad(MaterialDef { roughness: 0.0, ..MaterialDef::glass("glass", 1.5) });
    let scene = load(&b, |doc, _| {
        doc["extensionsUsed"] = json!(["KHR_materials_transmission", "KHR_materials_volume", "KHR_materials_ior"]);
        doc["extensionsRequired"] = json!(["KHR_materials_transmission", "KHR_materials_volume"]);
    })
    .unwrap();
    assert_eq!(scene.materials[0].kind, MaterialKind::Glass { ior: 1.5 });
}

/// Standard base64 (RFC 4648, with padding), for data URIs.
fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::new();
    for c in bytes.chunks(3) {
        let n = (c[0] as u32) << 16 | (*c.get(1).unwrap_or(&0) as u32) << 8 | *c.get(2).unwrap_or(&0) as u32;
        for k in 0..4 {
            out.push(if k <= c.len() { A[(n >> (18 - 6 * k) & 63) as usize] as char } else { '=' });
        }
    }
    out
}

/// A textured quad as a `.gltf` whose buffer and image are separate files beside it, or data
/// URIs inside it: both load as the GLB does.
#[test]
fn external_files_and_data_uris_load_as_the_glb_does() {
    let b = quad(MaterialDef { texture: Some(half_alpha()), ..MaterialDef::emitter("panel", [0.5; 3], [1.0; 3]) });
    let glb = load_slice(&b.to_glb(), "quad.glb", None).unwrap();
    let (doc, bin) = b.to_json_and_bin();
    let image_view = doc["images"][0]["bufferView"].as_u64().unwrap() as usize;
    let view = &doc["bufferViews"][image_view];
    let at = view["byteOffset"].as_u64().unwrap_or(0) as usize;
    let png = bin[at..at + view["byteLength"].as_u64().unwrap() as usize].to_vec();
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("external_files");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    for (name, buffer_uri, image_uri) in [("files.gltf", "quad.bin".to_string(), "quad.png".to_string()), ("inline.gltf", format!("data:application/octet-stream;base64,{}", base64(&bin)), format!("data:image/png;base64,{}", base64(&png)))] {
        let mut d = doc.clone();
        d["buffers"][0]["uri"] = json!(buffer_uri);
        d["images"][0] = json!({"uri": image_uri});
        std::fs::write(dir.join("quad.bin"), &bin).unwrap();
        std::fs::write(dir.join("quad.png"), &png).unwrap();
        std::fs::write(dir.join(name), serde_json::to_vec(&d).unwrap()).unwrap();
        let scene = radray_scene::load(&dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(format!("{:?}", scene.triangles), format!("{:?}", glb.triangles), "{name}");
        assert!(scene.textures[0].texels == glb.textures[0].texels && scene.textures[0].alpha == glb.textures[0].alpha, "{name}");
    }
    // A missing external file names itself.
    std::fs::remove_file(dir.join("quad.bin")).unwrap();
    let e = radray_scene::load(&dir.join("files.gltf")).unwrap_err();
    assert!(e.to_string().contains("files.gltf") && e.to_string().contains("buffers[0]") && e.to_string().contains("quad.bin"), "{e}");
}

/// POSITION and TEXCOORD_0 interleaved in one strided view load as the separate views do.
#[test]
fn interleaved_attributes_load_as_separate_ones_do() {
    let b = quad(MaterialDef { texture: Some(half_alpha()), ..MaterialDef::diffuse("quad", [0.5; 3]) });
    let plain = load_slice(&b.to_glb(), "quad.glb", None).unwrap();
    let scene = load(&b, |doc, bin| {
        let p = [[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]];
        let mut bytes = Vec::new();
        for v in p {
            bytes.extend(v.iter().flat_map(|c| c.to_le_bytes()));
            bytes.extend([v[0], v[1]].iter().flat_map(|c| c.to_le_bytes()));
        }
        while bin.len() % 4 != 0 {
            bin.push(0);
        }
        let at = bin.len();
        bin.extend_from_slice(&bytes);
        doc["bufferViews"].as_array_mut().unwrap().push(json!({"buffer": 0, "byteOffset": at, "byteLength": bytes.len(), "byteStride": 20}));
        let view = doc["bufferViews"].as_array().unwrap().len() - 1;
        let accessors = doc["accessors"].as_array_mut().unwrap();
        accessors.push(json!({"bufferView": view, "componentType": 5126, "count": 4, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]}));
        accessors.push(json!({"bufferView": view, "byteOffset": 12, "componentType": 5126, "count": 4, "type": "VEC2"}));
        let n = accessors.len();
        let attributes = &mut doc["meshes"][0]["primitives"][0]["attributes"];
        attributes["POSITION"] = json!(n - 2);
        attributes["TEXCOORD_0"] = json!(n - 1);
    })
    .unwrap();
    assert_eq!(format!("{:?}", scene.triangles), format!("{:?}", plain.triangles));
}
