//! `coupler`: run, check and benchmark coupled scenes.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use coupler::bench::{run_bench, BenchOptions};
use coupler::runner::{self, RunStatus};
use coupler::scene::Scene;

#[derive(Parser)]
#[command(name = "coupler", version, about = "Couples rtm-cosim participants over shared memory")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(clap::Args, Clone)]
struct SceneArgs {
    /// The scene file (TOML), or a preCICE configuration (precice-config.xml).
    scene: PathBuf,
    /// Override one scene value by its key path, e.g. `--set coupling.window=0.005` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    overrides: Vec<String>,
    /// Remove one scene key or table by its key path before the overrides, e.g.
    /// `--remove participants.core` (repeatable).
    #[arg(long = "remove", value_name = "KEY")]
    removes: Vec<String>,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scene: launch its participants, couple them, write the run folder.
    Run {
        #[command(flatten)]
        scene: SceneArgs,
        /// Run folder (default: runs/<run.name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Continue the run whose run folder is given (instead of a scene) from its last
        /// checkpoint (`run.checkpoint_interval`); `--set` may change run.end_time.
        #[arg(long, conflicts_with = "out")]
        resume: bool,
    },
    /// Validate a scene (the coupler's part and every participant's) without running it.
    Check {
        #[command(flatten)]
        scene: SceneArgs,
    },
    /// Run a scene once per acceleration variant and compare iterations, time and error.
    Bench {
        #[command(flatten)]
        scene: SceneArgs,
        /// Variants, comma separated: presets `scene`, `none`, `constant`, `aitken`, `iqn-ils`,
        /// or an inline TOML table such as `{ kind = "constant", relaxation = 0.3 }`.
        #[arg(long, default_value = "scene")]
        acceleration: String,
        /// Runs per variant; the median wall time is reported.
        #[arg(long, default_value_t = 1)]
        repeat: usize,
        /// Folder for the variants' run folders (default: runs/<run.name>-bench).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Print the scene (TOML) equivalent to a preCICE configuration file (precice-config.xml).
    Import {
        /// The preCICE configuration (XML).
        config: PathBuf,
    },
    /// Run a parameter sweep (docs/sweep-and-study.md): every member a full run in its own
    /// folder, in parallel processes; a table of key results and a PNG per plotted quantity.
    Sweep {
        /// The sweep file (TOML).
        sweep: PathBuf,
        /// Members run at once (default: the available cores).
        #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
        jobs: Option<u64>,
        /// Output folder (default: runs/sweep-<sweep file name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Override one scene value of every member, e.g. `--set run.end_time=2` (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        overrides: Vec<String>,
        /// Run only the member with this label (repeatable; default: all members).
        #[arg(long, value_name = "LABEL")]
        only: Vec<String>,
    },
    /// Run a resolution study (docs/sweep-and-study.md): the levels one after another, the
    /// error of each against the finest level (and exact values) with wall time.
    Study {
        /// The study file (TOML).
        study: PathBuf,
        /// Output folder (default: runs/study-<study file name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Override one scene value of every level (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        overrides: Vec<String>,
    },
}

fn load(args: &SceneArgs) -> Result<Scene, ExitCode> {
    coupler::scene_edit::load_edited(&args.scene, &args.removes, &args.overrides).map_err(|e| {
        eprintln!("error: {e}");
        ExitCode::from(2)
    })
}

fn progress_bar(windows: u64) -> Option<indicatif::ProgressBar> {
    if !std::io::stderr().is_terminal() {
        return None;
    }
    let bar = indicatif::ProgressBar::new(windows);
    let style = indicatif::ProgressStyle::with_template("{elapsed_precise} [{bar:40}] window {pos}/{len} {msg} (eta {eta})")
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
    bar.set_style(style);
    Some(bar)
}

fn run(scene: Scene, out: Option<PathBuf>) -> ExitCode {
    let dir = out.unwrap_or_else(|| Path::new("runs").join(&scene.run.name));
    let windows = coupler::scheme::windows(scene.run.end_time, scene.coupling.window).count() as u64;
    run_with_bar(windows, |on_window| runner::run(&scene, &dir, on_window))
}

/// `coupler run --resume RUN_DIR`: the windows to go are known once the checkpoint is read.
fn resume(args: &SceneArgs) -> ExitCode {
    let total = Scene::load(&args.scene.join("scene.toml"), &args.overrides)
        .map(|s| coupler::scheme::windows(s.run.end_time, s.coupling.window).count() as u64)
        .unwrap_or(0);
    run_with_bar(total, |on_window| runner::resume(&args.scene, &args.overrides, on_window))
}

fn run_with_bar(
    windows: u64,
    start: impl FnOnce(&mut dyn FnMut(&coupler::scheme::WindowRecord)) -> Result<runner::RunReport, runner::RunError>,
) -> ExitCode {
    let bar = progress_bar(windows);
    let mut on_window = |r: &coupler::scheme::WindowRecord| {
        if let Some(b) = &bar {
            b.set_position(r.window.index + 1);
            b.set_message(format!("t = {:.4} s, {} it", r.window.end(), r.iterations));
        }
    };
    let report = match start(&mut on_window) {
        Ok(r) => r,
        Err(e) => {
            if let Some(b) = &bar {
                b.abandon();
            }
            eprintln!("error: {e}");
            return ExitCode::from(e.exit_code());
        }
    };
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let s = &report.summary;
    match &report.status {
        RunStatus::Completed => {
            println!(
                "completed: {} windows, {} iterations (mean {:.2}, max {}), {:.3} s wall -> {}",
                s.windows,
                s.total_iterations,
                s.mean_iterations,
                s.max_iterations,
                s.wall_time_s,
                report.dir.display()
            );
            ExitCode::SUCCESS
        }
        RunStatus::Failed { reason, exit_code } => {
            eprintln!("error: run stopped: {reason}");
            eprintln!("       {} completed windows kept in {}", s.windows, report.dir.display());
            ExitCode::from(*exit_code)
        }
    }
}

fn sweep(file: &Path, jobs: Option<u64>, out: Option<PathBuf>, overrides: &[String], only: &[String]) -> ExitCode {
    let sweep = match coupler::sweep::Sweep::load(file, overrides).and_then(|mut s| s.only(only).map(|()| s)) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let stem = file.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let dir = out.unwrap_or_else(|| Path::new("runs").join(format!("sweep-{stem}")));
    let jobs = jobs.map_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()), |j| j as usize);
    let Ok(program) = std::env::current_exe() else {
        eprintln!("error: cannot find the coupler's own executable to run the members");
        return ExitCode::from(1);
    };
    let started = std::time::Instant::now();
    let (total, mut done) = (sweep.members.len(), 0);
    let mut on_done = |run: &coupler::child_runs::ChildRun| {
        done += 1;
        let status = if run.completed() { "completed" } else { "FAILED" };
        eprintln!("[{done}/{total}] {}: {status} in {:.1} s", run.label, run.process_time_s);
    };
    match coupler::sweep::run_sweep(&sweep, &program, &dir, jobs, &mut on_done) {
        Ok(report) => {
            print!("{}", report.table);
            println!(
                "{total} members, {:.1} s wall at most {jobs} at a time -> {} (table.csv, {} plots, logs/)",
                started.elapsed().as_secs_f64(),
                dir.display(),
                report.plots.len()
            );
            if report.failed() == 0 {
                ExitCode::SUCCESS
            } else {
                eprintln!("error: {} of {total} members failed (see the table)", report.failed());
                ExitCode::from(1)
            }
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}

fn study(file: &Path, out: Option<PathBuf>, overrides: &[String]) -> ExitCode {
    let study = match coupler::study::Study::load(file, overrides) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let stem = file.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let dir = out.unwrap_or_else(|| Path::new("runs").join(format!("study-{stem}")));
    let Ok(program) = std::env::current_exe() else {
        eprintln!("error: cannot find the coupler's own executable to run the levels");
        return ExitCode::from(1);
    };
    let started = std::time::Instant::now();
    let (total, mut done) = (study.levels.len(), 0);
    let mut on_done = |run: &coupler::child_runs::ChildRun| {
        done += 1;
        let status = if run.completed() { "completed" } else { "FAILED" };
        eprintln!("[{done}/{total}] {}: {status} in {:.1} s", run.label, run.process_time_s);
    };
    match coupler::study::run_study(&study, &program, &dir, &mut on_done) {
        Ok(report) => {
            print!("{}", report.table);
            let plot = report.plot.as_ref().map_or("no plot".to_string(), |p| p.display().to_string());
            println!("{total} levels, {:.1} s wall -> {} (study.csv, {plot}, logs/)", started.elapsed().as_secs_f64(), dir.display());
            if report.failed() == 0 {
                ExitCode::SUCCESS
            } else {
                eprintln!("error: {} of {total} levels failed (see the table)", report.failed());
                ExitCode::from(1)
            }
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}

fn import(config: &Path) -> ExitCode {
    match coupler::precice_config::import(config).map_err(|e| e.into_config_error()).and_then(|table| Scene::from_table(config, table).map(|s| s.table)) {
        Ok(table) => {
            let text = toml::to_string(&table).unwrap_or_default();
            println!("# The scene of {} (coupler import); the participants are started by the user.\n{text}", config.display());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}

fn main() -> ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn")),
        )
        .with_writer(std::io::stderr)
        .init();
    let cli = Cli::parse();
    match cli.command {
        Command::Run { scene, resume: true, .. } => resume(&scene),
        Command::Run { scene, out, resume: false } => match load(&scene) {
            Ok(s) => run(s, out),
            Err(code) => code,
        },
        Command::Check { scene } => {
            let loaded = match load(&scene) {
                Ok(s) => s,
                Err(code) => return code,
            };
            let tmp = std::env::temp_dir().join(format!("coupler-check-{}.toml", std::process::id()));
            let text = toml::to_string(&loaded.table).unwrap_or_default();
            let result = std::fs::write(&tmp, text)
                .map_err(|e| runner::RunError::Setup(e.to_string()))
                .and_then(|()| runner::check_participants(&loaded, &tmp));
            let _ = std::fs::remove_file(&tmp);
            match result {
                Ok(()) => {
                    println!("{}: ok ({} participants)", scene.scene.display(), loaded.participants.len());
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    eprintln!("error: {e}");
                    ExitCode::from(e.exit_code())
                }
            }
        }
        Command::Bench { scene, acceleration, repeat, out } => match load(&scene) {
            Ok(s) => {
                let dir = out.unwrap_or_else(|| Path::new("runs").join(format!("{}-bench", s.run.name)));
                match run_bench(&s, &BenchOptions { variants: acceleration, repeat, dir }) {
                    Ok(table) => {
                        print!("{table}");
                        ExitCode::SUCCESS
                    }
                    Err(e) => {
                        eprintln!("error: {e}");
                        ExitCode::from(e.exit_code())
                    }
                }
            }
            Err(code) => code,
        },
        Command::Import { config } => import(&config),
        Command::Sweep { sweep: file, jobs, out, overrides, only } => sweep(&file, jobs, out, &overrides, &only),
        Command::Study { study: file, out, overrides } => study(&file, out, &overrides),
    }
}
