//! Display of the radiosity mesh: continuous across T-junctions left by adaptive subdivision,
//! never blended across a crease, and constant elements when asked.

mod common;

use common::*;
use glam::DVec2;
use radray_radiosity::{NoProgress, Settings};
use radray_scenegen::scenes;

fn cornell() -> (radray_scene::Scene, radray_radiosity::RadiositySolution) {
    let scene = load(&scenes::cornell());
    let accel = accel(&scene);
    let solution = radray_radiosity::solve(&scene, &accel, &Settings::default(), &NoProgress).unwrap();
    (scene, solution)
}

#[test]
fn no_cracks_where_refined_elements_meet_coarse_ones() {
    let (_, sol) = cornell();
    assert!(sol.stats.refinement_rounds > 0, "the Cornell box refines at default settings");
    let mesh = &sol.mesh();
    let mean = sol.leaves().iter().map(|&e| sol.radiosity()[e as usize].y as f64).sum::<f64>() / sol.leaves().len() as f64;
    let (mut checked, mut worst) = (0usize, 0.0f64);
    for &e in sol.leaves() {
        let el = &mesh.elements[e as usize];
        let [u0, v0, u1, v1] = mesh.uv_rect(el.polygon, el.rect);
        let eps = 1e-9;
        // Along the element's right and top edges, compare the display just inside and just outside.
        for k in 1..8 {
            let f = k as f64 / 8.0;
            for (inside, outside) in [
                (DVec2::new(u1 - eps, v0 + f * (v1 - v0)), DVec2::new(u1 + eps, v0 + f * (v1 - v0))),
                (DVec2::new(u0 + f * (u1 - u0), v1 - eps), DVec2::new(u0 + f * (u1 - u0), v1 + eps)),
            ] {
                if outside.x >= 1.0 || outside.y >= 1.0 {
                    continue;
                }
                let a = sol.at_uv(el.polygon, inside, true);
                let b = sol.at_uv(el.polygon, outside, true);
                if mesh.elements[a.element as usize].level == mesh.elements[b.element as usize].level {
                    continue;
                }
                checked += 1;
                worst = worst.max((a.radiosity - b.radiosity).abs().max_element() as f64 / mean);
            }
        }
    }
    println!("{checked} points on edges between levels, worst jump {worst:.2e} of the mean");
    assert!(checked > 100);
    assert!(worst < 1e-4, "a crack: the display jumps by {worst} of the mean");
}

#[test]
fn vertices_on_a_crease_average_only_their_own_face() {
    // The floor's boundary vertices touch the walls (a crease). Their display values must be the
    // area-weighted mean of the floor's own elements there: had the walls' elements been averaged
    // in, the red wall's colour would be painted along the floor's edge.
    let (scene, sol) = cornell();
    let mesh = &sol.mesh();
    let floor = mesh.polygons.iter().position(|p| scene.surfaces[p.surface as usize].name == "floor").unwrap() as u32;
    let [lu, lv] = mesh.polygons[floor as usize].lattice();
    let mut at: std::collections::HashMap<(u32, u32), Vec<(u32, usize)>> = std::collections::HashMap::new();
    for &e in sol.leaves() {
        let el = &mesh.elements[e as usize];
        if el.polygon != floor {
            continue;
        }
        let [u0, v0, u1, v1] = el.rect;
        for (k, c) in [(u0, v0), (u1, v0), (u1, v1), (u0, v1)].into_iter().enumerate() {
            at.entry(c).or_default().push((e, k));
        }
    }
    let mut checked = 0;
    for (&(iu, iv), sharing) in &at {
        let on_boundary = iu == 0 || iv == 0 || iu == lu || iv == lv;
        let corner = (iu == 0 || iu == lu) && (iv == 0 || iv == lv);
        // Whole vertices only: two elements on an edge, one at a corner (not T-junctions).
        if !on_boundary || sharing.len() != if corner { 1 } else { 2 } {
            continue;
        }
        let (mut sum, mut area) = (glam::DVec3::ZERO, 0.0);
        for &(e, _) in sharing {
            let el = &mesh.elements[e as usize];
            sum += sol.radiosity()[e as usize].as_dvec3() * el.area;
            area += el.area;
        }
        let expected = sum / area;
        for &(e, k) in sharing {
            let shown = sol.corners()[e as usize][k].as_dvec3();
            assert!((shown - expected).abs().max_element() <= 1e-5 * expected.max_element().max(1e-3), "floor vertex ({iu}, {iv}) shows {shown:?}, its own elements average {expected:?}");
        }
        checked += 1;
    }
    println!("{checked} boundary vertices of the floor checked");
    assert!(checked > 50);
}

#[test]
fn interpolate_none_shows_constant_elements() {
    let (_, sol) = cornell();
    for &e in sol.leaves().iter().step_by(37) {
        let el = &sol.mesh().elements[e as usize];
        let [u0, v0, u1, v1] = sol.mesh().uv_rect(el.polygon, el.rect);
        let p = sol.at_uv(el.polygon, DVec2::new(0.3 * u0 + 0.7 * u1, 0.6 * v0 + 0.4 * v1), false);
        assert_eq!(p.element, e);
        assert_eq!(p.radiosity, sol.radiosity()[e as usize]);
    }
}
