//! Gauss-Seidel gathering: each leaf in turn gathers from the current patch radiosities, and its
//! patch's radiosity is updated at once, so later leaves of the same sweep see the new value.

use glam::DVec3;

use super::{Convergence, Solution, SolveSettings, Start, StepHook, System};

pub(super) fn solve(sys: &System, settings: &SolveSettings, start: Start, hook: StepHook) -> Solution {
    let mut b: Vec<DVec3> = match start.radiosity {
        Some(s) => s.to_vec(),
        None => sys.emission.clone(),
    };
    let mut pb = sys.patch_radiosity(&b);
    let mut convergence = Convergence::new(1.0 - 1.0 / sys.bounce_gain(), sys.most_scattering(), start.convergence);
    let mut error = f64::INFINITY;
    let mut iterations = start.iterations;
    let mut interrupted = false;
    while iterations < settings.max_iterations {
        iterations += 1;
        let mut change = 0.0;
        for k in 0..b.len() {
            let gather = |k: usize| -> DVec3 { sys.gather(k, &pb) };
            let mut new = sys.emission[k] + sys.reflectance[k] * gather(k);
            // Translucent: what the other face receives comes through (Lambertian transmission).
            let t = sys.twin[k];
            if t != u32::MAX {
                new += sys.transmittance[k] * gather(t as usize);
            }
            let delta = new - b[k];
            let p = sys.patch_of[k] as usize;
            pb[p] += delta * (sys.area[k] / sys.patch_area[p]);
            change += delta.abs().element_sum() * sys.area[k];
            b[k] = new;
        }
        error = convergence.error(change, sys.scattered_power(&b));
        if error < settings.tolerance {
            break;
        }
        if hook(&b, None, iterations, convergence.state()) {
            interrupted = true;
            break;
        }
    }
    Solution { radiosity: b, iterations, error_estimate: error, converged: error < settings.tolerance, interrupted }
}
