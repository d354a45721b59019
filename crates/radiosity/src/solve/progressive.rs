//! Progressive refinement (Cohen, Chen, Wallace & Greenberg 1988): the patch with the most
//! unshot power shoots it to every element that sees it, until the unshot power is a small
//! enough share of the total. The ambient term, (1 / (1 - mean reflectance)) times the
//! area-weighted mean unshot radiosity, stands in for the light not yet shot, for display only.

use glam::DVec3;

use super::{Solution, SolveSettings, Start, StepHook, System};

pub(super) fn solve(sys: &System, settings: &SolveSettings, start: Start, hook: StepHook) -> Solution {
    let patches = sys.patch_area.len();
    // Columns of the form-factor matrix: for each patch, who receives from it.
    let mut columns: Vec<Vec<(u32, DVec3)>> = vec![Vec::new(); patches];
    for k in 0..sys.leaves.len() {
        for &(j, f) in sys.row(k) {
            columns[j as usize].push((k as u32, DVec3::splat(f as f64)));
        }
        for &(j, f) in sys.extended_row(k) {
            columns[j as usize].push((k as u32, f.as_dvec3()));
        }
    }
    // For each leaf, the translucent leaves whose twin it is (empty unless the scene has any).
    let mut behind: Vec<Vec<u32>> = vec![Vec::new(); sys.leaves.len()];
    for (t, &k) in sys.twin.iter().enumerate() {
        if k != u32::MAX {
            behind[k as usize].push(t as u32);
        }
    }
    let mut b = start.radiosity.map(<[DVec3]>::to_vec).unwrap_or_else(|| sys.initial());
    let mut unshot = start.unshot.map(<[DVec3]>::to_vec).unwrap_or_else(|| sys.patch_radiosity(&b));
    let power = |u: &DVec3, a: f64| u.abs().element_sum() * a;
    let gain = sys.bounce_gain();
    let max_shots = settings.max_iterations.saturating_mul(patches.max(1));
    let mut shots = start.iterations;
    let mut error;
    let mut interrupted = false;
    loop {
        // Measure now and then: the full sums cost as much as a shot.
        if shots % 16 == 0 {
            let unshot_power: f64 = unshot.iter().zip(&sys.patch_area).map(|(u, a)| power(u, *a)).sum();
            // The unshot power over what the surfaces scatter (the emitters' own shot, the
            // unshot power is all scattered light), times the bounces it will still make.
            let scattered = sys.scattered_power(&b);
            error = if scattered > 0.0 { unshot_power / scattered * gain } else if unshot_power > 0.0 { f64::INFINITY } else { 0.0 };
            if error < settings.tolerance || shots >= max_shots {
                break;
            }
            if shots > start.iterations && hook(&b, Some(&unshot), shots, [-1.0; 3]) {
                interrupted = true;
                break;
            }
        }
        let (j, _) = unshot
            .iter()
            .zip(&sys.patch_area)
            .enumerate()
            .map(|(j, (u, a))| (j, power(u, *a)))
            .fold((0, -1.0), |best, cur| if cur.1 > best.1 { cur } else { best });
        let shoot = unshot[j];
        unshot[j] = DVec3::ZERO;
        for &(k, f) in &columns[j] {
            let k = k as usize;
            let irradiance = shoot * f;
            let received = sys.reflectance[k] * irradiance;
            b[k] += received;
            let p = sys.patch_of[k] as usize;
            unshot[p] += received * (sys.area[k] / sys.patch_area[p]);
            // Translucent: leaves on the other face behind this one transmit what it receives,
            // as in B_t = E_t + rho_t H_t + tau_t H_twin(t).
            for &t in &behind[k] {
                let t = t as usize;
                let transmitted = sys.transmittance[t] * irradiance;
                b[t] += transmitted;
                let q = sys.patch_of[t] as usize;
                unshot[q] += transmitted * (sys.area[t] / sys.patch_area[q]);
            }
        }
        shots += 1;
    }
    if settings.ambient && !interrupted {
        let total_area: f64 = sys.patch_area.iter().sum();
        let rho = sys.mean_reflectance();
        let mean_unshot = unshot.iter().zip(&sys.patch_area).map(|(u, a)| *u * *a).sum::<DVec3>() / total_area.max(f64::MIN_POSITIVE);
        let ambient = mean_unshot / (DVec3::ONE - rho).max(DVec3::splat(1e-4));
        for (k, v) in b.iter_mut().enumerate() {
            *v += sys.reflectance[k] * ambient;
        }
    }
    Solution { radiosity: b, iterations: shots, error_estimate: error, converged: error < settings.tolerance, interrupted }
}
