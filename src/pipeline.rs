//! What the commands share: loading a scene (or the embedded default), building its BVH, and
//! solving pass one with progress, checkpoints and the form-factor cache, reporting as it goes.

use std::path::Path;
use std::time::Instant;

use anyhow::{bail, Context, Result};
use radray_radiosity::{Prepared, Run, Settings};
use radray_scene::Scene;

use crate::args::CheckpointOptions;
use crate::{checkpoint, progress, Log};

/// The Cornell box with a mirror and a glass sphere, rendered when no scene is given.
const DEFAULT_SCENE: &[u8] = include_bytes!("../scenes/cornell-mirror-glass.glb");

pub fn load_scene(path: Option<&Path>, input: &crate::args::InputOptions, log: &Log, warn: bool) -> Result<Scene> {
    let mut scene = match path {
        Some(p) => radray_scene::load(p)?,
        None => radray_scene::load_slice(DEFAULT_SCENE, "cornell-mirror-glass.glb (embedded default scene)", None)?,
    };
    let units = input.light_units.units();
    scene.convert_lights(units);
    if units == radray_scene::LightUnits::File && scene.from_blender() && !scene.lights.is_empty() {
        scene.warnings.push("the file was exported by Blender, whose glTF exporter converts its lamps by its \"Lighting Mode\" (by default to 683 lm per W) but not its emissive surfaces: read it with --light-units blender-standard (or the mode it was exported in) for one scale".into());
    }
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

pub fn accel_for(scene: &Scene) -> radray_accel::Accel {
    radray_radiosity::accel_for(scene)
}

/// Marks a run stopped by a signal (or the test hook): exit code 130 for SIGINT, 143 for
/// SIGTERM.
#[derive(Debug)]
pub struct Interrupted {
    pub message: String,
    pub exit_code: u8,
}

impl Interrupted {
    /// The run stopped `during` a stage (by the signal received; the test hook counts as
    /// SIGINT), with `saved` saying what was kept.
    pub fn new(during: &str, saved: &str) -> Interrupted {
        let signal = crate::signals::requested();
        let name = signal.map_or("SIGINT (test hook)", |s| s.name());
        Interrupted { message: format!("{name}: interrupted during {during}; {saved}"), exit_code: signal.map_or(130, |s| s.exit_code()) }
    }
}

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for Interrupted {}

/// Removes the checkpoint once the run it served has finished (its outputs written).
pub fn finish_checkpoint(checkpoint: &CheckpointOptions) {
    if let Some(path) = &checkpoint.checkpoint {
        let _ = std::fs::remove_file(path);
    }
}

pub fn solve(scene: &Scene, settings: &Settings, form_factor_cache: Option<&Path>, checkpoint: &CheckpointOptions, log: &Log) -> Result<(radray_radiosity::RadiositySolution, radray_accel::Accel)> {
    let t = Instant::now();
    let accel = accel_for(scene);
    log.info(format!("scene {}: {} triangles, {} surfaces; BVH built in {:.3} s", scene.source, scene.triangles.len(), scene.surfaces.len(), t.elapsed().as_secs_f64()));
    let prepared = Prepared::new(scene, settings)?;
    log.info(prepared.plan_text(scene, settings));
    if let Some(w) = radray_radiosity::scale_warning(scene, settings) {
        log.warn(&w);
    }
    let bar = progress::Bar::new(log.quiet);
    let control = checkpoint::FileControl::new(checkpoint.checkpoint.clone(), checkpoint.checkpoint_interval)?;
    let resume = match &checkpoint.checkpoint {
        Some(path) if path.exists() => {
            let bytes = std::fs::read(path).with_context(|| format!("cannot read the checkpoint {}", path.display()))?;
            let saved = radray_radiosity::persist::decode(&bytes).map_err(|e| anyhow::anyhow!("{}: cannot resume: {e}", path.display()))?;
            // A run stopped after its solve left the finished solution there.
            let finished = saved.checkpoint.is_none() && saved.settings_fingerprint == radray_radiosity::persist::settings_fingerprint(settings) && saved.scene_fingerprint == radray_radiosity::persist::scene_fingerprint(scene);
            if finished {
                let solution = radray_radiosity::RadiositySolution::from_bytes(scene, &bytes).map_err(|e| anyhow::anyhow!("{}: cannot resume: {e}", path.display()))?;
                log.info(format!("the checkpoint {} holds this scene's finished solve ({} elements): not solving again", path.display(), solution.leaves().len()));
                return Ok((solution, accel));
            }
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
    let run = Run { progress: &bar, control: &control, resume, cache: cache.as_mut() };
    let solution = match radray_radiosity::solve_prepared(prepared, scene, &accel, settings, run) {
        Ok(s) => s,
        Err(radray_radiosity::Error::Interrupted) => {
            control.finish_error()?;
            let saved = match &checkpoint.checkpoint {
                Some(p) => format!("the solver's state is in {} (run the same command to resume)", p.display()),
                None => "nothing was saved (--checkpoint FILE keeps the solver's state to resume from)".to_string(),
            };
            return Err(Interrupted::new("pass one", &saved).into());
        }
        Err(radray_radiosity::Error::BadFile(m)) => bail!("{}: cannot resume: {m}", checkpoint.checkpoint.as_deref().unwrap_or(Path::new("checkpoint")).display()),
        Err(e) => return Err(e.into()),
    };
    control.finish_error()?;
    // The finished solve replaces the solver's state until the whole run has finished
    // ([`finish_checkpoint`]): a run stopped after this point renders it without solving.
    if let Some(path) = &checkpoint.checkpoint {
        radray_image::atomic_write(path, |tmp| std::fs::write(tmp, solution.to_bytes_with_settings(scene, settings))).with_context(|| format!("cannot write the checkpoint {}", path.display()))?;
    }
    if let (Some(path), Some(c)) = (cache_path, &cache) {
        if solution.stats.strategy == "hierarchy" {
            let asked = c.link_hits + c.link_misses;
            let share = if asked > 0 { 100.0 * c.link_hits as f64 / asked as f64 } else { 0.0 };
            log.info(format!("form-factor cache {}: {} link transfers reused, {} computed ({share:.1}% reused)", path.display(), c.link_hits, c.link_misses));
        } else {
            log.info(format!("form-factor cache {}: {} rows reused, {} computed", path.display(), c.hits, c.misses));
        }
        radray_image::atomic_write(path, |tmp| std::fs::write(tmp, c.encode())).with_context(|| format!("cannot write {}", path.display()))?;
    }
    let s = &solution.stats;
    if s.strategy == "hierarchy" {
        log.info(format!(
            "hierarchy: {} links of {} bytes ({:.1} MB) and {} hidden pairs kept for the leaf gather, {} nodes ({} clusters), {} leaf elements; {} links refined after solves, {} refinement round(s)",
            s.links,
            s.link_bytes,
            (s.links * s.link_bytes) as f64 / 1e6,
            s.hidden_links,
            s.nodes,
            s.clusters,
            s.elements,
            s.refined_links,
            s.refinement_rounds
        ));
        let [emitted, base] = s.threshold_power;
        if base < emitted {
            let what = if s.local_scope { "the power that reaches the scene's detail" } else { "the power that reaches surfaces that scatter it" };
            log.info(format!("hierarchy: link threshold {} of {what}, {base:.4e} W ({:.1}% of the {emitted:.4e} W the lights give off)", settings.hierarchy.link_threshold, 100.0 * base / emitted));
        }
        let [gathered, whole] = s.gathered_receivers;
        if gathered > 0 {
            log.info(format!("hierarchy: {gathered} small receivers gathered the clusters around them by rays ({whole} the whole scene, through the mirrors too)"));
        }
        let budget = settings.hierarchy.memory_budget.map_or("no memory budget".to_string(), |b| format!("of a memory budget of {} MiB", b >> 20));
        log.info(format!("hierarchy memory: about {} MiB {budget}", s.footprint_bytes >> 20));
        let [built, listed, candidates, empty] = s.shafts;
        if built > 0 {
            let share = |n: usize| 100.0 * n as f64 / built as f64;
            log.info(format!(
                "shafts: {built} built for pairs' rays, {:.0}% empty (no ray cast), {:.0}% listed ({:.1} candidate triangles on average, tested directly or handed to the pairs they are refined into), {:.0}% too full to list (traced through the BVH)",
                share(empty),
                share(listed - empty),
                if listed > 0 { candidates as f64 / listed as f64 } else { 0.0 },
                share(built - listed)
            ));
        }
        if s.threshold_raised > 1.0 {
            log.warn(format!(
                "the links fit the memory budget only at {} times --link-threshold ({:e}): refined evenly to that threshold, each link may carry that much more power wrongly (a larger --memory-budget refines further)",
                s.threshold_raised,
                s.threshold_raised * settings.hierarchy.link_threshold
            ));
        }
        if s.budget_stopped_links > 0 {
            log.warn(format!(
                "refinement stopped at the memory budget: {} links stayed coarser than --link-threshold asks; they carry at most {:.1}% of the emitted power, each within its own coarse estimate's error (a larger --memory-budget refines them)",
                s.budget_stopped_links,
                100.0 * s.budget_stopped_power
            ));
        }
    }
    if let Some(wanted) = s.subdivision_capped {
        log.warn(format!(
            "adaptive subdivision stopped after {} round(s): splitting {wanted} more element(s) would pass the {} form factors radray holds; shadows and gradients stay as coarse as that round's elements (a larger --element-size, or --hierarchy on, reaches further)",
            s.refinement_rounds,
            radray_radiosity::patch_element::MAX_FORM_FACTOR_ENTRIES
        ));
    }
    let hierarchical = s.strategy == "hierarchy";
    if !hierarchical {
        log.info(format!(
            "pass one: {} polygons ({} merged quads), {} patches, {} elements after {} refinement round(s); {} form factors, {} extended, {:.1} M visibility rays ({} of {} patch pairs unoccluded)",
            s.polygons, s.merged_quads, s.patches, s.elements, s.refinement_rounds, s.form_factor_entries, s.extended_entries, s.rays as f64 / 1e6, s.unoccluded_pairs, s.patch_pairs
        ));
    }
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
            "extended: {} window pairs (visibility through panes), {} virtual patches{} seen through mirrors ({:.1} M unfolded rays), {:.1} M ray-cast paths{}",
            s.window_pairs,
            s.virtual_pairs,
            if s.virtual_clusters > 0 { format!(" and {} lumped virtual clusters", s.virtual_clusters) } else { String::new() },
            s.image_rays as f64 / 1e6,
            s.ray_cast_paths as f64 / 1e6,
            if s.caustic_particles > 0 { format!("; caustics: {:.2} M particles shot, {:.2} M landed, {:.3} s", s.caustic_particles as f64 / 1e6, s.caustic_landed as f64 / 1e6, s.time_caustics_s) } else { String::new() }
        ));
    }
    let interactions = if hierarchical { "links" } else { "form factors" };
    let leaf_gather = if s.strategy == "hierarchy" { format!(", leaf gather {:.3} s", s.time_leaf_gather_s) } else { String::new() };
    log.info(format!("times: mesh {:.3} s, {interactions} {:.3} s, extended {:.3} s, solve {:.3} s{leaf_gather}, display {:.3} s", s.time_mesh_s, s.time_form_factors_s, s.time_extended_s, s.time_solve_s, s.time_display_s));
    Ok((solution, accel))
}
