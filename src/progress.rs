//! Progress of long phases on standard error: a bar on a terminal; where stderr is not a
//! terminal (a log file, a batch scheduler's output), a line every few seconds with the phase,
//! the share done, the time elapsed and an estimate of what is left.

use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Lines in a log are this far apart at least (`RADRAY_LOG_INTERVAL`, seconds, sets it).
fn log_interval() -> Duration {
    std::env::var("RADRAY_LOG_INTERVAL").ok().and_then(|v| v.parse::<f64>().ok()).filter(|s| s.is_finite() && *s >= 0.0).map_or(Duration::from_secs(5), Duration::from_secs_f64)
}

pub struct Bar {
    bar: Mutex<Option<ProgressBar>>,
    log: Mutex<Option<LogLine>>,
    quiet: bool,
    terminal: bool,
    /// When the work this bar follows (a solve, a render) began: log lines say how long ago.
    began: Instant,
    /// The solve's refinement round under way and the last there may be.
    round: Mutex<Option<(u32, u32)>>,
    /// The phase under way (for `RADRAY_TEST_PAUSE`).
    phase: Mutex<String>,
}

/// The phase under way, as the log reports it.
struct LogLine {
    phase: String,
    total: u64,
    done: u64,
    started: Instant,
    last: Instant,
    interval: Duration,
}

impl LogLine {
    /// Whether a line is due, and marks it written.
    fn due(&mut self) -> bool {
        let now = Instant::now();
        let due = now - self.last >= self.interval;
        if due {
            self.last = now;
        }
        due
    }
}

impl Bar {
    pub fn new(quiet: bool) -> Bar {
        Bar { bar: Mutex::new(None), log: Mutex::new(None), quiet, terminal: std::io::stderr().is_terminal(), began: Instant::now(), round: Mutex::new(None), phase: Mutex::new(String::new()) }
    }

    /// A log line: the phase, what it has done, and, with a share done, what is left of it and
    /// of the whole solve: at most the rounds still possible, each taking as long as this one.
    fn line(&self, l: &LogLine, done: &str, share: Option<f64>) {
        let elapsed = l.started.elapsed().as_secs_f64();
        let round = *self.round.lock().unwrap();
        let left = match share.filter(|s| *s > 0.0) {
            Some(s) => {
                let s = s.min(1.0);
                let (phase_left, phase_total) = (elapsed * (1.0 - s) / s, elapsed / s);
                let whole = match round {
                    Some((r, last)) if last > r => format!(" (round {} of at most {}: at most about {:.0} s left in all)", r + 1, last + 1, phase_left + (last - r) as f64 * phase_total),
                    Some((r, last)) => format!(" (round {} of {})", r + 1, last + 1),
                    None => String::new(),
                };
                format!(" ({:.0}%), about {phase_left:.0} s left{whole}", 100.0 * s)
            }
            None => String::new(),
        };
        eprintln!("progress: {}{done}{left}; {:.0} s in this phase, {:.0} s in all", l.phase, elapsed, self.began.elapsed().as_secs_f64());
    }
}

impl radray_radiosity::Progress for Bar {
    fn cancelled(&self) -> bool {
        if crate::signals::test_pause().is_some() {
            let phase = self.phase.lock().unwrap().clone();
            crate::signals::pause_for_test(&phase);
        }
        crate::signals::requested().is_some()
    }

    fn round(&self, round: u32, last: u32) {
        *self.round.lock().unwrap() = Some((round, last));
    }

    fn start(&self, phase: &str, total: u64) {
        *self.phase.lock().unwrap() = phase.to_string();
        if self.quiet {
            return;
        }
        if !self.terminal {
            let now = Instant::now();
            *self.log.lock().unwrap() = Some(LogLine { phase: phase.to_string(), total, done: 0, started: now, last: now, interval: log_interval() });
            return;
        }
        let bar = ProgressBar::new(total);
        bar.set_style(ProgressStyle::with_template("{msg:>14} [{bar:40}] {pos}/{len} ({eta} left)").unwrap().progress_chars("=> "));
        bar.set_message(phase.to_string());
        *self.bar.lock().unwrap() = Some(bar);
    }

    fn advance(&self, n: u64) {
        if let Some(b) = self.bar.lock().unwrap().as_ref() {
            b.inc(n);
        }
        if let Some(l) = self.log.lock().unwrap().as_mut() {
            l.done += n;
            if l.due() && l.total > 0 {
                self.line(l, &format!(" {}/{}", l.done, l.total), Some(l.done as f64 / l.total as f64));
            }
        }
    }

    fn status(&self, what: &str) {
        self.status_share(what, f64::NAN);
    }

    fn status_share(&self, what: &str, share: f64) {
        if let Some(b) = self.bar.lock().unwrap().as_ref() {
            b.set_message(what.to_string());
            if share.is_finite() {
                b.set_length(1000);
                b.set_position((share.clamp(0.0, 1.0) * 1000.0) as u64);
            }
        }
        if let Some(l) = self.log.lock().unwrap().as_mut() {
            if l.due() {
                let guess = if share.is_finite() { ", by the pairs decided and those they may make" } else { ", the end not foreseeable yet" };
                self.line(l, &format!(": {what}{guess}"), share.is_finite().then_some(share));
            }
        }
    }

    fn finish(&self) {
        if let Some(b) = self.bar.lock().unwrap().take() {
            b.finish_and_clear();
        }
        if let Some(l) = self.log.lock().unwrap().take() {
            let elapsed = l.started.elapsed();
            if crate::signals::requested().is_some() {
                // A phase a signal stopped is not done: say how far it came.
                eprintln!("progress: {} stopped by a signal at {}/{} after {:.0} s", l.phase, l.done, l.total, elapsed.as_secs_f64());
            } else if elapsed >= l.interval {
                eprintln!("progress: {} done in {:.0} s", l.phase, elapsed.as_secs_f64());
            }
        }
    }
}
