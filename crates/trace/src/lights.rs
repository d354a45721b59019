//! Direct light from the emitters: the emitting triangles sampled by power (stratified over
//! their cumulative power), with shadow rays that thin panes attenuate by T'(theta) and every
//! other surface blocks. The `raytrace` layer takes one ray per hit; the final gather takes
//! `RenderSettings::direct_rays`.

use glam::Vec3;
use radray_accel::Accel;
use radray_optics::thin_slab;
use radray_radiosity::formfactor::point_polygon_form_factor;
use radray_scene::{MaterialKind, Scene};

use radray_optics::Rng;

/// Scenes with at most this many emitting triangles get each one's exact unoccluded share at
/// every shading point, and a shadow ray to each.
const MAX_WEIGHED: usize = 32;

/// The emitting triangles and their cumulative power (area x emitted radiosity, summed over
/// channels).
pub struct Emitters {
    triangles: Vec<u32>,
    cumulative: Vec<f64>,
    /// The squared distance below which the kernel's 1 / r^2 is held (near contact with an
    /// emitter).
    min_r2: f32,
}

impl Emitters {
    pub fn new(scene: &Scene) -> Emitters {
        let mut triangles = Vec::new();
        let mut cumulative = Vec::new();
        let mut total = 0.0f64;
        for (i, t) in scene.triangles.iter().enumerate() {
            let material = scene.material_of(t);
            let power = 0.5 * t.cross().length() as f64 * material.emission.element_sum() as f64;
            if material.is_emitter() && power > 0.0 {
                total += power;
                triangles.push(i as u32);
                cumulative.push(total);
            }
        }
        let guard = 1e-4 * scene.diagonal();
        Emitters { triangles, cumulative, min_r2: guard * guard }
    }

    /// An estimate from `rays` shadow rays of the irradiance at `point` (normal `normal`)
    /// straight from the emitters' front faces; `skip` is the triangle the point is on.
    ///
    /// Where there are few emitting triangles, each one's unoccluded irradiance is exact (the
    /// contour integral, so a point beside an emitter is no harder than one far from it) and
    /// only its visibility is estimated, by rays shared out in proportion to those exact shares:
    /// the ratio of the kernel-weighted rays that get through. Else the triangles are sampled
    /// by power.
    #[allow(clippy::too_many_arguments)]
    pub fn irradiance(&self, scene: &Scene, accel: &Accel, point: Vec3, normal: Vec3, skip: u32, rays: u32, rng: &mut Rng) -> Vec3 {
        if self.triangles.is_empty() || rays == 0 {
            return Vec3::ZERO;
        }
        if self.triangles.len() > MAX_WEIGHED {
            let cumulative = &self.cumulative;
            return self.sampled(scene, accel, point, normal, skip, rays, cumulative, rng, |_, ray, share| ray.radiance * (ray.kernel * ray.through / share as f32));
        }
        // Exact unoccluded irradiance per triangle, luminance-weighted for the shares.
        let (x, n) = (point.as_dvec3(), normal.as_dvec3());
        let mut open = Vec::with_capacity(self.triangles.len());
        let mut cdf = Vec::with_capacity(self.triangles.len());
        let mut total = 0.0;
        for &id in &self.triangles {
            let tri = &scene.triangles[id as usize];
            let [a, b, c] = tri.positions.map(|p| p.as_dvec3());
            let front = tri.cross().as_dvec3().dot(x - a) > 0.0;
            let f = if front && id != skip { point_polygon_form_factor(x, n, &[a, b, c]) } else { 0.0 };
            let e = scene.material_of(tri).emission.as_dvec3() * std::f64::consts::PI * f;
            total += e.element_sum();
            open.push(e);
            cdf.push(total);
        }
        if total <= 0.0 {
            return Vec3::ZERO;
        }
        // Per triangle: its kernel weights sent and got through. Every triangle that gives the
        // point anything gets one ray (a light in the next room, behind a wall, must be seen to
        // be hidden), the rest are shared out by the exact shares.
        let mut weight = vec![(0.0f64, 0.0f64); self.triangles.len()];
        let shift = rng.next_2d();
        let mut lit = 0;
        for (i, e) in open.iter().enumerate() {
            if e.element_sum() > 0.0 {
                let ray = self.sample(scene, accel, point, normal, skip, self.triangles[i], shift);
                weight[i].0 += ray.kernel as f64;
                weight[i].1 += (ray.kernel * ray.through) as f64;
                lit += 1;
            }
        }
        if rays > lit {
            self.sampled(scene, accel, point, normal, skip, rays - lit, &cdf, rng, |i, ray, _| {
                weight[i].0 += ray.kernel as f64;
                weight[i].1 += (ray.kernel * ray.through) as f64;
                Vec3::ZERO
            });
        }
        let mut sum = glam::DVec3::ZERO;
        for (e, &(sent, through)) in open.iter().zip(&weight) {
            // All of a triangle's rays may miss its visible part (it straddles the horizon):
            // it is then taken as seen.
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
        let su = u.x.sqrt();
        let [a, b, c] = tri.positions;
        let y = a * (1.0 - su) + b * (su * (1.0 - u.y)) + c * (su * u.y);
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
        let kernel = cos_x * cos_y / r2.max(self.min_r2) * 0.5 * cross.length();
        let through = accel.transmittance(point, y, |t, d| {
            if t == skip || t == id {
                return 1.0;
            }
            match scene.material_of(&scene.triangles[t as usize]).kind {
                MaterialKind::ThinWindow { ior } => {
                    let n = scene.triangles[t as usize].cross().normalize_or_zero();
                    thin_slab(n.dot(d), ior).1
                }
                _ => 0.0,
            }
        });
        Ray { kernel, through, radiance: scene.material_of(tri).emission }
    }
}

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
