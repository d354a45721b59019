//! `radray render`: solve (or load a solution), trace the camera's view, write the EXR and its
//! PNG previews.

use std::path::Path;
use std::time::Instant;

use anyhow::{bail, Context, Result};
use radray_scene::Camera;

use crate::args::{FinalGather, Interpolate, Layer, RenderArgs};
use crate::output::check_output;
use crate::pipeline::{accel_for, finish_checkpoint, load_scene, solve, Interrupted};
use crate::{progress, Log};

/// The largest image side, in pixels (a 16384 x 16384 frame of every layer takes about 20 GiB).
const MAX_SIDE: usize = 16384;

pub fn render(args: RenderArgs, log: &Log) -> Result<()> {
    let settings = args.solve.settings()?;
    if args.width == 0 || args.width > MAX_SIDE || args.height.is_some_and(|h| h == 0 || h > MAX_SIDE) {
        bail!("image size must be between 1 and {MAX_SIDE} pixels a side");
    }
    if !(args.exposure.is_finite() && args.exposure > 0.0) {
        bail!("--exposure {} must be a finite number above 0", args.exposure);
    }
    let preset = radray_trace::RenderSettings::preset(args.solve.quality());
    let spp = args.spp.unwrap_or(preset.samples * preset.samples);
    if spp == 0 || spp > 65536 {
        bail!("--spp {spp} must be between 1 and 65536");
    }
    check_output(&args.output, "exr")?;
    let scene = load_scene(args.scene.as_deref(), &args.input, log, true)?;
    let camera = match (&args.camera, scene.cameras.first()) {
        (Some(name), _) => match scene.cameras.iter().find(|c| &c.name == name) {
            Some(c) => c.clone(),
            None => {
                let names: Vec<&str> = scene.cameras.iter().map(|c| c.name.as_str()).collect();
                bail!("{}: no camera named '{name}' (cameras: {})", scene.source, if names.is_empty() { "none".to_string() } else { names.join(", ") });
            }
        },
        (None, Some(c)) => c.clone(),
        (None, None) => {
            let (min, max) = scene.bounds();
            log.warn("the scene has no camera; the view frames its bounding box from +Z");
            Camera::framing(min, max)
        }
    };
    let height = match (args.height, camera.aspect_ratio) {
        (None, Some(a)) => ((args.width as f32 / a).round() as usize).max(1),
        (None, None) => args.width,
        (Some(h), Some(a)) => {
            let wanted = ((args.width as f32 / a).round() as usize).max(1);
            if wanted != h {
                log.warn(format!("the camera's aspect ratio {a} wins over {}x{h}: rendering {}x{wanted}", args.width, args.width));
            }
            wanted
        }
        (Some(h), None) => h,
    };
    if height > MAX_SIDE {
        bail!("camera '{}': its aspect ratio makes the image {}x{height}, over {MAX_SIDE} pixels a side; give a larger --width or a camera with a wider aspect ratio", camera.name, args.width);
    }
    let (solution, accel) = match &args.solution {
        Some(path) => {
            let bytes = std::fs::read(path).with_context(|| format!("cannot read the solution {}", path.display()))?;
            let solution = radray_radiosity::RadiositySolution::from_bytes(&scene, &bytes).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
            log.info(format!("rendering the saved solution {} ({} elements), without solving", path.display(), solution.leaves().len()));
            (solution, accel_for(&scene))
        }
        None => solve(&scene, &settings, args.solve.form_factor_cache.as_deref(), &args.checkpoint, log)?,
    };
    let t = Instant::now();
    let view = radray_trace::View::new(&camera, args.width, height);
    let samples = (spp as f64).sqrt().ceil() as u32;
    // By default every layer, but no ray tracing where nothing is specular: the raytrace
    // layer is then left out unless asked for by name.
    let specular = scene.has_specular();
    let final_gather = args.final_gather == FinalGather::On;
    let layers: Vec<Layer> = args.layers.clone().unwrap_or_else(|| Layer::ALL.iter().copied().filter(|l| (specular || *l != Layer::Raytrace) && (final_gather || *l != Layer::Direct)).collect());
    if layers.contains(&Layer::Direct) && !final_gather {
        bail!("the direct layer needs the final gather (--final-gather on)");
    }
    if args.layers.is_none() && !specular {
        log.info("layers: raytrace left out (nothing specular to trace; --layers combined,raytrace,... asks for it)");
    }
    let render_settings = radray_trace::RenderSettings {
        samples,
        edge_samples: (samples * 4).max(16),
        smooth: matches!(args.interpolate, Interpolate::Smooth),
        max_depth: args.max_depth.unwrap_or(preset.max_depth),
        frustum_rays: args.frustum_rays.unwrap_or(preset.frustum_rays),
        raytrace: layers.contains(&Layer::Raytrace),
        final_gather,
        direct_rays: args.direct_rays.unwrap_or(preset.direct_rays),
        seed: args.solve.seed,
        ..preset
    };
    if final_gather && !(1..=4096).contains(&render_settings.direct_rays) {
        bail!("--direct-rays {} must be between 1 and 4096", render_settings.direct_rays);
    }
    if render_settings.frustum_rays == 0 || render_settings.frustum_rays > 256 {
        bail!("--frustum-rays {} must be between 1 and 256", render_settings.frustum_rays);
    }
    if render_settings.max_depth > 64 {
        bail!("--max-depth {} must be at most 64", render_settings.max_depth);
    }
    log.info(if specular {
        format!("pass two: Whitted ray tracing of the specular surfaces, depth {}, {} frustum ray(s) at the first specular bounce", render_settings.max_depth, render_settings.frustum_rays)
    } else {
        "pass two: no specular surface to trace".to_string()
    });
    log.info(if final_gather {
        format!("pass two: final gather of direct light, {} shadow rays a diffuse hit, over pass one's indirect light (--final-gather off shows pass one's radiosity alone)", render_settings.direct_rays)
    } else {
        "pass two: pass one's radiosity at diffuse hits (no final gather)".to_string()
    });
    let bar = progress::Bar::new(log.quiet);
    let solve_kept = match &args.checkpoint.checkpoint {
        Some(p) if args.solution.is_none() => format!("; the finished solve is in {} (run the same command to render it without solving)", p.display()),
        _ => String::new(),
    };
    let Some(frame) = radray_trace::render_cancellable(&scene, &accel, &solution, &view, &render_settings, &bar) else {
        return Err(Interrupted::new("pass two", &format!("no file was written{solve_kept}")).into());
    };
    let corners = if frame.corner_pixels() > 0 { format!(" ({:.0}% of pixels from shared corners: plain surface across the pixel)", 100.0 * frame.corner_pixels() as f64 / (args.width * height) as f64) } else { String::new() };
    log.info(format!("render: {}x{} at {} spp in {:.3} s{corners}", args.width, height, samples * samples, t.elapsed().as_secs_f64()));
    let settings_text = format!(
        "scene {}; camera {}; {}x{}, {} spp, {}; pass one: {}; pass two: {:?}",
        scene.source,
        camera.name,
        args.width,
        height,
        samples * samples,
        if args.solution.is_some() { "from a saved solution" } else { "solved" },
        format!("{:?}", settings.reproducible()),
        render_settings
    );
    let options = radray_image::exr_io::Options {
        compression: args.exr_compression.codec(),
        half: args.half,
        header: radray_image::exr_io::Header {
            software: format!("radray {}", env!("CARGO_PKG_VERSION")),
            settings: settings_text,
            world_to_camera: Some(view.world_to_camera()),
            world_to_ndc: Some(view.world_to_ndc(NEAR_CLIP)),
            near_clip: Some(NEAR_CLIP),
        },
    };
    write_frame(&args.output, &frame, &layers, args.exposure, &options).map_err(|e| match e.downcast::<Interrupted>() {
        Ok(_) => Interrupted::new("writing", &format!("the frame's files written so far were removed{solve_kept}")).into(),
        Err(e) => e,
    })?;
    let names: Vec<&str> = layers.iter().map(Layer::name).collect();
    log.info(format!("wrote {} (layers {}) with PNG previews beside it", args.output.display(), names.join(", ")));
    finish_checkpoint(&args.checkpoint);
    Ok(())
}

/// The near plane of the header's `worldToNDC` projection, in metres (radray clips nothing).
const NEAR_CLIP: f32 = 0.01;

/// The EXR of the chosen layers (combined as the beauty `R`, `G`, `B`, `A`), a PNG per colour
/// layer (`NAME.png` for combined, `NAME.LAYER.png` for the others) and, where all three are
/// there, the side-by-side sheet `NAME.sheet.png` of radiosity | raytrace | combined.
fn write_frame(output: &Path, frame: &radray_trace::Frame, layers: &[Layer], exposure: f32, options: &radray_image::exr_io::Options) -> Result<()> {
    use radray_image::exr_io::Channels;
    let mut channels = Vec::new();
    let mut colour: Vec<(Layer, &radray_image::Image)> = Vec::new();
    for &layer in layers {
        let image = match layer {
            Layer::Combined => Some(&frame.combined),
            Layer::Radiosity => Some(&frame.radiosity),
            Layer::Direct => frame.direct.as_ref(),
            Layer::Specular => Some(&frame.specular),
            Layer::Raytrace => frame.raytrace.as_ref(),
            _ => None,
        };
        match (layer, image) {
            (Layer::Combined, _) => {
                channels.push(Channels::Beauty(&frame.combined, &frame.alpha));
                colour.push((layer, &frame.combined));
            }
            (_, Some(image)) => {
                channels.push(Channels::Rgb(layer.name(), image));
                colour.push((layer, image));
            }
            (Layer::Depth, _) => channels.push(Channels::Single("depth.Z", &frame.depth)),
            (Layer::Normal, _) => channels.push(Channels::Xyz("normal", &frame.normal)),
            (Layer::Albedo, _) => channels.push(Channels::Rgb("albedo", &frame.albedo)),
            (Layer::Element, _) => channels.push(Channels::Single("element.id", &frame.element)),
            _ => {}
        }
    }
    // Every file or none: where one fails (a full disk, a folder in the PNG's place) or a
    // signal comes, the ones this run wrote already are removed, so no output is left that the
    // others do not match. Until the set is whole they are pending, so that a run ended at once
    // removes them too.
    let mut written: Vec<(std::path::PathBuf, radray_image::Pending)> = Vec::new();
    let result = write_outputs(output, frame, &channels, &colour, exposure, options, &mut written);
    if result.is_err() {
        for (path, _) in &written {
            let _ = std::fs::remove_file(path);
        }
    }
    result
}

/// Writes the EXR and the PNGs of [`write_frame`], recording in `written` each file once it is
/// whole, and stopping after any file if a signal came.
fn write_outputs(output: &Path, frame: &radray_trace::Frame, channels: &[radray_image::exr_io::Channels], colour: &[(Layer, &radray_image::Image)], exposure: f32, options: &radray_image::exr_io::Options, written: &mut Vec<(std::path::PathBuf, radray_image::Pending)>) -> Result<()> {
    let mut done = |path: &Path| -> Result<()> {
        written.push((path.to_path_buf(), radray_image::Pending::new(path)));
        match crate::signals::requested() {
            Some(_) => Err(Interrupted::new("writing", "").into()),
            None => Ok(()),
        }
    };
    radray_image::exr_io::write_with(output, frame.width, frame.height, channels, options)?;
    done(output)?;
    for (layer, image) in colour {
        let png = if *layer == Layer::Combined { output.with_extension("png") } else { output.with_extension(format!("{}.png", layer.name())) };
        radray_image::png::write(&png, image, exposure).with_context(|| format!("cannot write {}", png.display()))?;
        done(&png)?;
    }
    let find = |l: Layer| colour.iter().find(|(k, _)| *k == l).map(|(_, i)| *i);
    if let (Some(r), Some(t), Some(c)) = (find(Layer::Radiosity), find(Layer::Raytrace), find(Layer::Combined)) {
        let sheet = output.with_extension("sheet.png");
        let picture = radray_image::png::side_by_side(&[r, t, c]);
        radray_image::png::write(&sheet, &picture, exposure).with_context(|| format!("cannot write {}", sheet.display()))?;
        done(&sheet)?;
    }
    Ok(())
}
