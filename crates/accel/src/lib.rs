//! radray-accel: ray queries over the scene's input triangles, on obvhs BVHs.
//!
//! [`Accel`] owns a compressed-wide BVH (obvhs `CwBvh`) for rays and a binary BVH (`Bvh2`) for
//! box-overlap queries, both built over the *input* triangles (never over radiosity elements:
//! many small coplanar triangles traverse several times slower). Queries are in world space;
//! inside, everything is traced in coordinates scaled so the bounding-box diagonal is
//! [`NORMALISED_DIAGONAL`], which makes obvhs's absolute node-entry clamp of 1e-4 about 1e-7 of the
//! scene, i.e. float precision, at any scene scale. Triangles are tested with the watertight
//! algorithm of Woop, Benthin and Wald (2013), since obvhs's own test lets rays slip through
//! shared edges. Triangle ids in and out are the caller's (input order), not obvhs's.
//!
//! Alpha-masked surfaces (leaves, grilles) are cut here, once for every query of both passes: a
//! hit on a masked triangle counts only where the cutout test given to [`Accel::with_cutouts`]
//! says the surface is there.
//!
//! Self-intersection is avoided without ray offsets: callers pass a filter that skips the
//! triangles of the surfaces a ray leaves from and aims at (planar polygons cannot occlude rays
//! between their own points), so an occluder 1e-6 of the scene away still occludes.

mod watertight;

use std::time::Duration;

use glam::{Vec2, Vec3, Vec3A};
use obvhs::aabb::Aabb;
use obvhs::bvh2::Bvh2;
use obvhs::cwbvh::CwBvh;
use obvhs::ray::Ray;
use obvhs::triangle::Triangle as ObvhsTriangle;
use obvhs::BvhBuildParams;

pub use watertight::WatertightRay;

/// The bounding-box diagonal of the coordinates rays are traced in.
pub const NORMALISED_DIAGONAL: f32 = 1024.0;

/// A closest hit: the caller's triangle id, the distance along the (unit, world-space) ray and the
/// barycentric weights of vertices 1 and 2.
#[derive(Clone, Copy, Debug)]
pub struct Hit {
    pub triangle: u32,
    pub t: f32,
    pub barycentric: Vec2,
}

/// Counts of what a query did, for benchmarks and reports.
#[derive(Clone, Copy, Debug, Default)]
pub struct BuildStats {
    pub triangles: usize,
    pub build_time: Duration,
}

/// A visibility segment prepared for tracing.
struct Segment {
    origin: Vec3A,
    dir: Vec3A,
    end: Vec3A,
    ray: WatertightRay,
    tmin: f32,
    tmax: f32,
}

/// Ray and box queries over a fixed set of triangles.
pub struct Accel {
    cwbvh: CwBvh,
    bvh2: Bvh2,
    /// Normalised triangles in `cwbvh.primitive_indices` order.
    ordered: Vec<[Vec3A; 3]>,
    /// The caller's id of each entry of `ordered`.
    ordered_ids: Vec<u32>,
    /// The caller's id of each of `bvh2`'s primitives is its index; normalised triangles.
    tris: Vec<[Vec3A; 3]>,
    /// The triangles as given, in world space.
    world: Vec<[Vec3; 3]>,
    /// Each normalised triangle's plane: unit normal and offset (zero normal when degenerate).
    planes: Vec<(Vec3A, f32)>,
    origin: Vec3,
    scale: f32,
    /// Per caller id, whether the triangle is masked (empty: none is).
    masked: Vec<bool>,
    /// Whether a masked triangle is there at a hit's barycentric coordinates.
    cutout: Option<Box<Cutout>>,
    /// Per caller id, its hidden faces (bit 0 the front, bit 1 the back), which rays from that
    /// side pass (empty: no face is hidden).
    hidden: Vec<u8>,
    pub stats: BuildStats,
}

/// The test of a masked triangle: `(id, barycentric)` to whether the surface is there.
pub type Cutout = dyn Fn(u32, Vec2) -> bool + Send + Sync;

impl Accel {
    /// Builds the BVHs over `triangles` (world space; ids are their indices).
    pub fn new(triangles: &[[Vec3; 3]]) -> Accel {
        let mut min = Vec3::splat(f32::INFINITY);
        let mut max = Vec3::splat(f32::NEG_INFINITY);
        for t in triangles {
            for p in t {
                min = min.min(*p);
                max = max.max(*p);
            }
        }
        if triangles.is_empty() {
            (min, max) = (Vec3::ZERO, Vec3::ONE);
        }
        let diagonal = (max - min).length().max(f32::MIN_POSITIVE * 1e6);
        let origin = (min + max) * 0.5;
        let scale = NORMALISED_DIAGONAL / diagonal;
        let tris: Vec<[Vec3A; 3]> = triangles.iter().map(|t| t.map(|p| Vec3A::from((p - origin) * scale))).collect();
        let obvhs_tris: Vec<ObvhsTriangle> = tris.iter().map(|t| ObvhsTriangle { v0: t[0], v1: t[1], v2: t[2] }).collect();
        let mut build_time = Duration::default();
        let (cwbvh, bvh2) = if obvhs_tris.is_empty() {
            (CwBvh::default(), Bvh2::default())
        } else {
            let cw = obvhs::cwbvh::builder::build_cwbvh_from_tris(&obvhs_tris, BvhBuildParams::fast_build(), &mut build_time);
            let b2 = obvhs::bvh2::builder::build_bvh2_from_tris(&obvhs_tris, BvhBuildParams::fast_build(), &mut build_time);
            (cw, b2)
        };
        let planes = tris
            .iter()
            .map(|t| {
                let n = (t[1] - t[0]).cross(t[2] - t[0]).normalize_or_zero();
                (n, n.dot(t[0]))
            })
            .collect();
        let ordered_ids: Vec<u32> = cwbvh.primitive_indices.clone();
        let ordered = ordered_ids.iter().map(|&i| tris[i as usize]).collect();
        Accel { cwbvh, bvh2, ordered, ordered_ids, tris, world: triangles.to_vec(), planes, origin, scale, masked: Vec::new(), cutout: None, hidden: Vec::new(), stats: BuildStats { triangles: triangles.len(), build_time } }
    }

    /// Cuts holes: triangle `t` with `masked[t]` is hit only where `present(t, barycentric)`.
    pub fn with_cutouts(mut self, masked: Vec<bool>, present: impl Fn(u32, Vec2) -> bool + Send + Sync + 'static) -> Accel {
        if masked.iter().any(|&m| m) {
            self.masked = masked;
            self.cutout = Some(Box::new(present));
        }
        self
    }

    /// Hides faces: a ray meets triangle `t`'s front only if `hidden[t][0]` is false, its back
    /// only if `hidden[t][1]` is (the other face of a sheet of coincident triangles shows there,
    /// `radray_scene::Triangle::hidden`).
    pub fn with_hidden_faces(mut self, hidden: &[[bool; 2]]) -> Accel {
        if hidden.iter().any(|h| h[0] || h[1]) {
            self.hidden = hidden.iter().map(|h| h[0] as u8 | (h[1] as u8) << 1).collect();
        }
        self
    }

    /// Whether a hit on triangle `id` at barycentric `b`, by a ray along `dir` (in traced
    /// coordinates), is not there: a hole cut by a mask, or a hidden face.
    #[inline]
    fn cut(&self, id: u32, b: Vec2, dir: Vec3A) -> bool {
        if let Some(&faces) = self.hidden.get(id as usize).filter(|&&f| f != 0) {
            let n = self.planes[id as usize].0;
            let back = n.dot(dir) > 0.0;
            if faces & (1 << back as u8) != 0 {
                return true;
            }
        }
        match &self.cutout {
            Some(present) => self.masked.get(id as usize).copied().unwrap_or(false) && !present(id, b),
            None => false,
        }
    }

    fn to_local(&self, p: Vec3) -> Vec3A {
        Vec3A::from((p - self.origin) * self.scale)
    }

    /// Whether the open segment from `from` to `to` hits a triangle for which `consider` is true.
    pub fn occluded(&self, from: Vec3, to: Vec3, consider: impl Fn(u32) -> bool) -> bool {
        self.occluded_in(self.segment(from, to), consider)
    }

    /// [`Accel::occluded`] from a point off every surface (see
    /// [`Accel::transmittance_off_surface`]): every crossing after it counts.
    pub fn occluded_off_surface(&self, from: Vec3, to: Vec3, consider: impl Fn(u32) -> bool) -> bool {
        let seg = self.segment(from, to).map(|mut s| {
            s.tmin = 0.0;
            s
        });
        self.occluded_in(seg, consider)
    }

    fn occluded_in(&self, seg: Option<Segment>, consider: impl Fn(u32) -> bool) -> bool {
        if self.ordered.is_empty() {
            return false;
        }
        let Some(seg) = seg else { return false };
        let (wray, tmin, tmax) = (seg.ray, seg.tmin, seg.tmax);
        let ray = Ray::new(seg.origin, seg.dir, tmin, tmax);
        !self.cwbvh.ray_traverse_miss(ray, |_, i| {
            let id = self.ordered_ids[i];
            if !consider(id) {
                return f32::INFINITY;
            }
            match wray.intersect(&self.ordered[i]) {
                Some((t, b)) if t > tmin && t < tmax && !self.cut(id, b, seg.dir) => t,
                _ => f32::INFINITY,
            }
        })
    }

    /// The product of `pass(triangle, direction)` over every triangle the open segment from
    /// `from` to `to` crosses (`direction` is the segment's world-space unit direction): how much
    /// of a straight ray gets through the transmitters on its way, 0 as soon as a factor is 0.
    /// Triangles for which `pass` is never asked are those the segment misses.
    pub fn transmittance(&self, from: Vec3, to: Vec3, pass: impl FnMut(u32, Vec3) -> f32) -> f32 {
        self.transmittance_in(self.segment(from, to), pass)
    }

    /// [`Accel::transmittance`] from a point `from` that lies off every surface (a shading
    /// point moved along its normal, as pass two's shadow rays start): every crossing after it
    /// counts, however near. From a point beside a corner (a wall's point a micrometre from the
    /// next wall) the segment's usual margin let sunlight through the seam.
    pub fn transmittance_off_surface(&self, from: Vec3, to: Vec3, pass: impl FnMut(u32, Vec3) -> f32) -> f32 {
        let seg = self.segment(from, to).map(|mut s| {
            s.tmin = 0.0;
            s
        });
        self.transmittance_in(seg, pass)
    }

    fn transmittance_in(&self, seg: Option<Segment>, mut pass: impl FnMut(u32, Vec3) -> f32) -> f32 {
        if self.ordered.is_empty() {
            return 1.0;
        }
        let Some(seg) = seg else { return 1.0 };
        let world_dir = Vec3::from(seg.dir);
        let ray = Ray::new(seg.origin, seg.dir, seg.tmin, seg.tmax);
        let mut product = 1.0f32;
        self.cwbvh.ray_traverse_miss(ray, |_, i| match seg.ray.intersect(&self.ordered[i]) {
            Some((t, b)) if t > seg.tmin && t < seg.tmax && !self.cut(self.ordered_ids[i], b, seg.dir) => {
                product *= pass(self.ordered_ids[i], world_dir);
                if product > 0.0 {
                    f32::INFINITY
                } else {
                    t
                }
            }
            _ => f32::INFINITY,
        });
        product.max(0.0)
    }

    /// [`Accel::transmittance`] over `candidates` (sorted ids) only.
    pub fn transmittance_among(&self, from: Vec3, to: Vec3, candidates: &[u32], mut pass: impl FnMut(u32, Vec3) -> f32) -> f32 {
        if candidates.is_empty() {
            return 1.0;
        }
        if candidates.len() > 24 {
            return self.transmittance(from, to, |t, d| if candidates.binary_search(&t).is_ok() { pass(t, d) } else { 1.0 });
        }
        let Some(seg) = self.segment(from, to) else { return 1.0 };
        let world_dir = Vec3::from(seg.dir);
        let mut product = 1.0f32;
        for &c in candidates {
            if self.crosses(&seg, c) {
                product *= pass(c, world_dir);
                if !(product > 0.0) {
                    return 0.0;
                }
            }
        }
        product
    }

    /// The world-space vertices of triangle `t`.
    pub fn triangle(&self, t: u32) -> [Vec3; 3] {
        self.world[t as usize]
    }

    /// Whether the open segment from `from` to `to` hits one of `candidates` (sorted ids): a
    /// shaft's short candidate list is tested directly, a long one through the BVH.
    pub fn occluded_among(&self, from: Vec3, to: Vec3, candidates: &[u32]) -> bool {
        self.occluded_among_but(from, to, candidates, |_| true)
    }

    /// [`Accel::occluded_among`] over the candidates for which `consider` is true.
    pub fn occluded_among_but(&self, from: Vec3, to: Vec3, candidates: &[u32], consider: impl Fn(u32) -> bool) -> bool {
        if candidates.is_empty() {
            return false;
        }
        if candidates.len() > 24 {
            return self.occluded(from, to, |t| consider(t) && candidates.binary_search(&t).is_ok());
        }
        // The exact test's ray is set up only once a candidate's plane separates the ends: most
        // segments of a shaft pass every candidate's plane on one side.
        let (a, b) = (self.to_local(from), self.to_local(to));
        let mut seg = None;
        for &c in candidates {
            if !self.straddles(a, b, c) || !consider(c) {
                continue;
            }
            let seg = match &seg {
                Some(s) => s,
                None => match self.segment(from, to) {
                    Some(s) => seg.insert(s),
                    None => return false,
                },
            };
            if self.hits(seg, c) {
                return true;
            }
        }
        false
    }

    /// Whether the local points `a` and `b` are not both more than 1e-3 (about 1e-6 of the scene)
    /// to the same side of triangle `c`'s plane: otherwise the segment between cannot cross it,
    /// whatever the rounding.
    #[inline]
    fn straddles(&self, a: Vec3A, b: Vec3A, c: u32) -> bool {
        let (n, d) = self.planes[c as usize];
        let (da, db) = (n.dot(a) - d, n.dot(b) - d);
        !((da > 1e-3 && db > 1e-3) || (da < -1e-3 && db < -1e-3))
    }

    /// Whether `seg` crosses triangle `c`: most candidates of a shaft are rejected by their plane
    /// ([`Accel::straddles`]) before the watertight test.
    #[inline]
    fn crosses(&self, seg: &Segment, c: u32) -> bool {
        self.straddles(seg.origin, seg.end, c) && self.hits(seg, c)
    }

    /// The watertight test of `seg` against triangle `c`.
    #[inline]
    fn hits(&self, seg: &Segment, c: u32) -> bool {
        matches!(seg.ray.intersect(&self.tris[c as usize]), Some((t, b)) if t > seg.tmin && t < seg.tmax && !self.cut(c, b, seg.dir))
    }

    /// The open segment from `from` to `to` in traced coordinates, or `None` if it is empty.
    /// Hits within a relative 1e-6 of either end are the endpoints' own surfaces (or touch them),
    /// so the segment's t range leaves them out.
    fn segment(&self, from: Vec3, to: Vec3) -> Option<Segment> {
        let origin = self.to_local(from);
        let d = self.to_local(to) - origin;
        let len = d.length();
        if !(len > 0.0) {
            return None;
        }
        let dir = d / len;
        let near = len * 1e-6;
        Some(Segment { origin, dir, end: origin + d, ray: WatertightRay::new(origin, dir), tmin: near, tmax: len - near })
    }

    /// The closest hit along the world-space ray `origin + t * direction` (`direction` unit) with
    /// `t` in `(0, tmax)`, among triangles for which `consider` is true.
    pub fn intersect(&self, origin: Vec3, direction: Vec3, tmax: f32, consider: impl Fn(u32) -> bool) -> Option<Hit> {
        if self.ordered.is_empty() {
            return None;
        }
        let a = self.to_local(origin);
        let dir = Vec3A::from(direction.normalize());
        let wray = WatertightRay::new(a, dir);
        let local_tmax = if tmax.is_finite() { tmax * self.scale } else { f32::INFINITY };
        let ray = Ray::new(a, dir, 0.0, local_tmax);
        let mut hit = obvhs::ray::RayHit::none();
        let mut best_bary = Vec2::ZERO;
        let found = self.cwbvh.ray_traverse(ray, &mut hit, |r, i| {
            let id = self.ordered_ids[i];
            if !consider(id) {
                return f32::INFINITY;
            }
            match wray.intersect(&self.ordered[i]) {
                Some((t, bary)) if t > 0.0 && t < r.tmax && !self.cut(id, bary, dir) => {
                    best_bary = bary;
                    t
                }
                _ => f32::INFINITY,
            }
        });
        // `best_bary` is from the last accepted candidate, which is the closest: each accepted
        // candidate shrinks tmax, so a later acceptance is always nearer.
        found.then(|| Hit { triangle: self.ordered_ids[hit.primitive_id as usize], t: hit.t / self.scale, barycentric: best_bary })
    }

    /// Calls `f` with the id of every triangle in the BVH's leaves whose world-space boxes
    /// `(min, max)` `keep` accepts (a region's test of boxes: whatever might hold a part of
    /// it), until `f` returns false. Inner boxes `keep` rejects are not entered.
    pub fn triangles_where(&self, keep: impl Fn(Vec3, Vec3) -> bool, mut f: impl FnMut(u32) -> bool) {
        let nodes = &self.bvh2.nodes;
        if nodes.is_empty() {
            return;
        }
        let world = |a: &Aabb| (Vec3::from(a.min) / self.scale + self.origin, Vec3::from(a.max) / self.scale + self.origin);
        let mut stack = vec![0u32];
        while let Some(i) = stack.pop() {
            let node = &nodes[i as usize];
            let (lo, hi) = world(node.aabb());
            if !keep(lo, hi) {
                continue;
            }
            if node.is_leaf() {
                for k in node.first_index..node.first_index + node.prim_count {
                    if !f(self.bvh2.primitive_indices[k as usize]) {
                        return;
                    }
                }
            } else {
                stack.push(node.first_index + 1);
                stack.push(node.first_index);
            }
        }
    }

    /// Calls `f` with the id of every triangle whose bounding box overlaps the world-space box
    /// `(min, max)` (a superset of the triangles that intersect it), until `f` returns false.
    pub fn overlapping(&self, min: Vec3, max: Vec3, mut f: impl FnMut(u32) -> bool) {
        if self.tris.is_empty() {
            return;
        }
        let query = Aabb::new(self.to_local(min), self.to_local(max));
        self.bvh2.aabb_traverse(query, |bvh, node_index| {
            let node = &bvh.nodes[node_index as usize];
            for k in node.first_index..node.first_index + node.prim_count {
                let id = bvh.primitive_indices[k as usize];
                let t = &self.tris[id as usize];
                let tb = Aabb::from_points(t);
                if tb.intersect_aabb(&query) && !f(id) {
                    return false;
                }
            }
            true
        });
    }
}
