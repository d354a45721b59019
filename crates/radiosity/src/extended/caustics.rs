//! Caustics shot from the emitters: light that leaves an emitter, is focused by glass, a curved
//! mirror or a glossy metal and lands on a diffuse surface (L S+ D in Heckbert's notation). A
//! receiver's rays through a small glass sphere rarely find a small lamp behind it, so that light
//! is traced the other way, as Sillion & Puech's extended form factors can be (1989), or as
//! photons splatted into elements: particles leave each emitter that [`Plan::shoots`] towards the
//! bounding spheres of the ray-cast objects (stratified over the emitter's area and the sphere's
//! cone of directions), are followed through the specular events carrying power
//! ([`Transport::Power`]: the shading normals' adjoint correction, no n^2 at refractions), and
//! where one lands on a diffuse face its power is kept with its place ([`Caustics`]). Each leaf's
//! caustic irradiance is the power landed in it over its area, so refinement that splits an
//! element (where the caustic's edge is) re-bins the same particles: nothing is drawn again.
//!
//! The receivers' ray-cast rows still carry what reaches them through the objects from
//! everything else, and the reflected part of a shot emitter's radiosity; the emission of shot
//! emitters they reach is subtracted ([`super::ExtRow::shot_emission`]), so each path is counted
//! by exactly one of the two.

use glam::{DVec3, Vec3};
use radray_accel::Accel;
use radray_optics::sampling::{cosine_hemisphere, uniform_cone};
use radray_optics::{Rng, Transport};
use radray_scene::Scene;
use rayon::prelude::*;

use super::ray_cast::{cones_from, follow};
use super::Plan;
use crate::mesh::Mesh;

/// Where a particle landed: the diffuse polygon (the face it met), the lattice cell there and the
/// power it brought (W).
#[derive(Clone, Copy, Debug)]
struct Landing {
    polygon: u32,
    cell: [u32; 2],
    power: Vec3,
}

/// The particles shot for a solve, by where they landed.
#[derive(Debug, Default)]
pub struct Caustics {
    landings: Vec<Landing>,
    /// Particles shot, and seconds it took.
    pub shot: u64,
    pub seconds: f64,
}

/// Each (emitter triangle, object, target sphere) gets at least this many particles, so a beam
/// whose power the estimate below undervalues is still sampled.
const MIN_BEAM: u32 = 64;

/// A batch of particles: from one emitter triangle or punctual light towards one target sphere
/// of one object.
struct Beam {
    source: Source,
    object: u32,
    target: u32,
    count: u32,
}

/// Where a beam's particles leave from.
#[derive(Clone, Copy)]
enum Source {
    /// An emitting input triangle.
    Triangle(u32),
    /// A punctual light, by index in `Scene::lights`.
    Light(u32),
}

impl Caustics {
    /// Shoots `plan.settings.photons` particles (about; by the power of each beam) from the
    /// emitters the plan shoots, seeded by `seed`.
    pub fn shoot(plan: &Plan, scene: &Scene, mesh: &Mesh, accel: &Accel, seed: u64, progress: &dyn crate::Progress) -> Caustics {
        let t = std::time::Instant::now();
        let beams = beams(plan, scene);
        if beams.is_empty() {
            return Caustics::default();
        }
        let total: u64 = beams.iter().map(|b| b.count as u64).sum();
        progress.start("caustic particles", total);
        let landings: Vec<Vec<Landing>> = beams
            .par_iter()
            .map(|b| {
                let out = shoot_beam(plan, scene, mesh, accel, b, seed);
                progress.advance(b.count as u64);
                out
            })
            .collect();
        progress.finish();
        Caustics { landings: landings.concat(), shot: total, seconds: t.elapsed().as_secs_f64() }
    }

    /// Particles that landed.
    pub fn landed(&self) -> usize {
        self.landings.len()
    }

    /// The caustic irradiance (W/m^2) of every leaf of `mesh`, by element id: the power landed
    /// in it over its area (zero for the others).
    pub fn irradiance(&self, mesh: &Mesh) -> Vec<DVec3> {
        let mut power = vec![DVec3::ZERO; mesh.elements.len()];
        for l in &self.landings {
            if let Some(e) = mesh.leaf_at_lattice(l.polygon, l.cell[0] as i64, l.cell[1] as i64) {
                power[e as usize] += l.power.as_dvec3();
            }
        }
        for (p, el) in power.iter_mut().zip(&mesh.elements) {
            *p = if el.area > 0.0 { *p / el.area } else { DVec3::ZERO };
        }
        power
    }
}

/// The beams, with particles shared out by each one's estimated power (radiance times area
/// times the projected solid angle of its cone from the triangle's centroid).
fn beams(plan: &Plan, scene: &Scene) -> Vec<Beam> {
    let mut beams = Vec::new();
    let mut power = Vec::new();
    for (t, tri) in scene.triangles.iter().enumerate() {
        if !plan.shoots(tri.surface) || !scene.emits(tri) {
            continue;
        }
        let m = scene.material_of(tri);
        let cross = tri.cross().as_dvec3();
        let (area, n) = (0.5 * cross.length(), cross.normalize_or_zero());
        let centroid = (tri.positions[0] + tri.positions[1] + tri.positions[2]).as_dvec3() / 3.0;
        let radiance = m.emission.max_element() as f64;
        for (o, object) in plan.objects.iter().enumerate() {
            for (k, &(c, r)) in object.targets.iter().enumerate() {
                let to = c - centroid;
                let d = to.length();
                let projected = if d <= r {
                    std::f64::consts::PI
                } else {
                    let solid = sphere_solid_angle(r, d);
                    solid * (n.dot(to) / d + r / d).clamp(0.0, 1.0)
                };
                if projected > 0.0 && radiance > 0.0 {
                    beams.push(Beam { source: Source::Triangle(t as u32), object: o as u32, target: k as u32, count: 0 });
                    power.push(radiance * area * projected);
                }
            }
        }
    }
    // Punctual lights, whose light through the objects only particles carry: towards each
    // object but the flat mirrors their images already light by ([`crate::punctual`]).
    if plan.lights_shot {
        let imaged = !crate::punctual::virtual_lights(scene).is_empty();
        let mut flat = vec![true; scene.surfaces.len()];
        for (t, tri) in scene.triangles.iter().enumerate() {
            flat[tri.surface as usize] &= crate::punctual::is_flat_mirror(scene, t);
        }
        for (i, light) in scene.lights.iter().enumerate() {
            for (o, object) in plan.objects.iter().enumerate() {
                if imaged && flat[object.surface as usize] {
                    continue;
                }
                for (k, &(c, r)) in object.targets.iter().enumerate() {
                    let estimate = match light.kind {
                        radray_scene::LightKind::Directional => std::f64::consts::PI * r * r,
                        _ => {
                            let d = (c - light.position.as_dvec3()).length();
                            if d <= r { 4.0 * std::f64::consts::PI } else { sphere_solid_angle(r, d) }
                        }
                    };
                    beams.push(Beam { source: Source::Light(i as u32), object: o as u32, target: k as u32, count: 0 });
                    power.push(light.intensity.max_element() as f64 * estimate);
                }
            }
        }
    }
    let sum: f64 = power.iter().sum();
    for (b, p) in beams.iter_mut().zip(&power) {
        b.count = ((plan.settings.photons as f64 * p / sum).ceil() as u32).max(MIN_BEAM);
    }
    beams
}

/// The generalised golden ratio of four dimensions (the real root of x^5 = x + 1): its inverse
/// powers step a Kronecker sequence that fills the 4D unit cube evenly (Roberts 2018's R4), for
/// a particle's point on the emitter and direction in the cone.
const PHI4: f64 = 1.167_303_978_261_418_7;

/// The particles of one beam that landed.
fn shoot_beam(plan: &Plan, scene: &Scene, mesh: &Mesh, accel: &Accel, beam: &Beam, seed: u64) -> Vec<Landing> {
    let triangle = match beam.source {
        Source::Triangle(t) => t,
        Source::Light(l) => return shoot_light(plan, scene, mesh, accel, beam, l, seed),
    };
    let tri = &scene.triangles[triangle as usize];
    let object = &plan.objects[beam.object as usize];
    let radiance = scene.material_of(tri).emission.as_dvec3();
    let [a, b, c] = tri.positions.map(|p| p.as_dvec3());
    let cross = (b - a).cross(c - a);
    let (area, n) = (0.5 * cross.length(), cross.normalize_or_zero());
    let mut rng = Rng::new(triangle as u64 ^ seed.wrapping_mul(0x9E37_79B9_7F4A_7C15), ((beam.object as u64) << 32) | beam.target as u64, 0xCA05_71C5);
    let alpha: [f64; 4] = std::array::from_fn(|i| PHI4.powi(-(i as i32 + 1)).fract());
    let shift: [f64; 4] = std::array::from_fn(|_| rng.next_f64());
    let count = beam.count as f64;
    let mut out = Vec::new();
    for k in 0..beam.count {
        let u: [f64; 4] = std::array::from_fn(|i| (shift[i] + (k as f64 + 0.5) * alpha[i]).fract());
        let s = u[0].sqrt();
        let y = a * (1.0 - s) + b * (s * (1.0 - u[1])) + c * (s * u[1]);
        // What an emissive texture or a mask makes of the emitter here.
        let at = glam::Vec2::new((s * (1.0 - u[1])) as f32, (s * u[1]) as f32);
        if !scene.present_at(tri, at) {
            continue;
        }
        let radiance = radiance * scene.emission_detail(tri, at).as_dvec3();
        // The object's cones from y, as a receiver point's: the ones in front; inside a sphere,
        // the hemisphere, sampled by the first target's beam alone.
        let cones = cones_from(y, n, &object.targets);
        let (dir, power) = if cones.iter().flatten().any(|c| c.1 < -1.0) {
            if beam.target != 0 {
                continue;
            }
            // Cosine-weighted: each particle carries pi L A / count.
            (cosine_hemisphere(n, u[2], u[3]), radiance * (std::f64::consts::PI * area / count))
        } else {
            let Some((axis, cos_max)) = cones[beam.target as usize] else { continue };
            let d = uniform_cone(axis, cos_max, u[2], u[3]);
            let cos = n.dot(d);
            // Where cones overlap, a direction belongs to the first that holds it.
            if cos <= 0.0 || cones[..beam.target as usize].iter().flatten().any(|&(ax, cm)| d.dot(ax) >= cm) {
                continue;
            }
            let solid = 2.0 * std::f64::consts::PI * (1.0 - cos_max);
            (d, radiance * (cos * solid * area / count))
        };
        out.extend(land(plan, scene, mesh, accel, beam, y.as_vec3(), dir.as_vec3(), triangle, &mut rng, |_| power));
    }
    out
}

/// One particle from `origin` along `dir` (skipping triangle `own`): where it lands on a
/// diffuse face after the beam's object, with the power `power(first hit's distance)` times
/// what the specular events let through; `None` where it misses the object or is absorbed.
#[allow(clippy::too_many_arguments)]
fn land(plan: &Plan, scene: &Scene, mesh: &Mesh, accel: &Accel, beam: &Beam, origin: Vec3, dir: Vec3, own: u32, rng: &mut Rng, power: impl Fn(f32) -> DVec3) -> Option<Landing> {
    let hit = accel.intersect(origin, dir, f32::INFINITY, |t| t != own)?;
    if plan.object_of_surface[scene.triangles[hit.triangle as usize].surface as usize] != beam.object {
        return None;
    }
    let power = power(hit.t);
    let end = follow(plan, scene, mesh, accel, origin, dir, hit, rng, Transport::Power)?;
    // Through a relay alone, the light is the mirror images'.
    if plan.objects[beam.object as usize].relay && !end.met {
        return None;
    }
    let p = &mesh.polygons[end.polygon as usize];
    let uv = p.uv_of(end.point.as_dvec3());
    let [lu, lv] = p.lattice();
    let cell = |x: f64, l: u32| ((x * l as f64) as i64).clamp(0, l as i64 - 1) as u32;
    let power = end.colour.as_dvec3() * power;
    (power.is_finite() && power.max_element() > 0.0).then(|| Landing { polygon: end.polygon, cell: [cell(uv.x, lu), cell(uv.y, lv)], power: power.as_vec3() })
}

/// The particles of a beam from punctual light `l`: a point or spot sends them over the cone
/// of directions to the target sphere (the whole sphere of directions from inside it), each
/// carrying its intensity that way (spot falloff and range at the first hit) times the cone's
/// solid angle over the count; a directional light sends parallel ones through the sphere's
/// disc from beyond the scene, each carrying the irradiance times the disc's area over the
/// count. Where targets overlap, a particle belongs to the first that holds it.
fn shoot_light(plan: &Plan, scene: &Scene, mesh: &Mesh, accel: &Accel, beam: &Beam, l: u32, seed: u64) -> Vec<Landing> {
    use radray_scene::LightKind;
    let light = &scene.lights[l as usize];
    let object = &plan.objects[beam.object as usize];
    let (c, r) = object.targets[beam.target as usize];
    let mut rng = Rng::new(0x11E7 ^ l as u64 ^ seed.wrapping_mul(0x9E37_79B9_7F4A_7C15), ((beam.object as u64) << 32) | beam.target as u64, 0xCA05_71C6);
    let alpha: [f64; 2] = [PHI2.recip(), PHI2.powi(-2)];
    let shift: [f64; 2] = std::array::from_fn(|_| rng.next_f64());
    let count = beam.count as f64;
    let intensity = light.intensity.as_dvec3();
    let far = 4.0 * mesh.diagonal.max(1e-9);
    let mut out = Vec::new();
    for k in 0..beam.count {
        let u: [f64; 2] = std::array::from_fn(|i| (shift[i] + (k as f64 + 0.5) * alpha[i]).fract());
        let (origin, dir, share) = if light.kind == LightKind::Directional {
            let d = light.direction.as_dvec3();
            let (a, b) = d.any_orthonormal_pair();
            let (rad, phi) = (r * u[0].sqrt(), 2.0 * std::f64::consts::PI * u[1]);
            let at = c + (a * phi.cos() + b * phi.sin()) * rad;
            // Where discs overlap, the point belongs to the first target's.
            let earlier = object.targets[..beam.target as usize].iter().any(|&(c2, r2)| {
                let v = at - c2;
                (v - d * v.dot(d)).length_squared() < r2 * r2
            });
            if earlier {
                continue;
            }
            (at - d * far, d, intensity * (std::f64::consts::PI * r * r / count))
        } else {
            let x = light.position.as_dvec3();
            let cones = cones_from(x, DVec3::ZERO, &object.targets);
            // Inside a target sphere: the whole sphere of directions, by the first beam alone.
            let (dir, solid) = if cones.iter().flatten().any(|c| c.1 < -1.0) {
                if beam.target != 0 {
                    continue;
                }
                (uniform_sphere(u[0], u[1]), 4.0 * std::f64::consts::PI)
            } else {
                let Some((axis, cos_max)) = cones[beam.target as usize] else { continue };
                let d = uniform_cone(axis, cos_max, u[0], u[1]);
                if cones[..beam.target as usize].iter().flatten().any(|&(ax, cm)| d.dot(ax) >= cm) {
                    continue;
                }
                (d, 2.0 * std::f64::consts::PI * (1.0 - cos_max))
            };
            (x, dir, intensity * (solid / count))
        };
        let falloff = |t: f32| if light.kind == LightKind::Directional { 1.0 } else { light.falloff(dir.as_vec3(), t) as f64 };
        out.extend(land(plan, scene, mesh, accel, beam, origin.as_vec3(), dir.as_vec3(), u32::MAX, &mut rng, |t| share * falloff(t)));
    }
    out
}

/// The solid angle (sr) of a sphere of radius `r` seen from distance `d` > `r` from its centre.
fn sphere_solid_angle(r: f64, d: f64) -> f64 {
    2.0 * std::f64::consts::PI * (1.0 - (1.0 - (r / d).powi(2)).max(0.0).sqrt())
}

/// The plastic number (the real root of x^3 = x + 1): its inverse powers step a 2D Kronecker
/// sequence that fills the unit square evenly (Roberts 2018's R2).
const PHI2: f64 = 1.324_717_957_244_746;

/// A uniformly distributed unit direction from two numbers in [0, 1).
fn uniform_sphere(u0: f64, u1: f64) -> DVec3 {
    let z = 1.0 - 2.0 * u0;
    let s = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * std::f64::consts::PI * u1;
    DVec3::new(s * phi.cos(), s * phi.sin(), z)
}
