//! Solving B_e = E_e + rho_e * sum_j F_ej B_j for the leaf elements e, where a patch's
//! radiosity B_j is the area-weighted mean of its leaves'. Three solvers, each on the same
//! [`System`]: Gauss-Seidel gathering (`gauss_seidel.rs`), progressive refinement shooting with
//! the ambient term (`progressive.rs`, Cohen, Chen, Wallace & Greenberg 1988) and a dense direct
//! solve for small systems, used as the tests' oracle (`direct.rs`).
//!
//! Iterative solvers stop when their estimate of the remaining relative error is below the
//! tolerance ([`Convergence`]): the last sweep's change (or the unshot power) over the power
//! the surfaces scatter, B - E (not the emitters' own: a sky box's would swamp a room's), times
//! how much a change grows through further bounces, from the rate the changes are seen to fall
//! at, and at least from the mean reflectance, so bright rooms converge as far as dark ones.
//! All sums are in f64.

mod direct;
mod gauss_seidel;
mod progressive;

use glam::DVec3;

use crate::extended::ExtRow;
use crate::formfactor::Row;
use crate::mesh::Mesh;

pub use direct::DIRECT_MAX_ELEMENTS;

/// Which solver.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Solver {
    GaussSeidel,
    Progressive,
    Direct,
}

impl Solver {
    pub const ALL: [Solver; 3] = [Solver::GaussSeidel, Solver::Progressive, Solver::Direct];

    pub fn label(&self) -> &'static str {
        match self {
            Solver::GaussSeidel => "gauss-seidel",
            Solver::Progressive => "progressive",
            Solver::Direct => "direct",
        }
    }
}

/// Solver settings.
#[derive(Clone, Copy, Debug)]
pub struct SolveSettings {
    pub solver: Solver,
    /// Target relative error of the solution (estimated, see the module docs).
    pub tolerance: f64,
    /// Sweeps (Gauss-Seidel) or shots per patch (progressive) at most.
    pub max_iterations: usize,
    /// Progressive refinement only: add the ambient term to the displayed result.
    pub ambient: bool,
}

/// The linear system over the leaf elements.
pub struct System<'a> {
    pub mesh: &'a Mesh,
    /// Leaf element ids; every per-element vector below is indexed like this.
    pub leaves: &'a [u32],
    /// Form-factor rows indexed by element id (only leaves' are read).
    pub rows_by_element: &'a [Row],
    /// Extended form factors (through mirrors, panes, glass: RGB, the specular colours folded
    /// in) indexed by element id; empty where the scene has no specular effect.
    pub extended: &'a [ExtRow],
    pub reflectance: Vec<DVec3>,
    /// Diffuse transmittance to the other face, per leaf (zero unless translucent).
    pub transmittance: Vec<DVec3>,
    /// For translucent leaves, the position of the leaf on the other face behind this one's
    /// centre, which receives what this one transmits; `u32::MAX` otherwise.
    pub twin: Vec<u32>,
    pub emission: Vec<DVec3>,
    /// Irradiance per leaf that no element's radiosity in the rows brings: the caustics shot
    /// from the emitters, less the emission of those emitters that the extended rows' ray-cast
    /// paths reach (which the particles carry instead), and the punctual lights' direct light;
    /// constant through the solve.
    pub shot: Vec<DVec3>,
    /// The punctual lights' share of `shot`, per leaf (part of the direct share).
    pub punctual: Vec<DVec3>,
    pub area: Vec<f64>,
    /// For each leaf position: its patch.
    pub patch_of: Vec<u32>,
    pub patch_area: Vec<f64>,
}

/// Where a solve starts: from scratch (emission) or from a saved or refined state.
#[derive(Clone, Copy, Debug, Default)]
pub struct Start<'a> {
    pub radiosity: Option<&'a [DVec3]>,
    /// Progressive refinement's unshot radiosity per patch, when resuming it.
    pub unshot: Option<&'a [DVec3]>,
    /// Sweeps (or shots) already done.
    pub iterations: usize,
    /// The stopping rule's memory of the sweeps done ([`Convergence::state`]), when resuming.
    pub convergence: Option<ConvergenceState>,
}

/// What [`Convergence`] remembers of the sweeps done: the last change and the last two ratios
/// of successive changes (-1 for none: all are at least 0). A checkpoint keeps it, so that a
/// resumed solve stops and extrapolates where the uninterrupted one would.
pub type ConvergenceState = [f64; 3];

/// Called after each sweep (or batch of shots) that did not converge, with the radiosity, the
/// unshot radiosity (progressive), the iterations done and the stopping rule's state; returns
/// true to stop there.
pub type StepHook<'h> = &'h mut dyn FnMut(&[DVec3], Option<&[DVec3]>, usize, ConvergenceState) -> bool;

/// What a solver returns.
#[derive(Clone, Debug)]
pub struct Solution {
    /// Radiosity of each leaf (W/m^2), ambient term included where asked for.
    pub radiosity: Vec<DVec3>,
    pub iterations: usize,
    /// The final estimate of the remaining relative error.
    pub error_estimate: f64,
    pub converged: bool,
    /// The step hook asked to stop before convergence.
    pub interrupted: bool,
}

impl<'a> System<'a> {
    /// The system of `leaves` over form-factor rows `rows` and extended rows `extended`, and
    /// `caustic` the irradiance shot into each element, `punctual` the punctual lights' (all by
    /// element id; the last two may be empty).
    pub fn new(mesh: &'a Mesh, leaves: &'a [u32], rows: &'a [Row], extended: &'a [ExtRow], caustic: &[DVec3], punctual: &[DVec3]) -> System<'a> {
        let at = |v: &[DVec3], e: u32| v.get(e as usize).copied().unwrap_or(DVec3::ZERO);
        let el = |e: u32| &mesh.elements[e as usize];
        let mut patch_area = vec![0.0; mesh.patches.len()];
        for &e in leaves {
            patch_area[el(e).patch as usize] += el(e).area;
        }
        // Translucency: light received by a leaf is transmitted to its twin on the other face.
        let transmittance: Vec<DVec3> = leaves.iter().map(|&e| mesh.polygons[el(e).polygon as usize].transmittance.as_dvec3()).collect();
        let mut twin = vec![u32::MAX; leaves.len()];
        if transmittance.iter().any(|t| t.max_element() > 0.0) {
            let mut position = std::collections::HashMap::new();
            for (k, &e) in leaves.iter().enumerate() {
                position.insert(e, k as u32);
            }
            for (k, &e) in leaves.iter().enumerate() {
                if transmittance[k].max_element() <= 0.0 {
                    continue;
                }
                if let Some(other) = mesh.other_face(el(e).polygon) {
                    let [u0, v0, u1, v1] = mesh.uv_rect(el(e).polygon, el(e).rect);
                    let centre = glam::DVec2::new(0.5 * (u0 + u1), 0.5 * (v0 + v1));
                    twin[k] = position[&mesh.leaf_at(other, centre)];
                }
            }
        }
        System {
            mesh,
            leaves,
            rows_by_element: rows,
            extended,
            transmittance,
            twin,
            reflectance: leaves.iter().map(|&e| el(e).reflectance.as_dvec3()).collect(),
            emission: leaves.iter().map(|&e| el(e).emission.as_dvec3()).collect(),
            shot: leaves.iter().map(|&e| at(caustic, e) + at(punctual, e) - extended.get(e as usize).map_or(DVec3::ZERO, |r| r.shot_emission.as_dvec3())).collect(),
            punctual: leaves.iter().map(|&e| at(punctual, e)).collect(),
            area: leaves.iter().map(|&e| el(e).area).collect(),
            patch_of: leaves.iter().map(|&e| el(e).patch).collect(),
            patch_area,
        }
    }

    /// The form-factor row of the leaf at position `k`.
    pub fn row(&self, k: usize) -> &Row {
        &self.rows_by_element[self.leaves[k] as usize]
    }

    /// The extended form-factor row of the leaf at position `k` (empty if none).
    pub fn extended_row(&self, k: usize) -> &[(u32, glam::Vec3)] {
        self.extended.get(self.leaves[k] as usize).map_or(&[], |r| r.sources.as_slice())
    }

    /// The irradiance the leaf at position `k` gathers from patch radiosities `pb`:
    /// sum_j F_kj B_j, extended form factors and the shot irradiance included.
    pub fn gather(&self, k: usize, pb: &[DVec3]) -> DVec3 {
        let direct: DVec3 = self.row(k).iter().map(|&(j, f)| pb[j as usize] * f as f64).sum();
        direct + self.extended_row(k).iter().map(|&(j, f)| pb[j as usize] * f.as_dvec3()).sum::<DVec3>() + self.shot[k]
    }

    /// The radiosity of each leaf before any element's light is gathered: `E + rho S + tau
    /// S_twin`, S the shot irradiance (the emission where nothing is shot).
    pub fn initial(&self) -> Vec<DVec3> {
        (0..self.leaves.len())
            .map(|k| {
                let t = self.twin[k];
                let through = if t != u32::MAX { self.transmittance[k] * self.shot[t as usize] } else { DVec3::ZERO };
                self.emission[k] + self.reflectance[k] * self.shot[k] + through
            })
            .collect()
    }

    /// Patch radiosities from leaf radiosities (area-weighted means).
    pub fn patch_radiosity(&self, b: &[DVec3]) -> Vec<DVec3> {
        let mut out = vec![DVec3::ZERO; self.patch_area.len()];
        for (k, v) in b.iter().enumerate() {
            out[self.patch_of[k] as usize] += *v * self.area[k];
        }
        for (o, a) in out.iter_mut().zip(&self.patch_area) {
            if *a > 0.0 {
                *o /= *a;
            }
        }
        out
    }

    /// Irradiance of each leaf straight from the emitters through the form-factor rows alone
    /// (panes' T'(theta) included, mirror images and ray-cast paths not), sum_j F_ej E_j, and
    /// from the punctual lights.
    pub fn direct_irradiance(&self) -> Vec<DVec3> {
        let pe = self.patch_radiosity(&self.emission);
        (0..self.leaves.len()).map(|k| self.row(k).iter().map(|&(j, f)| pe[j as usize] * f as f64).sum::<DVec3>() + self.punctual[k]).collect()
    }

    /// Irradiance of each leaf from patch radiosities: H_e = sum_j F_ej B_j.
    pub fn irradiance(&self, b: &[DVec3]) -> Vec<DVec3> {
        let pb = self.patch_radiosity(b);
        (0..self.leaves.len()).map(|k| self.gather(k, &pb)).collect()
    }

    /// Area-weighted mean reflectance, per channel.
    pub fn mean_reflectance(&self) -> DVec3 {
        let total: f64 = self.area.iter().sum();
        if total <= 0.0 {
            return DVec3::ZERO;
        }
        self.reflectance.iter().zip(&self.area).map(|(r, a)| *r * *a).sum::<DVec3>() / total
    }

    /// 1 / (1 - mean reflectance) of the brightest channel (transmittance counted in): how much a
    /// remaining change grows through further bounces. Kept finite for lossless scenes.
    pub fn bounce_gain(&self) -> f64 {
        let total: f64 = self.area.iter().sum();
        let tau = if total > 0.0 { self.transmittance.iter().zip(&self.area).map(|(t, a)| *t * *a).sum::<DVec3>() / total } else { DVec3::ZERO };
        let rho = (self.mean_reflectance() + tau).max_element().min(0.9999);
        1.0 / (1.0 - rho)
    }

    /// The largest reflectance plus transmittance of any leaf, in any channel.
    pub fn most_scattering(&self) -> f64 {
        self.reflectance.iter().zip(&self.transmittance).map(|(r, t)| (*r + *t).max_element()).fold(0.0, f64::max)
    }

    /// Σ_e A_e |B_e - E_e|_1: the power the leaves scatter, against which changes are measured.
    pub fn scattered_power(&self, b: &[DVec3]) -> f64 {
        b.iter().zip(&self.emission).zip(&self.area).map(|((v, e), a)| (*v - *e).abs().element_sum() * a).sum()
    }

    pub fn solve(&self, settings: &SolveSettings, start: Start, hook: StepHook) -> Result<Solution, crate::Error> {
        let solution = match settings.solver {
            Solver::GaussSeidel => gauss_seidel::solve(self, settings, start, hook),
            Solver::Progressive => progressive::solve(self, settings, start, hook),
            Solver::Direct => direct::solve(self)?,
        };
        if let Some(k) = solution.radiosity.iter().position(|b| !b.is_finite()) {
            return Err(crate::Error::NonFinite(format!("radiosity of element {} is {:?}", self.leaves[k], solution.radiosity[k])));
        }
        Ok(solution)
    }
}

/// The stopping rule's estimate of the remaining relative error after each sweep.
///
/// A sweep's change shrinks by the rate r each further sweep, so what is left to come is about
/// change / (1 - r). Measured against all of B, emitters included, and with r the mean
/// reflectance of every surface, a room inside a sky box stopped after two sweeps: the sky's
/// emission made the change look small, and the sky's area, which reflects nothing, made r
/// look so; the room's interreflection came out 36% short (a window room's indirect light,
/// `tests/regression.rs`). Now the change is over the scattered power, B - E, and r is the
/// rate the changes are seen to fall at, at least the mean reflectance (the bound it used) and
/// at most the largest reflectance (plus transmittance) of any leaf, which bounds the rate of
/// B -> E + rho F B. A slow mode that holds at its rate is finished by extrapolation
/// ([`Convergence::steady_rate`]): the living room's, at 0.98 a sweep, took 506 sweeps
/// without it and 35 with it.
pub(crate) struct Convergence {
    rho: f64,
    most: f64,
    last: Option<f64>,
    /// The last two ratios of successive changes.
    ratios: [Option<f64>; 2],
}

impl Convergence {
    /// `rho`: the mean reflectance (the least rate assumed); `most`: the largest (the most);
    /// `state`: what a resumed solve had seen ([`Convergence::state`]).
    pub fn new(rho: f64, most: f64, state: Option<ConvergenceState>) -> Convergence {
        let most = most.clamp(0.0, 0.9999);
        let known = |v: f64| (v >= 0.0).then_some(v);
        let [last, a, b] = state.unwrap_or([-1.0; 3]);
        Convergence { rho: rho.clamp(0.0, most), most, last: known(last), ratios: [known(a), known(b)] }
    }

    /// What it remembers, for a checkpoint.
    pub fn state(&self) -> ConvergenceState {
        [self.last.unwrap_or(-1.0), self.ratios[0].unwrap_or(-1.0), self.ratios[1].unwrap_or(-1.0)]
    }

    /// The rate the changes fall at, where it has held (within 0.5%) for the last three
    /// sweeps and is slow (above 0.5): one slow mode is then all that is left to converge, and
    /// the rest of its geometric series, the last change times r / (1 - r), may be added at
    /// once (Aitken's extrapolation). The living room's solve (a sofa's folds, a lamp's shade)
    /// fell at 0.98 a sweep after its twentieth and took 500 sweeps without it.
    pub fn steady_rate(&self) -> Option<f64> {
        match self.ratios {
            [Some(a), Some(b)] if (a - b).abs() < 0.005 && b > 0.5 && b <= self.most => Some(b),
            _ => None,
        }
    }

    /// Forgets the changes seen: after an extrapolation, the next sweep's change is not one
    /// of the series.
    pub fn restart(&mut self) {
        self.last = None;
        self.ratios = [None; 2];
    }

    /// The estimated remaining relative error after a sweep that changed the solution by
    /// `change`, when the surfaces scatter `scattered` (in the same measure).
    pub fn error(&mut self, change: f64, scattered: f64) -> f64 {
        let observed = self.last.filter(|&l| l > 0.0).map(|l| change / l);
        self.ratios = [self.ratios[1], observed];
        let rate = observed.map_or(self.rho, |r| r.clamp(self.rho, self.most));
        self.last = Some(change);
        if scattered > 0.0 {
            change / scattered / (1.0 - rate)
        } else if change > 0.0 {
            f64::INFINITY
        } else {
            0.0
        }
    }
}
