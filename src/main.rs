//! The `radray` command line: parses arguments, runs the pipeline crates, reports and exits.
//!
//! Exit codes: 0 success; 1 for every user error (bad arguments included); 2 for an internal
//! error (a panic), with a request to report it.

/// `println!` that ignores a closed stdout (`radray info | head` must not panic on the broken
/// pipe).
macro_rules! out {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($arg)*);
    }};
}

mod checkpoint;
mod progress;
mod study;

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{bail, Context, Result};
use clap::{Args, Parser, Subcommand, ValueEnum};
use radray_radiosity::formfactor::Method;
use radray_radiosity::solve::Solver;
use radray_radiosity::{Renormalize, Settings};
use radray_scene::{Camera, Scene};

/// The Cornell box with a mirror and a glass sphere, rendered when no scene is given.
const DEFAULT_SCENE: &[u8] = include_bytes!("../scenes/cornell-mirror-glass.glb");

#[derive(Parser)]
#[command(name = "radray", version, about = "Two-pass global illumination: radiosity for diffuse interreflection, ray tracing for specular paths")]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Worker threads (default: all cores).
    #[arg(long, global = true)]
    threads: Option<usize>,
    /// Print only warnings and errors.
    #[arg(long, short, global = true)]
    quiet: bool,
}

#[derive(Subcommand)]
enum Command {
    /// Solve a scene and render the camera's view to an EXR file and a PNG preview.
    Render(RenderArgs),
    /// Solve a scene and write per-surface figures (JSON, or CSV if the name ends in .csv).
    Solve(SolveArgs),
    /// Compare two EXR images: mean ratio, RMSE, relative RMSE, max error, share of pixels off by
    /// more than 5%, FLIP, and a false-colour difference picture.
    Compare(CompareArgs),
    /// Measure what accuracy costs: render over the presets and a sweep of knobs, time each phase,
    /// measure the error against a reference; writes study.csv and study.svg.
    Study(StudyArgs),
    /// Describe a scene: meshes, triangles, materials, emitters, camera and what would be simulated.
    Info {
        /// The glTF scene (.gltf or .glb); the embedded Cornell box with a mirror and a glass sphere if omitted.
        scene: Option<PathBuf>,
    },
}

#[derive(Args)]
struct RenderArgs {
    /// The glTF scene (.gltf or .glb); the embedded Cornell box with a mirror and a glass sphere if omitted.
    scene: Option<PathBuf>,
    /// Output EXR file; a tone-mapped PNG preview is written beside it.
    #[arg(short, long, default_value = "radray.exr")]
    output: PathBuf,
    /// Image width in pixels.
    #[arg(long, default_value_t = 512)]
    width: usize,
    /// Image height in pixels (default: from the camera's aspect ratio).
    #[arg(long)]
    height: Option<usize>,
    /// Samples per pixel, rounded up to a square number; stratified, box filter [4 / 9 / 16].
    #[arg(long)]
    spp: Option<u32>,
    /// Display of the radiosity mesh: smooth (vertex interpolation) or none (constant elements).
    #[arg(long, value_enum, default_value_t = Interpolate::Smooth)]
    interpolate: Interpolate,
    /// Exposure multiplier applied to the PNG preview only.
    #[arg(long, default_value_t = 1.0)]
    exposure: f32,
    /// The camera to render, by its glTF node name (default: the first camera found).
    #[arg(long)]
    camera: Option<String>,
    /// Layers and AOVs to write, comma-separated, from: combined, radiosity, specular, raytrace,
    /// depth, normal, albedo, element [all; raytrace only where something is specular].
    /// Leaving out raytrace skips its separate render.
    #[arg(long, value_delimiter = ',', value_enum)]
    layers: Option<Vec<Layer>>,
    /// Specular bounces at most along a camera path [8].
    #[arg(long)]
    max_depth: Option<u32>,
    /// Rays of the frustum gathered where a camera path first leaves a specular surface
    /// (anti-aliased, smooth reflections) [2 / 4 / 8].
    #[arg(long)]
    frustum_rays: Option<u32>,
    /// Render a solution saved by `radray solve -o FILE` instead of solving (a new view of a
    /// solved scene; the scene file must be the one it was solved from).
    #[arg(long)]
    solution: Option<PathBuf>,
    #[command(flatten)]
    checkpoint: CheckpointOptions,
    #[command(flatten)]
    solve: SolveOptions,
}

#[derive(Args)]
struct CheckpointOptions {
    /// Save the solver's state to FILE now and then, and on Ctrl-C; if FILE exists, resume from
    /// it (with the same scene and options). It is removed when the solve completes.
    #[arg(long, value_name = "FILE")]
    checkpoint: Option<PathBuf>,
    /// Seconds between checkpoints.
    #[arg(long, default_value_t = 30.0)]
    checkpoint_interval: f64,
}

#[derive(Args)]
struct SolveArgs {
    /// The glTF scene (.gltf or .glb); the embedded Cornell box with a mirror and a glass sphere if omitted.
    scene: Option<PathBuf>,
    /// Where to write the per-surface report (.json or .csv); printed to stdout if neither this
    /// nor --output is given.
    #[arg(long)]
    report: Option<PathBuf>,
    /// Save the solution (view-independent) for `radray render --solution`.
    #[arg(short, long)]
    output: Option<PathBuf>,
    #[command(flatten)]
    checkpoint: CheckpointOptions,
    #[command(flatten)]
    solve: SolveOptions,
}

#[derive(Args)]
struct CompareArgs {
    /// The image to judge (an EXR file).
    test: PathBuf,
    /// The reference image (an EXR file).
    reference: PathBuf,
    /// The test image's layer (`layer.R/G/B`); an empty name reads plain `R/G/B`.
    #[arg(long, default_value = "combined")]
    layer: String,
    /// The reference's layer (default: plain `R/G/B` if it has them, else the same as --layer).
    #[arg(long)]
    reference_layer: Option<String>,
    /// Compare averages of blocks of this many pixels a side (so a reference's noise does not count).
    #[arg(long, default_value_t = 1)]
    block: usize,
    /// Write a false-colour difference picture here (.png); blue is none, red 10% of the mean.
    #[arg(long)]
    diff: Option<PathBuf>,
    /// Average the test image over blocks of this many pixels a side first (to compare a 512x512
    /// render with a 256x256 reference, say).
    #[arg(long, default_value_t = 1)]
    downsample: usize,
}

#[derive(Args)]
struct StudyArgs {
    /// The glTF scene; the embedded Cornell box with a mirror and a glass sphere if omitted.
    scene: Option<PathBuf>,
    /// The reference image (EXR, plain R/G/B or a `combined` layer); its size is the render size.
    #[arg(long)]
    reference: PathBuf,
    /// Output folder for study.csv and study.svg.
    #[arg(short, long, default_value = "study")]
    output: PathBuf,
    /// A path tracer's error-against-time curve (CSV with `seconds` and `relative_rmse`) to draw beside.
    #[arg(long)]
    peer: Option<PathBuf>,
    /// Only the configurations whose names contain one of these (comma-separated), e.g. `preset`.
    #[arg(long)]
    only: Option<String>,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Layer {
    Combined,
    Radiosity,
    Specular,
    Raytrace,
    Depth,
    Normal,
    Albedo,
    Element,
}

impl Layer {
    const ALL: [Layer; 8] = [Layer::Combined, Layer::Radiosity, Layer::Specular, Layer::Raytrace, Layer::Depth, Layer::Normal, Layer::Albedo, Layer::Element];

    fn name(&self) -> &'static str {
        match self {
            Layer::Combined => "combined",
            Layer::Radiosity => "radiosity",
            Layer::Specular => "specular",
            Layer::Raytrace => "raytrace",
            Layer::Depth => "depth",
            Layer::Normal => "normal",
            Layer::Albedo => "albedo",
            Layer::Element => "element",
        }
    }
}

#[derive(Clone, Copy, ValueEnum)]
enum Interpolate {
    Smooth,
    None,
}

#[derive(Clone, Copy, ValueEnum)]
enum FormFactors {
    Raycast,
    Hemicube,
    Analytic,
}

#[derive(Clone, Copy, ValueEnum)]
enum SolverArg {
    GaussSeidel,
    Progressive,
    Direct,
}

#[derive(Clone, Copy, ValueEnum)]
enum MirrorMethodArg {
    Image,
    Raycast,
}

#[derive(Clone, Copy, ValueEnum)]
enum RenormalizeArg {
    Auto,
    On,
    Off,
}

#[derive(Clone, Copy, ValueEnum)]
enum QualityArg {
    Draft,
    Medium,
    High,
}

/// Pass-one knobs. Sizes are fractions of the scene's bounding-box diagonal, so a scene drawn in
/// millimetres or kilometres meshes the same. Every knob left out takes the --quality preset's
/// value (draft / medium / high, listed in each option's help).
#[derive(Args)]
struct SolveOptions {
    /// Quality preset: every knob below not given takes its value from it.
    #[arg(long, value_enum, default_value_t = QualityArg::Medium)]
    quality: QualityArg,
    /// Patch size (shooting/gathering unit), relative to the scene's diagonal [0.2 / 0.1 / 0.07].
    #[arg(long)]
    patch_size: Option<f64>,
    /// Starting element size (receiving unit), relative to the diagonal [0.06 / 0.025 / 0.016].
    #[arg(long)]
    element_size: Option<f64>,
    /// Adaptive subdivision stops at this element size, relative to the diagonal [0.012 / 0.004 / 0.002].
    #[arg(long)]
    min_element_size: Option<f64>,
    /// Split an element whose radiosity or irradiance differs from a neighbour's by more than this
    /// fraction of the scene's mean; 0 turns adaptive subdivision off [0.3 / 0.15 / 0.08].
    #[arg(long)]
    refine_threshold: Option<f64>,
    /// Rounds of adaptive subdivision at most [1 / 3 / 4].
    #[arg(long)]
    refine_rounds: Option<u32>,
    /// Form-factor method [analytic].
    #[arg(long, value_enum)]
    form_factors: Option<FormFactors>,
    /// Receiver quadrature points per element along each axis [1 / 2 / 3].
    #[arg(long)]
    receiver_samples: Option<u32>,
    /// Source points per patch along each axis (ray casting's samples; visibility rays of the
    /// analytic method where a pair may be occluded) [2 / 2 / 3].
    #[arg(long)]
    source_samples: Option<u32>,
    /// Hemicube top-face resolution in pixels [32 / 64 / 128].
    #[arg(long)]
    hemicube_resolution: Option<u32>,
    /// Solver [gauss-seidel].
    #[arg(long, value_enum)]
    solver: Option<SolverArg>,
    /// Stop when the estimated remaining relative error is below this [1e-2 / 1e-3 / 1e-4].
    #[arg(long)]
    tolerance: Option<f64>,
    /// Sweeps (Gauss-Seidel) or shots per patch (progressive) at most [500].
    #[arg(long)]
    max_iterations: Option<usize>,
    /// Progressive solver: leave out the ambient term from the result.
    #[arg(long)]
    no_ambient: bool,
    /// Scale form-factor rows to sum to 1: auto does so for sampled methods in closed scenes [auto].
    #[arg(long, value_enum)]
    renormalize: Option<RenormalizeArg>,
    /// Treat translucent surfaces as opaque in pass one (to compare).
    #[arg(long)]
    no_translucency: bool,
    /// Let panes block light in pass one instead of passing T'(theta) (to compare).
    #[arg(long)]
    no_windows: bool,
    /// No mirror-image environments: planar mirrors and panes reflect nothing in pass one.
    #[arg(long)]
    no_mirror_images: bool,
    /// No ray-cast extended form factors: light through glass and off glossy or curved metal
    /// does not reach diffuse surfaces in pass one.
    #[arg(long)]
    no_ray_cast: bool,
    /// How planar mirrors reach diffuse surfaces in pass one: image (virtual patches) or
    /// raycast (extended form factors by ray casting, as for curved ones) [image].
    #[arg(long, value_enum)]
    mirror_method: Option<MirrorMethodArg>,
    /// Reflections at most in a mirror-image chain (mirrors seen in mirrors) [2].
    #[arg(long)]
    mirror_depth: Option<u32>,
    /// Ray-cast extended form-factor rays per receiver point per object [8 / 16 / 32].
    #[arg(long)]
    extended_rays: Option<u32>,
    /// Keep form factors in FILE and reuse them: they depend only on geometry, so a re-solve after
    /// changing only lights' emission or surfaces' diffuse colours skips computing them.
    #[arg(long, value_name = "FILE")]
    form_factor_cache: Option<PathBuf>,
}

impl SolveOptions {
    fn quality(&self) -> radray_radiosity::Quality {
        match self.quality {
            QualityArg::Draft => radray_radiosity::Quality::Draft,
            QualityArg::Medium => radray_radiosity::Quality::Medium,
            QualityArg::High => radray_radiosity::Quality::High,
        }
    }

    fn settings(&self) -> Result<Settings> {
        let mut s = Settings::preset(self.quality());
        s.sizes.patch = self.patch_size.unwrap_or(s.sizes.patch);
        s.sizes.element = self.element_size.unwrap_or(s.sizes.element);
        s.refine.min_element_size = self.min_element_size.unwrap_or(s.refine.min_element_size);
        s.refine.threshold = self.refine_threshold.unwrap_or(s.refine.threshold);
        s.refine.max_rounds = self.refine_rounds.unwrap_or(s.refine.max_rounds);
        if let Some(m) = self.form_factors {
            s.formfactor.method = match m {
                FormFactors::Raycast => Method::RayCast,
                FormFactors::Hemicube => Method::Hemicube,
                FormFactors::Analytic => Method::Analytic,
            };
        }
        s.formfactor.receiver_samples = self.receiver_samples.unwrap_or(s.formfactor.receiver_samples);
        s.formfactor.source_samples = self.source_samples.unwrap_or(s.formfactor.source_samples);
        s.formfactor.hemicube_resolution = self.hemicube_resolution.unwrap_or(s.formfactor.hemicube_resolution);
        if let Some(solver) = self.solver {
            s.solve.solver = match solver {
                SolverArg::GaussSeidel => Solver::GaussSeidel,
                SolverArg::Progressive => Solver::Progressive,
                SolverArg::Direct => Solver::Direct,
            };
        }
        s.solve.tolerance = self.tolerance.unwrap_or(s.solve.tolerance);
        s.solve.max_iterations = self.max_iterations.unwrap_or(s.solve.max_iterations);
        s.solve.ambient = !self.no_ambient;
        if let Some(r) = self.renormalize {
            s.renormalize = match r {
                RenormalizeArg::Auto => Renormalize::Auto,
                RenormalizeArg::On => Renormalize::On,
                RenormalizeArg::Off => Renormalize::Off,
            };
        }
        let x = &mut s.extended;
        x.translucency = !self.no_translucency;
        x.windows = !self.no_windows;
        x.mirror_images = !self.no_mirror_images;
        x.ray_cast = !self.no_ray_cast;
        if let Some(m) = self.mirror_method {
            x.mirror_method = match m {
                MirrorMethodArg::Image => radray_radiosity::extended::MirrorMethod::Image,
                MirrorMethodArg::Raycast => radray_radiosity::extended::MirrorMethod::RayCast,
            };
        }
        x.mirror_depth = self.mirror_depth.unwrap_or(x.mirror_depth);
        x.rays = self.extended_rays.unwrap_or(x.rays);
        if x.mirror_depth > 8 {
            bail!("--mirror-depth {} must be at most 8", x.mirror_depth);
        }
        if x.rays == 0 || x.rays > 4096 {
            bail!("--extended-rays {} must be between 1 and 4096", x.rays);
        }
        for (name, v) in [("--patch-size", s.sizes.patch), ("--element-size", s.sizes.element), ("--min-element-size", s.refine.min_element_size)] {
            if !(v.is_finite() && v > 0.0 && v <= 1.0) {
                bail!("{name} {v} must be in (0, 1] (a fraction of the scene's diagonal)");
            }
        }
        if !(s.solve.tolerance.is_finite() && s.solve.tolerance > 0.0) {
            bail!("--tolerance {} must be positive", s.solve.tolerance);
        }
        if !(s.refine.threshold.is_finite() && s.refine.threshold >= 0.0) {
            bail!("--refine-threshold {} must be zero or positive", s.refine.threshold);
        }
        for (name, v, max) in [("--receiver-samples", s.formfactor.receiver_samples, 64), ("--source-samples", s.formfactor.source_samples, 64), ("--hemicube-resolution", s.formfactor.hemicube_resolution, 4096)] {
            if v == 0 || v > max {
                bail!("{name} {v} must be between 1 and {max}");
            }
        }
        Ok(s)
    }
}

fn main() -> ExitCode {
    std::panic::set_hook(Box::new(|info| {
        eprintln!("radray: internal error: {info}");
        eprintln!("This is a bug in radray. Please report it with the command line and scene that caused it.");
    }));
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let code = if e.use_stderr() { 1 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    match std::panic::catch_unwind(|| run(cli)) {
        Ok(Ok(())) => ExitCode::SUCCESS,
        Ok(Err(e)) if e.downcast_ref::<Interrupted>().is_some() => {
            eprintln!("radray: {e}");
            ExitCode::from(130)
        }
        Ok(Err(e)) => {
            eprintln!("radray: error: {e:#}");
            ExitCode::from(1)
        }
        Err(_) => ExitCode::from(2),
    }
}

struct Log {
    quiet: bool,
}

impl Log {
    fn info(&self, msg: impl AsRef<str>) {
        if !self.quiet {
            eprintln!("{}", msg.as_ref());
        }
    }
    fn warn(&self, msg: impl AsRef<str>) {
        eprintln!("warning: {}", msg.as_ref());
    }
}

fn run(cli: Cli) -> Result<()> {
    if let Some(n) = cli.threads {
        rayon::ThreadPoolBuilder::new().num_threads(n.max(1)).build_global().context("cannot set up the thread pool")?;
    }
    let log = Log { quiet: cli.quiet };
    match cli.command {
        Command::Info { scene } => info(&load_scene(scene.as_deref(), &log, false)?),
        Command::Solve(args) => {
            let settings = args.solve.settings()?;
            let scene = load_scene(args.scene.as_deref(), &log, true)?;
            let (solution, _accel) = solve(&scene, &settings, args.solve.form_factor_cache.as_deref(), &args.checkpoint, &log)?;
            let report = radray_radiosity::report::Report::new(&scene, &solution);
            if let Some(path) = &args.output {
                radray_image::atomic_write(path, |tmp| std::fs::write(tmp, solution.to_bytes(&scene))).with_context(|| format!("cannot write {}", path.display()))?;
                log.info(format!("wrote the solution to {}", path.display()));
            }
            match &args.report {
                Some(path) => {
                    let text = if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("csv")) { report.to_csv() } else { report.to_json() };
                    write_text(path, &text)?;
                    log.info(format!("wrote {}", path.display()));
                }
                None if args.output.is_none() => out!("{}", report.to_json()),
                None => {}
            }
            Ok(())
        }
        Command::Render(args) => render(args, &log),
        Command::Compare(args) => compare(args),
        Command::Study(args) => run_study(args, &log),
    }
}

fn load_scene(path: Option<&Path>, log: &Log, warn: bool) -> Result<Scene> {
    let scene = match path {
        Some(p) => radray_scene::load(p)?,
        None => radray_scene::load_slice(DEFAULT_SCENE, "cornell-mirror-glass.glb (embedded default scene)", None)?,
    };
    if warn {
        for w in &scene.warnings {
            log.warn(w);
        }
        for w in radray_radiosity::unsupported_material_warnings(&scene) {
            log.warn(w);
        }
    }
    Ok(scene)
}

fn accel_for(scene: &Scene) -> radray_accel::Accel {
    let tris: Vec<[glam::Vec3; 3]> = scene.triangles.iter().map(|t| t.positions).collect();
    radray_accel::Accel::new(&tris)
}

/// Marks a solve stopped by Ctrl-C (or the test hook) with its state saved: exit code 130.
#[derive(Debug)]
struct Interrupted(String);

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Interrupted {}

fn solve(scene: &Scene, settings: &Settings, form_factor_cache: Option<&Path>, checkpoint: &CheckpointOptions, log: &Log) -> Result<(radray_radiosity::RadiositySolution, radray_accel::Accel)> {
    let t = Instant::now();
    let accel = accel_for(scene);
    log.info(format!("scene {}: {} triangles, {} surfaces; BVH built in {:.3} s", scene.source, scene.triangles.len(), scene.surfaces.len(), t.elapsed().as_secs_f64()));
    log.info(plan_text(scene, settings));
    let bar = progress::Bar::new(log.quiet);
    let control = checkpoint::FileControl::new(checkpoint.checkpoint.clone(), checkpoint.checkpoint_interval)?;
    let resume = match &checkpoint.checkpoint {
        Some(path) if path.exists() => {
            let bytes = std::fs::read(path).with_context(|| format!("cannot read the checkpoint {}", path.display()))?;
            let saved = radray_radiosity::persist::decode(&bytes).map_err(|e| anyhow::anyhow!("{}: cannot resume: {e}", path.display()))?;
            log.info(format!("resuming from the checkpoint {}", path.display()));
            Some(saved)
        }
        _ => None,
    };
    let cache_path = form_factor_cache;
    let mut cache = match cache_path {
        Some(path) if path.exists() => match std::fs::read(path).map_err(|e| e.to_string()).and_then(|b| radray_radiosity::persist::FormFactorCache::decode(&b).map_err(|e| e.to_string())) {
            Ok(c) => Some(c),
            Err(e) => {
                log.warn(format!("{}: {e}; the form factors are computed afresh", path.display()));
                Some(radray_radiosity::persist::FormFactorCache::default())
            }
        },
        Some(_) => Some(radray_radiosity::persist::FormFactorCache::default()),
        None => None,
    };
    let solution = match radray_radiosity::solve_with(scene, &accel, settings, &bar, &control, resume, cache.as_mut()) {
        Ok(s) => s,
        Err(radray_radiosity::Error::Interrupted) => {
            control.finish_error()?;
            let msg = match &checkpoint.checkpoint {
                Some(p) => format!("interrupted; the solver's state is in {} (run the same command to resume)", p.display()),
                None => "interrupted".to_string(),
            };
            return Err(Interrupted(msg).into());
        }
        Err(radray_radiosity::Error::BadFile(m)) => bail!("{}: cannot resume: {m}", checkpoint.checkpoint.as_deref().unwrap_or(Path::new("checkpoint")).display()),
        Err(e) => return Err(e.into()),
    };
    control.finish_error()?;
    if let Some(path) = &checkpoint.checkpoint {
        let _ = std::fs::remove_file(path);
    }
    if let (Some(path), Some(c)) = (cache_path, &cache) {
        log.info(format!("form-factor cache {}: {} rows reused, {} computed", path.display(), c.hits, c.misses));
        radray_image::atomic_write(path, |tmp| std::fs::write(tmp, c.encode())).with_context(|| format!("cannot write {}", path.display()))?;
    }
    let s = &solution.stats;
    log.info(format!(
        "pass one: {} polygons ({} merged quads), {} patches, {} elements after {} refinement round(s); {} form factors, {} extended, {:.1} M visibility rays ({} of {} patch pairs unoccluded)",
        s.polygons, s.merged_quads, s.patches, s.elements, s.refinement_rounds, s.form_factor_entries, s.extended_entries, s.rays as f64 / 1e6, s.unoccluded_pairs, s.patch_pairs
    ));
    log.info(format!(
        "solver {}: {} iterations, estimated error {:.2e} ({}){}",
        settings.solve.solver.label(),
        s.iterations,
        s.error_estimate,
        if s.converged { "converged" } else { "NOT converged: raise --max-iterations" },
        if s.renormalized { ", form-factor rows renormalised (closed scene)" } else { "" }
    ));
    if !s.converged {
        log.warn(format!("the solver stopped at --max-iterations before reaching --tolerance {}", settings.solve.tolerance));
    }
    if !s.plan.is_empty() && (s.window_pairs + s.virtual_pairs + s.ray_cast_paths) > 0 {
        log.info(format!(
            "extended: {} window pairs (visibility through panes), {} virtual patches seen through mirrors ({:.1} M unfolded rays), {:.1} M ray-cast paths",
            s.window_pairs,
            s.virtual_pairs,
            s.image_rays as f64 / 1e6,
            s.ray_cast_paths as f64 / 1e6
        ));
    }
    log.info(format!("times: mesh {:.3} s, form factors {:.3} s, extended {:.3} s, solve {:.3} s, display {:.3} s", s.time_mesh_s, s.time_form_factors_s, s.time_extended_s, s.time_solve_s, s.time_display_s));
    Ok((solution, accel))
}

/// What will be simulated and why, as printed by `info` and every solve: one line per effect.
fn plan_text(scene: &Scene, settings: &Settings) -> String {
    let mesh = radray_radiosity::mesh::Mesh::build(scene, settings.sizes);
    let plan = radray_radiosity::extended::Plan::new(scene, &mesh, &settings.extended);
    let mut lines: Vec<String> = plan.lines.iter().map(|l| format!("  {l}")).collect();
    if settings.formfactor.method == Method::Hemicube && plan.has_windows() {
        lines.push("  note: the hemicube sees panes as opaque; use --form-factors analytic or raycast for light through windows".into());
    }
    lines.push(format!(
        "  form factors {} ({}), solver {}, elements {} of the diagonal (patches {}), adaptive subdivision {}",
        settings.formfactor.method.label(),
        match settings.formfactor.method {
            Method::Analytic => "contour integral, ray-sampled visibility where a shaft is occluded".to_string(),
            Method::RayCast => format!("{0}x{0} receiver and {1}x{1} source points", settings.formfactor.receiver_samples, settings.formfactor.source_samples),
            Method::Hemicube => format!("resolution {}, {} rotated hemicubes per element", settings.formfactor.hemicube_resolution, settings.formfactor.receiver_samples.pow(2)),
        },
        settings.solve.solver.label(),
        settings.sizes.element,
        settings.sizes.patch,
        if settings.refine.threshold > 0.0 { format!("to {} at threshold {}", settings.refine.min_element_size, settings.refine.threshold) } else { "off".to_string() },
    ));
    lines.push(if scene.has_specular() {
        "  pass two: Whitted ray tracing from the camera through the specular surfaces".to_string()
    } else {
        "  pass two: camera rays read the radiosity; nothing specular to trace".to_string()
    });
    format!("plan:\n{}", lines.join("\n"))
}

fn info(scene: &Scene) -> Result<()> {
    out!("scene: {}", scene.source);
    let (min, max) = scene.bounds();
    out!("bounds: {:?} to {:?} (diagonal {:.4} m)", min.to_array(), max.to_array(), scene.diagonal());
    out!("surfaces: {}, triangles: {}", scene.surfaces.len(), scene.triangles.len());
    let mut counts = std::collections::BTreeMap::new();
    for s in &scene.surfaces {
        *counts.entry(scene.materials[s.material as usize].kind.label()).or_insert(0) += 1;
    }
    out!("surfaces by material kind: {}", counts.iter().map(|(k, v)| format!("{k} {v}")).collect::<Vec<_>>().join(", "));
    for m in &scene.materials {
        out!(
            "  material '{}': {}, base colour {:?}{}{}",
            m.name,
            m.kind.label(),
            m.base_color.to_array(),
            if m.is_emitter() { format!(", emits radiance {:?}", m.emission.to_array()) } else { String::new() },
            if m.double_sided { ", double-sided" } else { "" }
        );
    }
    let emitters: Vec<&str> = scene.surfaces.iter().filter(|s| scene.materials[s.material as usize].is_emitter()).map(|s| s.name.as_str()).collect();
    out!("emitters: {}", if emitters.is_empty() { "none (the scene renders black)".to_string() } else { emitters.join(", ") });
    match scene.cameras.first() {
        Some(c) => out!("camera: '{}' at {:?} looking {:?}, yfov {:.2} deg", c.name, c.position.to_array(), c.forward.to_array(), c.yfov.to_degrees()),
        None => out!("camera: none (the view frames the bounding box)"),
    }
    out!("closed enclosure: {}", if radray_radiosity::is_closed(scene) { "yes" } else { "no" });
    out!("{}", plan_text(scene, &Settings::default()));
    for w in scene.warnings.iter().cloned().chain(radray_radiosity::unsupported_material_warnings(scene)) {
        out!("warning: {w}");
    }
    Ok(())
}

fn render(args: RenderArgs, log: &Log) -> Result<()> {
    let settings = args.solve.settings()?;
    if args.width == 0 || args.width > 16384 || args.height.is_some_and(|h| h == 0 || h > 16384) {
        bail!("image size must be between 1 and 16384 pixels a side");
    }
    let preset = radray_trace::RenderSettings::preset(args.solve.quality());
    let spp = args.spp.unwrap_or(preset.samples * preset.samples);
    if spp == 0 || spp > 65536 {
        bail!("--spp {spp} must be between 1 and 65536");
    }
    check_output(&args.output, "exr")?;
    let scene = load_scene(args.scene.as_deref(), log, true)?;
    let camera = match (&args.camera, scene.cameras.first()) {
        (Some(name), _) => match scene.cameras.iter().find(|c| &c.name == name) {
            Some(c) => c.clone(),
            None => {
                let names: Vec<&str> = scene.cameras.iter().map(|c| c.name.as_str()).collect();
                bail!("{}: no camera named '{name}' (cameras: {})", scene.source, if names.is_empty() { "none".to_string() } else { names.join(", ") });
            }
        },
        (None, Some(c)) => c.clone(),
        (None, None) => {
            let (min, max) = scene.bounds();
            log.warn("the scene has no camera; the view frames its bounding box from +Z");
            Camera::framing(min, max)
        }
    };
    let height = match (args.height, camera.aspect_ratio) {
        (None, Some(a)) => ((args.width as f32 / a).round() as usize).max(1),
        (None, None) => args.width,
        (Some(h), Some(a)) => {
            let wanted = ((args.width as f32 / a).round() as usize).max(1);
            if wanted != h {
                log.warn(format!("the camera's aspect ratio {a} wins over {}x{h}: rendering {}x{wanted}", args.width, args.width));
            }
            wanted
        }
        (Some(h), None) => h,
    };
    let (solution, accel) = match &args.solution {
        Some(path) => {
            let bytes = std::fs::read(path).with_context(|| format!("cannot read the solution {}", path.display()))?;
            let solution = radray_radiosity::RadiositySolution::from_bytes(&scene, &bytes).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
            log.info(format!("rendering the saved solution {} ({} elements), without solving", path.display(), solution.leaves.len()));
            (solution, accel_for(&scene))
        }
        None => solve(&scene, &settings, args.solve.form_factor_cache.as_deref(), &args.checkpoint, log)?,
    };
    let t = Instant::now();
    let view = radray_trace::View::new(&camera, args.width, height);
    let samples = (spp as f64).sqrt().ceil() as u32;
    // By default every layer, but no ray tracing where nothing is specular: the raytrace
    // layer is then left out unless asked for by name.
    let specular = scene.has_specular();
    let layers: Vec<Layer> = args.layers.clone().unwrap_or_else(|| Layer::ALL.iter().copied().filter(|l| specular || *l != Layer::Raytrace).collect());
    if args.layers.is_none() && !specular {
        log.info("layers: raytrace left out (nothing specular to trace; --layers combined,raytrace,... asks for it)");
    }
    let render_settings = radray_trace::RenderSettings {
        samples,
        edge_samples: (samples * 4).max(16),
        smooth: matches!(args.interpolate, Interpolate::Smooth),
        max_depth: args.max_depth.unwrap_or(preset.max_depth),
        frustum_rays: args.frustum_rays.unwrap_or(preset.frustum_rays),
        raytrace: layers.contains(&Layer::Raytrace),
        ..preset
    };
    if render_settings.frustum_rays == 0 || render_settings.frustum_rays > 256 {
        bail!("--frustum-rays {} must be between 1 and 256", render_settings.frustum_rays);
    }
    if render_settings.max_depth > 64 {
        bail!("--max-depth {} must be at most 64", render_settings.max_depth);
    }
    log.info(if specular {
        format!("pass two: Whitted ray tracing of the specular surfaces, depth {}, {} frustum ray(s) at the first specular bounce", render_settings.max_depth, render_settings.frustum_rays)
    } else {
        "pass two: camera rays read the radiosity only (no specular surface to trace)".to_string()
    });
    let bar = progress::Bar::new(log.quiet);
    let frame = radray_trace::render(&scene, &accel, &solution, &view, &render_settings, &bar);
    let corners = if frame.corner_pixels() > 0 { format!(" ({:.0}% of pixels from shared corners: plain surface across the pixel)", 100.0 * frame.corner_pixels() as f64 / (args.width * height) as f64) } else { String::new() };
    log.info(format!("render: {}x{} at {} spp in {:.3} s{corners}", args.width, height, samples * samples, t.elapsed().as_secs_f64()));
    write_frame(&args.output, &frame, &layers, args.exposure)?;
    let names: Vec<&str> = layers.iter().map(Layer::name).collect();
    log.info(format!("wrote {} (layers {}) with PNG previews beside it", args.output.display(), names.join(", ")));
    Ok(())
}

/// The EXR of the chosen layers, a PNG per colour layer (`NAME.png` for combined,
/// `NAME.LAYER.png` for the others) and, where all three are there, the side-by-side sheet
/// `NAME.sheet.png` of radiosity | raytrace | combined.
fn write_frame(output: &Path, frame: &radray_trace::Frame, layers: &[Layer], exposure: f32) -> Result<()> {
    use radray_image::exr_io::Channels;
    let mut channels = Vec::new();
    let mut colour: Vec<(Layer, &radray_image::Image)> = Vec::new();
    for &layer in layers {
        let image = match layer {
            Layer::Combined => Some(&frame.combined),
            Layer::Radiosity => Some(&frame.radiosity),
            Layer::Specular => Some(&frame.specular),
            Layer::Raytrace => frame.raytrace.as_ref(),
            _ => None,
        };
        match (layer, image) {
            (_, Some(image)) => {
                channels.push(Channels::Rgb(layer.name(), image));
                colour.push((layer, image));
            }
            (Layer::Depth, _) => channels.push(Channels::Single("depth.Z", &frame.depth)),
            (Layer::Normal, _) => channels.push(Channels::Xyz("normal", &frame.normal)),
            (Layer::Albedo, _) => channels.push(Channels::Rgb("albedo", &frame.albedo)),
            (Layer::Element, _) => channels.push(Channels::Single("element.id", &frame.element)),
            _ => {}
        }
    }
    radray_image::exr_io::write(output, frame.width, frame.height, &channels)?;
    for (layer, image) in &colour {
        let png = if *layer == Layer::Combined { output.with_extension("png") } else { output.with_extension(format!("{}.png", layer.name())) };
        radray_image::png::write(&png, image, exposure).with_context(|| format!("cannot write {}", png.display()))?;
    }
    let find = |l: Layer| colour.iter().find(|(k, _)| *k == l).map(|(_, i)| *i);
    if let (Some(r), Some(t), Some(c)) = (find(Layer::Radiosity), find(Layer::Raytrace), find(Layer::Combined)) {
        let sheet = output.with_extension("sheet.png");
        let picture = radray_image::png::side_by_side(&[r, t, c]);
        radray_image::png::write(&sheet, &picture, exposure).with_context(|| format!("cannot write {}", sheet.display()))?;
    }
    Ok(())
}

fn run_study(args: StudyArgs, log: &Log) -> Result<()> {
    let scene = load_scene(args.scene.as_deref(), log, true)?;
    let reference = match radray_image::exr_io::read_layer(&args.reference, "") {
        Ok(r) => r,
        Err(_) => radray_image::exr_io::read_layer(&args.reference, "combined")?,
    };
    let peer = args.peer.as_deref().map(study::read_peer).transpose()?;
    std::fs::create_dir_all(&args.output).with_context(|| format!("cannot create {}", args.output.display()))?;
    let filters: Vec<String> = args.only.map(|o| o.split(',').map(|s| s.trim().to_string()).collect()).unwrap_or_default();
    let configs: Vec<study::Config> = study::configurations().into_iter().filter(|c| filters.is_empty() || filters.iter().any(|f| c.name.contains(f.as_str()))).collect();
    if configs.is_empty() {
        bail!("--only matches no configuration");
    }
    let mut rows = Vec::new();
    for c in &configs {
        let m = study::measure(&scene, &reference, c)?;
        log.info(format!("{:<24} {:>8.3} s  relative RMSE {:.4} (per pixel {:.4})  mean {:.4}  emitters {:.4}  FLIP {:.4}", m.name, m.seconds_total, m.relative_rmse, m.relative_rmse_pixel, m.mean_error, m.emitter_error, m.flip));
        rows.push(m);
    }
    let csv = args.output.join("study.csv");
    write_text(&csv, &study::to_csv(&rows))?;
    let svg = args.output.join("study.svg");
    let title = format!("{}: error against time", scene.source);
    let text = study::plot(&rows, peer.as_ref().map(|p| ("Mitsuba 3 path tracer", p.as_slice())), &title)?;
    write_text(&svg, &text)?;
    log.info(format!("wrote {} and {}", csv.display(), svg.display()));
    Ok(())
}

fn compare(args: CompareArgs) -> Result<()> {
    use radray_image::exr_io::{read_channels, read_layer};
    if args.block == 0 {
        bail!("--block must be at least 1");
    }
    if args.downsample == 0 {
        bail!("--downsample must be at least 1");
    }
    let test = read_layer(&args.test, &args.layer)?.downsample(args.downsample);
    let ref_layer = match &args.reference_layer {
        Some(l) => l.clone(),
        None => {
            let (_, _, channels) = read_channels(&args.reference)?;
            if channels.iter().any(|(n, _)| n == "R") { String::new() } else { args.layer.clone() }
        }
    };
    let reference = read_layer(&args.reference, &ref_layer)?;
    if (test.width, test.height) != (reference.width, reference.height) {
        bail!("{} is {}x{} but {} is {}x{}", args.test.display(), test.width, test.height, args.reference.display(), reference.width, reference.height);
    }
    let c = radray_image::metrics::compare(&test, &reference, args.block, None).map_err(anyhow::Error::msg)?;
    let flip = radray_image::metrics::flip_mean(&test, &reference, 1.0).map_err(anyhow::Error::msg)?;
    out!("compared {} against {} ({}x{}, {}x{} blocks: {})", args.test.display(), args.reference.display(), test.width, test.height, args.block, args.block, c.compared);
    out!("mean ratio (R G B):     {:.4} {:.4} {:.4}", c.mean_ratio.x, c.mean_ratio.y, c.mean_ratio.z);
    out!("RMSE (R G B):           {:.5} {:.5} {:.5}", c.rmse.x, c.rmse.y, c.rmse.z);
    out!("relative RMSE (R G B):  {:.4} {:.4} {:.4}", c.relative_rmse.x, c.relative_rmse.y, c.relative_rmse.z);
    out!("relative RMSE (all):    {:.4}", c.relative_rmse_all);
    out!("max abs error:          {:.5}", c.max_abs_error);
    out!("values off by > 5%:     {:.2}%", c.fraction_over_5_percent * 100.0);
    out!("mean LDR-FLIP:          {flip:.4}");
    out!("pixels differing:       {} of {} (bit for bit)", c.differing_pixels, test.pixels.len());
    if let Some(path) = &args.diff {
        let mean = reference.mean().dot(glam::Vec3::new(0.2126, 0.7152, 0.0722));
        let picture = radray_image::metrics::difference_image(&test, &reference, 0.1 * mean.max(1e-12));
        radray_image::png::write(path, &picture, 1.0).with_context(|| format!("cannot write {}", path.display()))?;
        out!("difference picture:     {}", path.display());
    }
    Ok(())
}

/// Refuses an output path whose folder does not exist or whose extension is wrong, before any work.
fn check_output(path: &Path, ext: &str) -> Result<()> {
    if !path.extension().is_some_and(|e| e.eq_ignore_ascii_case(ext)) {
        bail!("output {} must end in .{ext}", path.display());
    }
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    if !dir.is_dir() {
        bail!("output folder {} does not exist", dir.display());
    }
    Ok(())
}

fn write_text(path: &Path, text: &str) -> Result<()> {
    radray_image::atomic_write(path, |tmp| std::fs::write(tmp, text)).with_context(|| format!("cannot write {}", path.display()))
}
