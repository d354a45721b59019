//! Analytic point-to-polygon form factors: Lambert's contour integral (as used for radiosity by
//! Baum, Rushmeier & Winget 1989), F = 1/(2 pi) * sum_i gamma_i n . (r_i x r_i+1)/|r_i x r_i+1|,
//! exact for an unoccluded polygon, with the polygon first clipped to the receiver's hemisphere.
//! Where the pair's shaft holds a possible occluder, it is scaled by the kernel-weighted
//! fraction of visibility rays that get through.

use glam::DVec3;

use super::{facing, kernel, patch_polygon, receiver_points, shaft_for, source_points, sparse, Context, Row, Shaft, SALT_RECEIVER};

/// The exact form factor from a differential area at `x` with unit normal `n` to the polygon
/// `poly` (planar, convex, any winding), ignoring occlusion. Parts behind `x`'s tangent plane are
/// clipped away, so the result is in [0, 1].
pub fn point_polygon_form_factor(x: DVec3, n: DVec3, poly: &[DVec3]) -> f64 {
    // Clip to n . (p - x) >= 0 (Sutherland-Hodgman against one plane).
    let mut clipped: Vec<DVec3> = Vec::with_capacity(poly.len() + 2);
    let h: Vec<f64> = poly.iter().map(|p| n.dot(*p - x)).collect();
    for i in 0..poly.len() {
        let k = (i + 1) % poly.len();
        let (a, b, ha, hb) = (poly[i], poly[k], h[i], h[k]);
        if ha >= 0.0 {
            clipped.push(a);
        }
        if (ha >= 0.0) != (hb >= 0.0) {
            let s = ha / (ha - hb);
            clipped.push(a + (b - a) * s);
        }
    }
    if clipped.len() < 3 {
        return 0.0;
    }
    let mut sum = 0.0;
    for i in 0..clipped.len() {
        let ra = clipped[i] - x;
        let rb = clipped[(i + 1) % clipped.len()] - x;
        let c = ra.cross(rb);
        let cl = c.length();
        if cl <= 1e-300 {
            continue;
        }
        let angle = cl.atan2(ra.dot(rb));
        sum += n.dot(c) / cl * angle;
    }
    (sum.abs() / (2.0 * std::f64::consts::PI)).min(1.0)
}

pub(super) fn row(ctx: &Context, e: u32, patch_i: u32, shafts: &mut [Option<Shaft>]) -> Row {
    let mesh = ctx.mesh;
    let el = &mesh.elements[e as usize];
    let n = mesh.polygons[el.polygon as usize].normal;
    let ce = mesh.rect_corners(el.polygon, el.rect);
    let recv = receiver_points(mesh, e, ctx.settings.receiver_samples, SALT_RECEIVER);
    let mut acc = Vec::new();
    let mut scratch = Vec::new();
    for j in 0..mesh.patches.len() as u32 {
        if !facing(mesh, e, &ce, j) {
            continue;
        }
        let patch = &mesh.patches[j as usize];
        let nj = mesh.polygons[patch.polygon as usize].normal;
        let corners = patch_polygon(&patch.corners);
        let shaft = shaft_for(ctx, shafts, patch_i, j);
        let mut f = 0.0;
        for (k, &(x, w)) in recv.iter().enumerate() {
            let fa = point_polygon_form_factor(x, n, &corners);
            if fa <= 0.0 {
                continue;
            }
            ctx.point_candidates(shaft, x, &corners, &mut scratch);
            let visible = if scratch.is_empty() { 1.0 } else { visible_fraction(ctx, &scratch, x, n, j, nj, e, k as u32) };
            f += w * fa * visible;
        }
        acc.push((j, f));
    }
    sparse(&acc)
}

/// The kernel-weighted share of visibility rays from `x` that reach patch `j` unblocked.
///
/// Rays go only to points in front of both planes: a ray to a point behind `x`'s tangent plane
/// would pass through `x`'s own polygon (never an occluder of itself) and could escape a closed
/// room. Where no base sample lies in front (only a sliver of the patch is above the horizon), a
/// finer grid is tried; if that finds none either, the sliver counts as unseen, a bias of at
/// most that sliver's tiny form factor and never a leak.
#[allow(clippy::too_many_arguments)]
fn visible_fraction(ctx: &Context, candidates: &[u32], x: DVec3, n: DVec3, j: u32, nj: DVec3, e: u32, k: u32) -> f64 {
    for samples in [ctx.settings.source_samples, 8.max(ctx.settings.source_samples * 2)] {
        let (mut seen, mut total) = (0.0, 0.0);
        for (y, area) in source_points(ctx.mesh, j, samples, e, k) {
            let weight = kernel(x, n, y, nj).0 * area;
            if weight <= 0.0 {
                continue;
            }
            total += weight;
            if !ctx.occluded(candidates, x, y) {
                seen += weight;
            }
        }
        if total > 0.0 {
            return seen / total;
        }
    }
    0.0
}
