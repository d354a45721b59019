//! Faces that pierce others are split where they cross them: a table leg through a floor, a
//! shelf through a wall. Unsplit, the leg's side is one polygon above and below the floor, and
//! its radiosity carries the room's light to the space below (and the dark below into the room).
//!
//! The rule: a triangle `t` is cut by the plane of the faces it crosses where those faces cover
//! the whole of its crossing (the segment where `t` meets the plane lies inside them, as the leg's
//! crossing lies inside the floor). Where they cover only part of it (the floor crossing a leg's
//! side is a short segment of the floor), the other face is not cut: it is the one pierced.

use glam::{DVec2, DVec3};

use super::index::BoxTree;
use super::split::{self, Piece};
use super::Frame;
use crate::Triangle;

/// What [`split`] did: how many triangles were cut, into how many.
#[derive(Default)]
pub(crate) struct Report {
    pub cut: usize,
    pub pieces: usize,
    /// The first triangle cut (its surface, for the message) and the first one cutting it.
    pub example: Option<(u32, u32)>,
    /// The pieces' corners that lie on the planes they were cut by.
    pub cut_points: Vec<DVec3>,
}

/// A plane met along a whole crossing: unit normal and offset (`n . p = d`).
#[derive(Clone, Copy)]
struct Cut {
    normal: DVec3,
    offset: f64,
}

/// Splits every triangle of `triangles` where it pierces others (see the module's docs);
/// `tolerance` is the distance (m) within which points are on a plane.
pub(crate) fn split(triangles: &mut Vec<Triangle>, tolerance: f64) -> Report {
    let frames: Vec<Frame> = triangles.iter().map(Frame::of).collect();
    let tree = BoxTree::new(frames.iter().map(|f| f.bounds(tolerance)).collect());
    let mut report = Report::default();
    let mut out = Vec::with_capacity(triangles.len());
    for (i, t) in triangles.iter().enumerate() {
        let cuts = cuts_of(i, &frames, &tree, tolerance);
        if cuts.is_empty() {
            out.push(*t);
            continue;
        }
        let mut pieces: Vec<Piece> = vec![split::whole()];
        for cut in &cuts.iter().map(|(c, _)| *c).collect::<Vec<_>>() {
            let at = frames[i].corners.map(|p| cut.normal.dot(p) - cut.offset);
            let values = DVec3::from_array(at);
            pieces = pieces.into_iter().flat_map(|p| {
                let (a, b) = split::clip(&p, values);
                [a, b]
            }).filter(|p| !p.is_empty()).collect();
        }
        let before = out.len();
        for p in &pieces {
            split::triangles(t, p, 1e-9, &mut out);
        }
        for piece in &out[before..] {
            for c in piece.positions.map(|c| c.as_dvec3()) {
                if cuts.iter().any(|(cut, _)| (cut.normal.dot(c) - cut.offset).abs() <= tolerance) {
                    report.cut_points.push(c);
                }
            }
        }
        report.cut += 1;
        report.pieces += out.len() - before;
        report.example.get_or_insert((t.surface, triangles[cuts[0].1 as usize].surface));
    }
    *triangles = out;
    report
}

/// The planes that cut triangle `i`, each with one of the triangles it comes from.
fn cuts_of(i: usize, frames: &[Frame], tree: &BoxTree, tolerance: f64) -> Vec<(Cut, u32)> {
    let t = &frames[i];
    let (lo, hi) = t.bounds(tolerance);
    // Candidates that cross t's plane properly, grouped by their plane, with the part of t's
    // crossing segment each covers.
    let mut planes: Vec<(Cut, Vec<(f64, f64)>, u32)> = Vec::new();
    tree.overlapping(lo, hi, |j| {
        if j as usize == i {
            return;
        }
        let f = &frames[j as usize];
        if f.area <= 0.0 || t.area <= 0.0 || f.normal.dot(t.normal).abs() > 1.0 - 1e-9 {
            return;
        }
        let Some((a, b)) = crossing(t, f.normal, f.offset, tolerance) else { return };
        let Some(covered) = covered_part(a, b, f, tolerance) else { return };
        let same = |c: &Cut| c.normal.dot(f.normal).abs() > 1.0 - 1e-9 && (c.offset - c.normal.dot(f.normal).signum() * f.offset).abs() <= tolerance;
        match planes.iter_mut().find(|(c, _, _)| same(c)) {
            Some((_, parts, _)) => parts.push(covered),
            None => planes.push((Cut { normal: f.normal, offset: f.offset }, vec![covered], j)),
        }
    });
    let mut cuts = Vec::new();
    for (cut, mut parts, j) in planes {
        // Covered from end to end (within a millionth of its length)?
        parts.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut reach = 0.0f64;
        let mut whole = true;
        for (s0, s1) in parts {
            if s0 > reach + 1e-6 {
                whole = false;
                break;
            }
            reach = reach.max(s1);
        }
        if whole && reach >= 1.0 - 1e-6 {
            cuts.push((cut, j));
        }
    }
    cuts
}

/// The segment where triangle `t` crosses the plane `n . p = d`, where its vertices lie on both
/// sides by more than `tolerance` (touching is no crossing).
fn crossing(t: &Frame, n: DVec3, d: f64, tolerance: f64) -> Option<(DVec3, DVec3)> {
    let dist = t.corners.map(|p| n.dot(p) - d);
    let (max, min) = (dist.iter().cloned().fold(f64::NEG_INFINITY, f64::max), dist.iter().cloned().fold(f64::INFINITY, f64::min));
    if !(max > tolerance && min < -tolerance) {
        return None;
    }
    let mut points = Vec::with_capacity(2);
    for k in 0..3 {
        let (p, q) = (t.corners[k], t.corners[(k + 1) % 3]);
        let (dp, dq) = (dist[k], dist[(k + 1) % 3]);
        if dp.abs() <= tolerance {
            points.push(p);
        } else if (dp < 0.0) != (dq < 0.0) && dq.abs() > tolerance {
            points.push(p + (q - p) * (dp / (dp - dq)));
        }
    }
    points.dedup_by(|a, b| a.distance(*b) <= tolerance);
    (points.len() >= 2).then(|| (points[0], points[points.len() - 1]))
}

/// The parameter interval of segment `a`..`b` (which lies in `f`'s plane) inside triangle `f`,
/// widened by `tolerance`; `None` where it misses `f`.
fn covered_part(a: DVec3, b: DVec3, f: &Frame, tolerance: f64) -> Option<(f64, f64)> {
    let (pa, pb) = (f.flat(a), f.flat(b));
    let (mut s0, mut s1) = (0.0f64, 1.0f64);
    for k in 0..3 {
        let (q0, q1) = (f.flat_corners[k], f.flat_corners[(k + 1) % 3]);
        let edge = q1 - q0;
        let inward = DVec2::new(-edge.y, edge.x).normalize_or_zero() * f.orientation;
        // Signed distance inside the edge's line, plus the tolerance.
        let (da, db) = (inward.dot(pa - q0) + tolerance, inward.dot(pb - q0) + tolerance);
        if da < 0.0 && db < 0.0 {
            return None;
        }
        if da < 0.0 {
            s0 = s0.max(da / (da - db));
        } else if db < 0.0 {
            s1 = s1.min(da / (da - db));
        }
    }
    (s1 > s0).then_some((s0, s1))
}
