//! Walk-throughs from one solve and frames split for a farm, as a user runs them: bands merged
//! into the very file a whole render writes, frames along the camera's animation, reruns that
//! render only what is missing or stale, array indices from the batch system, and bad
//! requests refused before any work.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

fn radray() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_radray"));
    // Not a task of whatever array the tests run in.
    for k in ["SLURM_ARRAY_TASK_ID", "SLURM_ARRAY_TASK_MIN", "SLURM_ARRAY_TASK_COUNT", "JOB_COMPLETION_INDEX", "AWS_BATCH_JOB_ARRAY_INDEX", "SLURM_CPUS_PER_TASK"] {
        c.env_remove(k);
    }
    c
}

fn run(cmd: &mut Command) -> (i32, String) {
    let out = cmd.output().expect("radray runs");
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stderr).into_owned())
}

fn ok(cmd: &mut Command) -> String {
    let (code, err) = run(cmd);
    assert_eq!(code, 0, "{err}");
    err
}

fn bytes(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// The animated Cornell box and its saved solution (draft), in `dir`.
fn walk_scene(dir: &Path) -> (PathBuf, PathBuf) {
    let scene = dir.join("walk.glb");
    std::fs::write(&scene, radray_scenegen::scenes::cornell_walk().to_glb()).unwrap();
    let solution = dir.join("walk.solution");
    ok(radray().args(["solve", "-q", "--quality", "draft"]).arg(&scene).arg("-o").arg(&solution));
    (scene, solution)
}

#[test]
fn bands_merge_into_the_file_a_whole_render_writes() {
    let dir = common::scratch("walk_bands");
    let (scene, solution) = walk_scene(&dir);
    // 50 rows in 3 bands (16, 17, 17), half floats and PIZ: every option the file carries.
    for extra in [&[][..], &["--half", "--exr-compression", "piz"][..]] {
        let render = |out: &Path, tile: Option<&str>| {
            let mut c = radray();
            c.args(["render", "--quality", "draft", "--width", "50", "--solution"]).arg(&solution).arg(&scene).arg("-o").arg(out).args(extra);
            if let Some(t) = tile {
                c.args(["--tile", t]);
            }
            ok(&mut c)
        };
        let whole = dir.join("whole.exr");
        render(&whole, None);
        let frame = dir.join("frame.exr");
        for t in ["2/3", "0/3", "1/3"] {
            let log = render(&frame, Some(t));
            assert!(log.contains("band") && log.contains("no PNG"), "{log}");
        }
        // A band's data window is its rows of the display window.
        let band = radray_image::exr_io::ExrFile::read(&dir.join("frame.tile-1-of-3.exr")).unwrap();
        assert_eq!(band.display_size(), (50, 50));
        assert_eq!(band.data_window(), ((0, 16), (50, 17)));
        assert!(!dir.join("frame.tile-1-of-3.png").exists());
        ok(radray().arg("merge").arg(&frame));
        assert!(bytes(&whole) == bytes(&frame), "the merged EXR is the whole render's, byte for byte ({extra:?})");
        for png in ["png", "radiosity.png", "specular.png", "raytrace.png", "direct.png", "sheet.png"] {
            assert!(bytes(&whole.with_extension(png)) == bytes(&frame.with_extension(png)), "{png} differs ({extra:?})");
        }
        for i in 0..3 {
            std::fs::remove_file(dir.join(format!("frame.tile-{i}-of-3.exr"))).unwrap();
        }
    }
    // Bands of different renders are refused, naming the band.
    let band = |t: &str, spp: &str| ok(radray().args(["render", "-q", "--quality", "draft", "--width", "40", "--spp", spp, "--tile", t, "--solution"]).arg(&solution).arg(&scene).arg("-o").arg(dir.join("mixed.exr")));
    band("0/2", "1");
    band("1/2", "4");
    let (code, err) = run(radray().arg("merge").arg(dir.join("mixed.exr")));
    assert_eq!(code, 1);
    assert!(err.contains("mixed.tile-1-of-2.exr") && err.contains("another render"), "{err}");
    assert!(!dir.join("mixed.exr").exists(), "nothing written");
    // A missing band is named.
    std::fs::remove_file(dir.join("mixed.tile-0-of-2.exr")).unwrap();
    let (code, err) = run(radray().arg("merge").arg(dir.join("mixed.exr")));
    assert_eq!(code, 1);
    assert!(err.contains("mixed.tile-0-of-2.exr") && err.contains("missing"), "{err}");
}

#[test]
fn a_walk_through_follows_the_camera_from_one_solve() {
    let dir = common::scratch("walk_frames");
    let (scene, solution) = walk_scene(&dir);
    let out = dir.join("frames");
    std::fs::create_dir_all(&out).unwrap();
    let pattern = out.join("walk.####.exr");
    // 2 s at 2 fps: frames 0..4; the first four.
    let log = ok(radray().args(["render", "--quality", "draft", "--width", "40", "--fps", "2", "--frames", "0..3"]).arg(&scene).arg("-o").arg(&pattern));
    assert!(log.contains("walk-through: 4 frames (0..3)"), "{log}");
    assert_eq!(log.matches("plan:").count(), 1, "one solve: {log}");
    let frame = |n: usize| out.join(format!("walk.{n:04}.exr"));
    for n in 0..4 {
        assert!(frame(n).exists() && frame(n).with_extension("png").exists(), "frame {n}");
    }
    assert!(!frame(4).exists());
    let image = |p: &Path| radray_image::exr_io::read_layer(p, "combined").unwrap();
    // The camera moves: each frame differs from the last.
    for n in 1..4 {
        let (a, b) = (image(&frame(n - 1)), image(&frame(n)));
        let changed = a.pixels.iter().zip(&b.pixels).filter(|(p, q)| (**p - **q).abs().max_element() > 1e-3).count();
        assert!(changed > a.pixels.len() / 10, "frame {n} is much like frame {}: {changed} pixels changed", n - 1);
    }
    // Frame 2 is at 1 s, the middle key: the camera at (0.278, 0.273, -0.6) turned to look
    // 15 degrees left. A still from that pose matches it (to rounding of the composed
    // transform).
    let header = radray_image::exr_io::read_header_text(&frame(2), "radray").unwrap();
    assert!(header.contains("frame=2") && header.contains("time=1"), "{header}");
    let posed = dir.join("posed.glb");
    let (mut doc, bin) = radray_scenegen::scenes::cornell_walk().to_json_and_bin();
    doc.as_object_mut().unwrap().remove("animations");
    let camera_node = doc["nodes"].as_array().unwrap().iter().position(|n| n.get("camera").is_some()).unwrap();
    let turn = glam::Quat::from_rotation_arc(-glam::Vec3::Z, glam::Vec3::new(-0.27, 0.0, 1.0).normalize());
    doc["nodes"][camera_node]["translation"] = serde_json::json!([0.278, 0.273, -0.6]);
    doc["nodes"][camera_node]["rotation"] = serde_json::json!(turn.to_array());
    std::fs::write(&posed, radray_scenegen::glb_from_parts(&doc, &bin)).unwrap();
    let still_exr = dir.join("still.exr");
    ok(radray().args(["render", "-q", "--quality", "draft", "--width", "40", "--solution"]).arg(&solution).arg(&posed).arg("-o").arg(&still_exr));
    let (a, b) = (image(&still_exr), image(&frame(2)));
    let rel = radray_image::metrics::compare(&a, &b, 1, None).unwrap().relative_rmse_all;
    assert!(rel < 0.02, "frame 2 against a still from its pose: relative RMSE {rel}");
    // --frame renders one frame of the walk: the same file, bit for bit, from the saved
    // solution or solved again (the solve is the same).
    let one = dir.join("one.exr");
    ok(radray().args(["render", "-q", "--quality", "draft", "--width", "40", "--fps", "2", "--frame", "2"]).arg(&scene).arg("-o").arg(&one));
    assert!(image(&one) == image(&frame(2)), "--frame 2 is frame 2 of the walk");
    // The video, where ffmpeg is installed.
    let video = out.join("walk.mp4");
    let ffmpeg = Command::new("ffmpeg").arg("-version").output().is_ok_and(|o| o.status.success());
    if ffmpeg {
        assert!(std::fs::metadata(&video).map(|m| m.len() > 1000).unwrap_or(false), "walk.mp4 written: {log}");
    } else {
        assert!(log.contains("ffmpeg is not installed"), "{log}");
        assert!(std::env::var_os("RADRAY_REQUIRE_TOOLS").is_none(), "ffmpeg is required here (RADRAY_REQUIRE_TOOLS)");
    }
}

#[test]
fn reruns_render_only_what_is_missing_or_stale() {
    let dir = common::scratch("walk_skip");
    let (scene, solution) = walk_scene(&dir);
    let pattern = dir.join("f.##.exr");
    let walk = |extra: &[&str]| ok(radray().args(["render", "--quality", "draft", "--width", "24", "--fps", "2", "--frames", "0..2", "--no-video", "--solution"]).arg(&solution).arg(&scene).arg("-o").arg(&pattern).args(extra));
    walk(&[]);
    let frame = |n: usize| dir.join(format!("f.{n:02}.exr"));
    let before: Vec<Vec<u8>> = (0..3).map(|n| bytes(&frame(n))).collect();
    let stamp = |n: usize| std::fs::metadata(frame(n)).unwrap().modified().unwrap();
    let stamps: Vec<_> = (0..3).map(stamp).collect();
    // Frame 1 lost, frame 2's PNG lost: those two are rendered again, frame 0 is left.
    std::fs::remove_file(frame(1)).unwrap();
    std::fs::remove_file(frame(2).with_extension("png")).unwrap();
    let log = walk(&["--skip-existing"]);
    assert!(log.contains("f.00.exr is there with this render's fingerprint: skipped"), "{log}");
    assert!(log.contains("rendering 2 of 3"), "{log}");
    assert_eq!(stamp(0), stamps[0]);
    assert!(bytes(&frame(1)) == before[1] && bytes(&frame(2)) == before[2], "the same frames again");
    assert!(frame(2).with_extension("png").exists());
    // Everything there: nothing to render, not even a solve.
    let log = walk(&["--skip-existing"]);
    assert!(log.contains("all 3 file(s) are there") && !log.contains("rendering the saved solution"), "{log}");
    // A garbage file under a frame's name, and other settings: rendered again.
    std::fs::write(frame(0), b"not an EXR").unwrap();
    let log = walk(&["--skip-existing"]);
    assert!(log.contains("f.00.exr is there from another scene"), "{log}");
    assert!(bytes(&frame(0)) == before[0]);
    let log = walk(&["--skip-existing", "--spp", "16"]);
    assert!(log.contains("rendering") && !log.contains("skipped"), "new settings render every frame: {log}");
    assert!(bytes(&frame(0)) != before[0]);
}

#[test]
fn array_tasks_take_their_index_from_the_batch_system() {
    let dir = common::scratch("walk_array");
    let (scene, solution) = walk_scene(&dir);
    let base = || {
        let mut c = radray();
        c.args(["render", "-q", "--quality", "draft", "--width", "24", "--solution"]).arg(&solution).arg(&scene);
        c
    };
    // Slurm: task 6 of an array 4-7 is the third frame of 1..4, frame 3.
    let pattern = dir.join("s.####.exr");
    ok(base().args(["--fps", "2", "--frames", "1..4", "--frame", "auto", "-o"]).arg(&pattern).env("SLURM_ARRAY_TASK_ID", "6").env("SLURM_ARRAY_TASK_MIN", "4").env("SLURM_ARRAY_TASK_COUNT", "4"));
    assert!(dir.join("s.0003.exr").exists());
    ok(base().args(["--fps", "2", "--frame", "3", "-o"]).arg(dir.join("direct.exr")));
    let a = radray_image::exr_io::read_layer(&dir.join("s.0003.exr"), "combined").unwrap();
    assert!(a == radray_image::exr_io::read_layer(&dir.join("direct.exr"), "combined").unwrap());
    // An array of the wrong size is refused before any work, saying what to submit.
    let (code, err) = run(base().args(["--fps", "2", "--frames", "1..4", "--frame", "auto", "-o"]).arg(&pattern).env("SLURM_ARRAY_TASK_ID", "0").env("SLURM_ARRAY_TASK_MIN", "0").env("SLURM_ARRAY_TASK_COUNT", "8"));
    assert_eq!(code, 1);
    assert!(err.contains("8 tasks") && err.contains("--array=0-3"), "{err}");
    // Kubernetes' index picks the band.
    ok(base().args(["--tile", "auto/2", "-o"]).arg(dir.join("k.exr")).env("JOB_COMPLETION_INDEX", "1"));
    assert!(dir.join("k.tile-1-of-2.exr").exists() && !dir.join("k.tile-0-of-2.exr").exists());
    // Threads from Slurm.
    let (code, err) = run(radray().args(["render", "--quality", "draft", "--width", "8", "--solution"]).arg(&solution).arg(&scene).arg("-o").arg(dir.join("t.exr")).env("SLURM_CPUS_PER_TASK", "1"));
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("1 worker thread(s), as SLURM_CPUS_PER_TASK says"), "{err}");
}

#[test]
fn bad_requests_are_refused_before_any_work() {
    let dir = common::scratch("walk_bad");
    let scene = dir.join("walk.glb");
    std::fs::write(&scene, radray_scenegen::scenes::cornell_walk().to_glb()).unwrap();
    let still = dir.join("still.glb");
    std::fs::write(&still, radray_scenegen::scenes::cornell().to_glb()).unwrap();
    let refused = |args: &[&str], scene: &Path, env: &[(&str, &str)], wanted: &[&str]| {
        let mut c = radray();
        c.arg("render").arg(scene).args(args);
        for (k, v) in env {
            c.env(k, v);
        }
        let (code, err) = run(&mut c);
        assert_eq!(code, 1, "{args:?}: {err}");
        for w in wanted {
            assert!(err.contains(w), "{args:?}: wanted '{w}' in {err}");
        }
        assert!(!err.contains("plan:") && !err.contains("BVH built"), "{args:?}: refused only after work began: {err}");
    };
    let out = dir.join("w.####.exr");
    let o = out.to_str().unwrap();
    let plain = dir.join("w.exr");
    let p = plain.to_str().unwrap();
    refused(&["--fps", "24", "--frames", "0..100", "-o", o], &scene, &[], &["outside", "frames 0..48 at 24 fps"]);
    refused(&["--fps", "24", "-o", p], &scene, &[], &["49 frames", "no frame placeholder"]);
    refused(&["-o", o], &scene, &[], &["frame placeholder (#) but no frames"]);
    refused(&["--frames", "0..3", "-o", o], &still, &[], &["has no animation"]);
    refused(&["--fps", "2", "--frame", "9", "-o", p], &scene, &[], &["--frame 9 is outside"]);
    refused(&["--tile", "auto/4", "-o", p], &scene, &[], &["none of SLURM_ARRAY_TASK_ID"]);
    refused(&["--tile", "auto/4", "-o", p], &scene, &[("JOB_COMPLETION_INDEX", "4")], &["out of range"]);
    refused(&["--tile", "auto/2", "--frame", "auto", "--fps", "2", "-o", p], &scene, &[], &["both take the one array index"]);
    let (code, err) = run(radray().arg("render").arg(&scene).args(["--tile", "4/4", "-o", p]));
    assert!(code != 0 && err.contains("band 4 is out of range"), "{err}");
    assert!(std::fs::read_dir(&dir).unwrap().count() == 2, "nothing written");
}

#[test]
fn the_office_floor_has_a_walk_that_stays_inside() {
    let scene = radray_scene::load(&common::repo_path("scenes/office-floor.glb")).unwrap();
    let walk = scene.cameras.iter().find(|c| c.name == "walk").expect("a camera 'walk'");
    let a = walk.animation.as_ref().expect("the walk is animated");
    assert_eq!((a.start, a.end), (0.0, 10.0));
    assert!((walk.aspect_ratio.unwrap() - 16.0 / 9.0).abs() < 1e-6);
    let (min, max) = scene.bounds();
    let accel = common::accel_for(&scene);
    // Every frame at 24 fps: inside the building, at eye height, and nothing within 25 cm
    // ahead of the lens.
    for k in 0..=240 {
        let c = walk.at(k as f32 / 24.0);
        assert!(c.position.cmpgt(min).all() && c.position.cmplt(max).all(), "frame {k}: {:?}", c.position);
        assert!((c.position.y - 1.6).abs() < 0.15, "frame {k}: {:?}", c.position);
        let hit = accel.intersect(c.position, c.forward, 0.25, |_| true);
        assert!(hit.is_none(), "frame {k}: something within 25 cm ahead of the camera at {:?}", c.position);
    }
}
