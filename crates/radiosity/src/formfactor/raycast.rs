//! Ray-cast area-to-area form factors (Wallace, Elmquist & Haines 1989): stratified points on
//! the receiving element and, for each, a stratified grid of cells on the source patch with one
//! visibility ray to a jittered point in each cell.
//!
//! Each cell's unoccluded contribution is the point kernel `dA cos cos / (pi r^2)` where the cell
//! is small against its distance, and the cell's exact polygon form factor (the contour integral)
//! where it is not (pi r^2 < [`NEAR_FIELD`] dA). Wallace et al. bound the near field with a disc,
//! dA cos cos / (pi r^2 + dA), which stays finite but biases contact regions low (measured here:
//! 20% at the corners of a closed room); the exact cell removes that bias at the cost of a few
//! extra arithmetic operations for near cells only. As in their method, the source is also
//! sampled more finely where the receiver point is near it (up to [`MAX_SOURCE_SAMPLES`]^2 cells).

use glam::DVec3;

use super::{patch_polygon, point_polygon_form_factor, point_sampled_row, Context, Row, Shaft};
use radray_optics::Rng;

/// The most source cells per axis that nearness asks for.
pub const MAX_SOURCE_SAMPLES: u32 = 16;

/// Cells with pi r^2 below this many times their area use their exact form factor.
pub const NEAR_FIELD: f64 = 16.0;

pub(super) fn row(ctx: &Context, e: u32, patch_i: u32, shafts: &mut [Option<Shaft>]) -> Row {
    let mesh = ctx.mesh;
    let mut candidates = Vec::new();
    point_sampled_row(ctx, e, patch_i, shafts, |pair| pair.integrate(|p| {
        let (x, n, nj, j, k) = (p.x, p.pair.n, p.pair.nj, p.pair.j, p.k);
        let patch = &mesh.patches[j as usize];
        let poly = &mesh.polygons[patch.polygon as usize];
        let [u0, v0, u1, v1] = mesh.uv_rect(patch.polygon, patch.rect);
        ctx.point_candidates(p.pair.shaft, x, p.pair.corners, &mut candidates);
        let cells = source_samples_near(x, &patch.corners, patch.center, nj, ctx.settings.source_samples);
        let mut rng = Rng::new(crate::quadrature::element_seed(mesh, e), ((j as u64) << 8) ^ k as u64, 0x5EED_0002);
        let step = 1.0 / cells as f64;
        let mut f = 0.0;
        for cj in 0..cells {
            for ci in 0..cells {
                let (a0, b0) = (u0 + (u1 - u0) * ci as f64 * step, v0 + (v1 - v0) * cj as f64 * step);
                let (a1, b1) = (a0 + (u1 - u0) * step, b0 + (v1 - v0) * step);
                let (su, sv) = (a0 + (a1 - a0) * rng.next_f64(), b0 + (b1 - b0) * rng.next_f64());
                let mut y = poly.point(su, sv);
                let d = y - x;
                let (cx, cy) = (n.dot(d), -nj.dot(d));
                let area = poly.rect_area(a0, b0, a1, b1);
                let r2 = d.length_squared();
                let contribution = if std::f64::consts::PI * r2 < NEAR_FIELD * area {
                    // The exact form factor of the cell's part above x's horizon; its ray must aim
                    // at a point of that part (a ray behind x's plane would pass through x's own
                    // polygon and could escape a closed room).
                    let cell = [poly.point(a0, b0), poly.point(a1, b0), poly.point(a1, b1), poly.point(a0, b1)];
                    match visible_point(x, n, nj, y, &cell) {
                        Some(q) => {
                            y = q;
                            point_polygon_form_factor(x, n, &patch_polygon(&cell))
                        }
                        None => 0.0,
                    }
                } else if cx > 0.0 && cy > 0.0 {
                    cx * cy / (std::f64::consts::PI * r2 * r2) * area
                } else {
                    0.0
                };
                if contribution > 0.0 {
                    f += contribution * if candidates.is_empty() { 1.0 } else { ctx.visibility(p.pair.shaft, &candidates, x, y) };
                }
            }
        }
        f
    }))
}

/// Source cells per axis for a receiver at `x`: the base count, or enough that the spacing is
/// at most half the distance from `x` to the patch.
fn source_samples_near(x: DVec3, corners: &[DVec3; 4], center: DVec3, normal: DVec3, base: u32) -> u32 {
    let size = corners.iter().map(|c| (*c - center).length()).fold(0.0, f64::max) * 2.0;
    let distance = normal.dot(x - center).abs().max((x - center).length() - 0.5 * size);
    if distance <= 0.0 {
        return MAX_SOURCE_SAMPLES.max(base);
    }
    ((2.0 * size / distance).ceil() as u32).clamp(base, MAX_SOURCE_SAMPLES.max(base))
}

/// A point of `cell` in front of both `x`'s plane and the cell's own: the jittered sample `y` if it
/// is, else the first of the cell's centre and quarter points that is.
fn visible_point(x: DVec3, n: DVec3, nj: DVec3, y: DVec3, cell: &[DVec3; 4]) -> Option<DVec3> {
    let ok = |p: DVec3| n.dot(p - x) > 0.0 && nj.dot(x - p) > 0.0;
    if ok(y) {
        return Some(y);
    }
    let at = |s: f64, t: f64| (cell[0] * (1.0 - s) + cell[1] * s) * (1.0 - t) + (cell[3] * (1.0 - s) + cell[2] * s) * t;
    [(0.5, 0.5), (0.25, 0.25), (0.75, 0.25), (0.75, 0.75), (0.25, 0.75)].into_iter().map(|(s, t)| at(s, t)).find(|p| ok(*p))
}
