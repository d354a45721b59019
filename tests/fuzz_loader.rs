//! A deterministic, stable-Rust fuzz of the scene loader that runs in CI: thousands of seeded
//! mutations of every scene in scenes/ (byte flips, truncations, spliced garbage, and
//! structure-aware edits of the glTF JSON: huge, negative, fractional and NaN-like numbers,
//! indices out of range, wrong types). Every mutant must load or fail with an error; none may
//! panic, and every one that loads must solve to finite radiosity. The coverage-guided fuzzer
//! for deeper runs is in fuzz/ (see fuzz/README.md).

mod common;

use radray_scenegen::glb_from_parts;
use serde_json::Value;

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// The committed scenes small enough to load and solve a thousand times each (the offices,
/// tens of thousands of triangles, are left out: every mutant is solved).
fn scene_files() -> Vec<(String, Vec<u8>)> {
    let dir = common::repo_path("scenes");
    let mut out: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir).unwrap().filter_map(|e| e.ok()).filter(|e| e.path().extension().is_some_and(|x| x == "glb")).map(|e| (e.file_name().to_string_lossy().into_owned(), std::fs::read(e.path()).unwrap())).filter(|(_, bytes)| bytes.len() < 200_000).collect();
    out.sort();
    out.push(("generated inputs seed".into(), inputs_seed()));
    out
}

/// A seed no committed scene holds: the glTF inputs radray decodes itself, in one small file. A
/// lamp over a floor whose material has an RGBA base-colour texture with an alpha mask, an
/// emissive texture through KHR_texture_transform on TEXCOORD_1, COLOR_0 as normalized bytes,
/// POSITION as KHR_mesh_quantization's normalized shorts under a node scale, and TEXCOORD_0 as
/// a sparse accessor over a zero base.
fn inputs_seed() -> Vec<u8> {
    use radray_scenegen::{GltfBuilder, MaterialDef, TextureDef};
    use serde_json::json;
    let mut b = GltfBuilder::new();
    let rgba: Vec<u8> = (0..16).flat_map(|i| [200, 120, 60, if i % 3 == 0 { 0 } else { 255 }]).collect();
    let floor = b.material(MaterialDef { texture: Some(TextureDef { width: 4, height: 4, rgb: rgba }), ..MaterialDef::emitter("leafy", [0.8; 3], [0.5; 3]) });
    let lamp = b.material(MaterialDef::emitter("lamp", [0.0; 3], [4.0; 3]));
    b.mesh_with_uvs("floor", vec![[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [1.0, 0.0, 0.0]], vec![[0.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, 0.0]], vec![0, 1, 2, 0, 2, 3], Some(floor));
    b.quads("lamp", &[[[0.3, 1.0, 0.3], [0.7, 1.0, 0.3], [0.7, 1.0, 0.7], [0.3, 1.0, 0.7]]], Some(lamp));
    let (mut doc, mut bin) = b.to_json_and_bin();
    let mut push = |doc: &mut Value, bytes: &[u8], accessor: Value| -> usize {
        while bin.len() % 4 != 0 {
            bin.push(0);
        }
        let at = bin.len();
        bin.extend_from_slice(bytes);
        let views = doc["bufferViews"].as_array_mut().unwrap();
        views.push(json!({"buffer": 0, "byteOffset": at, "byteLength": bytes.len()}));
        let mut accessor = accessor;
        accessor["bufferView"] = json!(views.len() - 1);
        let accessors = doc["accessors"].as_array_mut().unwrap();
        accessors.push(accessor);
        accessors.len() - 1
    };
    let corners = [[0i16, 0, 0], [0, 0, 32767], [32767, 0, 32767], [32767, 0, 0]];
    let pos: Vec<u8> = corners.iter().flat_map(|c| c.iter().flat_map(|v| v.to_le_bytes()).chain([0u8, 0])).collect();
    let p = push(&mut doc, &pos, json!({"componentType": 5122, "normalized": true, "count": 4, "type": "VEC3", "min": [0, 0, 0], "max": [1, 0, 1]}));
    let views = doc["bufferViews"].as_array().unwrap().len();
    doc["bufferViews"][views - 1]["byteStride"] = json!(8);
    let colours: Vec<u8> = (0..4).flat_map(|i| [255, 128 + 32 * i as u8, 64, 255]).collect();
    let c = push(&mut doc, &colours, json!({"componentType": 5121, "normalized": true, "count": 4, "type": "VEC4"}));
    let uv1: Vec<u8> = [[0.0f32, 0.0], [0.0, 2.0], [2.0, 2.0], [2.0, 0.0]].iter().flatten().flat_map(|v| v.to_le_bytes()).collect();
    let t1 = push(&mut doc, &uv1, json!({"componentType": 5126, "count": 4, "type": "VEC2"}));
    let indices: Vec<u8> = (0u16..4).flat_map(|i| i.to_le_bytes()).collect();
    let iv = push(&mut doc, &indices, json!({"componentType": 5126, "count": 1, "type": "SCALAR"}));
    let values: Vec<u8> = [[0.0f32, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, 0.0]].iter().flatten().flat_map(|v| v.to_le_bytes()).collect();
    let vv = push(&mut doc, &values, json!({"componentType": 5126, "count": 1, "type": "SCALAR"}));
    // The two placeholder accessors only reserved views; the sparse one points at them.
    let (index_view, value_view) = (doc["accessors"][iv]["bufferView"].clone(), doc["accessors"][vv]["bufferView"].clone());
    let accessors = doc["accessors"].as_array_mut().unwrap();
    accessors.push(json!({"componentType": 5126, "count": 4, "type": "VEC2", "sparse": {"count": 4, "indices": {"bufferView": index_view, "componentType": 5123}, "values": {"bufferView": value_view}}}));
    let t0 = accessors.len() - 1;
    let floor_mesh = doc["meshes"].as_array().unwrap().iter().position(|m| m["name"] == "floor").unwrap();
    let attributes = &mut doc["meshes"][floor_mesh]["primitives"][0]["attributes"];
    attributes["POSITION"] = json!(p);
    attributes["COLOR_0"] = json!(c);
    attributes["TEXCOORD_0"] = json!(t0);
    attributes["TEXCOORD_1"] = json!(t1);
    let m = &mut doc["materials"][floor];
    m["alphaMode"] = json!("MASK");
    m["emissiveTexture"] = json!({"index": 0, "texCoord": 1, "extensions": {"KHR_texture_transform": {"offset": [0.1, 0.2], "rotation": 0.5, "scale": [0.5, 0.5]}}});
    doc["extensionsUsed"] = json!(["KHR_mesh_quantization", "KHR_texture_transform", "KHR_materials_emissive_strength"]);
    doc["extensionsRequired"] = json!(["KHR_mesh_quantization"]);
    doc["buffers"][0]["byteLength"] = json!(bin.len());
    glb_from_parts(&doc, &bin)
}

/// Splits a GLB into its JSON and BIN chunks (the files in scenes/ are well-formed).
fn split_glb(bytes: &[u8]) -> (Value, Vec<u8>) {
    let json_len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    let json: Value = serde_json::from_slice(&bytes[20..20 + json_len]).unwrap();
    let bin_start = 20 + json_len + 8;
    (json, bytes[bin_start..].to_vec())
}

/// All paths to numbers (and some to other values) in the JSON, as pointer strings.
fn leaves(v: &Value, path: String, out: &mut Vec<String>) {
    match v {
        Value::Object(m) => m.iter().for_each(|(k, x)| leaves(x, format!("{path}/{k}"), out)),
        Value::Array(a) => a.iter().enumerate().for_each(|(i, x)| leaves(x, format!("{path}/{i}"), out)),
        _ => out.push(path),
    }
}

fn mutate_json(doc: &Value, rng: &mut Rng) -> Value {
    let mut doc = doc.clone();
    let mut paths = Vec::new();
    leaves(&doc, String::new(), &mut paths);
    for _ in 0..1 + rng.below(3) {
        let path = &paths[rng.below(paths.len())];
        let replacement = match rng.below(10) {
            0 => Value::from(u32::MAX),
            1 => Value::from(-1),
            2 => Value::from(1e30),
            3 => Value::from(0),
            4 => Value::from(4_000_000_000u64),
            5 => Value::from(0.5),
            6 => Value::from("x"),
            7 => Value::Null,
            8 => Value::from(vec![1, 2]),
            _ => Value::from(-1e-30),
        };
        if let Some(slot) = doc.pointer_mut(path) {
            *slot = replacement;
        }
    }
    doc
}

fn mutate_bytes(bytes: &[u8], rng: &mut Rng) -> Vec<u8> {
    let mut b = bytes.to_vec();
    match rng.below(4) {
        0 => b.truncate(rng.below(b.len())),
        1 => {
            for _ in 0..1 + rng.below(8) {
                let i = rng.below(b.len());
                b[i] ^= 1 << rng.below(8);
            }
        }
        2 => {
            let i = rng.below(b.len());
            let junk: Vec<u8> = (0..rng.below(64)).map(|_| rng.next() as u8).collect();
            b.splice(i..i, junk);
        }
        _ => {
            // Overwrite a 4-byte little-endian word (a length or a float) with a random one.
            let i = rng.below(b.len().saturating_sub(4));
            b[i..i + 4].copy_from_slice(&(rng.next() as u32).to_le_bytes());
        }
    }
    b
}

fn check(bytes: &[u8], what: &str) -> bool {
    let result = std::panic::catch_unwind(|| {
        let Ok(scene) = radray_scene::load_slice(bytes, "mutant.glb", None) else { return false };
        let mut s = radray_radiosity::Settings::default();
        s.sizes = radray_radiosity::mesh::MeshSizes { patch: 0.3, element: 0.15 };
        s.refine.threshold = 0.0;
        // Few caustic particles: what is tested is that every path through the code stays
        // finite, not the caustic's noise.
        s.extended.photons = 2_000;
        let accel = common::accel_for(&scene);
        match radray_radiosity::solve(&scene, &accel, &s, &radray_radiosity::NoProgress) {
            Ok(sol) => assert!(sol.radiosity().iter().all(|b| b.is_finite()), "non-finite radiosity"),
            Err(_) => {}
        }
        true
    });
    match result {
        Ok(loaded) => loaded,
        Err(_) => {
            let message = LAST_PANIC.lock().unwrap().clone();
            let dir = common::scratch("fuzz_loader_failure");
            std::fs::write(dir.join("mutant.glb"), bytes).unwrap();
            let _ = std::panic::take_hook();
            panic!("radray panicked on a mutant ({what}, saved in {}): {message}", dir.display())
        }
    }
}

static LAST_PANIC: std::sync::Mutex<String> = std::sync::Mutex::new(String::new());

#[test]
fn mutated_scenes_never_panic() {
    std::panic::set_hook(Box::new(|info| *LAST_PANIC.lock().unwrap() = info.to_string()));
    let mut rng = Rng(0x5EED);
    let (mut loaded, mut total) = (0, 0);
    for (name, bytes) in scene_files() {
        let (doc, bin) = split_glb(&bytes);
        // A thousand mutants of each small scene; fewer of the larger ones (the glass sphere's
        // box, the Blender room: 300), whose every mutant that loads takes a solve of its
        // thousand triangles.
        let mutants = (10_000_000 / bytes.len()).clamp(300, 1000);
        for i in 0..mutants {
            let mutant = mutate_bytes(&bytes, &mut rng);
            loaded += check(&mutant, &format!("{name} byte mutant {i}")) as usize;
            let mutant = glb_from_parts(&mutate_json(&doc, &mut rng), &bin);
            loaded += check(&mutant, &format!("{name} JSON mutant {i}")) as usize;
            total += 2;
        }
    }
    let _ = std::panic::take_hook();
    println!("{total} mutants: {loaded} loaded and solved, the rest refused with an error");
    assert!(loaded > 0 && loaded < total);
}

#[test]
fn mutated_solution_files_never_panic() {
    let scene = radray_scene::load_slice(&std::fs::read(common::repo_path("scenes/cornell.glb")).unwrap(), "cornell.glb", None).unwrap();
    let mut s = radray_radiosity::Settings::default();
    s.refine.max_rounds = 1;
    let (solution, _) = common::solve(&scene, &s);
    let bytes = solution.to_bytes(&scene);
    assert!(radray_radiosity::RadiositySolution::from_bytes(&scene, &bytes).is_ok());
    let mut rng = Rng(0xF11E);
    let (mut refused, mut unchanged) = (0, 0);
    for i in 0..2000 {
        let mutant = mutate_bytes(&bytes, &mut rng);
        let result = std::panic::catch_unwind(|| radray_radiosity::RadiositySolution::from_bytes(&scene, &mutant).map(|s| s.radiosity().iter().all(|b| b.is_finite())));
        match result {
            Ok(Ok(finite)) => {
                assert!(finite, "mutant {i} loaded non-finite values");
                assert!(mutant == bytes, "mutant {i} differs from the file but was accepted");
                unchanged += 1;
            }
            Ok(Err(_)) => refused += 1,
            Err(_) => panic!("mutant {i} of a solution file panicked the reader"),
        }
    }
    println!("2000 solution mutants: {refused} refused with an error, {unchanged} equal to the file (accepted)");
    assert!(refused > 1900);
}

/// The parser behind the checksum, fed damaged contents that carry a valid checksum (as a fuzzer
/// does through `persist::seal`): errors, never a panic or a non-finite value.
#[test]
fn resealed_mutants_of_solutions_and_caches_never_panic() {
    use radray_radiosity::persist::{seal, FormFactorCache};
    let scene = radray_scene::load_slice(&std::fs::read(common::repo_path("scenes/cornell.glb")).unwrap(), "cornell.glb", None).unwrap();
    let mut s = radray_radiosity::Settings::default();
    s.refine.max_rounds = 1;
    let (solution, _) = common::solve(&scene, &s);
    let bytes = solution.to_bytes(&scene);
    let body = &bytes[..bytes.len() - 4];
    let mut cache = FormFactorCache::default();
    let accel = common::accel_for(&scene);
    radray_radiosity::solve_with(&scene, &accel, &s, &radray_radiosity::NoProgress, &radray_radiosity::NoControl, None, Some(&mut cache)).unwrap();
    let cache_bytes = cache.encode();
    let cache_body = &cache_bytes[..cache_bytes.len() - 4];
    let mut rng = Rng(0x5EA1);
    let mut refused = 0;
    for i in 0..1000 {
        let mutant = seal(mutate_bytes(body, &mut rng));
        let result = std::panic::catch_unwind(|| radray_radiosity::RadiositySolution::from_bytes(&scene, &mutant).map(|s| s.radiosity().iter().all(|b| b.is_finite())));
        match result {
            Ok(Ok(finite)) => assert!(finite, "resealed mutant {i} loaded non-finite values"),
            Ok(Err(_)) => refused += 1,
            Err(_) => panic!("resealed mutant {i} of a solution file panicked the reader"),
        }
        let mutant = seal(mutate_bytes(cache_body, &mut rng));
        let result = std::panic::catch_unwind(|| FormFactorCache::decode(&mutant).map(|c| c.rows.values().flatten().all(|(_, f)| f.is_finite())));
        match result {
            Ok(Ok(finite)) => assert!(finite, "resealed cache mutant {i} loaded a non-finite factor"),
            Ok(Err(_)) => refused += 1,
            Err(_) => panic!("resealed mutant {i} of a form-factor cache panicked the reader"),
        }
    }
    println!("2000 resealed mutants: {refused} refused with an error");
    assert!(refused > 500);
}
