//! Pass two's shared-corner shading against full sampling: a pixel whose corners and centre all
//! see one plain surface is the mean of its corners' radiance; that must be what sampling the
//! pixel gives, and the pixels it cannot judge (edges, textures, specular) must still be sampled.

mod common;

use radray_trace::{RenderSettings, View};

#[test]
fn pixels_shaded_from_shared_corners_match_sampled_pixels() {
    let scene = common::scene_from(&radray_scenegen::scenes::cornell(), "cornell.glb");
    let mut settings = radray_radiosity::Settings::default();
    settings.sizes.element = 0.05;
    let (solution, accel) = common::solve(&scene, &settings);
    let view = View::new(&scene.cameras[0], 128, 128);
    let render = |shared: bool, samples: u32| {
        // The raytrace layer's shadows are not smooth, so asking for it turns corners off.
        // Pass one's smooth radiosity alone: the final gather's shadow rays are noise that would
        // hide what this compares.
        let r = RenderSettings { samples, raytrace: !shared, final_gather: false, ..RenderSettings::default() };
        radray_trace::render(&scene, &accel, &solution, &view, &r, &radray_radiosity::NoProgress)
    };
    let (shared, sampled) = (render(true, 3), render(false, 8));
    let pixels = shared.combined.pixels.len();
    println!("{} of {pixels} pixels from corners", shared.corner_pixels());
    assert_eq!(sampled.corner_pixels(), 0);
    // Most of the box is plain wall; every face boundary, silhouette and the light's edge is not.
    assert!(shared.corner_pixels() > pixels * 3 / 4 && shared.corner_pixels() < pixels, "{}", shared.corner_pixels());
    let (mut err, mut norm, mut sum_a, mut sum_b) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for (i, (a, b)) in shared.combined.pixels.iter().zip(&sampled.combined.pixels).enumerate() {
        if !shared.from_corners[i] {
            continue;
        }
        for c in 0..3 {
            err += ((a[c] - b[c]) as f64).powi(2);
            norm += (b[c] as f64).powi(2);
            sum_a += a[c] as f64;
            sum_b += b[c] as f64;
        }
        // The corner pixels' radiosity layer is their combined one (nothing specular here).
        assert_eq!(shared.radiosity.pixels[i], *a);
    }
    let (relative, mean) = ((err / norm).sqrt(), sum_a / sum_b - 1.0);
    println!("shared corners vs 8x8 samples: relative RMSE {relative:.5}, mean {mean:+.5}");
    // Measured 0.00049 and -0.00001 (were held under 0.002 and 2e-4).
    common::bound::check("shared corners against sampled pixels: relative RMSE", relative, 4.9e-4, 1e-5, common::bound::MARGIN);
    common::bound::check("shared corners against sampled pixels: mean", mean.abs(), 1e-5, 1e-5, common::bound::MARGIN);
}

/// An emitter of radiance 1, 1 m square, facing down 1 m above a 4 m floor of reflectance 0.5,
/// seen from 3 m straight above (the lamp hides the middle of the view).
fn lamp_over_floor() -> radray_scenegen::GltfBuilder {
    use radray_scenegen::{CameraDef, MaterialDef};
    let mut b = radray_scenegen::GltfBuilder::new();
    let floor = b.material(MaterialDef::diffuse("floor", [0.5; 3]));
    let lamp = b.material(MaterialDef::emitter("lamp", [0.0; 3], [1.0; 3]));
    b.quads("floor", &[[[-2.0, 0.0, -2.0], [-2.0, 0.0, 2.0], [2.0, 0.0, 2.0], [2.0, 0.0, -2.0]]], Some(floor));
    b.quads("lamp", &[[[-0.5, 1.0, -0.5], [0.5, 1.0, -0.5], [0.5, 1.0, 0.5], [-0.5, 1.0, 0.5]]], Some(lamp));
    b.camera(CameraDef { name: "camera".into(), position: [0.0, 3.0, 0.0], forward: [0.0, -1.0, 0.0], up: [0.0, 0.0, -1.0], yfov: 1.2, aspect_ratio: 1.0 });
    b
}

#[test]
fn the_final_gathers_direct_light_is_the_analytic_one() {
    // Each pixel that sees the floor shows rho L F(x) in the direct layer, F the exact form
    // factor from the floor point to the lamp; pixels that see the lamp are left out.
    let scene = common::scene_from(&lamp_over_floor(), "lamp.glb");
    let (solution, accel) = common::solve(&scene, &radray_radiosity::Settings::draft());
    let (w, h) = (96, 96);
    let view = View::new(&scene.cameras[0], w, h);
    let settings = RenderSettings { final_gather: true, raytrace: false, ..RenderSettings::default() };
    let frame = radray_trace::render(&scene, &accel, &solution, &view, &settings, &radray_radiosity::NoProgress);
    let direct = frame.direct.as_ref().expect("the final gather fills the direct layer");
    let lamp: Vec<glam::DVec3> = [[-0.5, 1.0, -0.5], [0.5, 1.0, -0.5], [0.5, 1.0, 0.5], [-0.5, 1.0, 0.5]].iter().map(|p| glam::DVec3::from_array(*p)).collect();
    let (mut err, mut norm, mut sum, mut expected_sum, mut combined, mut count) = (0.0f64, 0.0f64, 0.0f64, 0.0f64, 0.0f64, 0);
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            // Only pixels whose centre sees the floor (not the lamp's back), well inside it.
            let centre = view.direction(x as f32 + 0.5, y as f32 + 0.5);
            let floor_t = -view.position.y / centre.y;
            let on_floor = (view.position + centre * floor_t).abs().max_element() < 1.9;
            if frame.emitter[i] || !on_floor || (frame.depth[i] - floor_t * centre.dot(view.forward)).abs() > 1e-3 {
                continue;
            }
            // The mean of F over the pixel's footprint on the floor, from 4x4 points.
            let mut f = 0.0;
            for (sx, sy) in (0..16).map(|k| ((k % 4) as f32 + 0.5, (k / 4) as f32 + 0.5)) {
                let d = view.direction(x as f32 + sx / 4.0, y as f32 + sy / 4.0);
                let t = -view.position.y / d.y;
                let p = (view.position + d * t).as_dvec3();
                f += radray_radiosity::formfactor::point_polygon_form_factor(p, glam::DVec3::Y, &lamp) / 16.0;
            }
            let expected = 0.5 * f;
            let got = direct.pixels[i].x as f64;

            err += (got - expected).powi(2);
            norm += expected * expected;
            sum += got;
            combined += frame.combined.pixels[i].x as f64;
            expected_sum += expected;
            count += 1;
        }
    }
    let (relative, mean) = ((err / norm).sqrt(), sum / expected_sum - 1.0);
    println!("final gather against the analytic direct light: {count} pixels, relative RMSE {relative:.4}, mean {mean:+.5}");
    assert!(count > w * h / 2, "{count} pixels see the floor");
    // Nothing occludes the lamp: its unoccluded irradiance is exact and every ray gets through.
    // Measured 0.0011 and +0.00029 (were held under 0.005 and 0.002).
    common::bound::check("final gather against the analytic direct light: relative RMSE", relative, 1.1e-3, 1e-4, common::bound::MARGIN);
    common::bound::check("final gather against the analytic direct light: mean", mean.abs(), 2.9e-4, 1e-5, common::bound::MARGIN);
    // Nothing reflects light back onto the floor (the lamp is black), so the combined image is
    // the direct layer there.
    assert!((combined / sum - 1.0).abs() < 1e-4, "combined {combined} against direct {sum}");
}
