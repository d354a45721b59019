//! radray-trace: the view-dependent pass, from the scene's camera.
//!
//! [`View`] is a pinhole camera with an image size; [`render`] traces camera rays with
//! stratified supersampling (a box filter, as ../shared/SCENES.md says), in parallel over rows,
//! and at each diffuse hit reads the interpolated pass-one radiosity as radiance B / pi. Pixels
//! where a directly seen emitter's edge crosses get many more samples, so a light's summed
//! radiance is right. The result is a [`Frame`] of layers and AOVs (depth, normal, albedo,
//! element id). The tracer sees radiosity only through
//! [`radray_radiosity::RadiositySolution`].

use glam::Vec3;
use radray_accel::Accel;
use radray_image::Image;
use radray_radiosity::mesh::Face;
use radray_radiosity::{Progress, RadiositySolution};
use radray_scene::{Camera, Scene};
use rayon::prelude::*;

/// A camera and the image it makes.
#[derive(Clone, Debug)]
pub struct View {
    pub position: Vec3,
    pub right: Vec3,
    pub up: Vec3,
    pub forward: Vec3,
    pub tan_half_fov_y: f32,
    pub width: usize,
    pub height: usize,
}

impl View {
    pub fn new(camera: &Camera, width: usize, height: usize) -> View {
        View {
            position: camera.position,
            right: camera.right,
            up: camera.up,
            forward: camera.forward,
            tan_half_fov_y: (camera.yfov * 0.5).tan(),
            width,
            height,
        }
    }

    /// The unit direction through image position (x, y) in pixels (top-left origin).
    pub fn direction(&self, x: f32, y: f32) -> Vec3 {
        let aspect = self.width as f32 / self.height as f32;
        let px = (2.0 * x / self.width as f32 - 1.0) * self.tan_half_fov_y * aspect;
        let py = (1.0 - 2.0 * y / self.height as f32) * self.tan_half_fov_y;
        (self.forward + self.right * px + self.up * py).normalize()
    }
}

/// Camera-pass settings.
#[derive(Clone, Copy, Debug)]
pub struct RenderSettings {
    /// Stratified samples per pixel along each axis (n^2 per pixel).
    pub samples: u32,
    /// Samples per axis for pixels that see an emitter's edge.
    pub edge_samples: u32,
    /// Interpolate vertex radiosities (Gouraud) rather than show constant elements.
    pub smooth: bool,
}

impl RenderSettings {
    /// The camera-pass share of a quality preset: 2x2, 3x3 or 4x4 samples per pixel.
    pub fn preset(quality: radray_radiosity::Quality) -> RenderSettings {
        let samples = match quality {
            radray_radiosity::Quality::Draft => 2,
            radray_radiosity::Quality::Medium => 3,
            radray_radiosity::Quality::High => 4,
        };
        RenderSettings { samples, edge_samples: (samples * 4).max(16), smooth: true }
    }
}

impl Default for RenderSettings {
    /// The medium preset.
    fn default() -> Self {
        RenderSettings::preset(radray_radiosity::Quality::Medium)
    }
}

/// A rendered frame: the radiosity layer and AOVs of the pixel centres.
#[derive(Clone, Debug)]
pub struct Frame {
    pub width: usize,
    pub height: usize,
    /// Pass one seen from the camera (radiance).
    pub radiosity: Image,
    /// Distance along the centre ray to the first hit (infinity for none).
    pub depth: Vec<f32>,
    /// World-space geometric normal of the face seen, at the pixel centre.
    pub normal: Image,
    /// Diffuse reflectance of the face seen, at the pixel centre.
    pub albedo: Image,
    /// The leaf element seen at the pixel centre, or -1.
    pub element: Vec<f32>,
    /// Whether any sample of the pixel sees an emitter directly.
    pub emitter: Vec<bool>,
}

struct Sample {
    radiance: Vec3,
    emitter: bool,
}

fn trace(scene: &Scene, accel: &Accel, solution: &RadiositySolution, origin: Vec3, dir: Vec3, smooth: bool) -> (Sample, Option<(radray_accel::Hit, Face)>) {
    let Some(hit) = accel.intersect(origin, dir, f32::INFINITY, |_| true) else {
        return (Sample { radiance: Vec3::ZERO, emitter: false }, None);
    };
    let tri = &scene.triangles[hit.triangle as usize];
    let face = if tri.cross().dot(dir) < 0.0 { Face::Front } else { Face::Back };
    let point = origin + dir * hit.t;
    let material = scene.material_of(tri);
    let radiance = match solution.at(hit.triangle, point, face, smooth) {
        Some(p) => p.radiosity * texture_detail(scene, solution, tri, &hit, p.element) / std::f32::consts::PI,
        None => Vec3::ZERO,
    };
    let emitter = face == Face::Front && material.is_emitter();
    (Sample { radiance, emitter }, Some((hit, face)))
}

/// Pass one used each element's mean reflectance; the image re-applies the texture's detail as
/// the texel's reflectance over that mean (../shared/SCENES.md). One where there is no texture.
fn texture_detail(scene: &Scene, solution: &RadiositySolution, tri: &radray_scene::Triangle, hit: &radray_accel::Hit, element: u32) -> Vec3 {
    let material = scene.material_of(tri);
    let (Some(texture), Some(uvs)) = (material.base_color_texture.and_then(|i| scene.textures.get(i as usize)), tri.uvs) else {
        return Vec3::ONE;
    };
    let (b1, b2) = (hit.barycentric.x, hit.barycentric.y);
    let uv = uvs[0] * (1.0 - b1 - b2) + uvs[1] * b1 + uvs[2] * b2;
    let el = &solution.mesh.elements[element as usize];
    let poly = &solution.mesh.polygons[el.polygon as usize];
    let texel = (poly.reflectance * texture.sample(uv)).min(Vec3::ONE);
    let mean = el.reflectance;
    Vec3::select(mean.cmpgt(Vec3::ZERO), texel / mean.max(Vec3::splat(f32::MIN_POSITIVE)), Vec3::ONE)
}

fn jitter(pixel: u64, k: u64) -> (f32, f32) {
    // A small hash per (pixel, sample): deterministic at any thread count.
    let mut z = pixel.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ k.wrapping_mul(0xD1B5_4A32_D192_ED03);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    ((z >> 40) as f32 / (1u64 << 24) as f32, ((z >> 16) & 0xFF_FFFF) as f32 / (1u64 << 24) as f32)
}

/// Renders the radiosity solution from `view`.
pub fn render(scene: &Scene, accel: &Accel, solution: &RadiositySolution, view: &View, settings: &RenderSettings, progress: &dyn Progress) -> Frame {
    let (w, h) = (view.width, view.height);
    progress.start("render", h as u64);
    let rows: Vec<Vec<(Vec3, f32, Vec3, Vec3, f32, bool)>> = (0..h)
        .into_par_iter()
        .map(|y| {
            let row = (0..w)
                .map(|x| {
                    let pixel = (y * w + x) as u64;
                    let strat = |n: u32, salt: u64| -> (Vec3, usize, usize) {
                        let mut sum = Vec3::ZERO;
                        let mut emitters = 0;
                        for j in 0..n {
                            for i in 0..n {
                                let (jx, jy) = jitter(pixel, salt + (j * n + i) as u64);
                                let sx = x as f32 + (i as f32 + jx) / n as f32;
                                let sy = y as f32 + (j as f32 + jy) / n as f32;
                                let (s, _) = trace(scene, accel, solution, view.position, view.direction(sx, sy), settings.smooth);
                                sum += s.radiance;
                                emitters += s.emitter as usize;
                            }
                        }
                        (sum, emitters, (n * n) as usize)
                    };
                    let (mut sum, emitters, mut count) = strat(settings.samples, 0);
                    if emitters > 0 && emitters < count && settings.edge_samples > settings.samples {
                        let (s2, _, c2) = strat(settings.edge_samples, 1 << 20);
                        sum += s2;
                        count += c2;
                    }
                    let (centre, hit) = trace(scene, accel, solution, view.position, view.direction(x as f32 + 0.5, y as f32 + 0.5), settings.smooth);
                    let (depth, normal, albedo, element) = match hit {
                        Some((hit, face)) => {
                            let tri = &scene.triangles[hit.triangle as usize];
                            let n = tri.cross().normalize() * if face == Face::Front { 1.0 } else { -1.0 };
                            let point = view.position + view.direction(x as f32 + 0.5, y as f32 + 0.5) * hit.t;
                            let element = solution.at(hit.triangle, point, face, false).map(|p| p.element);
                            let albedo = element.map(|e| solution.mesh.elements[e as usize].reflectance).unwrap_or(Vec3::ZERO);
                            (hit.t, n, albedo, element.map(|e| e as f32).unwrap_or(-1.0))
                        }
                        None => (f32::INFINITY, Vec3::ZERO, Vec3::ZERO, -1.0),
                    };
                    (sum / count as f32, depth, normal, albedo, element, emitters > 0 || centre.emitter)
                })
                .collect();
            progress.advance(1);
            row
        })
        .collect();
    progress.finish();
    let mut frame = Frame {
        width: w,
        height: h,
        radiosity: Image::new(w, h),
        depth: vec![0.0; w * h],
        normal: Image::new(w, h),
        albedo: Image::new(w, h),
        element: vec![-1.0; w * h],
        emitter: vec![false; w * h],
    };
    for (y, row) in rows.into_iter().enumerate() {
        for (x, (c, d, n, a, e, em)) in row.into_iter().enumerate() {
            let i = y * w + x;
            frame.radiosity.pixels[i] = c;
            frame.depth[i] = d;
            frame.normal.pixels[i] = n;
            frame.albedo.pixels[i] = a;
            frame.element[i] = e;
            frame.emitter[i] = em;
        }
    }
    frame
}
