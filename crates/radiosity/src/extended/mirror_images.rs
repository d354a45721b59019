//! Mirror-image environments (Wallace, Cohen & Greenberg 1987; Rushmeier & Torrance's extended
//! form factors): a receiver sees each source patch reflected through a chain of planar
//! reflectors (mirrors, and each face of a pane). The virtual patch is clipped to the pyramid
//! from the receiver point through each aperture, its exact contour-integral form factor is
//! scaled by the share of unfolded visibility rays that get through, times R' at panes, times
//! the mirrors' colours. Each straight leg is tested against its own shaft ([`Legs`]).

use std::collections::BTreeMap;

use glam::DVec3;
use radray_accel::Accel;
use radray_optics::{reflect, thin_slab};
use rayon::prelude::*;

use super::{Ctx, Plan, Reflector};
use crate::formfactor::point_polygon_form_factor;
use crate::mesh::Mesh;
use crate::quadrature::{element_seed, kernel, patch_polygon, source_points_into};
use crate::visibility::{in_front, segment_pass, shaft_between, transmittance, Shaft};

/// Adds the contributions of every patch seen through `chain` to `acc`.
#[allow(clippy::too_many_arguments)]
pub(super) fn add(cx: &Ctx, e: u32, n: DVec3, recv: &[(DVec3, f64)], chain: &[u32], sources: &ChainSources, points: &mut Vec<(DVec3, f64)>, acc: &mut BTreeMap<u32, DVec3>) {
    let Ctx { plan, mesh, counters, .. } = *cx;
    use std::sync::atomic::Ordering::Relaxed;
    let eps = mesh.diagonal * 1e-9;
    let refl: Vec<&Reflector> = chain.iter().map(|&r| &plan.reflectors[r as usize]).collect();
    if !recv.iter().any(|(x, _)| refl[0].normal.dot(*x - refl[0].corners[0]) > eps) {
        return;
    }
    // Each later reflector must face the receiver as the ones before it show it: the
    // receiver's image through reflectors 0..i in front of reflector i (of 898 chains in a
    // living room's mirror and fireplace glass, most fail this for most receivers).
    let mut images: Vec<DVec3> = recv.iter().map(|(x, _)| *x).collect();
    for i in 1..refl.len() {
        for x in &mut images {
            *x = reflect_point(*x, refl[i - 1].corners[0], refl[i - 1].normal);
        }
        if !images.iter().any(|x| refl[i].normal.dot(*x - refl[i].corners[0]) > eps) {
            return;
        }
    }
    // Apertures in the receiver's (virtual) space: reflector i seen through reflectors 0..i.
    let to_virtual = |mut p: DVec3, upto: usize| {
        for r in refl[..upto].iter().rev() {
            p = reflect_point(p, r.corners[0], r.normal);
        }
        p
    };
    let apertures: Vec<Vec<DVec3>> = (0..refl.len()).map(|i| refl[i].corners.iter().map(|&c| to_virtual(c, i)).collect()).collect();
    let colour: DVec3 = refl.iter().map(|r| r.colour.as_dvec3()).product();
    // For each receiver point, the unit planes (n, d: inside where n . p >= d) of the pyramid
    // through the first aperture and of the aperture's own plane (inside: beyond it): a virtual
    // patch whose bounding sphere is wholly outside one is not seen, with no clipping done.
    let a0 = &apertures[0];
    let a0_centre = a0.iter().copied().sum::<DVec3>() / a0.len() as f64;
    // Far from a virtual patch (beyond 8 element radii) the element is integrated at its
    // centre alone: the form factor varies little across it there, and most virtual patches
    // are that far (behind the mirror). The centre is the last entry.
    let el = &mesh.elements[e as usize];
    let centre = recv.iter().map(|(x, w)| *x * *w).sum::<DVec3>();
    let radius = mesh.rect_corners(el.polygon, el.rect).iter().map(|c| (*c - centre).length()).fold(0.0, f64::max);
    let mut points_and_centre: Vec<(DVec3, f64)> = recv.to_vec();
    points_and_centre.push((centre, 1.0));
    let pyramids: Vec<Vec<(DVec3, f64)>> = points_and_centre
        .iter()
        .map(|&(x, _)| {
            let mut planes = Vec::with_capacity(a0.len() + 1);
            for k in 0..a0.len() {
                let mut n = (a0[k] - x).cross(a0[(k + 1) % a0.len()] - x).normalize_or_zero();
                if n.dot(a0_centre - x) < 0.0 {
                    n = -n;
                }
                planes.push((n, n.dot(x)));
            }
            let na = if refl[0].normal.dot(x - a0[0]) > 0.0 { -refl[0].normal } else { refl[0].normal };
            planes.push((na, na.dot(a0[0])));
            planes
        })
        .collect();
    // Each later aperture must reach into some point's pyramid through the first, or
    // nothing is seen through the chain.
    for a in &apertures[1..] {
        let c = a.iter().copied().sum::<DVec3>() / a.len() as f64;
        let r = a.iter().map(|p| (*p - c).length()).fold(0.0, f64::max);
        if pyramids.iter().all(|planes| planes.iter().any(|&(pn, d)| pn.dot(c) - d < -r)) {
            return;
        }
    }
    // The patches whose virtual images may lie in some point's pyramid, by the chain's sphere
    // tree, or with rows by node by walking the cluster tree, which lumps the clusters seen
    // small enough and opens the others down to polygons; each patch is then tested point by
    // point as before.
    let mut candidates = Vec::new();
    match cx.nodes {
        Some(nodes) => {
            let image = Image { chain, refl: &refl, pyramids: &pyramids, colour };
            walk(cx, nodes, e, n, recv, (centre, radius), &image, sources, &mut candidates, acc);
        }
        None => {
            for planes in &pyramids {
                sources.query(planes, &mut candidates);
            }
        }
    }
    candidates.sort_unstable();
    candidates.dedup();
    for k in candidates {
        let VirtualPatch { j, poly: ref virtual_poly, nv, centre: vc, radius: vr } = sources.patches[k as usize];
        let mut total = 0.0;
        let far = (vc - centre).length() > 8.0 * radius + vr;
        let quadrature = if far { &points_and_centre[recv.len()..] } else { &points_and_centre[..recv.len()] };
        let first = if far { recv.len() } else { 0 };
        for (i, &(x, w)) in quadrature.iter().enumerate() {
            let k = first + i;
            if pyramids[k].iter().any(|&(pn, d)| pn.dot(vc) - d < -vr) {
                continue;
            }
            let mut seen = SmallPoly::new(virtual_poly);
            for a in &apertures {
                seen = clip_to_aperture(seen, x, a);
                if seen.len < 3 {
                    break;
                }
            }
            if seen.len < 3 {
                continue;
            }
            let f = point_polygon_form_factor(x, n, seen.as_slice());
            if f <= 0.0 {
                continue;
            }
            counters.virtual_pairs.fetch_add(1, Relaxed);
            let vis = unfolded_visibility(cx, e, k as u32, x, n, j, nv, chain, &refl, points);
            total += w * f * vis;
        }
        if total > 0.0 {
            let source = match cx.nodes {
                Some(nodes) => match nodes.patch_node.get(j as usize) {
                    Some(&q) if q != u32::MAX => q,
                    _ => continue,
                },
                None => j,
            };
            *acc.entry(source).or_insert(DVec3::ZERO) += colour * total;
        }
    }
}

/// A chain of reflectors as a receiver element sees through it: its reflectors, the pyramids
/// of its receiver points (and centre, last) through the first aperture, and the colour of
/// the chain.
struct Image<'a> {
    chain: &'a [u32],
    refl: &'a [&'a Reflector],
    pyramids: &'a [Vec<(DVec3, f64)>],
    colour: DVec3,
}

impl Image<'_> {
    /// Point `p` of the real scene as the receiver sees it through the chain.
    fn point(&self, p: DVec3) -> DVec3 {
        image_of(p, self.refl)
    }

    fn direction(&self, mut v: DVec3) -> DVec3 {
        for r in self.refl.iter().rev() {
            v -= 2.0 * r.normal.dot(v) * r.normal;
        }
        v
    }
}

/// A virtual cluster is lumped where it may carry wrongly no more than the link threshold and
/// lies wholly inside every receiver point's view through the aperture, or no more than this
/// share of it where the aperture's edge may cut it (its rays then find what the edge hides,
/// as a partly occluded link's find its occluders: [`crate::hierarchy`]'s partial share).
const STRADDLING_SHARE: f64 = 1.0 / 16.0;

/// Walks the cluster tree of `nodes` as seen through `image` from receiver element `e` (of
/// normal `n`, points `recv`, bounding sphere `bound`): a cluster behind the chain's last
/// reflector or outside every point's pyramid is dropped, one small enough as seen (by the
/// links' oracle: reflectance times radiosity times the solid angle of its sphere times the
/// receiver's area, [`STRADDLING_SHARE`]) is lumped into `acc` as one source, the others are
/// opened; the polygons reached are appended to `candidates` (indices into `sources`).
#[allow(clippy::too_many_arguments)]
fn walk(cx: &Ctx, nodes: &super::NodeSources, e: u32, n: DVec3, recv: &[(DVec3, f64)], bound: (DVec3, f64), image: &Image, sources: &ChainSources, candidates: &mut Vec<u32>, acc: &mut BTreeMap<u32, DVec3>) {
    let mesh = cx.mesh;
    if nodes.root == u32::MAX {
        return;
    }
    let last = image.refl[image.refl.len() - 1];
    let el = &mesh.elements[e as usize];
    let weight = crate::hierarchy::luminance(el.reflectance.as_dvec3() + mesh.polygons[el.polygon as usize].transmittance.as_dvec3()).max(1e-3) * el.area * crate::hierarchy::luminance(image.colour);
    let mut stack = vec![nodes.root];
    while let Some(q) = stack.pop() {
        let node = &nodes.nodes[q as usize];
        let (c, r) = (node.centre, node.radius);
        if last.normal.dot(c - last.corners[0]) < -r {
            continue;
        }
        let vc = image.point(c);
        let outside = |planes: &Vec<(DVec3, f64)>| planes.iter().any(|&(pn, d)| pn.dot(vc) - d < -r);
        if image.pyramids.iter().all(outside) {
            continue;
        }
        match &node.kind {
            super::SourceKind::Below => {}
            super::SourceKind::Polygon(j) => {
                if let Some(&k) = sources.by_patch.get(*j as usize).filter(|&&k| k != u32::MAX) {
                    candidates.push(k);
                }
            }
            super::SourceKind::Cluster { children, members } => {
                let d = (vc - bound.0).length() - bound.1;
                let error = if d > r { weight * node.radiosity * (r / d).powi(2) } else { f64::INFINITY };
                let inside = image.refl.len() == 1 && image.pyramids.iter().all(|planes| planes.iter().all(|&(pn, dd)| pn.dot(vc) - dd >= r));
                let threshold = if inside { nodes.epsilon } else { STRADDLING_SHARE * nodes.epsilon };
                if error <= threshold {
                    lump(cx, e, n, recv, image, q, members, acc);
                } else {
                    stack.extend(children.iter().copied());
                }
            }
        }
    }
}

/// Adds cluster `q` (representatives `members`) seen through `image` from receiver element `e`
/// as one source: at each receiver point, the representatives' disc factors in the virtual
/// space (both cosines clamped, each standing for its share of the cluster's area, as a link's
/// to a cluster), times the pass of one unfolded ray to a point of a representative drawn by
/// its share (zero where the ray misses an aperture or is blocked).
#[allow(clippy::too_many_arguments)]
fn lump(cx: &Ctx, e: u32, n: DVec3, recv: &[(DVec3, f64)], image: &Image, q: u32, members: &[super::Member], acc: &mut BTreeMap<u32, DVec3>) {
    let mesh = cx.mesh;
    cx.counters.virtual_clusters.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let last = image.refl[image.refl.len() - 1];
    let chain_seed = image.chain.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &r| (h ^ r as u64).wrapping_mul(0x0100_0000_01b3));
    let mut rng = radray_optics::Rng::new(element_seed(mesh, e), (q as u64) << 32 ^ chain_seed, 0x5EED_0C1A ^ (cx.draw << 40));
    let mut shares = vec![0.0f64; members.len()];
    let mut total = 0.0;
    for &(x, w) in recv {
        let mut f = 0.0;
        for (share, m) in shares.iter_mut().zip(members) {
            *share = 0.0;
            // Only what lies in front of the last reflector and faces it is seen through it.
            if last.normal.dot(m.centre - last.corners[0]) <= 0.0 || m.normal.dot(last.corners[0] - m.centre) <= 0.0 {
                continue;
            }
            let d = image.point(m.centre) - x;
            let r2 = d.length_squared();
            let (cr, cs) = (n.dot(d), -image.direction(m.normal).dot(d));
            if cr > 0.0 && cs > 0.0 && r2 > 0.0 {
                *share = m.stands_for * cr * cs / (r2 * (std::f64::consts::PI * r2 + m.area));
                f += *share;
            }
        }
        if f <= 0.0 {
            continue;
        }
        let mut pick = rng.next_f64() * f;
        let mut chosen = members.len() - 1;
        for (k, s) in shares.iter().enumerate() {
            if pick < *s {
                chosen = k;
                break;
            }
            pick -= s;
        }
        let m = &members[chosen];
        let target = &mesh.elements[m.element as usize];
        let [s0, t0, s1, t1] = mesh.uv_rect(target.polygon, target.rect);
        let (u, v) = (rng.next_f64(), rng.next_f64());
        let y = mesh.polygons[target.polygon as usize].point(s0 + u * (s1 - s0), t0 + v * (t1 - t0));
        if let Some(pass) = unfold(cx, e, x, (y, image.point(y)), None, target.polygon, image.chain, image.refl) {
            total += w * f * pass;
        }
    }
    if total > 0.0 {
        *acc.entry(q).or_insert(DVec3::ZERO) += image.colour * total;
    }
}

/// The kernel-weighted share of rays from `x` to patch `j`, unfolded through `refl`, that pass
/// every reflector's aperture and get through (times R'(theta) at panes, T' through panes).
#[allow(clippy::too_many_arguments)]
fn unfolded_visibility(cx: &Ctx, e: u32, k: u32, x: DVec3, n: DVec3, j: u32, nv: DVec3, chain: &[u32], refl: &[&Reflector], points: &mut Vec<(DVec3, f64)>) -> f64 {
    let Ctx { mesh, source_samples, .. } = *cx;
    for samples in [source_samples.max(1), 4] {
        source_points_into(mesh, j, samples, 1, element_seed(mesh, e), k ^ 0x8000_0000, points);
        let (mut seen, mut total) = (0.0, 0.0);
        for &(y, area) in points.iter() {
            let yv = image_of(y, refl);
            let weight = kernel(x, n, yv, nv).0 * area;
            if weight <= 0.0 {
                continue;
            }
            let Some(pass) = unfold(cx, e, x, (y, yv), Some(j), mesh.patches[j as usize].polygon, chain, refl) else { continue };
            total += weight;
            seen += weight * pass;
        }
        if total > 0.0 {
            return seen / total;
        }
    }
    0.0
}

/// The path from receiver point `x` (of element `e`) to source point `y` (of patch `j` where
/// rows are by patch, of polygon `target`; `yv` its image through `refl`), unfolded through
/// `refl`: none where it misses an aperture, else what gets through (R'(theta) at panes, T'
/// through panes, the opaque surfaces on its straight legs).
#[allow(clippy::too_many_arguments)]
fn unfold(cx: &Ctx, e: u32, x: DVec3, (y, yv): (DVec3, DVec3), j: Option<u32>, target: u32, chain: &[u32], refl: &[&Reflector]) -> Option<f64> {
    let Ctx { plan, mesh, accel, legs, counters, .. } = *cx;
    // Unfold: cross each reflector in turn.
    let (mut o, mut aim) = (x, yv);
    let mut pass = 1.0;
    let mut hits = Vec::with_capacity(refl.len());
    for r in refl {
        let d = aim - o;
        let denom = r.normal.dot(d);
        if denom.abs() <= 1e-300 {
            return None;
        }
        let t = r.normal.dot(r.corners[0] - o) / denom;
        if !(t > 0.0 && t < 1.0) {
            return None;
        }
        let p = o + d * t;
        if !inside(p, &r.corners, r.normal) {
            return None;
        }
        if let Some(ior) = r.pane_ior {
            pass *= thin_slab((denom / d.length()) as f32, ior).0 as f64;
        }
        hits.push(p);
        aim = reflect_point(aim, r.corners[0], r.normal);
        o = p;
    }
    counters.image_rays.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    // The legs: receiver patch -> first reflector, reflector -> reflector, last
    // reflector -> source patch, each tested only against its shaft.
    let receiver_patch = mesh.elements[e as usize].patch;
    let last = chain.len() - 1;
    let mut from = x;
    let triangles = |polygon: u32| mesh.polygons[polygon as usize].triangles;
    let reflector = |k: usize| triangles(refl[k].polygon);
    for (leg, &p) in hits.iter().chain(std::iter::once(&y)).enumerate() {
        let (shaft, a, b) = match leg {
            0 => (legs.patch_reflector.get(&(receiver_patch, chain[0])), triangles(mesh.elements[e as usize].polygon), reflector(0)),
            l if l > last => (j.and_then(|j| legs.patch_reflector.get(&(j, chain[last]))), triangles(target), reflector(last)),
            l => (legs.reflector_pair.get(&(chain[l - 1].min(chain[l]), chain[l - 1].max(chain[l]))), reflector(l - 1), reflector(l)),
        };
        pass *= legs.pass(plan, accel, shaft, [a[0], a[1], b[0], b[1]], from, p);
        if pass <= 0.0 {
            return Some(0.0);
        }
        from = p;
    }
    Some(pass)
}

/// Point `p` of the real scene as seen through the chain `refl` (its image in the last
/// reflector, then in the one before, and so on).
fn image_of(mut p: DVec3, refl: &[&Reflector]) -> DVec3 {
    for r in refl.iter().rev() {
        p = reflect_point(p, r.corners[0], r.normal);
    }
    p
}

pub(super) fn reflect_point(p: DVec3, o: DVec3, n: DVec3) -> DVec3 {
    p - 2.0 * n.dot(p - o) * n
}

/// A small convex polygon on the stack: clipping runs millions of times (a quad clipped by five planes has at most nine corners).
#[derive(Clone, Copy)]
struct SmallPoly {
    len: usize,
    v: [DVec3; 10],
}

impl SmallPoly {
    fn new(points: &[DVec3]) -> SmallPoly {
        let mut p = SmallPoly { len: points.len().min(10), v: [DVec3::ZERO; 10] };
        p.v[..p.len].copy_from_slice(&points[..p.len]);
        p
    }

    fn as_slice(&self) -> &[DVec3] {
        &self.v[..self.len]
    }
}

/// Sutherland-Hodgman: the part of convex `poly` with n . p >= d.
fn clip(poly: &SmallPoly, n: DVec3, d: f64) -> SmallPoly {
    let mut out = SmallPoly { len: 0, v: [DVec3::ZERO; 10] };
    let pts = poly.as_slice();
    for i in 0..pts.len() {
        let (a, b) = (pts[i], pts[(i + 1) % pts.len()]);
        let (ha, hb) = (n.dot(a) - d, n.dot(b) - d);
        if ha >= 0.0 && out.len < 10 {
            out.v[out.len] = a;
            out.len += 1;
        }
        if (ha >= 0.0) != (hb >= 0.0) && out.len < 10 {
            out.v[out.len] = a + (b - a) * (ha / (ha - hb));
            out.len += 1;
        }
    }
    out
}

/// `poly` clipped to what `x` sees through the convex aperture `a`: inside the pyramid from `x`
/// over `a`, and beyond `a`'s plane.
fn clip_to_aperture(poly: SmallPoly, x: DVec3, a: &[DVec3]) -> SmallPoly {
    let centre = a.iter().copied().sum::<DVec3>() / a.len() as f64;
    let mut p = poly;
    for k in 0..a.len() {
        if p.len < 3 {
            return SmallPoly { len: 0, ..p };
        }
        let mut n = (a[k] - x).cross(a[(k + 1) % a.len()] - x);
        if n.dot(centre - x) < 0.0 {
            n = -n;
        }
        p = clip(&p, n, n.dot(x));
    }
    if p.len < 3 {
        return p;
    }
    let na = (a[1] - a[0]).cross(a[2 % a.len()] - a[0]);
    let na = if na.dot(x - a[0]) > 0.0 { -na } else { na };
    clip(&p, na, na.dot(a[0]))
}

/// Whether `p` (on the plane of convex polygon `poly` of normal `n`) lies inside it.
fn inside(p: DVec3, poly: &[DVec3], n: DVec3) -> bool {
    let mut sign = 0.0f64;
    for k in 0..poly.len() {
        let s = n.dot((poly[(k + 1) % poly.len()] - poly[k]).cross(p - poly[k]));
        if s != 0.0 {
            if sign != 0.0 && s.signum() != sign {
                return false;
            }
            sign = s.signum();
        }
    }
    true
}

/// A source patch as a chain shows it: its virtual polygon, normal and bounding sphere.
pub(super) struct VirtualPatch {
    j: u32,
    poly: Vec<DVec3>,
    nv: DVec3,
    centre: DVec3,
    radius: f64,
}

/// A node of a chain's sphere tree: its bounding sphere, and either two children or a range of
/// `ChainSources::order`.
struct SphereNode {
    centre: DVec3,
    radius: f64,
    children: Option<[u32; 2]>,
    range: (u32, u32),
}

/// The patches a chain of reflectors can show (in front of its last reflector and facing it),
/// as virtual patches in a tree of bounding spheres, so that a receiver point's pyramid through
/// the first aperture finds those it may see without trying every patch of the scene: in a
/// building, most are in other rooms.
pub(super) struct ChainSources {
    patches: Vec<VirtualPatch>,
    /// Per patch of the mesh, its index in `patches`, or `u32::MAX` where the chain cannot
    /// show it.
    by_patch: Vec<u32>,
    nodes: Vec<SphereNode>,
    /// Patch indices in tree order.
    order: Vec<u32>,
}

/// Patches per leaf of a chain's sphere tree.
const SPHERE_LEAF: usize = 4;

impl ChainSources {
    pub(super) fn new(plan: &Plan, mesh: &Mesh, chain: &[u32]) -> ChainSources {
        let eps = mesh.diagonal * 1e-9;
        let refl: Vec<&Reflector> = chain.iter().map(|&r| &plan.reflectors[r as usize]).collect();
        let last = refl[refl.len() - 1];
        let mut patches = Vec::new();
        for j in 0..mesh.patches.len() as u32 {
            let patch = &mesh.patches[j as usize];
            let pj = &mesh.polygons[patch.polygon as usize];
            // A receiver may well see its own polygon in a mirror.
            if pj.specular {
                continue;
            }
            // The source must be in front of the last reflector, and face it.
            if !in_front(&patch.corners, last.corners[0], last.normal, eps) || !in_front(&last.corners, patch.corners[0], pj.normal, eps) {
                continue;
            }
            let poly: Vec<DVec3> = patch_polygon(&patch.corners).iter().map(|&c| image_of(c, &refl)).collect();
            let nv = {
                let mut v = pj.normal;
                for r in refl.iter().rev() {
                    v = reflect(v.as_vec3(), r.normal.as_vec3()).as_dvec3();
                }
                v
            };
            let centre = poly.iter().copied().sum::<DVec3>() / poly.len() as f64;
            let radius = poly.iter().map(|p| (*p - centre).length()).fold(0.0, f64::max);
            patches.push(VirtualPatch { j, poly, nv, centre, radius });
        }
        let mut by_patch = vec![u32::MAX; mesh.patches.len()];
        for (k, p) in patches.iter().enumerate() {
            by_patch[p.j as usize] = k as u32;
        }
        let mut sources = ChainSources { order: (0..patches.len() as u32).collect(), patches, by_patch, nodes: Vec::new() };
        if !sources.patches.is_empty() {
            let n = sources.order.len();
            sources.build(0, n);
        }
        sources
    }

    /// Builds the node over `order[start..end]` (median split along the longest axis of the
    /// centres); returns its index.
    fn build(&mut self, start: usize, end: usize) -> u32 {
        let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
        for &k in &self.order[start..end] {
            lo = lo.min(self.patches[k as usize].centre);
            hi = hi.max(self.patches[k as usize].centre);
        }
        let centre = (lo + hi) * 0.5;
        let radius = self.order[start..end].iter().map(|&k| (self.patches[k as usize].centre - centre).length() + self.patches[k as usize].radius).fold(0.0, f64::max);
        let id = self.nodes.len() as u32;
        self.nodes.push(SphereNode { centre, radius, children: None, range: (start as u32, end as u32) });
        if end - start > SPHERE_LEAF {
            let axis = (hi - lo).max_position();
            let patches = &self.patches;
            self.order[start..end].sort_by(|&a, &b| patches[a as usize].centre[axis].total_cmp(&patches[b as usize].centre[axis]).then(a.cmp(&b)));
            let mid = (start + end) / 2;
            let (l, r) = (self.build(start, mid), self.build(mid, end));
            self.nodes[id as usize].children = Some([l, r]);
        }
        id
    }

    /// Appends to `out` the patches (indices into `patches`) whose bounding spheres are not
    /// wholly outside one of `planes` (inside where n . p >= d).
    fn query(&self, planes: &[(DVec3, f64)], out: &mut Vec<u32>) {
        if self.nodes.is_empty() {
            return;
        }
        let mut stack = vec![0u32];
        while let Some(k) = stack.pop() {
            let node = &self.nodes[k as usize];
            if planes.iter().any(|&(n, d)| n.dot(node.centre) - d < -node.radius) {
                continue;
            }
            match node.children {
                Some([l, r]) => stack.extend([l, r]),
                None => out.extend_from_slice(&self.order[node.range.0 as usize..node.range.1 as usize]),
            }
        }
    }
}

/// The shafts of the straight legs of mirror-image paths, computed once per solve round: from
/// each diffuse patch to each reflector (a path's first and last legs) and between reflectors
/// (its middle legs). A leg whose shaft is empty is unoccluded and casts no ray.
pub(super) struct Legs {
    patch_reflector: std::collections::HashMap<(u32, u32), Shaft>,
    reflector_pair: std::collections::HashMap<(u32, u32), Shaft>,
    /// Whether the shafts were built: without them (rows by element, for the hierarchy, whose
    /// coarsest patches are whole polygons: a shaft from a wall across a building to a mirror
    /// holds thousands of triangles, and there are patches times reflectors of them) every leg
    /// is traced through the whole BVH, its two ends' own triangles left out.
    built: bool,
}

impl Legs {
    /// No shafts: every leg traced through the whole BVH.
    pub(super) fn none() -> Legs {
        Legs { patch_reflector: Default::default(), reflector_pair: Default::default(), built: false }
    }

    pub(super) fn new(plan: &Plan, mesh: &Mesh, accel: &Accel) -> Legs {
        let eps = mesh.diagonal * 1e-9;
        let piece = |r: &Reflector| (r.corners.clone(), r.normal, mesh.polygons[r.polygon as usize].triangles);
        let pairs: Vec<(u32, u32)> = (0..mesh.patches.len() as u32)
            .filter(|&j| !mesh.polygons[mesh.patches[j as usize].polygon as usize].specular)
            .flat_map(|j| (0..plan.reflectors.len() as u32).map(move |r| (j, r)))
            .filter(|&(j, r)| {
                let (patch, refl) = (&mesh.patches[j as usize], &plan.reflectors[r as usize]);
                in_front(&patch.corners, refl.corners[0], refl.normal, eps) && in_front(&refl.corners, patch.corners[0], mesh.polygons[patch.polygon as usize].normal, eps)
            })
            .collect();
        let patch_reflector = pairs
            .par_iter()
            .map(|&(j, r)| {
                let patch = &mesh.patches[j as usize];
                let poly = &mesh.polygons[patch.polygon as usize];
                let (rc, rn, rt) = piece(&plan.reflectors[r as usize]);
                let own = [poly.triangles[0], poly.triangles[1], rt[0], rt[1]];
                ((j, r), shaft_between(mesh, accel, (&patch.corners, poly.normal), (&rc, rn), own))
            })
            .collect();
        let mut reflector_pair = std::collections::HashMap::new();
        for chain in plan.chains.iter().filter(|c| c.len() > 1) {
            for w in chain.windows(2) {
                let key = (w[0].min(w[1]), w[0].max(w[1]));
                reflector_pair.entry(key).or_insert_with(|| {
                    let (ac, an, at) = piece(&plan.reflectors[key.0 as usize]);
                    let (bc, bn, bt) = piece(&plan.reflectors[key.1 as usize]);
                    shaft_between(mesh, accel, (&ac, an), (&bc, bn), [at[0], at[1], bt[0], bt[1]])
                });
            }
        }
        Legs { patch_reflector, reflector_pair, built: true }
    }

    /// What gets through the straight leg `from` -> `to` whose shaft is `shaft` (none: the
    /// whole scene; without shafts built, the whole scene but the triangles `own` of the two
    /// pieces the leg joins).
    fn pass(&self, plan: &Plan, accel: &Accel, shaft: Option<&Shaft>, own: [u32; 4], from: DVec3, to: DVec3) -> f64 {
        match shaft {
            Some(shaft) => segment_pass(accel, &plan.panes, &shaft.candidates, shaft.own, from, to),
            None if !self.built => crate::visibility::pass_skipping(accel, &plan.panes, |t| own.contains(&t), from, to),
            None => transmittance(accel, &plan.panes, from, to),
        }
    }
}


#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clipping_to_an_aperture_keeps_what_is_seen_through_it() {
        // A unit-square aperture at z = 1 seen from the origin; a big square at z = 2 behind it.
        let a = vec![DVec3::new(-0.5, -0.5, 1.0), DVec3::new(0.5, -0.5, 1.0), DVec3::new(0.5, 0.5, 1.0), DVec3::new(-0.5, 0.5, 1.0)];
        let big = vec![DVec3::new(-5.0, -5.0, 2.0), DVec3::new(5.0, -5.0, 2.0), DVec3::new(5.0, 5.0, 2.0), DVec3::new(-5.0, 5.0, 2.0)];
        let seen = clip_to_aperture(SmallPoly::new(&big), DVec3::ZERO, &a);
        let (lo, hi) = seen.as_slice().iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| (lo.min(p.x), hi.max(p.x)));
        assert!((lo + 1.0).abs() < 1e-9 && (hi - 1.0).abs() < 1e-9, "{:?}", seen.as_slice());
        // A polygon in front of the aperture is not seen through it.
        let near = vec![DVec3::new(-0.1, -0.1, 0.5), DVec3::new(0.1, -0.1, 0.5), DVec3::new(0.0, 0.1, 0.5)];
        assert!(clip_to_aperture(SmallPoly::new(&near), DVec3::ZERO, &a).len < 3);
    }

    #[test]
    fn inside_convex_polygon() {
        let sq = [DVec3::new(0.0, 0.0, 0.0), DVec3::new(1.0, 0.0, 0.0), DVec3::new(1.0, 1.0, 0.0), DVec3::new(0.0, 1.0, 0.0)];
        assert!(inside(DVec3::new(0.5, 0.5, 0.0), &sq, DVec3::Z));
        assert!(!inside(DVec3::new(1.5, 0.5, 0.0), &sq, DVec3::Z));
    }
}
