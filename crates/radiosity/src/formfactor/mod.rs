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
//! Visibility is [`crate::visibility`]'s: for each pair of patches the triangles that could
//! block a segment between them are listed once (a [`Shaft`]); an empty list means the pair is
//! unoccluded and no ray is cast.

mod analytic;
mod hemicube;
mod raycast;

use std::sync::atomic::{AtomicU64, Ordering};

use glam::DVec3;
use radray_accel::Accel;
use rayon::prelude::*;

use crate::mesh::Mesh;
use crate::quadrature::{patch_polygon, receiver_points};
use crate::visibility::{count_ray, report_rays, segment_pass, shaft_between, Panes};

pub use crate::visibility::Shaft;
pub use analytic::{point_polygon_form_factor, FAR_RATIO as ANALYTIC_FAR_RATIO};
pub(crate) use analytic::clip_to_hemisphere;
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

/// Everything the methods read.
pub struct Context<'a> {
    pub mesh: &'a Mesh,
    pub accel: &'a Accel,
    pub settings: FormFactorSettings,
    pub counters: &'a Counters,
    pub hemicube: Option<&'a HemicubeTables>,
    /// The panes visibility passes through (window form factors).
    pub panes: &'a Panes,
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

    /// How much of the segment between two points gets past `candidates` (sorted ids): see
    /// [`crate::visibility::segment_pass`].
    pub fn visibility(&self, shaft: &Shaft, candidates: &[u32], from: DVec3, to: DVec3) -> f64 {
        count_ray();
        segment_pass(self.accel, self.panes, candidates, shaft.own, from, to)
    }

    /// The shaft's candidates that can block a segment from point `x` to the patch polygon
    /// `patch`, for this method's rays per point (see [`Shaft::point_candidates`]).
    pub fn point_candidates(&self, shaft: &Shaft, x: DVec3, patch: &[DVec3], out: &mut Vec<u32>) {
        let rays = (self.settings.source_samples * self.settings.source_samples) as usize;
        shaft.point_candidates(x, patch, rays, self.mesh.diagonal, out);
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
                    report_rays(&ctx.counters.rays);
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
        if ctx.panes.any && s.candidates.iter().any(|&t| ctx.panes.is_pane(t)) {
            ctx.counters.window_pairs.fetch_add(1, Ordering::Relaxed);
        }
        *slot = Some(s);
    }
    slot.as_ref().unwrap()
}

/// A row from a dense accumulator, keeping only positive, finite entries.
pub(crate) fn sparse(acc: &[(u32, f64)]) -> Row {
    acc.iter().filter(|(_, f)| *f > 0.0 && f.is_finite()).map(|&(j, f)| (j, f as f32)).collect()
}

/// Salts naming the purpose of each random stream.
pub(crate) const SALT_RECEIVER: u64 = 0x5EED_0001;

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
