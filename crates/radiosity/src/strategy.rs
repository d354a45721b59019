//! The seam of pass one: a [`Strategy`] is one way of discretising and solving the radiosity
//! equation, with named operations the driver ([`crate::solve_with`]) calls in order:
//!
//! 1. [`Strategy::restore`] (on resume): replay a saved refinement history;
//! 2. [`Strategy::build_interactions`]: the interactions of the current discretisation
//!    (form-factor and extended rows; links, for a hierarchy);
//! 3. [`Strategy::gather`]: solve for the leaves' radiosity;
//! 4. [`Strategy::refine`]: refine where the solution shows the discretisation too coarse,
//!    rebuild what changed, and say where the next gather starts (or that nothing changed);
//! 5. [`Strategy::finish`]: the leaves and their irradiance, for display and persistence.
//!
//! The first implementation is [`crate::patch_element::PatchElement`], patches shooting to
//! elements with adaptive subdivision (Cohen, Greenberg, Immel & Brock 1986).

use glam::DVec3;
use radray_accel::Accel;
use radray_scene::Scene;

use crate::extended::Plan;
use crate::mesh::Mesh;
use crate::solve::{Solution, Start, StepHook};
use crate::{Error, Progress, Settings, Stats};

/// What every stage reads and nothing changes.
#[derive(Clone, Copy)]
pub struct Inputs<'a> {
    pub scene: &'a Scene,
    pub accel: &'a Accel,
    pub settings: &'a Settings,
    pub plan: &'a Plan,
    /// The caustics shot from the emitters (none where the plan shoots none).
    pub caustics: &'a crate::extended::caustics::Caustics,
    pub progress: &'a dyn Progress,
}

/// Where refinement stands, as a checkpoint saves it.
#[derive(Clone, Debug)]
pub struct History {
    /// Elements split, in order (with the mesh sizes, they rebuild the discretisation).
    pub splits: Vec<u32>,
    /// Refinement rounds done.
    pub round: u32,
    /// The hierarchy's links of the round under way (empty for patch and element, whose
    /// interactions are recomputed), and the factor its threshold was raised by to fit the
    /// memory budget.
    pub links: Vec<crate::hierarchy::Link>,
    pub threshold_scale: f64,
}

impl Default for History {
    fn default() -> Self {
        History { splits: Vec::new(), round: 0, links: Vec::new(), threshold_scale: 1.0 }
    }
}

/// The leaves a strategy ends with, for display, reports and saved solutions.
pub struct Finished {
    pub mesh: Mesh,
    pub leaves: Vec<u32>,
    pub history: History,
    /// Irradiance per leaf (in `leaves` order) of the final radiosity.
    pub irradiance: Vec<DVec3>,
    /// The share of `irradiance` straight from the emitters, through the form factors or links
    /// alone (no specular path): what pass two's final gather computes per pixel instead.
    pub direct: Vec<DVec3>,
    /// Radiosity per leaf where the strategy finishes with a gather of its own (the
    /// hierarchy's leaf gather), else `None`: the solve's.
    pub radiosity: Option<Vec<DVec3>>,
}

/// One way of solving pass one (see the module docs).
pub trait Strategy {
    /// Replays a saved refinement history on the freshly built discretisation, checking that
    /// it fits.
    fn restore(&mut self, inputs: &Inputs, history: &History) -> Result<(), Error>;

    /// Computes the interactions of the current discretisation.
    fn build_interactions(&mut self, inputs: &Inputs) -> Result<(), Error>;

    /// Solves for the leaves' radiosity (in [`Strategy::leaves`] order) from `start`; `hook` is
    /// asked after each sweep whether to stop.
    fn gather(&mut self, inputs: &Inputs, start: Start, hook: StepHook) -> Result<Solution, Error>;

    /// Refines where `solution` shows the discretisation too coarse and rebuilds the
    /// interactions that changed; returns the radiosity of the new leaves to start the next
    /// gather from, or `None` when nothing was refined (or the rounds are spent).
    fn refine(&mut self, inputs: &Inputs, solution: &Solution) -> Result<Option<Vec<DVec3>>, Error>;

    /// The strategy's name, as `Stats::strategy` and saved files hold it.
    fn label(&self) -> &'static str;

    /// The current leaves (element ids): the order of every per-leaf vector.
    fn leaves(&self) -> &[u32];

    /// The current discretisation.
    fn mesh(&self) -> &Mesh;

    /// Where refinement stands.
    fn history(&self) -> History;

    /// Ends the solve: the leaves and their irradiance for `radiosity`, and the strategy's
    /// figures added to `stats`.
    fn finish(self, radiosity: &[DVec3], stats: &mut Stats) -> Finished;
}
