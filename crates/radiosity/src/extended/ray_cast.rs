//! Ray-cast extended form factors (Sillion & Puech 1989's generalisation of Rushmeier &
//! Torrance's): from each receiver point, rays uniform in the cone of a ray-cast object's
//! bounding sphere that hit the object first are followed through reflection and refraction
//! (by [`radray_optics::scatter`], choosing one branch by Russian roulette) until they reach a
//! diffuse surface or the depth is spent; the patch reached gets the ray's share of the cone,
//! times the colours met. Relays (planar mirrors and panes on the way to an object) count only
//! paths that go on to meet a real object.

use std::collections::BTreeMap;

use glam::{DVec3, Vec2, Vec3};
use radray_optics::sampling::{cosine_hemisphere, uniform_cone};
use radray_optics::{scatter_shaded, Rng};

use super::{Ctx, RayObject};
use crate::mesh::Face;

/// Adds what rays from receiver point `x` (quadrature weight `w`) through ray-cast object
/// `object` reach to `acc`.
#[allow(clippy::too_many_arguments)]
pub(super) fn add(cx: &Ctx, poly: &crate::mesh::Polygon, x: DVec3, n: DVec3, w: f64, o: u32, object: &RayObject, rng: &mut Rng, acc: &mut BTreeMap<u32, DVec3>) {
    let Ctx { plan, accel, counters, .. } = *cx;
    let rays = plan.settings.rays.max(1);
    let own = poly.triangles;
    // The cones to sample: one per target sphere in front of x; inside one, the hemisphere.
    let cones: Vec<(DVec3, f64)> = object
        .targets
        .iter()
        .filter(|&&(c, r)| n.dot(c - x) > -r)
        .map(|&(c, r)| {
            let d = (c - x).length();
            if d > r {
                ((c - x) / d, (1.0 - (r / d).powi(2)).max(0.0).sqrt())
            } else {
                (n, -2.0)
            }
        })
        .collect();
    let hemisphere = cones.iter().any(|c| c.1 < -1.0);
    let cones = if hemisphere { vec![(n, -2.0)] } else { cones };
    for (k, &(axis, cos_max)) in cones.iter().enumerate() {
        counters.ray_cast_paths.fetch_add(rays as u64, std::sync::atomic::Ordering::Relaxed);
        let solid = 2.0 * std::f64::consts::PI * (1.0 - cos_max);
        for r in 0..rays {
            let (u1, u2) = ((r as f64 + rng.next_f64()) / rays as f64, rng.next_f64());
            let (dir, weight) = if hemisphere {
                // Cosine-weighted hemisphere: each ray carries 1 / rays of the form factor.
                (cosine_hemisphere(axis, u1, u2), 1.0 / rays as f64)
            } else {
                let d = uniform_cone(axis, cos_max, u1, u2);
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
            match follow(cx, origin, dir.as_vec3(), hit, rng) {
                // A relay's path counts only if it met a real object: the rest are the images'.
                Some((j, colour, met)) if met || !object.relay => *acc.entry(j).or_insert(DVec3::ZERO) += colour.as_dvec3() * (w * weight),
                _ => {}
            }
        }
    }
}

/// Follows a ray from its first (specular) hit through reflections and refractions to the
/// first diffuse surface: that surface's patch (or its leaf's node, for rows by node), the
/// colour the path picked up, and whether it
/// met a real (not relay) ray-cast object on the way.
fn follow(cx: &Ctx, mut origin: Vec3, mut dir: Vec3, mut hit: radray_accel::Hit, rng: &mut Rng) -> Option<(u32, Vec3, bool)> {
    let Ctx { plan, scene, mesh, accel, .. } = *cx;
    let eps = mesh.diagonal as f32 * 1e-5;
    let mut colour = Vec3::ONE;
    let mut met = false;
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
            let poly = mesh.polygon_of(hit.triangle, face)?;
            let leaf = mesh.leaf_at(poly, mesh.polygons[poly as usize].uv_of(point.as_dvec3()));
            let source = match cx.nodes {
                Some(nodes) => *nodes.node_of_element.get(leaf as usize).filter(|&&n| n != u32::MAX)?,
                None => mesh.elements[leaf as usize].patch,
            };
            return Some((source, colour, met));
        }
        let u = Vec2::new(rng.next_f64() as f32, rng.next_f64() as f32);
        let (new_dir, weight, spends_depth) = scatter_shaded(material, face, dir, nf, tri.shading_normal(hit.barycentric, nf)).pick(u)?;
        colour *= weight;
        if colour.max_element() <= 0.0 {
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
