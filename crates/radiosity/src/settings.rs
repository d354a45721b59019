//! Everything pass one can be told ([`Settings`]), its quality presets defined once as named
//! constructors ([`Settings::draft`], [`Settings::medium`], [`Settings::high`]; the README's
//! table and `radray --help` are made from or tested against these), and the checks that a
//! setting is usable ([`Settings::validate`]).

use crate::adaptive::RefineSettings;
use crate::extended::ExtendedSettings;
use crate::formfactor::{self, FormFactorSettings};
use crate::mesh::MeshSizes;
use crate::solve::{self, SolveSettings};
use crate::Error;

/// Everything pass one can be told.
#[derive(Clone, Copy, Debug)]
pub struct Settings {
    pub sizes: MeshSizes,
    pub formfactor: FormFactorSettings,
    pub solve: SolveSettings,
    pub refine: RefineSettings,
    pub renormalize: Renormalize,
    /// The extended effects (translucency, windows, mirrors, glass): see [`crate::extended`].
    pub extended: ExtendedSettings,
    /// Hierarchical radiosity: whether, and how finely (see [`crate::hierarchy`]).
    pub hierarchy: HierarchySettings,
    /// Mixed into every random number pass one draws (`--seed`): another seed gives an
    /// independent estimate of the Monte Carlo parts, so their noise can be measured; the same
    /// seed, the same result.
    pub seed: u64,
}

/// Which strategy solves pass one.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HierarchyMode {
    /// The hierarchy from [`AUTO_HIERARCHY_TRIANGLES`] input triangles; patch and element
    /// below.
    Auto,
    On,
    Off,
}

/// Scenes of at least this many triangles are solved hierarchically under `--hierarchy auto`.
/// Below it patch and element is kept for its accuracy, in seconds either way: the hierarchy is
/// faster at every size measured (2.6 times at 1.5k triangles, the README's scaling table), but
/// on small scenes patch and element is as accurate or more (the plain box 3.1% on blocks
/// against 3.2%, the mirror box 3.4% against 4.2%, the translucent screen 1.3% against 2.8%),
/// and from 3.8k triangles on its time grows past a minute.
pub const AUTO_HIERARCHY_TRIANGLES: usize = 5000;

/// How the hierarchy refines.
#[derive(Clone, Copy, Debug)]
pub struct HierarchySettings {
    pub mode: HierarchyMode,
    /// A link is refined while the power it may carry wrongly exceeds this share of the power
    /// the emitters give off, or of what reaches surfaces that scatter it where that is under
    /// half of it, or of what reaches a local scope's detail (`crate::scope`).
    pub link_threshold: f64,
    /// Visibility rays per link along each axis of the receiver (their square in all).
    pub visibility_rays: u32,
    /// Bytes the hierarchy's links, nodes and elements may take: refinement stops there and
    /// the solve finishes on the links it has (`None`: no bound).
    pub memory_budget: Option<u64>,
    /// Whether links' rays are tested against shafts (Haines & Wallace 1991) rather than the
    /// whole BVH: the same visibility, and slower on every scene measured (see
    /// `visibility::LinkShaft`).
    pub shafts: bool,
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

/// The knobs every preset sets, in one place.
struct Preset {
    patch: f64,
    element: f64,
    min_element: f64,
    threshold: f64,
    rounds: u32,
    receiver: u32,
    source: u32,
    hemicube: u32,
    tolerance: f64,
    rays: u32,
    photons: u32,
    link_threshold: f64,
    link_rays: u32,
}

impl Settings {
    /// The draft preset: about a second for a room, to check layout, camera and lights.
    pub fn draft() -> Settings {
        Settings::from_preset(Preset { patch: 0.2, element: 0.06, min_element: 0.012, threshold: 0.3, rounds: 1, receiver: 2, source: 1, hemicube: 32, tolerance: 1e-2, rays: 8, photons: 250_000, link_threshold: 2e-4, link_rays: 2 })
    }

    /// The medium preset (the default): lighting decisions, smooth and noise-free.
    pub fn medium() -> Settings {
        Settings::from_preset(Preset { patch: 0.1, element: 0.025, min_element: 0.004, threshold: 0.15, rounds: 3, receiver: 2, source: 1, hemicube: 64, tolerance: 1e-3, rays: 16, photons: 1_000_000, link_threshold: 8e-5, link_rays: 2 })
    }

    /// The high preset: final stills.
    pub fn high() -> Settings {
        Settings::from_preset(Preset { patch: 0.08, element: 0.02, min_element: 0.003, threshold: 0.1, rounds: 4, receiver: 3, source: 2, hemicube: 128, tolerance: 1e-4, rays: 32, photons: 4_000_000, link_threshold: 2e-5, link_rays: 3 })
    }

    /// The pass-one settings of a quality preset.
    pub fn preset(quality: Quality) -> Settings {
        match quality {
            Quality::Draft => Settings::draft(),
            Quality::Medium => Settings::medium(),
            Quality::High => Settings::high(),
        }
    }

    fn from_preset(p: Preset) -> Settings {
        Settings {
            sizes: MeshSizes { patch: p.patch, element: p.element },
            formfactor: FormFactorSettings { method: formfactor::Method::Analytic, receiver_samples: p.receiver, source_samples: p.source, hemicube_resolution: p.hemicube },
            solve: SolveSettings { solver: solve::Solver::GaussSeidel, tolerance: p.tolerance, max_iterations: 500, ambient: true },
            refine: RefineSettings { threshold: p.threshold, min_element_size: p.min_element, max_rounds: p.rounds },
            renormalize: Renormalize::Auto,
            extended: ExtendedSettings { rays: p.rays, photons: p.photons, ..ExtendedSettings::default() },
            hierarchy: HierarchySettings { mode: HierarchyMode::Auto, link_threshold: p.link_threshold, visibility_rays: p.link_rays, memory_budget: None, shafts: false },
            seed: 0,
        }
    }

    /// These settings without what follows the machine rather than the user: the memory
    /// budget, whose default is a share of the memory free at the start. What a checkpoint is
    /// tied to, and what an output's header states, so that two runs of one command agree.
    pub fn reproducible(&self) -> Settings {
        let mut s = *self;
        s.hierarchy.memory_budget = None;
        s
    }

    /// Checks that every setting is usable, naming the command-line option of the first that
    /// is not.
    pub fn validate(&self) -> Result<(), Error> {
        let bad = |m: String| Err(Error::InvalidSetting(m));
        let x = &self.extended;
        if x.mirror_depth > 8 {
            return bad(format!("--mirror-depth {} must be at most 8", x.mirror_depth));
        }
        if x.rays == 0 || x.rays > 4096 {
            return bad(format!("--extended-rays {} must be between 1 and 4096", x.rays));
        }
        if x.photons > 1_000_000_000 {
            return bad(format!("--photons {} must be at most 1000000000", x.photons));
        }
        for (name, v) in [("--patch-size", self.sizes.patch), ("--element-size", self.sizes.element), ("--min-element-size", self.refine.min_element_size)] {
            if !(v.is_finite() && v > 0.0 && v <= 1.0) {
                return bad(format!("{name} {v} must be in (0, 1] (a fraction of the scene's diagonal)"));
            }
        }
        if !(self.solve.tolerance.is_finite() && self.solve.tolerance > 0.0) {
            return bad(format!("--tolerance {} must be positive", self.solve.tolerance));
        }
        if !(self.refine.threshold.is_finite() && self.refine.threshold >= 0.0) {
            return bad(format!("--refine-threshold {} must be zero or positive", self.refine.threshold));
        }
        let h = &self.hierarchy;
        if !(h.link_threshold.is_finite() && h.link_threshold > 0.0 && h.link_threshold < 1.0) {
            return bad(format!("--link-threshold {} must be in (0, 1)", h.link_threshold));
        }
        if h.visibility_rays == 0 || h.visibility_rays > 16 {
            return bad(format!("--link-rays {} must be between 1 and 16", h.visibility_rays));
        }
        let f = &self.formfactor;
        for (name, v, max) in [("--receiver-samples", f.receiver_samples, 64), ("--source-samples", f.source_samples, 64), ("--hemicube-resolution", f.hemicube_resolution, 4096)] {
            if v == 0 || v > max {
                return bad(format!("{name} {v} must be between 1 and {max}"));
            }
        }
        Ok(())
    }
}

impl Default for Settings {
    /// The medium preset.
    fn default() -> Self {
        Settings::medium()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_preset_is_valid_and_bad_values_are_named() {
        for q in Quality::ALL {
            Settings::preset(q).validate().unwrap();
        }
        let mut s = Settings::default();
        s.sizes.patch = f64::NAN;
        assert!(s.validate().unwrap_err().to_string().contains("--patch-size"));
        let mut s = Settings::default();
        s.extended.rays = 0;
        assert!(s.validate().unwrap_err().to_string().contains("--extended-rays"));
    }
}
