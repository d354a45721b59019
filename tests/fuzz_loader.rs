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
    out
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
