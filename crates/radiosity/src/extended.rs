//! Extended form factors: light that reaches a diffuse element through specular surfaces, as in
//! the first pass of Wallace, Cohen & Greenberg (1987), with Rushmeier & Torrance's extended form
//! factors and Sillion & Puech's ray-cast generalisation (1989). The solution stays
//! view-independent: these terms are added to the element's row as RGB factors
//! ([`ExtRow`]), so E + rho * (sum_j F_ej B_j + sum_j X_ej B_j) is solved as before.
//!
//! Each specular surface is carried by exactly one method, chosen by the [`Plan`]:
//! - **thin windows** (panes): visibility passes straight through with the slab transmittance
//!   T'(theta) = (1-R)/(1+R) (window form factors, in every visibility ray of pass one), and
//!   the pane's reflection R'(theta) is a mirror image (below);
//! - **planar mirrors** (and panes' reflection): mirror-image environments. The receiver sees
//!   each source patch reflected through a chain of up to `mirror_depth` reflectors; the
//!   virtual patch is clipped to the pyramid from the receiver point through each aperture and
//!   its exact (contour-integral) form factor is scaled by the share of unfolded visibility rays
//!   that get through, times R' at panes, times the mirrors' colours;
//! - **glass, glossy metals and curved mirrors** (and planar mirrors with
//!   `MirrorMethod::RayCast`): ray-cast extended form factors. From each receiver point, rays
//!   uniform in the cone of the object's bounding sphere that hit the object first are followed
//!   through reflection and refraction (Fresnel, total internal reflection; the GGX lobe of
//!   glossy metals) by Russian-roulette choice until they reach a diffuse surface or
//!   `max_depth` is spent; the patch reached gets the ray's share of the cone, times the
//!   colours met.
//!
//! Paths that first meet a planar mirror or pane and then a ray-cast object are ray-cast too,
//! through the mirror as a *relay*: rays aimed at the objects' mirror images that hit the relay
//! first and then meet an object count; relay paths that meet none are the mirror images'.
//!
//! Paths pass one carries (Heckbert's notation): L (D | S)* D, where each S run is a chain of
//! mirror images and window transmissions of at most `mirror_depth` reflections, or a ray-cast
//! chain meeting a ray-cast object. Paths it drops (documented limits): an image chain longer
//! than the depth, a relay path through two image-class surfaces before an object, ray-cast
//! paths beyond `max_depth`. Pass two carries only the eye's specular chain, E S* D, reading
//! this solution where it meets a diffuse surface.

use std::collections::BTreeMap;

use glam::{DVec3, Vec2, Vec3};
use radray_accel::Accel;
use radray_optics::sampling::{cosine_hemisphere, uniform_cone};
use radray_optics::{reflect, scatter, thin_slab, Rng};
use radray_scene::{MaterialKind, Scene};
use rayon::prelude::*;

use crate::formfactor::{kernel, point_polygon_form_factor, receiver_points, source_points_into};
use crate::mesh::{Face, Mesh};

/// An element's extended form factors: (source patch, RGB factor), the specular colours folded in.
pub type ExtRow = Vec<(u32, Vec3)>;

/// How planar mirrors are carried.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MirrorMethod {
    /// Mirror-image (virtual patch) environments.
    Image,
    /// Ray-cast extended form factors, as for curved surfaces (for comparison).
    RayCast,
}

/// What the extended first pass may simulate; each effect runs only where the scene calls for it.
#[derive(Clone, Copy, Debug)]
pub struct ExtendedSettings {
    pub translucency: bool,
    pub windows: bool,
    pub mirror_images: bool,
    pub ray_cast: bool,
    pub mirror_method: MirrorMethod,
    /// Reflections at most in a mirror-image chain (mirrors seen in mirrors).
    pub mirror_depth: u32,
    /// Chains whose reflectance product falls below this are dropped.
    pub energy_threshold: f32,
    /// Ray-cast rays per receiver point per object.
    pub rays: u32,
    /// Specular events at most along a ray-cast path.
    pub max_depth: u32,
}

impl Default for ExtendedSettings {
    fn default() -> Self {
        ExtendedSettings { translucency: true, windows: true, mirror_images: true, ray_cast: true, mirror_method: MirrorMethod::Image, mirror_depth: 2, energy_threshold: 1e-3, rays: 16, max_depth: 8 }
    }
}

/// One planar reflector of the mirror-image method: a mirror polygon or one face of a pane.
#[derive(Clone, Debug)]
pub struct Reflector {
    pub polygon: u32,
    pub corners: Vec<DVec3>,
    /// Unit normal of the reflecting face.
    pub normal: DVec3,
    /// Mirror colour (1 for a pane, whose R'(theta) is applied per ray).
    pub colour: Vec3,
    /// The pane's index, for a pane.
    pub pane_ior: Option<f32>,
}

/// A surface carried by ray-cast extended form factors.
#[derive(Clone, Debug)]
pub struct RayObject {
    pub surface: u32,
    pub name: String,
    pub centre: DVec3,
    pub radius: f64,
    /// A relay: an image-class surface (planar mirror, pane) sampled only for the paths that go
    /// on to meet a real ray-cast object (receiver -> mirror -> sphere -> ...), which mirror
    /// images cannot carry (the object blocks them); its other paths are the images'.
    pub relay: bool,
    /// Bounding spheres `(centre, radius)` whose cones of directions are sampled: the object's
    /// own; for a relay, the real objects' mirror images in its plane (and, for a pane, the
    /// objects themselves, seen through it), so that its rays aim at what they must reach.
    pub targets: Vec<(DVec3, f64)>,
}

/// What pass one will simulate, and why: made before solving, printed by `radray info` and
/// every solve.
#[derive(Clone, Debug, Default)]
pub struct Plan {
    /// One line per effect: on or off, why, and its counts.
    pub lines: Vec<String>,
    /// Per input triangle: the pane's index where visibility passes through it, else 0.
    pub pane_ior: Vec<f32>,
    pub reflectors: Vec<Reflector>,
    /// Chains of reflector indices, outermost (seen first) first.
    pub chains: Vec<Vec<u32>>,
    pub objects: Vec<RayObject>,
    /// Per surface: its ray-cast object, or `u32::MAX`.
    pub object_of_surface: Vec<u32>,
    pub settings: ExtendedSettings,
    /// Whether the scene has any specular surface (rows are then never renormalised).
    pub any_specular: bool,
    /// Whether any triangle is a pane visibility passes through.
    pub windows: bool,
}

/// What computing the extended rows did, for the log and the report.
#[derive(Debug, Default)]
pub struct ExtendedCounters {
    /// (receiver point, chain, source patch) triples whose virtual patch is seen through the
    /// chain's apertures.
    pub virtual_pairs: std::sync::atomic::AtomicU64,
    /// Unfolded visibility rays of the mirror images.
    pub image_rays: std::sync::atomic::AtomicU64,
    /// Ray-cast extended form-factor paths started (rays towards the objects).
    pub ray_cast_paths: std::sync::atomic::AtomicU64,
}

/// The most mirror-image chains pass one will follow.
pub const MAX_CHAINS: usize = 4096;

fn in_front(points: &[DVec3], o: DVec3, n: DVec3, eps: f64) -> bool {
    points.iter().any(|p| n.dot(*p - o) > eps)
}

impl Plan {
    pub fn new(scene: &Scene, mesh: &Mesh, settings: &ExtendedSettings) -> Plan {
        let mut plan = Plan { settings: *settings, object_of_surface: vec![u32::MAX; scene.surfaces.len()], pane_ior: vec![0.0; scene.triangles.len()], ..Plan::default() };
        let kind_of = |s: u32| scene.materials[scene.surfaces[s as usize].material as usize].kind;
        let used: Vec<MaterialKind> = scene.surfaces.iter().map(|s| scene.materials[s.material as usize].kind).collect();
        plan.any_specular = scene.has_specular();
        let eps = mesh.diagonal * 1e-9;

        // Translucency.
        let translucent = used.iter().filter(|k| matches!(k, MaterialKind::Translucent { .. })).count();
        plan.lines.push(match (translucent, settings.translucency) {
            (0, _) => "diffuse transmission: off (no translucent material)".into(),
            (n, true) => format!("diffuse transmission: on ({n} translucent surface(s): both faces, light through them)"),
            (n, false) => format!("diffuse transmission: off (forced; {n} translucent surface(s) are opaque)"),
        });

        // Windows.
        let panes: Vec<u32> = (0..scene.surfaces.len() as u32).filter(|&s| matches!(kind_of(s), MaterialKind::ThinWindow { .. })).collect();
        if settings.windows {
            for (t, tri) in scene.triangles.iter().enumerate() {
                if let MaterialKind::ThinWindow { ior } = kind_of(tri.surface) {
                    plan.pane_ior[t] = ior;
                }
            }
        }

        plan.windows = plan.pane_ior.iter().any(|&i| i > 0.0);

        // Planar surfaces: every polygon of the surface in one plane.
        let planar = |s: u32| {
            let polys: Vec<&crate::mesh::Polygon> = mesh.polygons.iter().filter(|p| p.surface == s && p.face == Face::Front).collect();
            let Some(first) = polys.first() else { return false };
            polys.iter().all(|p| p.normal.dot(first.normal) > 1.0 - 1e-9 && p.corners.iter().all(|c| first.normal.dot(*c - first.corners[0]).abs() <= mesh.diagonal * 1e-7))
        };
        let diffuse_polys: Vec<&crate::mesh::Polygon> = mesh.polygons.iter().filter(|p| !p.specular).collect();
        let faces_something = |corners: &[DVec3], normal: DVec3| diffuse_polys.iter().any(|p| in_front(&p.corners, corners[0], normal, eps));
        let mut skipped = Vec::new();
        let mut image_mirrors = 0;
        let mut ray_surfaces: Vec<u32> = Vec::new();
        for s in 0..scene.surfaces.len() as u32 {
            let kind = kind_of(s);
            let name = &scene.surfaces[s as usize].name;
            let by_image = match kind {
                MaterialKind::Mirror => planar(s) && settings.mirror_method == MirrorMethod::Image,
                MaterialKind::ThinWindow { .. } => true,
                MaterialKind::Glass { .. } | MaterialKind::GlossyMetal { .. } => false,
                _ => continue,
            };
            if !by_image {
                ray_surfaces.push(s);
                continue;
            }
            if !settings.mirror_images {
                continue;
            }
            let colour = scene.materials[scene.surfaces[s as usize].material as usize].base_color;
            let mut any = false;
            for (pi, p) in mesh.polygons.iter().enumerate().filter(|(_, p)| p.surface == s) {
                let corners = crate::formfactor::patch_polygon(&p.corners);
                if !faces_something(&corners, p.normal) {
                    continue;
                }
                any = true;
                let pane_ior = if let MaterialKind::ThinWindow { ior } = kind { Some(ior) } else { None };
                plan.reflectors.push(Reflector { polygon: pi as u32, corners, normal: p.normal, colour: if pane_ior.is_some() { Vec3::ONE } else { colour }, pane_ior });
            }
            if any {
                image_mirrors += 1;
            } else {
                skipped.push(name.clone());
            }
        }
        let (chains, dropped) = chains(&plan.reflectors, settings, eps);
        plan.chains = chains;

        plan.lines.push(match (panes.len(), settings.windows) {
            (0, _) => "window form factors: off (no thin window)".into(),
            (n, true) => format!("window form factors: on ({n} pane surface(s): visibility through them scaled by T'(theta) = (1-R)/(1+R); their reflection R' by mirror images)"),
            (n, false) => format!("window form factors: off (forced; {n} pane(s) block light in pass one)"),
        });
        let mirrors_in_scene = used.iter().filter(|k| matches!(k, MaterialKind::Mirror | MaterialKind::ThinWindow { .. })).count();
        plan.lines.push(if !plan.reflectors.is_empty() && plan.chains.is_empty() {
            format!("mirror images: off (mirror depth {} or every reflector below the energy threshold {})", settings.mirror_depth, settings.energy_threshold)
        } else if plan.reflectors.is_empty() {
            if mirrors_in_scene == 0 {
                "mirror images: off (no planar mirror or pane)".into()
            } else if !settings.mirror_images {
                "mirror images: off (forced)".into()
            } else if settings.mirror_method == MirrorMethod::RayCast && panes.is_empty() {
                "mirror images: off (planar mirrors are ray-cast, --mirror-method raycast)".into()
            } else {
                format!("mirror images: off (no reflector faces a diffuse surface; skipped {})", skipped.join(", "))
            }
        } else {
            format!(
                "mirror images: on ({} reflecting surface(s), {} reflector face(s), {} chain(s) to depth {}, energy threshold {}{}{})",
                image_mirrors,
                plan.reflectors.len(),
                plan.chains.len(),
                settings.mirror_depth,
                settings.energy_threshold,
                if skipped.is_empty() { String::new() } else { format!("; skipped, facing nothing: {}", skipped.join(", ")) },
                if dropped > 0 { format!("; {dropped} chain(s) beyond the cap of {MAX_CHAINS} dropped") } else { String::new() }
            )
        });

        // Ray-cast objects, then relays (image-class surfaces, for the chains that reach one).
        if settings.ray_cast {
            let mut relays: Vec<u32> = plan.reflectors.iter().map(|r| mesh.polygons[r.polygon as usize].surface).collect();
            if plan.windows {
                relays.extend(panes.iter().copied());
            }
            relays.sort_unstable();
            relays.dedup();
            let real = ray_surfaces.len();
            for (k, &s) in ray_surfaces.iter().chain(relays.iter().filter(|_| !ray_surfaces.is_empty())).enumerate() {
                let relay = k >= real;
                let tris: Vec<&radray_scene::Triangle> = scene.triangles.iter().filter(|t| t.surface == s).collect();
                if tris.is_empty() {
                    continue;
                }
                let pts: Vec<DVec3> = tris.iter().flat_map(|t| t.positions.iter().map(|p| p.as_dvec3())).collect();
                let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
                for p in &pts {
                    lo = lo.min(*p);
                    hi = hi.max(*p);
                }
                let centre = (lo + hi) * 0.5;
                let radius = pts.iter().map(|p| (*p - centre).length()).fold(0.0, f64::max) * (1.0 + 1e-6) + mesh.diagonal * 1e-7;
                plan.object_of_surface[s as usize] = plan.objects.len() as u32;
                let targets = if relay {
                    let real: Vec<(DVec3, f64)> = plan.objects.iter().filter(|o| !o.relay).map(|o| (o.centre, o.radius)).collect();
                    let front = mesh.polygons.iter().find(|p| p.surface == s && p.face == Face::Front).expect("a relay has polygons");
                    let (o, m) = (front.corners[0], front.normal);
                    let mut t: Vec<(DVec3, f64)> = real.iter().map(|&(c, r)| (reflect_point(c, o, m), r)).collect();
                    if matches!(kind_of(s), MaterialKind::ThinWindow { .. }) {
                        t.extend(real.iter().copied());
                    }
                    t
                } else {
                    vec![(centre, radius)]
                };
                plan.objects.push(RayObject { surface: s, name: scene.surfaces[s as usize].name.clone(), centre, radius, relay, targets });
            }
        }
        plan.lines.push(if plan.objects.is_empty() {
            if ray_surfaces.is_empty() {
                "ray-cast extended form factors: off (no glass, glossy metal or curved mirror)".into()
            } else {
                "ray-cast extended form factors: off (forced)".into()
            }
        } else {
            let names: Vec<&str> = plan.objects.iter().filter(|o| !o.relay).map(|o| o.name.as_str()).collect();
            let relays: Vec<&str> = plan.objects.iter().filter(|o| o.relay).map(|o| o.name.as_str()).collect();
            format!(
                "ray-cast extended form factors: on ({}{}; {} ray(s) per receiver point per object, depth {})",
                names.join(", "),
                if relays.is_empty() { String::new() } else { format!(", and through {} on the way to them", relays.join(", ")) },
                settings.rays,
                settings.max_depth
            )
        });
        plan
    }

    /// Whether any extended form factor is to be computed.
    pub fn has_extended(&self) -> bool {
        !self.chains.is_empty() || !self.objects.is_empty()
    }

    /// Whether visibility must pass through panes.
    pub fn has_windows(&self) -> bool {
        self.windows
    }
}

/// The chains of reflectors a receiver may look through, breadth first: each reflector faces
/// the next and is not the last one again, up to `mirror_depth` long, while the product of the
/// reflectances (R' at normal incidence for panes) stays above the energy threshold, and at
/// most [`MAX_CHAINS`] of them; also how many were dropped by that cap.
fn chains(reflectors: &[Reflector], settings: &ExtendedSettings, eps: f64) -> (Vec<Vec<u32>>, usize) {
    let energy = |r: &Reflector| match r.pane_ior {
        Some(ior) => thin_slab(1.0, ior).0,
        None => r.colour.max_element(),
    };
    let mut chains = Vec::new();
    let mut dropped = 0usize;
    let mut frontier: Vec<(Vec<u32>, f32)> = if settings.mirror_depth == 0 {
        Vec::new()
    } else {
        (0..reflectors.len() as u32).map(|i| (vec![i], energy(&reflectors[i as usize]))).filter(|c| c.1 >= settings.energy_threshold).collect()
    };
    while !frontier.is_empty() {
        let mut next = Vec::new();
        for (chain, e) in frontier {
            if chains.len() >= MAX_CHAINS {
                dropped += 1;
                continue;
            }
            let tail = *chain.last().expect("chains are never empty");
            if (chain.len() as u32) < settings.mirror_depth {
                let last = &reflectors[tail as usize];
                for (k, r) in reflectors.iter().enumerate().filter(|&(k, _)| k as u32 != tail) {
                    let e2 = e * energy(r);
                    if e2 >= settings.energy_threshold && in_front(&r.corners, last.corners[0], last.normal, eps) && in_front(&last.corners, r.corners[0], r.normal, eps) {
                        let mut c = chain.clone();
                        c.push(k as u32);
                        next.push((c, e2));
                    }
                }
            }
            chains.push(chain);
        }
        frontier = next;
    }
    (chains, dropped)
}

/// The share of light getting straight from `from` to `to`: 0 if an opaque surface is in the
/// way, else the product of T'(theta) of the panes crossed (see [`Plan::pane_ior`]).
pub fn transmittance(accel: &Accel, plan: &Plan, from: DVec3, to: DVec3) -> f64 {
    if !plan.windows {
        return if accel.occluded(from.as_vec3(), to.as_vec3(), |_| true) { 0.0 } else { 1.0 };
    }
    accel.transmittance(from.as_vec3(), to.as_vec3(), |t, d| pane_pass(accel, plan, t, d)) as f64
}

/// What gets through the open segment `from` -> `to` past `candidates` (sorted ids of the
/// triangles that could block it; `own`, the triangles of the polygons it joins, never do): 0
/// if an opaque one is in the way, else the product of T'(theta) of the panes it crosses.
/// A long list (a tessellated object in the shaft) is traced through the whole BVH with only
/// `own` left out, which costs less than looking every candidate hit up in the list.
pub(crate) fn segment_pass(accel: &Accel, plan: &Plan, candidates: &[u32], own: [u32; 4], from: DVec3, to: DVec3) -> f64 {
    if candidates.is_empty() {
        return 1.0;
    }
    let (a, b) = (from.as_vec3(), to.as_vec3());
    let long = candidates.len() > 24;
    if plan.windows && candidates.iter().any(|&t| plan.pane_ior[t as usize] > 0.0) {
        let pass = |t: u32, d| if own.contains(&t) { 1.0 } else { pane_pass(accel, plan, t, d) };
        return if long { accel.transmittance(a, b, pass) } else { accel.transmittance_among(a, b, candidates, pass) } as f64;
    }
    let blocked = if long { accel.occluded(a, b, |t| !own.contains(&t)) } else { accel.occluded_among(a, b, candidates) };
    if blocked {
        0.0
    } else {
        1.0
    }
}

/// What one crossed triangle lets through.
pub(crate) fn pane_pass(accel: &Accel, plan: &Plan, t: u32, d: Vec3) -> f32 {
    let ior = plan.pane_ior.get(t as usize).copied().unwrap_or(0.0);
    if ior <= 0.0 {
        return 0.0;
    }
    let [a, b, c] = accel.triangle(t);
    let n = (b - a).cross(c - a).normalize_or_zero();
    thin_slab(n.dot(d), ior).1
}

fn reflect_point(p: DVec3, o: DVec3, n: DVec3) -> DVec3 {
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

/// The shafts of the straight legs of mirror-image paths, computed once per solve round: from
/// each diffuse patch to each reflector (a path's first and last legs) and between reflectors
/// (its middle legs). A leg whose shaft is empty is unoccluded and casts no ray.
struct Legs {
    patch_reflector: std::collections::HashMap<(u32, u32), crate::formfactor::Shaft>,
    reflector_pair: std::collections::HashMap<(u32, u32), crate::formfactor::Shaft>,
}

impl Legs {
    fn new(plan: &Plan, mesh: &Mesh, accel: &Accel) -> Legs {
        use crate::formfactor::shaft_between;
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
        Legs { patch_reflector, reflector_pair }
    }

    /// What gets through the straight leg `from` -> `to` whose shaft is `shaft` (none: the
    /// whole scene).
    fn pass(&self, plan: &Plan, accel: &Accel, shaft: Option<&crate::formfactor::Shaft>, from: DVec3, to: DVec3) -> f64 {
        match shaft {
            Some(shaft) => segment_pass(accel, plan, &shaft.candidates, shaft.own, from, to),
            None => transmittance(accel, plan, from, to),
        }
    }
}

/// Computes the extended rows of `elements`, in parallel.
#[allow(clippy::too_many_arguments)]
pub fn compute_rows(plan: &Plan, scene: &Scene, mesh: &Mesh, accel: &Accel, elements: &[u32], receiver_samples: u32, source_samples: u32, counters: &ExtendedCounters, progress: &dyn crate::Progress) -> Vec<ExtRow> {
    if !plan.has_extended() {
        return vec![ExtRow::new(); elements.len()];
    }
    let legs = Legs::new(plan, mesh, accel);
    progress.start("extended form factors", elements.len() as u64);
    let rows = elements
        .par_iter()
        .map(|&e| {
            let r = element_row(plan, scene, mesh, accel, &legs, e, receiver_samples, source_samples, counters);
            progress.advance(1);
            r
        })
        .collect();
    progress.finish();
    rows
}

const SALT_EXTENDED: u64 = 0x5EED_0E01;

#[allow(clippy::too_many_arguments)]
fn element_row(plan: &Plan, scene: &Scene, mesh: &Mesh, accel: &Accel, legs: &Legs, e: u32, receiver_samples: u32, source_samples: u32, counters: &ExtendedCounters) -> ExtRow {
    let el = &mesh.elements[e as usize];
    let poly = &mesh.polygons[el.polygon as usize];
    if poly.specular {
        return ExtRow::new();
    }
    let n = poly.normal;
    let recv = receiver_points(mesh, e, receiver_samples, SALT_EXTENDED);
    let mut acc: BTreeMap<u32, DVec3> = BTreeMap::new();
    let mut points = Vec::new();
    for chain in &plan.chains {
        mirror_images(plan, mesh, accel, legs, e, n, &recv, chain, source_samples, &mut points, &mut acc, counters);
    }
    if !plan.objects.is_empty() {
        let mut rng = Rng::new(crate::formfactor::element_seed(mesh, e), 0, SALT_EXTENDED);
        for &(x, w) in recv.iter() {
            for (o, object) in plan.objects.iter().enumerate() {
                ray_cast(plan, scene, mesh, accel, poly, x, n, w, o as u32, object, &mut rng, &mut acc, counters);
            }
        }
    }
    acc.into_iter().filter(|(_, f)| f.max_element() > 0.0 && f.is_finite()).map(|(j, f)| (j, f.as_vec3())).collect()
}

/// Adds the contributions of every patch seen through `chain` to `acc`.
#[allow(clippy::too_many_arguments)]
fn mirror_images(plan: &Plan, mesh: &Mesh, accel: &Accel, legs: &Legs, e: u32, n: DVec3, recv: &[(DVec3, f64)], chain: &[u32], source_samples: u32, points: &mut Vec<(DVec3, f64)>, acc: &mut BTreeMap<u32, DVec3>, counters: &ExtendedCounters) {
    use std::sync::atomic::Ordering::Relaxed;
    let eps = mesh.diagonal * 1e-9;
    let refl: Vec<&Reflector> = chain.iter().map(|&r| &plan.reflectors[r as usize]).collect();
    if !recv.iter().any(|(x, _)| refl[0].normal.dot(*x - refl[0].corners[0]) > eps) {
        return;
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
    let last = refl[refl.len() - 1];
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
        let virtual_poly: Vec<DVec3> = crate::formfactor::patch_polygon(&patch.corners).iter().map(|&c| to_virtual(c, refl.len())).collect();
        let nv = {
            let mut v = pj.normal;
            for r in refl.iter().rev() {
                v = reflect(v.as_vec3(), r.normal.as_vec3()).as_dvec3();
            }
            v
        };
        let vc = virtual_poly.iter().copied().sum::<DVec3>() / virtual_poly.len() as f64;
        let vr = virtual_poly.iter().map(|p| (*p - vc).length()).fold(0.0, f64::max);
        let mut total = 0.0;
        let far = (vc - centre).length() > 8.0 * radius + vr;
        let quadrature = if far { &points_and_centre[recv.len()..] } else { &points_and_centre[..recv.len()] };
        let first = if far { recv.len() } else { 0 };
        for (i, &(x, w)) in quadrature.iter().enumerate() {
            let k = first + i;
            if pyramids[k].iter().any(|&(pn, d)| pn.dot(vc) - d < -vr) {
                continue;
            }
            let mut seen = SmallPoly::new(&virtual_poly);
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
            let vis = unfolded_visibility(plan, mesh, accel, legs, e, k as u32, x, n, j, nv, chain, &refl, source_samples, points, counters);
            total += w * f * vis;
        }
        if total > 0.0 {
            *acc.entry(j).or_insert(DVec3::ZERO) += colour * total;
        }
    }
}

/// The kernel-weighted share of rays from `x` to patch `j`, unfolded through `refl`, that pass
/// every reflector's aperture and get through (times R'(theta) at panes, T' through panes).
#[allow(clippy::too_many_arguments)]
fn unfolded_visibility(plan: &Plan, mesh: &Mesh, accel: &Accel, legs: &Legs, e: u32, k: u32, x: DVec3, n: DVec3, j: u32, nv: DVec3, chain: &[u32], refl: &[&Reflector], source_samples: u32, points: &mut Vec<(DVec3, f64)>, counters: &ExtendedCounters) -> f64 {
    for samples in [source_samples.max(1), 4] {
        source_points_into(mesh, j, samples, crate::formfactor::element_seed(mesh, e), k ^ 0x8000_0000, points);
        let (mut seen, mut total) = (0.0, 0.0);
        'sample: for &(y, area) in points.iter() {
            // The virtual image of y.
            let mut yv = y;
            for r in refl.iter().rev() {
                yv = reflect_point(yv, r.corners[0], r.normal);
            }
            let weight = kernel(x, n, yv, nv).0 * area;
            if weight <= 0.0 {
                continue;
            }
            // Unfold: cross each reflector in turn.
            let (mut o, mut target) = (x, yv);
            let mut pass = 1.0;
            let mut hits = Vec::with_capacity(refl.len());
            for r in refl {
                let d = target - o;
                let denom = r.normal.dot(d);
                if denom.abs() <= 1e-300 {
                    continue 'sample;
                }
                let t = r.normal.dot(r.corners[0] - o) / denom;
                if !(t > 0.0 && t < 1.0) {
                    continue 'sample;
                }
                let p = o + d * t;
                if !inside(p, &r.corners, r.normal) {
                    continue 'sample;
                }
                if let Some(ior) = r.pane_ior {
                    pass *= thin_slab((denom / d.length()) as f32, ior).0 as f64;
                }
                hits.push(p);
                target = reflect_point(target, r.corners[0], r.normal);
                o = p;
            }
            total += weight;
            counters.image_rays.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            // The legs: receiver patch -> first reflector, reflector -> reflector, last
            // reflector -> source patch, each tested only against its shaft.
            let receiver_patch = mesh.elements[e as usize].patch;
            let last = chain.len() - 1;
            let mut from = x;
            for (leg, &p) in hits.iter().chain(std::iter::once(&y)).enumerate() {
                let shaft = match leg {
                    0 => legs.patch_reflector.get(&(receiver_patch, chain[0])),
                    l if l > last => legs.patch_reflector.get(&(j, chain[last])),
                    l => legs.reflector_pair.get(&(chain[l - 1].min(chain[l]), chain[l - 1].max(chain[l]))),
                };
                pass *= legs.pass(plan, accel, shaft, from, p);
                if pass <= 0.0 {
                    break;
                }
                from = p;
            }
            seen += weight * pass;
        }
        if total > 0.0 {
            return seen / total;
        }
    }
    0.0
}

/// Adds what rays from receiver point `x` (quadrature weight `w`) through ray-cast object
/// `object` reach to `acc`.
#[allow(clippy::too_many_arguments)]
fn ray_cast(plan: &Plan, scene: &Scene, mesh: &Mesh, accel: &Accel, poly: &crate::mesh::Polygon, x: DVec3, n: DVec3, w: f64, o: u32, object: &RayObject, rng: &mut Rng, acc: &mut BTreeMap<u32, DVec3>, counters: &ExtendedCounters) {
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
            if plan.object_of_surface[scene.triangles[hit.triangle as usize].surface as usize] != o {
                continue;
            }
            match follow(plan, scene, mesh, accel, origin, dir.as_vec3(), hit, rng) {
                // A relay's path counts only if it met a real object: the rest are the images'.
                Some((j, colour, met)) if met || !object.relay => *acc.entry(j).or_insert(DVec3::ZERO) += colour.as_dvec3() * (w * weight),
                _ => {}
            }
        }
    }
}

/// Follows a ray from its first (specular) hit through reflections and refractions to the
/// first diffuse surface: that surface's patch, the colour the path picked up, and whether it
/// met a real (not relay) ray-cast object on the way.
#[allow(clippy::too_many_arguments)]
fn follow(plan: &Plan, scene: &Scene, mesh: &Mesh, accel: &Accel, mut origin: Vec3, mut dir: Vec3, mut hit: radray_accel::Hit, rng: &mut Rng) -> Option<(u32, Vec3, bool)> {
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
            return Some((mesh.elements[leaf as usize].patch, colour, met));
        }
        let u = Vec2::new(rng.next_f64() as f32, rng.next_f64() as f32);
        let (new_dir, weight, spends_depth) = scatter(material, face, dir, nf).pick(u)?;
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
