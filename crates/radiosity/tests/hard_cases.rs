//! Numerically hard scenes, each against an analytic or independent expectation: seams that
//! must not leak, patches nearly touching, slivers, very different sizes, extreme emitters, and
//! random enclosures (property tests).

mod common;

use common::*;
use proptest::prelude::*;
use radray_radiosity::formfactor::Method;
use radray_radiosity::mesh::MeshSizes;
use radray_radiosity::{NoProgress, RadiositySolution};
use radray_scenegen::{scenes, GltfBuilder, MaterialDef};

fn surface_of<'a>(scene: &'a radray_scene::Scene, sol: &RadiositySolution, e: u32) -> &'a str {
    let poly = &sol.mesh().polygons[sol.mesh().elements[e as usize].polygon as usize];
    &scene.surfaces[poly.surface as usize].name
}

/// The noise floor of the figures below: they are printed and were read to 6 or 7 digits, and
/// an exact figure of 0 would leave no room for a rounding's change.
const PRINTED: f64 = 2e-6;

fn translate(q: [[f32; 3]; 4], d: [f32; 3]) -> [[f32; 3]; 4] {
    q.map(|p| [p[0] + d[0], p[1] + d[1], p[2] + d[2]])
}

/// A bright furnace room with a closed dark box floating inside it, its six walls separate quads
/// meeting at their edges.
fn dark_box_in_bright_room() -> GltfBuilder {
    let mut b = scenes::furnace(0.5, 1.0);
    let dark = b.material(MaterialDef::diffuse("dark", [0.5; 3]));
    let walls = scenes::inward_cube_faces(0.2).to_vec();
    let walls: Vec<_> = walls.into_iter().map(|q| translate(q, [0.1, -0.15, 0.05])).collect();
    b.quads("dark_box", &walls, Some(dark));
    b
}

#[test]
fn light_does_not_leak_through_seams() {
    // Six separate walls meeting exactly at their edges. (Walls that cross and overhang each other
    // are a different matter: elements and patches straddling the crossing line average in the
    // light outside, since radray does not split polygons along intersections.)
    for method in Method::ALL {
        let mut s = settings(method);
        s.sizes = MeshSizes { patch: 0.1, element: 0.04 };
        let (scene, sol) = solve_scene(&dark_box_in_bright_room(), &s);
        let inside = sol.leaves().iter().filter(|&&e| surface_of(&scene, &sol, e) == "dark_box");
        let worst = inside.map(|&e| sol.irradiance()[e as usize].max_element()).fold(0.0f32, f32::max);
        println!("{}: worst irradiance inside the dark box {worst:e} (outside about {:.3})", method.label(), 2.0 * std::f32::consts::PI);
        assert_eq!(worst, 0.0, "{}: light leaked in", method.label());
    }
}

#[test]
fn nearly_touching_patches_stay_finite_and_right() {
    // Two unit squares facing each other at a gap of 1e-6 of their size: F is nearly 1.
    for gap in [1e-6f32, 1e-3] {
        let emitter = [[0.0, gap, 0.0], [1.0, gap, 0.0], [1.0, gap, 1.0], [0.0, gap, 1.0]];
        let receiver = [[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [1.0, 0.0, 0.0]];
        let exact = parallel_rectangles(1.0, 1.0, gap as f64);
        for method in Method::ALL {
            let f = receiver_form_factor(&pair(emitter, receiver), &settings(method));
            println!("gap {gap:e}, {}: {f:.7} vs {exact:.7}", method.label());
            assert!(f.is_finite() && f <= 1.0 + 1e-6, "{}: {f}", method.label());
            // Measured: 2e-6 at a gap of 1e-6 (every method gives 1); 5.0e-4, 1.1e-5 and
            // 1.85e-3 at 1e-3.
            let figures = if gap < 1e-5 { [2.0e-6; 3] } else { [5.01e-4, 1.11e-5, 1.845e-3] };
            bound::check(&format!("parallel squares at a gap of {gap:e}, {}", method.label()), rel(f, exact), measured(method, figures), PRINTED, bound::MARGIN);
        }
    }
    // Meeting only at a corner: perpendicular squares touching at one vertex.
    let emitter = [[1.0, 0.0, 1.0], [2.0, 0.0, 1.0], [2.0, 1.0, 1.0], [1.0, 1.0, 1.0]];
    let receiver = [[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [1.0, 0.0, 0.0]];
    for method in Method::ALL {
        let f = receiver_form_factor(&pair(emitter, receiver), &settings(method));
        assert!(f.is_finite() && (0.0..0.05).contains(&f), "corner {}: {f}", method.label());
    }
}

#[test]
fn closed_slab_of_extreme_aspect_ratio_closes() {
    // A closed box 1 x 1 x 1e-3: its side walls are slivers of aspect ratio 1000 (elements to 1e4).
    let mut b = GltfBuilder::new();
    let m = b.material(MaterialDef::diffuse("black", [0.0; 3]));
    let faces: Vec<_> = scenes::inward_cube_faces(0.5).iter().map(|q| q.map(|p| [p[0], p[1] * 1e-3, p[2]])).collect();
    b.quads("slab", &faces, Some(m));
    let scene = load(&b);
    for method in Method::ALL {
        let (_, _, rows) = rows(&scene, &settings(method), MeshSizes { patch: 0.1, element: 0.05 });
        let sums: Vec<f64> = rows.iter().map(|r| r.iter().map(|x| x.1 as f64).sum()).collect();
        assert!(sums.iter().all(|s| s.is_finite()));
        let mean = sums.iter().sum::<f64>() / sums.len() as f64;
        println!("slab {}: mean row sum {mean:.5} over {} elements", method.label(), sums.len());
        // Measured 0.99835 (ray casting), 1.00000 (the hemicube and the analytic method close
        // by renormalisation).
        bound::check(&format!("slab's mean row sum, {}", method.label()), (mean - 1.0).abs(), measured(method, [1.65e-3, 0.0, 0.0]), PRINTED * 5.0, bound::MARGIN);
    }
}

#[test]
fn sliver_receiver_matches_quadrature_of_the_exact_point_form_factor() {
    // A 1 x 1e-4 strip (aspect 1e4) under a 1 x 1 emitter at height 0.5, centred.
    let (w, h) = (1e-4f32, 0.5f32);
    let emitter = [[-0.5, h, -0.5], [0.5, h, -0.5], [0.5, h, 0.5], [-0.5, h, 0.5]];
    let receiver = [[-0.5, 0.0, -w / 2.0], [-0.5, 0.0, w / 2.0], [0.5, 0.0, w / 2.0], [0.5, 0.0, -w / 2.0]];
    // Independent oracle: Howell's point-to-rectangle-corner form factor summed over the four
    // quadrants around each point, integrated along the strip by the midpoint rule.
    let n = 4000;
    let exact: f64 = (0..n)
        .map(|i| {
            let x = -0.5 + (i as f64 + 0.5) / n as f64;
            let (a1, a2) = (0.5 - x, 0.5 + x);
            2.0 * (point_to_rectangle_corner(a1, 0.5, h as f64) + point_to_rectangle_corner(a2, 0.5, h as f64))
        })
        .sum::<f64>()
        / n as f64;
    for method in Method::ALL {
        let f = receiver_form_factor(&pair(emitter, receiver), &settings(method));
        println!("sliver {}: {f:.6} vs {exact:.6}", method.label());
        // Measured 0.479424, 0.479711 and 0.479446 against 0.479364.
        bound::check(&format!("sliver receiver, {}", method.label()), rel(f, exact), measured(method, [1.25e-4, 7.24e-4, 1.71e-4]), PRINTED, bound::MARGIN);
    }
}

#[test]
fn very_different_sizes_side_by_side() {
    // A 1 cm lamp facing a 10 m floor from 1 m up: F(floor -> lamp) = (A_lamp / A_floor) F(lamp -> floor),
    // and F(lamp -> floor) is (nearly) the point form factor to the 10 x 10 square.
    let s = 0.005f32;
    let emitter = [[-s, 1.0, -s], [s, 1.0, -s], [s, 1.0, s], [-s, 1.0, s]];
    let receiver = [[-5.0, 0.0, -5.0], [-5.0, 0.0, 5.0], [5.0, 0.0, 5.0], [5.0, 0.0, -5.0]];
    let lamp_to_floor = 4.0 * point_to_rectangle_corner(5.0, 5.0, 1.0);
    let exact = (4.0 * (s as f64).powi(2) / 100.0) * lamp_to_floor;
    for method in Method::ALL {
        let f = receiver_form_factor(&pair(emitter, receiver), &settings(method));
        println!("tiny lamp over a big floor, {}: {f:.4e} vs {exact:.4e}", method.label());
        // The hemicube aliases a source smaller than its pixels: from 1 m the lamp covers 0.4 of a
        // 128-pixel hemicube's pixel, from the floor's far corners a hundredth, so its estimate
        // rests on a few dozen pixel hits (Wallace et al. 1989 shoot small lights by ray casting
        // for this reason). It stays finite and unbiased on average; the others resolve it.
        // Measured 9.7411e-7, 1.0295e-6 and 9.7361e-7 against 9.6834e-7.
        bound::check(&format!("tiny lamp over a big floor, {}", method.label()), rel(f, exact), measured(method, [5.96e-3, 6.32e-2, 5.44e-3]), PRINTED, bound::MARGIN);
    }
}

#[test]
fn emitters_a_billion_apart_stay_bounded_and_balanced() {
    let r = 0.5f32;
    let mut b = GltfBuilder::new();
    let wall = b.material(MaterialDef::diffuse("wall", [r; 3]));
    let hot = b.material(MaterialDef::emitter("hot", [r; 3], [1e6; 3]));
    let dim = b.material(MaterialDef::emitter("dim", [r; 3], [1e-3; 3]));
    let f = scenes::inward_cube_faces(0.5);
    b.quads("hot", &f[0..1], Some(hot));
    b.quads("dim", &f[1..2], Some(dim));
    b.quads("walls", &f[2..6], Some(wall));
    for method in Method::ALL {
        let (scene, sol) = solve_scene(&b, &settings(method));
        for &e in sol.leaves() {
            let el = &sol.mesh().elements[e as usize];
            let bv = sol.radiosity()[e as usize];
            assert!(bv.is_finite() && bv.min_element() >= 0.0, "{}: element {e} has {bv:?}", method.label());
            if surface_of(&scene, &sol, e) == "dim" {
                assert!(bv.x as f64 >= el.emission.x as f64 * (1.0 - 1e-6));
            }
        }
        let ratio = energy_ratio(&sol, r as f64);
        println!("1e6 and 1e-3 emitters, {}: energy ratio {ratio:.6}", method.label());
        // Measured 0.999868, 0.999928 and 0.999879.
        bound::check(&format!("emitters a billion apart: energy, {}", method.label()), (ratio - 1.0).abs(), measured(method, [1.32e-4, 7.2e-5, 1.21e-4]), PRINTED, bound::MARGIN);
    }
}

/// A closed axis-aligned room with sides `size`, optionally with a box inside it, every surface
/// of reflectance `r` and one wall emitting.
fn random_enclosure(size: [f32; 3], inner: Option<([f32; 3], f32)>, r: f32) -> GltfBuilder {
    let mut b = GltfBuilder::new();
    let wall = b.material(MaterialDef::diffuse("wall", [r; 3]));
    let lamp = b.material(MaterialDef::emitter("lamp", [r; 3], [1.0; 3]));
    let faces: Vec<_> = scenes::inward_cube_faces(0.5).iter().map(|q| q.map(|p| [p[0] * size[0], p[1] * size[1], p[2] * size[2]])).collect();
    b.quads("lamp", &faces[3..4], Some(lamp));
    b.quads("room", &[faces[0], faces[1], faces[2], faces[4], faces[5]], Some(wall));
    if let Some((centre, half)) = inner {
        let outward: Vec<_> = scenes::inward_cube_faces(half).iter().map(|q| {
            let q = translate(*q, [centre[0] * size[0], centre[1] * size[1], centre[2] * size[2]]);
            [q[3], q[2], q[1], q[0]]
        }).collect();
        b.quads("block", &outward, Some(wall));
    }
    b
}

proptest! {
    // Four random rooms a run (each runs every method twice): proptest draws new ones each run.
    #![proptest_config(ProptestConfig { cases: 4, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn random_enclosures_close_and_conserve_energy(
        sx in 0.3f32..3.0, sy in 0.3f32..3.0, sz in 0.3f32..3.0,
        with_block in any::<bool>(),
        cx in -0.2f32..0.2, cy in -0.2f32..0.2, cz in -0.2f32..0.2,
        r in 0.1f32..0.9,
    ) {
        let half = 0.12 * sx.min(sy).min(sz);
        let b = random_enclosure([sx, sy, sz], with_block.then_some(([cx, cy, cz], half)), r);
        let scene = load(&b);
        for method in Method::ALL {
            let mut s = settings(method);
            s.sizes = MeshSizes { patch: 0.15, element: 0.08 };
            s.renormalize = radray_radiosity::Renormalize::Off;
            // Closure, every row.
            let (_, _, rows) = rows(&scene, &s, s.sizes);
            let sums: Vec<f64> = rows.iter().map(|r| r.iter().map(|x| x.1 as f64).sum()).collect();
            let mean = sums.iter().sum::<f64>() / sums.len() as f64;
            prop_assert!((mean - 1.0).abs() < 0.01, "{}: mean row sum {}", method.label(), mean);
            // Energy: sum A B = sum A E / (1 - R) in a closed room of uniform reflectance. It
            // needs reciprocity as well as closure, so elements must be integrated finely
            // enough where they are as wide as the room (see the regression test below).
            s.renormalize = radray_radiosity::Renormalize::On;
            s.formfactor.receiver_samples = 6;
            let sol = radray_radiosity::solve(&scene, &accel(&scene), &s, &NoProgress).unwrap();
            let ratio = energy_ratio(&sol, r as f64);
            prop_assert!((ratio - 1.0).abs() < 0.01, "{}: energy ratio {}", method.label(), ratio);
        }
    }
}

/// The case proptest found (a 0.3 x 2.29 x 0.3 m shaft, reflectance 0.72): with 2x2 receiver
/// points per element the energy came out 2.9% low for every method, because elements as wide
/// as the shaft are poorly integrated next to its corners (the rows still close, by
/// renormalisation, but reciprocity does not hold); at 6x6 points it balances (measured
/// 0.9717, 0.9845, 0.9934, 1.0001 at 2, 3, 4 and 6 points for ray casting).
#[test]
fn regression_tall_narrow_shaft_conserves_energy_with_enough_receiver_points() {
    let r = 0.71903545;
    let scene = load(&random_enclosure([0.3, 2.287719, 0.3], None, r));
    for method in Method::ALL {
        let mut s = settings(method);
        s.sizes = MeshSizes { patch: 0.15, element: 0.08 };
        s.renormalize = radray_radiosity::Renormalize::On;
        s.formfactor.receiver_samples = 6;
        let sol = radray_radiosity::solve(&scene, &accel(&scene), &s, &NoProgress).unwrap();
        let ratio = energy_ratio(&sol, r as f64);
        assert!((ratio - 1.0).abs() < 0.01, "{}: energy ratio {ratio}", method.label());
    }
}

/// Regression: "closed room" and "merge into quads" once used different coincidence rules
/// (1e-7 and 1e-9 of the diagonal), so a box whose unindexed triangles meet to within a float's
/// rounding (as exporters write them) was closed but left unmerged. Both now follow
/// `radray_scene::VERTEX_TOLERANCE`.
#[test]
fn closure_and_quad_merging_agree_on_what_touches() {
    let mut b = radray_scenegen::GltfBuilder::new();
    let m = b.material(radray_scenegen::MaterialDef::diffuse("wall", [0.5; 3]));
    let (mut positions, mut indices) = (Vec::new(), Vec::new());
    // One ulp towards the centre: 0.19 of the tolerance's lattice step here, and 19 steps of
    // the old merge rule's.
    let nudge = |x: f32| if x > 0.0 { f32::from_bits(x.to_bits() - 1) } else { -f32::from_bits((-x).to_bits() - 1) };
    for q in radray_scenegen::scenes::inward_cube_faces(0.9).iter() {
        // Each quad as two triangles with their own vertices; the second triangle's copies of
        // the shared edge are one ulp off the first's.
        for (k, tri) in [[0, 1, 2], [0, 2, 3]].iter().enumerate() {
            for &c in tri {
                let p = if k == 1 && (c == 0 || c == 2) { q[c].map(nudge) } else { q[c] };
                indices.push(positions.len() as u32);
                positions.push(p);
            }
        }
    }
    b.mesh("box", positions, indices, Some(m));
    let scene = radray_scene::load_slice(&b.to_glb(), "nudged-box.glb", None).unwrap();
    assert!(radray_radiosity::is_closed(&scene), "the nudged box is closed");
    let mesh = radray_radiosity::mesh::Mesh::build(&scene, radray_radiosity::MeshSizes { patch: 0.5, element: 0.25 });
    assert_eq!(mesh.merged_quads, 6, "each face's two triangles merge into one quad");
}
