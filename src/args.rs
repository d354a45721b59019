//! The command line's arguments (clap derive) and how they become settings. Every knob a
//! quality preset sets shows the presets' values in its `--help`, read from the presets
//! themselves ([`KNOBS`]), and a test holds the README's preset table to the same values.

use std::path::PathBuf;

use anyhow::Result;
use clap::{Args, ValueEnum};
use radray_radiosity::extended::{CausticMethod, MirrorMethod};
use radray_radiosity::formfactor::Method;
use radray_radiosity::solve::Solver;
use radray_radiosity::{HierarchyMode, Quality, Renormalize, Settings};
use radray_trace::RenderSettings;

/// A knob that every quality preset sets: its option and its value in a preset, as text.
pub struct Knob {
    pub flag: &'static str,
    pub value: fn(Quality) -> String,
}

/// Every preset knob, in the README table's order.
pub const KNOBS: &[Knob] = &[
    Knob { flag: "--patch-size", value: |q| Settings::preset(q).sizes.patch.to_string() },
    Knob { flag: "--element-size", value: |q| Settings::preset(q).sizes.element.to_string() },
    Knob { flag: "--min-element-size", value: |q| Settings::preset(q).refine.min_element_size.to_string() },
    Knob { flag: "--refine-threshold", value: |q| Settings::preset(q).refine.threshold.to_string() },
    Knob { flag: "--refine-rounds", value: |q| Settings::preset(q).refine.max_rounds.to_string() },
    Knob { flag: "--receiver-samples", value: |q| Settings::preset(q).formfactor.receiver_samples.to_string() },
    Knob { flag: "--source-samples", value: |q| Settings::preset(q).formfactor.source_samples.to_string() },
    Knob { flag: "--hemicube-resolution", value: |q| Settings::preset(q).formfactor.hemicube_resolution.to_string() },
    Knob { flag: "--tolerance", value: |q| format!("{:e}", Settings::preset(q).solve.tolerance) },
    Knob { flag: "--extended-rays", value: |q| Settings::preset(q).extended.rays.to_string() },
    Knob { flag: "--photons", value: |q| Settings::preset(q).extended.photons.to_string() },
    Knob { flag: "--link-threshold", value: |q| format!("{:e}", Settings::preset(q).hierarchy.link_threshold) },
    Knob { flag: "--link-rays", value: |q| Settings::preset(q).hierarchy.visibility_rays.to_string() },
    Knob { flag: "--spp", value: |q| RenderSettings::preset(q).samples.pow(2).to_string() },
    Knob { flag: "--frustum-rays", value: |q| RenderSettings::preset(q).frustum_rays.to_string() },
    Knob { flag: "--direct-rays", value: |q| RenderSettings::preset(q).direct_rays.to_string() },
];

/// `text` followed by the presets' values of `flag`, `[draft / medium / high]`.
fn preset_help(text: &str, flag: &str) -> String {
    let knob = KNOBS.iter().find(|k| k.flag == flag).expect("a preset knob");
    let values: Vec<String> = Quality::ALL.iter().map(|&q| (knob.value)(q)).collect();
    format!("{text} [{}]", values.join(" / "))
}

/// How the scene file is read.
#[derive(Args, Clone, Copy)]
pub struct InputOptions {
    /// The units of the file's punctual lights: `file` takes them as glTF says (a candela is
    /// 1 W/sr, as a nit of emission is 1 W/(sr m^2)); Blender's glTF exporter converts lamps by
    /// its "Lighting Mode" (and not emissive surfaces), so read its files with the mode they
    /// were exported in: `blender-standard` (its default: 683 lm per W), `blender-unitless`,
    /// `blender-raw`.
    #[arg(long, value_enum, default_value_t = LightUnitsArg::File)]
    pub light_units: LightUnitsArg,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum LightUnitsArg {
    File,
    BlenderStandard,
    BlenderUnitless,
    BlenderRaw,
}

impl LightUnitsArg {
    pub fn units(self) -> radray_scene::LightUnits {
        use radray_scene::LightUnits as U;
        match self {
            LightUnitsArg::File => U::File,
            LightUnitsArg::BlenderStandard => U::BlenderStandard,
            LightUnitsArg::BlenderUnitless => U::BlenderUnitless,
            LightUnitsArg::BlenderRaw => U::BlenderRaw,
        }
    }
}

#[derive(Args)]
pub struct RenderArgs {
    /// The glTF scene (.gltf or .glb); the embedded Cornell box with a mirror and a glass sphere if omitted.
    pub scene: Option<PathBuf>,
    #[command(flatten)]
    pub input: InputOptions,
    /// Output EXR file; a tone-mapped PNG preview is written beside it.
    #[arg(short, long, default_value = "radray.exr")]
    pub output: PathBuf,
    /// Image width in pixels.
    #[arg(long, default_value_t = 512)]
    pub width: usize,
    /// Image height in pixels (default: from the camera's aspect ratio).
    #[arg(long)]
    pub height: Option<usize>,
    #[arg(long, help = preset_help("Samples per pixel, rounded up to a square number; stratified, box filter", "--spp"))]
    pub spp: Option<u32>,
    /// Display of the radiosity mesh: smooth (vertex interpolation) or none (constant elements).
    #[arg(long, value_enum, default_value_t = Interpolate::Smooth)]
    pub interpolate: Interpolate,
    /// Exposure multiplier applied to the PNG preview only.
    #[arg(long, default_value_t = 1.0)]
    pub exposure: f32,
    /// The camera to render, by its glTF node name (default: the first camera found).
    #[arg(long)]
    pub camera: Option<String>,
    /// Layers and AOVs to write, comma-separated, from: combined, radiosity, direct, specular,
    /// raytrace, depth, normal, albedo, element [all; direct only with the final gather, raytrace
    /// only where something is specular].
    /// Leaving out raytrace skips its separate render.
    #[arg(long, value_delimiter = ',', value_enum)]
    pub layers: Option<Vec<Layer>>,
    /// EXR compression: zip and piz are lossless; dwaa is lossy on every channel named R, G, B
    /// or Y (OpenEXR's rule: normal.Y too; depth and element ids stay exact); none is fastest to read.
    #[arg(long, value_enum, default_value_t = ExrCompression::Zip)]
    pub exr_compression: ExrCompression,
    /// Colour channels (the beauty, colour layers, albedo) as 16-bit half floats; depth,
    /// normals and element ids stay 32-bit.
    #[arg(long)]
    pub half: bool,
    /// Specular bounces at most along a camera path [8].
    #[arg(long)]
    pub max_depth: Option<u32>,
    #[arg(long, help = preset_help("Rays of the frustum gathered where a camera path first leaves a specular surface (anti-aliased, smooth reflections)", "--frustum-rays"))]
    pub frustum_rays: Option<u32>,
    /// Final gather of direct light per pixel: shadow rays to the emitters at every diffuse hit,
    /// added to pass one's indirect light, for shadows finer than the elements; off shows pass
    /// one's radiosity alone.
    #[arg(long, value_enum, default_value_t = FinalGather::On)]
    pub final_gather: FinalGather,
    #[arg(long, help = preset_help("Shadow rays per diffuse hit in the final gather", "--direct-rays"))]
    pub direct_rays: Option<u32>,
    /// Render a solution saved by `radray solve -o FILE` instead of solving (a new view of a
    /// solved scene; the scene file must be the one it was solved from).
    #[arg(long)]
    pub solution: Option<PathBuf>,
    /// Render the walk-through along the camera's glTF animation at this many frames a second
    /// (frame k at the animation's start + k / fps) [24 where --frames or --frame is given].
    #[arg(long)]
    pub fps: Option<f64>,
    /// The walk-through's frames A..B, both included (0..119 is 120 frames), or one frame N
    /// [every frame of the animation]. The output name needs a frame placeholder, a run of #
    /// (-o frames/walk.####.exr).
    #[arg(long, value_name = "A..B")]
    pub frames: Option<crate::farm::FrameRange>,
    /// Render one frame of the walk-through: its number, or `auto` for a batch array task's
    /// index counted from the first of --frames (SLURM_ARRAY_TASK_ID minus
    /// SLURM_ARRAY_TASK_MIN, JOB_COMPLETION_INDEX or AWS_BATCH_JOB_ARRAY_INDEX).
    #[arg(long, value_name = "N|auto")]
    pub frame: Option<crate::farm::Index>,
    /// Render one horizontal band of the frame, band I (from 0) of N, into NAME.tile-I-of-N.exr
    /// (its data window is the band; no PNG); `auto/N` takes I from the batch array task's
    /// index as --frame auto does. `radray merge NAME.exr` puts the bands together.
    #[arg(long, value_name = "I/N")]
    pub tile: Option<crate::farm::TileSpec>,
    /// Render only the frames (or bands) whose EXR is missing, or was made from another scene,
    /// solution or settings (its fingerprint differs); the rest are left as they are.
    #[arg(long)]
    pub skip_existing: bool,
    /// Do not encode a walk-through's PNG frames into NAME.mp4 (done where ffmpeg is installed).
    #[arg(long)]
    pub no_video: bool,
    #[command(flatten)]
    pub checkpoint: CheckpointOptions,
    #[command(flatten)]
    pub solve: SolveOptions,
}

#[derive(Args)]
pub struct MergeArgs {
    /// The frame to assemble, NAME.exr: its bands NAME.tile-I-of-N.exr are found beside it
    /// unless given.
    pub output: PathBuf,
    /// The band files, in any order (default: every NAME.tile-I-of-N.exr beside NAME.exr).
    pub bands: Vec<PathBuf>,
    /// Exposure of the PNG previews [the one the bands were rendered with].
    #[arg(long)]
    pub exposure: Option<f32>,
    /// Remove the band files once the frame is written.
    #[arg(long)]
    pub remove_bands: bool,
}

#[derive(Args)]
pub struct CheckpointOptions {
    /// Save the solver's state to FILE now and then, and at SIGINT or SIGTERM; if FILE exists,
    /// resume from it (with the same scene and options). Once solved it holds the finished
    /// solve, and it is removed when the run's outputs are written.
    #[arg(long, value_name = "FILE")]
    pub checkpoint: Option<PathBuf>,
    /// Seconds between checkpoints.
    #[arg(long, default_value_t = 30.0)]
    pub checkpoint_interval: f64,
}

#[derive(Args)]
pub struct SolveArgs {
    /// The glTF scene (.gltf or .glb); the embedded Cornell box with a mirror and a glass sphere if omitted.
    pub scene: Option<PathBuf>,
    #[command(flatten)]
    pub input: InputOptions,
    /// Where to write the per-surface report (.json or .csv); printed to stdout if neither this
    /// nor --output is given.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Save the solution (view-independent) for `radray render --solution`.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    #[command(flatten)]
    pub checkpoint: CheckpointOptions,
    #[command(flatten)]
    pub solve: SolveOptions,
}

#[derive(Args)]
pub struct CompareArgs {
    /// The image to judge (an EXR file).
    pub test: PathBuf,
    /// The reference image (an EXR file).
    pub reference: PathBuf,
    /// The test image's layer (`layer.R/G/B`); an empty name reads plain `R/G/B`.
    #[arg(long, default_value = "combined")]
    pub layer: String,
    /// The reference's layer (default: plain `R/G/B` if it has them, else the same as --layer).
    #[arg(long)]
    pub reference_layer: Option<String>,
    /// Compare averages of blocks of this many pixels a side (so a reference's noise does not count).
    #[arg(long, default_value_t = 1)]
    pub block: usize,
    /// Write a false-colour difference picture here (.png); blue is none, red 10% of the mean.
    #[arg(long)]
    pub diff: Option<PathBuf>,
    /// Average the test image over blocks of this many pixels a side first (to compare a 512x512
    /// render with a 256x256 reference, say).
    #[arg(long, default_value_t = 1)]
    pub downsample: usize,
}

#[derive(Args)]
pub struct StudyArgs {
    /// The glTF scene; the embedded Cornell box with a mirror and a glass sphere if omitted.
    pub scene: Option<PathBuf>,
    #[command(flatten)]
    pub input: InputOptions,
    /// The reference image (EXR, plain R/G/B or a `combined` layer); its size is the render size.
    #[arg(long)]
    pub reference: PathBuf,
    /// Output folder for study.csv and study.svg.
    #[arg(short, long, default_value = "study")]
    pub output: PathBuf,
    /// A path tracer's error-against-time curve (CSV with `seconds` and `relative_rmse`) to draw beside.
    #[arg(long)]
    pub peer: Option<PathBuf>,
    /// Only the configurations whose names contain one of these (comma-separated), e.g. `preset`.
    #[arg(long)]
    pub only: Option<String>,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Layer {
    Combined,
    Radiosity,
    Direct,
    Specular,
    Raytrace,
    Depth,
    Normal,
    Albedo,
    Element,
}

impl Layer {
    /// The colour layers, each previewed as a PNG (`NAME.png` for combined, `NAME.LAYER.png`).
    pub const PREVIEWED: [Layer; 5] = [Layer::Combined, Layer::Radiosity, Layer::Direct, Layer::Specular, Layer::Raytrace];

    pub const ALL: [Layer; 9] = [Layer::Combined, Layer::Radiosity, Layer::Direct, Layer::Specular, Layer::Raytrace, Layer::Depth, Layer::Normal, Layer::Albedo, Layer::Element];

    pub fn name(&self) -> &'static str {
        match self {
            Layer::Combined => "combined",
            Layer::Radiosity => "radiosity",
            Layer::Direct => "direct",
            Layer::Specular => "specular",
            Layer::Raytrace => "raytrace",
            Layer::Depth => "depth",
            Layer::Normal => "normal",
            Layer::Albedo => "albedo",
            Layer::Element => "element",
        }
    }
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ExrCompression {
    Zip,
    Piz,
    Dwaa,
    None,
}

impl ExrCompression {
    pub fn codec(self) -> radray_image::exr_io::Compression {
        use radray_image::exr_io::Compression;
        match self {
            ExrCompression::Zip => Compression::Zip,
            ExrCompression::Piz => Compression::Piz,
            ExrCompression::Dwaa => Compression::Dwaa,
            ExrCompression::None => Compression::None,
        }
    }
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Switch {
    On,
    Off,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FinalGather {
    On,
    Off,
}

#[derive(Clone, Copy, ValueEnum)]
pub enum Interpolate {
    Smooth,
    None,
}

#[derive(Clone, Copy, ValueEnum)]
pub enum FormFactors {
    Raycast,
    Hemicube,
    Analytic,
}

#[derive(Clone, Copy, ValueEnum)]
pub enum SolverArg {
    GaussSeidel,
    Progressive,
    Direct,
}

#[derive(Clone, Copy, ValueEnum)]
pub enum MirrorMethodArg {
    Image,
    Raycast,
}

#[derive(Clone, Copy, ValueEnum)]
pub enum CausticsArg {
    Auto,
    Shoot,
    Gather,
}

#[derive(Clone, Copy, ValueEnum)]
pub enum RenormalizeArg {
    Auto,
    On,
    Off,
}

#[derive(Clone, Copy, ValueEnum)]
pub enum QualityArg {
    Draft,
    Medium,
    High,
}

/// Pass-one knobs. Sizes are fractions of the scene's bounding-box diagonal, so a scene drawn in
/// millimetres or kilometres meshes the same. Every knob left out takes the --quality preset's
/// value (draft / medium / high, listed in each option's help).
#[derive(Args)]
pub struct SolveOptions {
    /// Quality preset: every knob below not given takes its value from it.
    #[arg(long, value_enum, default_value_t = QualityArg::Medium)]
    pub quality: QualityArg,
    #[arg(long, help = preset_help("Patch size (shooting/gathering unit), relative to the scene's diagonal", "--patch-size"))]
    pub patch_size: Option<f64>,
    #[arg(long, help = preset_help("Starting element size (receiving unit), relative to the diagonal", "--element-size"))]
    pub element_size: Option<f64>,
    #[arg(long, help = preset_help("Adaptive subdivision stops at this element size, relative to the diagonal", "--min-element-size"))]
    pub min_element_size: Option<f64>,
    #[arg(long, help = preset_help("Split an element whose radiosity or irradiance differs from a neighbour's by more than this fraction of the scene's mean (the hierarchy: a leaf whose radiosity differs by 3 times it); 0 turns adaptive subdivision off", "--refine-threshold"))]
    pub refine_threshold: Option<f64>,
    #[arg(long, help = preset_help("Rounds of adaptive subdivision at most", "--refine-rounds"))]
    pub refine_rounds: Option<u32>,
    /// Form-factor method [analytic].
    #[arg(long, value_enum)]
    pub form_factors: Option<FormFactors>,
    #[arg(long, help = preset_help("Receiver quadrature points per element along each axis", "--receiver-samples"))]
    pub receiver_samples: Option<u32>,
    #[arg(long, help = preset_help("Source points per patch along each axis (ray casting's samples; visibility rays of the analytic method where a pair may be occluded)", "--source-samples"))]
    pub source_samples: Option<u32>,
    #[arg(long, help = preset_help("Hemicube top-face resolution in pixels", "--hemicube-resolution"))]
    pub hemicube_resolution: Option<u32>,
    /// Solver [gauss-seidel].
    #[arg(long, value_enum)]
    pub solver: Option<SolverArg>,
    #[arg(long, help = preset_help("Stop when the estimated remaining relative error is below this", "--tolerance"))]
    pub tolerance: Option<f64>,
    /// Sweeps (Gauss-Seidel) or shots per patch (progressive) at most [500].
    #[arg(long)]
    pub max_iterations: Option<usize>,
    /// Progressive solver: leave out the ambient term from the result.
    #[arg(long)]
    pub no_ambient: bool,
    /// Scale form-factor rows to sum to 1: auto does so for sampled methods in closed scenes [auto].
    #[arg(long, value_enum)]
    pub renormalize: Option<RenormalizeArg>,
    /// Treat translucent surfaces as opaque in pass one (to compare).
    #[arg(long)]
    pub no_translucency: bool,
    /// Let panes block light in pass one instead of passing T'(theta) (to compare).
    #[arg(long)]
    pub no_windows: bool,
    /// No mirror-image environments: planar mirrors and panes reflect nothing in pass one.
    #[arg(long)]
    pub no_mirror_images: bool,
    /// No ray-cast extended form factors: light through glass and off glossy or curved metal
    /// does not reach diffuse surfaces in pass one.
    #[arg(long)]
    pub no_ray_cast: bool,
    /// How planar mirrors reach diffuse surfaces in pass one: image (virtual patches) or
    /// raycast (extended form factors by ray casting, as for curved ones) [image].
    #[arg(long, value_enum)]
    pub mirror_method: Option<MirrorMethodArg>,
    /// Reflections at most in a mirror-image chain (mirrors seen in mirrors) [2].
    #[arg(long)]
    pub mirror_depth: Option<u32>,
    #[arg(long, help = preset_help("Ray-cast extended form-factor rays per receiver point per object", "--extended-rays"))]
    pub extended_rays: Option<u32>,
    /// How light from the emitters through glass, curved mirrors and glossy metals (caustics)
    /// reaches diffuse surfaces in pass one: shot from the emitters as particles into the
    /// elements, gathered by the receivers' ray-cast rays, or auto (shot from emitters an
    /// object sees under 1 sr, gathered from larger ones) [auto].
    #[arg(long, value_enum)]
    pub caustics: Option<CausticsArg>,
    #[arg(long, help = preset_help("Particles shot from the emitters for the caustics, in all (shared by each beam's power)", "--photons"))]
    pub photons: Option<u32>,
    /// Keep form factors in FILE and reuse them: they depend only on geometry, so a re-solve after
    /// changing only lights' emission or surfaces' diffuse colours skips computing them (with the
    /// hierarchy: the links' transfers, by node geometry, where the same pairs are decided).
    #[arg(long, value_name = "FILE")]
    pub form_factor_cache: Option<PathBuf>,
    /// Which strategy solves pass one: the hierarchy (hierarchical radiosity with clustering,
    /// for large scenes), patch and element, or auto (the hierarchy from 5000 triangles up, and
    /// below that where patch and element's form factors would not fit) [auto].
    #[arg(long, value_enum)]
    pub hierarchy: Option<HierarchyArg>,
    #[arg(long, help = preset_help("Hierarchy: refine a link while the power it may carry wrongly is above this share of the power the lights deliver (the emitted power; where under a tenth of it reaches surfaces that scatter it, as a sky box lights its own black faces, what does)", "--link-threshold"))]
    pub link_threshold: Option<f64>,
    #[arg(long, help = preset_help("Hierarchy: visibility rays per link along each axis of the receiver", "--link-rays"))]
    pub link_rays: Option<u32>,
    /// Hierarchy: memory its refinement may use, e.g. 4GiB, 512MiB or bytes; refinement stops
    /// there and the solve finishes, saying what it cost [half the memory available at start].
    #[arg(long, value_parser = parse_bytes, value_name = "SIZE")]
    pub memory_budget: Option<u64>,
    /// Hierarchy: test the links' visibility rays against shafts (Haines & Wallace) handed
    /// down to the pairs a link is refined into, instead of the whole BVH. The same result;
    /// slower on every scene measured (README, "Large scenes") [off].
    #[arg(long, value_enum, value_name = "on|off")]
    pub link_shafts: Option<Switch>,
    /// Seed of every random number both passes draw: another seed gives an independent estimate
    /// of their Monte Carlo parts (ray-cast extended form factors, visibility, pixel samples),
    /// so their noise can be measured; the same seed always gives the same image.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

/// A size in bytes: a number with an optional unit (K, M, G, T; KiB, MiB, GiB, TiB; KB, MB,
/// GB, TB: all powers of 1024).
pub fn parse_bytes(text: &str) -> Result<u64, String> {
    let t = text.trim();
    let split = t.find(|c: char| !(c.is_ascii_digit() || c == '.')).unwrap_or(t.len());
    let (number, unit) = t.split_at(split);
    let value: f64 = number.parse().map_err(|_| format!("'{text}' is not a size (say 4GiB, 512MiB or a number of bytes)"))?;
    let scale = match unit.trim().to_ascii_lowercase().as_str() {
        "" | "b" => 1u64,
        "k" | "kb" | "kib" => 1 << 10,
        "m" | "mb" | "mib" => 1 << 20,
        "g" | "gb" | "gib" => 1 << 30,
        "t" | "tb" | "tib" => 1 << 40,
        other => return Err(format!("unknown unit '{other}' in '{text}' (K, M, G or T, with or without iB)")),
    };
    let bytes = value * scale as f64;
    if !(1.0..1e18).contains(&bytes) {
        return Err(format!("'{text}' is out of range"));
    }
    Ok(bytes as u64)
}

/// Half the memory this machine has available now (`MemAvailable` in /proc/meminfo), or none
/// where that cannot be read.
pub fn default_memory_budget() -> Option<u64> {
    let info = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = info.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024 / 2)
}

#[derive(Clone, Copy, ValueEnum)]
pub enum HierarchyArg {
    Auto,
    On,
    Off,
}

impl SolveOptions {
    pub fn quality(&self) -> radray_radiosity::Quality {
        match self.quality {
            QualityArg::Draft => radray_radiosity::Quality::Draft,
            QualityArg::Medium => radray_radiosity::Quality::Medium,
            QualityArg::High => radray_radiosity::Quality::High,
        }
    }

    pub fn settings(&self) -> Result<Settings> {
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
                MirrorMethodArg::Image => MirrorMethod::Image,
                MirrorMethodArg::Raycast => MirrorMethod::RayCast,
            };
        }
        x.mirror_depth = self.mirror_depth.unwrap_or(x.mirror_depth);
        x.rays = self.extended_rays.unwrap_or(x.rays);
        if let Some(c) = self.caustics {
            x.caustics = match c {
                CausticsArg::Auto => CausticMethod::Auto,
                CausticsArg::Shoot => CausticMethod::Shoot,
                CausticsArg::Gather => CausticMethod::Gather,
            };
        }
        x.photons = self.photons.unwrap_or(x.photons);
        if let Some(h) = self.hierarchy {
            s.hierarchy.mode = match h {
                HierarchyArg::Auto => HierarchyMode::Auto,
                HierarchyArg::On => HierarchyMode::On,
                HierarchyArg::Off => HierarchyMode::Off,
            };
        }
        s.hierarchy.link_threshold = self.link_threshold.unwrap_or(s.hierarchy.link_threshold);
        s.hierarchy.visibility_rays = self.link_rays.unwrap_or(s.hierarchy.visibility_rays);
        s.hierarchy.shafts = self.link_shafts.map_or(s.hierarchy.shafts, |v| v == Switch::On);
        s.hierarchy.memory_budget = self.memory_budget.or_else(default_memory_budget);
        s.seed = self.seed;
        s.validate()?;
        Ok(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The rows `| \`--flag\` ... | a | b | c |` of the README table under `heading`, as
    /// (flag, values).
    fn readme_table(heading: &str) -> Vec<(String, Vec<String>)> {
        let readme = include_str!("../README.md");
        let section = readme.split(heading).nth(1).expect("the README has the section");
        let section = section.split("\n#").next().unwrap();
        section
            .lines()
            .filter(|l| l.starts_with("| `--"))
            .map(|l| {
                let cells: Vec<&str> = l.trim_matches('|').split('|').map(str::trim).collect();
                let flag = cells[0].split('`').nth(1).unwrap().to_string();
                (flag, cells[1..].iter().map(|c| c.to_string()).collect())
            })
            .collect()
    }

    #[test]
    fn the_readme_preset_table_is_the_presets() {
        let rows = readme_table("### Quality presets");
        assert_eq!(rows.len(), KNOBS.len(), "one README row per preset knob");
        for knob in KNOBS {
            let (_, values) = rows.iter().find(|(f, _)| f == knob.flag).unwrap_or_else(|| panic!("{} is not in the README's preset table", knob.flag));
            let expected: Vec<String> = Quality::ALL.iter().map(|&q| (knob.value)(q)).collect();
            assert_eq!(values, &expected, "{}", knob.flag);
        }
        // The medium column of the pass-one options table, where it names a preset knob.
        for (flag, values) in readme_table("### Pass-one options (medium values)") {
            if let Some(knob) = KNOBS.iter().find(|k| k.flag == flag) {
                assert_eq!(values[0], (knob.value)(Quality::Medium), "{flag} in the pass-one options table");
            }
        }
    }

    #[test]
    fn help_shows_the_presets_values() {
        use clap::CommandFactory;
        let help = crate::Cli::command().find_subcommand_mut("render").unwrap().render_long_help().to_string();
        for knob in KNOBS {
            let values: Vec<String> = Quality::ALL.iter().map(|&q| (knob.value)(q)).collect();
            let shown = format!("[{}]", values.join(" / "));
            let at = help.find(&format!("{} <", knob.flag)).unwrap_or_else(|| panic!("{} in --help", knob.flag));
            let entry = &help[at..];
            let entry = &entry[..entry[1..].find("\n  -").map_or(entry.len(), |e| e + 1)];
            assert!(entry.contains(&shown), "{}: {entry}", knob.flag);
        }
    }

    #[test]
    fn sizes_parse_in_powers_of_1024() {
        assert_eq!(parse_bytes("4GiB"), Ok(4 << 30));
        assert_eq!(parse_bytes("512MB"), Ok(512 << 20));
        assert_eq!(parse_bytes("1.5k"), Ok(1536));
        assert_eq!(parse_bytes("1000"), Ok(1000));
        assert!(parse_bytes("lots").is_err() && parse_bytes("4XB").is_err() && parse_bytes("0").is_err() && parse_bytes("-3G").is_err());
    }
}
