//! Checkpoints on disk for `--checkpoint FILE`, and stopping at a signal: the binary's side of
//! `radray_radiosity::Control`.

use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use anyhow::{bail, Result};

pub struct FileControl {
    path: Option<PathBuf>,
    interval: Duration,
    last: Mutex<Instant>,
    /// `RADRAY_TEST_STOP_AFTER=N`: behave as if SIGINT came after N solver sweeps. For tests of
    /// resuming, which need an interruption at a known point.
    stop_after: Option<usize>,
    /// `RADRAY_TEST_SWEEP_DELAY=SECONDS`: wait this long at each sweep, so that a signal a batch
    /// scheduler sends (farm/slurm/test-local-cluster.sh) lands in the solver of a small scene.
    /// A requeued job keeps its environment, so a pause until a signal (`RADRAY_TEST_PAUSE`)
    /// would hold the resumed run forever there; the cargo tests use the pause.
    sweep_delay: Option<Duration>,
    steps: AtomicUsize,
    error: Mutex<Option<String>>,
}

impl FileControl {
    pub fn new(path: Option<PathBuf>, interval_s: f64) -> Result<FileControl> {
        if !(interval_s.is_finite() && interval_s >= 0.0) {
            bail!("--checkpoint-interval {interval_s} must be zero or positive");
        }
        let stop_after = std::env::var("RADRAY_TEST_STOP_AFTER").ok().and_then(|v| v.parse().ok());
        let sweep_delay = std::env::var("RADRAY_TEST_SWEEP_DELAY").ok().and_then(|v| v.parse::<f64>().ok()).filter(|s| s.is_finite() && *s >= 0.0).map(Duration::from_secs_f64);
        Ok(FileControl { path, interval: Duration::from_secs_f64(interval_s), last: Mutex::new(Instant::now()), stop_after, sweep_delay, steps: AtomicUsize::new(0), error: Mutex::new(None) })
    }

    /// An error met while writing a checkpoint, reported once the solve returns.
    pub fn finish_error(&self) -> Result<()> {
        match self.error.lock().unwrap().take() {
            Some(e) => bail!(e),
            None => Ok(()),
        }
    }
}

impl radray_radiosity::Control for FileControl {
    fn stop_requested(&self) -> bool {
        let steps = self.steps.fetch_add(1, Ordering::SeqCst) + 1;
        if let Some(delay) = self.sweep_delay {
            std::thread::sleep(delay);
        }
        crate::signals::pause_for_test("solve");
        crate::signals::requested().is_some() || self.stop_after.is_some_and(|n| steps >= n)
    }

    fn checkpoint_due(&self) -> bool {
        self.path.is_some() && self.last.lock().unwrap().elapsed() >= self.interval
    }

    fn keeps_checkpoints(&self) -> bool {
        self.path.is_some()
    }

    fn checkpoint(&self, bytes: Vec<u8>) {
        let Some(path) = &self.path else { return };
        if let Err(e) = radray_image::atomic_write(path, |tmp| std::fs::write(tmp, &bytes)) {
            *self.error.lock().unwrap() = Some(format!("cannot write the checkpoint {}: {e}", path.display()));
        }
        *self.last.lock().unwrap() = Instant::now();
    }
}
