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
    // (The floor is cut along the blocks' feet into several polygons: their vertices against
    // the walls at x = 0, z = 0 and z = 0.5592 are the crease's.)
    let (scene, sol) = cornell();
    let mesh = &sol.mesh();
    let floors: Vec<u32> = (0..mesh.polygons.len() as u32).filter(|&p| scene.surfaces[mesh.polygons[p as usize].surface as usize].name == "floor").collect();
    let mut at: std::collections::HashMap<(u32, u32, u32), Vec<(u32, usize)>> = std::collections::HashMap::new();
    for &e in sol.leaves() {
        let el = &mesh.elements[e as usize];
        if !floors.contains(&el.polygon) {
            continue;
        }
        let [u0, v0, u1, v1] = el.rect;
        for (k, c) in [(u0, v0), (u1, v0), (u1, v1), (u0, v1)].into_iter().enumerate() {
            at.entry((el.polygon, c.0, c.1)).or_default().push((e, k));
        }
    }
    // Where two floor polygons meet, the display averages them both (one surface, one plane):
    // such vertices are left out.
    let key = |p: glam::DVec3| (p * 1e6).round().as_i64vec3().to_array();
    let mut polygons_at: std::collections::HashMap<[i64; 3], std::collections::HashSet<u32>> = std::collections::HashMap::new();
    for &(polygon, iu, iv) in at.keys() {
        polygons_at.entry(key(mesh.lattice_point(polygon, iu, iv))).or_default().insert(polygon);
    }
    let mut checked = 0;
    for (&(polygon, iu, iv), sharing) in &at {
        if polygons_at[&key(mesh.lattice_point(polygon, iu, iv))].len() > 1 {
            continue;
        }
        let [lu, lv] = mesh.polygons[polygon as usize].lattice();
        let on_boundary = iu == 0 || iv == 0 || iu == lu || iv == lv;
        let corner = (iu == 0 || iu == lu) && (iv == 0 || iv == lv);
        let p = mesh.lattice_point(polygon, iu, iv);
        let at_wall = p.x < 1e-4 || p.z < 1e-4 || p.z > 0.5592 - 1e-4;
        // Whole vertices only: two elements on an edge, one at a corner (not T-junctions).
        if !on_boundary || !at_wall || corner || sharing.len() != 2 {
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
