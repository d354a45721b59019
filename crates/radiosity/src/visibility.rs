//! Visibility, the layer under every form factor and extended factor of pass one: which
//! triangles can block a segment between two pieces of surface ([`Shaft`], after Haines &
//! Wallace 1991, with short candidate lists per receiver point), and how much of a segment gets
//! past them ([`segment_pass`]): 0 or 1, or, where it crosses thin panes, the product of their
//! slab transmittances T'(theta) (window form factors; the pane table is [`Panes`]).
//!
//! Rays are counted per thread ([`count_ray`]) and added to a shared counter once per row
//! ([`report_rays`]): an atomic add per ray from every thread would contend for one cache line.

use std::sync::atomic::{AtomicU64, Ordering};

use glam::{DVec3, Vec3};
use radray_accel::Accel;
use radray_optics::thin_slab;

use crate::mesh::Mesh;

/// The thin panes visibility passes through: per input triangle, the pane's index of
/// refraction, or 0 for an opaque triangle.
#[derive(Clone, Debug, Default)]
pub struct Panes {
    pub ior: Vec<f32>,
    /// Whether any triangle is a pane.
    pub any: bool,
}

impl Panes {
    /// No panes: every triangle opaque.
    pub fn none(triangles: usize) -> Panes {
        Panes { ior: vec![0.0; triangles], any: false }
    }

    /// Whether triangle `t` is a pane.
    pub fn is_pane(&self, t: u32) -> bool {
        self.ior.get(t as usize).is_some_and(|&i| i > 0.0)
    }
}

thread_local! {
    /// Visibility rays this thread has cast since it last reported them.
    static RAYS: std::cell::Cell<u64> = const { std::cell::Cell::new(0) };
}

/// Counts one visibility ray of this thread.
pub(crate) fn count_ray() {
    RAYS.with(|r| r.set(r.get() + 1));
}

/// Adds this thread's uncounted rays to `total`.
pub(crate) fn report_rays(total: &AtomicU64) {
    let n = RAYS.with(|r| r.replace(0));
    if n > 0 {
        total.fetch_add(n, Ordering::Relaxed);
    }
}

/// Whether any of `points` lies in front of the plane through `o` of normal `n`, by more than `eps`.
pub(crate) fn in_front(points: &[DVec3], o: DVec3, n: DVec3, eps: f64) -> bool {
    points.iter().any(|p| n.dot(*p - o) > eps)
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

impl Shaft {
    /// The candidates that can block a segment from point `x` to the convex planar polygon
    /// `patch`: those not wholly outside one plane of the pyramid with apex `x` over it, written
    /// into `out` (kept sorted). `rays` is how many rays from `x` the list will serve.
    pub fn point_candidates(&self, x: DVec3, patch: &[DVec3], rays: usize, diagonal: f64, out: &mut Vec<u32>) {
        out.clear();
        if self.candidates.is_empty() {
            return;
        }
        // Culling costs about as much per candidate as one ray test: worth it only when each
        // candidate would meet several rays from this point.
        // A long list (a finely tessellated object in the shaft) is left to the BVH whole:
        // culling it point by point would cost more than the rays.
        if rays < 4 || rays * self.candidates.len() < 8 || self.candidates.len() > 64 {
            out.extend_from_slice(&self.candidates);
            return;
        }
        let eps = diagonal * 1e-9;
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
        for (&t, verts) in self.candidates.iter().zip(&self.vertices) {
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

/// Outward face planes `(n, d)` (points p inside satisfy n . p <= d) of the convex hull of a few
/// points, found by trying every triple: cheap for the 8 corners of a patch pair. Degenerate
/// (flat) point sets give their two faces, which is still a valid outer bound.
fn hull_planes(points: &[DVec3], eps: f64) -> Vec<(DVec3, f64)> {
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

/// The share of light getting straight from `from` to `to`: 0 if an opaque surface is in the
/// way, else the product of T'(theta) of the panes crossed (see [`Panes`]).
pub fn transmittance(accel: &Accel, panes: &Panes, from: DVec3, to: DVec3) -> f64 {
    if !panes.any {
        return if accel.occluded(from.as_vec3(), to.as_vec3(), |_| true) { 0.0 } else { 1.0 };
    }
    accel.transmittance(from.as_vec3(), to.as_vec3(), |t, d| pane_pass(accel, panes, t, d)) as f64
}

/// What gets through the open segment `from` -> `to` past `candidates` (sorted ids of the
/// triangles that could block it; `own`, the triangles of the polygons it joins, never do): 0
/// if an opaque one is in the way, else the product of T'(theta) of the panes it crosses.
/// A long list (a tessellated object in the shaft) is traced through the whole BVH with only
/// `own` left out, which costs less than looking every candidate hit up in the list.
pub(crate) fn segment_pass(accel: &Accel, panes: &Panes, candidates: &[u32], own: [u32; 4], from: DVec3, to: DVec3) -> f64 {
    if candidates.is_empty() {
        return 1.0;
    }
    let (a, b) = (from.as_vec3(), to.as_vec3());
    let long = candidates.len() > 24;
    if panes.any && candidates.iter().any(|&t| panes.is_pane(t)) {
        let pass = |t: u32, d| if own.contains(&t) { 1.0 } else { pane_pass(accel, panes, t, d) };
        return if long { accel.transmittance(a, b, pass) } else { accel.transmittance_among(a, b, candidates, pass) } as f64;
    }
    let blocked = if long { accel.occluded(a, b, |t| !own.contains(&t)) } else { accel.occluded_among(a, b, candidates) };
    if blocked {
        0.0
    } else {
        1.0
    }
}

/// What gets through the segment `from` -> `to` where the triangles `skip` accepts never block
/// (the polygons a transfer joins): 0 if an opaque triangle is in the way, else the product of
/// T'(theta) of the panes crossed. For segments without a shaft (the hierarchy's links).
pub(crate) fn pass_skipping(accel: &Accel, panes: &Panes, skip: impl Fn(u32) -> bool, from: DVec3, to: DVec3) -> f64 {
    let (a, b) = (from.as_vec3(), to.as_vec3());
    if !panes.any {
        return if accel.occluded(a, b, |t| !skip(t)) { 0.0 } else { 1.0 };
    }
    accel.transmittance(a, b, |t, d| if skip(t) { 1.0 } else { pane_pass(accel, panes, t, d) }) as f64
}

/// What one crossed triangle lets through.
pub(crate) fn pane_pass(accel: &Accel, panes: &Panes, t: u32, d: Vec3) -> f32 {
    let ior = panes.ior.get(t as usize).copied().unwrap_or(0.0);
    if ior <= 0.0 {
        return 0.0;
    }
    let [a, b, c] = accel.triangle(t);
    let n = (b - a).cross(c - a).normalize_or_zero();
    thin_slab(n.dot(d), ior).1
}
