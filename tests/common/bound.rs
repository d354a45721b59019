//! Bounds set from what is measured, in one place, so that a regression shows.
//!
//! A bound on an error is the figure measured when the bound was set, times one plus a stated
//! margin (what a different machine, thread count or compiler may move it by; 0.25 unless a
//! test says why it needs more), plus the oracle's own noise where the oracle is drawn afresh
//! each run (a Monte Carlo estimate: its standard deviation). Against an exact or analytic
//! oracle, or a committed reference image (the same pixels every run, so its noise is already
//! in the measured figure), the noise is 0. With the margin at most 0.5 and the noise under
//! half the figure, a change that doubles an error fails.
//!
//! Every check prints one line, `bound: LABEL today T, measured M, bound B (T/M)`, whether it
//! passes or not: `scripts/bounds.sh` runs the suite and lists them, so that a bound whose
//! figure has since fallen far below it (a stale, loose bound) or risen near it shows.
//!
//! Used by the root package's tests (`mod common`) and, by `#[path]`, by the crates' tests.

#![allow(dead_code)]

/// The margin most bounds take: a quarter of the measured figure.
pub const MARGIN: f64 = 0.25;

/// The bound for an error measured at `measured` against an oracle with `noise` of its own.
pub fn of(measured: f64, noise: f64, margin: f64) -> f64 {
    assert!(measured >= 0.0 && noise >= 0.0 && (0.0..=0.5).contains(&margin), "a bound is set from a measured figure and a noise, both at least 0, and a margin of at most 0.5 (so that a doubled error fails)");
    measured * (1.0 + margin) + noise
}

/// Asserts that the error `today` is within the bound set from `measured`, `noise` and
/// `margin` ([`of`]), printing the line `scripts/bounds.sh` collects.
pub fn check(label: &str, today: f64, measured: f64, noise: f64, margin: f64) {
    let bound = of(measured, noise, margin);
    report(label, today, measured, bound);
    assert!(today.is_finite() && today <= bound, "{label}: {today:.4e} exceeds its bound {bound:.4e} (set from {measured:.4e} measured, noise {noise:.1e}, margin {margin})");
}

/// Prints the line `scripts/bounds.sh` collects, for a test that judges the figure itself.
pub fn report(label: &str, today: f64, measured: f64, bound: f64) {
    let ratio = if measured > 0.0 { today / measured } else { f64::NAN };
    println!("bound: {label}: today {today:.4e}, measured {measured:.4e}, bound {bound:.4e} ({ratio:.2} of measured)");
}

/// [`check`] with no noise (an exact or analytic oracle) and the usual [`MARGIN`].
pub fn exact(label: &str, today: f64, measured: f64) {
    check(label, today, measured, 0.0, MARGIN);
}

/// [`check`] of a figure that should be at least `measured` (a share kept, a mean that should
/// reach a value): the shortfall `target - today` is bounded as an error, from the measured
/// shortfall `target - measured`.
pub fn at_least(label: &str, today: f64, target: f64, measured: f64, noise: f64) {
    check(label, target - today, target - measured, noise, MARGIN);
}
