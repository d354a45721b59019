//! The plan of the extended first pass: for each effect (diffuse transmission, windows,
//! mirror images, ray-cast extended form factors) whether it runs, why, and with what: made
//! before solving, printed by `radray info` and every solve. A specular surface is carried by
//! exactly one method (see [`super`]).

use glam::{DVec3, Vec3};
use radray_optics::thin_slab;
use radray_scene::{MaterialKind, Scene};

use super::{ExtendedSettings, MirrorMethod};
use crate::mesh::{Face, Mesh};
use crate::quadrature::patch_polygon;
use crate::visibility::{in_front, Panes};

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
    /// The panes visibility passes through (window form factors).
    pub panes: Panes,
    pub reflectors: Vec<Reflector>,
    /// Per mesh polygon, its reflector's index in `reflectors`, or `u32::MAX`.
    pub reflector_of_polygon: Vec<u32>,
    /// Chains of reflector indices, outermost (seen first) first.
    pub chains: Vec<Vec<u32>>,
    pub objects: Vec<RayObject>,
    /// Per surface: its ray-cast object, or `u32::MAX`.
    pub object_of_surface: Vec<u32>,
    pub settings: ExtendedSettings,
    /// Whether the scene has any specular surface (rows are then never renormalised).
    pub any_specular: bool,
    /// Per surface: an emitter whose light through the ray-cast objects is shot from it
    /// ([`super::caustics`]) rather than gathered by the receivers' rays.
    pub shot: Vec<bool>,
    /// Whether the punctual lights' light through the ray-cast objects is shot (a receiver's
    /// rays can never find a point, so it is whenever there are both and particles to shoot).
    pub lights_shot: bool,
}

/// An emitter seen by every ray-cast object under less than this solid angle (sr) has its
/// caustics shot (with `--caustics auto`): a receiver's rays through an object find it too
/// rarely (a 16-ray cone through a glass sphere, behind which a lamp fills 0.03 sr, hits it a
/// few times in a thousand). Above it (a sky filling a window as seen from the sphere) the
/// receivers' rays find it often, and their estimate is smooth where particles would be spread
/// thin.
pub const SHOOT_BELOW_SR: f64 = 1.0;

/// The most mirror-image chains pass one will follow.
pub const MAX_CHAINS: usize = 4096;

/// A mirror surface of at most this many planes (a mirror, a mirrored box or wardrobe) is
/// carried by mirror images, plane by plane; one of more (a faceted curve) is ray-cast whole.
pub const MAX_MIRROR_PLANES: usize = 16;

/// Flat mirror and pane faces imaged at most, over all their surfaces: each is a reflector
/// every receiver clips every source through, and chains between them multiply (a 12-face
/// mirror pillar and a 48-face curved screen made 866 chains and took 84 s of a 180-triangle
/// room). Surfaces with the fewest faces are imaged first; mirrors beyond the cap are
/// ray-cast, panes beyond it keep their transmission but not their reflection in pass one.
pub const MAX_REFLECTOR_FACES: usize = 64;

/// A shading normal further than this from its face's normal (cosine; 1 degree) marks a curved
/// surface, which is ray-cast.
pub const FLAT_SHADING_COS: f64 = 0.999_847_7;

impl Plan {
    pub fn new(scene: &Scene, mesh: &Mesh, settings: &ExtendedSettings) -> Plan {
        let mut plan = Plan { settings: *settings, object_of_surface: vec![u32::MAX; scene.surfaces.len()], panes: super::windows::panes(scene, settings), ..Plan::default() };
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

        // A flat surface: its faces in at most MAX_MIRROR_PLANES planes, each shaded flat.
        let flat = super::windows::flat_planes(scene);
        let planes = |s: u32| flat[s as usize];
        // The panes, flat or curved: light passes them by window form factors (a curved
        // surface of panes has its reflection ray-cast, below).
        let panes: Vec<u32> = (0..scene.surfaces.len() as u32).filter(|&s| matches!(kind_of(s), MaterialKind::ThinWindow { .. })).collect();
        let (mut curved_panes, mut over_cap): (Vec<String>, Vec<String>) = (Vec::new(), Vec::new());
        let diffuse_polys: Vec<&crate::mesh::Polygon> = mesh.polygons.iter().filter(|p| !p.specular).collect();
        let faces_something = |corners: &[DVec3], normal: DVec3| diffuse_polys.iter().any(|p| in_front(&p.corners, corners[0], normal, eps));
        let mut skipped = Vec::new();
        let mut image_mirrors: Vec<String> = Vec::new();
        let mut ray_surfaces: Vec<u32> = Vec::new();
        // The image-class surfaces (flat mirrors and panes), fewest faces first, admitted while
        // their faces stay within MAX_REFLECTOR_FACES in all: mirrors beyond it are ray-cast,
        // panes beyond it keep their window form factors but not their reflection.
        let mut polygons_of = vec![0usize; scene.surfaces.len()];
        for p in &mesh.polygons {
            polygons_of[p.surface as usize] += 1;
        }
        let faces_of = |s: u32| polygons_of[s as usize];
        let mut image_class: Vec<(usize, u32)> = Vec::new();
        for s in 0..scene.surfaces.len() as u32 {
            let by_image = match kind_of(s) {
                MaterialKind::Mirror => planes(s).is_some() && settings.mirror_method == MirrorMethod::Image,
                MaterialKind::ThinWindow { .. } => {
                    if planes(s).is_none() {
                        curved_panes.push(scene.surfaces[s as usize].name.clone());
                    }
                    planes(s).is_some()
                }
                MaterialKind::Glass { .. } | MaterialKind::GlossyMetal { .. } => false,
                _ => continue,
            };
            if by_image {
                image_class.push((faces_of(s), s));
            } else {
                ray_surfaces.push(s);
            }
        }
        image_class.sort();
        let mut admitted = vec![false; scene.surfaces.len()];
        let mut total = 0usize;
        for &(n, s) in &image_class {
            if total + n <= MAX_REFLECTOR_FACES {
                total += n;
                admitted[s as usize] = true;
            } else if kind_of(s) == MaterialKind::Mirror {
                ray_surfaces.push(s);
                over_cap.push(format!("{} (ray-cast)", scene.surfaces[s as usize].name));
            } else {
                over_cap.push(format!("{} (its reflection left to pass two)", scene.surfaces[s as usize].name));
            }
        }
        ray_surfaces.sort_unstable();
        for s in 0..scene.surfaces.len() as u32 {
            if !admitted[s as usize] {
                continue;
            }
            let kind = kind_of(s);
            let name = &scene.surfaces[s as usize].name;
            let faces = planes(s);
            if !settings.mirror_images {
                continue;
            }
            let colour = scene.materials[scene.surfaces[s as usize].material as usize].base_color;
            let mut any = 0;
            for (pi, p) in mesh.polygons.iter().enumerate().filter(|(_, p)| p.surface == s) {
                let corners = patch_polygon(&p.corners);
                if !faces_something(&corners, p.normal) {
                    continue;
                }
                any += 1;
                let pane_ior = if let MaterialKind::ThinWindow { ior } = kind { Some(ior) } else { None };
                plan.reflectors.push(Reflector { polygon: pi as u32, corners, normal: p.normal, colour: if pane_ior.is_some() { Vec3::ONE } else { colour }, pane_ior });
            }
            if any > 0 {
                let planes = faces.filter(|&n| n > 1).map_or(String::new(), |n| format!(", {n} planes"));
                image_mirrors.push(format!("{name}: {any} reflector face(s){planes}"));
            } else {
                skipped.push(name.clone());
            }
        }
        plan.reflector_of_polygon = vec![u32::MAX; mesh.polygons.len()];
        for (k, r) in plan.reflectors.iter().enumerate() {
            plan.reflector_of_polygon[r.polygon as usize] = k as u32;
        }
        let (chains, dropped) = chains(&plan.reflectors, settings, eps);
        plan.chains = chains;

        plan.lines.push(super::windows::plan_line(panes.len(), settings));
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
                "mirror images: on ({}; {} chain(s) to depth {}, energy threshold {}{}{})",
                image_mirrors.join("; "),
                plan.chains.len(),
                settings.mirror_depth,
                settings.energy_threshold,
                if skipped.is_empty() { String::new() } else { format!("; skipped, facing nothing: {}", skipped.join(", ")) },
                if dropped > 0 { format!("; {dropped} chain(s) beyond the cap of {MAX_CHAINS} dropped") } else { String::new() }
            )
        });
        if !curved_panes.is_empty() {
            plan.lines.push(format!("curved panes: {} (more than {MAX_MIRROR_PLANES} planes or bent NORMALs) light through them by window form factors, their reflection ray-cast as glass is", curved_panes.join(", ")));
        }
        if !over_cap.is_empty() {
            plan.lines.push(format!("reflector cap: {MAX_REFLECTOR_FACES} flat mirror and pane faces imaged at most, fewest-faced surfaces first; beyond it: {}", over_cap.join(", ")));
        }

        // Ray-cast objects, then relays (image-class surfaces, for the chains that reach one).
        if settings.ray_cast {
            let mut relays: Vec<u32> = plan.reflectors.iter().map(|r| mesh.polygons[r.polygon as usize].surface).collect();
            if plan.panes.any {
                relays.extend(panes.iter().copied());
            }
            relays.sort_unstable();
            relays.dedup();
            relays.retain(|s| !ray_surfaces.contains(s));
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
                    let mut t: Vec<(DVec3, f64)> = real.iter().map(|&(c, r)| (super::mirror_images::reflect_point(c, o, m), r)).collect();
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
        plan.shot = vec![false; scene.surfaces.len()];
        let caustic_line = caustics_line(&mut plan, scene);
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
        plan.lines.extend(caustic_line);
        if !scene.lights.is_empty() {
            let count = |k: fn(&radray_scene::LightKind) -> bool| scene.lights.iter().filter(|l| k(&l.kind)).count();
            let images = crate::punctual::virtual_lights(scene).len();
            let mirror_faces = (0..scene.triangles.len()).filter(|&t| crate::punctual::is_flat_mirror(scene, t)).count();
            let mirrors = if images > 0 {
                format!("; by way of flat mirrors as {images} mirror image(s) of the lights, evaluated alike")
            } else if mirror_faces > crate::punctual::MAX_MIRROR_FACES {
                format!("; not by way of the flat mirrors ({mirror_faces} faces, more than {} to image lights in)", crate::punctual::MAX_MIRROR_FACES)
            } else {
                String::new()
            };
            let through = if plan.lights_shot { "; through the ray-cast objects shot as caustics (above)" } else { "" };
            let sunlit = mesh.sunlit_polygons;
            let through = if sunlit > 0 {
                format!("{through}; the {sunlit} diffuse polygon(s) a directional light reaches get patches as fine as their elements (coarse source patches would spread a sun patch's sharp edge)")
            } else {
                through.to_string()
            };
            plan.lines.push(format!(
                "punctual lights: {} point, {} spot, {} directional: their direct light per pixel in pass two (the final gather's shadow rays), and per element in pass one's direct share, which the solve reflects on{mirrors}{through}",
                count(|k| matches!(k, radray_scene::LightKind::Point)),
                count(|k| matches!(k, radray_scene::LightKind::Spot { .. })),
                count(|k| matches!(k, radray_scene::LightKind::Directional))
            ));
        }
        plan
    }

    /// Whether surface `s` is an emitter whose caustics are shot.
    pub fn shoots(&self, s: u32) -> bool {
        self.shot.get(s as usize).copied().unwrap_or(false)
    }

    /// What pass one will simulate and how, one indented line each after a `plan:` heading: the
    /// effects, then the method, solver and sizes; and what pass two will trace.
    pub fn text(&self, scene: &Scene, settings: &crate::Settings) -> String {
        use crate::formfactor::Method;
        let mut lines: Vec<String> = self.lines.iter().map(|l| format!("  {l}")).collect();
        if settings.formfactor.method == Method::Hemicube && self.has_windows() {
            lines.push("  note: the hemicube sees panes as opaque; use --form-factors analytic or raycast for light through windows".into());
        }
        let f = &settings.formfactor;
        lines.push(format!(
            "  form factors {} ({}), solver {}, elements {} of the diagonal (patches {}), adaptive subdivision {}",
            f.method.label(),
            match f.method {
                Method::Analytic => "contour integral, ray-sampled visibility where a shaft is occluded".to_string(),
                Method::RayCast => format!("{0}x{0} receiver and {1}x{1} source points", f.receiver_samples, f.source_samples),
                Method::Hemicube => format!("resolution {}, {} rotated hemicubes per element", f.hemicube_resolution, f.receiver_samples.pow(2)),
            },
            settings.solve.solver.label(),
            settings.sizes.element,
            settings.sizes.patch,
            if settings.refine.threshold > 0.0 { format!("to {} at threshold {}", settings.refine.min_element_size, settings.refine.threshold) } else { "off".to_string() },
        ));
        lines.push(if scene.has_specular() {
            "  pass two: Whitted ray tracing from the camera through the specular surfaces; diffuse hits shaded from the radiosity (with the final gather of direct light unless --final-gather off)".to_string()
        } else {
            "  pass two: nothing specular to trace; diffuse hits shaded from the radiosity (with the final gather of direct light unless --final-gather off)".to_string()
        });
        format!("plan:\n{}", lines.join("\n"))
    }

    /// Whether any extended form factor is to be computed.
    pub fn has_extended(&self) -> bool {
        !self.chains.is_empty() || !self.objects.is_empty()
    }

    /// Whether visibility must pass through panes.
    pub fn has_windows(&self) -> bool {
        self.panes.any
    }
}

/// Decides which emitters' caustics are shot (`plan.shot`), and says so: `None` where there is
/// no ray-cast object or no emitter.
fn caustics_line(plan: &mut Plan, scene: &Scene) -> Option<String> {
    use super::CausticMethod;
    let real: Vec<&RayObject> = plan.objects.iter().filter(|o| !o.relay).collect();
    if real.is_empty() {
        return None;
    }
    // Per emitter surface, the largest solid angle it fills as seen from an object's centre
    // (each triangle's projected area over the squared distance, at least the object's radius).
    let mut solid = vec![None::<f64>; scene.surfaces.len()];
    for t in &scene.triangles {
        if !scene.emits(t) {
            continue;
        }
        let cross = t.cross().as_dvec3();
        let centroid = (t.positions[0] + t.positions[1] + t.positions[2]).as_dvec3() / 3.0;
        let seen = real
            .iter()
            .map(|o| {
                let to = o.centre - centroid;
                let d2 = to.length_squared().max(o.radius * o.radius);
                (0.5 * cross.dot(to).max(0.0) / d2.sqrt() / d2).min(2.0 * std::f64::consts::PI)
            })
            .fold(0.0, f64::max);
        *solid[t.surface as usize].get_or_insert(0.0) += seen;
    }
    let (mut shot, mut gathered) = (Vec::new(), Vec::new());
    for (s, sr) in solid.iter().enumerate() {
        let Some(sr) = *sr else { continue };
        let name = &scene.surfaces[s].name;
        let shoot = match plan.settings.caustics {
            CausticMethod::Shoot => true,
            CausticMethod::Gather => false,
            CausticMethod::Auto => sr < SHOOT_BELOW_SR,
        };
        plan.shot[s] = shoot && plan.settings.photons > 0;
        if plan.shot[s] {
            shot.push(format!("{name} ({sr:.3} sr)"));
        } else {
            gathered.push(format!("{name} ({sr:.3} sr)"));
        }
    }
    if !scene.lights.is_empty() && plan.settings.photons > 0 {
        plan.lights_shot = true;
        shot.extend(scene.lights.iter().map(|l| format!("{} (punctual)", l.name)));
    }
    if shot.is_empty() && gathered.is_empty() {
        return None;
    }
    let why = match plan.settings.caustics {
        CausticMethod::Auto => format!("; emitters seen under {SHOOT_BELOW_SR} sr from an object are shot"),
        CausticMethod::Shoot => " (--caustics shoot)".into(),
        CausticMethod::Gather => " (--caustics gather)".into(),
    };
    Some(match (shot.is_empty(), gathered.is_empty()) {
        (false, true) => format!("caustics: shot from {} ({} particles){why}", shot.join(", "), plan.settings.photons),
        (true, false) => format!("caustics: gathered by the receivers' rays from {}{why}", gathered.join(", ")),
        _ => format!("caustics: shot from {} ({} particles), gathered by the receivers' rays from {}{why}", shot.join(", "), plan.settings.photons, gathered.join(", ")),
    })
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
