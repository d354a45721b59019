//! Benchmarks of each stage on seeded inputs (criterion; `cargo bench`): BVH build, visibility
//! rays (radray's occlusion queries against obvhs alone on the same segments), a form-factor row
//! by each method, one solver sweep, and a frame of the camera pass.
//!
//! Speed targets live here, never in timed tests: the machines are shared and noisy.

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use glam::{Vec3, Vec3A};
use radray_radiosity::formfactor::{self, Counters, HemicubeTables, Method};
use radray_radiosity::mesh::Mesh;
use radray_radiosity::{NoProgress, Settings};
use radray_scenegen::{scenes, GltfBuilder, MaterialDef};

fn cornell() -> radray_scene::Scene {
    radray_scene::load_slice(&scenes::cornell().to_glb(), "cornell.glb", None).unwrap()
}

/// A 2 m room with two boxes, every face gridded into n x n quads (as OBVHS.md measures).
fn gridded_room(n: usize) -> radray_scene::Scene {
    let mut b = GltfBuilder::new();
    let m = b.material(MaterialDef::diffuse("grey", [0.5; 3]));
    let grid = |q: [[f32; 3]; 4]| -> Vec<[[f32; 3]; 4]> {
        let lerp = |a: [f32; 3], b: [f32; 3], t: f32| [a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t, a[2] + (b[2] - a[2]) * t];
        let at = |s: f32, t: f32| lerp(lerp(q[0], q[1], s), lerp(q[3], q[2], s), t);
        let mut out = Vec::new();
        for j in 0..n {
            for i in 0..n {
                let (s0, s1, t0, t1) = (i as f32 / n as f32, (i + 1) as f32 / n as f32, j as f32 / n as f32, (j + 1) as f32 / n as f32);
                out.push([at(s0, t0), at(s1, t0), at(s1, t1), at(s0, t1)]);
            }
        }
        out
    };
    let room: Vec<_> = scenes::inward_cube_faces(1.0).iter().flat_map(|q| grid(*q)).collect();
    b.quads("room", &room, Some(m));
    for (c, h) in [([0.4f32, -0.6, 0.2], 0.4f32), ([-0.5, -0.7, -0.3], 0.3)] {
        let faces: Vec<_> = scenes::inward_cube_faces(h).iter().flat_map(|q| grid(q.map(|p| [p[0] + c[0], p[1] + c[1], p[2] + c[2]]))).collect();
        b.quads("box", &faces, Some(m));
    }
    radray_scene::load_slice(&b.to_glb(), "room.glb", None).unwrap()
}

fn triangles(scene: &radray_scene::Scene) -> Vec<[Vec3; 3]> {
    scene.triangles.iter().map(|t| t.positions).collect()
}

/// Seeded segments between random points on the room's walls (form-factor-like visibility rays).
fn segments(scene: &radray_scene::Scene, count: usize) -> Vec<(Vec3, Vec3)> {
    let mut state = 0x5EEDu64;
    let mut next = || {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (state >> 40) as f32 / (1u64 << 24) as f32
    };
    let tris = &scene.triangles;
    let point = |next: &mut dyn FnMut() -> f32| {
        let t = &tris[(next() * tris.len() as f32) as usize % tris.len()];
        let (mut u, mut v) = (next(), next());
        if u + v > 1.0 {
            (u, v) = (1.0 - u, 1.0 - v);
        }
        let [a, b, c] = t.positions;
        let n = t.cross().normalize();
        a + (b - a) * u + (c - a) * v + n * 1e-4
    };
    (0..count).map(|_| (point(&mut next), point(&mut next))).collect()
}

/// Visibility throughput, radray against obvhs alone on the same segments; printed as a ratio.
fn visibility_ratio(scene: &radray_scene::Scene, label: &str) {
    let tris = triangles(scene);
    let accel = radray_accel::Accel::new(&tris);
    let segs = segments(scene, 200_000);
    // obvhs alone: its own builder and Moeller-Trumbore test, normalised coordinates as radray uses.
    let (min, max) = scene.bounds();
    let scale = radray_accel::NORMALISED_DIAGONAL / (max - min).length();
    let centre = (min + max) * 0.5;
    let local = |p: Vec3| Vec3A::from((p - centre) * scale);
    let otris: Vec<obvhs::triangle::Triangle> = tris.iter().map(|t| obvhs::triangle::Triangle { v0: local(t[0]), v1: local(t[1]), v2: local(t[2]) }).collect();
    let bvh = obvhs::cwbvh::builder::build_cwbvh_from_tris(&otris, obvhs::BvhBuildParams::fast_build(), &mut Duration::default());
    let median = |f: &dyn Fn() -> usize| {
        let mut times: Vec<f64> = (0..5)
            .map(|_| {
                let t = Instant::now();
                black_box(f());
                t.elapsed().as_secs_f64()
            })
            .collect();
        times.sort_by(f64::total_cmp);
        times[2]
    };
    let raw = median(&|| {
        segs.iter()
            .filter(|(a, b)| {
                let (a, b) = (local(*a), local(*b));
                let d = b - a;
                let len = d.length();
                let ray = obvhs::ray::Ray::new(a, d / len, 0.0, len * (1.0 - 1e-6));
                bvh.ray_traverse_miss(ray, |r, id| otris[bvh.primitive_indices[id] as usize].intersect(r))
            })
            .count()
    });
    let ours = median(&|| segs.iter().filter(|(a, b)| !accel.occluded(*a, *b, |_| true)).count());
    let n = segs.len() as f64;
    println!(
        "visibility, {label} ({} triangles, {} segments, one thread): obvhs alone {:.2} M rays/s, radray {:.2} M rays/s, ratio {:.2}",
        tris.len(),
        segs.len(),
        n / raw / 1e6,
        n / ours / 1e6,
        raw / ours
    );
}

fn bench_accel(c: &mut Criterion) {
    for n in [4, 16] {
        visibility_ratio(&gridded_room(n), &format!("gridded room n={n}"));
    }
    let mut g = c.benchmark_group("bvh build");
    for n in [4, 16] {
        let scene = gridded_room(n);
        let tris = triangles(&scene);
        g.throughput(Throughput::Elements(tris.len() as u64));
        g.bench_with_input(BenchmarkId::from_parameter(tris.len()), &tris, |b, tris| b.iter(|| radray_accel::Accel::new(black_box(tris))));
    }
    g.finish();
    let scene = gridded_room(16);
    let accel = radray_accel::Accel::new(&triangles(&scene));
    let segs = segments(&scene, 10_000);
    let mut g = c.benchmark_group("visibility");
    g.throughput(Throughput::Elements(segs.len() as u64));
    g.bench_function("occluded, gridded room n=16", |b| b.iter(|| segs.iter().filter(|(a, p)| accel.occluded(*a, *p, |_| true)).count()));
    g.finish();
}

fn bench_form_factors(c: &mut Criterion) {
    let scene = cornell();
    let accel = radray_accel::Accel::new(&triangles(&scene));
    let settings = Settings::default();
    let mesh = Mesh::build(&scene, settings.sizes);
    let leaves: Vec<u32> = mesh.leaves().into_iter().step_by(97).take(32).collect();
    let tables = HemicubeTables::new(settings.formfactor.hemicube_resolution);
    let plan = radray_radiosity::extended::Plan::new(&scene, &mesh, &settings.extended);
    let mut g = c.benchmark_group("form-factor rows (32 Cornell elements, medium)");
    g.sample_size(10);
    g.throughput(Throughput::Elements(leaves.len() as u64));
    for method in Method::ALL {
        let counters = Counters::default();
        let mut ff = settings.formfactor;
        ff.method = method;
        let ctx = formfactor::Context { mesh: &mesh, accel: &accel, settings: ff, counters: &counters, hemicube: Some(&tables), panes: &plan.panes };
        g.bench_function(method.label(), |b| b.iter(|| formfactor::compute_rows(&ctx, black_box(&leaves), false, &NoProgress)));
    }
    g.finish();
}

fn bench_solve_and_frame(c: &mut Criterion) {
    let scene = cornell();
    let accel = radray_accel::Accel::new(&triangles(&scene));
    let mut settings = Settings::default();
    let solution = radray_radiosity::solve(&scene, &accel, &settings, &NoProgress).unwrap();
    // One sweep: a solve stopped after one iteration, on the refined mesh's size of system.
    settings.refine.threshold = 0.0;
    settings.solve.max_iterations = 1;
    let mut g = c.benchmark_group("solve");
    g.sample_size(10);
    let mesh = Mesh::build(&scene, settings.sizes);
    let leaves = mesh.leaves();
    let counters = Counters::default();
    let plan = radray_radiosity::extended::Plan::new(&scene, &mesh, &settings.extended);
    let ctx = formfactor::Context { mesh: &mesh, accel: &accel, settings: settings.formfactor, counters: &counters, hemicube: None, panes: &plan.panes };
    let rows_leaf = formfactor::compute_rows(&ctx, &leaves, false, &NoProgress);
    let mut rows = vec![Vec::new(); mesh.elements.len()];
    for (&e, r) in leaves.iter().zip(rows_leaf) {
        rows[e as usize] = r;
    }
    let system = radray_radiosity::solve::System::new(&mesh, &leaves, &rows, &[], &[], &[]);
    g.throughput(Throughput::Elements(leaves.len() as u64));
    g.bench_function(format!("one Gauss-Seidel sweep ({} elements)", leaves.len()), |b| {
        b.iter(|| system.solve(&settings.solve, radray_radiosity::solve::Start::default(), &mut |_, _, _| false).unwrap())
    });
    g.finish();
    let mut g = c.benchmark_group("camera pass");
    g.sample_size(10);
    for (w, name) in [(256, "256x256"), (512, "512x512")] {
        let view = radray_trace::View::new(&scene.cameras[0], w, w);
        // As `radray render` does for a scene with nothing specular: no raytrace layer, so
        // plain pixels are shaded from shared corners.
        let diffuse = radray_trace::RenderSettings { raytrace: false, ..Default::default() };
        g.bench_function(format!("frame {name}, 9 spp"), |b| b.iter(|| radray_trace::render(&scene, &accel, &solution, &view, &diffuse, &NoProgress)));
        let sampled = radray_trace::RenderSettings::default();
        g.bench_function(format!("frame {name}, 9 spp, every pixel sampled (raytrace layer on)"), |b| b.iter(|| radray_trace::render(&scene, &accel, &solution, &view, &sampled, &NoProgress)));
    }
    g.finish();
}

criterion_group!(benches, bench_accel, bench_form_factors, bench_solve_and_frame);
criterion_main!(benches);
