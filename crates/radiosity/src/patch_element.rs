//! The patch-and-element method (Cohen, Greenberg, Immel & Brock 1986): patches shoot and are
//! gathered from, elements receive; form factors are a patch-by-element matrix of sparse rows
//! ([`Interactions`]); after each solve, elements whose radiosity or irradiance differs from a
//! neighbour's are split ([`crate::adaptive`]) and their rows computed, then the system is
//! solved again from the parents' values.

use std::collections::HashMap;
use std::sync::atomic::Ordering::Relaxed;

use glam::DVec3;

use crate::adaptive;
use crate::formfactor::{self, HemicubeTables};
use crate::interactions::{Interactions, RowSettings};
use crate::mesh::{self, Mesh};
use crate::persist::{self, FormFactorCache};
use crate::solve::{Solution, Start, StepHook};
use crate::strategy::{Finished, History, Inputs, Strategy};
use crate::{Error, Renormalize, Stats};

/// The most form-factor entries (elements x patches, the dense worst case) pass one will hold.
pub const MAX_FORM_FACTOR_ENTRIES: u64 = 600_000_000;

/// The patch-and-element strategy's state over a solve.
pub struct PatchElement<'c> {
    mesh: Mesh,
    leaves: Vec<u32>,
    rows: Interactions,
    history: History,
    renormalize: bool,
    tables: Option<HemicubeTables>,
    cache: Option<&'c mut FormFactorCache>,
    refined_elements: usize,
    /// The elements adaptive subdivision wanted to split when the form-factor cap stopped it.
    capped: Option<usize>,
}

/// Refuses a mesh whose dense form-factor matrix would not fit.
pub(crate) fn check_size(mesh: &Mesh) -> Result<(), Error> {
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

/// Replays saved splits on a freshly built mesh, checking each is a valid leaf to split (and,
/// with `dense`, that the patch-by-element matrix would still fit).
pub(crate) fn replay_splits(scene: &radray_scene::Scene, mesh: &mut Mesh, splits: &[u32], dense: bool) -> Result<(), Error> {
    for &e in splits {
        let ok = mesh.elements.get(e as usize).is_some_and(|el| el.children.is_none() && el.level < mesh::MAX_LEVEL);
        if !ok {
            return Err(Error::BadFile(format!("element {e} cannot be split: the file does not match this scene's mesh")));
        }
        mesh.subdivide(scene, e);
        if dense {
            check_size(mesh)?;
        }
    }
    Ok(())
}

impl<'c> PatchElement<'c> {
    /// The strategy over `mesh` (built and checked by [`crate::Prepared`]), reusing and filling
    /// `cache` (form-factor rows by element geometry); a cache made for other geometry or
    /// settings is emptied first.
    pub fn new(mesh: Mesh, inputs: &Inputs, cache: Option<&'c mut FormFactorCache>) -> PatchElement<'c> {
        let settings = inputs.settings;
        let renormalize = match settings.renormalize {
            Renormalize::On => true,
            Renormalize::Off => false,
            // Rows of a closed room sum to 1 only where no specular surface takes a share of them.
            Renormalize::Auto => settings.formfactor.method != formfactor::Method::Analytic && crate::is_closed(inputs.scene) && !inputs.plan.any_specular,
        };
        let tables = (settings.formfactor.method == formfactor::Method::Hemicube).then(|| HemicubeTables::new(settings.formfactor.hemicube_resolution));
        let mut cache = cache;
        if let Some(c) = cache.as_deref_mut() {
            let key = persist::form_factor_key(inputs.scene, settings, renormalize);
            let valid = c.key == key && c.rows.values().flatten().all(|&(j, _)| (j as usize) < mesh.patches.len());
            if !valid {
                *c = FormFactorCache::new(key);
            }
            c.hits = 0;
            c.misses = 0;
        }
        let leaves = mesh.leaves();
        PatchElement { mesh, leaves, rows: Interactions::default(), history: History::default(), renormalize, tables, cache, refined_elements: 0, capped: None }
    }

    /// Whether sampled rows are scaled to sum to 1 in this solve.
    pub fn renormalized(&self) -> bool {
        self.renormalize
    }

    /// Computes the rows of `elements`.
    fn grow(&mut self, inputs: &Inputs, elements: &[u32]) {
        let rs = RowSettings { scene: inputs.scene, accel: inputs.accel, plan: inputs.plan, formfactor: inputs.settings.formfactor, renormalize: self.renormalize, hemicube: self.tables.as_ref(), caustics: inputs.caustics, progress: inputs.progress };
        self.rows.grow(&rs, &self.mesh, elements, self.cache.as_deref_mut());
    }
}

impl Strategy for PatchElement<'_> {
    fn restore(&mut self, inputs: &Inputs, history: &History) -> Result<(), Error> {
        replay_splits(inputs.scene, &mut self.mesh, &history.splits, true)?;
        self.history = history.clone();
        self.leaves = self.mesh.leaves();
        Ok(())
    }

    fn build_interactions(&mut self, inputs: &Inputs) -> Result<(), Error> {
        let leaves = self.leaves.clone();
        self.grow(inputs, &leaves);
        Ok(())
    }

    fn gather(&mut self, inputs: &Inputs, start: Start, hook: StepHook) -> Result<Solution, Error> {
        self.rows.system(&self.mesh, &self.leaves).solve(&inputs.settings.solve, start, hook)
    }

    fn refine(&mut self, inputs: &Inputs, solution: &Solution) -> Result<Option<Vec<DVec3>>, Error> {
        if self.history.round >= inputs.settings.refine.max_rounds {
            return Ok(None);
        }
        // Refinement compares the converged solution.
        let irradiance = self.rows.system(&self.mesh, &self.leaves).irradiance(&solution.radiosity);
        let split = adaptive::select(&self.mesh, &self.leaves, &solution.radiosity, &irradiance, &inputs.settings.refine);
        if split.is_empty() {
            return Ok(None);
        }
        // Adaptive subdivision stops short of the form-factor cap instead of failing after the
        // rounds already solved (a harness room of glass panes, mirrors and slivers grew to 90,528
        // elements and stopped with an error at 74 s, and no image): the solution stands at
        // the last round that fits, and the log says so.
        let after = (self.mesh.elements.len() + 4 * split.len()) as u64 * self.mesh.patches.len() as u64;
        if after > MAX_FORM_FACTOR_ENTRIES {
            self.capped = Some(split.len());
            return Ok(None);
        }
        self.refined_elements += split.len();
        let mut value: HashMap<u32, DVec3> = self.leaves.iter().copied().zip(solution.radiosity.iter().copied()).collect();
        let mut children = Vec::with_capacity(split.len() * 4);
        for &e in &split {
            let first = self.mesh.subdivide(inputs.scene, e);
            for c in first..first + 4 {
                children.push(c);
                value.insert(c, value[&e]);
            }
        }
        self.history.splits.extend_from_slice(&split);
        check_size(&self.mesh)?;
        self.grow(inputs, &children);
        self.rows.clear(&split);
        self.leaves = self.mesh.leaves();
        self.history.round += 1;
        Ok(Some(self.leaves.iter().map(|e| value[e]).collect()))
    }

    fn label(&self) -> &'static str {
        "patch-element"
    }

    fn leaves(&self) -> &[u32] {
        &self.leaves
    }

    fn mesh(&self) -> &Mesh {
        &self.mesh
    }

    fn history(&self) -> History {
        self.history.clone()
    }

    fn finish(self, radiosity: &[DVec3], stats: &mut Stats) -> Finished {
        let rows = &self.rows;
        let system = rows.system(&self.mesh, &self.leaves);
        let (irradiance, direct) = (system.irradiance(radiosity), system.direct_irradiance());
        stats.refinement_rounds = self.history.round;
        stats.refined_elements = self.refined_elements;
        stats.subdivision_capped = self.capped;
        stats.renormalized = self.renormalize;
        stats.extended_entries = self.leaves.iter().map(|&e| rows.extended.get(e as usize).map_or(0, |r| r.sources.len())).sum();
        stats.time_extended_s = rows.extended_time.as_secs_f64();
        stats.virtual_pairs = rows.extended_counters.virtual_pairs.load(Relaxed);
        stats.image_rays = rows.extended_counters.image_rays.load(Relaxed);
        stats.ray_cast_paths = rows.extended_counters.ray_cast_paths.load(Relaxed);
        stats.window_pairs = rows.counters.window_pairs.load(Relaxed);
        stats.elements = self.leaves.len();
        stats.rays = rows.counters.rays();
        stats.cached_rows = self.cache.as_deref().map_or(0, |c| c.hits);
        stats.patch_pairs = rows.counters.pairs.load(Relaxed);
        stats.unoccluded_pairs = rows.counters.unoccluded_pairs.load(Relaxed);
        stats.form_factor_entries = self.leaves.iter().map(|&e| rows.form_factors[e as usize].len()).sum();
        stats.time_form_factors_s = rows.form_factor_time.as_secs_f64();
        Finished { mesh: self.mesh, leaves: self.leaves, history: self.history, irradiance, direct, radiosity: None }
    }
}
