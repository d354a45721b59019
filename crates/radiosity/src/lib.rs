//! radray-radiosity: pass one of the two-pass method, classical radiosity.
//!
//! [`solve`] takes a validated [`radray_scene::Scene`] and its [`radray_accel::Accel`] and
//! returns a view-independent [`RadiositySolution`]:
//! 1. [`mesh::Mesh`]: input triangles merged into planar polygons, split into patches and
//!    elements (sizes relative to the scene's diagonal);
//! 2. [`formfactor`]: patch-to-element form factors by ray casting, the hemicube or the analytic
//!    contour integral;
//! 3. [`solve`](mod@solve): Gauss-Seidel, progressive refinement or a direct solve;
//! 4. [`adaptive`]: refinement where neighbours differ, then re-solve;
//! 5. [`display`]: vertex radiosities for smooth (Gouraud) display.
//!
//! This crate does no file IO: [`report`] formats figures as JSON or CSV text for the caller.

pub mod adaptive;
pub mod display;
pub mod extended;
pub mod formfactor;
pub mod mesh;
pub mod persist;
pub(crate) mod quadrature;
pub mod report;
pub mod solve;
pub mod visibility;

use std::time::{Duration, Instant};

use glam::{DVec3, Vec3};
use radray_accel::Accel;
use radray_scene::Scene;

use adaptive::RefineSettings;
use extended::{ExtRow, ExtendedSettings, Plan};
use formfactor::{Counters, FormFactorSettings, HemicubeTables, Row};
use mesh::{Face, Mesh, MeshSizes};
use solve::{SolveSettings, Start, System};

/// Everything pass one can be told.
#[derive(Clone, Copy, Debug)]
pub struct Settings {
    pub sizes: MeshSizes,
    pub formfactor: FormFactorSettings,
    pub solve: SolveSettings,
    pub refine: RefineSettings,
    pub renormalize: Renormalize,
    /// The extended effects (translucency, windows, mirrors, glass): see [`extended`].
    pub extended: ExtendedSettings,
}

/// Whether rows of sampled form factors are scaled to sum to 1.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Renormalize {
    /// Only where the scene is a closed, consistently oriented enclosure (where rows must sum to 1).
    Auto,
    On,
    Off,
}

/// Quality presets: what accuracy costs in time (measured in the README's "What accuracy costs").
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Quality {
    Draft,
    #[default]
    Medium,
    High,
}

impl Quality {
    pub const ALL: [Quality; 3] = [Quality::Draft, Quality::Medium, Quality::High];

    pub fn label(&self) -> &'static str {
        match self {
            Quality::Draft => "draft",
            Quality::Medium => "medium",
            Quality::High => "high",
        }
    }
}

impl Settings {
    /// The pass-one settings of a quality preset (the README's table lists them).
    pub fn preset(quality: Quality) -> Settings {
        let (patch, element, min_element, threshold, rounds, receiver, source, hemicube, tolerance, rays) = match quality {
            Quality::Draft => (0.2, 0.06, 0.012, 0.3, 1, 2, 1, 32, 1e-2, 8),
            Quality::Medium => (0.1, 0.025, 0.004, 0.15, 3, 2, 1, 64, 1e-3, 16),
            Quality::High => (0.08, 0.02, 0.003, 0.1, 4, 3, 2, 128, 1e-4, 32),
        };
        Settings {
            sizes: MeshSizes { patch, element },
            formfactor: FormFactorSettings { method: formfactor::Method::Analytic, receiver_samples: receiver, source_samples: source, hemicube_resolution: hemicube },
            solve: SolveSettings { solver: solve::Solver::GaussSeidel, tolerance, max_iterations: 500, ambient: true },
            refine: RefineSettings { threshold, min_element_size: min_element, max_rounds: rounds },
            renormalize: Renormalize::Auto,
            extended: ExtendedSettings { rays, ..ExtendedSettings::default() },
        }
    }
}

impl Default for Settings {
    /// The medium preset.
    fn default() -> Self {
        Settings::preset(Quality::Medium)
    }
}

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
}

impl std::fmt::Display for Error {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Error::TooLarge(m) => write!(f, "too large: {m}"),
            Error::NonFinite(m) => write!(f, "non-finite value: {m}"),
            Error::Singular => write!(f, "the radiosity system is singular"),
            Error::BadFile(m) => write!(f, "{m}"),
            Error::Interrupted => write!(f, "interrupted"),
        }
    }
}

impl std::error::Error for Error {}

/// Progress of long phases, for a progress bar. All methods may be called from several threads.
pub trait Progress: Sync {
    fn start(&self, _phase: &str, _total: u64) {}
    fn advance(&self, _n: u64) {}
    fn finish(&self) {}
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
    /// Unfolded visibility rays of the mirror images.
    pub image_rays: u64,
    /// Ray-cast extended form-factor paths.
    pub ray_cast_paths: u64,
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
    pub time_display_s: f64,
}

/// The view-independent result of pass one: what pass two and the reports read.
#[derive(Clone, Debug)]
pub struct RadiositySolution {
    pub mesh: Mesh,
    /// Leaf element ids.
    pub leaves: Vec<u32>,
    /// Radiosity (W/m^2) per element id; meaningful for leaves.
    pub radiosity: Vec<Vec3>,
    /// Irradiance (W/m^2) per element id; meaningful for leaves.
    pub irradiance: Vec<Vec3>,
    /// Display values at each leaf's corners `[c00, c10, c11, c01]`, per element id.
    pub corners: Vec<[Vec3; 4]>,
    /// The elements adaptive subdivision split, in order (with the sizes, they rebuild the mesh).
    pub splits: Vec<u32>,
    pub sizes: MeshSizes,
    pub stats: Stats,
}

/// What the solution holds at one point of a surface.
#[derive(Clone, Copy, Debug)]
pub struct SurfacePoint {
    /// The leaf element there.
    pub element: u32,
    /// Its radiosity (W/m^2): interpolated from vertex values, or the element's own.
    pub radiosity: Vec3,
}

impl RadiositySolution {
    /// The solution at `point` on input triangle `triangle`, seen from the side of its `face`;
    /// `None` for a black back face. `smooth` interpolates vertex values, else the element's own.
    pub fn at(&self, triangle: u32, point: Vec3, face: Face, smooth: bool) -> Option<SurfacePoint> {
        let poly = self.mesh.polygon_of(triangle, face)?;
        Some(self.at_uv(poly, self.mesh.polygons[poly as usize].uv_of(point.as_dvec3()), smooth))
    }

    /// The solution at parameters `uv` of polygon `poly`.
    pub fn at_uv(&self, poly: u32, uv: glam::DVec2, smooth: bool) -> SurfacePoint {
        let e = self.mesh.leaf_at(poly, uv);
        if !smooth {
            return SurfacePoint { element: e, radiosity: self.radiosity[e as usize] };
        }
        let [u0, v0, u1, v1] = self.mesh.uv_rect(poly, self.mesh.elements[e as usize].rect);
        let s = (((uv.x - u0) / (u1 - u0)) as f32).clamp(0.0, 1.0);
        let t = (((uv.y - v0) / (v1 - v0)) as f32).clamp(0.0, 1.0);
        let [c00, c10, c11, c01] = self.corners[e as usize];
        SurfacePoint { element: e, radiosity: (c00 * (1.0 - s) + c10 * s) * (1.0 - t) + (c01 * (1.0 - s) + c11 * s) * t }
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
        .map(|(m, _)| format!("material '{}' is {} with a base-colour texture, which specular surfaces do not use; its baseColorFactor alone is the colour", m.name, m.kind.label()))
        .collect()
}

/// The most form-factor entries (elements x patches, the dense worst case) pass one will hold.
pub const MAX_FORM_FACTOR_ENTRIES: u64 = 600_000_000;

/// Whether the triangles form closed, consistently oriented shells: every directed edge is
/// matched by its reverse. Then every row of exact form factors sums to 1.
pub fn is_closed(scene: &Scene) -> bool {
    use std::collections::HashMap;
    if scene.triangles.is_empty() {
        return false;
    }
    let q = (scene.diagonal() as f64).max(1e-30) * 1e-7;
    let key = |p: Vec3| ((p.x as f64 / q).round() as i64, (p.y as f64 / q).round() as i64, (p.z as f64 / q).round() as i64);
    let mut edges: HashMap<((i64, i64, i64), (i64, i64, i64)), i32> = HashMap::new();
    for t in &scene.triangles {
        for k in 0..3 {
            let (a, b) = (key(t.positions[k]), key(t.positions[(k + 1) % 3]));
            *edges.entry((a, b)).or_insert(0) += 1;
            *edges.entry((b, a)).or_insert(0) -= 1;
        }
    }
    edges.values().all(|&c| c == 0)
}

/// Runs pass one.
pub fn solve(scene: &Scene, accel: &Accel, settings: &Settings, progress: &dyn Progress) -> Result<RadiositySolution, Error> {
    solve_with(scene, accel, settings, progress, &NoControl, None, None)
}

fn check_size(mesh: &Mesh) -> Result<(), Error> {
    let entries = mesh.elements.len() as u64 * mesh.patches.len() as u64;
    if entries > MAX_FORM_FACTOR_ENTRIES {
        return Err(Error::TooLarge(format!(
            "{} elements x {} patches is more form factors than radray will hold; use a larger --element-size or --patch-size (or a larger --min-element-size)",
            mesh.elements.len(),
            mesh.patches.len()
        )));
    }
    Ok(())
}

/// Replays saved splits on a freshly built mesh, checking each is a valid leaf to split.
fn replay_splits(scene: &Scene, mesh: &mut Mesh, splits: &[u32]) -> Result<(), Error> {
    for &e in splits {
        let ok = mesh.elements.get(e as usize).is_some_and(|el| el.children.is_none() && el.level < mesh::MAX_LEVEL);
        if !ok {
            return Err(Error::BadFile(format!("element {e} cannot be split: the file does not match this scene's mesh")));
        }
        mesh.subdivide(scene, e);
        check_size(mesh)?;
    }
    Ok(())
}

/// Runs pass one under `control`, resuming from `resume` (a decoded checkpoint) if given, and
/// reusing and filling `cache` (form-factor rows by element geometry) if given; a cache made for
/// other geometry or settings is emptied first.
pub fn solve_with(
    scene: &Scene,
    accel: &Accel,
    settings: &Settings,
    progress: &dyn Progress,
    control: &dyn Control,
    resume: Option<persist::Saved>,
    mut cache: Option<&mut persist::FormFactorCache>,
) -> Result<RadiositySolution, Error> {
    let mut stats = Stats::default();
    let t = Instant::now();
    let mut mesh = Mesh::build(scene, settings.sizes);
    if !settings.extended.translucency {
        mesh.polygons.iter_mut().for_each(|p| p.transmittance = Vec3::ZERO);
    }
    check_size(&mesh)?;
    let plan = Plan::new(scene, &mesh, &settings.extended);
    stats.plan = plan.lines.clone();
    let scene_fp = persist::scene_fingerprint(scene);
    let settings_fp = persist::settings_fingerprint(settings);
    let mut splits: Vec<u32> = Vec::new();
    let mut resume_state = None;
    if let Some(saved) = resume {
        let Some(state) = saved.checkpoint.clone() else {
            return Err(Error::BadFile("this is a saved solution, not a checkpoint".into()));
        };
        if saved.scene_fingerprint != scene_fp {
            return Err(Error::BadFile("the checkpoint was made for a different scene".into()));
        }
        if saved.settings_fingerprint != settings_fp {
            return Err(Error::BadFile("the checkpoint was made with different settings; resume with the same options".into()));
        }
        replay_splits(scene, &mut mesh, &saved.splits)?;
        splits = saved.splits.clone();
        resume_state = Some((state, saved.radiosity));
    }
    stats.polygons = mesh.polygons.len();
    stats.merged_quads = mesh.merged_quads;
    stats.patches = mesh.patches.len();
    stats.time_mesh_s = secs(t.elapsed());

    let renormalize = match settings.renormalize {
        Renormalize::On => true,
        Renormalize::Off => false,
        // Rows of a closed room sum to 1 only where no specular surface takes a share of them.
        Renormalize::Auto => settings.formfactor.method != formfactor::Method::Analytic && is_closed(scene) && !plan.any_specular,
    };
    stats.renormalized = renormalize;
    let tables = (settings.formfactor.method == formfactor::Method::Hemicube).then(|| HemicubeTables::new(settings.formfactor.hemicube_resolution));
    let counters = Counters::default();
    let mut rows_by_element: Vec<Row> = Vec::new();
    let mut ext_by_element: Vec<ExtRow> = Vec::new();
    let mut extended_time = Duration::ZERO;
    let ext_counters = extended::ExtendedCounters::default();
    let mut form_factor_time = Duration::ZERO;
    let mut solve_time = Duration::ZERO;

    if let Some(c) = cache.as_deref_mut() {
        let key = persist::form_factor_key(scene, settings, renormalize);
        let valid = c.key == key && c.rows.values().flatten().all(|&(j, _)| (j as usize) < mesh.patches.len());
        if !valid {
            *c = persist::FormFactorCache::new(key);
        }
        c.hits = 0;
        c.misses = 0;
    }
    let mut leaves = mesh.leaves();
    let compute = |mesh: &Mesh, elements: &[u32], rows_by_element: &mut Vec<Row>, time: &mut Duration, cache: Option<&mut persist::FormFactorCache>| {
        let t = Instant::now();
        rows_by_element.resize(mesh.elements.len(), Row::new());
        let geometry = |e: u32| (mesh.elements[e as usize].polygon, mesh.elements[e as usize].rect);
        let missing: Vec<u32> = match &cache {
            Some(c) => elements.iter().copied().filter(|&e| !c.rows.contains_key(&geometry(e))).collect(),
            None => elements.to_vec(),
        };
        let ctx = formfactor::Context { mesh, accel, settings: settings.formfactor, counters: &counters, hemicube: tables.as_ref(), panes: &plan.panes };
        progress.start("form factors", missing.len() as u64);
        let rows = formfactor::compute_rows(&ctx, &missing, renormalize, progress);
        progress.finish();
        for (&e, row) in missing.iter().zip(rows) {
            rows_by_element[e as usize] = row;
        }
        if let Some(c) = cache {
            for &e in elements {
                match c.rows.get(&geometry(e)) {
                    Some(row) => rows_by_element[e as usize] = row.clone(),
                    None => {
                        c.rows.insert(geometry(e), rows_by_element[e as usize].clone());
                    }
                }
            }
            c.hits += elements.len() - missing.len();
            c.misses += missing.len();
        }
        *time += t.elapsed();
    };
    compute(&mesh, &leaves, &mut rows_by_element, &mut form_factor_time, cache.as_deref_mut());
    // Extended rows depend on the specular materials too, so they are never cached.
    let compute_extended = |mesh: &Mesh, elements: &[u32], ext: &mut Vec<ExtRow>, time: &mut Duration| {
        if !plan.has_extended() {
            return;
        }
        let t = Instant::now();
        ext.resize(mesh.elements.len(), ExtRow::new());
        let rows = extended::compute_rows(&plan, scene, mesh, accel, elements, settings.formfactor.receiver_samples, settings.formfactor.source_samples, &ext_counters, progress);
        for (&e, row) in elements.iter().zip(rows) {
            ext[e as usize] = row;
        }
        *time += t.elapsed();
    };
    compute_extended(&mesh, &leaves, &mut ext_by_element, &mut extended_time);

    // The state each round starts from: a checkpoint's, or emission (round 0), or the parents'
    // converged values (later rounds).
    let (mut round, mut start_b, mut start_unshot, mut start_iterations) = match resume_state {
        Some((state, b)) => {
            if b.len() != leaves.len() {
                return Err(Error::BadFile(format!("the checkpoint holds {} elements but the mesh has {}", b.len(), leaves.len())));
            }
            (state.round, Some(b), state.unshot, state.iterations as usize)
        }
        None => (0, None, None, 0),
    };
    if let Some(u) = &start_unshot {
        if u.len() != mesh.patches.len() {
            return Err(Error::BadFile("the checkpoint's progressive state does not match the mesh".into()));
        }
    }
    let solution = loop {
        let t = Instant::now();
        let system = System::new(&mesh, &leaves, &rows_by_element, &ext_by_element);
        let mut hook = |b: &[DVec3], unshot: Option<&[DVec3]>, iterations: usize| -> bool {
            let stop = control.stop_requested();
            if stop || control.checkpoint_due() {
                let saved = persist::Saved {
                    checkpoint: Some(persist::SolverState { round, iterations: iterations as u64, unshot: unshot.map(<[DVec3]>::to_vec) }),
                    scene_fingerprint: scene_fp,
                    settings_fingerprint: settings_fp,
                    patch_size: settings.sizes.patch,
                    element_size: settings.sizes.element,
                    splits: splits.clone(),
                    radiosity: b.to_vec(),
                    irradiance: vec![DVec3::ZERO; b.len()],
                };
                control.checkpoint(persist::encode(&saved));
            }
            stop
        };
        let start = Start { radiosity: start_b.as_deref(), unshot: start_unshot.as_deref(), iterations: start_iterations };
        let solution = system.solve(&settings.solve, start, &mut hook)?;
        stats.iterations += solution.iterations - start_iterations;
        solve_time += t.elapsed();
        if solution.interrupted {
            return Err(Error::Interrupted);
        }
        if round >= settings.refine.max_rounds {
            break solution;
        }
        // Refinement compares the converged solution.
        let irradiance = system.irradiance(&solution.radiosity);
        let split = adaptive::select(&mesh, &leaves, &solution.radiosity, &irradiance, &settings.refine);
        if split.is_empty() {
            break solution;
        }
        stats.refinement_rounds += 1;
        stats.refined_elements += split.len();
        let mut value: std::collections::HashMap<u32, DVec3> = leaves.iter().copied().zip(solution.radiosity.iter().copied()).collect();
        let mut children = Vec::with_capacity(split.len() * 4);
        for &e in &split {
            let first = mesh.subdivide(scene, e);
            for c in first..first + 4 {
                children.push(c);
                value.insert(c, value[&e]);
            }
        }
        splits.extend_from_slice(&split);
        check_size(&mesh)?;
        compute(&mesh, &children, &mut rows_by_element, &mut form_factor_time, cache.as_deref_mut());
        compute_extended(&mesh, &children, &mut ext_by_element, &mut extended_time);
        for &e in &split {
            rows_by_element[e as usize] = Row::new();
            if let Some(r) = ext_by_element.get_mut(e as usize) {
                r.clear();
            }
        }
        leaves = mesh.leaves();
        start_b = Some(leaves.iter().map(|e| value[e]).collect());
        start_unshot = None;
        start_iterations = 0;
        round += 1;
    };

    let system = System::new(&mesh, &leaves, &rows_by_element, &ext_by_element);
    let irradiance = system.irradiance(&solution.radiosity);
    stats.extended_entries = leaves.iter().map(|&e| ext_by_element.get(e as usize).map_or(0, Vec::len)).sum();
    stats.time_extended_s = secs(extended_time);
    let load = |a: &std::sync::atomic::AtomicU64| a.load(std::sync::atomic::Ordering::Relaxed);
    stats.virtual_pairs = load(&ext_counters.virtual_pairs);
    stats.image_rays = load(&ext_counters.image_rays);
    stats.ray_cast_paths = load(&ext_counters.ray_cast_paths);
    stats.window_pairs = load(&counters.window_pairs);
    stats.elements = leaves.len();
    stats.rays = counters.rays();
    stats.cached_rows = cache.as_deref().map_or(0, |c| c.hits);
    stats.patch_pairs = counters.pairs.load(std::sync::atomic::Ordering::Relaxed);
    stats.unoccluded_pairs = counters.unoccluded_pairs.load(std::sync::atomic::Ordering::Relaxed);
    stats.form_factor_entries = leaves.iter().map(|&e| rows_by_element[e as usize].len()).sum();
    stats.error_estimate = solution.error_estimate;
    stats.converged = solution.converged;
    stats.time_form_factors_s = secs(form_factor_time);
    stats.time_solve_s = secs(solve_time);
    let t = Instant::now();
    let mut result = assemble(mesh, leaves, &solution.radiosity, &irradiance, splits, settings.sizes, stats);
    result.stats.time_display_s = secs(t.elapsed());
    Ok(result)
}

/// A solution from per-leaf values: display corners computed, values placed by element id.
fn assemble(mesh: Mesh, leaves: Vec<u32>, radiosity: &[DVec3], irradiance: &[DVec3], splits: Vec<u32>, sizes: MeshSizes, stats: Stats) -> RadiositySolution {
    // Display values come from the f32 values the solution keeps, so a solution saved and loaded
    // again displays bit-identically.
    let kept: Vec<DVec3> = radiosity.iter().map(|v| v.as_vec3().as_dvec3()).collect();
    let corners_leaf = display::corner_values(&mesh, &leaves, &kept);
    let n = mesh.elements.len();
    let mut b = vec![Vec3::ZERO; n];
    let mut h = vec![Vec3::ZERO; n];
    let mut corners = vec![[Vec3::ZERO; 4]; n];
    for (k, &e) in leaves.iter().enumerate() {
        b[e as usize] = radiosity[k].as_vec3();
        h[e as usize] = irradiance[k].as_vec3();
        corners[e as usize] = corners_leaf[k];
    }
    RadiositySolution { mesh, leaves, radiosity: b, irradiance: h, corners, splits, sizes, stats }
}

impl RadiositySolution {
    /// Encodes the solution for `radray solve -o` (see [`persist`]).
    pub fn to_bytes(&self, scene: &Scene) -> Vec<u8> {
        persist::encode(&persist::Saved {
            checkpoint: None,
            scene_fingerprint: persist::scene_fingerprint(scene),
            settings_fingerprint: 0,
            patch_size: self.sizes.patch,
            element_size: self.sizes.element,
            splits: self.splits.clone(),
            radiosity: self.leaves.iter().map(|&e| self.radiosity[e as usize].as_dvec3()).collect(),
            irradiance: self.leaves.iter().map(|&e| self.irradiance[e as usize].as_dvec3()).collect(),
        })
    }

    /// Rebuilds a saved solution for `scene`, without solving: the mesh is rebuilt from the saved
    /// sizes and splits, and the values placed on its leaves.
    pub fn from_bytes(scene: &Scene, bytes: &[u8]) -> Result<RadiositySolution, Error> {
        let saved = persist::decode(bytes)?;
        if saved.checkpoint.is_some() {
            return Err(Error::BadFile("this is a solver checkpoint, not a finished solution; resume it with --checkpoint".into()));
        }
        if saved.scene_fingerprint != persist::scene_fingerprint(scene) {
            return Err(Error::BadFile("the solution was made for a different scene (or the scene changed since)".into()));
        }
        let sizes = MeshSizes { patch: saved.patch_size, element: saved.element_size };
        let mut mesh = Mesh::build(scene, sizes);
        check_size(&mesh)?;
        replay_splits(scene, &mut mesh, &saved.splits)?;
        let leaves = mesh.leaves();
        if saved.radiosity.len() != leaves.len() {
            return Err(Error::BadFile(format!("the solution holds {} elements but the rebuilt mesh has {}", saved.radiosity.len(), leaves.len())));
        }
        // Finite f64 values beyond f32's range would become infinities in the solution.
        if saved.radiosity.iter().chain(&saved.irradiance).any(|v| v.min_element() < 0.0 || v.max_element() > f32::MAX as f64) {
            return Err(Error::BadFile("radiosity in the file is negative or out of range".into()));
        }
        let stats = Stats { polygons: mesh.polygons.len(), patches: mesh.patches.len(), elements: leaves.len(), merged_quads: mesh.merged_quads, converged: true, ..Stats::default() };
        Ok(assemble(mesh, leaves, &saved.radiosity, &saved.irradiance, saved.splits, sizes, stats))
    }
}

fn secs(d: Duration) -> f64 {
    d.as_secs_f64()
}
