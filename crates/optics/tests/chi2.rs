//! Chi-square goodness-of-fit tests of the direction samplers against their densities, as
//! Mitsuba's `chi2.py` and pbrt's `Chi2Test` do: directions are binned over (cos theta, phi)
//! about an axis, each bin's expected count is the density integrated over it numerically, and
//! the Pearson statistic must not be improbably large (p >= 1e-3). A sampler with the wrong
//! density (a negative control below) is rejected.

use std::f64::consts::PI;

use glam::{DVec3, Vec3};
use radray_optics::sampling::{cone_direction, cosine_hemisphere, frame, uniform_cone};
use radray_optics::{ggx_pdf, sample_ggx, Rng};

/// Bins of directions about `axis`: `nt` equal steps of cos theta over [`cos_min`, 1] and `np`
/// of phi, plus one bin for everything outside (or no sample at all).
struct Histogram {
    axis: DVec3,
    frame: (DVec3, DVec3),
    cos_min: f64,
    nt: usize,
    np: usize,
}

impl Histogram {
    fn new(axis: DVec3, cos_min: f64, nt: usize, np: usize) -> Histogram {
        let (t, b) = frame(axis.as_vec3());
        Histogram { axis, frame: (t.as_dvec3(), b.as_dvec3()), cos_min, nt, np }
    }

    fn direction(&self, cos_t: f64, phi: f64) -> DVec3 {
        let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
        self.axis * cos_t + (self.frame.0 * phi.cos() + self.frame.1 * phi.sin()) * sin_t
    }

    /// The bin of `d` (the last one: outside the binned range).
    fn bin(&self, d: Option<DVec3>) -> usize {
        let outside = self.nt * self.np;
        let Some(d) = d else { return outside };
        let d = d.normalize();
        let c = d.dot(self.axis);
        if c < self.cos_min {
            return outside;
        }
        let phi = d.dot(self.frame.1).atan2(d.dot(self.frame.0)).rem_euclid(2.0 * PI);
        let it = (((c - self.cos_min) / (1.0 - self.cos_min)) * self.nt as f64).floor().min(self.nt as f64 - 1.0) as usize;
        let ip = ((phi / (2.0 * PI)) * self.np as f64).floor().min(self.np as f64 - 1.0) as usize;
        it * self.np + ip
    }

    /// Expected shares of each bin under `pdf` (per unit solid angle), by 12x12 midpoint
    /// quadrature in (cos theta, phi), where the solid-angle measure is d(cos theta) d(phi).
    fn expected(&self, pdf: &dyn Fn(DVec3) -> f64) -> Vec<f64> {
        let (dc, dp) = ((1.0 - self.cos_min) / self.nt as f64, 2.0 * PI / self.np as f64);
        let sub = 12;
        let mut shares = Vec::with_capacity(self.nt * self.np + 1);
        for it in 0..self.nt {
            for ip in 0..self.np {
                let mut sum = 0.0;
                for a in 0..sub {
                    for b in 0..sub {
                        let c = self.cos_min + (it as f64 + (a as f64 + 0.5) / sub as f64) * dc;
                        let phi = (ip as f64 + (b as f64 + 0.5) / sub as f64) * dp;
                        sum += pdf(self.direction(c, phi));
                    }
                }
                shares.push(sum * dc * dp / (sub * sub) as f64);
            }
        }
        let inside: f64 = shares.iter().sum();
        shares.push((1.0 - inside).max(0.0));
        shares
    }
}

/// The p-value of Pearson's statistic for `samples` draws binned by `hist` against `pdf`;
/// bins expecting fewer than 5 are pooled.
fn chi2_p_value(hist: &Histogram, samples: usize, mut draw: impl FnMut(&mut Rng) -> Option<DVec3>, pdf: &dyn Fn(DVec3) -> f64) -> f64 {
    let mut rng = Rng::new(0xC412, 7, 0x5EED_C412);
    let mut observed = vec![0.0f64; hist.nt * hist.np + 1];
    for _ in 0..samples {
        observed[hist.bin(draw(&mut rng))] += 1.0;
    }
    let expected: Vec<f64> = hist.expected(pdf).into_iter().map(|s| s * samples as f64).collect();
    let (mut stat, mut dof) = (0.0, 0usize);
    let (mut pooled_o, mut pooled_e) = (0.0, 0.0);
    for (o, e) in observed.iter().zip(&expected) {
        if *e < 5.0 {
            pooled_o += o;
            pooled_e += e;
        } else {
            stat += (o - e) * (o - e) / e;
            dof += 1;
        }
    }
    if pooled_e >= 5.0 {
        stat += (pooled_o - pooled_e) * (pooled_o - pooled_e) / pooled_e;
        dof += 1;
    } else if pooled_o > 20.0 {
        // Many samples where the density says almost none: as improbable as it gets.
        return 0.0;
    }
    upper_tail(stat, dof.saturating_sub(1).max(1) as f64)
}

/// P(X >= x) for X chi-square with `k` degrees of freedom: the regularised upper incomplete
/// gamma Q(k/2, x/2), by its series below a + 1 and its continued fraction above (Lentz).
fn upper_tail(x: f64, k: f64) -> f64 {
    let (a, x) = (k / 2.0, x / 2.0);
    if x <= 0.0 {
        return 1.0;
    }
    let ln_gamma_a = ln_gamma(a);
    if x < a + 1.0 {
        let (mut term, mut sum, mut n) = (1.0 / a, 1.0 / a, a);
        for _ in 0..10_000 {
            n += 1.0;
            term *= x / n;
            sum += term;
            if term.abs() < sum.abs() * 1e-15 {
                break;
            }
        }
        1.0 - sum * (-x + a * x.ln() - ln_gamma_a).exp()
    } else {
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..10_000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            d = if d.abs() < tiny { tiny } else { d };
            c = b + an / c;
            c = if c.abs() < tiny { tiny } else { c };
            d = 1.0 / d;
            let delta = d * c;
            h *= delta;
            if (delta - 1.0).abs() < 1e-15 {
                break;
            }
        }
        (-x + a * x.ln() - ln_gamma_a).exp() * h
    }
}

/// ln Gamma(x) for x > 0 (Lanczos, g = 7, n = 9).
fn ln_gamma(x: f64) -> f64 {
    const C: [f64; 9] = [0.999_999_999_999_809_9, 676.520_368_121_885_1, -1_259.139_216_722_402_8, 771.323_428_777_653_1, -176.615_029_162_140_6, 12.507_343_278_686_905, -0.138_571_095_265_720_12, 9.984_369_578_019_572e-6, 1.505_632_735_149_311_6e-7];
    if x < 0.5 {
        return (PI / (PI * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let t = x + 7.5;
    let s: f64 = C[1..].iter().enumerate().map(|(i, c)| c / (x + i as f64 + 1.0)).sum::<f64>() + C[0];
    0.5 * (2.0 * PI).ln() + (x + 0.5) * t.ln() - t + s.ln()
}

const SAMPLES: usize = 200_000;
const SIGNIFICANCE: f64 = 1e-3;

#[test]
fn the_upper_tail_matches_known_quantiles() {
    // Tabulated: the 0.95 quantile of chi-square with 10 dof is 18.307, of 100 dof 124.342.
    assert!((upper_tail(18.307, 10.0) - 0.05).abs() < 1e-4);
    assert!((upper_tail(124.342, 100.0) - 0.05).abs() < 1e-4);
    assert!((upper_tail(2.0, 2.0) - (-1.0f64).exp()).abs() < 1e-12);
}

#[test]
fn uniform_cone_matches_its_density() {
    let axis = DVec3::new(0.3, -0.2, 0.9).normalize();
    for cos_max in [0.2, 0.95, 0.999] {
        let hist = Histogram::new(axis, cos_max, 10, 16);
        let density = 1.0 / (2.0 * PI * (1.0 - cos_max));
        let pdf = |d: DVec3| if d.dot(axis) >= cos_max { density } else { 0.0 };
        let p = chi2_p_value(&hist, SAMPLES, |rng| Some(uniform_cone(axis, cos_max, rng.next_f64(), rng.next_f64())), &pdf);
        assert!(p >= SIGNIFICANCE, "cos_max {cos_max}: p = {p}");
    }
}

#[test]
fn the_frustum_cone_matches_its_density() {
    let axis = Vec3::new(-0.5, 0.1, 0.6).normalize();
    let half_angle = 0.2f32;
    let cos_max = (half_angle as f64).cos();
    let hist = Histogram::new(axis.as_dvec3(), cos_max, 8, 16);
    let density = 1.0 / (2.0 * PI * (1.0 - cos_max));
    // A sample's stratum is drawn at random, so together they are uniform in the cone.
    let mut k = 0;
    let p = chi2_p_value(
        &hist,
        SAMPLES,
        |rng| {
            k = (k + 1) % 8;
            Some(cone_direction(axis, half_angle, k, 8, rng.next_2d()).as_dvec3())
        },
        &|d: DVec3| if d.dot(axis.as_dvec3()) >= cos_max - 1e-6 { density } else { 0.0 },
    );
    assert!(p >= SIGNIFICANCE, "p = {p}");
}

#[test]
fn cosine_hemisphere_matches_its_density() {
    let axis = DVec3::new(0.0, 1.0, 0.0);
    let hist = Histogram::new(axis, 0.0, 12, 16);
    let pdf = |d: DVec3| d.dot(axis).max(0.0) / PI;
    let p = chi2_p_value(&hist, SAMPLES, |rng| Some(cosine_hemisphere(axis, rng.next_f64(), rng.next_f64())), &pdf);
    assert!(p >= SIGNIFICANCE, "p = {p}");
}

/// The density of GGX's visible-normal sampling (Heitz 2018), worked here in f64 from its
/// formulas rather than taken from radray_optics: the half vector m = (wo + wi)/|wo + wi| is
/// drawn with D_wo(m) = G1(wo) max(0, wo.m) D(m) / (wo.n), and the reflection's Jacobian is
/// 1 / (4 wo.m), so pdf(wi) = G1(wo) D(m) / (4 wo.n), with D(m) = a^2 / (pi ((n.m)^2 (a^2 - 1)
/// + 1)^2) and Smith's G1(v) = 2 / (1 + sqrt(1 + a^2 tan^2 theta_v)).
fn ggx_density(n: DVec3, wo: DVec3, wi: DVec3, alpha: f64) -> f64 {
    let (cos_o, cos_i) = (wo.dot(n), wi.dot(n));
    if cos_o <= 0.0 || cos_i <= 0.0 {
        return 0.0;
    }
    let m = (wo + wi).normalize();
    let a2 = alpha * alpha;
    let cm = m.dot(n);
    let d = a2 / (PI * (cm * cm * (a2 - 1.0) + 1.0).powi(2));
    let tan2 = (1.0 - cos_o * cos_o) / (cos_o * cos_o);
    let g1 = 2.0 / (1.0 + (1.0 + a2 * tan2).sqrt());
    g1 * d / (4.0 * cos_o)
}

#[test]
fn ggx_lobe_matches_its_density() {
    let n = Vec3::new(0.1, 0.9, -0.2).normalize();
    let (t, _) = frame(n);
    for (alpha, theta_o) in [(0.1f32, 30f32), (0.3, 60.0), (0.6, 10.0), (0.3, 85.0)] {
        let wo = (n * theta_o.to_radians().cos() + t * theta_o.to_radians().sin()).normalize();
        // Bins about the normal, so that the horizon, where the density drops to zero, is a
        // bin edge and the quadrature of each bin sees a smooth density.
        let hist = Histogram::new(n.as_dvec3(), 0.0, 24, 32);
        let pdf = |d: DVec3| ggx_density(n.as_dvec3(), wo.as_dvec3(), d.normalize(), alpha as f64);
        let p = chi2_p_value(&hist, SAMPLES, |rng| sample_ggx(n, wo, alpha, rng.next_2d()).map(|(d, _)| d.as_dvec3()), &pdf);
        assert!(p >= SIGNIFICANCE, "alpha {alpha}, theta_o {theta_o}: p = {p}");
        // And radray's own density, which weighs light sampled by direction against the lobe,
        // is that one (to f32 rounding), over a grid of directions above the surface.
        let (t, b) = frame(n);
        for (i, j) in (0..24).flat_map(|i| (0..32).map(move |j| (i, j))) {
            let (theta, phi) = ((i as f32 + 0.5) / 24.0 * std::f32::consts::FRAC_PI_2, (j as f32 + 0.5) / 32.0 * std::f32::consts::TAU);
            let wi = (n * theta.cos() + (t * phi.cos() + b * phi.sin()) * theta.sin()).normalize();
            let (ours, theirs) = (ggx_pdf(n, wo, wi, alpha) as f64, ggx_density(n.as_dvec3(), wo.as_dvec3(), wi.as_dvec3(), alpha as f64));
            assert!((ours - theirs).abs() <= 1e-4 * theirs.max(1e-3), "alpha {alpha}, theta_o {theta_o}, wi {wi}: ggx_pdf {ours} against {theirs}");
        }
    }
}

#[test]
fn a_sampler_with_the_wrong_density_is_rejected() {
    // Cosine-weighted directions judged against the uniform hemisphere: the test must fail.
    let axis = DVec3::Z;
    let hist = Histogram::new(axis, 0.0, 12, 16);
    let uniform = |d: DVec3| if d.dot(axis) >= 0.0 { 1.0 / (2.0 * PI) } else { 0.0 };
    let p = chi2_p_value(&hist, SAMPLES, |rng| Some(cosine_hemisphere(axis, rng.next_f64(), rng.next_f64())), &uniform);
    assert!(p < 1e-6, "p = {p}");
    // And a GGX lobe judged against a rougher lobe's density.
    let wo = Vec3::new(0.5, 0.0, 0.8).normalize();
    let hist = Histogram::new(DVec3::Z, 0.0, 24, 32);
    let p = chi2_p_value(&hist, SAMPLES, |rng| sample_ggx(Vec3::Z, wo, 0.3, rng.next_2d()).map(|(d, _)| d.as_dvec3()), &|d: DVec3| ggx_density(DVec3::Z, wo.as_dvec3(), d.normalize(), 0.36));
    assert!(p < 1e-6, "p = {p}");
}
