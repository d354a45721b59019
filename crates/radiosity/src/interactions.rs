//! The one store of pass one's interactions in the patch-and-element method: per element id,
//! its form-factor row (over source patches, geometry only, so cacheable) and its extended row
//! (RGB, through mirrors, panes and glass; never cached, since it folds in specular colours).
//! Refinement grows the store for new elements and clears the rows of elements it split.

use std::time::{Duration, Instant};

use radray_accel::Accel;
use radray_scene::Scene;

use crate::extended::caustics::Caustics;
use crate::extended::{self, ExtRow, ExtendedCounters, Plan};
use crate::formfactor::{self, Counters, FormFactorSettings, HemicubeTables, Row};
use crate::mesh::Mesh;
use crate::persist::FormFactorCache;
use crate::solve::System;
use crate::Progress;

/// Rows by element id, and what computing them cost.
#[derive(Default)]
pub struct Interactions {
    /// Form-factor rows, by element id (only leaves' are kept).
    pub form_factors: Vec<Row>,
    /// Extended rows, by element id; empty where the plan has no extended effect.
    pub extended: Vec<ExtRow>,
    /// The caustic irradiance shot into each leaf, by element id (empty where none is shot).
    pub caustic: Vec<glam::DVec3>,
    /// The punctual lights' direct irradiance of each leaf, by element id (empty without
    /// lights).
    pub punctual: Vec<glam::DVec3>,
    pub counters: Counters,
    pub extended_counters: ExtendedCounters,
    pub form_factor_time: Duration,
    pub extended_time: Duration,
}

/// How rows are computed: fixed for a solve.
pub struct RowSettings<'a> {
    pub scene: &'a Scene,
    pub accel: &'a Accel,
    pub plan: &'a Plan,
    pub formfactor: FormFactorSettings,
    pub renormalize: bool,
    pub hemicube: Option<&'a HemicubeTables>,
    pub caustics: &'a Caustics,
    pub progress: &'a dyn Progress,
}

impl Interactions {
    /// Computes the rows of `elements` (new leaves), reusing and filling `cache` for the form
    /// factors where given.
    pub fn grow(&mut self, rs: &RowSettings, mesh: &Mesh, elements: &[u32], cache: Option<&mut FormFactorCache>) {
        self.grow_form_factors(rs, mesh, elements, cache);
        self.grow_extended(rs, mesh, elements);
        // The same particles, binned into the leaves as they now are.
        if rs.caustics.landed() > 0 {
            self.caustic = rs.caustics.irradiance(mesh);
        }
        if !rs.scene.lights.is_empty() {
            let h = crate::punctual::irradiance(rs.scene, mesh, rs.accel, &rs.plan.panes, elements, rs.formfactor.receiver_samples);
            self.punctual.resize(mesh.elements.len(), glam::DVec3::ZERO);
            for (&e, v) in elements.iter().zip(h) {
                self.punctual[e as usize] = v;
            }
        }
    }

    fn grow_form_factors(&mut self, rs: &RowSettings, mesh: &Mesh, elements: &[u32], cache: Option<&mut FormFactorCache>) {
        let t = Instant::now();
        self.form_factors.resize(mesh.elements.len(), Row::new());
        let geometry = |e: u32| (mesh.elements[e as usize].polygon, mesh.elements[e as usize].rect);
        let missing: Vec<u32> = match &cache {
            Some(c) => elements.iter().copied().filter(|&e| !c.rows.contains_key(&geometry(e))).collect(),
            None => elements.to_vec(),
        };
        let ctx = formfactor::Context { mesh, accel: rs.accel, settings: rs.formfactor, counters: &self.counters, hemicube: rs.hemicube, panes: &rs.plan.panes };
        rs.progress.start("form factors", missing.len() as u64);
        let rows = formfactor::compute_rows(&ctx, &missing, rs.renormalize, rs.progress);
        rs.progress.finish();
        for (&e, row) in missing.iter().zip(rows) {
            self.form_factors[e as usize] = row;
        }
        if let Some(c) = cache {
            for &e in elements {
                match c.rows.get(&geometry(e)) {
                    Some(row) => self.form_factors[e as usize] = row.clone(),
                    None => {
                        c.rows.insert(geometry(e), self.form_factors[e as usize].clone());
                    }
                }
            }
            c.hits += elements.len() - missing.len();
            c.misses += missing.len();
        }
        self.form_factor_time += t.elapsed();
    }

    fn grow_extended(&mut self, rs: &RowSettings, mesh: &Mesh, elements: &[u32]) {
        if !rs.plan.has_extended() {
            return;
        }
        let t = Instant::now();
        self.extended.resize(mesh.elements.len(), ExtRow::default());
        let rows = extended::compute_rows(rs.plan, rs.scene, mesh, rs.accel, elements, rs.formfactor.receiver_samples, rs.formfactor.source_samples, &self.extended_counters, rs.progress);
        for (&e, row) in elements.iter().zip(rows) {
            self.extended[e as usize] = row;
        }
        self.extended_time += t.elapsed();
    }

    /// Drops the rows of `elements` (split: their children hold rows now).
    pub fn clear(&mut self, elements: &[u32]) {
        for &e in elements {
            self.form_factors[e as usize] = Row::new();
            if let Some(r) = self.extended.get_mut(e as usize) {
                *r = ExtRow::default();
            }
        }
    }

    /// The linear system of `leaves` over these rows.
    pub fn system<'a>(&'a self, mesh: &'a Mesh, leaves: &'a [u32]) -> System<'a> {
        System::new(mesh, leaves, &self.form_factors, &self.extended, &self.caustic, &self.punctual)
    }
}
