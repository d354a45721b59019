//! The white furnace through the whole pipeline, as pbrt's integrator tests do: a closed cube of
//! reflectance 0.5 emitting radiance 1 shows radiance 2 in every pixel, for every form-factor
//! method and every solver (ambient term off: with it a uniform furnace is exact after one shot).

mod common;

use radray_radiosity::formfactor::Method;
use radray_radiosity::solve::Solver;
use radray_trace::RenderSettings;

#[test]
fn every_pixel_of_the_furnace_is_two() {
    let scene = common::scene_from(&radray_scenegen::scenes::furnace(0.5, 1.0), "furnace.glb");
    for method in Method::ALL {
        for solver in Solver::ALL {
            let mut s = radray_radiosity::Settings::default();
            s.formfactor.method = method;
            s.solve.solver = solver;
            s.solve.ambient = false;
            s.sizes.element = 0.05;
            let (frame, _) = common::render(&scene, &s, 48, 48, &RenderSettings { samples: 2, edge_samples: 2, smooth: true });
            let worst = frame.radiosity.pixels.iter().map(|p| p.to_array().iter().map(|c| (c / 2.0 - 1.0).abs()).fold(0.0f32, f32::max)).fold(0.0f32, f32::max);
            println!("{} {}: worst pixel deviation {worst:.2e}", method.label(), solver.label());
            assert!(worst < 0.005, "{} {}: a pixel is off by {worst}", method.label(), solver.label());
        }
    }
}
