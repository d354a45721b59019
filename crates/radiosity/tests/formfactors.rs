//! Form factors against closed forms, reciprocity and closure, for every method.

mod common;

use common::*;
use radray_radiosity::formfactor::{point_polygon_form_factor, Method};
use radray_radiosity::mesh::MeshSizes;
use radray_scenegen::{scenes, GltfBuilder, MaterialDef};

/// Tolerance of each method at the test settings (hemicube 128 px, 2x2 receiver points, 2x2
/// source points); ray casting's disc regularisation costs it most near shared edges.
fn tolerance(method: Method) -> f64 {
    match method {
        Method::Analytic => 0.002,
        Method::Hemicube => 0.01,
        Method::RayCast => 0.025,
    }
}

#[test]
fn point_to_rectangle_matches_howell() {
    for (a, b, c) in [(1.0, 1.0, 1.0), (2.0, 0.5, 1.0), (0.1, 3.0, 0.7), (5.0, 5.0, 0.01)] {
        let poly = [glam::DVec3::new(0.0, 0.0, c), glam::DVec3::new(a, 0.0, c), glam::DVec3::new(a, b, c), glam::DVec3::new(0.0, b, c)];
        let f = point_polygon_form_factor(glam::DVec3::ZERO, glam::DVec3::Z, &poly);
        let exact = point_to_rectangle_corner(a, b, c);
        assert!(rel(f, exact) < 1e-9, "{a}x{b} at {c}: {f} vs {exact}");
    }
    // A polygon half below the tangent plane is clipped: a vertical square in front of the
    // point sees only its upper half, which is a quarter of... its own closed form by symmetry.
    let half = [glam::DVec3::new(-1.0, -1.0, 1.0), glam::DVec3::new(1.0, -1.0, 1.0), glam::DVec3::new(1.0, 1.0, 1.0), glam::DVec3::new(-1.0, 1.0, 1.0)];
    let f = point_polygon_form_factor(glam::DVec3::ZERO, glam::DVec3::Y, &half);
    let upper = [glam::DVec3::new(-1.0, 0.0, 1.0), glam::DVec3::new(1.0, 0.0, 1.0), glam::DVec3::new(1.0, 1.0, 1.0), glam::DVec3::new(-1.0, 1.0, 1.0)];
    let g = point_polygon_form_factor(glam::DVec3::ZERO, glam::DVec3::Y, &upper);
    assert!((f - g).abs() < 1e-12 && f > 0.0);
}

#[test]
fn parallel_rectangles_match_howell_for_every_method() {
    // (a, b, c): sizes and distance.
    for (a, b, c) in [(1.0f32, 1.0f32, 1.0f32), (2.0, 1.0, 0.5), (1.0, 1.0, 3.0)] {
        let emitter = [[0.0, c, 0.0], [a, c, 0.0], [a, c, b], [0.0, c, b]];
        let receiver = [[0.0, 0.0, 0.0], [0.0, 0.0, b], [a, 0.0, b], [a, 0.0, 0.0]];
        let exact = parallel_rectangles(a as f64, b as f64, c as f64);
        for method in Method::ALL {
            let f = receiver_form_factor(&pair(emitter, receiver), &settings(method));
            println!("parallel {a}x{b} at {c}, {}: {f:.6} vs {exact:.6}", method.label());
            assert!(rel(f, exact) < tolerance(method), "parallel {a}x{b} at {c}, {}: {f} vs {exact}", method.label());
        }
    }
}

#[test]
fn perpendicular_rectangles_match_howell_for_every_method() {
    // Receiver in the floor (width w along z), emitter in the wall z = 0 (height h), common edge l along x.
    for (w, h, l) in [(1.0f32, 1.0f32, 1.0f32), (2.0, 0.5, 1.0), (0.5, 2.0, 1.5)] {
        let emitter = [[0.0, 0.0, 0.0], [l, 0.0, 0.0], [l, h, 0.0], [0.0, h, 0.0]];
        let receiver = [[0.0, 0.0, 0.0], [0.0, 0.0, w], [l, 0.0, w], [l, 0.0, 0.0]];
        let exact = perpendicular_rectangles(w as f64, h as f64, l as f64);
        for method in Method::ALL {
            let f = receiver_form_factor(&pair(emitter, receiver), &settings(method));
            println!("perpendicular w {w} h {h} l {l}, {}: {f:.6} vs {exact:.6}", method.label());
            assert!(rel(f, exact) < tolerance(method), "perpendicular w {w} h {h} l {l}, {}: {f} vs {exact}", method.label());
        }
    }
}

#[test]
fn plates_scenes_report_their_published_form_factors() {
    // Measured 0.026% (parallel) and 0.006% (perpendicular) from the published figures, whose
    // six digits are their own noise (up to 2.5e-6 of them).
    for (name, builder, exact, measured) in [("parallel", scenes::parallel_plates(), 0.199825, 2.60e-4), ("perpendicular", scenes::perpendicular_plates(), 0.200044, 6.0e-5)] {
        // Default settings, as `radray solve` runs them.
        let f = receiver_form_factor(&builder, &radray_radiosity::Settings::default());
        println!("plates at defaults: {f:.6} against the published {exact:.6}");
        bound::check(&format!("{name} plates at defaults against the published form factor"), rel(f, exact), measured, 2.5e-6, bound::MARGIN);
    }
}

#[test]
fn coaxial_discs_match_howell_for_every_method() {
    // 96-gons: the inscribed polygon's area deficit, 1 - sin(2 pi/96)/(2 pi/96), is 0.07%.
    let (r1, r2, h) = (0.5f32, 0.8f32, 1.0f32);
    let mut b = GltfBuilder::new();
    let e = b.material(MaterialDef::emitter("emitter", [0.0; 3], [1.0; 3]));
    let r = b.material(MaterialDef::diffuse("receiver", [0.0; 3]));
    let (p, i) = disc(r1, 0.0, 96, true);
    b.mesh("receiver", p, i, Some(r));
    let (p, i) = disc(r2, h, 96, false);
    b.mesh("emitter", p, i, Some(e));
    let exact = coaxial_discs(r1 as f64, r2 as f64, h as f64);
    for method in Method::ALL {
        let f = receiver_form_factor(&b, &settings(method));
        println!("discs {}: {f:.6} vs {exact:.6}", method.label());
        assert!(rel(f, exact) < tolerance(method) + 0.002, "discs {}: {f} vs {exact}", method.label());
    }
}

#[test]
fn errors_shrink_with_more_samples() {
    // One coarse patch per plate, so the sampling (not the mesh) decides the error.
    let emitter = [[0.0, 1.0, 0.0], [1.0, 1.0, 0.0], [1.0, 1.0, 1.0], [0.0, 1.0, 1.0]];
    let receiver = [[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [1.0, 0.0, 0.0]];
    let exact = parallel_rectangles(1.0, 1.0, 1.0);
    let error = |method: Method, samples: u32, resolution: u32| {
        let mut s = settings(method);
        s.sizes = MeshSizes { patch: 1.0, element: 1.0 };
        s.formfactor.receiver_samples = samples;
        s.formfactor.source_samples = samples;
        s.formfactor.hemicube_resolution = resolution;
        rel(receiver_form_factor(&pair(emitter, receiver), &s), exact)
    };
    let (coarse, fine) = (error(Method::RayCast, 1, 64), error(Method::RayCast, 8, 64));
    println!("raycast 1x1 {coarse:.5} -> 8x8 {fine:.5}");
    // Measured 0.05301 -> 0.00459; the hemicube 0.19724 -> 0.00523, the analytic method
    // 0.16036 -> 0.00522 (figures read to 5 digits: 1e-5 of noise).
    assert!(fine < coarse);
    bound::check("raycast at 8x8 points against the published factor", fine, 0.00459, 1e-5, bound::MARGIN);
    // With one element per plate the receiver quadrature (hemicubes per element) dominates.
    let (coarse, fine) = (error(Method::Hemicube, 1, 8), error(Method::Hemicube, 6, 256));
    println!("hemicube 8px x1 {coarse:.5} -> 256px x36 {fine:.5}");
    assert!(fine < coarse);
    bound::check("hemicube at 256 px and 6x6 points against the published factor", fine, 0.00523, 1e-5, bound::MARGIN);
    let (coarse, fine) = (error(Method::Analytic, 1, 64), error(Method::Analytic, 6, 64));
    println!("analytic 1x1 {coarse:.5} -> 6x6 {fine:.5}");
    assert!(fine < coarse);
    bound::check("analytic at 6x6 points against the published factor", fine, 0.00522, 1e-5, bound::MARGIN);
}

/// Patch-to-patch form factors from element rows: F_ij = sum over i's leaves of (A_e / A_i) F_ej.
fn patch_matrix(mesh: &radray_radiosity::mesh::Mesh, leaves: &[u32], rows: &[Vec<(u32, f32)>]) -> Vec<Vec<f64>> {
    let n = mesh.patches.len();
    let mut f = vec![vec![0.0; n]; n];
    for (k, &e) in leaves.iter().enumerate() {
        let el = &mesh.elements[e as usize];
        let share = el.area / mesh.patches[el.patch as usize].area;
        for &(j, v) in &rows[k] {
            f[el.patch as usize][j as usize] += share * v as f64;
        }
    }
    f
}

/// A closed cube of black walls with a smaller cube inside it: rows must sum to 1, light that
/// the inner cube blocks landing on the inner cube's patches instead.
fn cube_in_cube() -> GltfBuilder {
    let mut b = GltfBuilder::new();
    let m = b.material(MaterialDef::diffuse("black", [0.0; 3]));
    b.quads("room", &scenes::inward_cube_faces(1.0), Some(m));
    let outward: Vec<[[f32; 3]; 4]> = scenes::inward_cube_faces(0.3)
        .iter()
        .map(|q| {
            let moved = q.map(|p| [p[0] + 0.2, p[1] - 0.4, p[2] + 0.1]);
            let centre = [0.2, -0.4, 0.1];
            // Face away from the centre: reverse the inward winding.
            let f = scenes::facing(moved, centre);
            [f[3], f[2], f[1], f[0]]
        })
        .collect();
    b.quads("block", &outward, Some(m));
    b
}

#[test]
fn rows_of_a_closed_room_sum_to_one_for_every_method() {
    // Measured (mean's distance from 1, worst row's), by method in `Method::ALL`'s order (ray
    // casting, hemicube, analytic): the hemicube and the analytic method renormalise their rows
    // where they close exactly. Printed to 5 digits: 1e-5 of noise.
    let figures = [
        ("furnace", [(5.4e-4, 0.01960), (0.0, 0.0), (0.0, 0.0)]),
        ("cube in cube", [(4.9e-4, 0.02442), (0.0, 0.0), (1.7e-4, 0.01353)]),
    ];
    for (builder, (name, per_method)) in [scenes::furnace(0.5, 1.0), cube_in_cube()].into_iter().zip(figures) {
        let scene = load(&builder);
        for method in Method::ALL {
            let (_, _, rows) = rows(&scene, &settings(method), MeshSizes { patch: 0.12, element: 0.05 });
            let sums: Vec<f64> = rows.iter().map(|r| r.iter().map(|x| x.1 as f64).sum()).collect();
            let worst = sums.iter().map(|s| (s - 1.0).abs()).fold(0.0, f64::max);
            let mean = sums.iter().sum::<f64>() / sums.len() as f64;
            println!("{} closure: mean {mean:.5}, worst {worst:.5} over {} elements", method.label(), sums.len());
            let (m, w) = measured(method, per_method);
            bound::check(&format!("{name} closure, {}: mean", method.label()), (mean - 1.0).abs(), m, 1e-5, bound::MARGIN);
            bound::check(&format!("{name} closure, {}: worst row", method.label()), worst, w, 1e-5, bound::MARGIN);
        }
    }
}

/// Reciprocity errors of the patch matrix: (area-weighted mean, worst) relative difference of
/// A_i F_ij and A_j F_ji over pairs where either F exceeds 1%.
fn reciprocity_errors(method: Method, receiver_samples: u32) -> (f64, f64) {
    let scene = load(&cube_in_cube());
    let mut s = settings(method);
    s.formfactor.receiver_samples = receiver_samples;
    let (mesh, leaves, rows) = rows(&scene, &s, MeshSizes { patch: 0.15, element: 0.05 });
    {
        let f = patch_matrix(&mesh, &leaves, &rows);
        let (mut worst, mut weighted, mut weight) = (0.0f64, 0.0, 0.0);
        for i in 0..f.len() {
            for j in 0..i {
                let (a, b) = (mesh.patches[i].area * f[i][j], mesh.patches[j].area * f[j][i]);
                let scale = a.max(b);
                // Judge pairs that exchange a noticeable share: F above 1% one way or the other.
                if f[i][j] < 0.01 && f[j][i] < 0.01 {
                    continue;
                }
                let r = (a - b).abs() / scale;
                worst = worst.max(r);
                weighted += r * scale;
                weight += scale;
            }
        }
        (weighted / weight, worst)
    }
}

#[test]
fn reciprocity_holds_for_every_method() {
    // The receiving side's quadrature is what breaks exact reciprocity (F jumps near shared
    // edges), so the error is about the same for every method and shrinks with more points.
    for method in Method::ALL {
        let (mean, worst) = reciprocity_errors(method, 2);
        let (fine_mean, fine_worst) = reciprocity_errors(method, 5);
        println!("{} reciprocity: 2x2 points mean {mean:.5} worst {worst:.4}; 5x5 points mean {fine_mean:.5} worst {fine_worst:.4}", method.label());
        // Measured at 2x2 points (mean, worst): ray casting 0.02128, 0.1501; hemicube 0.01763,
        // 0.1425; analytic 0.01815, 0.1419.
        let (m, w) = measured(method, [(0.02128, 0.1501), (0.01763, 0.1425), (0.01815, 0.1419)]);
        bound::check(&format!("reciprocity at 2x2 points, {}: mean", method.label()), mean, m, 1e-5, bound::MARGIN);
        bound::check(&format!("reciprocity at 2x2 points, {}: worst", method.label()), worst, w, 1e-4, bound::MARGIN);
        assert!(fine_mean < 0.6 * mean && fine_worst < worst, "{}: more receiver points did not help: {fine_mean} {fine_worst}", method.label());
    }
}

#[test]
fn analytic_rows_keep_exact_closure_with_far_pairs_at_the_centroid() {
    // Small elements in an empty closed room: most element-patch pairs are beyond
    // `FAR_RATIO` element diameters and are integrated at the centroid, the near ones at every
    // receiver point. Each rule alone sums to exactly 1 at a point; the far share is scaled so
    // that the mix does too (without the scaling the worst row here is 1.1% off).
    let scene = load(&scenes::furnace(0.5, 1.0));
    let (mesh, _, rows) = rows(&scene, &settings(Method::Analytic), MeshSizes { patch: 0.12, element: 0.02 });
    let el = mesh.diagonal * 0.02 * std::f64::consts::SQRT_2;
    assert!(mesh.diagonal * 0.3 > radray_radiosity::formfactor::ANALYTIC_FAR_RATIO * el, "the room is too small for far pairs");
    let worst = rows.iter().map(|r| (r.iter().map(|x| x.1 as f64).sum::<f64>() - 1.0).abs()).fold(0.0, f64::max);
    println!("analytic closure with far pairs: worst {worst:.2e} over {} elements", rows.len());
    // Measured 2.45e-8 (f32 rows; 1.1% without the far share's scaling).
    bound::check("analytic closure with far pairs: worst row", worst, 2.45e-8, 1e-8, bound::MARGIN);
}
