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
        let r = RenderSettings { samples, raytrace: !shared, ..RenderSettings::default() };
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
    assert!(relative < 0.002 && mean.abs() < 2e-4, "relative RMSE {relative}, mean {mean}");
}
