//! Saved solutions and checkpoints: a new view of a solved scene without solving again, resuming
//! an interrupted solve with the same final result, and clear errors for bad files.

mod common;

use std::path::Path;
use std::process::Command;

fn radray() -> Command {
    Command::new(env!("CARGO_BIN_EXE_radray"))
}

fn run(cmd: &mut Command) -> (i32, String) {
    let out = cmd.output().expect("radray runs");
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stderr).into_owned())
}

fn layer(path: &Path) -> Vec<u32> {
    radray_image::exr_io::read_layer(path, "combined").unwrap().pixels.iter().flat_map(|p| p.to_array().map(f32::to_bits)).collect()
}

#[test]
fn rendering_a_saved_solution_gives_the_same_image() {
    let dir = common::scratch("persist_render");
    let sol = dir.join("cornell.rrs");
    // The default scene: mirror images, ray-cast extended form factors and pass two all take part.
    let (code, err) = run(radray().args(["solve", "--quality", "draft", "-o"]).arg(&sol));
    assert_eq!(code, 0, "{err}");
    let (code, err) = run(radray().args(["render", "--quality", "draft", "--width", "48", "-o"]).arg(dir.join("direct.exr")));
    assert_eq!(code, 0, "{err}");
    let (code, err) = run(radray().args(["render", "--quality", "draft", "--width", "48", "--solution"]).arg(&sol).arg("-o").arg(dir.join("saved.exr")));
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("without solving"), "{err}");
    assert!(layer(&dir.join("direct.exr")) == layer(&dir.join("saved.exr")), "a saved solution renders bit-identically");
}

fn report_values(path: &Path) -> Vec<u64> {
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    v["surfaces"].as_array().unwrap().iter().flat_map(|s| s["radiosity"].as_array().unwrap().iter().chain(s["irradiance"].as_array().unwrap()).map(|x| x.as_f64().unwrap().to_bits()).collect::<Vec<_>>()).collect()
}

#[test]
fn an_interrupted_solve_resumes_to_the_same_result() {
    let dir = common::scratch("persist_resume");
    // A coarser mesh than the default keeps this quick; it still refines for three rounds.
    // The classical Cornell box: its progressive solve takes enough shots to stop twice.
    let scene = common::repo_path("scenes/cornell.glb");
    let coarse = ["--element-size", "0.05", "--patch-size", "0.15"];
    for (solver, stops) in [("gauss-seidel", ["3", "8"]), ("progressive", ["40", "200"])] {
        let whole = dir.join(format!("whole-{solver}.json"));
        let (code, err) = run(radray().arg("solve").arg(&scene).args(["--solver", solver]).args(coarse).arg("--report").arg(&whole));
        assert_eq!(code, 0, "{err}");
        for stop_after in stops {
            let cp = dir.join(format!("{solver}-{stop_after}.ckpt"));
            let resumed = dir.join(format!("resumed-{solver}-{stop_after}.json"));
            let (code, err) = run(radray().arg("solve").arg(&scene).args(["--solver", solver]).args(coarse).arg("--checkpoint").arg(&cp).arg("--report").arg(&resumed).env("RADRAY_TEST_STOP_AFTER", stop_after));
            assert_eq!(code, 130, "an interruption exits 130: {err}");
            assert!(err.contains("run the same command to resume"), "{err}");
            assert!(cp.exists() && !resumed.exists());
            let (code, err) = run(radray().arg("solve").arg(&scene).args(["--solver", solver]).args(coarse).arg("--checkpoint").arg(&cp).arg("--report").arg(&resumed));
            assert_eq!(code, 0, "{err}");
            assert!(err.contains("resuming from the checkpoint"), "{err}");
            assert!(!cp.exists(), "a completed solve removes its checkpoint");
            assert_eq!(report_values(&whole), report_values(&resumed), "{solver} stopped after {stop_after} steps and resumed differs from an uninterrupted run");
        }
        // Resuming with other options is refused, not silently mixed.
        let cp = dir.join(format!("{solver}-mismatch.ckpt"));
        let (code, _) = run(radray().arg("solve").arg(&scene).args(["--solver", solver]).args(coarse).arg("--checkpoint").arg(&cp).env("RADRAY_TEST_STOP_AFTER", "2"));
        assert_eq!(code, 130);
        let (code, err) = run(radray().arg("solve").arg(&scene).args(["--solver", solver, "--tolerance", "0.01"]).args(coarse).arg("--checkpoint").arg(&cp));
        assert_eq!(code, 1);
        assert!(err.contains("different settings"), "{err}");
    }
    // The hierarchy: stopped in its first solve and in a later round (after links were
    // refined), resumed from the saved splits and links, bit-identical to an uninterrupted run;
    // also with a translucent screen (whose faces' matching splits are saved with the rest) and
    // light through a pane (issue 13).
    let hierarchy = ["--hierarchy", "on"];
    for (name, stops) in [("cornell", ["3", "11"]), ("translucent-screen", ["5", "14"]), ("window-room", ["5", "12"])] {
        let scene = common::repo_path(&format!("scenes/{name}.glb"));
        let whole = dir.join(format!("whole-hierarchy-{name}.json"));
        let (code, err) = run(radray().arg("solve").arg(&scene).args(hierarchy).arg("--report").arg(&whole));
        assert_eq!(code, 0, "{err}");
        for stop_after in stops {
            let cp = dir.join(format!("hierarchy-{name}-{stop_after}.ckpt"));
            let resumed = dir.join(format!("resumed-hierarchy-{name}-{stop_after}.json"));
            let (code, err) = run(radray().arg("solve").arg(&scene).args(hierarchy).arg("--checkpoint").arg(&cp).arg("--report").arg(&resumed).env("RADRAY_TEST_STOP_AFTER", stop_after));
            assert_eq!(code, 130, "an interruption exits 130: {err}");
            let (code, err) = run(radray().arg("solve").arg(&scene).args(hierarchy).arg("--checkpoint").arg(&cp).arg("--report").arg(&resumed));
            assert_eq!(code, 0, "{err}");
            assert!(err.contains("resuming from the checkpoint"), "{err}");
            assert_eq!(report_values(&whole), report_values(&resumed), "{name}: the hierarchy stopped after {stop_after} sweeps and resumed differs from an uninterrupted run");
        }
    }
    // A checkpoint of one strategy is not resumed by the other.
    let cp = dir.join("hierarchy-mismatch.ckpt");
    let (code, _) = run(radray().arg("solve").arg(&scene).args(hierarchy).arg("--checkpoint").arg(&cp).env("RADRAY_TEST_STOP_AFTER", "2"));
    assert_eq!(code, 130);
    let (code, err) = run(radray().arg("solve").arg(&scene).args(["--hierarchy", "off"]).arg("--checkpoint").arg(&cp));
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("the checkpoint was made by the hierarchy (--hierarchy on), and this run solves by patch and element"), "{err}");
}

#[test]
fn bad_solution_files_are_clear_errors() {
    let dir = common::scratch("persist_bad");
    let sol = dir.join("cornell.rrs");
    let (code, err) = run(radray().arg("solve").arg("-o").arg(&sol));
    assert_eq!(code, 0, "{err}");
    let bytes = std::fs::read(&sol).unwrap();
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("truncated.rrs", bytes[..bytes.len() / 2].to_vec(), "truncated"),
        ("garbage.rrs", b"hello, world".to_vec(), "not a radray solution file"),
        ("stale.rrs", { let mut b = bytes.clone(); b[8] = 99; b }, "format version"),
    ];
    for (name, content, needle) in cases {
        let path = dir.join(name);
        std::fs::write(&path, content).unwrap();
        let (code, err) = run(radray().args(["render", "--width", "8", "--solution"]).arg(&path).arg("-o").arg(dir.join("x.exr")));
        assert_eq!(code, 1, "{err}");
        assert!(err.contains(name) && err.contains(needle), "{name}: {err}");
    }
    // A solution of another scene.
    let (code, err) = run(radray().arg("render").arg(common::repo_path("scenes/furnace.glb")).args(["--width", "8", "--solution"]).arg(&sol).arg("-o").arg(dir.join("x.exr")));
    assert_eq!(code, 1);
    assert!(err.contains("different scene"), "{err}");
    // A finished solution is not a checkpoint.
    let (code, err) = run(radray().arg("solve").arg("--checkpoint").arg(&sol));
    assert_eq!(code, 1);
    assert!(err.contains("not a checkpoint"), "{err}");
}

/// Every single-bit flip of a saved solution, a checkpoint or a form-factor cache, and a
/// plausible edit (one element's radiosity halved), is refused as damaged: each file carries a
/// CRC-32C of its contents. (Before the checksum, 29 of 30 bit flips were accepted.)
#[test]
fn damaged_files_are_refused() {
    use radray_radiosity::persist::{decode, FormFactorCache};
    use radray_radiosity::{solve_with, NoControl, NoProgress, Settings};
    let scene = common::scene_from(&radray_scenegen::scenes::cornell(), "cornell.glb");
    let accel = common::accel_for(&scene);
    let mut s = Settings::default();
    s.refine.max_rounds = 1;
    let mut cache = FormFactorCache::default();
    let solution = solve_with(&scene, &accel, &s, &NoProgress, &NoControl, None, Some(&mut cache)).unwrap();
    let saved = solution.to_bytes(&scene);
    let mut checkpoint = decode(&saved).unwrap();
    checkpoint.checkpoint = Some(radray_radiosity::persist::SolverState { round: 0, iterations: 3, convergence: [-1.0; 3], unshot: None, links: Vec::new(), threshold_scale: 1.0 });
    let files: [(&str, Vec<u8>); 3] = [("solution", saved.clone()), ("checkpoint", radray_radiosity::persist::encode(&checkpoint)), ("cache", cache.encode())];
    let read = |kind: &str, b: &[u8]| -> Result<(), String> {
        match kind {
            "solution" => radray_radiosity::RadiositySolution::from_bytes(&scene, b).map(|_| ()).map_err(|e| e.to_string()),
            "checkpoint" => decode(b).map(|_| ()).map_err(|e| e.to_string()),
            _ => FormFactorCache::decode(b).map(|_| ()).map_err(|e| e.to_string()),
        }
    };
    for (kind, bytes) in &files {
        read(kind, bytes).unwrap_or_else(|e| panic!("the intact {kind} is refused: {e}"));
        // A flip in each of the first 256 bytes (the header and the counts), the last 8 (the
        // checksum), and 2000 spread over the rest, of a bit that varies with the byte.
        let n = bytes.len();
        let spread = (256..n).step_by(((n - 256) / 2000).max(1));
        let positions: Vec<usize> = (0..256.min(n)).chain(spread).chain(n.saturating_sub(8)..n).collect();
        for (i, bit) in positions.iter().map(|&i| (i, i % 8)) {
            let mut b = bytes.clone();
            b[i] ^= 1 << bit;
            let err = read(kind, &b).expect_err(&format!("{kind}: a flip of bit {bit} of byte {i} of {} was accepted", bytes.len()));
            assert!(!err.is_empty());
        }
        println!("{kind}: all {} single-bit flips refused ({n} bytes)", positions.len());
    }
    // The first lit leaf's radiosity halved, in place (the leaves follow the header and the
    // splits; the floor's pieces under the blocks are black).
    let mut edited = decode(&saved).unwrap();
    let lit = edited.radiosity.iter().position(|b| b.max_element() > 0.0).expect("a lit leaf");
    edited.radiosity[lit] *= 0.5;
    let mut bytes = radray_radiosity::persist::encode(&edited);
    let n = saved.len();
    bytes[n - 4..].copy_from_slice(&saved[n - 4..]);
    let err = read("solution", &bytes).unwrap_err();
    assert!(err.contains("damaged"), "{err}");
}

/// The Cornell box with another light and another red wall: the same geometry.
fn recoloured_cornell() -> radray_scene::Scene {
    edited_cornell(true)
}

/// The Cornell box with a stronger, bluer light, and with another red wall if `recolour`.
fn edited_cornell(recolour: bool) -> radray_scene::Scene {
    let (mut doc, bin) = radray_scenegen::scenes::cornell().to_json_and_bin();
    for m in doc["materials"].as_array_mut().unwrap() {
        match m["name"].as_str().unwrap() {
            "light" => {
                m["extensions"]["KHR_materials_emissive_strength"]["emissiveStrength"] = serde_json::json!(30.0);
                m["emissiveFactor"] = serde_json::json!([0.5, 0.7, 1.0]);
            }
            "red" if recolour => m["pbrMetallicRoughness"]["baseColorFactor"] = serde_json::json!([0.2, 0.3, 0.8, 1.0]),
            _ => {}
        }
    }
    radray_scene::load_slice(&radray_scenegen::glb_from_parts(&doc, &bin), "recoloured.glb", None).unwrap()
}

#[test]
fn form_factor_cache_serves_a_recoloured_scene_exactly() {
    use radray_radiosity::persist::FormFactorCache;
    use radray_radiosity::{solve_with, NoControl, NoProgress, Settings};
    let s = Settings::default();
    let original = common::scene_from(&radray_scenegen::scenes::cornell(), "cornell.glb");
    let mut cache = FormFactorCache::default();
    let first = solve_with(&original, &common::accel_for(&original), &s, &NoProgress, &NoControl, None, Some(&mut cache)).unwrap();
    assert_eq!(first.stats.cached_rows, 0);
    // Through the file format, as `--form-factor-cache` stores it.
    let mut cache = FormFactorCache::decode(&cache.encode()).unwrap();
    let scene = recoloured_cornell();
    let accel = common::accel_for(&scene);
    let cached = solve_with(&scene, &accel, &s, &NoProgress, &NoControl, None, Some(&mut cache)).unwrap();
    let fresh = solve_with(&scene, &accel, &s, &NoProgress, &NoControl, None, None).unwrap();
    println!("recoloured Cornell: {} rows from the cache, {} computed", cache.hits, cache.misses);
    assert!(cache.hits > cache.misses, "most rows come from the cache");
    assert_eq!(cached.leaves(), fresh.leaves());
    assert!(cached.radiosity().iter().zip(fresh.radiosity()).all(|(a, b)| a.to_array().map(f32::to_bits) == b.to_array().map(f32::to_bits)), "a cached re-solve equals a fresh one bit for bit");
    assert!(cached.radiosity() != first.radiosity(), "the new colours and light did change the solution");
    // Other geometry: the cache is emptied, not misused.
    let furnace = common::scene_from(&radray_scenegen::scenes::furnace(0.5, 1.0), "furnace.glb");
    let other = solve_with(&furnace, &common::accel_for(&furnace), &s, &NoProgress, &NoControl, None, Some(&mut cache)).unwrap();
    assert_eq!(other.stats.cached_rows, 0);
    assert!(FormFactorCache::decode(b"RADRAY\0Fjunk").is_err());
}

/// Issue 13: the hierarchy keeps its links' transfers in the form-factor cache, by node
/// geometry. After a change of the light alone (another colour and strength: refinement
/// weighs power by luminance, so the links change at the margin), a re-solve reuses most of
/// them and equals a fresh solve bit for bit; with a wall recoloured too, fewer.
#[test]
fn form_factor_cache_serves_the_hierarchy_after_a_light_change() {
    use radray_radiosity::persist::FormFactorCache;
    use radray_radiosity::{solve_with, HierarchyMode, NoControl, NoProgress, Settings};
    let mut s = Settings::default();
    s.hierarchy.mode = HierarchyMode::On;
    let original = common::scene_from(&radray_scenegen::scenes::cornell(), "cornell.glb");
    let mut cache = FormFactorCache::default();
    let first = solve_with(&original, &common::accel_for(&original), &s, &NoProgress, &NoControl, None, Some(&mut cache)).unwrap();
    assert_eq!(first.stats.strategy, "hierarchy");
    assert_eq!(cache.link_hits, 0);
    assert!(cache.link_misses > 0 && !cache.links.is_empty());
    let saved = cache.encode();
    for recolour in [false, true] {
        let mut cache = FormFactorCache::decode(&saved).unwrap();
        let scene = edited_cornell(recolour);
        let accel = common::accel_for(&scene);
        let cached = solve_with(&scene, &accel, &s, &NoProgress, &NoControl, None, Some(&mut cache)).unwrap();
        let fresh = solve_with(&scene, &accel, &s, &NoProgress, &NoControl, None, None).unwrap();
        let share = cache.link_hits as f64 / (cache.link_hits + cache.link_misses) as f64;
        println!("Cornell, light changed{}: {} link transfers from the cache, {} computed ({:.1}% reused)", if recolour { " and a wall recoloured" } else { "" }, cache.link_hits, cache.link_misses, 100.0 * share);
        assert!(share > 0.5, "reused {share}");
        assert_eq!(cached.leaves(), fresh.leaves());
        assert!(cached.radiosity().iter().zip(fresh.radiosity()).all(|(a, b)| a.to_array().map(f32::to_bits) == b.to_array().map(f32::to_bits)), "a cached re-solve equals a fresh one bit for bit");
        assert!(cached.radiosity() != first.radiosity(), "the light did change the solution");
    }
    // Other geometry: the transfers are dropped, not misused.
    let mut cache = FormFactorCache::decode(&saved).unwrap();
    let furnace = common::scene_from(&radray_scenegen::scenes::furnace(0.5, 1.0), "furnace.glb");
    solve_with(&furnace, &common::accel_for(&furnace), &s, &NoProgress, &NoControl, None, Some(&mut cache)).unwrap();
    assert_eq!(cache.link_hits, 0);
}

/// A saved solution is tied to everything pass one reads, the punctual lights and every texel
/// included: one solved under other lights is refused before any frame is rendered from it.
#[test]
fn a_solution_of_other_lights_is_refused() {
    let scene = common::scene_from(&radray_scenegen::scenes::cornell_punctual(), "cornell-punctual.glb");
    let settings = radray_radiosity::Settings::preset(radray_radiosity::Quality::Draft);
    let (solution, _) = common::solve(&scene, &settings);
    let bytes = solution.to_bytes(&scene);
    assert!(radray_radiosity::RadiositySolution::from_bytes(&scene, &bytes).is_ok());
    let mut brighter = scene.clone();
    brighter.lights[0].intensity *= 2.0;
    let e = radray_radiosity::RadiositySolution::from_bytes(&brighter, &bytes).err().expect("refused").to_string();
    assert!(e.contains("different scene"), "{e}");
    let mut moved = scene.clone();
    moved.lights[1].position.y -= 0.01;
    assert!(radray_radiosity::RadiositySolution::from_bytes(&moved, &bytes).is_err());
    // The cameras are not pass one's: another view of the same solution loads.
    let mut other_view = scene.clone();
    other_view.cameras[0].position.x += 0.1;
    assert!(radray_radiosity::RadiositySolution::from_bytes(&other_view, &bytes).is_ok());
}
