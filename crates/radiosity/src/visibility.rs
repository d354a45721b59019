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
            return true;
        }
        let verts = tri(t);
        let in_front = |n: DVec3, o: DVec3| verts.iter().any(|v| n.dot(*v - o) > eps);
        if !(in_front(a.1, a.0[0]) && in_front(b.1, b.0[0])) {
            return true;
        }
        // Outside the convex hull of the two pieces: it cannot block a segment between them.
        if hull.iter().any(|&(n, d)| verts.iter().all(|v| n.dot(*v) > d + eps)) {
            return true;
        }
        candidates.push(t);
        true
    });
    candidates.sort_unstable();
    let vertices = candidates.iter().map(|&t| tri(t)).collect();
    Shaft { candidates, vertices, own }
}

/// Most triangles a link's shaft lists ([`LinkShaft`]): past it, the link's rays are traced
/// through the BVH and its children's shafts are found from the BVH again. A list is shared by
/// the children of a refined link, and a wave of refinement holds many. At 64 (with four
/// times that many triangles looked at in a query) the office's links took a quarter longer
/// again.
pub(crate) const SHAFT_LIST_MAX: usize = 24;

/// Most triangles a shaft's query of the BVH looks at before giving up (see
/// [`LinkShaft::candidates`]).
const SHAFT_QUERY_MAX: usize = 3 * SHAFT_LIST_MAX;

/// The region every segment between two pieces of surface lies in, for the hierarchy's links
/// (Haines & Wallace 1991): the pieces' joint bounding box, cut by the edges of their joint
/// convex hull projected on each coordinate plane (so it is exact for boxes and parallel
/// faces, and a bound in general), and the front half-spaces of the surfaces rays leave and
/// reach. Built from points that bound each piece: a child's shaft lies inside its parent's,
/// so a parent's candidates are a complete list for its children.
pub(crate) struct LinkShaft {
    lo: DVec3,
    hi: DVec3,
    planes: [(DVec3, f64); 36],
    count: usize,
    /// Planes `(n, d)` a blocker must reach past (n . v > d for some vertex).
    fronts: [(DVec3, f64); 2],
    front_count: usize,
}

impl LinkShaft {
    /// The shaft between the points `a` and the points `b` (at most 12 together), each with
    /// the facing plane `(normal, point)` of a surface piece (none for a cluster's volume), for
    /// rays that leave each piece `offset` along its normal; the planes are moved out by ten
    /// times that.
    pub fn new(a: &[DVec3], b: &[DVec3], faces: [Option<(DVec3, DVec3)>; 2], offset: f64) -> LinkShaft {
        let pad = 10.0 * offset;
        let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
        for p in a.iter().chain(b) {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
        let mut shaft = LinkShaft { lo: lo - pad, hi: hi + pad, planes: [(DVec3::ZERO, 0.0); 36], count: 0, fronts: [(DVec3::ZERO, 0.0); 2], front_count: 0 };
        for (i, j) in [(0, 1), (1, 2), (2, 0)] {
            let mut pts: Vec<[f64; 2]> = a.iter().chain(b).map(|p| [p[i], p[j]]).collect();
            for [e0, e1] in hull_edges_2d(&mut pts) {
                // The outward normal of a counter-clockwise edge.
                let (dx, dy) = (e1[0] - e0[0], e1[1] - e0[1]);
                let len = (dx * dx + dy * dy).sqrt();
                if !(len > 0.0) || shaft.count == shaft.planes.len() {
                    continue;
                }
                let mut n = DVec3::ZERO;
                n[i] = dy / len;
                n[j] = -dx / len;
                shaft.planes[shaft.count] = (n, n[i] * e0[0] + n[j] * e0[1] + pad);
                shaft.count += 1;
            }
        }
        // A blocker must reach in front of a face's plane. Where the other piece is clear in
        // front of it, every ray runs at least `offset` in front, and triangles in the plane
        // (the rest of a floor) are culled; where the other piece reaches the plane, a ray
        // leaving it at a grazing angle runs a hair in front of the plane all the way (or,
        // offset along its own normal, a hair behind it), and whatever reaches the plane
        // within the padding may block it (found on the office floor: a drawer's side 0.1 mm
        // proud of the face a ray grazed).
        for (k, face) in faces.into_iter().enumerate() {
            let Some((n, o)) = face else { continue };
            let other = if k == 0 { b } else { a };
            let clear = other.iter().all(|p| n.dot(*p - o) > 2.0 * offset);
            shaft.fronts[shaft.front_count] = (n, n.dot(o) + if clear { 0.5 * offset } else { -pad });
            shaft.front_count += 1;
        }
        shaft
    }

    /// Whether the triangle `v` may block a segment in the shaft: it meets the box, is not
    /// wholly outside one of the planes, and reaches in front of both faces.
    pub fn may_block(&self, v: &[DVec3; 3]) -> bool {
        let (tlo, thi) = (v[0].min(v[1]).min(v[2]), v[0].max(v[1]).max(v[2]));
        if tlo.cmpgt(self.hi).any() || thi.cmplt(self.lo).any() {
            return false;
        }
        if self.planes[..self.count].iter().any(|&(n, d)| v.iter().all(|p| n.dot(*p) > d)) {
            return false;
        }
        self.fronts[..self.front_count].iter().all(|&(n, d)| v.iter().any(|p| n.dot(*p) > d))
    }

    /// Whether the box `(lo, hi)` may hold a part of the shaft: it meets the box, is not
    /// wholly outside one of the planes, and reaches in front of both faces.
    pub fn may_hold(&self, lo: DVec3, hi: DVec3) -> bool {
        if lo.cmpgt(self.hi).any() || hi.cmplt(self.lo).any() {
            return false;
        }
        // The box's corner least far along n, and the one farthest.
        let near = |n: DVec3| DVec3::select(n.cmpge(DVec3::ZERO), lo, hi);
        if self.planes[..self.count].iter().any(|&(n, d)| n.dot(near(n)) > d) {
            return false;
        }
        self.fronts[..self.front_count].iter().all(|&(n, d)| n.dot(near(-n)) > d)
    }

    /// The triangles that may block a segment in the shaft, sorted: `within`'s (a complete
    /// list for a shaft holding this one), else the BVH's; `None` past [`SHAFT_LIST_MAX`].
    pub fn candidates(&self, accel: &Accel, within: Option<&[u32]>) -> Option<Vec<u32>> {
        let tri = |t: u32| accel.triangle(t).map(|p| p.as_dvec3());
        let mut out = Vec::new();
        match within {
            Some(list) => {
                for &t in list {
                    if self.may_block(&tri(t)) {
                        out.push(t);
                    }
                }
            }
            None => {
                // The BVH's leaves met hold triangles outside the shaft too: the query gives up
                // after a few times the list's length of them, as it does past the list's
                // length of candidates.
                let (mut over, mut seen) = (false, 0);
                accel.triangles_where(|lo, hi| self.may_hold(lo.as_dvec3(), hi.as_dvec3()), |t| {
                    seen += 1;
                    if self.may_block(&tri(t)) {
                        out.push(t);
                    }
                    over = out.len() > SHAFT_LIST_MAX || seen > SHAFT_QUERY_MAX;
                    !over
                });
                if over {
                    return None;
                }
                out.sort_unstable();
            }
        }
        (out.len() <= SHAFT_LIST_MAX).then_some(out)
    }
}

/// The edges, counter-clockwise, of the convex hull of 2D points (Andrew's monotone chain;
/// `points` is sorted in place). Collinear points give the segment's two directions.
fn hull_edges_2d(points: &mut [[f64; 2]]) -> Vec<[[f64; 2]; 2]> {
    points.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
    let mut hull: Vec<[f64; 2]> = Vec::with_capacity(2 * points.len());
    for pass in 0..2 {
        let start = hull.len();
        let ordered: Box<dyn Iterator<Item = &[f64; 2]>> = if pass == 0 { Box::new(points.iter()) } else { Box::new(points.iter().rev()) };
        for &p in ordered {
            while hull.len() >= start + 2 && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0 {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    if hull.len() < 2 {
        return Vec::new();
    }
    (0..hull.len()).map(|k| [hull[k], hull[(k + 1) % hull.len()]]).collect()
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

/// What gets through the segment `from` -> `to` of a link whose shaft lists `candidates` (a
/// complete, sorted list of what may block it; `None`: the whole scene), where the triangles
/// `skip` accepts never block (the polygons the link joins): an empty list casts no ray, a
/// listed one is tested triangle by triangle, and without a list the ray is traced through
/// the BVH.
pub(crate) fn pass_among(accel: &Accel, panes: &Panes, candidates: Option<&[u32]>, skip: impl Fn(u32) -> bool, from: DVec3, to: DVec3) -> f64 {
    match candidates {
        Some([]) => 1.0,
        Some(list) => {
            let (a, b) = (from.as_vec3(), to.as_vec3());
            if panes.any && list.iter().any(|&t| panes.is_pane(t)) {
                return accel.transmittance_among(a, b, list, |t, d| if skip(t) { 1.0 } else { pane_pass(accel, panes, t, d) }) as f64;
            }
            if accel.occluded_among_but(a, b, list, |t| !skip(t)) {
                0.0
            } else {
                1.0
            }
        }
        _ => pass_skipping(accel, panes, skip, from, to),
    }
}

/// What gets through the segment `from` -> `to` where the triangles `skip` accepts never block
/// (the polygons a transfer joins): 0 if an opaque triangle is in the way, else the product of
/// T'(theta) of the panes crossed. For segments without a shaft.
pub(crate) fn pass_skipping(accel: &Accel, panes: &Panes, skip: impl Fn(u32) -> bool, from: DVec3, to: DVec3) -> f64 {
    let (a, b) = (from.as_vec3(), to.as_vec3());
    if !panes.any {
        return if accel.occluded(a, b, |t| !skip(t)) { 0.0 } else { 1.0 };
    }
    accel.transmittance(a, b, |t, d| if skip(t) { 1.0 } else { pane_pass(accel, panes, t, d) }) as f64
}

/// [`pass_skipping`] from a point moved off its surface along the normal (a receiver point
/// offset towards a light): every crossing after it counts, however near, so that a point
/// beside a corner does not see past the next wall.
pub(crate) fn pass_off_surface(accel: &Accel, panes: &Panes, skip: impl Fn(u32) -> bool, from: DVec3, to: DVec3) -> f64 {
    let (a, b) = (from.as_vec3(), to.as_vec3());
    if !panes.any {
        return if accel.occluded_off_surface(a, b, |t| !skip(t)) { 0.0 } else { 1.0 };
    }
    accel.transmittance_off_surface(a, b, |t, d| if skip(t) { 1.0 } else { pane_pass(accel, panes, t, d) }) as f64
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

#[cfg(test)]
mod tests {
    use super::*;
    use radray_optics::Rng;

    /// A random convex quad (a parallelogram) near `centre`, with its unit normal; its edges'
    /// x extents are scaled by `flat` (small: it faces about along x).
    fn quad(rng: &mut Rng, centre: DVec3, size: f64, flat: f64) -> ([DVec3; 4], DVec3) {
        let mut v = || DVec3::new((rng.next_f64() - 0.5) * flat, rng.next_f64() - 0.5, rng.next_f64() - 0.5);
        let (o, a, b) = (centre + v() * size, v() * size, v() * size);
        ([o, o + a, o + a + b, o + b], a.cross(b).normalize())
    }

    /// Triangles that reach a face's plane by less than the shaft's padding still block rays
    /// that graze it: found on the office floor, where such links saw through a drawer's
    /// side (pieces and triangle as they were there; the scene's diagonal 14.56 m).
    #[test]
    fn a_link_shaft_keeps_blockers_that_barely_reach_a_face() {
        let pad = 1e-5 * 14.563738822937012;
        let d = |x: f64, y: f64, z: f64| DVec3::new(x, y, z);
        let cases = [
            // A horizontal piece, and a triangle 9e-5 m above its plane, under a grazing ray.
            (
                [d(0.09, 0.3196691, 1.8650007), d(0.09, 0.3196691, 1.8753278), d(0.3350058, 0.3196691, 1.8753278), d(0.3350058, 0.3196691, 1.8650007)],
                d(0.0, 1.0, 0.0),
                [d(0.09, 0.051, 1.8287059), d(0.3672197, 0.051, 1.8287059), d(0.3672197, 0.3218507, 1.8287059), d(0.09, 0.3218507, 1.8287059)],
                d(0.0, 0.0, 1.0),
                [d(0.09, 0.051, 1.863766), d(0.3396871, 0.3197589, 1.863766), d(0.09, 0.3197589, 1.863766)],
            ),
            // A vertical piece, and a triangle 1.3e-4 m in front of the other one's plane.
            (
                [d(4.3762501, 0.001, 1.57), d(4.42, 0.001, 1.57), d(4.42, 0.250875, 1.57), d(4.3762501, 0.250875, 1.57)],
                d(0.0, 0.0, 1.0),
                [d(4.3785648, 0.051, 1.6275001), d(4.3785648, 0.2557519, 1.6275001), d(4.3785648, 0.2557519, 1.6377475), d(4.3785648, 0.051, 1.6377475)],
                d(1.0, 0.0, 0.0),
                [d(4.3786936, 0.051, 1.591875), d(4.3786936, 0.3243781, 1.6019189), d(4.3786936, 0.051, 1.6019189)],
            ),
        ];
        for (k, (a, na, b, nb, tri)) in cases.into_iter().enumerate() {
            let shaft = LinkShaft::new(&a, &b, [Some((na, a[0])), Some((nb, b[0]))], 0.1 * pad);
            assert!(shaft.may_block(&tri), "case {k}: the triangle is culled");
        }
    }

    /// Every triangle a segment between two pieces meets is in their shaft, and in the list
    /// the BVH gives for it, and in the list of a child's shaft filtered from its parent's:
    /// culling may keep too much, never too little. Random pieces, random clutter.
    #[test]
    fn a_link_shaft_keeps_every_triangle_its_segments_meet() {
        let mut rng = Rng::new(7, 11, 13);
        let mut blocked = 0;
        for round in 0..300 {
            let (a, na) = quad(&mut rng, DVec3::ZERO, 1.0, 0.5);
            let (b, nb) = quad(&mut rng, DVec3::new(1.5, 0.3, -0.2), 1.0, 0.5);
            // Each faces the other, as a link's pieces do where they exchange light.
            let (na, nb) = (if na.dot(b[0] - a[0]) < 0.0 { -na } else { na }, if nb.dot(a[0] - b[0]) < 0.0 { -nb } else { nb });
            let clutter: Vec<[Vec3; 3]> = (0..20)
                .map(|_| {
                    let c = DVec3::new(rng.next_f64() * 1.5, rng.next_f64() * 1.4 - 0.6, rng.next_f64() * 1.4 - 0.8);
                    let (q, _) = quad(&mut rng, c, 0.6, 1.0);
                    [q[0], q[1], q[2]].map(|p| p.as_vec3())
                })
                .collect();
            let accel = Accel::new(&clutter);
            let faces = |n: DVec3, c: &[DVec3; 4]| Some((n, c[0]));
            let shaft = LinkShaft::new(&a, &b, [faces(na, &a), faces(nb, &b)], 1e-7);
            // A child of `a` (a quarter of it), whose shaft lies in the parent's.
            let child = [a[0], (a[0] + a[1]) / 2.0, (a[0] + a[2]) / 2.0, (a[0] + a[3]) / 2.0];
            let child_shaft = LinkShaft::new(&child, &b, [faces(na, &a), faces(nb, &b)], 1e-7);
            let listed = shaft.candidates(&accel, Some(&(0..clutter.len() as u32).collect::<Vec<_>>()));
            let from_bvh = shaft.candidates(&accel, None);
            let child_list = listed.as_deref().and_then(|l| child_shaft.candidates(&accel, Some(l)));
            let at = |c: &[DVec3; 4], s: f64, t: f64| c[0] + (c[1] - c[0]) * s + (c[3] - c[0]) * t;
            for _ in 0..50 {
                let (x, y) = (at(&a, rng.next_f64(), rng.next_f64()) + na * 1e-7, at(&b, rng.next_f64(), rng.next_f64()) + nb * 1e-7);
                let xc = at(&child, rng.next_f64(), rng.next_f64()) + na * 1e-7;
                // Only segments that leave each piece in front, as a link's rays do.
                let facing = |x: DVec3| (y - x).dot(na) > 0.0 && (x - y).dot(nb) > 0.0;
                for t in 0..clutter.len() as u32 {
                    if facing(x) && accel.occluded(x.as_vec3(), y.as_vec3(), |u| u == t) {
                        blocked += 1;
                        let v = accel.triangle(t).map(|p| p.as_dvec3());
                        assert!(shaft.may_block(&v), "round {round}: triangle {t} blocks a segment but is culled");
                        for list in [&listed, &from_bvh].into_iter().flatten() {
                            assert!(list.contains(&t), "round {round}: triangle {t} blocks a segment but is not listed");
                        }
                    }
                    if child_list.is_some() && facing(xc) && accel.occluded(xc.as_vec3(), y.as_vec3(), |u| u == t) {
                        assert!(child_list.as_ref().unwrap().contains(&t), "round {round}: triangle {t} blocks a child's segment but is not in its list");
                    }
                }
            }
        }
        println!("{blocked} blocked segments");
        assert!(blocked > 1000, "only {blocked} blocked segments: the test says little");
    }
}
