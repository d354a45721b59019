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
//!   that get through, times R' at panes, times the mirrors' colours. For the hierarchy the
//!   sources are its nodes ([`NodeSources`]): its cluster tree is walked as the chain reflects
//!   it, and a virtual cluster the links' oracle finds small enough as seen is one source
//!   (its representatives' disc factors, one unfolded ray per receiver point), so a receiver
//!   far from a mirror does not clip every polygon of the room it shows;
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
//! chain meeting a ray-cast object. A ray-cast chain that begins at an emitter the plan shoots
//! (L S+ D, the caustics) is carried the other way, by particles from the emitter
//! ([`caustics`]); the rows' ray-cast paths take that emission off what they gather. Paths it
//! drops (documented limits): an image chain longer than the depth, a relay path through two
//! image-class surfaces before an object, ray-cast paths beyond `max_depth`. Pass two carries
//! only the eye's specular chain, E S* D, reading this solution where it meets a diffuse
//! surface.
//!
//! Files, one concept each: [`plan`] (what is simulated and why), [`windows`] (the panes that
//! visibility passes through), `mirror_images.rs` (virtual patches through planar reflectors)
//! and `ray_cast.rs` (paths through glass, glossy metals and curved mirrors). Visibility itself,
//! panes' T' included, is [`crate::visibility`]'s.

pub mod caustics;
mod mirror_images;
pub mod plan;
mod ray_cast;
pub mod windows;

use std::collections::BTreeMap;

use glam::{DVec3, Vec3};
use radray_accel::Accel;
use radray_optics::Rng;
use radray_scene::Scene;
use rayon::prelude::*;

use crate::mesh::Mesh;
use crate::quadrature::{element_seed, receiver_points};
use mirror_images::{ChainSources, Legs};
pub use plan::{Plan, RayObject, Reflector, MAX_CHAINS};

/// An element's extended form factors.
#[derive(Clone, Debug, Default)]
pub struct ExtRow {
    /// (source patch, RGB factor), the specular colours folded in; or, from
    /// [`compute_rows_by_node`], (source node, RGB factor).
    pub sources: Vec<(u32, Vec3)>,
    /// The irradiance the row's ray-cast paths take from the emission of emitters whose
    /// caustics are shot ([`caustics`]): those emitters' light through the objects is the
    /// particles', so the solve takes this off what the row gathers.
    pub shot_emission: Vec3,
}

impl ExtRow {
    pub fn is_empty(&self) -> bool {
        self.sources.is_empty() && self.shot_emission == Vec3::ZERO
    }
}

/// How planar mirrors are carried.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MirrorMethod {
    /// Mirror-image (virtual patch) environments.
    Image,
    /// Ray-cast extended form factors, as for curved surfaces (for comparison).
    RayCast,
}

/// How light from the emitters through glass, curved mirrors and glossy metals reaches diffuse
/// surfaces (the caustics).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CausticMethod {
    /// Shot from emitters a ray-cast object sees small (under [`plan::SHOOT_BELOW_SR`]),
    /// gathered by the receivers' rays from the others.
    Auto,
    /// Shot from every emitter.
    Shoot,
    /// Gathered by the receivers' rays alone (as before shooting existed, for comparison).
    Gather,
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
    /// How caustics are carried.
    pub caustics: CausticMethod,
    /// Particles shot from the emitters for the caustics, about, in all.
    pub photons: u32,
}

impl Default for ExtendedSettings {
    fn default() -> Self {
        ExtendedSettings { translucency: true, windows: true, mirror_images: true, ray_cast: true, mirror_method: MirrorMethod::Image, mirror_depth: 2, energy_threshold: 1e-3, rays: 16, max_depth: 8, caustics: CausticMethod::Auto, photons: 1_000_000 }
    }
}

/// What computing the extended rows did, for the log and the report.
#[derive(Debug, Default)]
pub struct ExtendedCounters {
    /// (receiver point, chain, source patch) triples whose virtual patch is seen through the
    /// chain's apertures.
    pub virtual_pairs: std::sync::atomic::AtomicU64,
    /// (receiver element, chain, cluster) triples whose virtual cluster is lumped into one
    /// source (rows by node only).
    pub virtual_clusters: std::sync::atomic::AtomicU64,
    /// Unfolded visibility rays of the mirror images.
    pub image_rays: std::sync::atomic::AtomicU64,
    /// Ray-cast extended form-factor paths started (rays towards the objects).
    pub ray_cast_paths: std::sync::atomic::AtomicU64,
}

/// What every extended row of one solve round reads.
#[derive(Clone, Copy)]
struct Ctx<'a> {
    plan: &'a Plan,
    scene: &'a Scene,
    mesh: &'a Mesh,
    accel: &'a Accel,
    /// The shafts of the mirror images' straight legs.
    legs: &'a Legs,
    counters: &'a ExtendedCounters,
    receiver_samples: u32,
    source_samples: u32,
    /// Where rows are by source node ([`compute_rows_by_node`]): the hierarchy's nodes, for
    /// the mirror images' whole virtual patches and lumped clusters, and the leaf a ray-cast
    /// path reaches.
    nodes: Option<&'a NodeSources<'a>>,
    /// Mixed into the receiver points' and rays' seeds: another draw of the same rows.
    draw: u64,
}

/// Computes the extended rows of `elements`, in parallel.
#[allow(clippy::too_many_arguments)]
pub fn compute_rows(plan: &Plan, scene: &Scene, mesh: &Mesh, accel: &Accel, elements: &[u32], receiver_samples: u32, source_samples: u32, counters: &ExtendedCounters, progress: &dyn crate::Progress) -> Vec<ExtRow> {
    rows_over(plan, scene, mesh, accel, elements, receiver_samples, source_samples, counters, progress, None, 0, None)
}

/// [`compute_rows`] with sources by the hierarchy's node ids, for the hierarchy: a ray-cast
/// path's source is the node of the leaf it reaches (the floor's caustic under a glass sphere,
/// not the floor's mean), a mirror image's the root of its polygon (`mesh` is the coarsest, a
/// patch and an element per polygon) or a cluster it is lumped into ([`NodeSources`]). `draw`
/// 0 gives the kept rows; another, an independent estimate of them (to decide by, where
/// deciding on the kept estimate would keep the ones it underestimates).
#[allow(clippy::too_many_arguments)]
#[allow(clippy::too_many_arguments)]
pub fn compute_rows_by_node(plan: &Plan, scene: &Scene, mesh: &Mesh, accel: &Accel, elements: &[u32], receiver_samples: u32, source_samples: u32, counters: &ExtendedCounters, progress: &dyn crate::Progress, nodes: &NodeSources, draw: u64, without_chains: Option<&[bool]>) -> Vec<ExtRow> {
    rows_over(plan, scene, mesh, accel, elements, receiver_samples, source_samples, counters, progress, Some(nodes), draw, without_chains)
}

/// The hierarchy's nodes as the sources of extended rows: per element its node, and the
/// cluster tree above the polygons' roots, whose clusters a receiver may see through a chain of
/// mirrors as one lumped virtual cluster where the same oracle as the links' finds it fine
/// enough (Hanrahan, Salzman & Aupperle's links, to the reflected hierarchy).
pub struct NodeSources<'a> {
    /// Per element id, its node, or `u32::MAX`.
    pub node_of_element: &'a [u32],
    /// Per patch of the coarsest mesh (a polygon), its root node, or `u32::MAX`.
    pub patch_node: Vec<u32>,
    /// Per node id: what it is as a source (clusters and polygons' roots; nothing below them).
    pub nodes: Vec<SourceNode>,
    /// The cluster tree's root, or `u32::MAX`.
    pub root: u32,
    /// Power a lumped cluster may carry wrongly, as a link may (W, luminance).
    pub epsilon: f64,
}

/// A node as a source of mirror images.
pub struct SourceNode {
    /// Bounding sphere.
    pub centre: DVec3,
    pub radius: f64,
    /// The radiosity (luminance) the oracle takes it to have.
    pub radiosity: f64,
    pub kind: SourceKind,
}

pub enum SourceKind {
    /// Below a polygon's root: never met in a walk down the cluster tree.
    Below,
    /// A polygon's root: the coarsest mesh's patch of that polygon.
    Polygon(u32),
    /// A cluster: its children's node ids and its representatives.
    Cluster { children: Vec<u32>, members: Vec<Member> },
}

/// A cluster's representative polygon root: its element, centre, normal and area, and the
/// area (m^2) of the cluster it stands for.
pub struct Member {
    pub element: u32,
    pub centre: DVec3,
    pub normal: DVec3,
    pub area: f64,
    pub stands_for: f64,
}

#[allow(clippy::too_many_arguments)]
fn rows_over(plan: &Plan, scene: &Scene, mesh: &Mesh, accel: &Accel, elements: &[u32], receiver_samples: u32, source_samples: u32, counters: &ExtendedCounters, progress: &dyn crate::Progress, nodes: Option<&NodeSources>, draw: u64, without_chains: Option<&[bool]>) -> Vec<ExtRow> {
    if !plan.has_extended() {
        return vec![ExtRow::default(); elements.len()];
    }
    let legs = if nodes.is_some() { Legs::none() } else { Legs::new(plan, mesh, accel) };
    let cx = Ctx { plan, scene, mesh, accel, legs: &legs, counters, receiver_samples, source_samples, nodes, draw };
    // Chain by chain, a batch at a time: each chain's virtual patches are a copy of every patch
    // in front of its last reflector, and all of a living room's 898 chains at once took 12 GB.
    let batch = chain_batch(mesh.patches.len(), plan.chains.len());
    let batches = plan.chains.len().div_ceil(batch.max(1));
    progress.start("extended form factors", (elements.len() * (batches + 1)) as u64);
    let receivers: Vec<Option<(DVec3, Vec<(DVec3, f64)>)>> = elements.par_iter().map(|&e| receiver_of(&cx, e)).collect();
    let mut gathered: Vec<BTreeMap<u32, DVec3>> = vec![BTreeMap::new(); elements.len()];
    for chains in plan.chains.chunks(batch.max(1)) {
        let sources: Vec<ChainSources> = chains.par_iter().map(|c| ChainSources::new(plan, mesh, c)).collect();
        gathered.par_iter_mut().enumerate().for_each(|(k, acc)| {
            if let Some((n, recv)) = &receivers[k] {
                if !without_chains.is_some_and(|w| w[k]) {
                    let mut points = Vec::new();
                    for (chain, chain_sources) in chains.iter().zip(&sources) {
                        mirror_images::add(&cx, elements[k], *n, recv, chain, chain_sources, &mut points, acc);
                    }
                }
            }
            progress.advance(1);
        });
    }
    let rows = gathered
        .into_par_iter()
        .zip(receivers.into_par_iter())
        .enumerate()
        .map(|(k, (acc, receiver))| {
            let r = match receiver {
                Some((n, recv)) => element_row(&cx, elements[k], n, &recv, acc),
                None => ExtRow::default(),
            };
            progress.advance(1);
            r
        })
        .collect();
    progress.finish();
    rows
}

/// How many chains' virtual patches are held at once: as many as fit in `CHAIN_MEMORY` at
/// about `CHAIN_PATCH_BYTES` a patch, at least one.
fn chain_batch(patches: usize, chains: usize) -> usize {
    let per_chain = (patches as u64 * CHAIN_PATCH_BYTES).max(1);
    ((CHAIN_MEMORY / per_chain) as usize).clamp(1, chains.max(1))
}

/// The memory the chains' virtual patches of one batch may take (bytes).
const CHAIN_MEMORY: u64 = 512 << 20;
/// A virtual patch's bytes: its polygon (a heap vector of corners), normal, sphere and
/// index, and its node in the chain's sphere tree.
const CHAIN_PATCH_BYTES: u64 = 200;

const SALT_EXTENDED: u64 = 0x5EED_0E01;

/// Element `e`'s unit normal and receiver points, or `None` for an element of a specular
/// polygon (it has no extended row).
fn receiver_of(cx: &Ctx, e: u32) -> Option<(DVec3, Vec<(DVec3, f64)>)> {
    let el = &cx.mesh.elements[e as usize];
    let poly = &cx.mesh.polygons[el.polygon as usize];
    if poly.specular {
        return None;
    }
    let salt = SALT_EXTENDED ^ (cx.draw << 40);
    Some((poly.normal, receiver_points(cx.mesh, e, cx.receiver_samples, salt)))
}

/// Element `e`'s extended row, from what the mirror images' chains gave it (`acc`, by source)
/// and the ray-cast objects' paths from its receiver points `recv` (normal `n`).
fn element_row(cx: &Ctx, e: u32, n: DVec3, recv: &[(DVec3, f64)], mut acc: BTreeMap<u32, DVec3>) -> ExtRow {
    let Ctx { plan, mesh, receiver_samples, .. } = *cx;
    let el = &mesh.elements[e as usize];
    let poly = &mesh.polygons[el.polygon as usize];
    let salt = SALT_EXTENDED ^ (cx.draw << 40);
    let mut shot = DVec3::ZERO;
    if !plan.objects.is_empty() {
        // The receiver points' strata (row-major, as `receiver_points` draws them), each
        // weighed as its point is; every ray-cast ray leaves from a point of its own in one.
        let mut rng = Rng::new(element_seed(mesh, e), 0, salt);
        let m = receiver_samples.max(1);
        let [u0, v0, u1, v1] = mesh.uv_rect(el.polygon, el.rect);
        let (du, dv) = ((u1 - u0) / m as f64, (v1 - v0) / m as f64);
        for (k, &(_, w)) in recv.iter().enumerate() {
            let (i, j) = ((k as u32 % m) as f64, (k as u32 / m) as f64);
            let cell = [u0 + i * du, v0 + j * dv, u0 + (i + 1.0) * du, v0 + (j + 1.0) * dv];
            for (o, object) in plan.objects.iter().enumerate() {
                ray_cast::add(cx, poly, cell, n, w, o as u32, object, &mut rng, &mut acc, &mut shot);
            }
        }
    }
    let sources = acc.into_iter().filter(|(_, f)| f.max_element() > 0.0 && f.is_finite()).map(|(j, f)| (j, f.as_vec3())).collect();
    ExtRow { sources, shot_emission: if shot.is_finite() { shot.as_vec3() } else { Vec3::ZERO } }
}
