//! Pass one's seam driven by hand: a strategy's operations called one by one, as the driver
//! calls them, against oracles. A second strategy (the hierarchy) is checked by the same steps.

mod common;

use common::*;
use glam::DVec3;
use radray_radiosity::solve::Start;
use radray_radiosity::strategy::{Inputs, Strategy};
use radray_radiosity::{NoProgress, PatchElement, Prepared, Settings};
use radray_scenegen::scenes;

/// Builds the strategy, its interactions, and gathers once from emission.
fn gathered<'a>(prepared: Prepared, inputs: &Inputs<'a>) -> (PatchElement<'a>, Vec<DVec3>) {
    let mut strategy = PatchElement::new(prepared.mesh, inputs, None);
    strategy.build_interactions(inputs).unwrap();
    let solution = strategy.gather(inputs, Start::default(), &mut |_, _, _, _| false).unwrap();
    assert!(solution.converged && !solution.interrupted);
    assert_eq!(solution.radiosity.len(), strategy.leaves().len());
    (strategy, solution.radiosity)
}

#[test]
fn a_gather_through_the_seam_meets_the_furnace_identity() {
    // Every wall emits L_e = 1 and reflects 0.5: B = pi L_e / (1 - 0.5) everywhere.
    let scene = load(&scenes::furnace(0.5, 1.0));
    let accel = accel(&scene);
    let mut settings = Settings::default();
    settings.solve.tolerance = 1e-6;
    let prepared = Prepared::new(&scene, &settings).unwrap();
    let plan = prepared.plan.clone();
    let inputs = Inputs { scene: &scene, accel: &accel, settings: &settings, plan: &plan, caustics: &Default::default(), progress: &NoProgress };
    let (mut strategy, b) = gathered(prepared, &inputs);
    let expected = std::f64::consts::PI * 2.0;
    let worst = b.iter().map(|v| (v.max_element() / expected - 1.0).abs().max((v.min_element() / expected - 1.0).abs())).fold(0.0, f64::max);
    assert!(worst < 5e-3, "worst leaf off by {worst}");
    // A uniform solution has nothing to refine.
    let solution = strategy.gather(&inputs, Start { radiosity: Some(&b), ..Start::default() }, &mut |_, _, _, _| false).unwrap();
    assert!(strategy.refine(&inputs, &solution).unwrap().is_none());
}

#[test]
fn refinement_through_the_seam_grows_the_leaves_and_regathers_from_the_parents() {
    let scene = load(&scenes::cornell());
    let accel = accel(&scene);
    let mut settings = Settings::draft();
    settings.refine.max_rounds = 1;
    let prepared = Prepared::new(&scene, &settings).unwrap();
    let plan = prepared.plan.clone();
    let inputs = Inputs { scene: &scene, accel: &accel, settings: &settings, plan: &plan, caustics: &Default::default(), progress: &NoProgress };
    let (mut strategy, b) = gathered(prepared, &inputs);
    let before = strategy.leaves().len();
    let solution = radray_radiosity::solve::Solution { radiosity: b, iterations: 0, error_estimate: 0.0, converged: true, interrupted: false };
    let start = strategy.refine(&inputs, &solution).unwrap().expect("the Cornell box refines at its shadows");
    assert!(strategy.leaves().len() > before);
    assert_eq!(start.len(), strategy.leaves().len(), "one start value per new leaf");
    assert_eq!(strategy.history().round, 1);
    // The rounds are spent: the next refine changes nothing.
    let again = strategy.gather(&inputs, Start { radiosity: Some(&start), ..Start::default() }, &mut |_, _, _, _| false).unwrap();
    assert!(strategy.refine(&inputs, &again).unwrap().is_none());
    // What finish exposes for display and persistence is what the solve through the driver gives.
    let mut stats = radray_radiosity::Stats::default();
    let leaves = strategy.leaves().to_vec();
    let finished = strategy.finish(&again.radiosity, &mut stats);
    assert_eq!(finished.leaves, leaves);
    assert_eq!(finished.irradiance.len(), leaves.len());
    let driven = radray_radiosity::solve(&scene, &accel, &settings, &NoProgress).unwrap();
    assert_eq!(driven.leaves(), &leaves[..]);
    for (k, &e) in leaves.iter().enumerate() {
        assert_eq!(driven.radiosity()[e as usize], again.radiosity[k].as_vec3(), "leaf {e}");
    }
}
