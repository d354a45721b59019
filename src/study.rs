//! `radray study`: what accuracy costs in time. Renders a scene over the quality presets and a
//! sweep of single knobs around the medium preset, times each phase, measures the error against
//! a reference image as the reference tests do, and writes `study.csv` and `study.svg` (error
//! against time, log axes, Pareto front marked, a path tracer's curve beside it if given).

use std::path::Path;
use std::time::Instant;

use anyhow::{bail, Context, Result};
use glam::Vec3;
use radray_radiosity::formfactor::Method;
use radray_radiosity::{NoControl, NoProgress, Quality, Settings};
use radray_scene::Scene;
use radray_trace::{RenderSettings, View};

/// One configuration to measure.
pub struct Config {
    pub name: String,
    pub settings: Settings,
    pub render: RenderSettings,
}

/// The presets, then single knobs changed from the medium preset (the hierarchy among them).
pub fn configurations() -> Vec<Config> {
    let mut out = Vec::new();
    for q in Quality::ALL {
        out.push(Config { name: format!("preset {}", q.label()), settings: Settings::preset(q), render: RenderSettings::preset(q) });
    }
    let medium = || (Settings::preset(Quality::Medium), RenderSettings::preset(Quality::Medium));
    let mut add = |name: String, f: &dyn Fn(&mut Settings, &mut RenderSettings)| {
        let (mut s, mut r) = medium();
        f(&mut s, &mut r);
        out.push(Config { name, settings: s, render: r });
    };
    for e in [0.05, 0.035, 0.018] {
        add(format!("element-size {e}"), &|s, _| s.sizes.element = e);
    }
    for n in [2, 3] {
        add(format!("source-samples {n}"), &|s, _| s.formfactor.source_samples = n);
    }
    for n in [1, 3] {
        add(format!("receiver-samples {n}"), &|s, _| s.formfactor.receiver_samples = n);
    }
    for t in [0.0, 0.3, 0.08] {
        add(format!("refine-threshold {t}"), &|s, _| s.refine.threshold = t);
    }
    for m in [Method::RayCast, Method::Hemicube] {
        add(format!("form-factors {}", m.label()), &|s, _| s.formfactor.method = m);
    }
    for n in [1u32, 2, 4] {
        add(format!("spp {}", n * n), &|_, r| r.samples = n);
    }
    // Pass one by the hierarchy instead (on a scene it can solve: diffuse only), at its default
    // link threshold and finer.
    for t in [None, Some(2e-5), Some(5e-6)] {
        let name = t.map_or("hierarchy".to_string(), |t| format!("hierarchy link-threshold {t:e}"));
        add(name, &|s, _| {
            s.hierarchy.mode = radray_radiosity::HierarchyMode::On;
            if let Some(t) = t {
                s.hierarchy.link_threshold = t;
            }
        });
    }
    out
}

/// What one configuration cost and how far it is from the reference.
pub struct Measurement {
    pub name: String,
    pub seconds_total: f64,
    pub seconds_bvh: f64,
    pub seconds_mesh: f64,
    pub seconds_form_factors: f64,
    pub seconds_solve: f64,
    pub seconds_display: f64,
    pub seconds_trace: f64,
    pub elements: usize,
    pub rays: u64,
    /// Relative RMSE on 4x4 blocks over blocks that see no emitter (the reference tests' metric,
    /// the emitter found from the reference as `reference/mitsuba_reference.py --curve` does).
    pub relative_rmse: f32,
    /// The same per pixel (no block averaging): what a viewer sees as noise.
    pub relative_rmse_pixel: f32,
    /// The worst channel's |mean ratio - 1| over the whole image.
    pub mean_error: f32,
    /// The worst channel's |summed radiance ratio - 1| over directly seen emitter pixels.
    pub emitter_error: f32,
    pub flip: f32,
}

pub fn measure(scene: &Scene, reference: &radray_image::Image, config: &Config) -> Result<Measurement> {
    let start = Instant::now();
    let t = Instant::now();
    let accel = radray_radiosity::accel_for(scene);
    let seconds_bvh = t.elapsed().as_secs_f64();
    let solution = radray_radiosity::solve_with(scene, &accel, &config.settings, &NoProgress, &NoControl, None, None)?;
    let t = Instant::now();
    let camera = scene.cameras.first().context("the study needs a scene with a camera")?;
    let view = View::new(camera, reference.width, reference.height);
    let frame = radray_trace::render(scene, &accel, &solution, &view, &config.render, &NoProgress);
    let seconds_trace = t.elapsed().as_secs_f64();
    let seconds_total = start.elapsed().as_secs_f64();
    let image = &frame.combined;
    // Every pixel but those whose camera path first meets an emitter (directly, in a mirror or
    // through glass), chosen by geometry, not by brightness, and their edge: caustics and
    // highlights count.
    let mask = radray_image::metrics::away_from(&frame.emitter_seen, image.width, image.height);
    let blocks = radray_image::metrics::compare(image, reference, 4, Some(&mask)).map_err(anyhow::Error::msg)?;
    let whole = radray_image::metrics::compare(image, reference, 1, None).map_err(anyhow::Error::msg)?;
    let pixels = radray_image::metrics::compare(image, reference, 1, Some(&mask)).map_err(anyhow::Error::msg)?;
    let emitter_error = radray_image::metrics::summed_ratio(image, reference, &frame.emitter_seen).map_or(0.0, |r| (r - Vec3::ONE).abs().max_element());
    let s = &solution.stats;
    // A configuration asking for the hierarchy on a scene it cannot solve (specular or
    // translucent surfaces) was solved by patch and element, and says so.
    let name = if config.settings.hierarchy.mode == radray_radiosity::HierarchyMode::On && s.strategy != "hierarchy" { format!("{} (solved by {})", config.name, s.strategy) } else { config.name.clone() };
    Ok(Measurement {
        name,
        seconds_total,
        seconds_bvh,
        seconds_mesh: s.time_mesh_s,
        seconds_form_factors: s.time_form_factors_s,
        seconds_solve: s.time_solve_s,
        seconds_display: s.time_display_s,
        seconds_trace,
        elements: s.elements,
        rays: s.rays,
        relative_rmse: blocks.relative_rmse_all,
        relative_rmse_pixel: pixels.relative_rmse_all,
        mean_error: (whole.mean_ratio - Vec3::ONE).abs().max_element(),
        emitter_error,
        flip: radray_image::metrics::flip_mean(image, reference, 1.0).map_err(anyhow::Error::msg)?,
    })
}

pub fn to_csv(rows: &[Measurement]) -> String {
    let mut out = String::from("config,seconds_total,seconds_bvh,seconds_mesh,seconds_form_factors,seconds_solve,seconds_display,seconds_trace,elements,rays,relative_rmse,relative_rmse_pixel,mean_error,emitter_error,flip,pareto\n");
    let front = pareto(rows);
    for (i, m) in rows.iter().enumerate() {
        out += &format!(
            "{},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{},{},{:.5},{:.5},{:.5},{:.5},{:.5},{}\n",
            m.name, m.seconds_total, m.seconds_bvh, m.seconds_mesh, m.seconds_form_factors, m.seconds_solve, m.seconds_display, m.seconds_trace, m.elements, m.rays, m.relative_rmse, m.relative_rmse_pixel, m.mean_error, m.emitter_error, m.flip, front.contains(&i)
        );
    }
    out
}

/// Indices of the configurations no other beats in both time and error.
pub fn pareto(rows: &[Measurement]) -> Vec<usize> {
    (0..rows.len())
        .filter(|&i| !rows.iter().any(|o| o.seconds_total <= rows[i].seconds_total && o.relative_rmse < rows[i].relative_rmse || o.seconds_total < rows[i].seconds_total && o.relative_rmse <= rows[i].relative_rmse))
        .collect()
}

/// A peer's error-against-time curve: CSV with header columns `seconds` and `relative_rmse`.
pub fn read_peer(path: &Path) -> Result<Vec<(f64, f64)>> {
    let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').map(str::trim).collect();
    let (Some(ts), Some(es)) = (header.iter().position(|h| *h == "seconds"), header.iter().position(|h| *h == "relative_rmse")) else {
        bail!("{}: needs columns 'seconds' and 'relative_rmse'", path.display());
    };
    let mut out = Vec::new();
    for (n, line) in lines.enumerate() {
        let cols: Vec<&str> = line.split(',').collect();
        let parse = |k: usize| cols.get(k).and_then(|c| c.trim().parse::<f64>().ok());
        match (parse(ts), parse(es)) {
            (Some(t), Some(e)) if t > 0.0 && e > 0.0 => out.push((t, e)),
            _ => bail!("{}: line {} is not two positive numbers", path.display(), n + 2),
        }
    }
    Ok(out)
}

/// The error-against-time plot as SVG text.
pub fn plot(rows: &[Measurement], peer: Option<(&str, &[(f64, f64)])>, title: &str) -> Result<String> {
    use plotters::prelude::*;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 600)).into_drawing_area();
        root.fill(&WHITE)?;
        let all_t: Vec<f64> = rows.iter().map(|m| m.seconds_total).chain(peer.iter().flat_map(|p| p.1.iter().map(|x| x.0))).collect();
        let all_e: Vec<f64> = rows.iter().map(|m| m.relative_rmse as f64).chain(peer.iter().flat_map(|p| p.1.iter().map(|x| x.1))).collect();
        let (t0, t1) = (all_t.iter().cloned().fold(f64::INFINITY, f64::min) * 0.7, all_t.iter().cloned().fold(0.0, f64::max) * 1.5);
        let (e0, e1) = (all_e.iter().cloned().fold(f64::INFINITY, f64::min) * 0.7, all_e.iter().cloned().fold(0.0, f64::max) * 1.5);
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 20))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(60)
            .build_cartesian_2d((t0..t1).log_scale(), (e0..e1).log_scale())?;
        chart
            .configure_mesh()
            .x_desc("wall time (s, 2 cores)")
            .y_desc("relative RMSE (4x4 blocks)")
            .x_label_formatter(&|v| format!("{v}"))
            .y_label_formatter(&|v| format!("{v:.3}"))
            .draw()?;
        let front = pareto(rows);
        let mut front_points: Vec<(f64, f64)> = front.iter().map(|&i| (rows[i].seconds_total, rows[i].relative_rmse as f64)).collect();
        front_points.sort_by(|a, b| a.0.total_cmp(&b.0));
        chart.draw_series(LineSeries::new(front_points, RED.stroke_width(2)))?.label("radray Pareto front").legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED.stroke_width(2)));
        chart.draw_series(rows.iter().map(|m| Circle::new((m.seconds_total, m.relative_rmse as f64), 4, BLUE.filled())))?.label("radray configurations").legend(|(x, y)| Circle::new((x + 10, y), 4, BLUE.filled()));
        for m in rows {
            chart.draw_series(std::iter::once(Text::new(m.name.clone(), (m.seconds_total * 1.05, m.relative_rmse as f64), ("sans-serif", 11))))?;
        }
        if let Some((name, points)) = peer {
            let mut pts = points.to_vec();
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            chart.draw_series(LineSeries::new(pts.clone(), BLACK.stroke_width(2)))?.label(name.to_string()).legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(2)));
            chart.draw_series(pts.iter().map(|p| Cross::new(*p, 4, BLACK)))?;
        }
        chart.configure_series_labels().border_style(BLACK).background_style(WHITE.mix(0.8)).position(SeriesLabelPosition::UpperRight).draw()?;
        root.present()?;
    }
    Ok(svg)
}

pub fn run_study(args: crate::args::StudyArgs, log: &crate::Log) -> Result<()> {
    let scene = crate::pipeline::load_scene(args.scene.as_deref(), &args.input, log, true)?;
    let reference = match radray_image::exr_io::read_layer(&args.reference, "") {
        Ok(r) => r,
        Err(_) => radray_image::exr_io::read_layer(&args.reference, "combined")?,
    };
    let peer = args.peer.as_deref().map(read_peer).transpose()?;
    std::fs::create_dir_all(&args.output).with_context(|| format!("cannot create {}", args.output.display()))?;
    let filters: Vec<String> = args.only.map(|o| o.split(',').map(|s| s.trim().to_string()).collect()).unwrap_or_default();
    let configs: Vec<Config> = configurations().into_iter().filter(|c| filters.is_empty() || filters.iter().any(|f| c.name.contains(f.as_str()))).collect();
    if configs.is_empty() {
        bail!("--only matches no configuration");
    }
    let mut rows = Vec::new();
    for c in &configs {
        let m = measure(&scene, &reference, c)?;
        log.info(format!("{:<24} {:>8.3} s  relative RMSE {:.4} (per pixel {:.4})  mean {:.4}  emitters {:.4}  FLIP {:.4}", m.name, m.seconds_total, m.relative_rmse, m.relative_rmse_pixel, m.mean_error, m.emitter_error, m.flip));
        rows.push(m);
    }
    let csv = args.output.join("study.csv");
    crate::output::write_text(&csv, &to_csv(&rows))?;
    let svg = args.output.join("study.svg");
    let title = format!("{}: error against time", scene.source);
    let text = plot(&rows, peer.as_ref().map(|p| ("Mitsuba 3 path tracer", p.as_slice())), &title)?;
    crate::output::write_text(&svg, &text)?;
    log.info(format!("wrote {} and {}", csv.display(), svg.display()));
    Ok(())
}
