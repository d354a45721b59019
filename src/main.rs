//! The `radray` command line: parses arguments, runs the pipeline crates, reports and exits.
//!
//! Exit codes: 0 success; 1 for every user error (bad arguments included); 2 for an internal
//! error (a panic), with a request to report it; 130 and 143 for a run stopped by SIGINT or
//! SIGTERM.

/// `println!` that ignores a closed stdout (`radray info | head` must not panic on the broken
/// pipe).
macro_rules! out {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($arg)*);
    }};
}

mod args;
mod checkpoint;
mod compare;
mod farm;
mod fingerprint;
mod info;
mod merge;
mod output;
mod pipeline;
mod progress;
mod render;
mod signals;
mod study;

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};

use args::{CompareArgs, MergeArgs, RenderArgs, SolveArgs, StudyArgs};
use pipeline::{load_scene, solve, Interrupted};

#[derive(Parser)]
#[command(name = "radray", version, about = "Two-pass global illumination: radiosity for diffuse interreflection, ray tracing for specular paths")]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Worker threads (default: SLURM_CPUS_PER_TASK where Slurm sets it, else all cores).
    #[arg(long, global = true)]
    threads: Option<usize>,
    /// Print only warnings and errors.
    #[arg(long, short, global = true)]
    quiet: bool,
}

#[derive(Subcommand)]
enum Command {
    /// Solve a scene and render the camera's view to an EXR file and a PNG preview.
    Render(RenderArgs),
    /// Solve a scene and write per-surface figures (JSON, or CSV if the name ends in .csv).
    Solve(SolveArgs),
    /// Put the bands of a frame rendered with `--tile I/N` together: the EXR (pixels identical
    /// to the whole frame rendered at once) and its PNG previews; bands of different scenes,
    /// solutions or settings are refused.
    Merge(MergeArgs),
    /// Compare two EXR images: mean ratio, RMSE, relative RMSE, max error, share of pixels off by
    /// more than 5%, FLIP, and a false-colour difference picture.
    Compare(CompareArgs),
    /// Measure what accuracy costs: render over the presets and a sweep of knobs, time each phase,
    /// measure the error against a reference; writes study.csv and study.svg.
    Study(StudyArgs),
    /// Describe a scene: meshes, triangles, materials, emitters, camera and what would be simulated.
    Info {
        /// The glTF scene (.gltf or .glb); the embedded Cornell box with a mirror and a glass sphere if omitted.
        scene: Option<PathBuf>,
        #[command(flatten)]
        input: args::InputOptions,
    },
}

fn main() -> ExitCode {
    std::panic::set_hook(Box::new(|info| {
        eprintln!("radray: internal error: {info}");
        eprintln!("This is a bug in radray. Please report it with the command line and scene that caused it.");
    }));
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let code = if e.use_stderr() { 1 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    match std::panic::catch_unwind(|| run(cli)) {
        Ok(Ok(())) => ExitCode::SUCCESS,
        Ok(Err(e)) if e.downcast_ref::<Interrupted>().is_some() => {
            eprintln!("radray: {e}");
            ExitCode::from(e.downcast_ref::<Interrupted>().map_or(130, |i| i.exit_code))
        }
        Ok(Err(e)) => {
            eprintln!("radray: error: {e:#}");
            ExitCode::from(1)
        }
        Err(_) => ExitCode::from(2),
    }
}

struct Log {
    quiet: bool,
}

impl Log {
    fn info(&self, msg: impl AsRef<str>) {
        if !self.quiet {
            eprintln!("{}", msg.as_ref());
        }
    }
    fn warn(&self, msg: impl AsRef<str>) {
        eprintln!("warning: {}", msg.as_ref());
    }
}

fn run(cli: Cli) -> Result<()> {
    let log = Log { quiet: cli.quiet };
    let threads = cli.threads.or_else(|| {
        let n = farm::slurm_threads()?;
        log.info(format!("{n} worker thread(s), as SLURM_CPUS_PER_TASK says"));
        Some(n)
    });
    if let Some(n) = threads {
        rayon::ThreadPoolBuilder::new().num_threads(n.max(1)).build_global().context("cannot set up the thread pool")?;
    }
    // Solving and rendering stop at their next safe point; the other commands have none, and
    // end at once.
    let stops = matches!(cli.command, Command::Render(_) | Command::Solve(_));
    signals::install(if stops { signals::grace() } else { std::time::Duration::ZERO }).context("cannot handle SIGINT and SIGTERM")?;
    match cli.command {
        Command::Info { scene, input } => info::info(&load_scene(scene.as_deref(), &input, &log, false)?),
        Command::Solve(args) => {
            solve_command(args, &log)
        }
        Command::Render(args) => render::render(args, &log),
        Command::Merge(args) => merge::merge(args, &log),
        Command::Compare(args) => compare::compare(args),
        Command::Study(args) => study::run_study(args, &log),
    }
}

/// `radray solve`: the per-surface report and, if asked, the saved solution.
fn solve_command(args: SolveArgs, log: &Log) -> Result<()> {
    let settings = args.solve.settings()?;
    if let Some(path) = &args.report {
        let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
        if !matches!(ext.as_deref(), Some("json" | "csv")) {
            anyhow::bail!("--report {} must end in .json or .csv (the format follows the name)", path.display());
        }
        output::check_folder(path)?;
    }
    if let Some(path) = &args.output {
        output::check_folder(path)?;
    }
    let scene = load_scene(args.scene.as_deref(), &args.input, log, true)?;
    let (solution, _accel) = solve(&scene, &settings, args.solve.form_factor_cache.as_deref(), &args.checkpoint, log)?;
    let report = radray_radiosity::report::Report::new(&scene, &solution);
    if let Some(path) = &args.output {
        radray_image::atomic_write(path, |tmp| std::fs::write(tmp, solution.to_bytes(&scene))).with_context(|| format!("cannot write {}", path.display()))?;
        log.info(format!("wrote the solution to {}", path.display()));
    }
    match &args.report {
        Some(path) => {
            let text = if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("csv")) { report.to_csv() } else { report.to_json() };
            output::write_text(path, &text)?;
            log.info(format!("wrote {}", path.display()));
        }
        None if args.output.is_none() => out!("{}", report.to_json()),
        None => {}
    }
    pipeline::finish_checkpoint(&args.checkpoint);
    Ok(())
}
