//! Specular surfaces through both passes, each against an analytic or independent expectation:
//! pass two's mirror, pane and glass (issue 4), and pass one's window form factors and mirror
//! images against ray-cast extended form factors (issue 3).

mod common;

use glam::Vec3;
use radray_radiosity::extended::MirrorMethod;
use radray_scenegen::{CameraDef, GltfBuilder, MaterialDef};
use radray_trace::RenderSettings;

/// A lossless thin slab's transmittance T' = (1 - R) / (1 + R) at incidence cosine `cos`, with
/// R the unpolarised Fresnel reflectance of one interface of index `n`: ../shared/SCENES.md's
/// rule, worked here from the Fresnel equations rather than taken from radray_optics.
fn slab_transmittance(cos: f64, n: f64) -> f64 {
    let sin_t = (1.0 - cos * cos).max(0.0).sqrt() / n;
    let cos_t = (1.0 - sin_t * sin_t).sqrt();
    let rs = ((cos - n * cos_t) / (cos + n * cos_t)).powi(2);
    let rp = ((n * cos - cos_t) / (n * cos + cos_t)).powi(2);
    let r = 0.5 * (rs + rp);
    (1.0 - r) / (1.0 + r)
}

fn camera(b: &mut GltfBuilder, position: [f32; 3], forward: [f32; 3], yfov: f32) {
    b.camera(CameraDef { name: "camera".into(), position, forward, up: [0.0, 1.0, 0.0], yfov, aspect_ratio: 1.0 });
}

fn quick() -> RenderSettings {
    RenderSettings { samples: 2, edge_samples: 2, raytrace: false, ..RenderSettings::default() }
}

fn coarse() -> radray_radiosity::Settings {
    let mut s = radray_radiosity::Settings::preset(radray_radiosity::Quality::Draft);
    s.refine.threshold = 0.0;
    s
}

/// A mirror of reflectance 0.8 facing a uniform emitting panel of radiance 1: every pixel that
/// sees the mirror shows 0.8.
#[test]
fn mirror_shows_the_panel_times_its_reflectance() {
    let mut b = GltfBuilder::new();
    let mirror = b.material(MaterialDef::mirror("mirror", [0.8, 0.8, 0.8]));
    let panel = b.material(MaterialDef::emitter("panel", [0.0; 3], [1.0; 3]));
    b.quads("mirror", &[[[-2.0, -2.0, 0.0], [2.0, -2.0, 0.0], [2.0, 2.0, 0.0], [-2.0, 2.0, 0.0]]], Some(mirror));
    b.quads("panel", &[[[-20.0, -20.0, 3.0], [-20.0, 20.0, 3.0], [20.0, 20.0, 3.0], [20.0, -20.0, 3.0]]], Some(panel));
    camera(&mut b, [0.0, 0.0, 1.0], [0.0, 0.0, -1.0], 0.8);
    let scene = common::scene_from(&b, "mirror-panel.glb");
    let (frame, _) = common::render(&scene, &coarse(), 32, 32, &quick());
    for (p, s) in frame.combined.pixels.iter().zip(&frame.specular_hit) {
        assert!(*s, "every pixel sees the mirror");
        assert!((*p - Vec3::splat(0.8)).abs().max_element() < 1e-4, "{p}");
    }
}

/// A thin pane (index 1.5) in front of a uniform panel of radiance 1: each pixel shows the
/// slab transmittance T'(theta) of its ray (nothing is behind the camera to reflect).
#[test]
fn pane_shows_the_slab_transmittance() {
    let mut b = GltfBuilder::new();
    let pane = b.material(MaterialDef::thin_window("pane", 1.5));
    let panel = b.material(MaterialDef::emitter("panel", [0.0; 3], [1.0; 3]));
    b.quads("pane", &[[[-5.0, -5.0, 0.0], [5.0, -5.0, 0.0], [5.0, 5.0, 0.0], [-5.0, 5.0, 0.0]]], Some(pane));
    b.quads("panel", &[[[-50.0, -50.0, -2.0], [50.0, -50.0, -2.0], [50.0, 50.0, -2.0], [-50.0, 50.0, -2.0]]], Some(panel));
    camera(&mut b, [0.0, 0.0, 1.0], [0.0, 0.0, -1.0], 1.6);
    let scene = common::scene_from(&b, "pane-panel.glb");
    let (frame, _) = common::render(&scene, &coarse(), 24, 24, &RenderSettings { samples: 4, ..quick() });
    let view = radray_trace::View::new(&scene.cameras[0], 24, 24);
    let mut worst = 0.0f32;
    for y in 0..24 {
        for x in 0..24 {
            // The pixel's box average of T'(theta), by a fine grid.
            let mut expected = 0.0;
            for j in 0..8 {
                for i in 0..8 {
                    let d = view.direction(x as f32 + (i as f32 + 0.5) / 8.0, y as f32 + (j as f32 + 0.5) / 8.0);
                    expected += slab_transmittance(d.z.abs() as f64, 1.5) as f32 / 64.0;
                }
            }
            worst = worst.max((frame.combined.get(x, y).x / expected - 1.0).abs());
        }
    }
    println!("worst relative deviation from T'(theta): {worst:.2e}; centre {}", frame.combined.get(12, 12).x);
    assert!(worst < 0.01, "{worst}");
    assert!((frame.combined.get(12, 12).x - 2.0 * 1.5 / (1.5 * 1.5 + 1.0)).abs() < 0.005);
}

/// Lossless glass inside the white furnace (radiance 2 everywhere): a sphere and a cube whose
/// grazing rays are totally reflected inside still show 2, and every path terminates.
#[test]
fn lossless_glass_in_the_furnace_shows_the_furnace() {
    let b = radray_scenegen::scenes::glass_furnace();
    let scene = common::scene_from(&b, "glass-furnace.glb");
    let mut s = coarse();
    s.solve.ambient = false;
    let (frame, solution) = common::render(&scene, &s, 48, 48, &RenderSettings { samples: 3, ..quick() });
    assert!(solution.stats.plan.iter().any(|l| l.contains("ray-cast extended form factors: on (sphere, cube")), "{:?}", solution.stats.plan);
    let glass_pixels = frame.specular_hit.iter().filter(|&&s| s).count();
    assert!(glass_pixels > 150, "{glass_pixels}");
    let dev: Vec<f32> = frame.combined.pixels.iter().map(|p| (p.x / 2.0 - 1.0).abs()).collect();
    let worst = dev.iter().copied().fold(0.0f32, f32::max);
    let off = dev.iter().filter(|&&d| d > 0.03).count();
    let mean = frame.combined.pixels.iter().map(|p| p.x as f64).sum::<f64>() / dev.len() as f64;
    println!("{glass_pixels} glass pixels, mean {mean:.4}, worst deviation {worst:.2e}, {off} pixels off by more than 3%");
    assert!(frame.combined.pixels.iter().all(|p| p.is_finite()));
    // Rays trapped in the faceted glass beyond the event cap, and the draft ray-cast noise, leave
    // a few silhouette pixels dark; the rest shows the furnace.
    // Measured: mean 1.9962, worst pixel 7.40%, 15 of 2304 pixels off by more than 3% (with
    // the final gather's unbiased estimate, whose noise shows where glass hides part of an
    // emitter; the ratio estimator before it gave 1.9940, 6.84% and 11).
    common::bound::exact("lossless glass in the furnace: the mean off 2", (mean / 2.0 - 1.0).abs(), 1.9e-3);
    common::bound::exact("lossless glass in the furnace: pixels off by more than 3%", off as f64, 15.0);
    common::bound::exact("lossless glass in the furnace: worst pixel", worst as f64, 0.0740);
}

/// Window form factors: a pane between an emitter and a receiver passes the kernel-weighted mean
/// of T'(theta), here computed by an independent quadrature over both squares; for a small,
/// distant pair that tends to 2n / (n^2 + 1). In both strategies: the hierarchy's link rays
/// pass panes with the same T'(theta) (issue 13).
#[test]
fn pane_between_plates_passes_the_mean_slab_transmittance() {
    let plates = |with_pane: bool, size: f32, gap: f32| {
        let mut b = GltfBuilder::new();
        let emitter = b.material(MaterialDef::emitter("emitter", [0.0; 3], [1.0; 3]));
        let black = b.material(MaterialDef::diffuse("receiver", [0.0; 3]));
        let pane = b.material(MaterialDef::thin_window("pane", 1.5));
        let h = size / 2.0;
        b.quads("receiver", &[[[-h, 0.0, -h], [-h, 0.0, h], [h, 0.0, h], [h, 0.0, -h]]], Some(black));
        b.quads("emitter", &[[[-h, gap, -h], [h, gap, -h], [h, gap, h], [-h, gap, h]]], Some(emitter));
        if with_pane {
            let w = size * 2.0;
            b.quads("pane", &[[[-w, gap / 2.0, -w], [w, gap / 2.0, -w], [w, gap / 2.0, w], [-w, gap / 2.0, w]]], Some(pane));
        }
        camera(&mut b, [0.0, gap / 2.0, 3.0 * gap], [0.0, 0.0, -1.0], 0.5);
        common::scene_from(&b, "pane-plates.glb")
    };
    let receiver_irradiance = |scene: &radray_scene::Scene, hierarchy: bool| {
        let mut s = radray_radiosity::Settings::preset(radray_radiosity::Quality::High);
        s.refine.threshold = 0.0;
        s.formfactor.receiver_samples = 4;
        s.formfactor.source_samples = 4;
        if hierarchy {
            s.hierarchy.mode = radray_radiosity::HierarchyMode::On;
        }
        let (solution, _) = common::solve(scene, &s);
        assert_eq!(solution.stats.strategy, if hierarchy { "hierarchy" } else { "patch-element" });
        let report = radray_radiosity::report::Report::new(scene, &solution);
        let v: serde_json::Value = serde_json::from_str(&report.to_json()).unwrap();
        v["surfaces"].as_array().unwrap().iter().find(|s| s["name"] == "receiver").unwrap()["irradiance"][0].as_f64().unwrap()
    };
    // Independent quadrature: kernel-weighted mean of T'(theta) over two unit squares 1 apart.
    let quadrature = |size: f64, gap: f64| {
        let n = 24;
        let (mut num, mut den) = (0.0, 0.0);
        let at = |i: usize| (i as f64 + 0.5) / n as f64 * size - size / 2.0;
        for (a, b) in (0..n).flat_map(|a| (0..n).map(move |b| (a, b))) {
            for (c, d) in (0..n).flat_map(|c| (0..n).map(move |d| (c, d))) {
                let r2 = (at(a) - at(c)).powi(2) + (at(b) - at(d)).powi(2) + gap * gap;
                let cos = gap / r2.sqrt();
                let k = cos * cos / r2;
                num += k * slab_transmittance(cos, 1.5);
                den += k;
            }
        }
        num / den
    };
    for hierarchy in [false, true] {
        for (size, gap, tolerance) in [(1.0f32, 1.0f32, 0.01), (0.1, 10.0, 0.01)] {
            let ratio = receiver_irradiance(&plates(true, size, gap), hierarchy) / receiver_irradiance(&plates(false, size, gap), hierarchy);
            let expected = quadrature(size as f64, gap as f64);
            println!("{}: plates {size} m apart {gap} m: through the pane {ratio:.5}, quadrature {expected:.5}, 2n/(n^2+1) = {:.5}", if hierarchy { "hierarchy" } else { "patch and element" }, 3.0 / 3.25);
            assert!((ratio / expected - 1.0).abs() < tolerance, "{ratio} vs {expected}");
        }
    }
    assert!((quadrature(0.1, 10.0) - 3.0 / 3.25).abs() < 1e-4);
}

/// A planar mirror's contribution to the diffuse surfaces by mirror images and by ray-cast
/// extended form factors agrees within the ray casting's sampling error (the Cornell box with
/// the mirror and no other specular surface).
#[test]
fn mirror_images_and_ray_cast_form_factors_agree() {
    let scene = common::scene_from(&radray_scenegen::scenes::cornell_mirror(), "cornell-mirror.glb");
    // Measured 1.8% apart in all (0.47141 by images, 0.46234 by rays; 256 rays per receiver
    // point): the rays' own sampling error, as the per-surface figures (up to 9% on the floor,
    // which sees the mirror at grazing angles) show.
    let (images, rays) = through_the_mirror(&scene, &["glass_sphere", "mirror"], 256);
    common::bound::exact("mirror images against ray-cast form factors: the power through the mirror", (rays / images - 1.0).abs(), 0.0179);
}

/// Issue 14: a mirror of many planar faces (the Cornell box's tall block, mirror-faced) is
/// carried plane by plane by mirror images, not ray-cast, and they agree with ray casting.
#[test]
fn a_mirror_of_many_faces_gets_mirror_images_per_face() {
    let scene = common::scene_from(&radray_scenegen::scenes::cornell_mirror_box(), "cornell-mirror-box.glb");
    let plan = radray_radiosity::Plan::new(&scene, &radray_radiosity::mesh::Mesh::build(&scene, coarse().sizes), &coarse().extended);
    println!("{:?}", plan.lines);
    assert!(plan.lines.iter().any(|l| l.starts_with("mirror images: on (tall_block: ") && l.contains("5 planes")), "{:?}", plan.lines);
    assert!(plan.lines.iter().any(|l| l.starts_with("ray-cast extended form factors: off")), "{:?}", plan.lines);
    // Measured 0.2% apart at draft sizes and 4096 rays (radray solve --report); here 1.6% at
    // 1024 rays, 4.5% at 256: the rays converge on the images.
    let (images, rays) = through_the_mirror(&scene, &["tall_block"], 1024);
    assert!((rays / images - 1.0).abs() < 0.04, "{rays} vs {images}");
}

/// The power every surface but `skip` receives by way of the mirrors, by mirror images and by
/// ray casting (`--mirror-method raycast`, `rays` per receiver point): the difference each
/// makes to a solve without mirror images or ray casting.
fn through_the_mirror(scene: &radray_scene::Scene, skip: &[&str], rays: u32) -> (f64, f64) {
    let run = |images: bool, method: MirrorMethod| {
        let mut s = coarse();
        s.extended.mirror_method = method;
        s.extended.mirror_images = images;
        s.extended.ray_cast = images;
        s.extended.rays = rays;
        let (solution, _) = common::solve(scene, &s);
        let report = radray_radiosity::report::Report::new(scene, &solution);
        let v: serde_json::Value = serde_json::from_str(&report.to_json()).unwrap();
        let mut out = std::collections::BTreeMap::new();
        for s in v["surfaces"].as_array().unwrap() {
            let h: Vec<f64> = s["irradiance"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
            out.insert(format!("{} {}", s["name"].as_str().unwrap(), s["face"].as_str().unwrap()), h.iter().sum::<f64>() * s["area"].as_f64().unwrap());
        }
        out
    };
    // Nothing else is specular, so the differences are the mirror's alone.
    let none = run(false, MirrorMethod::Image);
    let images = run(true, MirrorMethod::Image);
    let raycast = run(true, MirrorMethod::RayCast);
    let (mut through_images, mut through_rays) = (0.0, 0.0);
    for (name, base) in &none {
        if skip.iter().any(|s| name.starts_with(s)) {
            continue;
        }
        let (a, b) = (images[name] - base, raycast[name] - base);
        println!("{name}: received through the mirror (power): images {a:.5}, ray cast {b:.5}");
        through_images += a;
        through_rays += b;
    }
    println!("total through the mirror: images {through_images:.5}, ray cast {through_rays:.5}");
    assert!(through_images > 0.0);
    (through_images, through_rays)
}

/// Issue 6: a right-angle glass prism seen through one leg shows, by total internal reflection
/// at its hypotenuse, the panel beside it: radiance (1 - F0)^2 = 0.9216 of the panel's (in and
/// out at normal incidence; nothing refracts out of the hypotenuse at 45 degrees, beyond the
/// critical 41.8), and every path ends.
#[test]
fn glass_prism_reflects_totally_at_its_hypotenuse() {
    let mut b = GltfBuilder::new();
    let glass = b.material(MaterialDef::glass("glass", 1.5));
    let panel = b.material(MaterialDef::emitter("panel", [0.0; 3], [1.0; 3]));
    // Cross-section (x, z): P0 (0, 0), P1 (1, 0), P2 (0, -1), extruded along y in [-1, 1].
    let (p0, p1, p2) = ([0.0f32, 0.0], [1.0f32, 0.0], [0.0f32, -1.0]);
    let at = |p: [f32; 2], y: f32| [p[0], y, p[1]];
    let centre = [1.0 / 3.0, 0.0, -1.0 / 3.0];
    let away = |q: [[f32; 3]; 4]| {
        let f = radray_scenegen::scenes::facing(q, centre);
        [f[3], f[2], f[1], f[0]]
    };
    let faces = [
        away([at(p0, -1.0), at(p1, -1.0), at(p1, 1.0), at(p0, 1.0)]),
        away([at(p0, -1.0), at(p2, -1.0), at(p2, 1.0), at(p0, 1.0)]),
        away([at(p1, -1.0), at(p2, -1.0), at(p2, 1.0), at(p1, 1.0)]),
    ];
    b.quads("prism_sides", &faces, Some(glass));
    let cap = |y: f32, up: bool| {
        let (a, bb, c) = (at(p0, y), at(p1, y), at(p2, y));
        let n_up = (bb[2] - a[2]) * (c[0] - a[0]) - (bb[0] - a[0]) * (c[2] - a[2]) > 0.0;
        if n_up == up {
            (vec![a, bb, c], vec![0u32, 1, 2])
        } else {
            (vec![a, c, bb], vec![0u32, 1, 2])
        }
    };
    let (top, ti) = cap(1.0, true);
    let (bottom, bi) = cap(-1.0, false);
    b.mesh("prism_top", top, ti, Some(glass));
    b.mesh("prism_bottom", bottom, bi, Some(glass));
    b.quads("panel", &[radray_scenegen::scenes::facing([[-2.0, -20.0, -20.0], [-2.0, -20.0, 20.0], [-2.0, 20.0, 20.0], [-2.0, 20.0, -20.0]], [0.0; 3])], Some(panel));
    camera(&mut b, [0.5, 0.0, 3.0], [0.0, 0.0, -1.0], 0.05);
    let scene = common::scene_from(&b, "prism.glb");
    let (frame, _) = common::render(&scene, &coarse(), 16, 16, &quick());
    let expected = (1.0 - ((1.5f32 - 1.0) / 2.5).powi(2)).powi(2);
    for p in &frame.combined.pixels {
        assert!(p.is_finite());
        assert!((p.x / expected - 1.0).abs() < 0.01, "{} vs {expected}", p.x);
    }
}

/// Issue 6: two facing mirrors (reflectance 0.9) in a lit room. Mirror images stop at the
/// depth (chains grow linearly, not exponentially: two mirrors alternate), pass two stops at its
/// depth; the solution is finite and bounded by the lossless one, and depth 8 adds little to 2.
#[test]
fn two_facing_mirrors_terminate_by_depth() {
    let mut b = radray_scenegen::scenes::furnace(0.5, 0.0);
    let lamp = b.material(MaterialDef::emitter("lamp", [0.5; 3], [5.0; 3]));
    let mirror = b.material(MaterialDef::mirror("mirror", [0.9; 3]));
    b.quads("lamp", &[[[-0.1, 0.499, -0.1], [0.1, 0.499, -0.1], [0.1, 0.499, 0.1], [-0.1, 0.499, 0.1]]], Some(lamp));
    b.quads("mirror_a", &[radray_scenegen::scenes::facing([[-0.45, -0.3, -0.3], [-0.45, -0.3, 0.3], [-0.45, 0.3, 0.3], [-0.45, 0.3, -0.3]], [0.0; 3])], Some(mirror));
    b.quads("mirror_b", &[radray_scenegen::scenes::facing([[0.45, -0.3, -0.3], [0.45, -0.3, 0.3], [0.45, 0.3, 0.3], [0.45, 0.3, -0.3]], [0.0; 3])], Some(mirror));
    let scene = common::scene_from(&b, "facing-mirrors.glb");
    let floor_of = |depth: u32| {
        let mut s = coarse();
        s.extended.mirror_depth = depth;
        let (frame, solution) = common::render(&scene, &s, 32, 32, &RenderSettings { max_depth: depth, ..quick() });
        let chains = solution.stats.plan.iter().find(|l| l.starts_with("mirror images")).cloned().unwrap();
        assert!(frame.combined.pixels.iter().all(|p| p.is_finite() && p.max_element() < 10.0));
        let mean = frame.combined.pixels.iter().map(|p| p.x as f64).sum::<f64>() / frame.combined.pixels.len() as f64;
        println!("depth {depth}: {chains}; image mean {mean:.5}");
        (chains, mean)
    };
    let (c2, m2) = floor_of(2);
    let (c8, m8) = floor_of(8);
    assert!(c2.contains("4 chain(s)"), "{c2}");
    assert!(c8.contains("16 chain(s)"), "{c8}");
    assert!(m8 >= m2 && m8 < m2 * 1.1, "{m2} -> {m8}");
}

/// A glossy metal (colour 1, roughness 0.2) in the furnace: pass one ray-casts it (its GGX lobe
/// sampled), pass two gathers its lobe through the frustum and samples the emitters, weighed by
/// multiple importance; single-scattering GGX keeps all but a few percent at this roughness, so
/// the metal's mean stays just below 2.
#[test]
fn glossy_metal_in_the_furnace_keeps_almost_everything() {
    let mut b = radray_scenegen::scenes::furnace(0.5, 1.0);
    let metal = b.material(MaterialDef::glossy_metal("brushed", [1.0; 3], 0.2).double_sided());
    b.quads("plate", &[[[-0.3, -0.4, -0.1], [0.3, -0.4, -0.1], [0.3, -0.1, -0.35], [-0.3, -0.1, -0.35]]], Some(metal));
    let scene = common::scene_from(&b, "glossy-furnace.glb");
    let mut s = coarse();
    s.solve.ambient = false;
    let (frame, solution) = common::render(&scene, &s, 32, 32, &RenderSettings { samples: 3, ..quick() });
    assert!(solution.stats.plan.iter().any(|l| l.contains("ray-cast extended form factors: on (plate")), "{:?}", solution.stats.plan);
    let metal_pixels: Vec<f32> = frame.combined.pixels.iter().zip(&frame.specular_hit).filter(|(_, s)| **s).map(|(p, _)| p.x).collect();
    let mean = metal_pixels.iter().sum::<f32>() / metal_pixels.len().max(1) as f32;
    // Pixels are noisy since the lobe also samples the emitters (every wall is one here): the
    // brightest pixel reached 2.085 at 9 samples, 2.050 at 36, the metal's mean staying at
    // 1.989 (noise, not energy made), so the bound is on 2x2 blocks: the brightest, 2.040 with
    // light sampling or without it and at any sample count, is pass one's, near the plate
    // (2.052 since each ray-cast ray leaves from a point of its own, the mean 1.988).
    let blocks = frame.combined.downsample(2);
    let max = blocks.pixels.iter().map(|p| p.x).fold(0.0f32, f32::max);
    println!("{} metal pixels, mean {mean:.4}; brightest 2x2 block {max:.4}", metal_pixels.len());
    assert!(metal_pixels.len() > 100);
    // Measured 1.9908: what GGX single scattering loses (0.9% here; 1.9878 when the bound was
    // first set).
    assert!(mean < 2.0, "{mean}");
    common::bound::at_least("glossy metal in the furnace: the metal's mean", mean as f64, 2.0, 1.9908, 0.0);
    assert!(max < 2.06, "{max}");
}

/// Issue 4: the layers written to EXR read back, through the exr crate, under their
/// `layer.R/G/B` names with the very values rendered.
#[test]
fn exr_layers_round_trip() {
    use radray_image::exr_io::{read_channels, read_layer, write, Channels};
    let scene = common::scene_from(&radray_scenegen::scenes::cornell_mirror_glass(), "cornell-mirror-glass.glb");
    let (frame, _) = common::render(&scene, &coarse(), 24, 24, &RenderSettings { samples: 1, edge_samples: 1, ..RenderSettings::default() });
    let raytrace = frame.raytrace.as_ref().expect("asked for");
    let path = common::scratch("exr_round_trip").join("layers.exr");
    write(&path, 24, 24, &[Channels::Rgb("combined", &frame.combined), Channels::Rgb("radiosity", &frame.radiosity), Channels::Rgb("specular", &frame.specular), Channels::Rgb("raytrace", raytrace), Channels::Single("depth.Z", &frame.depth)]).unwrap();
    let (_, _, channels) = read_channels(&path).unwrap();
    let mut names: Vec<&str> = channels.iter().map(|(n, _)| n.as_str()).collect();
    names.sort();
    assert_eq!(names, ["combined.B", "combined.G", "combined.R", "depth.Z", "radiosity.B", "radiosity.G", "radiosity.R", "raytrace.B", "raytrace.G", "raytrace.R", "specular.B", "specular.G", "specular.R"]);
    for (name, image) in [("combined", &frame.combined), ("radiosity", &frame.radiosity), ("specular", &frame.specular), ("raytrace", raytrace)] {
        assert_eq!(&read_layer(&path, name).unwrap(), image, "layer {name}");
    }
    let depth = &channels.iter().find(|(n, _)| n == "depth.Z").unwrap().1;
    assert!(depth.iter().zip(&frame.depth).all(|(a, b)| a.to_bits() == b.to_bits()));
}
