//! Solvers on analytic and oracle systems: the furnace identity B = E / (1 - R), iterative
//! solvers against the direct solve, near-lossless rooms, energy balance, the ambient term.

mod common;

use std::f64::consts::PI;

use common::*;
use radray_radiosity::formfactor::Method;
use radray_radiosity::mesh::MeshSizes;
use radray_radiosity::solve::Solver;
use radray_radiosity::{RadiositySolution, Settings};
use radray_scenegen::scenes;

fn coarse(method: Method, solver: Solver) -> Settings {
    let mut s = settings(method);
    s.sizes = MeshSizes { patch: 0.15, element: 0.06 };
    s.solve.solver = solver;
    s.solve.ambient = false;
    s.solve.tolerance = 1e-5;
    s.solve.max_iterations = 200_000;
    s
}

/// Every leaf's radiosity, all channels, relative to `expected`: the worst deviation.
fn worst_deviation(solution: &RadiositySolution, expected: f64) -> f64 {
    solution.leaves().iter().map(|&e| solution.radiosity()[e as usize].to_array().iter().map(|&b| (b as f64 / expected - 1.0).abs()).fold(0.0, f64::max)).fold(0.0, f64::max)
}

#[test]
fn furnace_identity_for_every_solver_and_method() {
    // Reflectance 0.5 and emitted radiance 1 everywhere: B = pi / (1 - 0.5) on every element.
    for method in Method::ALL {
        for solver in Solver::ALL {
            let (_, solution) = solve_scene(&scenes::furnace(0.5, 1.0), &coarse(method, solver));
            let worst = worst_deviation(&solution, 2.0 * PI);
            println!("furnace {} {}: worst {worst:.2e} after {} iterations", method.label(), solver.label(), solution.stats.iterations);
            assert!(worst < 0.005, "{} {}: worst deviation {worst}", method.label(), solver.label());
        }
    }
}

#[test]
fn near_lossless_furnace_converges_without_overshoot() {
    for reflectance in [0.99f32, 0.999] {
        let expected = PI / (1.0 - reflectance as f64);
        for solver in [Solver::GaussSeidel, Solver::Progressive] {
            let mut s = coarse(Method::Analytic, solver);
            s.sizes = MeshSizes { patch: 0.25, element: 0.12 };
            s.solve.tolerance = 1e-4;
            let (_, solution) = solve_scene(&scenes::furnace(reflectance, 1.0), &s);
            let worst = worst_deviation(&solution, expected);
            let max = solution.leaves().iter().map(|&e| solution.radiosity()[e as usize].max_element() as f64).fold(0.0, f64::max);
            println!("R = {reflectance}, {}: worst {worst:.2e}, {} iterations, converged {}", solver.label(), solution.stats.iterations, solution.stats.converged);
            assert!(solution.stats.converged);
            // The solvers stop at --tolerance 1e-4: measured worst 5.0e-5 (Gauss-Seidel) and
            // 1.0e-4 (progressive) at both reflectances.
            let measured = if solver == Solver::GaussSeidel { 5.02e-5 } else { 1.00e-4 };
            bound::exact(&format!("near-lossless furnace R {reflectance}, {}: worst element", solver.label()), worst, measured);
            // Both solvers approach from below: never more than the exact value.
            assert!(max <= expected * (1.0 + 1e-6), "overshoot: {max} > {expected}");
        }
    }
}

#[test]
fn iterative_solvers_agree_with_the_direct_solve() {
    for method in Method::ALL {
        let direct = solve_scene(&scenes::cornell(), &coarse(method, Solver::Direct)).1;
        let scale = direct.leaves().iter().map(|&e| direct.radiosity()[e as usize].element_sum() as f64).sum::<f64>() / (3 * direct.leaves().len()) as f64;
        for solver in [Solver::GaussSeidel, Solver::Progressive] {
            let it = solve_scene(&scenes::cornell(), &coarse(method, solver)).1;
            assert_eq!(it.leaves(), direct.leaves());
            let worst = it.leaves().iter().map(|&e| (it.radiosity()[e as usize] - direct.radiosity()[e as usize]).abs().max_element() as f64).fold(0.0, f64::max) / scale;
            println!("{} {} vs direct: worst difference {worst:.2e} of the mean, {} iterations", method.label(), solver.label(), it.stats.iterations);
            assert!(worst < 1e-3, "{} {}: {worst}", method.label(), solver.label());
        }
    }
}

#[test]
fn closed_room_keeps_energy_balance() {
    // One emitting wall, every surface of reflectance R: sum A B = sum A E / (1 - R), because in
    // a closed room every patch's light is received somewhere.
    let r = 0.8f32;
    let b = lit_cube(r, 3);
    for method in Method::ALL {
        let (_, solution) = solve_scene(&b, &coarse(method, Solver::GaussSeidel));
        let ratio = energy_ratio(&solution, r as f64);
        println!("{} energy balance: {ratio:.5}", method.label());
        assert!((ratio - 1.0).abs() < 0.005, "{}: {ratio}", method.label());
    }
}

#[test]
fn ambient_term_brings_an_early_stop_closer_to_the_answer() {
    let exact = solve_scene(&scenes::cornell(), &coarse(Method::Analytic, Solver::Direct)).1;
    let mean = |s: &RadiositySolution| s.leaves().iter().map(|&e| s.mesh().elements[e as usize].area * s.radiosity()[e as usize].y as f64).sum::<f64>();
    let target = mean(&exact);
    let mut errors = Vec::new();
    for ambient in [false, true] {
        let mut s = coarse(Method::Analytic, Solver::Progressive);
        s.solve.tolerance = 0.3;
        s.solve.ambient = ambient;
        let early = solve_scene(&scenes::cornell(), &s).1;
        errors.push((mean(&early) / target - 1.0).abs());
    }
    println!("early stop, mean radiosity error: without ambient {:.4}, with {:.4}", errors[0], errors[1]);
    assert!(errors[1] < 0.5 * errors[0]);
}
