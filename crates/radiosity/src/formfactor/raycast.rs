//! Ray-cast area-to-area form factors (Wallace, Elmquist & Haines 1989): stratified points on
//! the receiving element and on the source patch, one visibility ray per pair, each sample's
//! area dA treated as a disc so that its contribution dA cos cos / (pi r^2 + dA) stays below 1
//! when the two points nearly touch. As in Wallace et al., the source is sampled more finely
//! where the receiver point is near it compared with its size, so that each sample's dA stays
//! small against r^2 (up to [`MAX_SOURCE_SAMPLES`]^2 points).

use glam::DVec3;

use super::{facing, kernel, receiver_points, shaft_for, source_points, sparse, Context, Row, Shaft, SALT_RECEIVER};

pub(super) fn row(ctx: &Context, e: u32, patch_i: u32, shafts: &mut [Option<Shaft>]) -> Row {
    let mesh = ctx.mesh;
    let el = &mesh.elements[e as usize];
    let n = mesh.polygons[el.polygon as usize].normal;
    let ce = mesh.rect_corners(el.polygon, el.rect);
    let recv = receiver_points(mesh, e, ctx.settings.receiver_samples, SALT_RECEIVER);
    let mut acc = Vec::new();
    for j in 0..mesh.patches.len() as u32 {
        if !facing(mesh, e, &ce, j) {
            continue;
        }
        let patch = &mesh.patches[j as usize];
        let nj = mesh.polygons[patch.polygon as usize].normal;
        let shaft = shaft_for(ctx, shafts, patch_i, j);
        let mut f = 0.0;
        for (k, &(x, w)) in recv.iter().enumerate() {
            let n_source = source_samples_near(x, &patch.corners, patch.center, nj, ctx.settings.source_samples);
            for (y, area) in source_points(mesh, j, n_source, e, k as u32) {
                let (kern, r2) = kernel(x, n, y, nj);
                if kern <= 0.0 {
                    continue;
                }
                // kern * pi r^2 is cos(theta_x) cos(theta_y).
                let contribution = kern * std::f64::consts::PI * r2 * area / (std::f64::consts::PI * r2 + area);
                if shaft.candidates.is_empty() || !ctx.occluded(shaft, x, y) {
                    f += w * contribution;
                }
            }
        }
        acc.push((j, f));
    }
    sparse(&acc)
}

/// The most source points per axis that nearness asks for.
pub const MAX_SOURCE_SAMPLES: u32 = 16;

/// Source points per axis for a receiver at `x`: the base count, or enough that the spacing is
/// at most half the distance from `x` to the patch.
fn source_samples_near(x: DVec3, corners: &[DVec3; 4], center: DVec3, normal: DVec3, base: u32) -> u32 {
    let size = corners.iter().map(|c| (*c - center).length()).fold(0.0, f64::max) * 2.0;
    let distance = normal.dot(x - center).abs().max((x - center).length() - 0.5 * size);
    if distance <= 0.0 {
        return MAX_SOURCE_SAMPLES.max(base);
    }
    ((2.0 * size / distance).ceil() as u32).clamp(base, MAX_SOURCE_SAMPLES.max(base))
}
