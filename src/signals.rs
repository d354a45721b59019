//! SIGINT (Ctrl-C) and SIGTERM (what `timeout`, schedulers and `kill` send): a run ends cleanly
//! at any stage, with exit code 130 or 143.
//!
//! The first signal asks the run to stop ([`requested`]): the solver stops after its sweep
//! (saving its state first with `--checkpoint`), the render after its rows, the writing after
//! its file, and the run exits through its normal error path, removing what it wrote of an
//! unfinished frame. A phase with no such point (form factors, linking) cannot be stopped
//! there; so [`GRACE`] after the signal, or at a second signal, the run is ended at once: the
//! files being written are removed ([`radray_image::remove_pending`]) and the process exits
//! with the signal's code. With `--checkpoint`, the last checkpoint written (every
//! `--checkpoint-interval` during the solver's sweeps) is then what a rerun resumes from.
//! `info`, `compare` and `study` have nothing to stop at or save, and end at once.

use std::sync::atomic::{AtomicI32, Ordering};
use std::time::Duration;

use signal_hook::consts::{SIGINT, SIGTERM};

/// How long a run may take to reach a point where it stops cleanly, before it is ended at once.
/// Schedulers wait about 30 s after SIGTERM before they kill.
pub const GRACE: Duration = Duration::from_secs(8);

/// [`GRACE`], or `RADRAY_SIGNAL_GRACE` seconds (for tests of the path that ends a run at once).
pub fn grace() -> Duration {
    std::env::var("RADRAY_SIGNAL_GRACE").ok().and_then(|v| v.parse::<f64>().ok()).filter(|s| s.is_finite() && *s >= 0.0).map_or(GRACE, Duration::from_secs_f64)
}

/// `RADRAY_TEST_PAUSE=STAGE`: where the run reaches STAGE (`solve`: a solver sweep; a progress
/// phase by its name, such as `render`; `writing`: after the frame's first file), it says so
/// on stderr and waits there until a signal comes, so that a test's signal lands in that stage
/// every time, however fast or loaded the machine. Every thread that reaches the stage waits.
pub fn pause_for_test(stage: &str) {
    static SAID: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);
    if test_pause() != Some(stage) {
        return;
    }
    if requested().is_none() && !SAID.swap(true, Ordering::SeqCst) {
        eprintln!("radray: paused at {stage} (RADRAY_TEST_PAUSE) until a signal");
    }
    while requested().is_none() {
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// The stage `RADRAY_TEST_PAUSE` names, read once; `None` in every run but a test's.
pub fn test_pause() -> Option<&'static str> {
    static STAGE: std::sync::OnceLock<Option<String>> = std::sync::OnceLock::new();
    STAGE.get_or_init(|| std::env::var("RADRAY_TEST_PAUSE").ok()).as_deref()
}

/// The signal received, or 0.
static SIGNAL: AtomicI32 = AtomicI32::new(0);

/// A signal that asked the run to stop.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Signal(i32);

impl Signal {
    /// The shell's convention: 128 plus the signal's number.
    pub fn exit_code(self) -> u8 {
        (128 + self.0) as u8
    }

    pub fn name(self) -> &'static str {
        match self.0 {
            SIGINT => "SIGINT",
            SIGTERM => "SIGTERM",
            _ => "a signal",
        }
    }
}

/// The signal that asked the run to stop, if one has.
pub fn requested() -> Option<Signal> {
    match SIGNAL.load(Ordering::SeqCst) {
        0 => None,
        s => Some(Signal(s)),
    }
}

/// Handles SIGINT and SIGTERM for the rest of the process, on a thread of its own (so what it
/// does is not limited to what a signal handler may do): the run is asked to stop, and ended
/// at once `grace` later (at once for zero).
pub fn install(grace: Duration) -> std::io::Result<()> {
    let mut signals = signal_hook::iterator::Signals::new([SIGINT, SIGTERM])?;
    std::thread::Builder::new().name("signals".into()).spawn(move || {
        for s in signals.forever() {
            let signal = Signal(s);
            if SIGNAL.compare_exchange(0, s, Ordering::SeqCst, Ordering::SeqCst).is_err() {
                end_now(signal, "a second signal");
            }
            if grace.is_zero() {
                end_now(signal, "nothing to save");
            }
            eprintln!("radray: {} received: stopping at the next safe point (a second signal ends the run at once)", signal.name());
            std::thread::spawn(move || {
                std::thread::sleep(grace);
                end_now(signal, &format!("no point to stop at within {:.1} s: the last checkpoint, if any, is what a rerun resumes from", grace.as_secs_f64()));
            });
        }
    })?;
    Ok(())
}

/// Ends the process with the signal's code, removing the files being written.
fn end_now(signal: Signal, why: &str) -> ! {
    let removed = radray_image::remove_pending();
    let files = if removed > 0 { format!("; {removed} unfinished file(s) removed") } else { String::new() };
    eprintln!("radray: {} ({why}): ended at once{files}", signal.name());
    std::process::exit(signal.exit_code() as i32)
}
