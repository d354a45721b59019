//! `radray render`: solve (or load a solution), trace the camera's view, write the EXR and its
//! PNG previews.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context, Result};
use radray_scene::Camera;

use crate::args::{FinalGather, Interpolate, Layer, RenderArgs};
use crate::farm::{self, FrameRange, Index, Pattern};
use crate::fingerprint;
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
    let pattern = Pattern::new(&args.output)?;
    if args.tile.is_some_and(|t| t.index == Index::Auto) && args.frame == Some(Index::Auto) {
        bail!("--tile auto and --frame auto would both take the one array index; give one of them a number");
    }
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
    let band = match args.tile {
        None => None,
        Some(t) => {
            if t.count > height {
                bail!("--tile {}/{}: the frame has {height} rows, fewer than the bands asked for", t.index, t.count);
            }
            let i = match t.index {
                Index::Given(i) => i,
                Index::Auto => {
                    let (i, from) = farm::array_index(t.count, &format!("--tile auto/{}", t.count))?;
                    log.info(format!("band {i} of {} ({from})", t.count));
                    i
                }
            };
            Some((i, t.count))
        }
    };
    let mut frames = plan_frames(&args, &camera, &pattern, log)?;
    let specular = scene.has_specular();
    let final_gather = args.final_gather == FinalGather::On;
    let samples = (spp as f64).sqrt().ceil() as u32;
    // By default every layer, but no ray tracing where nothing is specular: the raytrace
    // layer is then left out unless asked for by name.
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
    // A video where a whole walk-through is rendered here; said before the work whether it
    // can be made.
    let video = frames.len() > 1 && band.is_none() && !args.no_video;
    let ffmpeg = video && ffmpeg_found();
    if video && !ffmpeg {
        log.warn(format!("ffmpeg is not installed: the walk-through is written as PNG and EXR frames without {} (install ffmpeg for it, or --no-video)", pattern.video().display()));
    }

    // What the images are made of, known before any work: the fingerprint in each file's
    // header, which merging and --skip-existing compare.
    let solution_bytes = match &args.solution {
        Some(path) => Some(std::fs::read(path).with_context(|| format!("cannot read the solution {}", path.display()))?),
        None => None,
    };
    let solution_id = match &solution_bytes {
        Some(b) => format!("solution file {:016x}", fingerprint::bytes(b)),
        None => format!("solved with {:016x}", radray_radiosity::persist::settings_fingerprint(&settings)),
    };
    let scene_id = format!("{:016x}", fingerprint::scene(&scene));
    let layer_names: Vec<&str> = layers.iter().map(Layer::name).collect();
    let format_id = format!("{}x{height}; layers {}; half {}; {}; exposure {}", args.width, layer_names.join(","), args.half, args.exr_compression.codec().name(), args.exposure);
    let settings_id = format!("{render_settings:?}");
    for f in &mut frames {
        let c = &f.camera;
        let camera_id = format!("{:?} {:?} {:?} {:?} {}", c.position, c.right, c.up, c.forward, c.yfov);
        f.fingerprint = fingerprint::image(&[&scene_id, &solution_id, &settings_id, &camera_id, &format_id]);
        if let Some((i, n)) = band {
            f.path = farm::band_path(&f.path, i, n);
        }
    }
    let count = frames.len();
    if args.skip_existing {
        frames.retain(|f| match existing(&f.path, &f.fingerprint, band.is_none().then_some(layers.as_slice())) {
            Existing::Same => {
                log.info(format!("{} is there with this render's fingerprint: skipped", f.path.display()));
                false
            }
            Existing::Other => {
                log.info(format!("{} is there from another scene, solution or settings (its fingerprint differs): rendering it again", f.path.display()));
                true
            }
            Existing::Missing => true,
        });
        if frames.is_empty() {
            log.info(format!("--skip-existing: all {count} file(s) are there with this render's fingerprint; nothing to render"));
            return finish_video(video && ffmpeg, &pattern, &args, log);
        }
        if frames.len() < count {
            log.info(format!("--skip-existing: rendering {} of {count} file(s)", frames.len()));
        }
    }

    let (solution, accel) = match (&args.solution, &solution_bytes) {
        (Some(path), Some(bytes)) => {
            let solution = radray_radiosity::RadiositySolution::from_bytes(&scene, bytes).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
            log.info(format!("rendering the saved solution {} ({} elements), without solving", path.display(), solution.leaves().len()));
            (solution, accel_for(&scene))
        }
        _ => solve(&scene, &settings, args.solve.form_factor_cache.as_deref(), &args.checkpoint, log)?,
    };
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
    let solve_kept = match &args.checkpoint.checkpoint {
        Some(p) if args.solution.is_none() => format!("; the finished solve is in {} (run the same command to render it without solving)", p.display()),
        _ => String::new(),
    };
    let rows = band.map_or(0..height, |(i, n)| farm::band_rows(i, n, height));
    let walk = Instant::now();
    let mut done: Vec<String> = Vec::new();
    let total = frames.len();
    for (k, job) in frames.iter().enumerate() {
        let t = Instant::now();
        let view = radray_trace::View::new(&job.camera, args.width, height);
        let bar = progress::Bar::new(log.quiet);
        let written_so_far = || {
            let kept = if done.is_empty() { String::new() } else { format!("; frames {} are written (--skip-existing renders the rest)", done.join(", ")) };
            format!("{kept}{solve_kept}")
        };
        let Some(frame) = radray_trace::render_band_cancellable(&scene, &accel, &solution, &view, &render_settings, &bar, rows.clone()) else {
            let (during, lost) = match job.number {
                Some(n) => (format!("pass two of frame {n}"), format!("frame {n} was not written")),
                None => ("pass two".to_string(), "no file was written".to_string()),
            };
            return Err(Interrupted::new(&during, &format!("{lost}{}", written_so_far())).into());
        };
        let corners = if frame.corner_pixels() > 0 { format!(" ({:.0}% of pixels from shared corners: plain surface across the pixel)", 100.0 * frame.corner_pixels() as f64 / (frame.width * frame.height) as f64) } else { String::new() };
        let what = match (job.number, band) {
            (Some(n), Some((i, b))) => format!("frame {n}, band {i} of {b} (rows {}..{}), ", rows.start, rows.end),
            (Some(n), None) => format!("frame {n} ({} of {total}), ", k + 1),
            (None, Some((i, b))) => format!("band {i} of {b} (rows {}..{}), ", rows.start, rows.end),
            (None, None) => String::new(),
        };
        log.info(format!("render: {what}{}x{} at {} spp in {:.3} s{corners}", args.width, frame.height, samples * samples, t.elapsed().as_secs_f64()));
        let settings_text = format!(
            "scene {}; camera {}{}; {}x{}, {} spp, {}; pass one: {}; pass two: {:?}",
            scene.source,
            camera.name,
            job.number.map_or(String::new(), |n| format!(" at frame {n} ({} s)", job.time)),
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
                radray: fingerprint::attribute(&job.fingerprint, job.number.map(|n| (n, job.time)), args.exposure),
            },
            band: band.map(|_| radray_image::exr_io::Band { y0: frame.y0, full_height: height }),
        };
        write_frame(&job.path, &frame, &layers, args.exposure, &options, band.is_none()).map_err(|e| match e.downcast::<Interrupted>() {
            Ok(_) => Interrupted::new("writing", &format!("the frame's files written so far were removed{}", written_so_far())).into(),
            Err(e) => e,
        })?;
        let previews = if band.is_some() { " (a band: no PNG; radray merge makes the frame's)" } else { " with PNG previews beside it" };
        log.info(format!("wrote {} (layers {}){previews}", job.path.display(), layer_names.join(", ")));
        if let Some(n) = job.number {
            done.push(n.to_string());
            if total > 1 {
                let each = walk.elapsed().as_secs_f64() / (k + 1) as f64;
                log.info(format!("walk-through: {} of {total} frames in {:.1} s, about {:.0} s left", k + 1, walk.elapsed().as_secs_f64(), each * (total - k - 1) as f64));
            }
        }
    }
    finish_checkpoint(&args.checkpoint);
    finish_video(video && ffmpeg, &pattern, &args, log)
}

/// One image to render: a frame of the walk-through (or the still), its camera, its file and
/// its fingerprint.
struct FrameJob {
    /// The frame's number, or `None` for a still.
    number: Option<usize>,
    /// Seconds into the animation.
    time: f64,
    camera: Camera,
    path: PathBuf,
    fingerprint: String,
}

/// The frames asked for: the still (no walk-through option), every frame of the camera's
/// animation at `--fps`, those of `--frames`, or the one `--frame` names; each checked before
/// any work (the range inside the animation, the output's placeholder, a finite camera).
fn plan_frames(args: &RenderArgs, camera: &Camera, pattern: &Pattern, log: &Log) -> Result<Vec<FrameJob>> {
    let walk = args.fps.is_some() || args.frames.is_some() || args.frame.is_some();
    if !walk {
        if pattern.has_placeholder() {
            bail!("output {} has a frame placeholder (#) but no frames are asked for: give --frames, --fps or --frame, or a plain name", args.output.display());
        }
        if let Some(a) = &camera.animation {
            log.info(format!("camera '{}' is animated ('{}', {} to {} s): this still shows its rest pose; --fps or --frames renders the walk-through", camera.name, a.name, a.start, a.end));
        }
        return Ok(vec![FrameJob { number: None, time: 0.0, camera: camera.clone(), path: args.output.clone(), fingerprint: String::new() }]);
    }
    let Some(animation) = &camera.animation else {
        bail!("camera '{}' has no animation: --fps, --frames and --frame follow the camera node's glTF animation", camera.name);
    };
    let fps = args.fps.unwrap_or(farm::DEFAULT_FPS);
    if !(fps.is_finite() && fps > 0.0 && fps <= 1000.0) {
        bail!("--fps {fps} must be above 0 and at most 1000");
    }
    let duration = (animation.end - animation.start) as f64;
    let last = animation.last_frame(fps);
    let range = args.frames.unwrap_or(FrameRange { first: 0, last });
    if range.last > last {
        bail!("--frames {}..{} is outside camera '{}''s animation '{}': it runs {} s ({} to {} s), frames 0..{last} at {fps} fps", range.first, range.last, camera.name, animation.name, duration, animation.start, animation.end);
    }
    let numbers: Vec<usize> = match args.frame {
        None => (range.first..=range.last).collect(),
        Some(Index::Given(n)) => {
            if n < range.first || n > range.last {
                bail!("--frame {n} is outside the frames {}..{} (camera '{}''s animation '{}' has frames 0..{last} at {fps} fps)", range.first, range.last, camera.name, animation.name);
            }
            vec![n]
        }
        Some(Index::Auto) => {
            let (i, from) = farm::array_index(range.len(), &format!("--frame auto over frames {}..{}", range.first, range.last))?;
            log.info(format!("frame {} ({from}, counted from frame {})", range.first + i, range.first));
            vec![range.first + i]
        }
    };
    if numbers.len() > 1 && !pattern.has_placeholder() {
        bail!("{} frames are asked for but the output {} has no frame placeholder: name them with a run of #, e.g. -o frames/walk.####.exr", numbers.len(), args.output.display());
    }
    let mut jobs = Vec::with_capacity(numbers.len());
    for n in numbers {
        let time = animation.start as f64 + n as f64 / fps;
        let posed = camera.at(time as f32);
        let frame_ok = [posed.position, posed.right, posed.up, posed.forward].iter().all(|v| v.is_finite()) && posed.forward.length() > 0.5;
        if !frame_ok {
            bail!("camera '{}' at frame {n} ({time} s of '{}'): its animated transform gives no camera frame (a zero scale?)", camera.name, animation.name);
        }
        jobs.push(FrameJob { number: Some(n), time, camera: posed, path: pattern.frame(n), fingerprint: String::new() });
    }
    if jobs.len() > 1 {
        log.info(format!("walk-through: {} frames ({}..{}) of camera '{}''s animation '{}' at {fps} fps, from one solve", jobs.len(), range.first, range.last, camera.name, animation.name));
    }
    Ok(jobs)
}

/// What stands under a frame's name.
enum Existing {
    Missing,
    /// The file, from this render's scene, solution and settings (and the PNG previews
    /// `previews` asks for, beside it).
    Same,
    Other,
}

fn existing(path: &Path, fingerprint: &str, previews: Option<&[Layer]>) -> Existing {
    if !path.exists() {
        return Existing::Missing;
    }
    let same = radray_image::exr_io::read_header_text(path, radray_image::exr_io::RADRAY_ATTRIBUTE).is_some_and(|a| fingerprint::field(&a, "fingerprint") == Some(fingerprint));
    let previews_there = previews.is_none_or(|layers| preview_paths(path, layers).iter().all(|p| p.exists()));
    if same && previews_there {
        Existing::Same
    } else {
        Existing::Other
    }
}

/// The PNG previews of `layers` a frame `output` has beside it.
fn preview_paths(output: &Path, layers: &[Layer]) -> Vec<PathBuf> {
    let mut paths: Vec<PathBuf> = layers.iter().filter(|l| Layer::PREVIEWED.contains(l)).map(|l| preview_path(output, *l)).collect();
    if SHEET.iter().all(|l| layers.contains(l)) {
        paths.push(sheet_path(output));
    }
    paths
}

/// The layers of the side-by-side sheet, left to right; it is written where all are.
const SHEET: [Layer; 3] = [Layer::Radiosity, Layer::Raytrace, Layer::Combined];

fn sheet_path(output: &Path) -> PathBuf {
    output.with_extension("sheet.png")
}

fn preview_path(output: &Path, layer: Layer) -> PathBuf {
    if layer == Layer::Combined {
        output.with_extension("png")
    } else {
        output.with_extension(format!("{}.png", layer.name()))
    }
}

fn ffmpeg_found() -> bool {
    std::process::Command::new("ffmpeg").arg("-version").stdout(std::process::Stdio::null()).stderr(std::process::Stdio::null()).status().is_ok_and(|s| s.success())
}

/// Encodes the walk-through's PNG frames (all of --frames, rendered now or before) into
/// NAME.mp4 with ffmpeg (H.264, yuv420p, sides padded to even), written whole or not at all.
fn finish_video(make: bool, pattern: &Pattern, args: &RenderArgs, log: &Log) -> Result<()> {
    if !make {
        return Ok(());
    }
    let fps = args.fps.unwrap_or(farm::DEFAULT_FPS);
    let first = args.frames.map_or(0, |r| r.first);
    let out = pattern.video();
    let frames_png = pattern.printf().with_extension("png");
    let t = Instant::now();
    radray_image::atomic_write(&out, |tmp| -> Result<()> {
        let result = std::process::Command::new("ffmpeg")
            .args(["-hide_banner", "-loglevel", "error", "-y", "-framerate"])
            .arg(format!("{fps}"))
            .arg("-start_number")
            .arg(first.to_string())
            .arg("-i")
            .arg(&frames_png)
            .args(["-c:v", "libx264", "-pix_fmt", "yuv420p", "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-f", "mp4"])
            .arg(tmp)
            .stdin(std::process::Stdio::null())
            .output()
            .context("cannot run ffmpeg")?;
        if !result.status.success() {
            bail!("ffmpeg failed on {}: {}", frames_png.display(), String::from_utf8_lossy(&result.stderr).trim());
        }
        Ok(())
    })?;
    log.info(format!("wrote {} ({fps} fps, H.264) in {:.1} s", out.display(), t.elapsed().as_secs_f64()));
    Ok(())
}

/// The near plane of the header's `worldToNDC` projection, in metres (radray clips nothing).
const NEAR_CLIP: f32 = 0.01;

/// The EXR of the chosen layers (combined as the beauty `R`, `G`, `B`, `A`), a PNG per colour
/// layer (`NAME.png` for combined, `NAME.LAYER.png` for the others) and, where all three are
/// there, the side-by-side sheet `NAME.sheet.png` of radiosity | raytrace | combined.
fn write_frame(output: &Path, frame: &radray_trace::Frame, layers: &[Layer], exposure: f32, options: &radray_image::exr_io::Options, previews: bool) -> Result<()> {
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
    if !previews {
        colour.clear();
    }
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
        crate::signals::pause_for_test("writing");
        match crate::signals::requested() {
            Some(_) => Err(Interrupted::new("writing", "").into()),
            None => Ok(()),
        }
    };
    radray_image::exr_io::write_with(output, frame.width, frame.height, channels, options)?;
    done(output)?;
    // The previews show what the EXR holds: with --half, its colour rounded to 16 bits (so
    // that `radray merge` makes the same PNGs from the bands).
    let stored: Vec<(Layer, radray_image::Image)> = if options.half { colour.iter().map(|(l, i)| (*l, radray_image::exr_io::as_half(i))).collect() } else { Vec::new() };
    let colour: Vec<(Layer, &radray_image::Image)> = if options.half { stored.iter().map(|(l, i)| (*l, i)).collect() } else { colour.to_vec() };
    write_previews(output, &colour, exposure, &mut done)
}

/// The PNG previews of a frame `output`: one per colour layer in `colour` and, where
/// radiosity, raytrace and combined are all there, the side-by-side sheet; `done` is called
/// with each file once it is whole.
pub fn write_previews(output: &Path, colour: &[(Layer, &radray_image::Image)], exposure: f32, done: &mut dyn FnMut(&Path) -> Result<()>) -> Result<()> {
    for (layer, image) in colour {
        let png = preview_path(output, *layer);
        radray_image::png::write(&png, image, exposure).with_context(|| format!("cannot write {}", png.display()))?;
        done(&png)?;
    }
    let sheet: Option<Vec<&radray_image::Image>> = SHEET.iter().map(|l| colour.iter().find(|(k, _)| k == l).map(|(_, i)| *i)).collect();
    if let Some(images) = sheet {
        let sheet = sheet_path(output);
        let picture = radray_image::png::side_by_side(&images);
        radray_image::png::write(&sheet, &picture, exposure).with_context(|| format!("cannot write {}", sheet.display()))?;
        done(&sheet)?;
    }
    Ok(())
}
