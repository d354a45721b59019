//! Coincident faces are one sheet (../shared/SCENES.md, "sides"): where triangles overlap in one
//! plane (a partition modelled as two quads back to back, a book standing on a shelf, a duplicated
//! wall), a ray meets the sheet once, and on each side of the overlap exactly one face receives,
//! reflects and emits.
//!
//! Which face shows on a side, at a point: of the faces there that look that way, a face that
//! takes light (a front, or the back of a two-faced material) before a black back; then the
//! smaller triangle (a poster, a rug, a lamp flush with the ceiling: the more particular of the
//! two); then the lower index (exact duplicates). The others are hidden on that side there: rays
//! from that side pass them (they are the sheet's other face, already met), and pass one gives
//! them no polygon. A triangle hidden on part of a side is split where its hiders' edges cross
//! it; one hidden on both sides everywhere is dropped.

use glam::DVec3;

use super::index::BoxTree;
use super::split::{self, Piece};
use super::Frame;
use crate::{Material, Triangle};

/// What [`resolve`] did.
#[derive(Default)]
pub(crate) struct Report {
    /// Pairs of triangles that overlap in one plane.
    pub pairs: usize,
    /// Of those, pairs of different materials, and the first such (its surfaces: the one shown
    /// first).
    pub differing: usize,
    pub example: Option<(u32, u32)>,
    /// Triangles dropped (hidden on both sides), and triangles split.
    pub dropped: usize,
    pub split: usize,
}

/// The face of a triangle on side `side` of its own plane (0: where its normal points).
#[derive(Clone, Copy)]
struct SideFace {
    /// 2: a face that takes light; 1: a black back.
    class: u8,
    area: f64,
    index: u32,
}

impl SideFace {
    /// Whether this face shows before `other` on their common side.
    fn beats(&self, other: &SideFace) -> bool {
        (self.class, -self.area, -(self.index as f64)) > (other.class, -other.area, -(other.index as f64))
    }
}

/// Makes coincident faces of `triangles` one sheet (see the module's docs): sets their hidden
/// sides, splitting and dropping triangles as need be; `materials` by surface.
pub(crate) fn resolve(triangles: &mut Vec<Triangle>, materials: &[&Material], tolerance: f64) -> Report {
    let material = |t: &Triangle| materials[t.surface as usize];
    let frames: Vec<Frame> = triangles.iter().map(Frame::of).collect();
    let tree = BoxTree::new(frames.iter().map(|f| f.bounds(tolerance)).collect());
    let faces = |i: usize, front: bool| SideFace { class: if front || material(&triangles[i]).two_faced() { 2 } else { 1 }, area: frames[i].area, index: i as u32 };
    let mut report = Report::default();
    // Per triangle: the triangles that hide it, on its front side and on its back side.
    let mut hiders: Vec<[Vec<u32>; 2]> = vec![[Vec::new(), Vec::new()]; triangles.len()];
    for i in 0..triangles.len() {
        let t = &frames[i];
        if t.area <= 0.0 {
            continue;
        }
        let (lo, hi) = t.bounds(tolerance);
        tree.overlapping(lo, hi, |j| {
            let j = j as usize;
            if j <= i {
                return;
            }
            let f = &frames[j];
            if f.area <= 0.0 || f.normal.dot(t.normal).abs() < 1.0 - 1e-6 || !coplanar(t, f, tolerance) || !overlap(t, f, tolerance) {
                return;
            }
            report.pairs += 1;
            let (mi, mj) = (material(&triangles[i]), material(&triangles[j]));
            let same_way = f.normal.dot(t.normal) > 0.0;
            // Side 0 of t is the side its front looks to: there t shows its front, and f its
            // front if it looks the same way, else its back.
            for side in 0..2 {
                let (ti, fj) = (faces(i, side == 0), faces(j, (side == 0) == same_way));
                let f_side = if same_way { side } else { 1 - side };
                if fj.beats(&ti) {
                    hiders[i][side].push(j as u32);
                } else {
                    hiders[j][f_side].push(i as u32);
                }
            }
            if !std::ptr::eq(mi, mj) && mi.differs_from(mj) {
                report.differing += 1;
                if report.example.is_none() {
                    let front_winner = if faces(j, same_way).beats(&faces(i, true)) { (triangles[j].surface, triangles[i].surface) } else { (triangles[i].surface, triangles[j].surface) };
                    report.example = Some(front_winner);
                }
            }
        });
    }
    if report.pairs == 0 {
        return report;
    }
    let mut out = Vec::with_capacity(triangles.len());
    for (i, t) in triangles.iter().enumerate() {
        let [front, back] = &hiders[i];
        if front.is_empty() && back.is_empty() {
            out.push(*t);
            continue;
        }
        let frame = &frames[i];
        let edges = |h: u32| edge_functions(frame, &frames[h as usize]);
        // Cut t by every hider's edges, then decide each piece by its centroid.
        let mut pieces: Vec<Piece> = vec![split::whole()];
        let mut all: Vec<u32> = front.iter().chain(back).copied().collect();
        all.sort_unstable();
        all.dedup();
        for &h in &all {
            let lines = edges(h);
            pieces = pieces
                .into_iter()
                .flat_map(|p| {
                    let mut parts = Vec::new();
                    let mut inside = p;
                    for line in &lines {
                        // Inside the hider is where every edge function is at most 0.
                        let (keep, outside) = split::clip(&inside, *line);
                        if !outside.is_empty() {
                            parts.push(outside);
                        }
                        inside = keep;
                        if inside.is_empty() {
                            break;
                        }
                    }
                    if !inside.is_empty() {
                        parts.push(inside);
                    }
                    parts
                })
                .filter(|p| split::share(p) > 1e-9)
                .collect();
        }
        let inside_any = |list: &[u32], b: DVec3| list.iter().any(|&h| edges(h).iter().all(|line| b.dot(*line) < 0.0));
        let decided: Vec<(Piece, [bool; 2])> = pieces
            .into_iter()
            .map(|p| {
                let c = split::centroid(&p);
                let hidden = [inside_any(front, c), inside_any(back, c)];
                (p, hidden)
            })
            .collect();
        if decided.iter().all(|(_, h)| *h == decided[0].1) {
            // One decision for the whole triangle: no split.
            let hidden = decided.first().map_or([false; 2], |d| d.1);
            if hidden == [true; 2] {
                report.dropped += 1;
            } else {
                out.push(Triangle { hidden, ..*t });
            }
            continue;
        }
        report.split += 1;
        for (p, hidden) in decided {
            if hidden == [true; 2] {
                continue;
            }
            let start = out.len();
            split::triangles(t, &p, 1e-9, &mut out);
            for s in &mut out[start..] {
                s.hidden = hidden;
            }
        }
    }
    *triangles = out;
    report
}

/// Whether every vertex of each triangle lies within `tolerance` of the other's plane.
fn coplanar(a: &Frame, b: &Frame, tolerance: f64) -> bool {
    b.corners.iter().all(|p| (a.normal.dot(*p) - a.offset).abs() <= tolerance) && a.corners.iter().all(|p| (b.normal.dot(*p) - b.offset).abs() <= tolerance)
}

/// Whether two coplanar triangles overlap with positive area (more than a millionth of the
/// smaller's), not merely touch along an edge.
fn overlap(a: &Frame, b: &Frame, tolerance: f64) -> bool {
    let mut inside = split::whole();
    for line in edge_functions(a, b) {
        // Shrunk by the tolerance, so that a shared edge is no overlap.
        let (keep, _) = split::clip(&inside, line + DVec3::splat(tolerance));
        inside = keep;
        if inside.is_empty() {
            return false;
        }
    }
    split::share(&inside) * a.area > 1e-6 * a.area.min(b.area)
}

/// The three edge lines of triangle `h`, as affine functions over `t`'s barycentric coordinates:
/// each is the signed distance (m) outside that edge, so a point of `t` is inside `h` where all
/// three are below zero.
fn edge_functions(t: &Frame, h: &Frame) -> [DVec3; 3] {
    let flat_t = t.corners.map(|p| t.flat(p));
    let q = h.corners.map(|p| t.flat(p));
    let orientation = ((q[1] - q[0]).perp_dot(q[2] - q[0])).signum();
    std::array::from_fn(|k| {
        let (a, b) = (q[k], q[(k + 1) % 3]);
        let e = b - a;
        let outward = glam::DVec2::new(e.y, -e.x).normalize_or_zero() * orientation;
        DVec3::new(outward.dot(flat_t[0] - a), outward.dot(flat_t[1] - a), outward.dot(flat_t[2] - a))
    })
}
