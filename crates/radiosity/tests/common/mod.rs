//! Scenes and oracles shared by the radiosity tests.


#![allow(dead_code)]

/// Bounds set from measured figures (the root package's tests share it).
#[path = "../../../../tests/common/bound.rs"]
pub mod bound;

use std::f64::consts::PI;

use radray_accel::Accel;
use radray_radiosity::formfactor::{self, Counters, HemicubeTables, Method, Row};
use radray_radiosity::mesh::{Mesh, MeshSizes};
use radray_radiosity::{NoProgress, Settings};
use radray_scene::Scene;
use radray_scenegen::{GltfBuilder, MaterialDef};

pub fn load(b: &GltfBuilder) -> Scene {
    radray_scene::load_slice(&b.to_glb(), "test.glb", None).unwrap()
}

pub fn accel(scene: &Scene) -> Accel {
    radray_radiosity::accel_for(scene)
}

/// An emitter quad of radiance 1 and a black receiver quad: the receiver's mean irradiance over pi
/// is the form factor from receiver to emitter.
pub fn pair(emitter: [[f32; 3]; 4], receiver: [[f32; 3]; 4]) -> GltfBuilder {
    let mut b = GltfBuilder::new();
    let e = b.material(MaterialDef::emitter("emitter", [0.0; 3], [1.0; 3]));
    let r = b.material(MaterialDef::diffuse("receiver", [0.0; 3]));
    b.quads("emitter", &[emitter], Some(e));
    b.quads("receiver", &[receiver], Some(r));
    b
}

/// Settings for one method with refinement off (form-factor tests want a fixed mesh), sampling
/// pinned (2x2 receiver and source points, 128 px hemicubes) rather than taken from a preset, so
/// the tests' tolerances stay calibrated when presets change.
pub fn settings(method: Method) -> Settings {
    let mut s = Settings::default();
    s.formfactor.method = method;
    s.formfactor.receiver_samples = 2;
    s.formfactor.source_samples = 2;
    s.formfactor.hemicube_resolution = 128;
    s.refine.threshold = 0.0;
    s
}

/// The receiver's form factor to the emitter through the whole of pass one.
pub fn receiver_form_factor(b: &GltfBuilder, settings: &Settings) -> f64 {
    let scene = load(b);
    let accel = accel(&scene);
    let solution = radray_radiosity::solve(&scene, &accel, settings, &NoProgress).unwrap();
    let report = radray_radiosity::report::Report::new(&scene, &solution);
    let r = report.surfaces.iter().find(|s| s.name == "receiver").unwrap();
    r.irradiance[0] / PI
}

/// Mesh, accel and every leaf's row.
pub fn rows(scene: &Scene, settings: &Settings, sizes: MeshSizes) -> (Mesh, Vec<u32>, Vec<Row>) {
    let accel = accel(scene);
    let mesh = Mesh::build(scene, sizes);
    let leaves = mesh.leaves();
    let tables = HemicubeTables::new(settings.formfactor.hemicube_resolution);
    let counters = Counters::default();
    let plan = radray_radiosity::extended::Plan::new(scene, &mesh, &settings.extended);
    let ctx = formfactor::Context { mesh: &mesh, accel: &accel, settings: settings.formfactor, counters: &counters, hemicube: Some(&tables), panes: &plan.panes };
    let rows = formfactor::compute_rows(&ctx, &leaves, false, &NoProgress);
    (mesh, leaves, rows)
}

/// Howell C-11: directly opposed parallel rectangles a x b at distance c.
pub fn parallel_rectangles(a: f64, b: f64, c: f64) -> f64 {
    let (x, y) = (a / c, b / c);
    let (x1, y1) = ((1.0 + x * x).sqrt(), (1.0 + y * y).sqrt());
    2.0 / (PI * x * y)
        * ((((1.0 + x * x) * (1.0 + y * y)) / (1.0 + x * x + y * y)).sqrt().ln() + x * y1 * (x / y1).atan() + y * x1 * (y / x1).atan()
            - x * x.atan()
            - y * y.atan())
}

/// Howell C-14: from a rectangle of width w to one of height h at right angles, sharing an edge
/// of length l.
pub fn perpendicular_rectangles(w: f64, h: f64, l: f64) -> f64 {
    let (w, h) = (w / l, h / l);
    let (w2, h2) = (w * w, h * h);
    let s = w2 + h2;
    let a = (1.0 + w2) * (1.0 + h2) / (1.0 + s);
    let b = (w2 * (1.0 + s) / ((1.0 + w2) * s)).powf(w2);
    let c = (h2 * (1.0 + s) / ((1.0 + h2) * s)).powf(h2);
    1.0 / (PI * w) * (w * (1.0 / w).atan() + h * (1.0 / h).atan() - s.sqrt() * (1.0 / s.sqrt()).atan() + 0.25 * (a * b * c).ln())
}

/// Howell B-3: from a differential area to a parallel a x b rectangle at distance c whose corner
/// lies on the area's normal.
pub fn point_to_rectangle_corner(a: f64, b: f64, c: f64) -> f64 {
    let (a, b) = (a / c, b / c);
    let (a1, b1) = ((1.0 + a * a).sqrt(), (1.0 + b * b).sqrt());
    1.0 / (2.0 * PI) * (a / a1 * (b / a1).atan() + b / b1 * (a / b1).atan())
}

/// Howell C-41: from a disc of radius r1 to a coaxial parallel disc of radius r2 at distance h.
pub fn coaxial_discs(r1: f64, r2: f64, h: f64) -> f64 {
    let (r1, r2) = (r1 / h, r2 / h);
    let x = 1.0 + (1.0 + r2 * r2) / (r1 * r1);
    0.5 * (x - (x * x - 4.0 * (r2 / r1).powi(2)).sqrt())
}

/// The inscribed regular n-gon of radius r in the plane y = height, facing `up` (or down).
pub fn disc(r: f32, height: f32, n: usize, up: bool) -> (Vec<[f32; 3]>, Vec<u32>) {
    let mut positions = vec![[0.0, height, 0.0]];
    for k in 0..n {
        let a = k as f32 / n as f32 * std::f32::consts::TAU;
        positions.push([r * a.cos(), height, r * a.sin()]);
    }
    let mut indices = Vec::new();
    for k in 0..n as u32 {
        let (i, j) = (1 + k, 1 + (k + 1) % n as u32);
        // Counter-clockwise seen from +y is (0, j, i) for points ordered by increasing angle in x-z.
        if up {
            indices.extend_from_slice(&[0, j, i]);
        } else {
            indices.extend_from_slice(&[0, i, j]);
        }
    }
    (positions, indices)
}

/// Relative error.
/// The figure measured for `method` when a bound was set, from `figures` in `Method::ALL`'s
/// order (ray casting, hemicube, analytic).
pub fn measured<T: Copy>(method: Method, figures: [T; 3]) -> T {
    figures[Method::ALL.iter().position(|&m| m == method).unwrap()]
}

pub fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// sum A B over sum A E / (1 - r) (red channel): 1 where a closed room of uniform reflectance r
/// conserves energy.
pub fn energy_ratio(sol: &radray_radiosity::RadiositySolution, r: f64) -> f64 {
    let (mut ab, mut ae) = (0.0, 0.0);
    for &e in sol.leaves() {
        let el = &sol.mesh().elements[e as usize];
        ab += el.area * sol.radiosity()[e as usize].x as f64;
        ae += el.area * el.emission.x as f64;
    }
    ab / (ae / (1.0 - r))
}

/// A closed unit cube, every face of reflectance `r`, face `lamp` (of
/// `scenes::inward_cube_faces`' order) emitting radiance 1.
pub fn lit_cube(r: f32, lamp: usize) -> GltfBuilder {
    let mut b = GltfBuilder::new();
    let wall = b.material(MaterialDef::diffuse("wall", [r; 3]));
    let light = b.material(MaterialDef::emitter("lamp", [r; 3], [1.0; 3]));
    let faces = radray_scenegen::scenes::inward_cube_faces(0.5);
    b.quads("lamp", &faces[lamp..lamp + 1], Some(light));
    let rest: Vec<_> = faces.iter().enumerate().filter(|(i, _)| *i != lamp).map(|(_, f)| *f).collect();
    b.quads("walls", &rest, Some(wall));
    b
}

/// Loads and solves a generated scene.
pub fn solve_scene(b: &GltfBuilder, s: &Settings) -> (Scene, radray_radiosity::RadiositySolution) {
    let scene = load(b);
    let solution = radray_radiosity::solve(&scene, &accel(&scene), s, &NoProgress).unwrap();
    (scene, solution)
}
