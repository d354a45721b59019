//! Direct light from the emitters, with shadow rays that thin panes attenuate by T'(theta) and
//! every other surface blocks. Where there are few emitters (at most `MAX_GROUPS` groups of
//! `MAX_EXACT` triangles) each triangle's unoccluded irradiance is exact and only each group's
//! visibility is estimated; else the triangles are sampled by power. The `raytrace` layer takes
//! one ray per hit; the final gather takes `RenderSettings::direct_rays`.

use glam::Vec3;
use radray_accel::Accel;
use radray_optics::thin_slab;
use radray_radiosity::formfactor::point_polygon_form_factor;
use radray_radiosity::punctual::VirtualLight;
use radray_radiosity::visibility::Panes;
use radray_scene::Scene;

use radray_optics::Rng;

/// Scenes with at most this many groups of emitting triangles, and this many triangles, get
/// each triangle's exact unoccluded share at every shading point and a shadow ray to each group.
const MAX_GROUPS: usize = 32;
const MAX_EXACT: usize = 1024;
/// Emitting triangles of one surface within this share of the scene's diagonal of a group's
/// first are one group: their visibility is estimated together.
const GROUP_REACH: f32 = 0.05;

/// The emitting triangles and their cumulative power (area x emitted radiosity, summed over
/// channels).
pub struct Emitters {
    /// In groups: triangles of one emitter close together (a lamp's shade, a ceiling light's
    /// two halves) are consecutive.
    triangles: Vec<u32>,
    cumulative: Vec<f64>,
    /// Each triangle's group (consecutive), and how many groups.
    group: Vec<u32>,
    groups: usize,
    /// Each triangle's shape, for its unoccluded share.
    geometry: Vec<Shape>,
    /// The squared distance below which the kernel's 1 / r^2 is held (near contact with an
    /// emitter).
    min_r2: f32,
    /// Each scene triangle's index in `triangles`, or u32::MAX where it does not emit.
    slot: Vec<u32>,
    /// The panes shadow rays pass with T'(theta): pass one's window panes, so that the final
    /// gather's direct light is exactly what pass one's direct share takes out (a curved
    /// surface of panes is ray-cast in pass one, its light indirect there, and blocks them).
    pub panes: Panes,
}

impl Emitters {
    pub fn new(scene: &Scene) -> Emitters {
        let power = |i: u32| {
            let t = &scene.triangles[i as usize];
            0.5 * t.cross().length() as f64 * scene.material_of(t).emission.element_sum() as f64
        };
        let emitting: Vec<u32> = (0..scene.triangles.len() as u32).filter(|&i| scene.emits(&scene.triangles[i as usize]) && power(i) > 0.0).collect();
        // Groups: greedily, triangles of one surface whose centroids lie within GROUP_REACH of
        // the diagonal of the group's first. Past MAX_EXACT triangles they are sampled by power
        // alone, need no groups or shapes, and the quadratic grouping is skipped.
        // Emitters whose emission varies over them (an emissive texture, a mask) are sampled, each
        // ray carrying the emission where it lands: the exact shares assume it constant.
        let exact = emitting.len() <= MAX_EXACT && !emitting.iter().any(|&i| scene.varies_over(&scene.triangles[i as usize]));
        let (mut triangles, mut group) = (Vec::with_capacity(emitting.len()), Vec::with_capacity(emitting.len()));
        let mut groups = 0;
        if exact {
            let centroid = |i: u32| scene.triangles[i as usize].positions.iter().fold(Vec3::ZERO, |s, p| s + *p) / 3.0;
            let reach = GROUP_REACH * scene.diagonal();
            let mut placed = vec![false; emitting.len()];
            for k in 0..emitting.len() {
                if placed[k] {
                    continue;
                }
                let (seed, surface) = (centroid(emitting[k]), scene.triangles[emitting[k] as usize].surface);
                for j in k..emitting.len() {
                    if !placed[j] && scene.triangles[emitting[j] as usize].surface == surface && centroid(emitting[j]).distance(seed) <= reach {
                        placed[j] = true;
                        triangles.push(emitting[j]);
                        group.push(groups as u32);
                    }
                }
                groups += 1;
            }
        } else {
            groups = emitting.len();
            group = (0..groups as u32).collect();
            triangles = emitting;
        }
        let mut total = 0.0f64;
        let cumulative = triangles
            .iter()
            .map(|&i| {
                total += power(i);
                total
            })
            .collect();
        let geometry = if !exact {
            Vec::new()
        } else {
            triangles
                .iter()
                .map(|&i| {
                    let t = &scene.triangles[i as usize];
                    let corners = t.positions.map(|p| p.as_dvec3());
                    let cross = (corners[1] - corners[0]).cross(corners[2] - corners[0]);
                    let size2 = (0..3).map(|k| corners[k].distance_squared(corners[(k + 1) % 3])).fold(0.0, f64::max);
                    Shape { corners, centroid: (corners[0] + corners[1] + corners[2]) / 3.0, normal: cross.normalize_or_zero(), area: 0.5 * cross.length(), size2, emission: scene.material_of(t).emission.as_dvec3() }
                })
                .collect()
        };
        let guard = 1e-4 * scene.diagonal();
        let mut slot = vec![u32::MAX; scene.triangles.len()];
        for (k, &t) in triangles.iter().enumerate() {
            slot[t as usize] = k as u32;
        }
        Emitters { triangles, cumulative, group, groups, geometry, min_r2: guard * guard, slot, panes: radray_radiosity::extended::windows::panes(scene, &radray_radiosity::extended::ExtendedSettings::default()) }
    }

    /// One point of the emitters, its triangle drawn by power (`pick` in [0, 1)) and the point
    /// uniformly on it (`u`), seen from `point`: the unit direction to it, the density of that
    /// direction per unit solid angle, and the radiance arriving along it (the emission times
    /// the transmittance of panes on the way; zero where something opaque is in between).
    /// `None` where there is no emitter or the point faces away.
    pub fn sample_direction(&self, scene: &Scene, accel: &Accel, point: Vec3, skip: u32, pick: f32, u: glam::Vec2) -> Option<(Vec3, f32, Vec3)> {
        let total = *self.cumulative.last()?;
        let k = self.cumulative.partition_point(|&c| c < pick as f64 * total).min(self.triangles.len() - 1);
        let id = self.triangles[k];
        let tri = &scene.triangles[id as usize];
        let y = point_on(tri, u);
        let pdf = self.pdf(scene, point, id, y);
        if !(pdf > 0.0 && pdf.is_finite()) {
            return None;
        }
        let dir = (y - point).normalize();
        Some((dir, pdf, emitted_at(scene, tri, on_triangle(u)) * transmittance(accel, &self.panes, point, y, skip, id, true)))
    }

    /// The density per unit solid angle with which [`Emitters::sample_direction`] draws the
    /// direction from `point` to `y` on triangle `id`: zero for a triangle that does not emit
    /// or a point on its back.
    pub fn pdf(&self, scene: &Scene, point: Vec3, id: u32, y: Vec3) -> f32 {
        let Some(&k) = self.slot.get(id as usize).filter(|&&k| k != u32::MAX) else { return 0.0 };
        let k = k as usize;
        let total = *self.cumulative.last().expect("an emitter");
        let chosen = (self.cumulative[k] - if k > 0 { self.cumulative[k - 1] } else { 0.0 }) / total;
        let cross = scene.triangles[id as usize].cross();
        let d = y - point;
        let r2 = d.length_squared();
        let cos_y = -cross.normalize_or_zero().dot(d) / r2.sqrt();
        if cos_y <= 0.0 || r2 <= 0.0 {
            return 0.0;
        }
        (chosen as f32) / (0.5 * cross.length()) * r2 / cos_y
    }

    /// An estimate from `rays` shadow rays of the irradiance at `point` (normal `normal`)
    /// straight from the emitters' front faces; `skip` is the triangle the point is on.
    ///
    /// Where there are few emitters, each triangle's unoccluded irradiance is exact (the
    /// contour integral, so a point beside an emitter is no harder than one far from it) and
    /// only each group's visibility is estimated, by rays shared out in proportion to those
    /// exact shares: the ratio of the kernel-weighted rays that get through. Else the triangles
    /// are sampled by power.
    #[allow(clippy::too_many_arguments)]
    pub fn irradiance(&self, scene: &Scene, accel: &Accel, point: Vec3, normal: Vec3, skip: u32, rays: u32, rng: &mut Rng) -> Vec3 {
        if self.triangles.is_empty() || rays == 0 {
            return Vec3::ZERO;
        }
        if self.groups > MAX_GROUPS || self.triangles.len() > MAX_EXACT || self.geometry.is_empty() {
            let cumulative = &self.cumulative;
            return self.sampled(scene, accel, point, normal, skip, rays, cumulative, rng, |_, ray, share| ray.radiance * (ray.kernel * ray.through / share as f32));
        }
        // Unoccluded irradiance per triangle: exact near it, by its centroid beyond
        // FAR_FIELD times its size (where that is within a quarter percent).
        let (x, n) = (point.as_dvec3(), normal.as_dvec3());
        let mut open = Vec::with_capacity(self.triangles.len());
        let mut cdf = Vec::with_capacity(self.triangles.len());
        let mut total = 0.0;
        for (k, &id) in self.triangles.iter().enumerate() {
            let g = &self.geometry[k];
            let d = g.centroid - x;
            let r2 = d.length_squared();
            let f = if id == skip || g.normal.dot(d) >= 0.0 {
                0.0
            } else if r2 > FAR_FIELD * FAR_FIELD * g.size2 {
                (n.dot(d).max(0.0) * -g.normal.dot(d)) * g.area / (std::f64::consts::PI * r2 * r2)
            } else {
                point_polygon_form_factor(x, n, &g.corners)
            };
            let e = g.emission * std::f64::consts::PI * f;
            total += e.element_sum();
            open.push(e);
            cdf.push(total);
        }
        if total <= 0.0 {
            return Vec3::ZERO;
        }
        // Per group: its exact unoccluded irradiance, and the kernel weights of its rays sent
        // and got through. Every group that gives the point anything gets one ray, to its
        // brightest triangle here (a light in the next room, behind a wall, must be seen to be
        // hidden); the rest are shared out by the exact shares.
        let mut exact = vec![glam::DVec3::ZERO; self.groups];
        let mut brightest = vec![(0.0f64, usize::MAX); self.groups];
        for (i, e) in open.iter().enumerate() {
            let g = self.group[i] as usize;
            exact[g] += *e;
            if e.element_sum() > brightest[g].0 {
                brightest[g] = (e.element_sum(), i);
            }
        }
        let mut weight = vec![(0.0f64, 0.0f64); self.groups];
        let mut tally = |i: usize, ray: Ray| {
            let g = self.group[i] as usize;
            weight[g].0 += ray.kernel as f64;
            weight[g].1 += (ray.kernel * ray.through) as f64;
        };
        let shift = rng.next_2d();
        let mut lit = 0;
        for &(_, i) in brightest.iter().filter(|(e, _)| *e > 0.0) {
            tally(i, self.sample(scene, accel, point, normal, skip, self.triangles[i], shift));
            lit += 1;
        }
        if rays > lit {
            self.sampled(scene, accel, point, normal, skip, rays - lit, &cdf, rng, |i, ray, _| {
                tally(i, ray);
                Vec3::ZERO
            });
        }
        let mut sum = glam::DVec3::ZERO;
        for (e, &(sent, through)) in exact.iter().zip(&weight) {
            // A group none of whose rays had a kernel (each drawn where it faces away from the
            // point, [`in_front_part`] having kept them in front of the point's plane) is taken
            // as seen.
            sum += *e * if sent > 0.0 { through / sent } else { 1.0 };
        }
        sum.as_vec3()
    }

    /// Shadow rays shared out over the triangles by the cumulative weights `cdf`, stratified
    /// twice: over the choice (each triangle gets its share of the rays) and over each
    /// triangle's area (a Hammersley set, shifted at random per call). `each(i, ray, share)`
    /// turns one ray to triangle `i` into a contribution to the sum.
    #[allow(clippy::too_many_arguments)]
    fn sampled(&self, scene: &Scene, accel: &Accel, point: Vec3, normal: Vec3, skip: u32, rays: u32, cdf: &[f64], rng: &mut Rng, mut each: impl FnMut(usize, Ray, f64) -> Vec3) -> Vec3 {
        let scale = *cdf.last().expect("emitters");
        let offset = rng.next_f32() as f64;
        let shift = rng.next_2d();
        let pick = |k: u32| -> usize {
            let at = (k as f64 + offset) / rays as f64 * scale;
            cdf.partition_point(|&c| c < at).min(self.triangles.len() - 1)
        };
        let mut sum = Vec3::ZERO;
        let mut k = 0;
        while k < rays {
            let i = pick(k);
            let mut m = 1;
            while k + m < rays && pick(k + m) == i {
                m += 1;
            }
            let share = (cdf[i] - if i > 0 { cdf[i - 1] } else { 0.0 }) / scale;
            for j in 0..m {
                let u = glam::Vec2::new(((j as f32 + 0.5) / m as f32 + shift.x).fract(), (radical_inverse(j) + shift.y).fract());
                let sample = self.sample(scene, accel, point, normal, skip, self.triangles[i], u);
                sum += each(i, sample, share);
            }
            k += m;
        }
        sum / rays as f32
    }

    /// One ray to the point at `u` of the unit square mapped uniformly onto triangle `id`.
    #[allow(clippy::too_many_arguments)]
    fn sample(&self, scene: &Scene, accel: &Accel, point: Vec3, normal: Vec3, skip: u32, id: u32, u: glam::Vec2) -> Ray {
        let tri = &scene.triangles[id as usize];
        // Only the part in front of the point's plane can light it: the point is drawn there.
        let Some((w, part)) = in_front_part(tri, point, normal, u) else { return Ray::NONE };
        let [a, b, c] = tri.positions;
        let y = a * (1.0 - w.x - w.y) + b * w.x + c * w.y;
        let d = y - point;
        let r2 = d.length_squared();
        if r2 <= 0.0 {
            return Ray::NONE;
        }
        let dir = d / r2.sqrt();
        let cos_x = normal.dot(dir);
        let cross = tri.cross();
        let ny = cross.normalize_or_zero();
        let cos_y = -ny.dot(dir);
        if cos_x <= 0.0 || cos_y <= 0.0 {
            return Ray::NONE;
        }
        let kernel = cos_x * cos_y / r2.max(self.min_r2) * 0.5 * cross.length() * part;
        let through = transmittance(accel, &self.panes, point, y, skip, id, true);
        Ray { kernel, through, radiance: emitted_at(scene, tri, w) }
    }
}

/// A point drawn uniformly (by `u`, stratified as [`point_on`]'s) on the part of `tri` in front
/// of the plane through `point` of unit normal `normal`, as barycentric weights (of vertices 1
/// and 2), with that part's share of the triangle's area; `None` where no part is in front.
///
/// Drawing on the whole triangle wasted the rays that fell behind the plane, and a group
/// whose rays all did was taken as wholly seen: a sky box around a room straddles every wall's
/// horizon, and each wall point got the whole sky unoccluded now and then, the final gather's
/// direct light 16 times too bright on average (a living room's walls, 16 rays a point).
fn in_front_part(tri: &radray_scene::Triangle, point: Vec3, normal: Vec3, u: glam::Vec2) -> Option<(glam::Vec2, f32)> {
    let [a, b, c] = tri.positions;
    let h = [normal.dot(a - point), normal.dot(b - point), normal.dot(c - point)];
    if h.iter().all(|&v| v > 0.0) {
        return Some((on_triangle(u), 1.0));
    }
    if h.iter().all(|&v| v <= 0.0) {
        return None;
    }
    // Clip the triangle in barycentric space (vertices (0,0), (1,0), (0,1)) to h > 0.
    let corners = [glam::Vec2::ZERO, glam::Vec2::X, glam::Vec2::Y];
    let mut poly: Vec<glam::Vec2> = Vec::with_capacity(4);
    for i in 0..3 {
        let j = (i + 1) % 3;
        if h[i] > 0.0 {
            poly.push(corners[i]);
        }
        if (h[i] > 0.0) != (h[j] > 0.0) {
            let t = h[i] / (h[i] - h[j]);
            poly.push(corners[i] + (corners[j] - corners[i]) * t);
        }
    }
    let area = |p: glam::Vec2, q: glam::Vec2, r: glam::Vec2| 0.5 * (q - p).perp_dot(r - p).abs();
    let parts: Vec<(glam::Vec2, glam::Vec2, glam::Vec2, f32)> = (1..poly.len() - 1).map(|k| (poly[0], poly[k], poly[k + 1], area(poly[0], poly[k], poly[k + 1]))).collect();
    let total: f32 = parts.iter().map(|p| p.3).sum();
    if !(total > 0.0) {
        return None;
    }
    // The sub-triangle by area, `u.x` stretched over it.
    let mut x = u.x * total;
    let mut chosen = parts[parts.len() - 1];
    for part in &parts {
        if x < part.3 {
            chosen = *part;
            break;
        }
        x -= part.3;
    }
    let ux = (x / chosen.3).clamp(0.0, 1.0 - f32::EPSILON);
    let w = on_triangle(glam::Vec2::new(ux, u.y));
    let (p, q, r, _) = chosen;
    Some((p * (1.0 - w.x - w.y) + q * w.x + r * w.y, total / 0.5))
}

/// The irradiance the punctual lights give `point` (unit normal `normal`, on triangle `skip`):
/// each light's by ../shared/SCENES.md ([`radray_scene::Light::irradiance_at`]) times what one
/// shadow ray to it lets through (panes pass T'(theta)), a directional light's ray `far` long
/// (beyond the scene); and each of their `images` in flat mirrors, by rays to the mirror and on
/// to the light. Exact, so a point light's shadow is as sharp as the pixels, in a mirror too.
///
/// With it, which of the lights and their images (bit `k mod 64` for the k-th, lights first)
/// light `point`: where two points differ, a shadow's edge lies between them.
#[allow(clippy::too_many_arguments)]
pub fn punctual_and_lit(scene: &Scene, accel: &Accel, panes: &Panes, images: &[VirtualLight], point: Vec3, normal: Vec3, skip: u32, far: f32) -> (Vec3, u64) {
    punctual_each(scene, accel, panes, images, point, normal, skip, far).enumerate().fold((Vec3::ZERO, 0), |(sum, mask), (k, e)| (sum + e, if e.max_element() > 0.0 { mask | 1 << (k % 64) } else { mask }))
}

/// [`punctual_and_lit`]'s terms, one per light, then one per image.
#[allow(clippy::too_many_arguments)]
fn punctual_each<'a>(scene: &'a Scene, accel: &'a Accel, panes: &'a Panes, images: &'a [VirtualLight], point: Vec3, normal: Vec3, skip: u32, far: f32) -> impl Iterator<Item = Vec3> + 'a {
    let direct = scene.lights.iter().map(move |l| {
        let Some((towards, r, e)) = l.irradiance_at(point, normal) else { return Vec3::ZERO };
        let y = point + towards * r.min(far);
        e * transmittance(accel, panes, point, y, skip, u32::MAX, true)
    });
    let mirrored = images.iter().map(move |v| {
        let Some((bounce, end, e)) = v.irradiance_at(point, normal, far) else { return Vec3::ZERO };
        let first = transmittance(accel, panes, point, bounce, skip, v.mirror, true);
        if first > 0.0 {
            e * (first * transmittance(accel, panes, bounce, end, v.mirror, u32::MAX, false))
        } else {
            Vec3::ZERO
        }
    });
    direct.chain(mirrored)
}

/// The point at `u` of the unit square mapped uniformly onto triangle `tri`.
fn point_on(tri: &radray_scene::Triangle, u: glam::Vec2) -> Vec3 {
    let [a, b, c] = tri.positions;
    let w = on_triangle(u);
    a * (1.0 - w.x - w.y) + b * w.x + c * w.y
}

/// The barycentric weights (of vertices 1 and 2) of [`point_on`]'s point.
fn on_triangle(u: glam::Vec2) -> glam::Vec2 {
    let su = u.x.sqrt();
    glam::Vec2::new(su * (1.0 - u.y), su * u.y)
}

/// The radiance emitter triangle `tri` gives off at barycentric weights `w`: its material's, times
/// its emissive texture there; nothing where a mask cuts it away.
fn emitted_at(scene: &Scene, tri: &radray_scene::Triangle, w: glam::Vec2) -> Vec3 {
    if !scene.present_at(tri, w) {
        return Vec3::ZERO;
    }
    scene.material_of(tri).emission * scene.emission_detail(tri, w)
}

/// The share of light from `y` on emitter `id` that reaches `point` (on triangle `skip`):
/// `panes` on the way pass their slab transmittance T'(theta), anything else opaque stops it.
/// `off_surface`: `point` was moved off its surface along the normal (a shading point), so
/// every crossing after it counts, however near; else (a point on a mirror) the segment keeps
/// its margin at the start.
fn transmittance(accel: &Accel, panes: &Panes, point: Vec3, y: Vec3, skip: u32, id: u32, off_surface: bool) -> f32 {
    let pass = |t: u32, d: Vec3| {
        if t == skip || t == id {
            return 1.0;
        }
        match panes.ior.get(t as usize) {
            Some(&ior) if ior > 0.0 => thin_slab(accel_normal(accel, t).dot(d), ior).1,
            _ => 0.0,
        }
    };
    if off_surface {
        accel.transmittance_off_surface(point, y, pass)
    } else {
        accel.transmittance(point, y, pass)
    }
}

/// The unit geometric normal of triangle `t`.
fn accel_normal(accel: &Accel, t: u32) -> Vec3 {
    let [a, b, c] = accel.triangle(t);
    (b - a).cross(c - a).normalize_or_zero()
}

/// An emitting triangle's shape and emitted radiance.
struct Shape {
    corners: [glam::DVec3; 3],
    centroid: glam::DVec3,
    normal: glam::DVec3,
    area: f64,
    /// Its longest edge, squared.
    size2: f64,
    emission: glam::DVec3,
}

/// Beyond this many times its longest edge a triangle's form factor is taken at its centroid.
const FAR_FIELD: f64 = 8.0;

/// One shadow ray: the point-to-area kernel (cosines over the squared distance, times the
/// triangle's area), the share of it that got through, and the triangle's emitted radiance.
#[derive(Clone, Copy)]
struct Ray {
    kernel: f32,
    through: f32,
    radiance: Vec3,
}

impl Ray {
    const NONE: Ray = Ray { kernel: 0.0, through: 0.0, radiance: Vec3::ZERO };
}

/// The base-2 radical inverse of `j` (van der Corput), in [0, 1).
fn radical_inverse(j: u32) -> f32 {
    (j.reverse_bits() as f64 / 4_294_967_296.0) as f32
}
