//! `coupler`: run, check and benchmark coupled scenes.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use coupler::batch::bench::{run_bench, BenchOptions};
use coupler::batch::child_runs::{ChildRun, Outcome};
use coupler::batch::error::VariantError;
use coupler::batch::launch::{self, Finished, Launch};
use coupler::batch::record::{self, BatchRecord, Executor, Family, Ran};
use coupler::batch::slurm::{Progress, SlurmOptions};
use coupler::batch::{study, sweep};
use coupler::observer::{Observer, ObserverError, RunAccess, RunEvent, StopReason};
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
        /// Variants, comma separated: presets `scene`, `none`, `constant`, `aitken`, `iqn-ils`, `iqn-imvj`,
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
    /// folder, in parallel processes or as a Slurm job array; a table of key results and a PNG
    /// per plotted quantity.
    Sweep {
        /// The sweep file (TOML).
        #[arg(required_unless_present_any = ["collect", "retry_failed"], conflicts_with_all = ["collect", "retry_failed"])]
        sweep: Option<PathBuf>,
        /// Members run at once (local default: the available cores; Slurm: the array's throttle, default none).
        #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
        jobs: Option<u64>,
        /// Output folder (default: runs/sweep-<sweep file name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Override one scene value of every member, e.g. `--set run.end_time=2` (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        overrides: Vec<String>,
        /// Run only the member with this label (repeatable; default: all members).
        #[arg(long, value_name = "LABEL", conflicts_with_all = ["collect", "retry_failed"])]
        only: Vec<String>,
        #[command(flatten)]
        batch: BatchArgs,
    },
    /// Run a resolution study (docs/sweep-and-study.md): the levels one after another (or as a
    /// Slurm job array), the error of each against the finest level (and exact values) with wall time.
    Study {
        /// The study file (TOML).
        #[arg(required_unless_present_any = ["collect", "retry_failed"], conflicts_with_all = ["collect", "retry_failed"])]
        study: Option<PathBuf>,
        /// Output folder (default: runs/study-<study file name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Override one scene value of every level (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        overrides: Vec<String>,
        #[command(flatten)]
        batch: BatchArgs,
    },
}

#[derive(clap::ValueEnum, Clone, Copy, PartialEq)]
enum ExecutorKind {
    /// Child processes of this coupler.
    Local,
    /// One Slurm job array (sbatch), the run folders on the shared filesystem.
    Slurm,
}

/// How a sweep's or study's members run, and the later looks at a batch (docs/sweep-and-study.md).
#[derive(clap::Args, Clone)]
struct BatchArgs {
    /// Who runs the members (default: local; with --retry-failed: the one that ran them).
    #[arg(long, value_enum)]
    executor: Option<ExecutorKind>,
    /// Slurm partition of every member (over the file's slurm.partition).
    #[arg(long)]
    partition: Option<String>,
    /// Slurm time limit of every member, as sbatch --time takes it (over slurm.time).
    #[arg(long, value_name = "TIME")]
    time: Option<String>,
    /// Cores of every member on Slurm (over slurm.cpus_per_member; default 2).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    cpus_per_member: Option<u32>,
    /// Slurm account to charge (over slurm.account).
    #[arg(long)]
    account: Option<String>,
    /// A further sbatch argument, e.g. `--sbatch-arg=--qos=short` (repeatable; after slurm.sbatch_args).
    #[arg(long = "sbatch-arg", value_name = "ARG", allow_hyphen_values = true)]
    sbatch_args: Vec<String>,
    /// Submit to Slurm and return; `--collect DIR` tabulates later.
    #[arg(long)]
    detach: bool,
    /// Tabulate and plot whatever members of the batch in DIR have finished, running nothing.
    #[arg(long, value_name = "DIR", conflicts_with_all = ["retry_failed", "detach", "executor", "out", "overrides"])]
    collect: Option<PathBuf>,
    /// Rerun the members of the batch in DIR that have no completed summary, then tabulate all.
    #[arg(long, value_name = "DIR", conflicts_with_all = ["out", "overrides"])]
    retry_failed: Option<PathBuf>,
}

impl BatchArgs {
    fn slurm_options(&self) -> SlurmOptions {
        SlurmOptions {
            partition: self.partition.clone(),
            time: self.time.clone(),
            cpus_per_member: self.cpus_per_member,
            account: self.account.clone(),
            sbatch_args: self.sbatch_args.clone(),
        }
    }

    fn gives_slurm_options(&self) -> bool {
        self.slurm_options() != SlurmOptions::default()
    }

    /// The executor asked for, the file's `[slurm]` table under the command line's options;
    /// `None` when the command line names none.
    fn executor(&self, jobs: Option<u64>, file_slurm: &SlurmOptions, local_jobs: usize) -> Option<Executor> {
        match self.executor? {
            ExecutorKind::Local => Some(Executor::Local { jobs: jobs.map_or(local_jobs, |j| j as usize) }),
            ExecutorKind::Slurm => Some(Executor::Slurm {
                options: self.slurm_options().over(file_slurm),
                throttle: jobs.map(|j| j as usize),
            }),
        }
    }

    /// Where the partition came from, for an unknown partition's error.
    fn partition_origin(&self, file: &Path) -> String {
        if self.partition.is_some() {
            "--partition".into()
        } else {
            format!("{}: slurm.partition", file.display())
        }
    }

    fn launch(&self, executor: Executor, file: &Path) -> Launch {
        Launch { executor, partition_origin: self.partition_origin(file), detach: self.detach }
    }

    /// Options that only mean something with the Slurm executor.
    fn check_local(&self, executor: &Executor) -> Result<(), String> {
        if matches!(executor, Executor::Local { .. }) && (self.detach || self.gives_slurm_options()) {
            return Err(
                "--detach, --partition, --time, --cpus-per-member, --account and --sbatch-arg need --executor slurm"
                    .into(),
            );
        }
        Ok(())
    }
}

fn load(args: &SceneArgs) -> Result<Scene, ExitCode> {
    coupler::scene_edit::load_edited(&args.scene, &args.removes, &args.overrides).map_err(|e| {
        eprintln!("error: {e}");
        ExitCode::from(2)
    })
}

/// The terminal's progress bar over a run's windows (nothing when stderr is not a terminal).
struct WindowBar(Option<indicatif::ProgressBar>);

impl WindowBar {
    fn new(windows: u64) -> Self {
        if !std::io::stderr().is_terminal() {
            return WindowBar(None);
        }
        let bar = indicatif::ProgressBar::new(windows);
        let style = indicatif::ProgressStyle::with_template(
            "{elapsed_precise} [{bar:40}] window {pos}/{len} {msg} (eta {eta})",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
        bar.set_style(style);
        WindowBar(Some(bar))
    }

    /// Leaves a failed start's bar where it stopped.
    fn abandon(&self) {
        if let Some(b) = &self.0 {
            b.abandon();
        }
    }
}

impl Observer for WindowBar {
    fn observe(&mut self, event: &RunEvent<'_>, _: &mut RunAccess<'_, '_, '_>) -> Result<(), ObserverError> {
        let Some(b) = &self.0 else { return Ok(()) };
        match event {
            RunEvent::Accepted(r) => {
                b.set_position(r.window.index + 1);
                b.set_message(format!("t = {:.4} s, {} it", r.window.end(), r.iterations));
            }
            RunEvent::Finished(StopReason::EndTime) => b.finish_and_clear(),
            RunEvent::Finished(_) => b.abandon(),
            _ => {}
        }
        Ok(())
    }
}

fn run(scene: Scene, out: Option<PathBuf>) -> ExitCode {
    let dir = out.unwrap_or_else(|| Path::new("runs").join(&scene.run.name));
    let windows = coupler::scheme::windows(scene.run.end_time, scene.coupling.window).count() as u64;
    run_with_bar(windows, |bar| runner::run(&scene, &dir, bar))
}

/// `coupler run --resume RUN_DIR`: the windows to go are known once the checkpoint is read.
fn resume(args: &SceneArgs) -> ExitCode {
    let total = Scene::load(&args.scene.join("scene.toml"), &args.overrides)
        .map(|s| coupler::scheme::windows(s.run.end_time, s.coupling.window).count() as u64)
        .unwrap_or(0);
    run_with_bar(total, |bar| runner::resume(&args.scene, &args.overrides, bar))
}

fn run_with_bar(
    windows: u64,
    start: impl FnOnce(&mut dyn Observer) -> Result<runner::RunReport, runner::RunError>,
) -> ExitCode {
    let mut bar = WindowBar::new(windows);
    let report = match start(&mut bar) {
        Ok(r) => r,
        Err(e) => {
            bar.abandon();
            eprintln!("error: {e}");
            return ExitCode::from(e.exit_code());
        }
    };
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

fn config_error(e: impl std::fmt::Display) -> ExitCode {
    eprintln!("error: {e}");
    ExitCode::from(2)
}

fn batch_error(e: &VariantError) -> ExitCode {
    eprintln!("error: {e}");
    ExitCode::from(e.exit_code())
}

/// Prints each member as it ends, `[k/n] label: completed in 12.3 s`.
fn member_printer(total: usize) -> impl FnMut(&ChildRun) {
    let mut done = 0;
    move |run: &ChildRun| {
        done += 1;
        let status =
            if run.completed() { "completed".to_string() } else { format!("FAILED ({})", reason_of(&run.outcome)) };
        eprintln!("[{done}/{total}] {}: {status} in {:.1} s", run.label, run.process_time_s);
    }
}

fn reason_of(outcome: &Outcome) -> String {
    match outcome {
        Outcome::Completed => "completed".into(),
        Outcome::Failed(reason) => reason.clone(),
    }
}

fn progress_printer() -> impl FnMut(&Progress) {
    |p: &Progress| eprintln!("slurm: {p}")
}

fn program() -> Result<PathBuf, ExitCode> {
    std::env::current_exe().map_err(|_| {
        eprintln!("error: cannot find the coupler's own executable to run the members");
        ExitCode::from(1)
    })
}

fn detached(job: &str, dir: &Path, command: &str) -> ExitCode {
    println!("submitted as Slurm job {job}; follow it with `squeue --jobs={job}`, tabulate with `coupler {command} --collect {}`", dir.display());
    ExitCode::SUCCESS
}

fn sweep_table_exit(report: &sweep::SweepReport, dir: &Path, started: std::time::Instant, how: &str) -> ExitCode {
    let total = report.runs.len();
    print!("{}", report.table);
    println!(
        "{total} members, {:.1} s wall {how} -> {} (table.csv, {} plots, logs/)",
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

fn study_table_exit(report: &study::StudyReport, dir: &Path, started: std::time::Instant) -> ExitCode {
    let total = report.levels.len();
    print!("{}", report.table);
    let plot = report.plot.as_ref().map_or("no plot".to_string(), |p| p.display().to_string());
    println!(
        "{total} levels, {:.1} s wall -> {} (study.csv, {plot}, logs/)",
        started.elapsed().as_secs_f64(),
        dir.display()
    );
    if report.failed() == 0 {
        ExitCode::SUCCESS
    } else {
        eprintln!("error: {} of {total} levels failed (see the table)", report.failed());
        ExitCode::from(1)
    }
}

fn how_run(executor: &Executor) -> String {
    match executor {
        Executor::Local { jobs } => format!("at most {jobs} at a time"),
        Executor::Slurm { .. } => "on Slurm".into(),
    }
}

fn sweep(
    file: &Path,
    jobs: Option<u64>,
    out: Option<PathBuf>,
    overrides: &[String],
    only: &[String],
    args: &BatchArgs,
) -> ExitCode {
    let sweep = match sweep::Sweep::load(file, overrides).and_then(|mut s| s.only(only).map(|()| s)) {
        Ok(s) => s,
        Err(e) => return config_error(e),
    };
    let stem = file.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let dir = out.unwrap_or_else(|| Path::new("runs").join(format!("sweep-{stem}")));
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let executor = args
        .executor(jobs, &sweep.config.slurm, cores)
        .unwrap_or(Executor::Local { jobs: jobs.map_or(cores, |j| j as usize) });
    if let Err(e) = args.check_local(&executor) {
        return config_error(e);
    }
    let program = match program() {
        Ok(p) => p,
        Err(code) => return code,
    };
    let started = std::time::Instant::now();
    let how = how_run(&executor);
    let (mut on_done, mut on_progress) = (member_printer(sweep.members.len()), progress_printer());
    match launch::run_sweep(&sweep, &program, &dir, args.launch(executor, file), &mut on_done, &mut on_progress) {
        Ok(Finished::Report(report)) => sweep_table_exit(&report, &dir, started, &how),
        Ok(Finished::Detached { job }) => detached(&job, &dir, "sweep"),
        Err(e) => batch_error(&e),
    }
}

fn study(file: &Path, out: Option<PathBuf>, overrides: &[String], args: &BatchArgs) -> ExitCode {
    let study = match study::Study::load(file, overrides) {
        Ok(s) => s,
        Err(e) => return config_error(e),
    };
    let stem = file.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let dir = out.unwrap_or_else(|| Path::new("runs").join(format!("study-{stem}")));
    // locally one level after another: their wall times are what the study measures
    let executor = args.executor(None, &study.config.slurm, 1).unwrap_or(Executor::Local { jobs: 1 });
    if let Err(e) = args.check_local(&executor) {
        return config_error(e);
    }
    let program = match program() {
        Ok(p) => p,
        Err(code) => return code,
    };
    let started = std::time::Instant::now();
    let (mut on_done, mut on_progress) = (member_printer(study.levels.len()), progress_printer());
    match launch::run_study(&study, &program, &dir, args.launch(executor, file), &mut on_done, &mut on_progress) {
        Ok(Finished::Report(report)) => study_table_exit(&report, &dir, started),
        Ok(Finished::Detached { job }) => detached(&job, &dir, "study"),
        Err(e) => batch_error(&e),
    }
}

/// `--collect DIR` and `--retry-failed DIR` of a sweep or study (`command`: `sweep` or `study`, which the folder must be).
fn revisit(command: &str, args: &BatchArgs, jobs: Option<u64>) -> ExitCode {
    let (dir, retry) = match (&args.collect, &args.retry_failed) {
        (Some(dir), _) => (dir.clone(), false),
        (None, Some(dir)) => (dir.clone(), true),
        (None, None) => return config_error("--collect or --retry-failed needs the batch's folder"),
    };
    let mut record = match BatchRecord::load(&dir) {
        Ok(r) => r,
        Err(e) => return config_error(e),
    };
    let kind = match record.family {
        Family::Sweep(_) => "sweep",
        Family::Study(_) => "study",
    };
    if kind != command {
        return config_error(format!("{}: the folder of a {kind}; use `coupler {kind}`", dir.display()));
    }
    let started = std::time::Instant::now();
    if retry {
        let file_slurm = match &record.family {
            Family::Sweep(s) => s.config.slurm.clone(),
            Family::Study(s) => s.config.slurm.clone(),
        };
        let local_jobs = if kind == "study" { 1 } else { std::thread::available_parallelism().map_or(1, |n| n.get()) };
        if let Some(executor) = args.executor(jobs, &file_slurm, local_jobs) {
            record.executor = executor;
        } else if let (Executor::Slurm { options, .. }, true) = (&record.executor, args.gives_slurm_options()) {
            record.executor =
                Executor::Slurm { options: args.slurm_options().over(options), throttle: jobs.map(|j| j as usize) };
        }
        if let Err(e) = args.check_local(&record.executor) {
            return config_error(e);
        }
        let origin = args.partition_origin(record.family.file());
        let tasks =
            match record::check_executor(&record.executor, &origin).and_then(|()| record::to_retry(&record, &dir)) {
                Ok(t) => t,
                Err(e) => return batch_error(&e),
            };
        let labels: Vec<&str> = tasks.iter().map(|&i| record.family.members()[i].label.as_str()).collect();
        eprintln!("retrying {} of {} members: {}", tasks.len(), record.family.members().len(), labels.join(", "));
        if !tasks.is_empty() {
            let (mut on_done, mut on_progress) = (member_printer(tasks.len()), progress_printer());
            match record::run(&mut record, &dir, &tasks, args.detach, &mut on_done, &mut on_progress) {
                Ok(Ran::Detached { job }) => return detached(&job, &dir, command),
                Ok(Ran::Finished(_)) => {}
                Err(e) => return batch_error(&e),
            }
        }
    }
    let runs = match record::collect(&record, &dir) {
        Ok(r) => r,
        Err(e) => return batch_error(&e),
    };
    match &record.family {
        Family::Sweep(s) => match sweep::report_sweep(s, &runs, &dir) {
            Ok(report) => sweep_table_exit(&report, &dir, started, "collected"),
            Err(e) => batch_error(&e),
        },
        Family::Study(s) => match study::report_study(s, &runs, &dir) {
            Ok(report) => study_table_exit(&report, &dir, started),
            Err(e) => batch_error(&e),
        },
    }
}

fn import(config: &Path) -> ExitCode {
    match coupler::precice_config::import(config)
        .map_err(|e| e.into_config_error())
        .and_then(|table| Scene::from_table(config, table).map(|s| s.table))
    {
        Ok(table) => {
            let text = toml::to_string(&table).unwrap_or_default();
            println!(
                "# The scene of {} (coupler import); the participants are started by the user.\n{text}",
                config.display()
            );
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
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn")),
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
        Command::Sweep { sweep: Some(file), jobs, out, overrides, only, batch } => {
            sweep(&file, jobs, out, &overrides, &only, &batch)
        }
        Command::Sweep { sweep: None, jobs, batch, .. } => revisit("sweep", &batch, jobs),
        Command::Study { study: Some(file), out, overrides, batch } => study(&file, out, &overrides, &batch),
        Command::Study { study: None, batch, .. } => revisit("study", &batch, None),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    #[test]
    fn the_command_line_is_consistent() {
        Cli::command().debug_assert();
        let parsed = Cli::try_parse_from([
            "coupler",
            "sweep",
            "--retry-failed",
            "out",
            "--sbatch-arg",
            "--qos=short",
            "--partition",
            "p",
        ])
        .expect("a retry with Slurm options");
        let Command::Sweep { sweep: None, batch, .. } = parsed.command else { panic!("a sweep without a file") };
        assert_eq!(batch.slurm_options().sbatch_args(), ["--cpus-per-task=2", "--partition=p", "--qos=short"]);
        for bad in [
            &["coupler", "sweep"][..],
            &["coupler", "sweep", "s.toml", "--collect", "out"],
            &["coupler", "sweep", "--collect", "out", "--only", "a"],
            &["coupler", "study", "--collect", "out", "--retry-failed", "out"],
        ] {
            assert!(Cli::try_parse_from(bad).is_err(), "{bad:?}");
        }
    }
}
