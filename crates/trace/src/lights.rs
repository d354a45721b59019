//! Direct light from the emitters, with shadow rays that thin panes attenuate by T'(theta) and
//! every other surface blocks, each drawn by the receiver's cosine over the solid angle of its
//! emitting triangle. Where there are few emitters (at most `MAX_GROUPS` groups of `MAX_EXACT`
//! triangles) the rays are shared out by each triangle's exact unoccluded irradiance at the
//! point, one at least to every group that gives it any; else by power. The `raytrace` layer
//! takes one ray per hit; the final gather takes `RenderSettings::direct_rays`.

use glam::Vec3;
use radray_accel::Accel;
use radray_optics::sampling::pick_part;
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
    /// Each triangle's group (consecutive), how many groups, and where each group's triangles
    /// start in `triangles` (with the end of the last after them).
    group: Vec<u32>,
    groups: usize,
    group_start: Vec<usize>,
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
        // Emitters whose emission varies over them (an emissive texture, a mask) take their
        // exact shares at the material's emission (they only share the rays out), and each ray
        // carries the emission where it lands ([`Emitters::irradiance`]).
        let exact = emitting.len() <= MAX_EXACT;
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
        let mut group_start: Vec<usize> = (0..group.len()).filter(|&k| k == 0 || group[k] != group[k - 1]).collect();
        group_start.push(group.len());
        Emitters { triangles, cumulative, group, groups, group_start, geometry, min_r2: guard * guard, slot, panes: radray_radiosity::extended::windows::panes(scene, &radray_radiosity::extended::ExtendedSettings::default()) }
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
    /// Where there are few emitters, the rays are shared out in proportion to each triangle's
    /// exact unoccluded irradiance here (the contour integral), so a lamp in the next room gets
    /// few and the one beside the point most. Else the triangles are sampled by power.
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
        // The exact shares only share the rays out: each ray, drawn by the receiver's cosine
        // over its triangle's solid angle ([`Emitters::sample`]), counts L T times the
        // triangle's projected solid angle over its chance of being drawn. So the estimate is
        // unbiased, never negative, and exact wherever nothing is in the way. Scaling the exact
        // value by the ratio of kernel-weighted rays through, as before, was biased by as much
        // as visibility and the kernel vary together over a few rays (measured: a room lit
        // through a pane 5% too dark at the final gather's 2 rays a sample, right at 256; a wall
        // lit in a sixteenth of its emissive texture 1.85 times too bright, when the texture
        // was read through that ratio); subtracting an estimate of the blocked light from the
        // exact value went below zero where most was blocked.
        // Every group that gives the point anything gets one ray of its own (a light in the
        // next room, behind a wall, must be seen to be hidden), to a triangle drawn by the
        // shares within it, counting for the whole group; the rest are shared out over all the
        // triangles by the exact shares; a group's two estimates are weighed by how many rays
        // each stands for.
        // Per ray: the light it brings, L T times its kernel (exact unoccluded), over its
        // chance of being drawn.
        let light = |ray: &Ray| ray.radiance.as_dvec3() * (ray.kernel as f64 * ray.through as f64);
        let before = |i: usize| if i > 0 { cdf[i - 1] } else { 0.0 };
        let shift = rng.next_2d();
        let mut group_share = vec![0.0f64; self.groups];
        let mut lone = vec![glam::DVec3::ZERO; self.groups];
        let mut sent = 0u32;
        for g in 0..self.groups {
            let (first, end) = (self.group_start[g], self.group_start[g + 1]);
            let (low, high) = (before(first), cdf[end - 1]);
            group_share[g] = (high - low) / total;
            if high > low {
                // The group's triangle drawn by its share: where the draw falls in the group's
                // stretch of the cumulative shares.
                let at = low + rng.next_f64() * (high - low);
                let pick = (first + cdf[first..end].partition_point(|&c| c <= at)).min(end - 1);
                let p = (cdf[pick] - before(pick)) / (high - low);
                if p > 0.0 {
                    lone[g] = light(&self.sample(scene, accel, point, normal, skip, self.triangles[pick], shift)) / p;
                    sent += 1;
                }
            }
        }
        let extra = rays.saturating_sub(sent);
        let mut shared = vec![glam::DVec3::ZERO; self.groups];
        if extra > 0 {
            self.sampled(scene, accel, point, normal, skip, extra, &cdf, rng, |i, ray, share| {
                shared[self.group[i] as usize] += light(&ray) / (share * extra as f64);
                Vec3::ZERO
            });
        }
        let mut sum = glam::DVec3::ZERO;
        for g in 0..self.groups {
            if group_share[g] > 0.0 {
                let w = 1.0 / (1.0 + extra as f64 * group_share[g]);
                sum += w * lone[g] + (1.0 - w) * shared[g];
            }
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

    /// One ray from `point` to triangle `id`, `u` in the unit square: drawn by the receiver's
    /// cosine over the solid angle of the triangle's part in front of the point's plane, its
    /// `kernel` (the estimate of that cosine's integral over the part) then exact
    /// ([`toward_front_part`]); uniformly over that part's area where it subtends too little
    /// for that.
    #[allow(clippy::too_many_arguments)]
    fn sample(&self, scene: &Scene, accel: &Accel, point: Vec3, normal: Vec3, skip: u32, id: u32, u: glam::Vec2) -> Ray {
        let tri = &scene.triangles[id as usize];
        if let Some((dir, projected)) = toward_front_part(tri, point, normal, u) {
            let n = tri.cross().as_dvec3();
            let x = point.as_dvec3();
            let t = n.dot(tri.positions[0].as_dvec3() - x) / n.dot(dir);
            let cos_x = normal.as_dvec3().dot(dir);
            if n.dot(dir) >= 0.0 {
                return Ray::NONE;
            }
            if t > 0.0 && t.is_finite() && cos_x > 0.0 {
                let y = x + dir * t;
                let through = transmittance(accel, &self.panes, point, y.as_vec3(), skip, id, true);
                return Ray { kernel: projected as f32, through, radiance: emitted_at(scene, tri, barycentric(tri, y)) };
            }
        }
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

/// A direction drawn (by `u`) with density proportional to the receiver's cosine over the solid
/// angle that the part of `tri` in front of the plane through `point` of unit normal `normal`
/// subtends, and that part's projected solid angle (pi times its form factor from the point,
/// the contour integral): so one ray's estimate of the irradiance, L T times it, is exact
/// wherever nothing is in the way, whatever the triangle's size or distance. Uniform in solid
/// angle (Arvo's mapping of `u`, stratified), kept with chance cos / (the most the cosine
/// reaches over the part); the further tries are drawn from a stream seeded by `u`. `None`
/// where no part is in front or it subtends under 1e-9 sr.
fn toward_front_part(tri: &radray_scene::Triangle, point: Vec3, normal: Vec3, u: glam::Vec2) -> Option<(glam::DVec3, f64)> {
    use glam::DVec3;
    let (x, n) = (point.as_dvec3(), normal.as_dvec3());
    let corners = tri.positions.map(|p| p.as_dvec3());
    let h = corners.map(|p| n.dot(p - x));
    let mut poly: Vec<DVec3> = Vec::with_capacity(4);
    for i in 0..3 {
        let j = (i + 1) % 3;
        if h[i] > 0.0 {
            poly.push(corners[i]);
        }
        if (h[i] > 0.0) != (h[j] > 0.0) {
            poly.push(corners[i] + (corners[j] - corners[i]) * (h[i] / (h[i] - h[j])));
        }
    }
    if poly.len() < 3 {
        return None;
    }
    let fan: Vec<([DVec3; 3], f64)> = (1..poly.len() - 1)
        .map(|k| {
            let part = [poly[0], poly[k], poly[k + 1]];
            (part, radray_optics::spherical_triangle_solid_angle(x, part))
        })
        .collect();
    let total: f64 = fan.iter().map(|f| f.1).sum();
    if !(total > 1e-9) {
        return None;
    }
    let projected = std::f64::consts::PI * point_polygon_form_factor(x, n, &poly);
    if !(projected > 0.0) {
        return None;
    }
    let top = max_cosine(x, n, &poly);
    let draw = |u: glam::DVec2| -> Option<DVec3> {
        let (part, ux) = pick_part(&fan, total, u.x);
        radray_optics::spherical_triangle_sample(x, part, glam::DVec2::new(ux, u.y)).map(|(d, _)| d)
    };
    let mut rng = Rng::new(u.x.to_bits() as u64, u.y.to_bits() as u64, 0x636f_7369_6e65);
    let mut try_at = u.as_dvec2();
    let mut last = None;
    for _ in 0..MAX_TRIES {
        if let Some(d) = draw(try_at) {
            last = Some(d);
            if rng.next_f64() * top <= n.dot(d) {
                return Some((d, projected));
            }
        }
        try_at = glam::DVec2::new(rng.next_f64(), rng.next_f64());
    }
    last.map(|d| (d, projected))
}

/// Tries at drawing a direction by the cosine before the last one drawn is taken (the chance
/// of a try is at least the mean cosine over the most, so this is never reached in practice).
const MAX_TRIES: usize = 256;

/// The most `n . d` reaches over the directions `d` from `x` to the convex polygon `poly`: 1
/// where `n` points into it, else the most along its edges' arcs.
fn max_cosine(x: glam::DVec3, n: glam::DVec3, poly: &[glam::DVec3]) -> f64 {
    let d: Vec<glam::DVec3> = poly.iter().map(|p| (*p - x).normalize_or_zero()).collect();
    let m = d.len();
    let orientation: f64 = (0..m).map(|i| d[i].cross(d[(i + 1) % m]).dot(d[0] + d[1] + d[m - 1])).sum();
    let inside = (0..m).all(|i| n.dot(d[i].cross(d[(i + 1) % m])) * orientation.signum() >= 0.0);
    if inside {
        return 1.0;
    }
    let mut best = d.iter().map(|v| n.dot(*v)).fold(f64::MIN, f64::max);
    for i in 0..m {
        let (a, b) = (d[i], d[(i + 1) % m]);
        let axis = a.cross(b).normalize_or_zero();
        let p = n - axis * n.dot(axis);
        let q = p.normalize_or_zero();
        if q != glam::DVec3::ZERO && a.cross(q).dot(axis) >= 0.0 && q.cross(b).dot(axis) >= 0.0 {
            best = best.max(n.dot(q));
        }
    }
    (best * (1.0 + 1e-9)).min(1.0)
}

/// The barycentric weights (of vertices 1 and 2) of `y`, a point in `tri`'s plane, clamped
/// into the triangle.
fn barycentric(tri: &radray_scene::Triangle, y: glam::DVec3) -> glam::Vec2 {
    let [a, b, c] = tri.positions.map(|p| p.as_dvec3());
    let (e1, e2, r) = (b - a, c - a, y - a);
    let (d11, d12, d22) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
    let (r1, r2) = (r.dot(e1), r.dot(e2));
    let det = d11 * d22 - d12 * d12;
    if !(det > 0.0) {
        return glam::Vec2::splat(1.0 / 3.0);
    }
    let v = ((d22 * r1 - d12 * r2) / det).clamp(0.0, 1.0);
    let w = ((d11 * r2 - d12 * r1) / det).clamp(0.0, 1.0 - v);
    glam::Vec2::new(v as f32, w as f32)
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
    let area = |p: glam::Vec2, q: glam::Vec2, r: glam::Vec2| 0.5 * (q - p).perp_dot(r - p).abs() as f64;
    let parts: Vec<([glam::Vec2; 3], f64)> = (1..poly.len() - 1).map(|k| ([poly[0], poly[k], poly[k + 1]], area(poly[0], poly[k], poly[k + 1]))).collect();
    let total: f64 = parts.iter().map(|p| p.1).sum();
    if !(total > 0.0) {
        return None;
    }
    // The sub-triangle by area, `u.x` stretched over it.
    let ([p, q, r], ux) = pick_part(&parts, total, u.x as f64);
    let w = on_triangle(glam::Vec2::new((ux as f32).min(1.0 - f32::EPSILON), u.y));
    Some((p * (1.0 - w.x - w.y) + q * w.x + r * w.y, (total / 0.5) as f32))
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

#[cfg(test)]
mod tests {
    use super::*;
    use radray_scenegen::{CameraDef, GltfBuilder, MaterialDef};

    /// A room open to a sky box through a window in its north wall (every sky face straddles
    /// every wall point's horizon), with a lamp panel 2 cm from the west wall (near contact)
    /// and a striped emissive panel on the east wall (emission that varies over it).
    fn sky_room(striped_panel: bool) -> Scene {
        let mut b = GltfBuilder::new();
        let white = b.material(MaterialDef::diffuse("white", [0.7; 3]).double_sided());
        let (w, h) = (1.5f32, 2.4f32);
        let q = |a: [f32; 3], b: [f32; 3], c: [f32; 3], d: [f32; 3]| [a, b, c, d];
        // A quad wound to face `towards`.
        let facing = |mut quad: [[f32; 3]; 4], towards: [f32; 3]| {
            let [a, b, c] = [0, 1, 2].map(|k| Vec3::from(quad[k]));
            if (b - a).cross(c - a).dot(Vec3::from(towards) - a) < 0.0 {
                quad.reverse();
            }
            quad
        };
        let centre = [0.0, 1.2, 0.0];
        let mut walls = vec![
            q([-w, 0.0, -w], [w, 0.0, -w], [w, 0.0, w], [-w, 0.0, w]),
            q([-w, h, -w], [w, h, -w], [w, h, w], [-w, h, w]),
            q([-w, 0.0, w], [w, 0.0, w], [w, h, w], [-w, h, w]),
            q([-w, 0.0, -w], [-w, 0.0, w], [-w, h, w], [-w, h, -w]),
            q([w, 0.0, -w], [w, 0.0, w], [w, h, w], [w, h, -w]),
        ];
        // The north wall (z = -w) around a window from x -0.5..0.5, y 0.8..1.8.
        for (x0, x1, y0, y1) in [(-w, -0.5, 0.0, h), (0.5, w, 0.0, h), (-0.5, 0.5, 0.0, 0.8), (-0.5, 0.5, 1.8, h)] {
            walls.push(q([x0, y0, -w], [x1, y0, -w], [x1, y1, -w], [x0, y1, -w]));
        }
        b.quads("walls", &walls, Some(white));
        let sky = b.material(MaterialDef::emitter("sky", [0.0; 3], [3.0, 3.5, 4.0]));
        let s = 10.0f32;
        let sky_box = vec![
            q([-s, -s, -s], [-s, s, -s], [s, s, -s], [s, -s, -s]),
            q([-s, -s, s], [s, -s, s], [s, s, s], [-s, s, s]),
            q([-s, -s, -s], [-s, -s, s], [-s, s, s], [-s, s, -s]),
            q([s, -s, -s], [s, s, -s], [s, s, s], [s, -s, s]),
            q([-s, -s, -s], [s, -s, -s], [s, -s, s], [-s, -s, s]),
            q([-s, s, -s], [-s, s, s], [s, s, s], [s, s, -s]),
        ];
        let sky_box: Vec<_> = sky_box.into_iter().map(|quad| facing(quad, centre)).collect();
        b.quads("sky", &sky_box, Some(sky));
        let lamp = b.material(MaterialDef::emitter("lamp", [0.0; 3], [8.0; 3]));
        let x = -w + 0.02;
        b.quads("lamp", &[facing(q([x, 1.0, -0.3], [x, 1.0, 0.3], [x, 1.4, 0.3], [x, 1.4, -0.3]), centre)], Some(lamp));
        if !striped_panel {
            return radray_scene::load_slice(&b.to_glb(), "sky-room.glb", None).unwrap();
        }
        let mut rgb = Vec::new();
        for _y in 0..8 {
            for x in 0..8 {
                let v = if x % 4 == 0 { 255u8 } else { 0 };
                rgb.extend_from_slice(&[v, v, v]);
            }
        }
        let striped = b.material(MaterialDef { texture: Some(radray_scenegen::TextureDef { width: 8, height: 8, rgb }), ..MaterialDef::emitter("striped", [0.0; 3], [6.0; 3]) });
        let x = w - 0.01;
        b.mesh_with_uvs("striped", vec![[x, 0.6, -0.4], [x, 1.2, -0.4], [x, 1.2, 0.4], [x, 0.6, 0.4]], vec![[0.0, 1.0], [0.0, 0.0], [1.0, 0.0], [1.0, 1.0]], vec![0, 2, 1, 0, 3, 2], Some(striped));
        b.camera(CameraDef { name: "camera".into(), position: [0.0, 1.2, 1.0], forward: [0.0, 0.0, -1.0], up: [0.0, 1.0, 0.0], yfov: 1.0, aspect_ratio: 1.0 });
        let (mut doc, bin) = b.to_json_and_bin();
        let m = doc["materials"].as_array().unwrap().iter().position(|m| m["name"] == "striped").unwrap();
        let info = doc["materials"][m]["pbrMetallicRoughness"].as_object_mut().unwrap().remove("baseColorTexture").unwrap();
        doc["materials"][m]["emissiveTexture"] = info;
        radray_scene::load_slice(&radray_scenegen::glb_from_parts(&doc, &bin), "sky-room.glb", None).unwrap()
    }

    /// The irradiance at `point` by cosine-weighted rays over its hemisphere, each taking the
    /// emission of the emitter front it first meets, and its standard error (green channel):
    /// an oracle that shares nothing with the estimator but the scene and the ray caster.
    fn by_cosine_rays(scene: &Scene, accel: &Accel, point: Vec3, normal: Vec3, skip: u32, n: u32) -> (glam::DVec3, f64) {
        let mut rng = Rng::new(11, 12, 13);
        let (mut sum, mut squares) = (glam::DVec3::ZERO, 0.0);
        for _ in 0..n {
            let d = radray_optics::sampling::cosine_hemisphere(normal.as_dvec3(), rng.next_f64(), rng.next_f64()).as_vec3();
            let Some(hit) = accel.intersect(point, d, f32::INFINITY, |t| t != skip) else { continue };
            let tri = &scene.triangles[hit.triangle as usize];
            if scene.emits(tri) && tri.cross().dot(d) < 0.0 {
                let e = emitted_at(scene, tri, hit.barycentric).as_dvec3() * std::f64::consts::PI;
                sum += e;
                squares += e.y * e.y;
            }
        }
        let mean = sum / n as f64;
        (mean, ((squares / n as f64 - mean.y * mean.y).max(0.0) / n as f64).sqrt())
    }

    /// The final gather's direct light, averaged over many calls at 2 rays (what each of a
    /// pixel's 9 samples spends) and at 16, agrees with cosine rays at points on the floor,
    /// the ceiling, the walls beside the lamps and around the window: within 4 standard
    /// errors of the two estimates together (green channel). The ratio estimator it replaced
    /// was 5-13% off at single points.
    #[test]
    fn direct_light_agrees_with_cosine_rays() {
        for striped_panel in [false, true] {
            direct_light_at_points(striped_panel);
        }
    }

    fn direct_light_at_points(striped_panel: bool) {
        let scene = sky_room(striped_panel);
        let accel = radray_radiosity::accel_for(&scene);
        let emitters = Emitters::new(&scene);
        let points = [
            (Vec3::new(0.2, 0.0, 0.3), Vec3::Y),
            (Vec3::new(-1.2, 0.0, -1.0), Vec3::Y),
            (Vec3::new(-1.5, 0.8, 0.0), Vec3::X),
            (Vec3::new(-1.5, 1.2, 0.35), Vec3::X),
            (Vec3::new(1.5, 1.5, 0.0), -Vec3::X),
            (Vec3::new(0.0, 2.4, 0.0), -Vec3::Y),
            (Vec3::new(0.9, 1.0, 1.5), -Vec3::Z),
            (Vec3::new(0.0, 0.5, 1.5), -Vec3::Z),
        ];
        let mut worst: f64 = 0.0;
        for (k, &(p, n)) in points.iter().enumerate() {
            let skip = accel.intersect(p + n * 0.01, -n, 0.02, |_| true).map_or(u32::MAX, |h| h.triangle);
            let x = p + n * 1e-4;
            let (oracle, oracle_error) = by_cosine_rays(&scene, &accel, x, n, skip, 1_000_000);
            assert!(oracle.y > 0.01, "point {k} sees an emitter");
            for rays in [2u32, 16] {
                let calls = 40_000 / rays;
                let mut rng = Rng::new(k as u64, rays as u64, 99);
                let (mut sum, mut squares) = (glam::DVec3::ZERO, 0.0);
                for _ in 0..calls {
                    let e = emitters.irradiance(&scene, &accel, x, n, skip, rays, &mut rng).as_dvec3();
                    sum += e;
                    squares += e.y * e.y;
                }
                let mean = sum / calls as f64;
                let error = ((squares / calls as f64 - mean.y * mean.y).max(0.0) / calls as f64).sqrt();
                let sigmas = (mean.y - oracle.y).abs() / (oracle_error * oracle_error + error * error).sqrt();
                println!("striped panel {striped_panel}: point {k} at {rays} rays: {:.5} vs cosine rays {:.5} ({:+.2}%, {sigmas:.2} standard errors)", mean.y, oracle.y, 100.0 * (mean.y / oracle.y - 1.0));
                worst = worst.max(sigmas);
            }
        }
        assert!(worst < 4.0, "the final gather's direct light is {worst:.1} standard errors from cosine rays at a point");
    }

    /// `max_cosine` is the most the cosine reaches over a polygon: never below what any of
    /// 20,000 directions drawn over it, or 6,000 points along its edges, reach (it is a bound
    /// the rejection relies on), and within 0.002 of the most they reach where that is
    /// positive, for polygons beside, around and away from the normal.
    #[test]
    fn max_cosine_bounds_the_cosine_over_the_polygon() {
        let mut rng = Rng::new(3, 4, 5);
        for case in 0..200 {
            let x = glam::DVec3::ZERO;
            let n = glam::DVec3::new(rng.next_f64() - 0.5, rng.next_f64() - 0.5, rng.next_f64() - 0.5).normalize();
            let centre = glam::DVec3::new(rng.next_f64() - 0.5, rng.next_f64() - 0.5, rng.next_f64() - 0.5).normalize() * 2.0;
            let axis = centre.normalize();
            let t = axis.cross(if axis.x.abs() < 0.9 { glam::DVec3::X } else { glam::DVec3::Y }).normalize();
            let b = axis.cross(t);
            let size = 0.2 + 2.0 * rng.next_f64();
            let corners = [centre + t * size, centre + b * size, centre - t * size * 0.7 - b * size * 0.5];
            let top = max_cosine(x, n, &corners);
            let mut most = f64::MIN;
            for _ in 0..20_000 {
                let Some((d, _)) = radray_optics::spherical_triangle_sample(x, corners, glam::DVec2::new(rng.next_f64(), rng.next_f64())) else { continue };
                most = most.max(n.dot(d));
            }
            assert!(most <= top + 1e-9, "case {case}: a direction reaches {most}, over the bound {top}");
            // And densely along the edges, where the most lies unless the normal points inside.
            for k in 0..3 {
                for j in 0..=2000 {
                    let p = corners[k].lerp(corners[(k + 1) % 3], j as f64 / 2000.0);
                    most = most.max(n.dot((p - x).normalize()));
                }
            }
            assert!(most <= top + 1e-9, "case {case}: an edge reaches {most}, over the bound {top}");
            // Only polygons in front matter (the part behind is clipped away before).
            if most > 0.05 {
                assert!(top - most <= 2e-3, "case {case}: bound {top}, most found {most}");
            }
        }
    }
}
