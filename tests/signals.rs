//! SIGINT and SIGTERM, as a user at a terminal, `timeout` or a batch scheduler sends them: a
//! run ends cleanly at any stage with exit code 130 or 143 and a message, saves its state first
//! with `--checkpoint`, ends at once at a second signal, and leaves no partial or hidden file.
//! A rerun resumes to exactly the uninterrupted result.
//!
//! No clock is read: each signal is sent at a line of the run's log, and where it must land in
//! a stage that may be short (a sweep, a render row, between two files), the run waits there
//! for it (`RADRAY_TEST_PAUSE`), so the tests pass or fail alike on a fast, slow or loaded
//! machine. That a stop is prompt is shown by what the log says happened after the signal.

mod common;

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Command, Stdio};

fn radray() -> Command {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_radray"));
    // A progress line at every step, so the test can tell which stage the run is in.
    cmd.env("RADRAY_LOG_INTERVAL", "0");
    cmd
}

/// Runs `cmd`, sending each signal (a name for kill(1)) once a line of its log contains its
/// cue (in order; signals sent at once could merge into one), and returns the exit code, the
/// log (progress lines left out), and the progress lines written after the first signal.
fn interrupt(cmd: &mut Command, cues: &[(&str, &str)]) -> (i32, String, Vec<String>) {
    let mut child = cmd.stderr(Stdio::piped()).stdout(Stdio::null()).spawn().expect("radray starts");
    let mut log = String::new();
    let mut reader = BufReader::new(child.stderr.take().unwrap());
    let (mut after, mut next) = (Vec::new(), 0);
    let mut line = String::new();
    while reader.read_line(&mut line).unwrap_or(0) > 0 {
        let cue = cues.get(next).filter(|(when, _)| line.contains(when));
        if let Some((_, signal)) = cue {
            assert!(Command::new("kill").args(["-s", signal, &child.id().to_string()]).status().unwrap().success());
            next += 1;
        } else if next > 0 && line.starts_with("progress:") {
            after.push(line.trim_end().to_string());
        }
        // Keep what matters, not every progress line.
        if !line.starts_with("progress:") || cue.is_some() {
            log.push_str(&line);
        }
        line.clear();
    }
    let status = child.wait().unwrap();
    assert_eq!(next, cues.len(), "the log never showed every cue of {cues:?}: {log}");
    (status.code().unwrap_or(-1), log, after)
}

/// Runs `cmd` to its end: the exit code and the log.
fn finish(cmd: &mut Command) -> (i32, String) {
    let (code, log, _) = interrupt(cmd, &[]);
    (code, log)
}

/// Files in `dir` whose names start with a dot (temporary files) or are among `names`.
fn left_behind(dir: &Path, names: &[&str]) -> Vec<String> {
    std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).filter(|n| n.starts_with('.') || names.contains(&n.as_str())).collect()
}

fn beauty(path: &Path) -> Vec<u32> {
    let (_, _, channels) = radray_image::exr_io::read_channels(path).unwrap();
    channels.iter().filter(|(n, _)| ["R", "G", "B", "A"].contains(&n.as_str())).flat_map(|(_, d)| d.iter().map(|v| v.to_bits())).collect()
}

#[test]
fn sigterm_in_pass_one_saves_the_state_and_exits_143_and_the_rerun_resumes_exactly() {
    let dir = common::scratch("signals_pass_one");
    let scene = common::repo_path("scenes/cornell.glb");
    // The run waits at its first solver sweep (a test hook) for the signal; a tight tolerance,
    // so that the sweeps are many and the rerun has work left to resume.
    let slow = ["--quality", "draft", "--width", "32", "--tolerance", "1e-9"];
    let cp = dir.join("state.rrc");
    let out = dir.join("out.exr");
    let (code, log, after) = interrupt(radray().env("RADRAY_TEST_PAUSE", "solve").arg("render").arg(&scene).args(slow).arg("--checkpoint").arg(&cp).arg("-o").arg(&out), &[("paused at solve", "TERM")]);
    println!("{log}");
    assert_eq!(code, 143, "SIGTERM exits 143: {log}");
    assert!(log.contains("SIGTERM") && log.contains("interrupted during pass one") && log.contains("state.rrc"), "{log}");
    assert!(after.iter().all(|l| !l.starts_with("progress: render")), "stopped in pass one, before the render: {after:?}");
    assert!(cp.exists(), "the state is saved");
    assert_eq!(left_behind(&dir, &["out.exr", "out.png"]), Vec::<String>::new(), "no output, no hidden file");
    let (code, log) = finish(radray().arg("render").arg(&scene).args(slow).arg("--checkpoint").arg(&cp).arg("-o").arg(&out));
    assert_eq!(code, 0, "{log}");
    assert!(log.contains("resuming from the checkpoint"), "{log}");
    assert!(!cp.exists(), "a finished run removes its checkpoint");
    let whole = dir.join("whole.exr");
    let status = radray().arg("-q").arg("render").arg(&scene).args(slow).arg("-o").arg(&whole).status().unwrap();
    assert!(status.success());
    assert!(beauty(&out) == beauty(&whole), "the resumed run's image is the uninterrupted one's, bit for bit");
}

#[test]
fn sigint_in_pass_two_keeps_the_finished_solve_and_the_rerun_renders_it_without_solving() {
    let dir = common::scratch("signals_pass_two");
    let scene = common::repo_path("scenes/cornell.glb");
    // Many samples a pixel, every pixel sampled, so that the signal lands in the render.
    let slow = ["--quality", "draft", "--width", "48", "--spp", "2048", "--interpolate", "none"];
    let cp = dir.join("state.rrc");
    let out = dir.join("out.exr");
    let (code, log, after) = interrupt(radray().env("RADRAY_TEST_PAUSE", "render").arg("render").arg(&scene).args(slow).arg("--checkpoint").arg(&cp).arg("-o").arg(&out), &[("paused at render", "INT")]);
    println!("{log}");
    assert_eq!(code, 130, "SIGINT exits 130: {log}");
    assert!(log.contains("SIGINT") && log.contains("interrupted during pass two; no file was written; the finished solve is in"), "{log}");
    // It stopped after the rows under way, short of its end.
    let stopped = after.iter().find_map(|l| l.strip_prefix("progress: render stopped by a signal at ")).unwrap_or_else(|| panic!("{after:?}"));
    let (done, total) = stopped.split_once(" after").unwrap().0.split_once('/').unwrap();
    assert!(done.parse::<u64>().unwrap() < total.parse::<u64>().unwrap() && after.iter().all(|l| !l.contains(" done in ")), "{after:?}");
    assert_eq!(left_behind(&dir, &["out.exr", "out.png"]), Vec::<String>::new());
    assert!(cp.exists());
    let (code, log) = finish(radray().arg("render").arg(&scene).args(slow).arg("--checkpoint").arg(&cp).arg("-o").arg(&out));
    assert_eq!(code, 0, "{log}");
    assert!(log.contains("not solving again"), "{log}");
    assert!(!cp.exists());
    let whole = dir.join("whole.exr");
    assert!(radray().arg("-q").arg("render").arg(&scene).args(slow).arg("-o").arg(&whole).status().unwrap().success());
    assert!(beauty(&out) == beauty(&whole), "the image from the kept solve is the uninterrupted one's, bit for bit");

    // Without --checkpoint, Ctrl-C says what it stopped and that nothing was kept.
    let again = dir.join("again.exr");
    let (code, log, _) = interrupt(radray().env("RADRAY_TEST_PAUSE", "render").arg("render").arg(&scene).args(slow).arg("-o").arg(&again), &[("paused at render", "INT")]);
    assert_eq!(code, 130, "{log}");
    assert!(log.contains("SIGINT") && log.contains("interrupted during pass two") && log.contains("no file was written"), "{log}");
    assert_eq!(left_behind(&dir, &["again.exr", "again.png"]), Vec::<String>::new());
}

#[test]
fn a_second_signal_ends_the_run_at_once() {
    let dir = common::scratch("signals_twice");
    let scene = common::repo_path("scenes/cornell.glb");
    // Form factors at high quality: a phase with no point to stop at.
    let out = dir.join("out.exr");
    let (code, log, after) = interrupt(radray().arg("render").arg(&scene).args(["--quality", "high", "--width", "32"]).arg("-o").arg(&out), &[("progress: form factors 1", "TERM"), ("SIGTERM received", "TERM")]);
    println!("{log}");
    assert_eq!(code, 143, "{log}");
    assert!(log.contains("a second signal") && log.contains("ended at once"), "{log}");
    assert!(after.iter().all(|l| !l.contains("form factors done")), "ended inside the form factors, not after them: {after:?}");
    assert_eq!(left_behind(&dir, &["out.exr", "out.png"]), Vec::<String>::new());
}

/// Where the run has no point to stop at (form factors, the hierarchy's linking), it is ended
/// at once after the grace period (8 s; 0.2 s here, by `RADRAY_SIGNAL_GRACE`, so that it ends
/// inside the form factors).
#[test]
fn a_signal_where_the_run_cannot_stop_ends_it_after_the_grace_period() {
    let dir = common::scratch("signals_grace");
    let scene = common::repo_path("scenes/cornell.glb");
    let out = dir.join("out.exr");
    let (code, log, after) = interrupt(radray().env("RADRAY_SIGNAL_GRACE", "0.2").arg("render").arg(&scene).args(["--quality", "high", "--width", "32"]).arg("-o").arg(&out), &[("progress: form factors 1", "TERM")]);
    println!("{log}");
    assert_eq!(code, 143, "{log}");
    assert!(log.contains("no point to stop at within 0.2 s") && log.contains("ended at once"), "{log}");
    assert!(after.iter().all(|l| !l.contains("form factors done")), "ended inside the form factors, not after them: {after:?}");
    assert_eq!(left_behind(&dir, &["out.exr", "out.png"]), Vec::<String>::new());
}

/// A signal while the files are written: the run stops after the file under way and removes
/// every file of the frame it wrote, so no EXR stands without its previews, and none is hidden.
#[test]
fn a_signal_while_writing_leaves_no_file_of_the_frame() {
    let dir = common::scratch("signals_writing");
    let solution = dir.join("cornell.rrs");
    assert!(radray().arg("-q").arg("solve").arg(common::repo_path("scenes/cornell.glb")).args(["--quality", "draft", "-o"]).arg(&solution).status().unwrap().success());
    // The run waits after the frame's first file (the EXR) for the signal.
    let out = dir.join("big.exr");
    let (code, log, _) = interrupt(radray().env("RADRAY_TEST_PAUSE", "writing").arg("render").arg(common::repo_path("scenes/cornell.glb")).args(["--quality", "draft", "--width", "64", "--solution"]).arg(&solution).arg("-o").arg(&out), &[("paused at writing", "TERM")]);
    println!("{log}");
    assert_eq!(code, 143, "{log}");
    assert!(log.contains("interrupted during writing; the frame's files written so far were removed"), "{log}");
    assert_eq!(left_behind(&dir, &["big.exr", "big.png", "big.radiosity.png", "big.direct.png", "big.specular.png"]), Vec::<String>::new());
}
