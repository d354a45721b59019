//! radray-radiosity: pass one of the two-pass method, extended radiosity.
//!
//! [`solve`] takes a validated [`radray_scene::Scene`] and its [`radray_accel::Accel`] and
//! returns a view-independent [`RadiositySolution`], in stages:
//! 1. **mesh** ([`Prepared`]): input triangles merged into planar polygons, split into patches
//!    and elements ([`mesh::Mesh`], sizes relative to the scene's diagonal), and the
//!    [`extended::Plan`] of which extended effects run;
//! 2. **interactions**: patch-to-element form factors ([`formfactor`]: ray casting, the
//!    hemicube or the analytic contour integral) and extended rows ([`extended`]: windows,
//!    mirror images, ray-cast factors through glass), all over the [`visibility`] layer;
//! 3. **solve** ([`solve`](mod@solve)): Gauss-Seidel, progressive refinement or a direct solve;
//! 4. **refine**: adaptive subdivision where neighbours differ, then re-solve;
//! 5. **display**: vertex radiosities for smooth (Gouraud) display.
//!
//! Stages 2 to 4 are the operations of a [`Strategy`] (`strategy.rs`), the seam a second way of
//! solving plugs into; the first is [`PatchElement`] (`patch_element.rs`), over one store of
//! rows (`interactions.rs`). The driver is [`solve_with`]. Pass two reads the result through
//! [`RadiositySolution::surface`].
//!
//! This crate does no file IO: [`report`] formats figures as JSON or CSV text, [`persist`]
//! encodes solutions, checkpoints and caches as bytes, for the caller to store.

pub(crate) mod adaptive;
pub(crate) mod display;
pub mod extended;
pub mod formfactor;
pub mod hierarchy;
pub(crate) mod interactions;
pub mod mesh;
pub mod patch_element;
pub mod persist;
pub mod punctual;
pub(crate) mod quadrature;
pub mod report;
pub mod scope;
mod settings;
mod solution;
pub mod solve;
pub mod strategy;
pub mod visibility;

use std::time::Instant;

use glam::{DVec3, Vec3};
use radray_accel::Accel;
use radray_scene::Scene;

pub use adaptive::RefineSettings;
pub use extended::Plan;
pub use mesh::{Face, MeshSizes};
pub use patch_element::{PatchElement, MAX_FORM_FACTOR_ENTRIES};
pub use settings::{HierarchyMode, HierarchySettings, Quality, Renormalize, Settings, AUTO_HIERARCHY_TRIANGLES};
pub use solution::{RadiositySolution, SurfacePoint};
pub use strategy::{Inputs, Strategy};

use mesh::Mesh;
use solve::Start;

/// Errors of pass one.
#[derive(Clone, Debug)]
#[non_exhaustive]
pub enum Error {
    /// The mesh or matrix would not fit in memory.
    TooLarge(String),
    /// A NaN or infinity appeared where a finite value must be.
    NonFinite(String),
    /// The direct solver met a singular system.
    Singular,
    /// A saved solution or checkpoint is corrupt, of another version, or for another scene.
    BadFile(String),
    /// The caller's [`Control`] asked to stop; a checkpoint was handed to it first.
    Interrupted,
    /// A setting is out of its range (the message names its command-line option).
    InvalidSetting(String),
}

impl std::fmt::Display for Error {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Error::TooLarge(m) => write!(f, "too large: {m}"),
            Error::NonFinite(m) => write!(f, "non-finite value: {m}"),
            Error::Singular => write!(f, "the radiosity system is singular"),
            Error::BadFile(m) => write!(f, "{m}"),
            Error::Interrupted => write!(f, "interrupted"),
            Error::InvalidSetting(m) => write!(f, "{m}"),
        }
    }
}

impl std::error::Error for Error {}

/// Progress of long phases, for a progress bar. All methods may be called from several threads.
pub trait Progress: Sync {
    fn start(&self, _phase: &str, _total: u64) {}
    fn advance(&self, _n: u64) {}
    /// What a phase whose end cannot be foreseen (the hierarchy's links) has done so far.
    fn status(&self, _what: &str) {}
    /// The solve's refinement round under way (0 for the first) and the last there may be: a
    /// round's phases are followed by at most `last - round` more like them.
    fn round(&self, _round: u32, _last: u32) {}
    /// [`Progress::status`] with a guess of the share done (0 to 1), which may fall back as
    /// the work reveals more work.
    fn status_share(&self, what: &str, _share: f64) {
        self.status(what)
    }
    fn finish(&self) {}
    /// Whether the caller asked the work under way to stop (a signal): phases that can stop
    /// part way (pass two's rows) ask it.
    fn cancelled(&self) -> bool {
        false
    }
}

/// Reports nothing.
pub struct NoProgress;
impl Progress for NoProgress {}

/// How the caller steers a long solve: checkpoints and interruption (Ctrl-C). Asked after each
/// solver sweep (or batch of shots).
pub trait Control: Sync {
    /// Whether to stop now; the solve then hands a checkpoint to [`Control::checkpoint`] and
    /// returns [`Error::Interrupted`].
    fn stop_requested(&self) -> bool {
        false
    }
    /// Whether a periodic checkpoint is due.
    fn checkpoint_due(&self) -> bool {
        false
    }
    /// Receives an encoded checkpoint ([`persist`]) to store.
    fn checkpoint(&self, _bytes: Vec<u8>) {}
    /// Whether checkpoints are stored at all (else the solve does not make them: a
    /// hierarchy's holds every link).
    fn keeps_checkpoints(&self) -> bool {
        false
    }
}

/// Never stops, never checkpoints.
pub struct NoControl;
impl Control for NoControl {}

/// What solving cost and found.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct Stats {
    pub polygons: usize,
    pub merged_quads: usize,
    pub patches: usize,
    pub elements: usize,
    pub refinement_rounds: u32,
    pub refined_elements: usize,
    /// Patch and element: the elements adaptive subdivision wanted to split when the
    /// form-factor cap ([`patch_element::MAX_FORM_FACTOR_ENTRIES`]) stopped it.
    pub subdivision_capped: Option<usize>,
    pub rays: u64,
    /// Form-factor rows taken from a cache instead of computed.
    pub cached_rows: usize,
    pub patch_pairs: u64,
    pub unoccluded_pairs: u64,
    pub form_factor_entries: usize,
    /// Extended form-factor entries (through mirrors, panes, glass).
    pub extended_entries: usize,
    /// Patch pairs whose visibility passes through a pane (window form factors).
    pub window_pairs: u64,
    /// (receiver point, chain, patch) triples seen through mirrors: the virtual patches used.
    pub virtual_pairs: u64,
    /// (receiver element, chain, cluster) triples seen through mirrors as one lumped virtual
    /// cluster (the hierarchy).
    pub virtual_clusters: u64,
    /// Unfolded visibility rays of the mirror images.
    pub image_rays: u64,
    /// Ray-cast extended form-factor paths.
    pub ray_cast_paths: u64,
    /// Particles shot from the emitters for the caustics, and those that landed on a diffuse
    /// face through an object.
    pub caustic_particles: u64,
    pub caustic_landed: u64,
    pub time_caustics_s: f64,
    /// What pass one simulated and why, one line per effect (see [`extended::Plan`]).
    pub plan: Vec<String>,
    pub renormalized: bool,
    pub iterations: usize,
    pub error_estimate: f64,
    pub converged: bool,
    pub time_mesh_s: f64,
    pub time_form_factors_s: f64,
    pub time_extended_s: f64,
    pub time_solve_s: f64,
    /// Hierarchy: pairs whose rays were all blocked, kept for the leaf gather.
    pub hidden_links: usize,
    /// Hierarchy: small receivers that gathered a cluster around them by rays (those that
    /// gathered the whole scene, through the reflectors too, among them).
    pub gathered_receivers: [usize; 2],
    /// Hierarchy: the links' shafts built (refinement's pairs and the leaf gather's), those
    /// listed (at most `SHAFT_LIST_MAX` candidates), their candidates together, and those
    /// empty (no ray cast).
    pub shafts: [usize; 4],
    /// Hierarchy: the leaf gather after the solve (`Hierarchy::leaf_gather`).
    pub time_leaf_gather_s: f64,
    pub time_display_s: f64,
    /// The strategy that solved: "patch-element" or "hierarchy".
    pub strategy: String,
    /// Hierarchy: links at the end, bytes each, nodes, clusters among them, links refined
    /// after a solve.
    pub links: usize,
    pub link_bytes: usize,
    pub nodes: usize,
    pub clusters: usize,
    pub refined_links: usize,
    /// Hierarchy: links the memory budget left coarser than the threshold asked, the power
    /// they carry together as a share of the emitted power (at most: links stopped before their
    /// visibility was measured count unoccluded), and the estimated bytes the
    /// hierarchy took (its links, nodes and elements, what the budget is held to, and the
    /// leaves' extended rows).
    pub budget_stopped_links: usize,
    pub budget_stopped_power: f64,
    pub footprint_bytes: u64,
    /// Hierarchy: the factor the memory budget raised the link threshold by (1: not at all).
    pub threshold_raised: f64,
    /// Hierarchy: the power the emitters give off (punctual lights' as they deliver it), and
    /// the power the link threshold is a share of: what reaches scattering surfaces where that
    /// is under a tenth of it, or a local scope's detail (`scope`); luminance, W.
    pub threshold_power: [f64; 2],
    /// Hierarchy: whether sizes and threshold referred to the detail of a local scope.
    pub local_scope: bool,
}

/// The ray queries of `scene`, with the holes of its alpha-masked materials cut: the one
/// visibility structure both passes trace through, so that a leaf's gaps let light through in
/// the form factors, the final gather and the camera's rays alike.
pub fn accel_for(scene: &Scene) -> Accel {
    let tris: Vec<[glam::Vec3; 3]> = scene.triangles.iter().map(|t| t.positions).collect();
    let hidden: Vec<[bool; 2]> = scene.triangles.iter().map(|t| t.hidden).collect();
    let accel = Accel::new(&tris).with_hidden_faces(&hidden);
    match scene.cutouts() {
        Some(cutouts) => accel.with_cutouts(cutouts.masked(), move |t, b| cutouts.present(t, b)),
        None => accel,
    }
}

/// One warning for each material whose parameters radray reads only in part (a specular
/// material's texture).
pub fn unsupported_material_warnings(scene: &Scene) -> Vec<String> {
    let mut used = vec![false; scene.materials.len()];
    for s in &scene.surfaces {
        used[s.material as usize] = true;
    }
    scene
        .materials
        .iter()
        .zip(used)
        .filter(|(m, used)| *used && m.base_color_texture.is_some() && m.kind.is_specular())
        .map(|(m, _)| {
            let alpha = if m.is_masked() { " (the texture's alpha still cuts its mask)" } else { "" };
            format!("material '{}' is {} with a base-colour texture, which specular surfaces do not use; its baseColorFactor alone is the colour{alpha}", m.name, m.kind.label())
        })
        .collect()
}

/// A warning where most of the scene's triangles lie in a small part of it (a room on a wide
/// ground, under a sky box: [`scope::Scope`] is local). Patch and element's sizes are shares of
/// the whole diagonal, coarse for where the detail is (a generated room on a 60 m sunlit
/// ground: 11% on 4x4 blocks against Mitsuba, means within 3%); the hierarchy solves the
/// detail at its own scale, but the public classroom on its 221 m ground is still 23% off on
/// blocks (and the 60 m ground's room 7% on blocks, its means 7% low), so both are warned of.
/// The detail's box spans the 1st to 99th percentile of the centroids of the triangles
/// narrower than a quarter of the scene, on each axis ([`scope::detail_box`]).
pub fn scale_warning(scene: &Scene, settings: &Settings) -> Option<String> {
    let scope = scope::Scope::of(scene);
    let (lo, hi) = scope.region()?;
    let (whole, detail) = (scope.diagonal, scope.length);
    let hierarchical = choose_strategy(scene, settings).0;
    let how = if hierarchical {
        format!(
            "the hierarchy solves it at its own scale (its smallest elements {:.3} m and its link threshold a share of the power that reaches it, both growing with the distance from it), but light from the far geometry may still leave it more than 10% off (the public classroom: 23% on 4x4 blocks)",
            settings.refine.min_element_size * detail
        )
    } else {
        format!(
            "patch and element sizes are shares of the whole diagonal (patches {:.2} m, elements {:.2} m), coarse for the detail, where the light may be more than 10% off; give smaller --patch-size and --element-size",
            settings.sizes.patch * whole,
            settings.sizes.element * whole
        )
    };
    Some(format!(
        "the scene's detail (98% of its triangles narrower than a quarter of it) lies within {detail:.1} m ([{:.1}, {:.1}, {:.1}] to [{:.1}, {:.1}, {:.1}], with a margin) of a scene {whole:.0} m across: {how}; or leave out the far geometry (a wide ground, a sky box) that the detail does not see",
        lo.x, lo.y, lo.z, hi.x, hi.y, hi.z
    ))
}

/// Whether the triangles form closed, consistently oriented shells: every directed edge is
/// matched by its reverse. Then every row of exact form factors sums to 1.
pub fn is_closed(scene: &Scene) -> bool {
    use std::collections::HashMap;
    if scene.triangles.is_empty() {
        return false;
    }
    let keys = scene.vertex_keys();
    let key = |p: Vec3| keys.key(p.as_dvec3());
    let mut edges: HashMap<([i64; 3], [i64; 3]), i32> = HashMap::new();
    for t in &scene.triangles {
        for k in 0..3 {
            let (a, b) = (key(t.positions[k]), key(t.positions[(k + 1) % 3]));
            *edges.entry((a, b)).or_insert(0) += 1;
            *edges.entry((b, a)).or_insert(0) -= 1;
        }
    }
    edges.values().all(|&c| c == 0)
}

/// Stage 1 of pass one, done once: the mesh and the plan of what will be simulated. The plan's
/// text ([`Prepared::plan_text`]) can be shown before the long work starts.
pub struct Prepared {
    pub mesh: Mesh,
    pub plan: Plan,
    /// Whether the hierarchy solves (else patch and element), and why.
    pub hierarchical: bool,
    pub strategy_line: String,
    started: Instant,
}

impl Prepared {
    /// Builds the mesh (translucency off where the settings say so) and the plan; refuses a
    /// mesh too large to hold before any form factor is computed.
    pub fn new(scene: &Scene, settings: &Settings) -> Result<Prepared, Error> {
        let started = Instant::now();
        settings.validate()?;
        let (mut hierarchical, mut strategy_line) = choose_strategy(scene, settings);
        let mut mesh = Mesh::build(scene, if hierarchical { MeshSizes::COARSEST } else { settings.sizes });
        if !hierarchical {
            if let Err(too_large) = patch_element::check_size(&mesh) {
                // Chosen for a small scene, patch and element may still not fit (thousands of
                // tiny polygons, each at least a patch): the hierarchy, which holds no dense
                // matrix, then; asked for by name, it is refused.
                if settings.hierarchy.mode != HierarchyMode::Auto {
                    return Err(too_large);
                }
                hierarchical = true;
                strategy_line = format!(
                    "strategy: hierarchical radiosity with clustering ({} triangles, under the {AUTO_HIERARCHY_TRIANGLES} from which it is used, but patch and element's {} elements x {} patches are more form factors than it holds; link threshold {} of the power the lights deliver)",
                    scene.triangles.len(),
                    mesh.elements.len(),
                    mesh.patches.len(),
                    settings.hierarchy.link_threshold
                );
                mesh = Mesh::build(scene, MeshSizes::COARSEST);
            }
        }
        mesh.seed = settings.seed;
        if !settings.extended.translucency {
            mesh.polygons.iter_mut().for_each(|p| p.transmittance = Vec3::ZERO);
        }
        let plan = Plan::new(scene, &mesh, &settings.extended);
        Ok(Prepared { mesh, plan, hierarchical, strategy_line, started })
    }

    /// What pass one will simulate and how, one indented line each (the plan's effects, then
    /// the method, solver and sizes), and what pass two will trace.
    pub fn plan_text(&self, scene: &Scene, settings: &Settings) -> String {
        format!("{}\n  {}", self.plan.text(scene, settings), self.strategy_line)
    }
}

/// Whether the hierarchy solves `scene`, and the plan's line saying so and why.
/// Luminance of a linear Rec. 709 colour (W or W/m^2 as its input): what thresholds and
/// powers are measured in.
pub(crate) fn luminance(v: DVec3) -> f64 {
    0.2126 * v.x + 0.7152 * v.y + 0.0722 * v.z
}

fn choose_strategy(scene: &Scene, settings: &Settings) -> (bool, String) {
    let n = scene.triangles.len();
    let h = &settings.hierarchy;
    match h.mode {
        HierarchyMode::Off => (false, "strategy: patch and element (--hierarchy off)".into()),
        HierarchyMode::On => (true, format!("strategy: hierarchical radiosity with clustering (--hierarchy on; link threshold {} of the power the lights deliver, {}x{} visibility rays per link)", h.link_threshold, h.visibility_rays, h.visibility_rays)),
        HierarchyMode::Auto if n >= AUTO_HIERARCHY_TRIANGLES => (true, format!("strategy: hierarchical radiosity with clustering ({n} triangles, at least {AUTO_HIERARCHY_TRIANGLES}; link threshold {} of the power the lights deliver)", h.link_threshold)),
        HierarchyMode::Auto => (false, format!("strategy: patch and element ({n} triangles, under the {AUTO_HIERARCHY_TRIANGLES} from which the hierarchy is used: on small scenes patch and element is as accurate or more, and fast enough)")),
    }
}

/// How a solve is steered and what it may reuse.
pub struct Run<'a> {
    pub progress: &'a dyn Progress,
    pub control: &'a dyn Control,
    /// A decoded checkpoint to resume from.
    pub resume: Option<persist::Saved>,
    /// Form-factor rows by element geometry, reused and filled (emptied first if made for
    /// other geometry or settings).
    pub cache: Option<&'a mut persist::FormFactorCache>,
}

/// Runs pass one.
pub fn solve(scene: &Scene, accel: &Accel, settings: &Settings, progress: &dyn Progress) -> Result<RadiositySolution, Error> {
    solve_with(scene, accel, settings, progress, &NoControl, None, None)
}

/// Runs pass one under `control`, resuming from `resume` (a decoded checkpoint) if given, and
/// reusing and filling `cache` (form-factor rows by element geometry) if given; a cache made for
/// other geometry or settings is emptied first.
pub fn solve_with(scene: &Scene, accel: &Accel, settings: &Settings, progress: &dyn Progress, control: &dyn Control, resume: Option<persist::Saved>, cache: Option<&mut persist::FormFactorCache>) -> Result<RadiositySolution, Error> {
    let prepared = Prepared::new(scene, settings)?;
    solve_prepared(prepared, scene, accel, settings, Run { progress, control, resume, cache })
}

/// Runs stages 2 to 5 of pass one on a prepared mesh and plan, with the patch-and-element
/// strategy.
pub fn solve_prepared(prepared: Prepared, scene: &Scene, accel: &Accel, settings: &Settings, run: Run) -> Result<RadiositySolution, Error> {
    let Prepared { mesh, plan, hierarchical, started, .. } = prepared;
    let caustics = extended::caustics::Caustics::shoot(&plan, scene, &mesh, accel, settings.seed, run.progress);
    let inputs = Inputs { scene, accel, settings, plan: &plan, caustics: &caustics, progress: run.progress };
    if hierarchical {
        let mut settings = *settings;
        settings.sizes = MeshSizes::COARSEST;
        let inputs = Inputs { settings: &settings, ..inputs };
        let Some(cache) = run.cache else {
            return drive(hierarchy::Hierarchy::new(mesh, &inputs)?, &inputs, run.control, run.resume, started);
        };
        // The links' transfers of an earlier solve of this geometry (another's are dropped),
        // and this solve's kept for the next.
        let key = persist::link_cache_key(scene, &settings);
        let earlier = if cache.link_key == key { std::mem::take(&mut cache.links) } else { Default::default() };
        let links = std::sync::Arc::new(hierarchy::LinkCache { earlier, ..Default::default() });
        let result = hierarchy::Hierarchy::new(mesh, &inputs).and_then(|h| drive(h.with_link_cache(links.clone()), &inputs, run.control, run.resume, started));
        let links = std::sync::Arc::try_unwrap(links).unwrap_or_default();
        cache.link_key = key;
        cache.link_hits = links.hits.into_inner();
        cache.link_misses = links.misses.into_inner();
        cache.links = links.used.into_inner().unwrap_or_default();
        return result;
    }
    let strategy = PatchElement::new(mesh, &inputs, run.cache);
    drive(strategy, &inputs, run.control, run.resume, started)
}

/// The stages over any [`Strategy`]: resume, build the interactions, then gather and refine
/// until refinement stops, checkpointing when asked; then display.
fn drive<S: Strategy>(mut strategy: S, inputs: &Inputs, control: &dyn Control, resume: Option<persist::Saved>, started: Instant) -> Result<RadiositySolution, Error> {
    let label = strategy.label();
    let mut stats = Stats { plan: inputs.plan.lines.clone(), strategy: label.into(), caustic_particles: inputs.caustics.shot, caustic_landed: inputs.caustics.landed() as u64, time_caustics_s: inputs.caustics.seconds, ..Stats::default() };
    let scene_fp = persist::scene_fingerprint(inputs.scene);
    let settings_fp = persist::settings_fingerprint(inputs.settings);
    // The state each round starts from: a checkpoint's, or emission (round 0), or the parents'
    // converged values (later rounds).
    let mut start = persist::Resume::default();
    let mut round = 0;
    if let Some(saved) = resume {
        let history = saved.check_resumable(scene_fp, settings_fp, strategy.label())?;
        round = history.round;
        strategy.restore(inputs, &history)?;
        start = saved.into_resume(strategy.leaves().len(), strategy.mesh().patches.len())?;
    }
    let mesh = strategy.mesh();
    (stats.polygons, stats.merged_quads, stats.patches) = (mesh.polygons.len(), mesh.merged_quads, mesh.patches.len());
    stats.time_mesh_s = started.elapsed().as_secs_f64() - inputs.caustics.seconds;

    let last_round = inputs.settings.refine.max_rounds;
    inputs.progress.round(round, last_round);
    strategy.build_interactions(inputs)?;
    let mut solve_time = std::time::Duration::ZERO;
    let solution = loop {
        let t = Instant::now();
        let history = if control.keeps_checkpoints() { strategy.history() } else { strategy::History::default() };
        let mut hook = |b: &[DVec3], unshot: Option<&[DVec3]>, iterations: usize, convergence: solve::ConvergenceState| -> bool {
            let stop = control.stop_requested();
            if control.keeps_checkpoints() && (stop || control.checkpoint_due()) {
                control.checkpoint(persist::encode(&persist::Saved::checkpoint(&history, (iterations, convergence), unshot, b, scene_fp, settings_fp, inputs.settings.sizes, label)));
            }
            stop
        };
        let from = Start { radiosity: start.radiosity.as_deref(), unshot: start.unshot.as_deref(), iterations: start.iterations, convergence: start.convergence };
        let solution = strategy.gather(inputs, from, &mut hook)?;
        stats.iterations += solution.iterations - start.iterations;
        solve_time += t.elapsed();
        if solution.interrupted {
            return Err(Error::Interrupted);
        }
        round += 1;
        inputs.progress.round(round.min(last_round), last_round);
        match strategy.refine(inputs, &solution)? {
            Some(next) => start = persist::Resume { radiosity: Some(next), ..Default::default() },
            None => break solution,
        }
    };
    stats.error_estimate = solution.error_estimate;
    stats.converged = solution.converged;
    stats.time_solve_s = solve_time.as_secs_f64();
    let finished = strategy.finish(&solution.radiosity, &mut stats);
    let t = Instant::now();
    let radiosity = finished.radiosity.as_ref().unwrap_or(&solution.radiosity);
    let values = solution::Values { radiosity, irradiance: &finished.irradiance, direct: &finished.direct };
    let mut result = solution::assemble(finished.mesh, finished.leaves, values, finished.history.splits, inputs.settings.sizes, stats);
    result.stats.time_display_s = t.elapsed().as_secs_f64();
    Ok(result)
}
