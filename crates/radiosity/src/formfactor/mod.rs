//! Form factors from patches to elements: F_ej, the fraction of the light leaving patch j that
//! element e receives per unit of its area, divided by B_j, i.e. e's irradiance from j is
//! F_ej * B_j. By reciprocity A_e F_ej = A_j F_je, so F_ej is also the form factor from e to j.
//!
//! Three methods, each an area average over the receiving element (never a centre-point value):
//! - [`Method::RayCast`]: stratified point pairs with visibility rays (Wallace, Elmquist &
//!   Haines 1989), disc-regularised near contact: `raycast.rs`;
//! - [`Method::Hemicube`]: item-buffer hemicubes with exact delta form factors and rotated
//!   supersampling (Cohen & Greenberg 1985): `hemicube.rs`;
//! - [`Method::Analytic`]: Lambert's contour integral from each point to the patch polygon
//!   (Baum, Rushmeier & Winget 1989), times a ray-sampled visible fraction only where the shaft
//!   between the two holds a possible occluder: `analytic.rs`.
//!
//! Visibility is culled by shafts (after Haines & Wallace 1991): for each pair of patches the
//! triangles that could block a segment between them are listed once ([`Shaft`]); an empty
//! list means the pair is unoccluded and no ray is cast.

mod analytic;
mod hemicube;
mod raycast;

use std::sync::atomic::{AtomicU64, Ordering};

use glam::DVec3;
use radray_accel::Accel;
use rayon::prelude::*;

use crate::mesh::Mesh;
use radray_optics::{stratified, Rng};

pub use analytic::{point_polygon_form_factor, FAR_RATIO as ANALYTIC_FAR_RATIO};
pub use hemicube::HemicubeTables;

/// How form factors are computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    RayCast,
    Hemicube,
    Analytic,
}

impl Method {
    pub const ALL: [Method; 3] = [Method::RayCast, Method::Hemicube, Method::Analytic];

    pub fn label(&self) -> &'static str {
        match self {
            Method::RayCast => "raycast",
            Method::Hemicube => "hemicube",
            Method::Analytic => "analytic",
        }
    }
}

/// Sampling settings of the form-factor methods.
#[derive(Clone, Copy, Debug)]
pub struct FormFactorSettings {
    pub method: Method,
    /// Receiver points per element along each axis (points = n^2; each hemicube method point
    /// renders one hemicube).
    pub receiver_samples: u32,
    /// Points per source patch along each axis, for each receiver point (ray casting's kernel
    /// samples, and the analytic method's visibility rays where a pair may be occluded).
    pub source_samples: u32,
    /// Hemicube top-face resolution in pixels (side faces are half as tall).
    pub hemicube_resolution: u32,
}

/// A sparse row of form factors of one element: `(patch, F)` with F > 0.
pub type Row = Vec<(u32, f32)>;

/// What computing form factors cost.
#[derive(Debug, Default)]
pub struct Counters {
    pub rays: AtomicU64,
    pub pairs: AtomicU64,
    pub unoccluded_pairs: AtomicU64,
    /// Pairs whose shaft holds a pane (their visibility passes T'(theta)).
    pub window_pairs: AtomicU64,
}

impl Counters {
    pub fn rays(&self) -> u64 {
        self.rays.load(Ordering::Relaxed)
    }
}

thread_local! {
    /// Visibility rays this thread has cast since it last reported them to [`Counters`].
    static RAYS: std::cell::Cell<u64> = const { std::cell::Cell::new(0) };
}

/// Adds this thread's uncounted rays to `counters`.
fn report_rays(counters: &Counters) {
    let n = RAYS.with(|r| r.replace(0));
    if n > 0 {
        counters.rays.fetch_add(n, Ordering::Relaxed);
    }
}

/// The triangles that might block a segment between two patches.
pub struct Shaft {
    /// Sorted triangle ids.
    pub candidates: Vec<u32>,
    /// The two polygons' own triangles (`u32::MAX` where absent): never occluders of the pair.
    pub own: [u32; 4],
    /// Their vertices in f64, in the same order (tested once per receiver point).
    pub vertices: Vec<[DVec3; 3]>,
}

/// Everything the methods read.
pub struct Context<'a> {
    pub mesh: &'a Mesh,
    pub accel: &'a Accel,
    pub settings: FormFactorSettings,
    pub counters: &'a Counters,
    pub hemicube: Option<&'a HemicubeTables>,
    /// The extended plan: which triangles are panes that visibility passes through.
    pub plan: &'a crate::extended::Plan,
}

impl Context<'_> {
    /// The triangles that can occlude segments from patch `i` to patch `j`: those whose bounding
    /// box meets the pair's and that reach into the front half-space of both, other than the
    /// two polygons' own triangles.
    pub fn shaft(&self, i: u32, j: u32) -> Shaft {
        let mesh = self.mesh;
        let (pi, pj) = (&mesh.patches[i as usize], &mesh.patches[j as usize]);
        let (poly_i, poly_j) = (&mesh.polygons[pi.polygon as usize], &mesh.polygons[pj.polygon as usize]);
        let own = [poly_i.triangles[0], poly_i.triangles[1], poly_j.triangles[0], poly_j.triangles[1]];
        shaft_between(mesh, self.accel, (&pi.corners, poly_i.normal), (&pj.corners, poly_j.normal), own)
    }

    /// How much of the segment between two points gets past `candidates` (sorted ids): 0 or 1,
    /// or the product of T'(theta) of the panes it crosses (window form factors); see
    /// [`crate::extended::segment_pass`].
    pub fn visibility(&self, shaft: &Shaft, candidates: &[u32], from: DVec3, to: DVec3) -> f64 {
        // Counted per thread and added to the shared counter once per row: an atomic add per
        // ray from every thread would contend for one cache line.
        RAYS.with(|r| r.set(r.get() + 1));
        crate::extended::segment_pass(self.accel, self.plan, candidates, shaft.own, from, to)
    }

    /// The shaft's candidates that can block a segment from point `x` to the patch polygon
    /// `patch` (convex, planar): those not wholly outside one plane of the pyramid with apex `x`
    /// over the patch. Written into `out` (kept sorted).
    pub fn point_candidates(&self, shaft: &Shaft, x: DVec3, patch: &[DVec3], out: &mut Vec<u32>) {
        out.clear();
        if shaft.candidates.is_empty() {
            return;
        }
        // Culling costs about as much per candidate as one ray test: worth it only when each
        // candidate would meet several rays from this point.
        // A long list (a finely tessellated object in the shaft) is left to the BVH whole:
        // culling it point by point would cost more than the rays.
        let rays = (self.settings.source_samples * self.settings.source_samples) as usize;
        if rays < 4 || rays * shaft.candidates.len() < 8 || shaft.candidates.len() > 64 {
            out.extend_from_slice(&shaft.candidates);
            return;
        }
        let eps = self.mesh.diagonal * 1e-9;
        // Side planes through x and each patch edge, oriented so the patch's centre is inside.
        let centre = patch.iter().copied().sum::<DVec3>() / patch.len() as f64;
        let mut planes = [(DVec3::ZERO, 0.0f64); 4];
        let mut count = 0;
        for k in 0..patch.len().min(4) {
            let n = (patch[k] - x).cross(patch[(k + 1) % patch.len()] - x);
            let len = n.length();
            if len <= 1e-300 {
                continue;
            }
            let mut n = n / len;
            if n.dot(centre - x) > 0.0 {
                n = -n;
            }
            planes[count] = (n, n.dot(x) + eps);
            count += 1;
        }
        let planes = &planes[..count];
        for (&t, verts) in shaft.candidates.iter().zip(&shaft.vertices) {
            if !planes.iter().any(|&(n, d)| n.dot(verts[0]) > d && n.dot(verts[1]) > d && n.dot(verts[2]) > d) {
                out.push(t);
            }
        }
    }
}

/// The shaft between two planar convex pieces `(corners, facing normal)`: the triangles, other
/// than `own` (`u32::MAX` for none), whose bounding box meets the pair's, that reach into the
/// front half-space of both and are not wholly outside the pair's convex hull: only these can
/// block a segment between the two.
pub fn shaft_between(mesh: &Mesh, accel: &Accel, a: (&[DVec3], DVec3), b: (&[DVec3], DVec3), own: [u32; 4]) -> Shaft {
    let mut min = DVec3::splat(f64::INFINITY);
    let mut max = DVec3::splat(f64::NEG_INFINITY);
    for p in a.0.iter().chain(b.0.iter()) {
        min = min.min(*p);
        max = max.max(*p);
    }
    let pad = (max - min).max_element() * 1e-6 + mesh.diagonal * 1e-9;
    let eps = mesh.diagonal * 1e-9;
    let hull = hull_planes(&[a.0, b.0].concat(), eps);
    let tri = |t: u32| accel.triangle(t).map(|p| p.as_dvec3());
    let mut candidates = Vec::new();
    accel.overlapping((min - pad).as_vec3(), (max + pad).as_vec3(), |t| {
        if own.contains(&t) {
            return;
        }
        let verts = tri(t);
        let in_front = |n: DVec3, o: DVec3| verts.iter().any(|v| n.dot(*v - o) > eps);
        if !(in_front(a.1, a.0[0]) && in_front(b.1, b.0[0])) {
            return;
        }
        // Outside the convex hull of the two pieces: it cannot block a segment between them.
        if hull.iter().any(|&(n, d)| verts.iter().all(|v| n.dot(*v) > d + eps)) {
            return;
        }
        candidates.push(t);
    });
    candidates.sort_unstable();
    let vertices = candidates.iter().map(|&t| tri(t)).collect();
    Shaft { candidates, vertices, own }
}

/// The seed of element `e`'s random streams: its geometric identity (polygon and lattice
/// rectangle), not its index, so that the same element gets the same samples, and so the same
/// form factors, whatever order refinement created it in (which lets rows be cached).
pub fn element_seed(mesh: &Mesh, e: u32) -> u64 {
    let el = &mesh.elements[e as usize];
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for v in [el.polygon, el.rect[0], el.rect[1], el.rect[2], el.rect[3]] {
        h = (h ^ v as u64).wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// Receiver quadrature of element `e`: points, their normal-space weights (summing to 1).
pub fn receiver_points(mesh: &Mesh, e: u32, n: u32, salt: u64) -> Vec<(DVec3, f64)> {
    let el = &mesh.elements[e as usize];
    let poly = &mesh.polygons[el.polygon as usize];
    let [u0, v0, u1, v1] = mesh.uv_rect(el.polygon, el.rect);
    let mut rng = Rng::new(element_seed(mesh, e), 0, salt);
    let pts: Vec<(DVec3, f64)> = stratified(n, &mut rng)
        .into_iter()
        .map(|s| {
            let (u, v) = (u0 + s.x * (u1 - u0), v0 + s.y * (v1 - v0));
            (poly.point(u, v), poly.jacobian(u, v))
        })
        .collect();
    let total: f64 = pts.iter().map(|p| p.1).sum();
    if total > 0.0 {
        pts.into_iter().map(|(p, w)| (p, w / total)).collect()
    } else {
        let k = pts.len() as f64;
        pts.into_iter().map(|(p, _)| (p, 1.0 / k)).collect()
    }
}

/// Source quadrature of patch `j` for receiver point `k` of the element whose
/// [`element_seed`] is `seed`: points and their areas (summing to the patch's area), written
/// into `out`.
pub fn source_points_into(mesh: &Mesh, j: u32, n: u32, seed: u64, k: u32, out: &mut Vec<(DVec3, f64)>) {
    let patch = &mesh.patches[j as usize];
    let poly = &mesh.polygons[patch.polygon as usize];
    let [u0, v0, u1, v1] = mesh.uv_rect(patch.polygon, patch.rect);
    let mut rng = Rng::new(seed, ((j as u64) << 8) ^ k as u64, 0x5EED_0002);
    out.clear();
    if n == 1 {
        // One point carries the whole area: no Jacobian to weigh it by (the common case, run
        // for every receiver point of every occluded pair).
        let (a, b) = (rng.next_f64(), rng.next_f64());
        out.push((poly.point(u0 + a * (u1 - u0), v0 + b * (v1 - v0)), patch.area));
        return;
    }
    let inv = 1.0 / n as f64;
    let mut total = 0.0;
    for sj in 0..n {
        for si in 0..n {
            let (a, b) = ((si as f64 + rng.next_f64()) * inv, (sj as f64 + rng.next_f64()) * inv);
            let (u, v) = (u0 + a * (u1 - u0), v0 + b * (v1 - v0));
            let w = poly.jacobian(u, v);
            total += w;
            out.push((poly.point(u, v), w));
        }
    }
    let count = (n * n) as f64;
    for p in out.iter_mut() {
        p.1 = if total > 0.0 { p.1 / total * patch.area } else { patch.area / count };
    }
}

/// Whether any point of patch `j` can be in front of element `e` and vice versa (a cheap
/// conservative test on corners); pairs failing it exchange no light.
pub fn facing(mesh: &Mesh, e: u32, ce: &[DVec3; 4], j: u32) -> bool {
    let el = &mesh.elements[e as usize];
    let patch = &mesh.patches[j as usize];
    if patch.polygon == el.polygon {
        return false;
    }
    let pe = &mesh.polygons[el.polygon as usize];
    let pj = &mesh.polygons[patch.polygon as usize];
    // Specular surfaces have no diffuse radiosity to give and gather none.
    if pe.specular || pj.specular {
        return false;
    }
    let eps = mesh.diagonal * 1e-12;
    let j_in_front_of_e = patch.corners.iter().any(|p| pe.normal.dot(*p - ce[0]) > eps);
    let e_in_front_of_j = ce.iter().any(|p| pj.normal.dot(*p - patch.corners[0]) > eps);
    j_in_front_of_e && e_in_front_of_j
}

/// Computes the rows of `elements` (all leaves of their patches' polygons), in parallel over
/// receiving patches so that shafts are shared by a patch's elements.
pub fn compute_rows(ctx: &Context, elements: &[u32], renormalize: bool, progress: &dyn crate::Progress) -> Vec<Row> {
    // Group the elements by receiving patch, keeping each element's output position.
    let mut by_patch: std::collections::BTreeMap<u32, Vec<(usize, u32)>> = std::collections::BTreeMap::new();
    for (k, &e) in elements.iter().enumerate() {
        by_patch.entry(ctx.mesh.elements[e as usize].patch).or_default().push((k, e));
    }
    let groups: Vec<(u32, Vec<(usize, u32)>)> = by_patch.into_iter().collect();
    let computed: Vec<Vec<(usize, Row)>> = groups
        .par_iter()
        .map(|(patch_i, members)| {
            let mut shafts: Vec<Option<Shaft>> = Vec::new();
            if ctx.settings.method != Method::Hemicube {
                shafts.resize_with(ctx.mesh.patches.len(), || None);
            }
            members
                .iter()
                .map(|&(k, e)| {
                    if ctx.mesh.polygons[ctx.mesh.elements[e as usize].polygon as usize].specular {
                        return (k, Row::new());
                    }
                    let mut row = match ctx.settings.method {
                        Method::Hemicube => hemicube::row(ctx, e),
                        Method::RayCast => raycast::row(ctx, e, *patch_i, &mut shafts),
                        Method::Analytic => analytic::row(ctx, e, *patch_i, &mut shafts),
                    };
                    if renormalize {
                        let sum: f64 = row.iter().map(|r| r.1 as f64).sum();
                        if sum > 0.0 {
                            for r in &mut row {
                                r.1 = (r.1 as f64 / sum) as f32;
                            }
                        }
                    }
                    report_rays(ctx.counters);
                    (k, row)
                })
                .collect::<Vec<_>>()
        })
        .inspect(|group| progress.advance(group.len() as u64))
        .collect();
    let mut rows = vec![Row::new(); elements.len()];
    for group in computed {
        for (k, row) in group {
            rows[k] = row;
        }
    }
    rows
}

/// The shaft of a patch pair, computed on first use within one receiving patch's work.
pub(crate) fn shaft_for<'s>(ctx: &Context, shafts: &'s mut [Option<Shaft>], i: u32, j: u32) -> &'s Shaft {
    let slot = &mut shafts[j as usize];
    if slot.is_none() {
        let s = ctx.shaft(i, j);
        ctx.counters.pairs.fetch_add(1, Ordering::Relaxed);
        if s.candidates.is_empty() {
            ctx.counters.unoccluded_pairs.fetch_add(1, Ordering::Relaxed);
        }
        if ctx.plan.has_windows() && s.candidates.iter().any(|&t| ctx.plan.pane_ior[t as usize] > 0.0) {
            ctx.counters.window_pairs.fetch_add(1, Ordering::Relaxed);
        }
        *slot = Some(s);
    }
    slot.as_ref().unwrap()
}

/// The radiometric point-to-point kernel cos(theta_x) cos(theta_y) / (pi r^2), with the
/// cosines clamped at zero; and r^2.
#[inline]
pub(crate) fn kernel(x: DVec3, nx: DVec3, y: DVec3, ny: DVec3) -> (f64, f64) {
    let d = y - x;
    let r2 = d.length_squared();
    if r2 <= 0.0 {
        return (0.0, 0.0);
    }
    let cx = nx.dot(d);
    let cy = -ny.dot(d);
    if cx <= 0.0 || cy <= 0.0 {
        return (0.0, r2);
    }
    (cx * cy / (std::f64::consts::PI * r2 * r2), r2)
}

/// A row from a dense accumulator, keeping only positive, finite entries.
pub(crate) fn sparse(acc: &[(u32, f64)]) -> Row {
    acc.iter().filter(|(_, f)| *f > 0.0 && f.is_finite()).map(|&(j, f)| (j, f as f32)).collect()
}

/// The corners of a patch as a polygon, without the repeated apex of a triangle.
pub(crate) fn patch_polygon(corners: &[DVec3; 4]) -> Vec<DVec3> {
    let mut out: Vec<DVec3> = Vec::with_capacity(4);
    for &c in corners {
        if out.last().map_or(true, |l: &DVec3| *l != c) {
            out.push(c);
        }
    }
    if out.len() > 1 && out[0] == out[out.len() - 1] {
        out.pop();
    }
    out
}

/// Salts naming the purpose of each random stream.
pub(crate) const SALT_RECEIVER: u64 = 0x5EED_0001;

/// Outward face planes `(n, d)` (points p inside satisfy n . p <= d) of the convex hull of a few
/// points, found by trying every triple: cheap for the 8 corners of a patch pair. Degenerate
/// (flat) point sets give their two faces, which is still a valid outer bound.
pub(crate) fn hull_planes(points: &[DVec3], eps: f64) -> Vec<(DVec3, f64)> {
    let mut planes: Vec<(DVec3, f64)> = Vec::new();
    let n = points.len();
    for a in 0..n {
        for b in a + 1..n {
            for c in b + 1..n {
                let normal = (points[b] - points[a]).cross(points[c] - points[a]);
                let len = normal.length();
                if len <= 1e-300 {
                    continue;
                }
                let normal = normal / len;
                for sign in [1.0, -1.0] {
                    let nn = normal * sign;
                    let d = nn.dot(points[a]);
                    if points.iter().all(|p| nn.dot(*p) <= d + eps) && !planes.iter().any(|(m, e)| m.dot(nn) > 1.0 - 1e-12 && (e - d).abs() <= eps) {
                        planes.push((nn, d));
                    }
                }
            }
        }
    }
    planes
}

/// One receiver point of an element facing one source patch, as the point-sampled methods see it.
pub(crate) struct PointToPatch<'a> {
    /// Index of the receiver point within its element.
    pub k: u32,
    pub x: DVec3,
    pub pair: &'a ElementToPatch<'a>,
}

/// One element facing one source patch: its receiver quadrature and what the point-sampled
/// methods need to decide how finely to integrate.
pub(crate) struct ElementToPatch<'a> {
    /// Receiver points and their weights (summing to 1).
    pub recv: &'a [(DVec3, f64)],
    /// The element's area centroid and the radius of a sphere about it holding the element.
    pub centroid: DVec3,
    pub radius: f64,
    /// The receiver's unit normal.
    pub n: DVec3,
    pub j: u32,
    /// The patch's corners as a polygon, and its unit normal.
    pub corners: &'a [DVec3],
    pub nj: DVec3,
    pub shaft: &'a Shaft,
}

impl ElementToPatch<'_> {
    /// Receiver point `k` of the element.
    pub fn point(&self, k: usize) -> PointToPatch<'_> {
        PointToPatch { k: k as u32, x: self.recv[k].0, pair: self }
    }

    /// The quadrature over the receiver points of `at_point`.
    pub fn integrate(&self, mut at_point: impl FnMut(&PointToPatch) -> f64) -> f64 {
        (0..self.recv.len()).map(|k| self.recv[k].1 * at_point(&self.point(k))).sum()
    }
}

/// The area centroid of a planar quad (a triangle where two corners coincide) and the radius of
/// the sphere about it that holds the quad.
fn centroid_and_radius(c: &[DVec3; 4]) -> (DVec3, f64) {
    let (a1, a2) = ((c[1] - c[0]).cross(c[2] - c[0]).length(), (c[2] - c[0]).cross(c[3] - c[0]).length());
    let centroid = if a1 + a2 > 0.0 {
        ((c[0] + c[1] + c[2]) * a1 + (c[0] + c[2] + c[3]) * a2) / (3.0 * (a1 + a2))
    } else {
        (c[0] + c[1] + c[2] + c[3]) / 4.0
    };
    (centroid, c.iter().map(|p| (*p - centroid).length()).fold(0.0, f64::max))
}

/// The row of element `e` for the point-sampled methods (analytic, ray casting): for every patch
/// that can face it, `pair`'s value (the element's form factor to the patch, visibility
/// included).
pub(crate) fn point_sampled_row(ctx: &Context, e: u32, patch_i: u32, shafts: &mut [Option<Shaft>], mut pair: impl FnMut(&ElementToPatch) -> f64) -> Row {
    let mesh = ctx.mesh;
    let el = &mesh.elements[e as usize];
    let n = mesh.polygons[el.polygon as usize].normal;
    let ce = mesh.rect_corners(el.polygon, el.rect);
    let (centroid, radius) = centroid_and_radius(&ce);
    let recv = receiver_points(mesh, e, ctx.settings.receiver_samples, SALT_RECEIVER);
    let mut acc = Vec::new();
    for j in 0..mesh.patches.len() as u32 {
        if !facing(mesh, e, &ce, j) {
            continue;
        }
        let patch = &mesh.patches[j as usize];
        let nj = mesh.polygons[patch.polygon as usize].normal;
        let corners = patch_polygon(&patch.corners);
        let shaft = shaft_for(ctx, shafts, patch_i, j);
        let f = pair(&ElementToPatch { recv: &recv, centroid, radius, n, j, corners: &corners, nj, shaft });
        acc.push((j, f));
    }
    sparse(&acc)
}
