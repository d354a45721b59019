//! Ray-cast extended form factors (Sillion & Puech 1989's generalisation of Rushmeier &
//! Torrance's): from each receiver point, rays uniform in the cone of a ray-cast object's
//! bounding sphere that hit the object first are followed through reflection and refraction
//! (by [`radray_optics::scatter`], choosing one branch by Russian roulette) until they reach a
//! diffuse surface or the depth is spent; the patch reached gets the ray's share of the cone,
//! times the colours met. Relays (planar mirrors and panes on the way to an object) count only
//! paths that go on to meet a real object.

use std::collections::BTreeMap;

use glam::{DVec3, Vec2, Vec3};
use radray_accel::Accel;
use radray_optics::sampling::{cosine_hemisphere, uniform_cone};
use radray_optics::{sample_shaded, Rng, Transport};
use radray_scene::{MaterialKind, Scene};

use super::{Ctx, Plan, RayObject};
use crate::mesh::{Face, Mesh};

/// Adds what rays from the receiver stratum `cell` (a rectangle of `poly`'s (u, v), of
/// quadrature weight `w`) through ray-cast object `object` reach to `acc`, and to `shot` the
/// irradiance they take from the emission of emitters whose light through the objects is shot
/// instead ([`super::caustics`]). Each ray leaves from a point of its own in the stratum: what a
/// receiver sees through a lens (the floor's caustic, magnified in a glass sphere seen from the
/// ceiling) changes fast across it, and rays from one point each left the ceiling 1.6% apart
/// between seeds whatever their number.
#[allow(clippy::too_many_arguments)]
pub(super) fn add(cx: &Ctx, poly: &crate::mesh::Polygon, cell: [f64; 4], n: DVec3, w: f64, o: u32, object: &RayObject, rng: &mut Rng, acc: &mut BTreeMap<u32, DVec3>, shot: &mut DVec3) {
    let Ctx { plan, scene, mesh, accel, counters, .. } = *cx;
    let rays = plan.settings.rays.max(1);
    let own = poly.triangles;
    let [u0, v0, u1, v1] = cell;
    for r in 0..rays {
        let x = poly.point(u0 + (u1 - u0) * rng.next_f64(), v0 + (v1 - v0) * rng.next_f64());
        // The cones to sample: one per target sphere in front of x; inside one, the hemisphere.
        let cones = cones_from(x, n, &object.targets);
        let hemisphere = cones.iter().flatten().any(|c| c.1 < -1.0);
        let cones: Vec<(DVec3, f64)> = if hemisphere { vec![(n, -2.0)] } else { cones.into_iter().flatten().collect() };
        counters.ray_cast_paths.fetch_add(cones.len() as u64, std::sync::atomic::Ordering::Relaxed);
        for (k, &(axis, cos_max)) in cones.iter().enumerate() {
            let solid = 2.0 * std::f64::consts::PI * (1.0 - cos_max);
            let (s1, s2) = ((r as f64 + rng.next_f64()) / rays as f64, rng.next_f64());
            let (dir, weight) = if hemisphere {
                // Cosine-weighted hemisphere: each ray carries 1 / rays of the form factor.
                (cosine_hemisphere(axis, s1, s2), 1.0 / rays as f64)
            } else {
                let d = uniform_cone(axis, cos_max, s1, s2);
                let c = n.dot(d);
                // Where cones overlap, a direction belongs to the first that holds it, so the
                // union is counted once.
                if c <= 0.0 || cones[..k].iter().any(|&(a, cm)| d.dot(a) >= cm) {
                    continue;
                }
                (d, solid * c / (std::f64::consts::PI * rays as f64))
            };
            let origin = x.as_vec3();
            let Some(hit) = accel.intersect(origin, dir.as_vec3(), f32::INFINITY, |t| t != own[0] && t != own[1]) else { continue };
            if plan.object_of_surface[cx.scene.triangles[hit.triangle as usize].surface as usize] != o {
                continue;
            }
            let Some(end) = follow(plan, scene, mesh, accel, origin, dir.as_vec3(), hit, rng, Transport::Radiance) else { continue };
            // A relay's path counts only if it met a real object: the rest are the images'.
            if !(end.met || !object.relay) {
                continue;
            }
            let Some(j) = source_of(cx, end.polygon, end.point) else { continue };
            let f = end.colour.as_dvec3() * (w * weight);
            *acc.entry(j).or_insert(DVec3::ZERO) += f;
            let p = &mesh.polygons[end.polygon as usize];
            if plan.shoots(p.surface) {
                let detail = crate::mesh::locate(scene, p.triangles, end.point.as_dvec3()).map_or(Vec3::ONE, |(t, b)| scene.emission_detail(&scene.triangles[t as usize], b));
                *shot += f * (p.emission * detail).as_dvec3();
            }
        }
    }
}

/// The cones of directions from `x` (unit normal `n`) towards each of `targets`' bounding
/// spheres `(centre, radius)`, as `(axis, cos of the half-angle)`: `None` for a sphere wholly
/// behind x's plane, and `(n, -2)` for one that holds x (its cone is the hemisphere). Receivers
/// gathering through an object ([`add`]) and emitters shooting at it (`caustics`) aim alike.
pub(super) fn cones_from(x: DVec3, n: DVec3, targets: &[(DVec3, f64)]) -> Vec<Option<(DVec3, f64)>> {
    targets
        .iter()
        .map(|&(c, r)| {
            let d = (c - x).length();
            if n.dot(c - x) <= -r {
                None
            } else if d > r {
                Some(((c - x) / d, (1.0 - (r / d).powi(2)).max(0.0).sqrt()))
            } else {
                Some((n, -2.0))
            }
        })
        .collect()
}

/// The source a ray-cast path that reached `polygon` at `point` gathers from: the patch there,
/// or for rows by node, the node of the leaf there.
fn source_of(cx: &Ctx, polygon: u32, point: Vec3) -> Option<u32> {
    let mesh = cx.mesh;
    let leaf = mesh.leaf_at(polygon, mesh.polygons[polygon as usize].uv_of(point.as_dvec3()));
    match cx.nodes {
        Some(nodes) => nodes.node_of_element.get(leaf as usize).copied().filter(|&n| n != u32::MAX),
        None => Some(mesh.elements[leaf as usize].patch),
    }
}

/// Where a specular path ended: the diffuse polygon (the face met) and point, what the path
/// carries there (the colours met, as `transport` weighs them) and whether it met a real (not
/// relay) ray-cast object on the way.
pub(super) struct PathEnd {
    pub polygon: u32,
    pub point: Vec3,
    pub colour: Vec3,
    pub met: bool,
}

/// Follows a ray from its first (specular) hit through reflections and refractions, one branch
/// by Russian roulette at each event ([`sample_shaded`]), to the first diffuse surface. Both
/// directions of pass one's specular paths walk here: gathering radiance from a receiver
/// (`Transport::Radiance`) and shooting power from an emitter (`Transport::Power`).
///
/// A path that only went straight through thin panes is no specular path: visibility passes
/// every pane, flat or curved, with T'(theta) ([`super::windows::panes`]), so the form factors
/// already carry it, and it ends here as `None`.
#[allow(clippy::too_many_arguments)]
pub(super) fn follow(plan: &Plan, scene: &Scene, mesh: &Mesh, accel: &Accel, mut origin: Vec3, mut dir: Vec3, mut hit: radray_accel::Hit, rng: &mut Rng, transport: Transport) -> Option<PathEnd> {
    let eps = mesh.diagonal as f32 * 1e-5;
    let mut colour = Vec3::ONE;
    let mut met = false;
    // Whether the path has turned (a reflection or refraction, not a pane's straight
    // transmission).
    let mut turned = false;
    // Total internal reflections do not spend the depth (as in pass two); the event cap ends
    // every path.
    let mut bounces = 0;
    for _ in 0..=8 * plan.settings.max_depth {
        if bounces > plan.settings.max_depth {
            return None;
        }
        let tri = &scene.triangles[hit.triangle as usize];
        let material = scene.material_of(tri);
        let object = plan.object_of_surface[tri.surface as usize];
        met |= object != u32::MAX && !plan.objects[object as usize].relay;
        let ng = tri.cross().normalize_or_zero();
        let face = if ng.dot(dir) < 0.0 { Face::Front } else { Face::Back };
        let nf = if face == Face::Front { ng } else { -ng };
        let point = origin + dir * hit.t;
        if !material.kind.is_specular() {
            if !turned {
                return None;
            }
            let polygon = mesh.polygon_of(hit.triangle, face)?;
            return Some(PathEnd { polygon, point, colour, met });
        }
        let u = Vec2::new(rng.next_f64() as f32, rng.next_f64() as f32);
        let (new_dir, weight, spends_depth) = sample_shaded(material, face, dir, nf, tri.shading_normal(hit.barycentric, nf), u, transport)?;
        turned |= !(matches!(material.kind, MaterialKind::ThinWindow { .. }) && new_dir == dir);
        colour *= weight;
        if colour.max_element() <= 0.0 || !colour.is_finite() {
            return None;
        }
        bounces += spends_depth as u32;
        dir = new_dir;
        origin = point + nf * if dir.dot(nf) > 0.0 { eps } else { -eps };
        let skip = hit.triangle;
        hit = accel.intersect(origin, dir, f32::INFINITY, |t| t != skip)?;
    }
    None
}
