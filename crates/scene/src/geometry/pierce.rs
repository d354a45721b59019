//! Faces that pierce others are split where they cross them: a table leg through a floor, a
//! shelf through a wall. Unsplit, the leg's side is one polygon above and below the floor, and
//! its radiosity carries the room's light to the space below (and the dark below into the room).
//!
//! The rule: a triangle `t` is cut by the plane of the faces it crosses where those faces cover
//! the whole of its crossing (the segment where `t` meets the plane lies inside them, as the leg's
//! crossing lies inside the floor). Where they cover only part of it (the floor crossing a leg's
//! side is a short segment of the floor), the other face is not cut: it is the one pierced.
//!
//! Faces that stand on `t` without crossing it are contacts: a wall whose foot lies on a floor
//! that runs on under it (a building on its ground, as the public classroom's floor is its
//! 221 m ground; partitions on a slab). Unsplit, the floor's patches on both sides of the wall
//! are one, and the sunlit ground outside lit the room inside (a generated room on a sunlit
//! ground: 1.74 times too bright). `t` is cut along the line of each such foot, through the
//! pieces of it the foot crosses (not the whole triangle: a line across a 221 m ground for every
//! wall would cut it into strips), where the foot is at least [`CONTACT_SHARE`] of the scene's
//! diagonal long.

use glam::{DVec2, DVec3};

use super::index::BoxTree;
use super::split::{self, Piece};
use super::Frame;
use crate::Triangle;

/// What [`split`] did: how many triangles were cut where they pierce others, into how many
/// (those cut only along feet are not counted), and every cut's edges.
#[derive(Default)]
pub(crate) struct Report {
    pub cut: usize,
    pub pieces: usize,
    /// The first triangle cut (its surface, for the message) and the first one cutting it.
    pub example: Option<(u32, u32)>,
    /// The pieces' edges that lie along a cut: on a plane a triangle was cut by, or on the
    /// foot of a face standing on it.
    pub cut_edges: Vec<[DVec3; 2]>,
}

/// A plane met along a whole crossing: unit normal and offset (`n . p = d`).
#[derive(Clone, Copy)]
struct Cut {
    normal: DVec3,
    offset: f64,
}

/// Where another face stands on a triangle: the plane through its foot normal to the
/// triangle, and the foot's ends (inside the triangle).
#[derive(Clone, Copy)]
struct Contact {
    cut: Cut,
    ends: [DVec3; 2],
}

/// Contacts shorter than this share of the scene's diagonal (a chair's leg on a floor) cut
/// nothing: what passes under them is a sliver's light, and cutting a floor along every leg's
/// foot would multiply its polygons.
const CONTACT_SHARE: f64 = 1e-3;

/// Splits every triangle of `triangles` where it pierces others and along the feet of faces
/// standing on it (see the module's docs);
/// `tolerance` is the distance (m) within which points are on a plane.
pub(crate) fn split(triangles: &mut Vec<Triangle>, tolerance: f64) -> Report {
    let frames: Vec<Frame> = triangles.iter().map(Frame::of).collect();
    let tree = BoxTree::new(frames.iter().map(|f| f.bounds(tolerance)).collect());
    let mut report = Report::default();
    let mut out = Vec::with_capacity(triangles.len());
    let values_of = |frame: &Frame, cut: &Cut| DVec3::from_array(frame.corners.map(|p| cut.normal.dot(p) - cut.offset));
    for (i, t) in triangles.iter().enumerate() {
        let (cuts, contacts) = cuts_of(i, &frames, &tree, tolerance);
        if cuts.is_empty() && contacts.is_empty() {
            out.push(*t);
            continue;
        }
        let mut pieces: Vec<Piece> = vec![split::whole()];
        for (cut, _) in &cuts {
            let values = values_of(&frames[i], cut);
            pieces = pieces.into_iter().flat_map(|p| {
                let (a, b) = split::clip(&p, values);
                [a, b]
            }).filter(|p| !p.is_empty()).collect();
        }
        // A contact cuts only the pieces its foot crosses.
        let mut contacts_cut = Vec::new();
        for (contact, j) in &contacts {
            let values = values_of(&frames[i], &contact.cut);
            let (ends, length) = (contact.ends.map(|p| frames[i].barycentric(p)), contact.ends[0].distance(contact.ends[1]));
            let mut any = false;
            pieces = pieces.into_iter().flat_map(|p| {
                let (lo, hi) = p.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), b| (lo.min(b.dot(values)), hi.max(b.dot(values))));
                let crossed = lo < -tolerance && hi > tolerance && inside_share(&p, ends) * length > tolerance;
                any |= crossed;
                if crossed {
                    let (a, b) = split::clip(&p, values);
                    [a, b]
                } else {
                    [p, Vec::new()]
                }
            }).filter(|p| !p.is_empty()).collect();
            if any {
                contacts_cut.push((*contact, *j));
            }
        }
        if cuts.is_empty() && contacts_cut.is_empty() {
            out.push(*t);
            continue;
        }
        let before = out.len();
        for p in &pieces {
            split::triangles(t, p, 1e-9, &mut out);
        }
        for piece in &out[before..] {
            let c = piece.positions.map(|c| c.as_dvec3());
            for k in 0..3 {
                let edge = [c[k], c[(k + 1) % 3]];
                let on_cut = cuts.iter().any(|(cut, _)| edge.iter().all(|p| (cut.normal.dot(*p) - cut.offset).abs() <= tolerance));
                // Along a foot's line and over the foot (a piece's edge runs on past the foot's
                // ends, to where the line leaves the piece).
                let on_foot = |contact: &Contact| edge.iter().all(|p| (contact.cut.normal.dot(*p) - contact.cut.offset).abs() <= tolerance) && overlap(edge, contact.ends) > tolerance;
                if on_cut || contacts_cut.iter().any(|(contact, _)| on_foot(contact)) {
                    report.cut_edges.push(edge);
                }
            }
        }
        // Cut only along feet is how rooms are built (a block on a floor): no warning.
        if let Some((_, by)) = cuts.first() {
            report.cut += 1;
            report.pieces += out.len() - before;
            report.example.get_or_insert((t.surface, triangles[*by as usize].surface));
        }
    }
    *triangles = out;
    report
}

/// Cuts, or contacts, each with one of the triangles it comes from.
type From<T> = Vec<(T, u32)>;

/// The planes that cut triangle `i` and the faces that stand on it.
fn cuts_of(i: usize, frames: &[Frame], tree: &BoxTree, tolerance: f64) -> (From<Cut>, From<Contact>) {
    let t = &frames[i];
    let (lo, hi) = t.bounds(tolerance);
    // Candidates that cross t's plane properly, grouped by their plane, with the part of t's
    // crossing segment each covers.
    let mut planes: Vec<(Cut, Covered, u32)> = Vec::new();
    let mut contacts = Vec::new();
    let shortest = tolerance / super::SHEET_TOLERANCE * CONTACT_SHARE;
    tree.overlapping(lo, hi, |j| {
        if j as usize == i {
            return;
        }
        let f = &frames[j as usize];
        if f.area <= 0.0 || t.area <= 0.0 || f.normal.dot(t.normal).abs() > 1.0 - 1e-9 {
            return;
        }
        if let Some(contact) = contact(t, f, tolerance).filter(|c| c.ends[0].distance(c.ends[1]) >= shortest) {
            contacts.push((contact, j));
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
    // The widest contacts first, so that a wall's foot cuts before the shorter feet along it.
    contacts.sort_by(|(a, _): &(Contact, u32), (b, _)| b.ends[0].distance(b.ends[1]).total_cmp(&a.ends[0].distance(a.ends[1])));
    (cuts, contacts)
}

/// The parts of a crossing segment covered, as parameter intervals.
type Covered = Vec<(f64, f64)>;

/// Where face `f` stands on triangle `t` without crossing its plane: two of `f`'s corners on
/// `t`'s plane, the third off it, and the edge between them inside `t` for part of its length.
fn contact(t: &Frame, f: &Frame, tolerance: f64) -> Option<Contact> {
    let dist = f.corners.map(|p| t.normal.dot(p) - t.offset);
    let on: Vec<usize> = (0..3).filter(|&k| dist[k].abs() <= tolerance).collect();
    if on.len() != 2 {
        return None;
    }
    let [a, b] = [on[0], on[1]].map(|k| f.corners[k] - t.normal * dist[k]);
    let (s0, s1) = covered_part(a, b, t, tolerance)?;
    let ends = [a + (b - a) * s0, a + (b - a) * s1];
    let normal = t.normal.cross(ends[1] - ends[0]).normalize_or_zero();
    (normal != DVec3::ZERO).then(|| Contact { cut: Cut { normal, offset: normal.dot(ends[0]) }, ends })
}

/// The share of segment `ends` (barycentric points of a triangle) inside convex `piece` of it.
fn inside_share(piece: &Piece, ends: [DVec3; 2]) -> f64 {
    // Clipped against each edge's half-plane, in the barycentric plane (b1, b2).
    let flat = |b: DVec3| DVec2::new(b.y, b.z);
    let (p0, p1) = (flat(ends[0]), flat(ends[1]));
    let turn = orientation(piece);
    let (mut s0, mut s1) = (0.0f64, 1.0f64);
    for k in 0..piece.len() {
        let (q0, q1) = (flat(piece[k]), flat(piece[(k + 1) % piece.len()]));
        let inward = DVec2::new(-(q1 - q0).y, (q1 - q0).x) * turn;
        let (da, db) = (inward.dot(p0 - q0), inward.dot(p1 - q0));
        if da < 0.0 && db < 0.0 {
            return 0.0;
        }
        if da < 0.0 {
            s0 = s0.max(da / (da - db));
        } else if db < 0.0 {
            s1 = s1.min(da / (da - db));
        }
    }
    (s1 - s0).max(0.0)
}

/// +1 where a piece's corners run counter-clockwise in (b1, b2), -1 where clockwise.
fn orientation(piece: &Piece) -> f64 {
    let mut twice = 0.0;
    for k in 0..piece.len() {
        let (p, q) = (piece[k], piece[(k + 1) % piece.len()]);
        twice += p.y * q.z - q.y * p.z;
    }
    if twice >= 0.0 { 1.0 } else { -1.0 }
}

/// The length over which collinear segments `a` and `b` overlap.
fn overlap(a: [DVec3; 2], b: [DVec3; 2]) -> f64 {
    let d = (b[1] - b[0]).normalize_or_zero();
    let (a0, a1) = (d.dot(a[0] - b[0]), d.dot(a[1] - b[0]));
    let (lo, hi) = (a0.min(a1).max(0.0), a0.max(a1).min(b[0].distance(b[1])));
    hi - lo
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
