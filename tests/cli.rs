//! The `radray` binary as a user runs it: the README's render command, reports, `info`, exit
//! codes and error messages, and outputs that are never left half-written.

mod common;

use std::process::Command;

fn radray() -> Command {
    Command::new(env!("CARGO_BIN_EXE_radray"))
}

fn run(cmd: &mut Command) -> (i32, String, String) {
    let out = cmd.output().expect("radray runs");
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stdout).into_owned(), String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn default_render_writes_exr_layers_and_png() {
    let dir = common::scratch("cli_default_render");
    let exr = dir.join("cornell.exr");
    let (code, _, err) = run(radray().args(["render", "--width", "64", "--quality", "draft", "-o"]).arg(&exr));
    assert_eq!(code, 0, "{err}");
    for line in ["plan:", "diffuse transmission: off (no translucent material)", "mirror images: on", "ray-cast extended form factors: on (glass_sphere", "pass two: Whitted ray tracing"] {
        assert!(err.contains(line), "the log states the plan ({line}): {err}");
    }
    let (w, h, channels) = radray_image::exr_io::read_channels(&exr).unwrap();
    assert_eq!((w, h), (64, 64));
    let names: Vec<&str> = channels.iter().map(|(n, _)| n.as_str()).collect();
    for n in ["R", "G", "B", "A", "radiosity.R", "specular.G", "raytrace.B", "depth.Z", "normal.X", "albedo.G", "element.id"] {
        assert!(names.contains(&n), "missing channel {n} in {names:?}");
    }
    let combined = radray_image::exr_io::read_layer(&exr, "combined").unwrap();
    let radiosity = radray_image::exr_io::read_layer(&exr, "radiosity").unwrap();
    let specular = radray_image::exr_io::read_layer(&exr, "specular").unwrap();
    let raytrace = radray_image::exr_io::read_layer(&exr, "raytrace").unwrap();
    // radiosity + specular is the beauty, for compositing; pass two adds light only where a
    // specular surface is seen (the mirror and the sphere), nothing elsewhere.
    for ((c, r), s) in combined.pixels.iter().zip(&radiosity.pixels).zip(&specular.pixels) {
        assert!((*r + *s - *c).abs().max_element() <= 1e-5 * c.max_element().max(1.0), "{c} != {r} + {s}");
    }
    let added = specular.pixels.iter().filter(|s| s.max_element() > 1e-4).count();
    let untouched = specular.pixels.iter().filter(|s| s.max_element() == 0.0).count();
    assert!(added > 100 && untouched > 2000, "specular adds to {added} pixels and leaves {untouched}");
    assert!(combined.mean().min_element() > 0.01, "the default scene is lit");
    assert!(raytrace.mean().min_element() > 0.005 && raytrace.mean().x < combined.mean().x, "the raytrace layer has direct light only");
    for name in ["cornell.radiosity.png", "cornell.specular.png", "cornell.raytrace.png", "cornell.sheet.png"] {
        assert!(dir.join(name).exists(), "missing {name}");
    }
    let sheet = image::open(dir.join("cornell.sheet.png")).unwrap();
    assert!(sheet.width() > 3 * 64 && sheet.height() == 64);
    // --layers picks fewer; without raytrace its render is skipped.
    let few = dir.join("few.exr");
    let (code, _, err) = run(radray().args(["render", "--width", "16", "--quality", "draft", "--layers", "combined,depth", "-o"]).arg(&few));
    assert_eq!(code, 0, "{err}");
    let (_, _, channels) = radray_image::exr_io::read_channels(&few).unwrap();
    let names: Vec<&str> = channels.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["A", "B", "G", "R", "depth.Z"], "the beauty and depth");
    let png = image::open(dir.join("cornell.png")).expect("a PNG preview beside the EXR").to_rgb8();
    assert_eq!(png.dimensions(), (64, 64));
    // No temporary files left behind.
    let leftovers: Vec<_> = std::fs::read_dir(&dir).unwrap().filter_map(|e| e.ok()).map(|e| e.file_name().to_string_lossy().into_owned()).filter(|n| n.contains("partial")).collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

#[test]
fn same_scene_same_image_at_any_thread_count() {
    let dir = common::scratch("cli_determinism");
    let mut images = Vec::new();
    for threads in ["1", "2"] {
        let exr = dir.join(format!("t{threads}.exr"));
        let (code, _, err) = run(radray().args(["--threads", threads, "render", "--width", "40", "-o"]).arg(&exr));
        assert_eq!(code, 0, "{err}");
        images.push(radray_image::exr_io::read_layer(&exr, "combined").unwrap());
    }
    assert!(images[0].pixels.iter().zip(&images[1].pixels).all(|(a, b)| a.to_array().map(f32::to_bits) == b.to_array().map(f32::to_bits)), "bit-identical at 1 and 2 threads");
}

#[test]
fn report_gives_the_plates_form_factors() {
    let dir = common::scratch("cli_report");
    for (scene, exact) in [("parallel-plates.glb", 0.199825), ("perpendicular-plates.glb", 0.200044)] {
        let json = dir.join("report.json");
        let (code, _, err) = run(radray().arg("solve").arg(common::repo_path(&format!("scenes/{scene}"))).arg("--report").arg(&json));
        assert_eq!(code, 0, "{err}");
        let report: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
        let receiver = report["surfaces"].as_array().unwrap().iter().find(|s| s["name"] == "receiver").unwrap();
        assert_eq!(receiver["face"], "front");
        assert!((receiver["area"].as_f64().unwrap() - 1.0).abs() < 1e-6);
        let f = receiver["irradiance"][0].as_f64().unwrap() / std::f64::consts::PI;
        assert!((f / exact - 1.0).abs() < 0.01, "{scene}: {f} vs {exact}");
        for key in ["elements", "patches", "iterations", "error_estimate", "time_form_factors_s"] {
            assert!(report.get(key).is_some(), "report lacks {key}");
        }
        let csv = dir.join("report.csv");
        let (code, _, err) = run(radray().arg("solve").arg(common::repo_path(&format!("scenes/{scene}"))).arg("--report").arg(&csv));
        assert_eq!(code, 0, "{err}");
        let text = std::fs::read_to_string(&csv).unwrap();
        assert!(text.starts_with("name,face,area,radiosity_r") && text.lines().count() == 3, "{text}");
    }
}

#[test]
fn info_describes_the_scene() {
    let (code, out, err) = run(radray().arg("info").arg(common::repo_path("scenes/cornell.glb")));
    assert_eq!(code, 0, "{err}");
    for needle in ["triangles: 62", "emitters: light", "camera: 'camera'", "diffuse 8", "plan:"] {
        assert!(out.contains(needle), "missing '{needle}' in:\n{out}");
    }
}

/// A Blender file's lamps: `info` lists them as read, and says so when the file's units are
/// Blender's exporter's; `--light-units blender-standard` reads them at Cycles' scale (the
/// 60 W bulb as 60 / (4 pi) W/sr) with nothing to warn about.
#[test]
fn info_lists_the_lights_in_the_units_asked_for() {
    let room = common::repo_path("scenes/blender-room.glb");
    let (code, out, err) = run(radray().arg("info").arg(&room));
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("punctual lights: 3") && out.contains("light 'ceiling_bulb': point") && out.contains("3261.08"), "{out}");
    assert!(out.contains("exported by Blender") && out.contains("--light-units blender-standard"), "{out}");
    let (code, out, err) = run(radray().arg("info").arg(&room).args(["--light-units", "blender-standard"]));
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("intensity [4.77464") && !out.contains("exported by Blender"), "{out}");
}

#[test]
fn user_errors_exit_1_with_a_located_message() {
    let dir = common::scratch("cli_errors");
    let (code, _, err) = run(radray().args(["render", "/no/such.glb", "-o"]).arg(dir.join("x.exr")));
    assert_eq!(code, 1);
    assert!(err.contains("/no/such.glb"), "{err}");
    let (code, _, err) = run(radray().args(["render", "--bogus-flag"]));
    assert_eq!(code, 1, "usage errors are user errors: {err}");
    let (code, _, err) = run(radray().args(["render", "--element-size", "-1"]));
    assert_eq!(code, 1, "{err}");
    let (code, _, err) = run(radray().args(["render", "-o", "/no/such/dir/x.exr"]));
    assert_eq!(code, 1);
    assert!(err.contains("does not exist"), "{err}");
    let broken = dir.join("broken.gltf");
    std::fs::write(&broken, "{\n \"asset\": {\"version\": \"2.0\"},\n \"meshes\": [,]\n}").unwrap();
    let (code, _, err) = run(radray().arg("info").arg(&broken));
    assert_eq!(code, 1);
    assert!(err.contains("broken.gltf") && err.contains("line 3"), "{err}");
    let (code, out, _) = run(radray().arg("--help"));
    assert_eq!(code, 0);
    assert!(out.contains("render") && out.contains("solve") && out.contains("info"));
    // A memory budget the hierarchy's coarsest level does not fit in, and one that is no size.
    let cornell = common::repo_path("scenes/cornell.glb");
    let (code, _, err) = run(radray().arg("solve").arg(&cornell).args(["--hierarchy", "on", "--memory-budget", "1KiB"]));
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("coarsest level") && err.contains("--memory-budget"), "{err}");
    let (code, _, err) = run(radray().arg("solve").arg(&cornell).args(["--memory-budget", "lots"]));
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("not a size"), "{err}");
}

#[test]
fn a_scene_without_emitters_renders_black_with_a_warning() {
    let dir = common::scratch("cli_dark");
    let mut b = radray_scenegen::GltfBuilder::new();
    let m = b.material(radray_scenegen::MaterialDef::diffuse("grey", [0.5; 3]));
    b.quads("floor", &[[[0.0; 3], [0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [1.0, 0.0, 0.0]]], Some(m));
    let scene = dir.join("dark.glb");
    std::fs::write(&scene, b.to_glb()).unwrap();
    let exr = dir.join("dark.exr");
    let (code, _, err) = run(radray().arg("render").arg(&scene).args(["--width", "16", "-o"]).arg(&exr));
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("no emitter") && err.contains("no camera"), "{err}");
    let img = radray_image::exr_io::read_layer(&exr, "combined").unwrap();
    assert!(img.pixels.iter().all(|p| *p == glam::Vec3::ZERO));
}

#[test]
fn a_failed_render_leaves_an_existing_output_untouched() {
    let dir = common::scratch("cli_atomic");
    let exr = dir.join("keep.exr");
    std::fs::write(&exr, b"previous render").unwrap();
    let bad = dir.join("bad.glb");
    std::fs::write(&bad, b"glTF\x02\x00\x00\x00garbage").unwrap();
    let (code, _, _) = run(radray().arg("render").arg(&bad).arg("-o").arg(&exr));
    assert_eq!(code, 1);
    assert_eq!(std::fs::read(&exr).unwrap(), b"previous render");
}

#[test]
fn compare_reports_figures_and_refuses_mismatches() {
    let dir = common::scratch("cli_compare");
    let (a, b) = (dir.join("a.exr"), dir.join("b.exr"));
    for (path, width) in [(&a, "32"), (&b, "24")] {
        let (code, _, err) = run(radray().args(["render", "--width", width, "--quality", "draft", "-o"]).arg(path));
        assert_eq!(code, 0, "{err}");
    }
    let (code, out, err) = run(radray().arg("compare").arg(&a).arg(&a).arg("--diff").arg(dir.join("d.png")));
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("mean ratio (R G B):     1.0000 1.0000 1.0000") && out.contains("relative RMSE (all):    0.0000") && out.contains("mean LDR-FLIP:          0.0000"), "{out}");
    assert!(dir.join("d.png").exists());
    let (code, _, err) = run(radray().arg("compare").arg(&a).arg(&b));
    assert_eq!(code, 1);
    assert!(err.contains("32x32") && err.contains("24x24"), "{err}");
    let (code, _, err) = run(radray().arg("compare").arg(&a).arg(&a).args(["--layer", "nosuch"]));
    assert_eq!(code, 1);
    assert!(err.contains("no layer 'nosuch'") && err.contains("radiosity.R"), "{err}");
    // Against the Mitsuba reference (plain R/G/B channels), a Cornell box render is within 5%.
    let c = dir.join("c.exr");
    let (code, _, err) = run(radray().arg("render").arg(common::repo_path("scenes/cornell.glb")).args(["--width", "256", "-o"]).arg(&c));
    assert_eq!(code, 0, "{err}");
    let (code, out, err) = run(radray().arg("compare").arg(&c).arg(common::repo_path("reference/cornell.exr")).args(["--block", "4"]));
    assert_eq!(code, 0, "{err}");
    let rel: f32 = out.lines().find(|l| l.starts_with("relative RMSE (all)")).unwrap().split_whitespace().last().unwrap().parse().unwrap();
    assert!(rel < 0.05, "{out}");
}

#[test]
fn study_writes_csv_and_plot() {
    let dir = common::scratch("cli_study");
    let peer = dir.join("peer.csv");
    std::fs::write(&peer, "spp,seconds,relative_rmse\n1,0.02,0.27\n16,0.3,0.07\n").unwrap();
    let (code, _, err) = run(radray().arg("study").arg(common::repo_path("scenes/cornell.glb")).arg("--reference").arg(common::repo_path("reference/cornell.exr")).args(["--only", "preset draft", "--peer"]).arg(&peer).arg("-o").arg(&dir));
    assert_eq!(code, 0, "{err}");
    let csv = std::fs::read_to_string(dir.join("study.csv")).unwrap();
    let mut lines = csv.lines();
    assert!(lines.next().unwrap().starts_with("config,seconds_total,seconds_bvh"));
    let row: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(row[0], "preset draft");
    let err_blocks: f64 = row[10].parse().unwrap();
    assert!(err_blocks > 0.0 && err_blocks < 0.2, "{csv}");
    let svg = std::fs::read_to_string(dir.join("study.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("Mitsuba 3 path tracer"));
    let (code, _, err) = run(radray().arg("study").arg("--reference").arg(common::repo_path("reference/cornell.exr")).args(["--only", "nothing-matches"]));
    assert_eq!(code, 1, "{err}");
}

#[test]
fn camera_is_picked_by_name() {
    let dir = common::scratch("cli_camera");
    let (code, _, err) = run(radray().args(["render", "--width", "16", "--quality", "draft", "--camera", "camera", "-o"]).arg(dir.join("a.exr")));
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = run(radray().args(["render", "--width", "16", "--camera", "nosuch", "-o"]).arg(dir.join("b.exr")));
    assert_eq!(code, 1);
    assert!(err.contains("no camera named 'nosuch'") && err.contains("cameras: camera"), "{err}");
}

#[test]
fn the_plan_says_which_strategy_solves_and_why() {
    let dir = common::scratch("cli_strategy");
    let cornell = common::repo_path("scenes/cornell.glb");
    let out = dir.join("h.exr");
    let (code, _, err) = run(radray().args(["render"]).arg(&cornell).args(["--hierarchy", "on", "--width", "32", "-o"]).arg(&out));
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("strategy: hierarchical radiosity with clustering (--hierarchy on"), "{err}");
    assert!(err.contains("hierarchy: ") && err.contains("links of 32 bytes"), "{err}");
    assert!(out.exists());
    let (code, _, err) = run(radray().args(["info", "--hierarchy"]).arg("on"));
    assert_ne!(code, 0, "info takes no solve options: {err}");
    // The default scene's mirror and glass sphere are carried by the hierarchy too (issue 13).
    let (code, _, err) = run(radray().args(["solve", "--hierarchy", "on", "--quality", "draft", "--report"]).arg(dir.join("r.json")));
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("strategy: hierarchical radiosity with clustering (--hierarchy on"), "{err}");
    assert!(err.contains("mirror images: on (") && err.contains("ray-cast extended form factors: on (glass_sphere"), "{err}");
    // Small diffuse scenes stay with patch and element under auto.
    let (code, out, _) = run(radray().arg("info").arg(&cornell));
    assert_eq!(code, 0);
    assert!(out.contains("strategy: patch and element (62 triangles, under the 5000"), "{out}");
}

/// Where stderr is not a terminal (a log, a scheduler's output file), long phases print lines
/// of progress; the hierarchy's links, whose end cannot be foreseen, say how far they have got.
/// (`RADRAY_LOG_INTERVAL=0` prints at every step, so the test needs no long phase.)
#[test]
fn progress_reaches_a_log() {
    let dir = common::scratch("cli_progress_log");
    let cornell = common::repo_path("scenes/cornell.glb");
    let (code, _, err) = run(radray().env("RADRAY_LOG_INTERVAL", "0").args(["render"]).arg(&cornell).args(["--hierarchy", "on", "--width", "32", "-o"]).arg(dir.join("h.exr")));
    assert_eq!(code, 0, "{err}");
    assert!(err.lines().any(|l| l.starts_with("progress: links: ") && l.contains(" links, ") && l.contains("pairs to decide")), "{err}");
    assert!(err.contains("progress: links done in"), "{err}");
    // Once the pairs stop multiplying, a guess of what is left; every line says how long the
    // phase and the whole run have taken.
    assert!(err.lines().any(|l| l.starts_with("progress: links: ") && l.contains(" s left") && l.contains("s left in all); ")), "{err}");
    assert!(err.lines().filter(|l| l.starts_with("progress: ") && !l.contains(" done in ")).all(|l| l.contains(" s in this phase, ") && l.ends_with(" s in all")), "{err}");
    // Patch and element: its refinement rounds each compute form factors, and the lines bound
    // what is left of the whole solve by the rounds still possible.
    let (code, _, err) = run(radray().env("RADRAY_LOG_INTERVAL", "0").args(["render"]).arg(&cornell).args(["--width", "32", "-o"]).arg(dir.join("p.exr")));
    assert_eq!(code, 0, "{err}");
    assert!(err.lines().any(|l| l.starts_with("progress: form factors ") && l.contains("(round 1 of at most 4: at most about ") && l.contains(" s left in all)")), "{err}");
    assert!(err.lines().any(|l| l.starts_with("progress: form factors ") && l.contains("(round 2 of at most 4")), "{err}");
    // A phase shorter than the interval prints no progress at all (an interval of a day, so
    // that no phase of a slow or loaded machine outlasts it).
    let (code, _, err) = run(radray().env("RADRAY_LOG_INTERVAL", "86400").args(["render"]).arg(&cornell).args(["--hierarchy", "on", "--width", "32", "-o"]).arg(dir.join("i.exr")));
    assert_eq!(code, 0, "{err}");
    assert!(!err.contains("progress:"), "{err}");
}

#[test]
fn options_cameras_and_outputs_are_checked_before_the_solve() {
    let dir = common::scratch("cli_checks");
    let cornell = common::repo_path("scenes/cornell.glb");
    // Each must fail at once (before any solve: the scene is never loaded, or only loaded).
    let (code, _, err) = run(radray().arg("render").arg(&cornell).args(["--exposure", "nan", "-o"]).arg(dir.join("a.exr")));
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("--exposure NaN must be a finite number above 0"), "{err}");
    let (code, _, err) = run(radray().arg("solve").arg(&cornell).arg("--report").arg(dir.join("report.txt")));
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("must end in .json or .csv"), "{err}");
    let folder = dir.join("folder.exr");
    std::fs::create_dir_all(&folder).unwrap();
    let (code, _, err) = run(radray().arg("render").arg(&cornell).arg("-o").arg(&folder));
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("is a folder"), "{err}");
    let (code, _, err) = run(radray().arg("solve").arg(&cornell).arg("-o").arg(dir.join("no/such/solution.bin")));
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("does not exist"), "{err}");
    // A camera whose aspect ratio is zero (it once grew a 24 GB image) is named by the loader.
    use radray_scenegen::{CameraDef, MaterialDef};
    let mut b = radray_scenegen::GltfBuilder::new();
    let lamp = b.material(MaterialDef::emitter("lamp", [0.0; 3], [1.0; 3]));
    b.quads("lamp", &[[[-0.5, 1.0, -0.5], [0.5, 1.0, -0.5], [0.5, 1.0, 0.5], [-0.5, 1.0, 0.5]]], Some(lamp));
    b.camera(CameraDef { name: "flat".into(), position: [0.0, 3.0, 0.0], forward: [0.0, -1.0, 0.0], up: [0.0, 0.0, -1.0], yfov: 1.2, aspect_ratio: 0.0 });
    let flat = dir.join("flat.glb");
    std::fs::write(&flat, b.to_glb()).unwrap();
    let (code, _, err) = run(radray().arg("render").arg(&flat).arg("-o").arg(dir.join("flat.exr")));
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("flat.glb") && err.contains("cameras[0]") && err.contains("aspectRatio 0"), "{err}");
    // No output of any of them was left behind.
    let left: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name()).filter(|n| n != "folder.exr" && n != "flat.glb").collect();
    assert!(left.is_empty(), "{left:?}");
}

#[test]
fn a_failed_write_of_any_output_leaves_none_behind() {
    // The EXR is written, then its PNG preview cannot be (a folder stands in its place): the
    // run fails with exit code 1, naming the file, and takes the EXR and any other PNG with it.
    let dir = common::scratch("cli_failed_write");
    std::fs::create_dir_all(dir.join("x.png")).unwrap();
    let (code, _, err) = run(radray().args(["render", "--width", "16", "--quality", "draft", "-o"]).arg(dir.join("x.exr")));
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("x.png"), "{err}");
    let left: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name()).filter(|n| n != "x.png").collect();
    assert!(left.is_empty(), "{left:?}");
}
