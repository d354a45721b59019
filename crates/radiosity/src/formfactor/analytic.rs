//! Analytic point-to-polygon form factors: Lambert's contour integral (as used for radiosity by
//! Baum, Rushmeier & Winget 1989), F = 1/(2 pi) * sum_i gamma_i n . (r_i x r_i+1)/|r_i x r_i+1|,
//! exact for an unoccluded polygon, with the polygon first clipped to the receiver's hemisphere.
//! Where the pair's shaft holds a possible occluder, it is scaled by the kernel-weighted
//! fraction of visibility rays that get through.

use glam::DVec3;

use super::{point_sampled_row, Context, Row, Shaft};
use crate::quadrature::{element_seed, kernel, source_points_into};

/// The exact form factor from a differential area at `x` with unit normal `n` to the polygon
/// `poly` (planar, convex, any winding), ignoring occlusion. Parts behind `x`'s tangent plane are
/// clipped away, so the result is in [0, 1].
pub fn point_polygon_form_factor(x: DVec3, n: DVec3, poly: &[DVec3]) -> f64 {
    // Patches have at most four corners: clip into a stack buffer (this runs millions of times).
    const STACK: usize = 8;
    if poly.len() <= STACK {
        let mut buf = [DVec3::ZERO; 2 * STACK];
        let len = clip_to_hemisphere(x, n, poly, &mut buf);
        contour_integral(x, n, &buf[..len])
    } else {
        let mut buf = vec![DVec3::ZERO; 2 * poly.len()];
        let len = clip_to_hemisphere(x, n, poly, &mut buf);
        contour_integral(x, n, &buf[..len])
    }
}

/// Clips `poly` to n . (p - x) >= 0 (Sutherland-Hodgman against one plane) into `out` (room for
/// twice the corners); returns the clipped corner count.
pub(crate) fn clip_to_hemisphere(x: DVec3, n: DVec3, poly: &[DVec3], out: &mut [DVec3]) -> usize {
    let mut len = 0;
    for i in 0..poly.len() {
        let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
        let (ha, hb) = (n.dot(a - x), n.dot(b - x));
        if ha >= 0.0 {
            out[len] = a;
            len += 1;
        }
        if (ha >= 0.0) != (hb >= 0.0) {
            out[len] = a + (b - a) * (ha / (ha - hb));
            len += 1;
        }
    }
    len
}

/// `atan2(y, x)` for `y >= 0`, in [0, pi]: the angle between two edges of the contour integral.
///
/// Cephes' `atan` (Moshier: range reduction to |t| <= tan(pi/8)-ish, then a 4/5 rational
/// approximation), to within 2 ulp of libm's `atan2`, which took a fifth of the form factors' time.
#[inline]
pub fn angle(y: f64, x: f64) -> f64 {
    use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};
    const P: [f64; 5] = [-8.750608600031904122785e-1, -1.615753718733365076637e1, -7.500855792314704667340e1, -1.228866684490136173410e2, -6.485021904942025371773e1];
    const Q: [f64; 5] = [2.485846490142306297962e1, 1.650270098316988542046e2, 4.328810604912902668951e2, 4.853903996359136964868e2, 1.945506571482613964425e2];
    const T3P8: f64 = 2.414_213_562_373_095; // tan(3 pi / 8)
    const MOREBITS: f64 = 6.123233995736765886130e-17; // pi/2 - FRAC_PI_2 in double
    let ratio = y / x.abs();
    let (base, t, extra) = if ratio > T3P8 {
        (FRAC_PI_2, -1.0 / ratio, MOREBITS)
    } else if ratio <= 0.66 {
        (0.0, ratio, 0.0)
    } else {
        (FRAC_PI_4, (ratio - 1.0) / (ratio + 1.0), 0.5 * MOREBITS)
    };
    let z = t * t;
    let p = (((P[0] * z + P[1]) * z + P[2]) * z + P[3]) * z + P[4];
    let q = ((((z + Q[0]) * z + Q[1]) * z + Q[2]) * z + Q[3]) * z + Q[4];
    let a = base + (t * (z * p / q) + t + extra);
    if x < 0.0 {
        PI - a
    } else {
        a
    }
}

/// Lambert's sum over the edges of a polygon wholly in front of `x`.
fn contour_integral(x: DVec3, n: DVec3, poly: &[DVec3]) -> f64 {
    if poly.len() < 3 {
        return 0.0;
    }
    let mut sum = 0.0;
    for i in 0..poly.len() {
        let ra = poly[i] - x;
        let rb = poly[(i + 1) % poly.len()] - x;
        let c = ra.cross(rb);
        let cl = c.length();
        if cl <= 1e-300 {
            continue;
        }
        sum += n.dot(c) / cl * angle(cl, ra.dot(rb));
    }
    (sum.abs() / (2.0 * std::f64::consts::PI)).min(1.0)
}

/// Element-to-patch pairs at least this many element diameters apart (centroid to the patch's
/// bounding sphere) integrate the unoccluded form factor at the element's centroid alone.
///
/// Over a far element the point form factor is smooth: the one-point centroid rule's error is
/// second order in diameter / distance, against the first-order scatter of a 2x2 jittered rule.
/// The visibility, which is not smooth, is still sampled at every receiver point. This saves
/// three of four contour integrals on most pairs.
pub const FAR_RATIO: f64 = 6.0;

/// The analytic row of element `e`.
///
/// Near patches are integrated at every receiver point, far ones at the centroid (see
/// [`FAR_RATIO`]). Mixing the two rules would break closure, which each rule alone keeps exactly
/// (a point's form factors to a closed room sum to 1): so the far patches are scaled to take
/// what the near ones leave of the hemisphere. Their total becomes
/// `sum_far F_c - sum_near (mean_k F_k - F_c)`, and a closed room's unoccluded row sums to 1
/// again to rounding, whatever the mix.
pub(super) fn row(ctx: &Context, e: u32, patch_i: u32, shafts: &mut [Option<Shaft>]) -> Row {
    let (mut candidates, mut points) = (Vec::new(), Vec::new());
    let mut far = Vec::new();
    let (mut far_sum, mut defect) = (0.0f64, 0.0f64);
    let seed = element_seed(ctx.mesh, e);
    let mut row = point_sampled_row(ctx, e, patch_i, shafts, |pair| {
        let mut visible_at = |p: &super::PointToPatch| {
            ctx.point_candidates(p.pair.shaft, p.x, p.pair.corners, &mut candidates);
            if candidates.is_empty() {
                1.0
            } else {
                visible_fraction(ctx, p.pair.shaft, &candidates, p.x, p.pair.n, p.pair.j, p.pair.nj, seed, p.k, &mut points)
            }
        };
        let patch = &ctx.mesh.patches[pair.j as usize];
        let patch_radius = patch.corners.iter().map(|c| (*c - patch.center).length()).fold(0.0, f64::max);
        let distance = (pair.centroid - patch.center).length() - patch_radius;
        let at_centroid = point_polygon_form_factor(pair.centroid, pair.n, pair.corners);
        if distance >= FAR_RATIO * 2.0 * pair.radius {
            if at_centroid <= 0.0 {
                return 0.0;
            }
            far.push(pair.j);
            far_sum += at_centroid;
            let visible = if pair.shaft.candidates.is_empty() { 1.0 } else { pair.integrate(&mut visible_at) };
            return at_centroid * visible;
        }
        let mut unoccluded = 0.0;
        let f = pair.integrate(|p| {
            let fa = point_polygon_form_factor(p.x, p.pair.n, p.pair.corners);
            if fa <= 0.0 {
                return 0.0;
            }
            unoccluded += pair.recv[p.k as usize].1 * fa;
            fa * visible_at(p)
        });
        defect += unoccluded - at_centroid;
        f
    });
    if far_sum > 0.0 && defect != 0.0 {
        let scale = (1.0 - defect / far_sum).max(0.0);
        for entry in row.iter_mut() {
            if far.binary_search(&entry.0).is_ok() {
                entry.1 = (entry.1 as f64 * scale) as f32;
            }
        }
    }
    row
}

/// Source points per axis, at least, for each receiver point's visibility of an emitter's patch.
pub const EMITTER_SOURCE_SAMPLES: u32 = 4;

/// The kernel-weighted share of visibility rays from `x` that reach patch `j` unblocked (panes
/// passing T'(theta) of each).
///
/// Rays go only to points in front of both planes: a ray to a point behind `x`'s tangent plane
/// would pass through `x`'s own polygon (never an occluder of itself) and could escape a closed
/// room. Where no base sample lies in front (only a sliver of the patch is above the horizon), a
/// finer grid is tried; if that finds none either, the sliver counts as unseen, a bias of at
/// most that sliver's tiny form factor and never a leak.
#[allow(clippy::too_many_arguments)]
fn visible_fraction(ctx: &Context, shaft: &Shaft, candidates: &[u32], x: DVec3, n: DVec3, j: u32, nj: DVec3, seed: u64, k: u32, points: &mut Vec<(DVec3, f64)>) -> f64 {
    // An emitter's patch is sampled more finely: its light is most of what reaches a receiver,
    // and four rays a pair left the floor's penumbrae 15% apart between seeds, which the walls
    // saw again through a glass sphere; emitters are a few patches of a room, so this costs
    // little.
    let emits = ctx.mesh.polygons[ctx.mesh.patches[j as usize].polygon as usize].emission.max_element() > 0.0;
    let base = if emits { ctx.settings.source_samples.max(EMITTER_SOURCE_SAMPLES) } else { ctx.settings.source_samples };
    for (samples, receivers) in [(base, ctx.settings.receiver_samples), (8.max(base * 2), 1)] {
        let (mut seen, mut total) = (0.0, 0.0);
        source_points_into(ctx.mesh, j, samples, receivers, seed, k, points);
        for &(y, area) in points.iter() {
            let weight = kernel(x, n, y, nj).0 * area;
            if weight <= 0.0 {
                continue;
            }
            total += weight;
            seen += weight * ctx.visibility(shaft, candidates, x, y);
        }
        if total > 0.0 {
            return seen / total;
        }
    }
    0.0
}

#[cfg(test)]
mod tests {
    use super::angle;

    #[test]
    fn angle_matches_libm_atan2_to_a_few_ulp() {
        let mut rng = radray_optics::Rng::new(7, 0, 0);
        let mut worst = 0.0f64;
        let mut check = |y: f64, x: f64| {
            let (fast, exact) = (angle(y, x), y.atan2(x));
            worst = worst.max((fast - exact).abs() / exact.abs().max(f64::MIN_POSITIVE));
        };
        for _ in 0..200_000 {
            // Magnitudes over many decades, both signs of x: every branch of the reduction.
            let y = rng.next_f64() * 10f64.powf(rng.next_f64() * 16.0 - 8.0);
            let x = (rng.next_f64() - 0.5) * 10f64.powf(rng.next_f64() * 16.0 - 8.0);
            check(y, x);
        }
        for (y, x) in [(1.0, 0.0), (1.0, -0.0), (0.0, 1.0), (0.0, -1.0), (1.0, 1.0), (1.0, -1.0), (1e-300, 1.0), (1.0, 1e-300), (2.414213562373095, 1.0), (0.66, 1.0)] {
            check(y, x);
        }
        println!("worst relative difference from atan2: {worst:.2e}");
        assert!(worst < 1e-15, "worst {worst}");
    }
}
