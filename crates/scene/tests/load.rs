//! Scene loading: the contract of ../shared/SCENES.md, and clear located errors for bad input.

use radray_scene::{load, load_slice, ErrorKind, MaterialKind};
use radray_scenegen::{glb_from_parts, scenes, GltfBuilder, MaterialDef};
use serde_json::json;

fn glb(b: &GltfBuilder) -> Vec<u8> {
    b.to_glb()
}

/// The scene's JSON and binary chunk, changed by `edit`, packed again.
fn edited(b: &GltfBuilder, edit: impl FnOnce(&mut serde_json::Value)) -> Vec<u8> {
    let (mut doc, bin) = b.to_json_and_bin();
    edit(&mut doc);
    glb_from_parts(&doc, &bin)
}

fn err(bytes: &[u8]) -> radray_scene::Error {
    load_slice(bytes, "bad.glb", None).expect_err("should be refused")
}

#[test]
fn cornell_box_loads_with_names_camera_and_materials() {
    let scene = load_slice(&glb(&scenes::cornell()), "cornell.glb", None).unwrap();
    // 46 in the file; the floor's two are cut along the blocks' feet (and keep their area).
    let (floor, rest): (Vec<_>, Vec<_>) = scene.triangles.iter().partition(|t| scene.surfaces[t.surface as usize].name == "floor");
    assert_eq!(rest.len(), 44);
    assert!(floor.len() > 2);
    let area: f32 = floor.iter().map(|t: &&radray_scene::Triangle| 0.5 * t.cross().length()).sum();
    assert!((area / (0.5 * (0.5528 + 0.5496) * 0.5592) - 1.0).abs() < 1e-5, "floor area {area}");
    let names: Vec<&str> = scene.surfaces.iter().map(|s| s.name.as_str()).collect();
    assert!(names.contains(&"red_wall") && names.contains(&"light") && names.contains(&"tall_block"));
    let cam = &scene.cameras[0];
    assert!((cam.position - glam::Vec3::new(0.278, 0.273, -0.8)).length() < 1e-6);
    assert!((cam.forward - glam::Vec3::Z).length() < 1e-6, "the camera looks down +z: {:?}", cam.forward);
    assert!((cam.right + glam::Vec3::X).length() < 1e-6, "image right is -x (red wall on the left)");
    let light = scene.materials.iter().find(|m| m.name == "light").unwrap();
    assert!((light.emission - glam::Vec3::new(17.0, 12.0, 4.0)).length() < 1e-4);
    assert!(scene.warnings.is_empty(), "{:?}", scene.warnings);
    // Every face's front points into the box (towards its centre).
    let centre = glam::Vec3::new(0.278, 0.274, 0.28);
    for t in &scene.triangles {
        let s = &scene.surfaces[t.surface as usize];
        if s.name.contains("block") {
            continue;
        }
        assert!(t.cross().dot(centre - t.positions[0]) > 0.0, "{} faces outwards", s.name);
    }
}

#[test]
fn material_kinds_follow_the_table_of_scenes_md() {
    let mut b = GltfBuilder::new();
    let mut add = |name: &str, m: MaterialDef| {
        let i = b.material(MaterialDef { name: name.into(), ..m });
        b.quads(name, &[[[0.0, 0.0, i as f32], [1.0, 0.0, i as f32], [1.0, 1.0, i as f32], [0.0, 1.0, i as f32]]], Some(i));
    };
    let base = MaterialDef::diffuse("", [0.5; 3]);
    let ext = |k: &str, v: serde_json::Value| {
        let mut m = serde_json::Map::new();
        m.insert(k.into(), v);
        m
    };
    add("diffuse", base.clone());
    add("mirror", MaterialDef { metallic: 1.0, roughness: 0.0, ..base.clone() });
    add("glossy", MaterialDef { metallic: 1.0, roughness: 0.3, ..base.clone() });
    add("rough_metal", MaterialDef { metallic: 1.0, roughness: 0.7, ..base.clone() });
    add("window", MaterialDef { extensions: ext("KHR_materials_transmission", json!({"transmissionFactor": 1.0})), ..base.clone() });
    let mut glass = ext("KHR_materials_transmission", json!({"transmissionFactor": 1.0}));
    glass.insert("KHR_materials_volume".into(), json!({"thicknessFactor": 0.1}));
    glass.insert("KHR_materials_ior".into(), json!({"ior": 1.33}));
    add("glass", MaterialDef { extensions: glass, ..base.clone() });
    add("paper", MaterialDef { extensions: ext("KHR_materials_diffuse_transmission", json!({"diffuseTransmissionFactor": 0.4, "diffuseTransmissionColorFactor": [1.0, 0.5, 0.25]})), ..base.clone() });
    let scene = load_slice(&glb(&b), "kinds.glb", None).unwrap();
    let kind = |n: &str| scene.materials.iter().find(|m| m.name == n).unwrap().kind;
    assert_eq!(kind("diffuse"), MaterialKind::Diffuse);
    assert_eq!(kind("mirror"), MaterialKind::Mirror);
    assert_eq!(kind("glossy"), MaterialKind::GlossyMetal { roughness: 0.3 });
    assert_eq!(kind("rough_metal"), MaterialKind::Diffuse);
    assert_eq!(kind("window"), MaterialKind::ThinWindow { ior: 1.5 });
    assert_eq!(kind("glass"), MaterialKind::Glass { ior: 1.33 });
    assert_eq!(kind("paper"), MaterialKind::Translucent { transmission: 0.4, color: glam::Vec3::new(1.0, 0.5, 0.25) });
    assert!(scene.warnings.iter().any(|w| w.contains("rough_metal") && w.contains("metallicFactor")), "{:?}", scene.warnings);
}

#[test]
fn missing_file_names_the_file() {
    let e = load(std::path::Path::new("/no/such/scene.glb")).unwrap_err();
    assert_eq!(e.kind, ErrorKind::Io);
    assert!(e.to_string().contains("/no/such/scene.glb"), "{e}");
}

#[test]
fn truncated_glb_is_a_clear_error() {
    let bytes = glb(&scenes::cornell());
    for cut in [10, 30, bytes.len() / 2, bytes.len() - 8] {
        let e = err(&bytes[..cut]);
        assert!(matches!(e.kind, ErrorKind::Parse | ErrorKind::Invalid), "cut at {cut}: {e}");
        assert!(e.to_string().starts_with("bad.glb"), "{e}");
    }
}

#[test]
fn json_errors_give_the_line() {
    let text = "{\n  \"asset\": {\"version\": \"2.0\"},\n  \"nodes\": [ oops ]\n}";
    let e = load_slice(text.as_bytes(), "broken.gltf", None).unwrap_err();
    assert_eq!(e.kind, ErrorKind::Parse);
    assert!(e.to_string().contains("line 3"), "{e}");
}

#[test]
fn non_triangle_primitive_names_the_mesh() {
    let bytes = edited(&scenes::parallel_plates(), |d| d["meshes"][1]["primitives"][0]["mode"] = json!(1));
    let e = err(&bytes);
    assert_eq!(e.kind, ErrorKind::Unsupported);
    assert!(e.to_string().contains("meshes[1].primitives[0]") && e.to_string().contains("mode"), "{e}");
}

#[test]
fn nan_position_is_located() {
    let b = scenes::parallel_plates();
    let (doc, mut bin) = b.to_json_and_bin();
    bin[4..8].copy_from_slice(&f32::NAN.to_le_bytes());
    let e = err(&glb_from_parts(&doc, &bin));
    assert_eq!(e.kind, ErrorKind::Invalid);
    assert!(e.to_string().contains("meshes[0].primitives[0]") && e.to_string().contains("POSITION[0]"), "{e}");
}

#[test]
fn accessor_past_its_buffer_view_is_refused() {
    let bytes = edited(&scenes::parallel_plates(), |d| d["accessors"][0]["count"] = json!(1000));
    let e = err(&bytes);
    assert!(e.to_string().contains("accessors[0]"), "{e}");
    let bytes = edited(&scenes::parallel_plates(), |d| d["bufferViews"][0]["byteLength"] = json!(1 << 20));
    let e = err(&bytes);
    assert!(e.to_string().contains("bufferViews[0]"), "{e}");
}

#[test]
fn huge_accessor_counts_are_refused_before_allocating() {
    let bytes = edited(&scenes::parallel_plates(), |d| {
        d["accessors"][1]["count"] = json!(3_000_000_000u64);
        d["bufferViews"][1]["byteLength"] = json!(12_000_000_000u64);
        d["buffers"][0]["byteLength"] = json!(12_000_000_000u64);
    });
    let e = err(&bytes);
    assert!(matches!(e.kind, ErrorKind::TooLarge | ErrorKind::Invalid | ErrorKind::Parse), "{e}");
}

#[test]
fn unsupported_required_extension_is_named() {
    let bytes = edited(&scenes::parallel_plates(), |d| d["extensionsRequired"] = json!(["KHR_draco_mesh_compression"]));
    let e = err(&bytes);
    assert_eq!(e.kind, ErrorKind::Unsupported);
    assert!(e.to_string().contains("KHR_draco_mesh_compression"), "{e}");
}

#[test]
fn negative_or_non_finite_material_factors_are_refused() {
    let bytes = edited(&scenes::parallel_plates(), |d| d["materials"][0]["pbrMetallicRoughness"]["baseColorFactor"] = json!([-0.5, 0.5, 0.5, 1.0]));
    let e = err(&bytes);
    assert!(e.to_string().contains("materials[0]") && e.to_string().contains("baseColorFactor"), "{e}");
    let bytes = edited(&scenes::parallel_plates(), |d| d["materials"][0]["extensions"]["KHR_materials_emissive_strength"] = json!({"emissiveStrength": -3.0}));
    assert!(err(&bytes).to_string().contains("emissiveStrength"));
}

#[test]
fn energy_creating_reflectance_is_clamped_with_a_warning() {
    let mut b = GltfBuilder::new();
    let m = b.material(MaterialDef::diffuse("hot", [1.5, 0.5, 0.5]));
    b.quads("q", &[[[0.0; 3], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]]], Some(m));
    let scene = load_slice(&glb(&b), "hot.glb", None).unwrap();
    assert_eq!(scene.materials[0].base_color, glam::Vec3::new(1.0, 0.5, 0.5));
    assert!(scene.warnings.iter().any(|w| w.contains("hot") && w.contains("clamped")), "{:?}", scene.warnings);
}

#[test]
fn what_is_ignored_is_said() {
    // No material, no emitter, a degenerate triangle, an orthographic camera.
    let mut b = GltfBuilder::new();
    b.mesh("q", vec![[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [2.0, 0.0, 0.0]], vec![0, 1, 2, 0, 1, 3], None);
    let bytes = edited(&b, |d| {
        d["cameras"] = json!([{"type": "orthographic", "orthographic": {"xmag": 1.0, "ymag": 1.0, "znear": 0.1, "zfar": 10.0}}]);
        d["nodes"].as_array_mut().unwrap().push(json!({"camera": 0}));
        d["scenes"][0]["nodes"] = json!([0, 1]);
    });
    let scene = load_slice(&bytes, "odd.glb", None).unwrap();
    let all = scene.warnings.join("\n");
    for needle in ["no material", "degenerate", "orthographic", "no emitter"] {
        assert!(all.contains(needle), "missing '{needle}' in:\n{all}");
    }
    assert_eq!(scene.triangles.len(), 1);
    assert_eq!(scene.materials[0].base_color, glam::Vec3::splat(0.8));
    assert!(scene.cameras.is_empty());
}

#[test]
fn node_transforms_apply_down_the_tree_and_mirroring_keeps_fronts() {
    let b = scenes::parallel_plates();
    let bytes = edited(&b, |d| {
        // Put the receiver under a parent that mirrors x and lifts by 2.
        d["nodes"].as_array_mut().unwrap().push(json!({"name": "parent", "children": [0], "matrix": [-1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 2.0, 0.0, 1.0]}));
        let n = d["nodes"].as_array().unwrap().len() - 1;
        d["scenes"][0]["nodes"] = json!([n, 1, 2]);
    });
    let scene = load_slice(&bytes, "t.glb", None).unwrap();
    let receiver: Vec<_> = scene.triangles.iter().filter(|t| scene.surfaces[t.surface as usize].name == "receiver").collect();
    for t in receiver {
        assert!(t.positions.iter().all(|p| (p.y - 2.0).abs() < 1e-6 && p.x <= 0.0));
        assert!(t.cross().y > 0.0, "a mirroring transform must keep the front face up");
    }
}

/// Regression (tests/fuzz_loader.rs): an out-of-range POSITION accessor index made gltf-json's
/// validation panic instead of reporting an error.
#[test]
fn regression_position_accessor_out_of_range_panicked_in_gltf_json() {
    let bytes = edited(&scenes::parallel_plates(), |d| d["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = json!(4_294_967_295u64));
    let e = err(&bytes);
    assert!(e.to_string().contains("meshes[0].primitives[0].attributes.POSITION"), "{e}");
    // The same with invalid UTF-8 in a string gltf-json ignores (fuzz/ crash-3c33aaec).
    let (mut doc, bin) = scenes::parallel_plates().to_json_and_bin();
    doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = json!(99);
    doc["asset"]["copyright"] = json!("XX");
    let mut text = serde_json::to_vec(&doc).unwrap();
    let at = text.windows(4).position(|w| w == b"\"XX\"").unwrap();
    text[at + 1] = 0x9d;
    let bytes = radray_scenegen::glb_from_json_bytes(&text, &bin);
    let e = err(&bytes);
    assert!(e.to_string().contains("attributes.POSITION"), "{e}");
}


/// Regression (fuzz/, crash-9f9896ca): a GLB header declaring a total length below 12 overflowed
/// a subtraction in the gltf crate's GLB parser.
#[test]
fn regression_glb_header_length_below_twelve_overflowed_in_gltf() {
    let mut bytes = glb(&scenes::parallel_plates());
    bytes[8..12].copy_from_slice(&0u32.to_le_bytes());
    let e = err(&bytes);
    assert_eq!(e.kind, ErrorKind::Parse);
    assert!(e.to_string().contains("GLB container"), "{e}");
    // And a chunk length running past the end.
    let mut bytes = glb(&scenes::parallel_plates());
    bytes[12..16].copy_from_slice(&u32::MAX.to_le_bytes());
    assert!(err(&bytes).to_string().contains("past the end"));
}

/// Regression (fuzz/): an index accessor of floats reached an `unreachable!` in the gltf crate's
/// index reader.
#[test]
fn regression_float_index_accessor_reached_unreachable_in_gltf() {
    let bytes = edited(&scenes::parallel_plates(), |d| d["accessors"][1]["componentType"] = json!(5126));
    let e = err(&bytes);
    assert!(e.to_string().contains("meshes[0].primitives[0].indices"), "{e}");
    let bytes = edited(&scenes::parallel_plates(), |d| d["accessors"][0]["type"] = json!("VEC2"));
    assert!(err(&bytes).to_string().contains("POSITION"));
}

/// Regression (fuzz/): an accessor of count 0 underflowed `count - 1` in the gltf crate's reader.
#[test]
fn regression_zero_count_accessor_underflowed_in_gltf() {
    let bytes = edited(&scenes::parallel_plates(), |d| d["accessors"][1]["count"] = json!(0));
    let e = err(&bytes);
    assert!(e.to_string().contains("accessors[1]") && e.to_string().contains("count is 0"), "{e}");
    let bytes = edited(&scenes::parallel_plates(), |d| d["bufferViews"][0]["byteStride"] = json!(4));
    assert!(err(&bytes).to_string().contains("byteStride"));
}

/// The Cornell box with its floor's POSITION replaced by a sparse accessor that lifts the floor
/// by 5 cm: `dense` keeps the original positions as the base, else the base is zeros (no
/// bufferView) and the sparse values give every vertex. Sparse accessors are core glTF 2.0.
fn sparse_floor(dense: bool, values_view_length: Option<usize>) -> Vec<u8> {
    let (mut doc, mut bin) = scenes::cornell().to_json_and_bin();
    let mesh = doc["meshes"].as_array().unwrap().iter().position(|m| m["name"] == "floor").unwrap();
    let accessor = doc["meshes"][mesh]["primitives"][0]["attributes"]["POSITION"].as_u64().unwrap() as usize;
    let view = doc["accessors"][accessor]["bufferView"].as_u64().unwrap() as usize;
    let offset = doc["bufferViews"][view]["byteOffset"].as_u64().unwrap_or(0) as usize;
    let count = doc["accessors"][accessor]["count"].as_u64().unwrap() as usize;
    let positions: Vec<[f32; 3]> = (0..count).map(|i| std::array::from_fn(|c| f32::from_le_bytes(bin[offset + 12 * i + 4 * c..][..4].try_into().unwrap()))).collect();
    let indices_at = bin.len();
    for i in 0..count as u32 {
        bin.extend_from_slice(&i.to_le_bytes());
    }
    let values_at = bin.len();
    for p in &positions {
        for (c, v) in p.iter().enumerate() {
            bin.extend_from_slice(&(if c == 1 { v + 0.05 } else { *v }).to_le_bytes());
        }
    }
    let views = doc["bufferViews"].as_array_mut().unwrap();
    views.push(json!({"buffer": 0, "byteOffset": indices_at, "byteLength": 4 * count}));
    views.push(json!({"buffer": 0, "byteOffset": values_at, "byteLength": values_view_length.unwrap_or(12 * count)}));
    let n = views.len();
    let acc = &mut doc["accessors"][accessor];
    acc["sparse"] = json!({"count": count, "indices": {"bufferView": n - 2, "componentType": 5125}, "values": {"bufferView": n - 1}});
    if !dense {
        acc.as_object_mut().unwrap().remove("bufferView");
    }
    doc["buffers"][0]["byteLength"] = json!(bin.len());
    glb_from_parts(&doc, &bin)
}

#[test]
fn sparse_accessors_are_read() {
    for dense in [true, false] {
        let scene = load_slice(&sparse_floor(dense, None), "sparse.glb", None).unwrap_or_else(|e| panic!("dense base {dense}: {e}"));
        let floor = scene.surfaces.iter().position(|s| s.name == "floor").unwrap() as u32;
        let tris: Vec<_> = scene.triangles.iter().filter(|t| t.surface == floor).collect();
        assert!(!tris.is_empty());
        assert!(tris.iter().all(|t| t.positions.iter().all(|p| (p.y - 0.05).abs() < 1e-6)), "dense base {dense}: the floor is lifted by its sparse values: {:?}", tris[0].positions);
    }
    // Sparse values past their view: a located error, not a panic.
    let e = err(&sparse_floor(true, Some(20)));
    assert_eq!(e.kind, ErrorKind::Invalid, "{e}");
    assert!(e.to_string().contains(".sparse.values") && e.to_string().contains("past the end of bufferViews"), "{e}");
}

/// Material inputs radray does not use are named in a warning, never dropped silently: normal,
/// occlusion and metallic-roughness textures; and an unlit material's emissive inputs, which its
/// base colour replaces. Inputs it does use (emissive textures, alpha modes, unlit, texture
/// transforms, COLOR_0) are not called ignored.
#[test]
fn unused_material_inputs_are_named() {
    let mut b = GltfBuilder::new();
    let tex = radray_scenegen::TextureDef { width: 2, height: 2, rgb: vec![200; 12] };
    let m = b.material(MaterialDef { texture: Some(tex), ..MaterialDef::emitter("panel", [0.5; 3], [1.0; 3]) });
    b.mesh_with_uvs("panel", vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0]], vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]], vec![0, 1, 2], Some(m));
    let bytes = edited(&b, |doc| {
        let mat = &mut doc["materials"][0];
        mat["emissiveTexture"] = json!({"index": 0});
        mat["normalTexture"] = json!({"index": 0});
        mat["occlusionTexture"] = json!({"index": 0});
        mat["pbrMetallicRoughness"]["metallicRoughnessTexture"] = json!({"index": 0});
        mat["alphaMode"] = json!("MASK");
        mat["extensions"]["KHR_materials_unlit"] = json!({});
        mat["pbrMetallicRoughness"]["baseColorTexture"]["extensions"] = json!({"KHR_texture_transform": {"scale": [2.0, 2.0]}});
        doc["extensionsUsed"] = json!(["KHR_materials_unlit", "KHR_texture_transform"]);
        let position = doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"].clone();
        doc["meshes"][0]["primitives"][0]["attributes"]["COLOR_0"] = position;
    });
    let scene = load_slice(&bytes, "inputs.glb", None).unwrap();
    let all = scene.warnings.join("\n");
    for named in ["normalTexture", "occlusionTexture", "metallicRoughnessTexture", "emissiveFactor and emissiveTexture are ignored"] {
        assert!(all.contains(named), "{named} not named in: {all}");
    }
    for used in ["alphaMode", "KHR_texture_transform", "COLOR_0"] {
        assert!(!all.contains(used), "{used} is used, yet named in: {all}");
    }
    assert!(all.contains("'panel'"), "the material is named: {all}");
    // A plain scene gets none of these.
    let plain = load_slice(&glb(&scenes::cornell()), "cornell.glb", None).unwrap();
    assert!(!plain.warnings.iter().any(|w| w.contains("ignored: ")), "{:?}", plain.warnings);
}

/// Found by tests/fuzz_loader.rs on the Blender room: an image with neither a uri nor a
/// bufferView (or a bufferView without its mimeType) reached an unwrap in the gltf crate.
#[test]
fn regression_image_without_its_data_panicked_in_gltf() {
    let mut b = GltfBuilder::new();
    let tex = radray_scenegen::TextureDef { width: 2, height: 2, rgb: vec![200; 12] };
    let m = b.material(MaterialDef { texture: Some(tex), ..MaterialDef::emitter("panel", [0.5; 3], [1.0; 3]) });
    b.mesh_with_uvs("panel", vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0]], vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]], vec![0, 1, 2], Some(m));
    for (field, needle) in [("bufferView", "neither a uri nor a bufferView"), ("mimeType", "no mimeType")] {
        let bytes = edited(&b, |doc| {
            doc["images"][0].as_object_mut().unwrap().remove(field);
        });
        let e = err(&bytes);
        assert!(e.to_string().contains("images[0]") && e.to_string().contains(needle), "{e}");
    }
}

/// Found by tests/fuzz_loader.rs: a sparse accessor with no bufferView and a count of 4e9 was
/// allocated at that count (32 GB) before anything refused it.
#[test]
fn regression_huge_sparse_accessor_without_a_view_was_allocated() {
    let bytes = sparse_floor(false, None);
    let (mut doc, bin) = {
        let json_len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
        let doc: serde_json::Value = serde_json::from_slice(&bytes[20..20 + json_len]).unwrap();
        (doc, bytes[20 + json_len + 8..].to_vec())
    };
    let sparse = doc["accessors"].as_array().unwrap().iter().position(|a| a.get("sparse").is_some()).unwrap();
    doc["accessors"][sparse]["count"] = json!(4_000_000_000u64);
    let e = err(&glb_from_parts(&doc, &bin));
    assert_eq!(e.kind, ErrorKind::TooLarge, "{e}");
    assert!(e.to_string().contains(&format!("accessors[{sparse}]")), "{e}");
}
