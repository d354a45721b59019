//! radray-trace: pass two, the view-dependent Whitted ray tracer, from the scene's camera.
//!
//! [`View`] is a pinhole camera with an image size; [`render`] traces camera rays with
//! stratified supersampling (a box filter, as ../shared/SCENES.md says), in parallel over rows.
//! At a diffuse hit it reads the interpolated pass-one radiosity as radiance B / pi; at a mirror
//! it reflects, at glass it splits by Fresnel (refraction, total internal reflection), at a thin
//! pane it reflects R' and passes T' straight through, at a glossy metal it samples the GGX lobe;
//! recursion stops at a depth or when a branch's weight falls below a cutoff. Where a camera
//! path first leaves a specular surface it gathers through a small frustum (a cone of rays: the
//! pixel's footprint for a mirror, the GGX lobe for a glossy metal), so reflections of the
//! radiosity mesh are smooth. What each specular kind does is `radray_optics::scatter`, the model
//! pass one's extended form factors use too.
//!
//! Light is counted once: pass one carries every path from the lights to the diffuse surfaces,
//! through specular surfaces included (Heckbert: L (D|S)* D); pass two adds the eye's specular
//! chain, E S* D, reading the radiosity where it first meets a diffuse surface. With the final
//! gather (the default) pass two computes that surface's direct light L D by shadow rays
//! (`lights.rs`) and takes only the rest, pass one's indirect irradiance, from the solution.
//! The `raytrace` layer is a separate, classic Whitted render for comparison: direct light by
//! one shadow ray at diffuse hits, the same specular recursion, no radiosity.
//!
//! The result is a [`Frame`]: `combined`, `radiosity` (the diffuse first hits as shaded),
//! `direct` (the final gather's share of it), `specular` (combined minus radiosity), optionally
//! `raytrace`, and AOVs (depth, normal, albedo, element id). The tracer sees radiosity only
//! through [`RadiositySolution::surface`] (and [`RadiositySolution::polygon_of`]): what a hit
//! needs, never the mesh.

mod lights;

use glam::{Mat4, Vec3, Vec4};
use radray_accel::{Accel, Hit};
use radray_image::Image;
use radray_optics::sampling::cone_direction;
use radray_optics::{ggx_cos_weighted, ggx_pdf, scatter_shaded, Rng, Scatter};
use radray_radiosity::{Progress, RadiositySolution, SurfacePoint};
use radray_scene::{Camera, Face, Scene};
use rayon::prelude::*;

use lights::Emitters;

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

    /// OpenEXR's `worldToCamera` matrix: camera space has x right, y up and looks down +z
    /// (left-handed; glTF's camera looks down -Z), for row vectors (`p · M`, Imath's
    /// convention), row-major.
    pub fn world_to_camera(&self) -> [f32; 16] {
        self.camera_matrix().to_cols_array()
    }

    /// OpenEXR's `worldToNDC` matrix (row vectors, row-major): after the divide by w, x and y
    /// span the display window from (0, 0) at its top-left corner to (1, 1) at its bottom-right
    /// (pixel (x, y) is NDC (x / width, y / height)), and z is `1 - near / depth`.
    pub fn world_to_ndc(&self, near: f32) -> [f32; 16] {
        let aspect = self.width as f32 / self.height as f32;
        let (sx, sy) = (0.5 / (self.tan_half_fov_y * aspect), -0.5 / self.tan_half_fov_y);
        // Column-vector form: x_h = sx x + z/2, y_h = sy y + z/2, z_h = z - near, w = z.
        let projection = Mat4::from_cols(Vec4::new(sx, 0.0, 0.0, 0.0), Vec4::new(0.0, sy, 0.0, 0.0), Vec4::new(0.5, 0.5, 1.0, 1.0), Vec4::new(0.0, 0.0, -near, 0.0));
        (projection * self.camera_matrix()).to_cols_array()
    }

    /// World to camera space for column vectors: its transpose, stored column by column, is the
    /// row-vector matrix row by row.
    fn camera_matrix(&self) -> Mat4 {
        let row = |axis: Vec3| Vec4::new(axis.x, axis.y, axis.z, -axis.dot(self.position));
        Mat4::from_cols(row(self.right), row(self.up), row(self.forward), Vec4::W).transpose()
    }

    /// The angle one pixel subtends at the image centre.
    pub fn pixel_angle(&self) -> f32 {
        2.0 * self.tan_half_fov_y / self.height as f32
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
    /// Specular bounces at most along a path.
    pub max_depth: u32,
    /// A branch whose weight (largest channel) falls below this is not traced.
    pub cutoff: f32,
    /// Rays of the frustum gathered where a camera path first leaves a specular surface.
    pub frustum_rays: u32,
    /// Also render the classic Whitted `raytrace` layer.
    pub raytrace: bool,
    /// Final gather: at diffuse hits, direct light from the emitters by shadow rays per pixel
    /// (sharp shadows finer than any element) plus pass one's indirect irradiance, in place of
    /// pass one's radiosity (Lischinski, Tampieri & Greenberg 1993).
    pub final_gather: bool,
    /// Shadow rays per diffuse hit in the final gather.
    pub direct_rays: u32,
    /// Mixed into every random number pass two draws (`--seed`); 0 by default.
    pub seed: u64,
}

impl RenderSettings {
    /// The camera-pass share of a quality preset: 2x2, 3x3 or 4x4 samples per pixel, 2, 4 or 8
    /// frustum rays, the final gather with 8, 16 or 32 shadow rays a diffuse hit.
    pub fn preset(quality: radray_radiosity::Quality) -> RenderSettings {
        let (samples, frustum_rays, direct_rays) = match quality {
            radray_radiosity::Quality::Draft => (2, 2, 8),
            radray_radiosity::Quality::Medium => (3, 4, 16),
            radray_radiosity::Quality::High => (4, 8, 32),
        };
        RenderSettings { samples, edge_samples: (samples * 4).max(16), smooth: true, max_depth: 8, cutoff: 1e-3, frustum_rays, raytrace: true, final_gather: true, direct_rays, seed: 0 }
    }
}

impl Default for RenderSettings {
    /// The medium preset.
    fn default() -> Self {
        RenderSettings::preset(radray_radiosity::Quality::Medium)
    }
}

/// A rendered frame: the colour layers and the AOVs of the pixel centres.
#[derive(Clone, Debug)]
pub struct Frame {
    /// The size of what this holds: the whole frame's width, and its rows (all of them, or a
    /// band's, [`render_band_cancellable`]).
    pub width: usize,
    pub height: usize,
    /// The whole frame's row this holds first (0 but for a band).
    pub y0: usize,
    /// The two-pass image (radiance).
    pub combined: Image,
    /// Pass one seen from the camera: the radiosity of the first surface hit (specular surfaces
    /// show only their diffuse part, which is none).
    pub radiosity: Image,
    /// What pass two adds: `combined - radiosity`.
    pub specular: Image,
    /// Classic Whitted ray tracing with direct light only, if asked for.
    pub raytrace: Option<Image>,
    /// With the final gather, the direct light it computed at the first diffuse hits (the rest of
    /// `radiosity` is pass one's indirect light and the emitters' own radiance).
    pub direct: Option<Image>,
    /// Planar camera-space depth of the centre ray's first hit: its distance along the view
    /// direction, not along the ray (what defocus tools expect); [`BACKGROUND_DEPTH`] where the
    /// ray hits nothing.
    pub depth: Vec<f32>,
    /// Coverage: the share of the pixel's camera samples that hit geometry (box filter, the
    /// same samples as the colour, which is therefore premultiplied by it).
    pub alpha: Vec<f32>,
    /// World-space geometric normal of the face seen, at the pixel centre.
    pub normal: Image,
    /// Reflectance of the face seen (diffuse, or a metal's specular colour), at the centre.
    pub albedo: Image,
    /// The leaf element seen at the pixel centre, or -1.
    pub element: Vec<f32>,
    /// Whether any sample of the pixel sees an emitter directly.
    pub emitter: Vec<bool>,
    /// Whether any sample's camera path first meets a non-specular surface at an emitter's
    /// front face: directly, in a mirror or through glass (by a branch carrying at least
    /// [`SEEN_WEIGHT`] of the sample). What the reference tests judge by summed radiance.
    pub emitter_seen: Vec<bool>,
    /// Whether the centre ray's first hit is a specular surface.
    pub specular_hit: Vec<bool>,
    /// Whether the pixel was shaded from its shared corners rather than sampled.
    pub from_corners: Vec<bool>,
}

impl Frame {
    /// How many pixels were shaded from their shared corners.
    pub fn corner_pixels(&self) -> usize {
        self.from_corners.iter().filter(|&&c| c).count()
    }
}

/// The power heuristic's weight (Veach 1997) of a sample drawn with density `a` against another
/// strategy's density `b` for the same direction.
fn power_heuristic(a: f32, b: f32) -> f32 {
    let (a2, b2) = (a * a, b * b);
    if a2 + b2 > 0.0 && (a2 + b2).is_finite() {
        a2 / (a2 + b2)
    } else if a.is_infinite() {
        1.0
    } else {
        0.0
    }
}

/// A specular branch carrying at least this share of its sample counts as seeing what it
/// reaches ([`Frame::emitter_seen`]): a mirror's or glass's transmission, not glass's 4%
/// Fresnel reflection.
pub const SEEN_WEIGHT: f32 = 0.1;

thread_local! {
    /// Set by [`Tracer::radiance`] when a camera path's specular branch reaches an emitter; a
    /// camera sample clears and reads it (one sample runs on one thread, start to end).
    static SEEN_THROUGH: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// The depth of a pixel whose centre ray hits nothing: finite, so that depth tools can read it,
/// and farther than anything a scene holds (Blender writes the same for its background).
pub const BACKGROUND_DEPTH: f32 = 1e10;

/// How diffuse hits are shaded.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Shading {
    /// Pass one's radiosity, B / pi.
    Radiosity,
    /// Emission plus direct light by shadow rays (the `raytrace` layer).
    Direct,
}

/// How far a path has gone: specular bounces (which spend `max_depth`) and all events
/// (total internal reflections included, capped at 8 x `max_depth`); and its share of the
/// pixel (the branch weights and frustum shares along it), which scales the final gather's
/// shadow rays where it ends.
#[derive(Clone, Copy)]
struct Depth {
    bounces: u32,
    events: u32,
    share: f32,
}

impl Default for Depth {
    /// A camera ray.
    fn default() -> Self {
        Depth { bounces: 0, events: 0, share: 1.0 }
    }
}

/// What one camera sample found.
#[derive(Clone, Copy, Default)]
struct Sample {
    combined: Vec3,
    radiosity: Vec3,
    direct: Vec3,
    raytrace: Vec3,
    emitter: bool,
    /// Whether it first met an emitter past the specular surfaces ([`Frame::emitter_seen`]).
    seen: bool,
    /// Whether the camera ray hit geometry.
    hit: bool,
}

impl std::ops::AddAssign for Sample {
    /// Sums the radiances (a pixel's samples; `emitter` and `hit` are counted by the caller).
    fn add_assign(&mut self, s: Sample) {
        self.combined += s.combined;
        self.radiosity += s.radiosity;
        self.direct += s.direct;
        self.raytrace += s.raytrace;
    }
}

/// The diffuse radiance leaving a hit, and the final gather's direct share of it.
#[derive(Clone, Copy, Default)]
struct Shade {
    radiance: Vec3,
    direct: Vec3,
    /// Which punctual lights the final gather found lighting the point
    /// ([`lights::punctual_and_lit`]), where it took them.
    lit: Option<u64>,
}

struct Tracer<'a> {
    scene: &'a Scene,
    accel: &'a Accel,
    solution: &'a RadiositySolution,
    settings: RenderSettings,
    emitters: Emitters,
    /// Half-angle of the frustum at a perfect mirror: half a pixel.
    footprint: f32,
    /// Origin offset off a surface, for rays leaving it.
    eps: f32,
    /// Beyond the scene: how long a shadow ray towards a directional light is.
    far: f32,
    /// The punctual lights' images in flat mirrors.
    images: Vec<radray_radiosity::punctual::VirtualLight>,
}

/// A surface point a ray met.
struct SurfaceHit<'a> {
    hit: Hit,
    point: Vec3,
    /// Unit geometric normal of the face the ray met (pointing back at the ray): sides and ray
    /// offsets.
    normal: Vec3,
    /// The shading normal there, on the same side (the geometric one where the mesh has none):
    /// what specular surfaces reflect and refract about.
    shading: Vec3,
    face: Face,
    material: &'a radray_scene::Material,
}

impl<'a> Tracer<'a> {
    fn first_hit(&self, origin: Vec3, dir: Vec3, skip: u32) -> Option<SurfaceHit<'a>> {
        let hit = self.accel.intersect(origin, dir, f32::INFINITY, |t| t != skip)?;
        let tri = &self.scene.triangles[hit.triangle as usize];
        let n = tri.cross().normalize_or_zero();
        let face = if n.dot(dir) < 0.0 { Face::Front } else { Face::Back };
        let normal = if face == Face::Front { n } else { -n };
        let shading = tri.shading_normal(hit.barycentric, normal);
        Some(SurfaceHit { hit, point: origin + dir * hit.t, normal, shading, face, material: self.scene.material_of(tri) })
    }

    /// The radiance `s` emits back along the ray: its material's emission times the emissive
    /// texture there, from the front face only.
    fn emitted(&self, s: &SurfaceHit) -> Vec3 {
        if s.face != Face::Front || !s.material.is_emitter() {
            return Vec3::ZERO;
        }
        s.material.emission * self.scene.emission_detail(&self.scene.triangles[s.hit.triangle as usize], s.hit.barycentric)
    }

    /// The diffuse part of the radiance leaving `s` back along the ray.
    fn diffuse(&self, s: &SurfaceHit, shading: Shading, rng: &mut Rng) -> Vec3 {
        self.shade(s, shading, 1.0, rng).radiance
    }

    /// The diffuse part of the radiance leaving `s` back along the ray, with its direct share;
    /// `share` is the path's share of its pixel (the final gather spends that share of its
    /// rays, at least one).
    fn shade(&self, s: &SurfaceHit, shading: Shading, share: f32, rng: &mut Rng) -> Shade {
        use std::f32::consts::PI;
        match shading {
            Shading::Radiosity => match self.solution.surface(s.hit.triangle, s.point, s.face, self.settings.smooth) {
                Some(p) => {
                    let detail = texture_detail(self.scene, &s.hit, &p);
                    match p.indirect.filter(|_| self.settings.final_gather && p.reflectance.max_element() > 0.0) {
                        // E + rho (H_direct + H_indirect): the direct irradiance by shadow rays here.
                        Some(indirect) => {
                            let rays = ((self.settings.direct_rays as f32 * share).ceil() as u32).clamp(1, self.settings.direct_rays.max(1));
                            let x = s.point + s.normal * self.eps;
                            let (punctual, lit) = lights::punctual_and_lit(self.scene, self.accel, &self.emitters.panes, &self.images, x, s.normal, s.hit.triangle, self.far);
                            let h = self.emitters.irradiance(self.scene, self.accel, x, s.normal, s.hit.triangle, rays, rng) + punctual;
                            let direct = p.reflectance * detail * h / PI;
                            Shade { radiance: self.emitted(s) + (p.reflectance * detail * indirect) / PI + direct, direct, lit: Some(lit) }
                        }
                        // An emission that varies over the surface is shown as it is here, and
                        // the element's own reflected light beside it: interpolated corners would
                        // smear the emission of neighbouring elements into this one.
                        None if s.face == Face::Front && s.material.is_emitter() && self.scene.varies_over(&self.scene.triangles[s.hit.triangle as usize]) => {
                            let own = self.solution.surface(s.hit.triangle, s.point, s.face, false).unwrap_or(p);
                            Shade { radiance: self.emitted(s) + (own.radiosity - own.emission).max(Vec3::ZERO) * detail / PI, direct: Vec3::ZERO, lit: None }
                        }
                        None => Shade { radiance: p.radiosity * detail / PI, direct: Vec3::ZERO, lit: None },
                    }
                }
                None => Shade::default(),
            },
            Shading::Direct => {
                let emitted = self.emitted(s);
                if s.material.kind.is_specular() || (s.face == Face::Back && !s.material.two_faced()) {
                    return Shade { radiance: emitted, direct: Vec3::ZERO, lit: None };
                }
                let albedo = self.solution.surface(s.hit.triangle, s.point, s.face, false).map_or(Vec3::ZERO, |p| p.reflectance);
                let x = s.point + s.normal * self.eps;
                let h = self.emitters.irradiance(self.scene, self.accel, x, s.normal, s.hit.triangle, 1, rng) + lights::punctual_and_lit(self.scene, self.accel, &self.emitters.panes, &self.images, x, s.normal, s.hit.triangle, self.far).0;
                let radiance = emitted + albedo / PI * h;
                Shade { radiance, direct: Vec3::ZERO, lit: None }
            }
        }
    }

    /// Radiance arriving at `origin` from `dir`, after `depth` specular bounces.
    fn radiance(&self, origin: Vec3, dir: Vec3, skip: u32, depth: Depth, weight: f32, shading: Shading, rng: &mut Rng) -> Vec3 {
        self.radiance_drawn(origin, dir, skip, depth, weight, shading, None, rng)
    }

    /// [`Tracer::radiance`] along a direction a glossy lobe drew with density `lobe_pdf`: an
    /// emitter met there counts with the lobe's multiple-importance weight (the power
    /// heuristic, Veach 1997), the light sampling at the glossy surface counting the rest.
    #[allow(clippy::too_many_arguments)]
    fn radiance_drawn(&self, origin: Vec3, dir: Vec3, skip: u32, depth: Depth, weight: f32, shading: Shading, lobe_pdf: Option<f32>, rng: &mut Rng) -> Vec3 {
        let Some(s) = self.first_hit(origin, dir, skip) else { return Vec3::ZERO };
        let emitter = s.face == Face::Front && s.material.is_emitter();
        if weight >= SEEN_WEIGHT && emitter {
            SEEN_THROUGH.with(|c| c.set(true));
        }
        let mut radiance = self.shade(&s, shading, depth.share, rng).radiance + self.scatter(&s, dir, depth, weight, shading, false, rng);
        if let (Some(pb), true) = (lobe_pdf, emitter) {
            let pl = self.emitters.pdf(self.scene, origin, s.hit.triangle, s.point);
            radiance -= self.emitted(&s) * (1.0 - power_heuristic(pb, pl));
        }
        radiance
    }

    /// The specular part of the radiance leaving `s` back along `dir`: reflection and
    /// transmission traced further. `first` marks the camera path's first specular event, where
    /// a frustum of rays is gathered.
    #[allow(clippy::too_many_arguments)]
    fn scatter(&self, s: &SurfaceHit, dir: Vec3, depth: Depth, weight: f32, shading: Shading, first: bool, rng: &mut Rng) -> Vec3 {
        if !s.material.kind.is_specular() || depth.bounces >= self.settings.max_depth || depth.events >= 8 * self.settings.max_depth.max(1) {
            return Vec3::ZERO;
        }
        let n = s.normal;
        let tri = s.hit.triangle;
        let off = |d: Vec3| s.point + n * if d.dot(n) > 0.0 { self.eps } else { -self.eps };
        // A branch of weight `w` that counts `part` of this event's result, drawn by a glossy
        // lobe with density `lobe_pdf` if given.
        let branch = |d: Vec3, w: f32, part: f32, lobe_pdf: Option<f32>, rng: &mut Rng| -> Vec3 {
            if w * weight < self.settings.cutoff {
                return Vec3::ZERO;
            }
            let next = Depth { bounces: depth.bounces + 1, events: depth.events + 1, share: depth.share * w * part };
            self.radiance_drawn(off(d), d, tri, next, w * weight, shading, lobe_pdf, rng) * w
        };
        let event = scatter_shaded(s.material, s.face, dir, n, s.shading);
        match event {
            Scatter::Mirror { colour, .. } | Scatter::Glossy { colour, .. } => {
                let w = colour.max_element();
                let lobe = match event {
                    Scatter::Glossy { normal, wo, alpha, .. } => Some((normal, wo, alpha)),
                    _ => None,
                };
                let rays = if first { self.settings.frustum_rays.max(1) } else { 1 };
                let mut sum = Vec3::ZERO;
                for k in 0..rays {
                    let u = rng.next_2d();
                    // A direction and its weight: the GGX lobe's, or the mirror direction's
                    // cone (whose rays near grazing can point into the mirror: those see its
                    // back, and count nothing).
                    let sample = match event {
                        Scatter::Mirror { dir: mirrored, .. } => Some((cone_direction(mirrored, if first { self.footprint } else { 0.0 }, k, rays, u), 1.0)).filter(|(d, _)| d.dot(n) > 0.0),
                        _ => event.sample_lobe(u),
                    };
                    if let Some((d, g)) = sample {
                        let pdf = lobe.map(|(normal, wo, alpha)| ggx_pdf(normal, wo, d, alpha));
                        sum += branch(d, w * g, 1.0 / rays as f32, pdf, rng) / w.max(1e-12) * colour;
                    }
                    // A glossy lobe also samples the emitters (a small bright light is what its
                    // own rays rarely find: the panel would sparkle), weighed against the
                    // lobe's own rays by the power heuristic.
                    if let Some((normal, wo, alpha)) = lobe {
                        let from = off(normal);
                        if let Some((d, pl, arriving)) = self.emitters.sample_direction(self.scene, self.accel, from, tri, rng.next_f32(), rng.next_2d()) {
                            if d.dot(n) > 0.0 {
                                let pb = ggx_pdf(normal, wo, d, alpha);
                                sum += colour * arriving * (ggx_cos_weighted(normal, wo, d, alpha) * power_heuristic(pl, pb) / pl);
                            }
                        }
                    }
                }
                sum / rays as f32
            }
            Scatter::Split { reflected, transmitted, reflectance, transmittance, .. } => branch(reflected, reflectance, 1.0, None, rng) + branch(transmitted, transmittance, 1.0, None, rng) * event.radiance_transmitted(transmitted),
            // Lossless and unbranched: the depth is not spent, the event cap still counts.
            Scatter::TotalInternal { dir: d } => self.radiance(off(d), d, tri, Depth { events: depth.events + 1, ..depth }, weight, shading, rng),
            Scatter::Absorbed => Vec3::ZERO,
        }
    }

    /// The polygon and face of a hit whose radiance is pass one's smooth radiosity alone (a
    /// diffuse, untextured surface): where all of a pixel's corners and its centre see the same
    /// one, the pixel is shaded from its corners (see [`render`]).
    fn plain(&self, s: &SurfaceHit) -> Option<(u32, Face)> {
        if s.material.kind.is_specular() || self.scene.varies_over(&self.scene.triangles[s.hit.triangle as usize]) {
            return None;
        }
        Some((self.solution.polygon_of(s.hit.triangle, s.face)?, s.face))
    }

    /// Corner `index` of the pixel grid: its plain surface and the radiance there, if it sees
    /// one.
    fn corner(&self, origin: Vec3, dir: Vec3, index: u64) -> Option<Corner> {
        let s = self.first_hit(origin, dir, u32::MAX)?;
        let surface = self.plain(&s)?;
        let shade = self.shade(&s, Shading::Radiosity, 1.0, &mut Rng::new(index, self.settings.seed, 0xC0_4E25));
        // Which punctual lights reach it, for the test of a shadow's edge between corners: the
        // final gather's, or where it took none (a translucent face) found here.
        let lit = match shade.lit {
            Some(lit) => lit,
            None if self.scene.lights.is_empty() || !self.settings.final_gather => 0,
            None => lights::punctual_and_lit(self.scene, self.accel, &self.emitters.panes, &self.images, s.point + s.normal * self.eps, s.normal, s.hit.triangle, self.far).1,
        };
        Some(Corner { surface, radiance: shade.radiance, direct: shade.direct, lit })
    }

    /// One camera ray: its combined, radiosity and (if asked) raytrace radiance.
    /// `share` is the sample's share of the final gather's rays (see [`SAMPLED_PIXEL_SHARE`]).
    fn camera_sample(&self, origin: Vec3, dir: Vec3, share: f32, rng: &mut Rng) -> Sample {
        let Some(s) = self.first_hit(origin, dir, u32::MAX) else { return Sample::default() };
        let shade = self.shade(&s, Shading::Radiosity, share, rng);
        SEEN_THROUGH.with(|c| c.set(false));
        let combined = shade.radiance + self.scatter(&s, dir, Depth { share, ..Depth::default() }, 1.0, Shading::Radiosity, true, rng);
        let seen_through = SEEN_THROUGH.with(|c| c.get());
        let raytrace = if self.settings.raytrace { self.diffuse(&s, Shading::Direct, rng) + self.scatter(&s, dir, Depth::default(), 1.0, Shading::Direct, true, rng) } else { Vec3::ZERO };
        let emitter = s.face == Face::Front && s.material.is_emitter();
        Sample { combined, radiosity: shade.radiance, direct: shade.direct, raytrace, emitter, seen: emitter || seen_through, hit: true }
    }
}

/// Pass one used each element's mean reflectance; the image re-applies the texture's detail as
/// the texel's reflectance over that mean (../shared/SCENES.md). One where there is no texture.
fn texture_detail(scene: &Scene, hit: &Hit, surface: &SurfacePoint) -> Vec3 {
    let tri = &scene.triangles[hit.triangle as usize];
    if !scene.varies_over(tri) {
        return Vec3::ONE;
    }
    let texel = (surface.base_reflectance * scene.base_color_detail(tri, hit.barycentric)).min(Vec3::ONE);
    let mean = surface.reflectance;
    Vec3::select(mean.cmpgt(Vec3::ZERO), texel / mean.max(Vec3::splat(f32::MIN_POSITIVE)), Vec3::ONE)
}

/// A sampled pixel spends this many times the final gather's rays of one point, shared among
/// its samples (a pixel shaded from its corners has four points' worth, each shared with its
/// neighbours).
const SAMPLED_PIXEL_SHARE: f32 = 1.0;

/// A pixel-grid corner that sees a plain surface ([`Tracer::plain`]).
#[derive(Clone, Copy)]
struct Corner {
    surface: (u32, Face),
    radiance: Vec3,
    direct: Vec3,
    /// Which punctual lights (and mirror images) light it ([`lights::punctual_and_lit`]).
    lit: u64,
}

/// One pixel's result.
struct Pixel {
    combined: Vec3,
    radiosity: Vec3,
    direct: Vec3,
    raytrace: Vec3,
    alpha: f32,
    depth: f32,
    normal: Vec3,
    albedo: Vec3,
    element: f32,
    emitter: bool,
    emitter_seen: bool,
    specular_hit: bool,
    from_corners: bool,
}

/// Renders the scene from `view`: pass two over the pass-one `solution`.
pub fn render(scene: &Scene, accel: &Accel, solution: &RadiositySolution, view: &View, settings: &RenderSettings, progress: &dyn Progress) -> Frame {
    render_rows(scene, accel, solution, view, settings, progress, false, 0..view.height).expect("a render that is not cancellable finishes")
}

/// [`render`], stopping part way (`None`) when `progress` says it is cancelled.
pub fn render_cancellable(scene: &Scene, accel: &Accel, solution: &RadiositySolution, view: &View, settings: &RenderSettings, progress: &dyn Progress) -> Option<Frame> {
    render_rows(scene, accel, solution, view, settings, progress, true, 0..view.height)
}

/// Rows `rows` of the frame [`render_cancellable`] renders, as a [`Frame`] of those rows only
/// (`y0` their first). Every pixel is the one the whole frame has, bit for bit: a pixel's
/// samples and its corners' are drawn from their place in the whole frame, never from their
/// order of work.
pub fn render_band_cancellable(scene: &Scene, accel: &Accel, solution: &RadiositySolution, view: &View, settings: &RenderSettings, progress: &dyn Progress, rows: std::ops::Range<usize>) -> Option<Frame> {
    assert!(rows.start < rows.end && rows.end <= view.height, "rows {rows:?} are not a band of a {}-row frame", view.height);
    render_rows(scene, accel, solution, view, settings, progress, true, rows)
}

#[allow(clippy::too_many_arguments)]
fn render_rows(scene: &Scene, accel: &Accel, solution: &RadiositySolution, view: &View, settings: &RenderSettings, progress: &dyn Progress, cancellable: bool, rows: std::ops::Range<usize>) -> Option<Frame> {
    let cancelled = || cancellable && progress.cancelled();
    let (w, y0, h) = (view.width, rows.start, rows.end - rows.start);
    let tracer = Tracer {
        scene,
        accel,
        solution,
        settings: *settings,
        emitters: Emitters::new(scene),
        footprint: 0.5 * view.pixel_angle(),
        eps: scene.diagonal().max(f32::MIN_POSITIVE) * 1e-5,
        far: 4.0 * scene.diagonal().max(1e-6),
        images: radray_radiosity::punctual::virtual_lights(scene),
    };
    // Shared corners: a pixel whose four corners and centre see the same plain surface is the
    // mean of its corners' radiance (smooth radiosity varies bilinearly across an element, so
    // over a pixel the corner mean is its box-filtered value to second order) and traces no
    // samples. Two rays a pixel instead of ten; edges, specular surfaces, textures and the
    // raytrace layer's shadows still take every sample. Constant elements (not smooth) do not
    // vary smoothly, so they are always sampled.
    // The corners of the band's pixels: rows y0..=y0 + h of the grid, indexed from y0.
    let corners: Option<Vec<Option<Corner>>> = (settings.smooth && !settings.raytrace).then(|| {
        (y0..=y0 + h)
            .into_par_iter()
            .flat_map_iter(|y| {
                let tracer = &tracer;
                (0..=w).map(move |x| tracer.corner(view.position, view.direction(x as f32, y as f32), (y * (w + 1) + x) as u64))
            })
            .collect()
    });
    progress.start("render", h as u64);
    let rows: Vec<Vec<Pixel>> = (y0..y0 + h)
        .into_par_iter()
        .map(|y| {
            if cancelled() {
                return Vec::new();
            }
            let row = (0..w).map(|x| pixel(&tracer, view, x, y, corners.as_deref().map(|c| (c, y0)))).collect();
            progress.advance(1);
            row
        })
        .collect();
    progress.finish();
    if cancelled() {
        return None;
    }
    let mut frame = Frame {
        width: w,
        height: h,
        y0,
        combined: Image::new(w, h),
        radiosity: Image::new(w, h),
        specular: Image::new(w, h),
        raytrace: settings.raytrace.then(|| Image::new(w, h)),
        direct: settings.final_gather.then(|| Image::new(w, h)),
        depth: vec![0.0; w * h],
        alpha: vec![0.0; w * h],
        normal: Image::new(w, h),
        albedo: Image::new(w, h),
        element: vec![-1.0; w * h],
        emitter: vec![false; w * h],
        emitter_seen: vec![false; w * h],
        specular_hit: vec![false; w * h],
        from_corners: vec![false; w * h],
    };
    for (y, row) in rows.into_iter().enumerate() {
        for (x, p) in row.into_iter().enumerate() {
            let i = y * w + x;
            frame.combined.pixels[i] = p.combined;
            frame.radiosity.pixels[i] = p.radiosity;
            frame.specular.pixels[i] = p.combined - p.radiosity;
            if let Some(r) = &mut frame.raytrace {
                r.pixels[i] = p.raytrace;
            }
            if let Some(d) = &mut frame.direct {
                d.pixels[i] = p.direct;
            }
            frame.depth[i] = p.depth;
            frame.alpha[i] = p.alpha;
            frame.normal.pixels[i] = p.normal;
            frame.albedo.pixels[i] = p.albedo;
            frame.element[i] = p.element;
            frame.emitter[i] = p.emitter;
            frame.emitter_seen[i] = p.emitter_seen;
            frame.specular_hit[i] = p.specular_hit;
            frame.from_corners[i] = p.from_corners;
        }
    }
    Some(frame)
}

/// A pixel's camera samples so far: their summed radiances, and how many there were, saw an
/// emitter directly, hit geometry, and whether any saw an emitter past the specular surfaces.
#[derive(Default)]
struct Strata {
    sum: Sample,
    count: usize,
    emitters: usize,
    hits: usize,
    seen: bool,
}

impl Strata {
    fn add(&mut self, s: Sample) {
        self.count += 1;
        self.emitters += s.emitter as usize;
        self.hits += s.hit as usize;
        self.seen |= s.seen;
        self.sum += s;
    }

    fn merge(&mut self, other: Strata) {
        self.sum += other.sum;
        self.count += other.count;
        self.emitters += other.emitters;
        self.hits += other.hits;
        self.seen |= other.seen;
    }
}

/// Pixel (x, y) of the whole frame; `corners` holds the corner grid's rows from its second
/// value on.
fn pixel(tracer: &Tracer, view: &View, x: usize, y: usize, corners: Option<(&[Option<Corner>], usize)>) -> Pixel {
    let dir = view.direction(x as f32 + 0.5, y as f32 + 0.5);
    let centre = tracer.first_hit(view.position, dir, u32::MAX);
    let aovs = centre_aovs(tracer, centre.as_ref(), dir.dot(view.forward));
    if let (Some((corners, y0)), Some(surface)) = (corners, centre.as_ref().and_then(|s| tracer.plain(s))) {
        let at = |cx: usize, cy: usize| corners[(cy - y0) * (view.width + 1) + cx].filter(|c| c.surface == surface);
        // The corners must see the same punctual lights too: a point light's or the sun's
        // shadow edge crosses a plain polygon, and the corners' mean would put it on the pixel
        // grid; such a pixel is sampled. (A smooth falloff, a spot's cone, is interpolated
        // better than sampled; area lights' penumbrae are smooth.)
        let agree = |q: [&Corner; 4]| q.iter().all(|c| c.lit == q[0].lit);
        if let (Some(a), Some(b), Some(c), Some(d)) = (at(x, y), at(x + 1, y), at(x, y + 1), at(x + 1, y + 1)) {
            if agree([&a, &b, &c, &d]) {
                let radiance = (a.radiance + b.radiance + c.radiance + d.radiance) * 0.25;
                let direct = (a.direct + b.direct + c.direct + d.direct) * 0.25;
                return Pixel { combined: radiance, radiosity: radiance, direct, alpha: 1.0, from_corners: true, ..aovs.pixel() };
            }
        }
    }
    let pixel = (y * view.width + x) as u64;
    let strat = |n: u32, salt: u64| -> Strata {
        let mut t = Strata::default();
        for j in 0..n {
            for i in 0..n {
                let k = salt + (j * n + i) as u64;
                let mut rng = Rng::new(pixel, k, 0x5EED_7001 ^ tracer.settings.seed.wrapping_mul(0x9E37_79B9_7F4A_7C15));
                let u = rng.next_2d();
                let sx = x as f32 + (i as f32 + u.x) / n as f32;
                let sy = y as f32 + (j as f32 + u.y) / n as f32;
                t.add(tracer.camera_sample(view.position, view.direction(sx, sy), SAMPLED_PIXEL_SHARE / (n * n) as f32, &mut rng));
            }
        }
        t
    };
    let settings = &tracer.settings;
    let mut t = strat(settings.samples, 0);
    if t.emitters > 0 && t.emitters < t.count && settings.edge_samples > settings.samples {
        t.merge(strat(settings.edge_samples, 1 << 20));
    }
    let (sum, emitters, seen) = (t.sum, t.emitters, t.seen);
    let inv = 1.0 / t.count as f32;
    let alpha = t.hits as f32 * inv;
    Pixel { combined: sum.combined * inv, radiosity: sum.radiosity * inv, direct: sum.direct * inv, raytrace: sum.raytrace * inv, alpha, emitter: emitters > 0 || aovs.centre_emitter, emitter_seen: seen || emitters > 0 || aovs.centre_emitter, ..aovs.pixel() }
}

/// What a pixel's centre ray sees: the AOVs.
struct Aovs {
    depth: f32,
    normal: Vec3,
    albedo: Vec3,
    element: f32,
    specular_hit: bool,
    centre_emitter: bool,
}

impl Aovs {
    /// A pixel with these AOVs and no radiance yet.
    fn pixel(&self) -> Pixel {
        Pixel { combined: Vec3::ZERO, radiosity: Vec3::ZERO, direct: Vec3::ZERO, raytrace: Vec3::ZERO, alpha: 0.0, depth: self.depth, normal: self.normal, albedo: self.albedo, element: self.element, emitter: self.centre_emitter, emitter_seen: self.centre_emitter, specular_hit: self.specular_hit, from_corners: false }
    }
}

/// The AOVs of the centre ray's first hit; `cos_forward` is the cosine between the ray and the
/// view direction, which turns distance along the ray into planar depth.
fn centre_aovs(tracer: &Tracer, centre: Option<&SurfaceHit>, cos_forward: f32) -> Aovs {
    match centre {
        Some(s) => {
            let surface = tracer.solution.surface(s.hit.triangle, s.point, s.face, false);
            let element = surface.map(|p| p.element);
            let albedo = if s.material.kind.is_specular() { s.material.base_color } else { surface.map_or(Vec3::ZERO, |p| p.reflectance) };
            Aovs {
                depth: s.hit.t * cos_forward,
                normal: s.normal,
                albedo,
                element: element.map(|e| e as f32).unwrap_or(-1.0),
                specular_hit: s.material.kind.is_specular(),
                centre_emitter: s.face == Face::Front && s.material.is_emitter(),
            }
        }
        None => Aovs { depth: BACKGROUND_DEPTH, normal: Vec3::ZERO, albedo: Vec3::ZERO, element: -1.0, specular_hit: false, centre_emitter: false },
    }
}
