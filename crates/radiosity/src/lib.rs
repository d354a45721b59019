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
pub mod formfactor;
pub mod mesh;
pub mod report;
pub mod sampling;
pub mod solve;

use std::time::{Duration, Instant};

use glam::{DVec3, Vec3};
use radray_accel::Accel;
use radray_scene::{MaterialKind, Scene};

use adaptive::RefineSettings;
use formfactor::{Counters, FormFactorSettings, HemicubeTables, Row};
use mesh::{Face, Mesh, MeshSizes};
use solve::{SolveSettings, System};

/// Everything pass one can be told.
#[derive(Clone, Copy, Debug)]
pub struct Settings {
    pub sizes: MeshSizes,
    pub formfactor: FormFactorSettings,
    pub solve: SolveSettings,
    pub refine: RefineSettings,
    pub renormalize: Renormalize,
}

/// Whether rows of sampled form factors are scaled to sum to 1.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Renormalize {
    /// Only where the scene is a closed, consistently oriented enclosure (where rows must sum to 1).
    Auto,
    On,
    Off,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            sizes: MeshSizes { patch: 0.1, element: 0.025 },
            formfactor: FormFactorSettings { method: formfactor::Method::Analytic, receiver_samples: 2, source_samples: 2, hemicube_resolution: 64 },
            solve: SolveSettings { solver: solve::Solver::GaussSeidel, tolerance: 1e-3, max_iterations: 500, ambient: true },
            refine: RefineSettings { threshold: 0.15, min_element_size: 0.004, max_rounds: 3 },
            renormalize: Renormalize::Auto,
        }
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
}

impl std::fmt::Display for Error {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Error::TooLarge(m) => write!(f, "too large: {m}"),
            Error::NonFinite(m) => write!(f, "non-finite value: {m}"),
            Error::Singular => write!(f, "the radiosity system is singular"),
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
    pub patch_pairs: u64,
    pub unoccluded_pairs: u64,
    pub form_factor_entries: usize,
    pub renormalized: bool,
    pub iterations: usize,
    pub error_estimate: f64,
    pub converged: bool,
    pub time_mesh_s: f64,
    pub time_form_factors_s: f64,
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
        let poly = self.mesh.triangle_polygons[triangle as usize][(face == Face::Back) as usize];
        if poly == u32::MAX {
            return None;
        }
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

/// One warning for each material whose kind pass one does not yet simulate (it is treated as
/// diffuse with its base colour).
pub fn unsupported_material_warnings(scene: &Scene) -> Vec<String> {
    let mut used = vec![false; scene.materials.len()];
    for s in &scene.surfaces {
        used[s.material as usize] = true;
    }
    scene
        .materials
        .iter()
        .zip(used)
        .filter(|(m, used)| *used && !matches!(m.kind, MaterialKind::Diffuse))
        .map(|(m, _)| format!("material '{}' is {}, which is not simulated yet; it is treated as diffuse with its base colour", m.name, m.kind.label()))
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
    let mut stats = Stats::default();
    let t = Instant::now();
    let mut mesh = Mesh::build(scene, settings.sizes);
    let entries = mesh.elements.len() as u64 * mesh.patches.len() as u64;
    if entries > MAX_FORM_FACTOR_ENTRIES {
        return Err(Error::TooLarge(format!(
            "{} elements x {} patches is more form factors than radray will hold; use a larger --element-size or --patch-size",
            mesh.elements.len(),
            mesh.patches.len()
        )));
    }
    stats.polygons = mesh.polygons.len();
    stats.merged_quads = mesh.merged_quads;
    stats.patches = mesh.patches.len();
    stats.time_mesh_s = secs(t.elapsed());

    let renormalize = match settings.renormalize {
        Renormalize::On => true,
        Renormalize::Off => false,
        Renormalize::Auto => settings.formfactor.method != formfactor::Method::Analytic && is_closed(scene),
    };
    stats.renormalized = renormalize;
    let tables = (settings.formfactor.method == formfactor::Method::Hemicube).then(|| HemicubeTables::new(settings.formfactor.hemicube_resolution));
    let counters = Counters::default();
    let mut rows_by_element: Vec<Row> = Vec::new();
    let mut form_factor_time = Duration::ZERO;
    let mut solve_time = Duration::ZERO;

    let mut leaves = mesh.leaves();
    let compute = |mesh: &Mesh, elements: &[u32], rows_by_element: &mut Vec<Row>, time: &mut Duration| {
        let t = Instant::now();
        let ctx = formfactor::Context { mesh, accel, settings: settings.formfactor, counters: &counters, hemicube: tables.as_ref() };
        progress.start("form factors", elements.len() as u64);
        let rows = formfactor::compute_rows(&ctx, elements, renormalize, progress);
        progress.finish();
        rows_by_element.resize(mesh.elements.len(), Row::new());
        for (&e, row) in elements.iter().zip(rows) {
            rows_by_element[e as usize] = row;
        }
        *time += t.elapsed();
    };
    compute(&mesh, &leaves, &mut rows_by_element, &mut form_factor_time);

    let t = Instant::now();
    let mut solution = System::new(&mesh, &leaves, &rows_by_element).solve(&settings.solve, None)?;
    stats.iterations += solution.iterations;
    solve_time += t.elapsed();

    for _round in 0..settings.refine.max_rounds {
        let system = System::new(&mesh, &leaves, &rows_by_element);
        // Refinement compares the converged solution without the ambient display term.
        let irradiance = system.irradiance(&solution.radiosity);
        let split = adaptive::select(&mesh, &leaves, &solution.radiosity, &irradiance, &settings.refine);
        if split.is_empty() {
            break;
        }
        stats.refinement_rounds += 1;
        stats.refined_elements += split.len();
        let mut parent_value = std::collections::HashMap::new();
        for (k, &e) in leaves.iter().enumerate() {
            parent_value.insert(e, solution.radiosity[k]);
        }
        let mut children = Vec::with_capacity(split.len() * 4);
        for &e in &split {
            let first = mesh.subdivide(scene, e);
            for c in first..first + 4 {
                children.push(c);
                parent_value.insert(c, parent_value[&e]);
            }
        }
        let entries = mesh.elements.len() as u64 * mesh.patches.len() as u64;
        if entries > MAX_FORM_FACTOR_ENTRIES {
            return Err(Error::TooLarge("refinement would exceed the form-factor memory limit; raise --min-element-size".into()));
        }
        compute(&mesh, &children, &mut rows_by_element, &mut form_factor_time);
        for &e in &split {
            rows_by_element[e as usize] = Row::new();
        }
        leaves = mesh.leaves();
        let start: Vec<DVec3> = leaves.iter().map(|e| parent_value[e]).collect();
        let t = Instant::now();
        let solve_settings = SolveSettings { ..settings.solve };
        solution = System::new(&mesh, &leaves, &rows_by_element).solve(&solve_settings, Some(&start))?;
        stats.iterations += solution.iterations;
        solve_time += t.elapsed();
    }

    let system = System::new(&mesh, &leaves, &rows_by_element);
    let irradiance = system.irradiance(&solution.radiosity);
    stats.elements = leaves.len();
    stats.rays = counters.rays();
    stats.patch_pairs = counters.pairs.load(std::sync::atomic::Ordering::Relaxed);
    stats.unoccluded_pairs = counters.unoccluded_pairs.load(std::sync::atomic::Ordering::Relaxed);
    stats.form_factor_entries = leaves.iter().map(|&e| rows_by_element[e as usize].len()).sum();
    stats.error_estimate = solution.error_estimate;
    stats.converged = solution.converged;
    stats.time_form_factors_s = secs(form_factor_time);
    stats.time_solve_s = secs(solve_time);

    let t = Instant::now();
    let corners_leaf = display::corner_values(&mesh, &leaves, &solution.radiosity);
    let n = mesh.elements.len();
    let mut radiosity = vec![Vec3::ZERO; n];
    let mut irr = vec![Vec3::ZERO; n];
    let mut corners = vec![[Vec3::ZERO; 4]; n];
    for (k, &e) in leaves.iter().enumerate() {
        radiosity[e as usize] = solution.radiosity[k].as_vec3();
        irr[e as usize] = irradiance[k].as_vec3();
        corners[e as usize] = corners_leaf[k];
    }
    stats.time_display_s = secs(t.elapsed());
    Ok(RadiositySolution { mesh, leaves, radiosity, irradiance: irr, corners, stats })
}

fn secs(d: Duration) -> f64 {
    d.as_secs_f64()
}
