//! Punctual lights (`KHR_lights_punctual`, ../shared/SCENES.md): a point light over a diffuse
//! plane gives the analytic radiance rho I cos(theta) / (pi r^2) at every pixel, a spot its
//! falloff, a directional light E cos(theta); the lights' direct light is pass two's per pixel and
//! pass one's direct share, so it is counted once; and bad lights are refused by name.

mod common;

use glam::Vec3;
use radray_scenegen::{CameraDef, GltfBuilder, LightDef, MaterialDef};
use radray_trace::RenderSettings;

const RHO: f32 = 0.5;

/// A 2 m square diffuse plane at y = 0 seen from straight above, lit by `light` alone.
fn plane_under(light: LightDef) -> GltfBuilder {
    let mut b = GltfBuilder::new();
    let grey = b.material(MaterialDef::diffuse("grey", [RHO; 3]));
    b.quads("plane", &[[[-1.0, 0.0, 1.0], [1.0, 0.0, 1.0], [1.0, 0.0, -1.0], [-1.0, 0.0, -1.0]]], Some(grey));
    b.light(light);
    b.camera(CameraDef { name: "camera".into(), position: [0.0, 2.0, 0.0], forward: [0.0, -1.0, 0.0], up: [0.0, 0.0, -1.0], yfov: 2.0 * (0.45f32).atan(), aspect_ratio: 1.0 });
    b
}

fn point(intensity: f32) -> LightDef {
    LightDef { name: "bulb".into(), kind: "point", color: [1.0, 0.8, 0.6], intensity, position: [0.2, 0.7, -0.1], direction: [0.0, -1.0, 0.0], cones: (0.0, 0.0), range: None }
}

/// The largest relative difference, over every pixel, of the render's radiance from `expected`
/// averaged over a 4x4 grid in the pixel (its box-filtered value), where that is above `floor`
/// of the brightest.
fn worst_pixel(b: &GltfBuilder, floor: f32, expected: impl Fn(Vec3) -> Vec3) -> f32 {
    worst_pixel_of(b, floor, |f| &f.combined, expected)
}

/// [`worst_pixel`] on the layer `layer` picks.
fn worst_pixel_of(b: &GltfBuilder, floor: f32, layer: impl Fn(&radray_trace::Frame) -> &radray_image::Image, expected: impl Fn(Vec3) -> Vec3) -> f32 {
    let scene = common::scene_from(b, "punctual.glb");
    assert!(scene.warnings.iter().all(|w| !w.contains("light")), "{:?}", scene.warnings);
    assert_eq!(scene.lights.len(), 1);
    let (w, h) = (64, 64);
    let (frame, _) = common::render(&scene, &radray_radiosity::Settings::draft(), w, h, &RenderSettings { raytrace: false, ..RenderSettings::preset(radray_radiosity::Quality::Draft) });
    let view = radray_trace::View::new(&scene.cameras[0], w, h);
    let mut truth = vec![Vec3::ZERO; w * h];
    for y in 0..h {
        for x in 0..w {
            let mut sum = Vec3::ZERO;
            for j in 0..4 {
                for i in 0..4 {
                    let (o, d) = (view.position, view.direction(x as f32 + (i as f32 + 0.5) / 4.0, y as f32 + (j as f32 + 0.5) / 4.0));
                    let t = -o.y / d.y;
                    let p = o + d * t;
                    sum += if t > 0.0 && p.x.abs() <= 1.0 && p.z.abs() <= 1.0 { expected(p) } else { Vec3::ZERO };
                }
            }
            truth[y * w + x] = sum / 16.0;
        }
    }
    let peak = truth.iter().map(|v| v.max_element()).fold(0.0, f32::max);
    let image = layer(&frame);
    let errs: Vec<(usize, f32)> = image.pixels.iter().zip(&truth).enumerate().filter(|(_, (_, t))| t.max_element() > floor * peak).map(|(i, (a, t))| (i, ((*a - *t).abs() / *t).max_element())).collect();
    let (wi, we) = errs.iter().copied().fold((0, 0.0f32), |m, c| if c.1 > m.1 { c } else { m });
    println!("worst at ({}, {}): {:?} against {:?}; {} of {} pixels over 0.5%", wi % w, wi / w, image.pixels[wi], truth[wi], errs.iter().filter(|e| e.1 > 0.005).count(), errs.len());
    we
}

#[test]
fn a_point_light_over_a_plane_gives_rho_i_cos_over_pi_r_squared_at_every_pixel() {
    let l = point(3.0);
    let (at, i) = (Vec3::from(l.position), Vec3::from(l.color) * l.intensity);
    let worst = worst_pixel(&plane_under(l), 0.01, |p| {
        let d = at - p;
        RHO * i * (d.y / d.length()) / (std::f32::consts::PI * d.length_squared())
    });
    println!("point light: worst pixel {:.3}%", 100.0 * worst);
    // Measured 0.075% (was held under 0.5%); the final gather's shadow rays are exact here.
    common::bound::check("point light over a plane: worst pixel", worst as f64, 7.5e-4, 1e-5, common::bound::MARGIN);
}

/// Issue 16: a punctual light reaches a diffuse surface by way of a flat mirror as its mirror
/// image. A vertical mirror beside the plane: every pixel's direct light is the light's and its
/// image's, rho (I cos / r^2 + rho_m I cos' / r'^2) / pi, r' the path's length by the mirror.
#[test]
fn a_point_light_in_a_mirror_lights_the_plane_as_its_image_does() {
    let l = point(3.0);
    let (at, i) = (Vec3::from(l.position), Vec3::from(l.color) * l.intensity);
    let mut b = plane_under(l);
    let rho_m = Vec3::new(0.9, 0.8, 0.7);
    let mirror = b.material(MaterialDef::mirror("mirror", rho_m.to_array()));
    let x_m = -1.05f32;
    b.quads("mirror", &[[[x_m, 0.0, -1.2], [x_m, 1.5, -1.2], [x_m, 1.5, 1.2], [x_m, 0.0, 1.2]]], Some(mirror));
    let image = Vec3::new(2.0 * x_m - at.x, at.y, at.z);
    let lit = |from: Vec3, p: Vec3| {
        let d = from - p;
        i * (d.y / d.length()) / d.length_squared()
    };
    let worst = worst_pixel_of(&b, 0.01, |f| f.direct.as_ref().expect("a direct layer"), |p| RHO * (lit(at, p) + rho_m * lit(image, p)) / std::f32::consts::PI);
    println!("point light and its mirror image: worst pixel {:.3}%", 100.0 * worst);
    // Measured 0.072% (was held under 0.5%).
    common::bound::check("point light and its mirror image: worst pixel", worst as f64, 7.2e-4, 1e-5, common::bound::MARGIN);

    // Pass one's direct share holds the image's light too: the plane's direct power against
    // the integral of the same irradiance (a 400x400 midpoint rule).
    let scene = common::scene_from(&b, "mirrored.glb");
    let (solution, _) = common::solve(&scene, &radray_radiosity::Settings::draft());
    let mesh = solution.mesh();
    let plane = scene.surfaces.iter().position(|s| s.name == "plane").unwrap() as u32;
    let solved: f64 = solution.leaves().iter().map(|&e| (e, &mesh.elements[e as usize])).filter(|(_, el)| mesh.polygons[el.polygon as usize].surface == plane).map(|(e, el)| solution.direct_irradiance()[e as usize].x as f64 * el.area).sum();
    let n = 400;
    let exact: f64 = (0..n * n)
        .map(|k| {
            let p = Vec3::new(-1.0 + 2.0 * ((k % n) as f32 + 0.5) / n as f32, 0.0, -1.0 + 2.0 * ((k / n) as f32 + 0.5) / n as f32);
            (lit(at, p) + rho_m * lit(image, p)).x as f64 * 4.0 / (n * n) as f64
        })
        .sum();
    println!("plane's direct power: pass one {solved:.5} W, exact {exact:.5} W ({:+.3}%)", 100.0 * (solved / exact - 1.0));
    // Measured +0.032% (was held under 1%).
    common::bound::check("point light and its mirror image: pass one's direct power", (solved / exact - 1.0).abs(), 3.2e-4, 1e-5, common::bound::MARGIN);
}

/// Issue 16: sunlight through a thin pane lands with the pane's slab transmittance at the sun's
/// angle, T'(theta) = (1 - R) / (1 + R) of ../shared/SCENES.md, R the unpolarised Fresnel
/// reflectance of one interface (computed here from Snell's law, not by radray's optics): a
/// pane over the whole plane, every pixel's direct light rho E cos(theta) T'(theta) / pi.
#[test]
fn sunlight_through_a_pane_lands_with_the_panes_transmittance_at_the_suns_angle() {
    let direction = Vec3::new(0.75, -0.45, 0.3).normalize();
    let sun = LightDef { name: "sun".into(), kind: "directional", color: [1.0, 0.9, 0.8], intensity: 5.0, position: [0.0, 3.0, 0.0], direction: direction.to_array(), cones: (0.0, 0.0), range: None };
    let e = Vec3::from(sun.color) * sun.intensity;
    // The plane of plane_under, seen from just under the pane (the camera between them sees
    // the plane directly, whose direct layer is then the sun's light on it).
    let mut b = GltfBuilder::new();
    let grey = b.material(MaterialDef::diffuse("grey", [RHO; 3]));
    b.quads("plane", &[[[-1.0, 0.0, 1.0], [1.0, 0.0, 1.0], [1.0, 0.0, -1.0], [-1.0, 0.0, -1.0]]], Some(grey));
    b.light(sun);
    b.camera(CameraDef { name: "camera".into(), position: [0.0, 0.45, 0.0], forward: [0.0, -1.0, 0.0], up: [0.0, 0.0, -1.0], yfov: 2.0 * 1.8f32.atan(), aspect_ratio: 1.0 });
    let pane = b.material(MaterialDef::thin_window("pane", 1.5));
    b.quads("pane", &[[[-2.2, 0.5, 2.2], [2.2, 0.5, 2.2], [2.2, 0.5, -2.2], [-2.2, 0.5, -2.2]]], Some(pane));
    let cos_i = -direction.y;
    let sin_t = (1.0 - cos_i * cos_i).sqrt() / 1.5;
    let cos_t = (1.0 - sin_t * sin_t).sqrt();
    let rs = ((cos_i - 1.5 * cos_t) / (cos_i + 1.5 * cos_t)).powi(2);
    let rp = ((1.5 * cos_i - cos_t) / (1.5 * cos_i + cos_t)).powi(2);
    let r = 0.5 * (rs + rp);
    let t = (1.0 - r) / (1.0 + r);
    println!("sun {:.1} degrees from the pane's normal: R {r:.4}, T' {t:.4}", cos_i.acos().to_degrees());
    let worst = worst_pixel_of(&b, 0.01, |f| f.direct.as_ref().expect("a direct layer"), |_| RHO * e * cos_i * t / std::f32::consts::PI);
    println!("sun through a pane: worst pixel {:.3}%", 100.0 * worst);
    // Measured 0.000% (f32 rounding; was held under 0.5%).
    common::bound::check("sun through a pane: worst pixel", worst as f64, 0.0, 1e-5, common::bound::MARGIN);
}

#[test]
fn a_spot_and_a_directional_light_follow_their_rules() {
    let spot = LightDef { kind: "spot", cones: (0.3, 0.7), direction: [0.2, -1.0, 0.1], ..point(4.0) };
    // The expected light, worked here from ../shared/SCENES.md's rule (not radray's Light):
    // E = I a^2 cos(theta) / r^2 with a = clamp((c - cos outer) / max(0.001, cos inner - cos
    // outer), 0, 1), c the cosine off the axis.
    let (at, axis, intensity) = (Vec3::from(spot.position), Vec3::from(spot.direction).normalize(), Vec3::from(spot.color) * spot.intensity);
    let spot_light = |p: Vec3| {
        let d = p - at;
        let r2 = d.length_squared();
        let l = d / r2.sqrt();
        let a = ((l.dot(axis) - 0.7f32.cos()) / (0.3f32.cos() - 0.7f32.cos()).max(0.001)).clamp(0.0, 1.0);
        intensity * a * a * (-l.y).max(0.0) / r2
    };
    // Near the outer cone the falloff a^2 halves within a tenth of a pixel's width at a = 0.1,
    // so a pixel's few samples and the 4x4 grid disagree there by tens of percent (the same
    // pixel integral, sampled apart). From a fifth of the peak on, measured 1.7% at worst, on
    // the inner cone's edge, where a^2 has a kink that pass two's pixels, the mean of their
    // corners where all four see one plain surface, interpolate across; 50 of 650 pixels are
    // over 0.5%.
    let worst = worst_pixel(&plane_under(spot.clone()), 0.2, |p| spot_light(p) * RHO / std::f32::consts::PI);
    println!("spot: worst pixel {:.3}% (above a fifth of the peak)", 100.0 * worst);
    common::bound::check("spot over a plane: worst pixel above a fifth of the peak", worst as f64, 1.713e-2, 1e-5, common::bound::MARGIN);
    let sun = LightDef { kind: "directional", intensity: 2.0, direction: [0.3, -1.0, -0.2], ..point(0.0) };
    let e = Vec3::from(sun.color) * 2.0 * (1.0 / Vec3::new(0.3, -1.0, -0.2).length());
    let worst = worst_pixel(&plane_under(sun), 0.01, |_| e * RHO / std::f32::consts::PI);
    println!("directional: worst pixel {:.3}%", 100.0 * worst);
    // Measured 0.000% (f32 rounding; was held under 0.5%).
    common::bound::check("directional light over a plane: worst pixel", worst as f64, 0.0, 1e-5, common::bound::MARGIN);
}

/// The point light's direct light in a closed box is counted once: pass one holds it in its
/// direct share, which the final gather replaces by its own per pixel, so the image with and
/// without the final gather agree on the mean (the final gather sharpens, not adds), and the
/// walls' power is the furnace's. Measured: patch and element, the light's direct power within
/// 0.05% of 4 pi I, the mean radiosity within 0.06% of rho Phi / ((1 - rho) A); the hierarchy
/// 0.51% and 0.68% (its coarser leaves' receiver points).
#[test]
fn a_point_light_in_a_room_is_counted_once() {
    let mut b = radray_scenegen::scenes::furnace(0.5, 0.0);
    b.light(LightDef { position: [0.0, 0.3, 0.0], ..point(1.0) });
    let scene = common::scene_from(&b, "lit-furnace.glb");
    let settings = radray_radiosity::Settings::draft();
    let with = common::render(&scene, &settings, 48, 48, &RenderSettings { raytrace: false, ..RenderSettings::preset(radray_radiosity::Quality::Draft) }).0;
    let without = common::render(&scene, &settings, 48, 48, &RenderSettings { raytrace: false, final_gather: false, ..RenderSettings::preset(radray_radiosity::Quality::Draft) }).0;
    let mean = |f: &radray_trace::Frame| f.combined.pixels.iter().map(|p| p.as_dvec3()).sum::<glam::DVec3>() / f.combined.pixels.len() as f64;
    let (a, b) = (mean(&with), mean(&without));
    println!("closed box lit by a point light: image mean {a:?} with the final gather, {b:?} without");
    // Measured 1.0013 in every channel (was held within 2%).
    assert!(a.x > 0.0);
    common::bound::check("point light in a closed box: final gather on against off", ((a / b) - glam::DVec3::ONE).abs().max_element(), 1.33e-3, 1e-5, common::bound::MARGIN);
    // In a closed box of reflectance 0.5 every watt is reflected until absorbed: the walls'
    // mean radiosity is rho times the power over the area, times 1 / (1 - rho); in either
    // strategy.
    for hierarchy in [radray_radiosity::HierarchyMode::Off, radray_radiosity::HierarchyMode::On] {
        let mut settings = settings;
        settings.hierarchy.mode = hierarchy;
        let (solution, _) = common::solve(&scene, &settings);
        let mesh = solution.mesh();
        let (mut power, mut area) = (0.0f64, 0.0f64);
        for &e in solution.leaves() {
            let a = mesh.elements[e as usize].area;
            power += solution.radiosity()[e as usize].x as f64 * a;
            area += a;
        }
        let emitted = 4.0 * std::f64::consts::PI * 1.0;
        let direct: f64 = solution.leaves().iter().map(|&e| solution.direct_irradiance()[e as usize].x as f64 * mesh.elements[e as usize].area).sum();
        let expected = emitted / (1.0 - 0.5) * 0.5 / area;
        println!("{hierarchy:?}: the light's direct power {direct:.4} of {emitted:.4}; mean radiosity {:.5}, expected rho Phi / (A (1 - rho)) = {expected:.5}", power / area);
        // Measured (was held within 1%): patch and element 0.050% and 0.059%, the hierarchy
        // 0.51% and 0.68%.
        let (d, r) = if hierarchy == radray_radiosity::HierarchyMode::Off { (5.0e-4, 5.9e-4) } else { (5.14e-3, 6.85e-3) };
        common::bound::check(&format!("point light in a closed box, {hierarchy:?}: direct power"), (direct / emitted - 1.0).abs(), d, 1e-5, common::bound::MARGIN);
        common::bound::check(&format!("point light in a closed box, {hierarchy:?}: the furnace's radiosity"), (power / area / expected - 1.0).abs(), r, 1e-5, common::bound::MARGIN);
    }
}

/// Blender's exporter marks `KHR_lights_punctual` required: such a file loads, lit.
#[test]
fn a_file_that_requires_punctual_lights_loads() {
    let (mut doc, bin) = plane_under(point(1.0)).to_json_and_bin();
    doc["extensionsRequired"] = serde_json::json!(["KHR_lights_punctual"]);
    let scene = radray_scene::load_slice(&radray_scenegen::glb_from_parts(&doc, &bin), "required.glb", None).expect("loads");
    assert_eq!(scene.lights.len(), 1);
    assert!(!scene.warnings.iter().any(|w| w.contains("emitter")), "{:?}", scene.warnings);
}

#[test]
fn bad_lights_are_refused_naming_the_light() {
    let load = |l: LightDef| radray_scene::load_slice(&plane_under(l).to_glb(), "bad-light.glb", None).map(|_| ()).unwrap_err().to_string();
    let e = load(point(-1.0));
    assert!(e.contains("light 'bulb'") && e.contains("intensity"), "{e}");
    let e = load(LightDef { kind: "spot", cones: (0.8, 0.5), ..point(1.0) });
    assert!(e.contains("light 'bulb'") && e.contains("cone"), "{e}");
    let e = load(LightDef { kind: "spot", cones: (0.1, 2.0), ..point(1.0) });
    assert!(e.contains("cone"), "{e}");
}
