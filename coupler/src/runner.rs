//! One coupled run from a loaded scene: check and launch the participants, route the data,
//! run the scheme, stop everyone, write the summary. Whatever happens, the participants are
//! stopped, the logs so far are kept, and the run's shared memory is cleaned up.

use std::path::{Path, PathBuf};
use std::rc::Rc;
use std::time::{Duration, Instant};

use protocol::cli::ParticipantArgs;
use protocol::config::ConfigError;
use protocol::connection::{Launch, LinkErrorKind, ParticipantLink};
use protocol::transport::Transport;
use protocol::Metrics;
use serde::Serialize;

use crate::checkpoint::{self, CheckpointError, Checkpointer, SavedRun};
use crate::exchange::build_routes;
use crate::observer::Observer;
use crate::peer::Peer;
use crate::run_folder::RunFolder;
use crate::scene::{Scene, Start};
use crate::scheme::{Progress, Scheme, SetupError};
use crate::strength::StrengthWatch;

/// Why a run did not start or did not end normally.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The scene (or a participant's section of it) is wrong: exit code 2.
    #[error("{0}")]
    Scene(#[from] ConfigError),
    #[error("run folder {dir}: {source}")]
    Folder { dir: PathBuf, source: std::io::Error },
    /// The run ended (`status`) but its summary could not be written (a full disk).
    #[error(
        "cannot write {}: {source} (its temporary file was removed); lost: the run's summary (status: {status}; \
         it is in the coupler's log above); kept: scene.toml, series.csv, iterations.csv and convergence.csv \
         with the {windows} completed window(s), the participants' logs/ and vtk/ snapshots, results.pvd",
        path.display()
    )]
    Summary { path: PathBuf, source: std::io::Error, status: String, windows: u64 },
    #[error("{0}")]
    Launch(#[from] protocol::connection::LinkError),
    #[error("{0}")]
    Setup(String),
    #[error("{0}")]
    Transport(#[from] protocol::transport::TransportError),
    /// No checkpoint, a corrupted one, or one that does not fit the scene: exit code 2.
    #[error("resume: {0}")]
    Checkpoint(#[from] CheckpointError),
}

impl RunError {
    pub fn exit_code(&self) -> u8 {
        match self {
            RunError::Scene(_) | RunError::Checkpoint(_) => 2,
            // Ctrl-C while a participant starts: 128 + signal, as during the run
            RunError::Launch(e) => match e.kind {
                LinkErrorKind::Terminated(code) => code as u8,
                _ => 1,
            },
            _ => 1,
        }
    }
}

/// How the run ended, as `summary.json` says it.
#[derive(Debug, Clone, PartialEq)]
pub enum RunStatus {
    Completed,
    /// Stopped: the one-line diagnosis, and the exit code to use.
    Failed {
        reason: String,
        exit_code: u8,
    },
}

#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    pub status: String,
    pub wall_time_s: f64,
    pub windows: u64,
    pub total_iterations: u64,
    pub mean_iterations: f64,
    pub max_iterations: u32,
    pub timings: crate::scheme::Timings,
    /// Participants' summary values (fill_time_s, max_pressure_pa, ...), merged.
    #[serde(flatten)]
    pub results: serde_json::Map<String, serde_json::Value>,
}

/// What a run leaves for the caller (benchmarks compare these).
pub struct RunReport {
    pub status: RunStatus,
    pub progress: Progress,
    pub summary: Summary,
    pub dir: PathBuf,
}

/// The coupling-strength watch's findings (DESIGN.md 3.3) for summary.json.
fn record_strength(results: &mut serde_json::Map<String, serde_json::Value>, watch: &StrengthWatch) {
    for (key, value) in [("max_coupling_strength", watch.max_strength), ("max_coupling_factor", watch.max_factor)] {
        if let Some(v) = value {
            results.insert(key.into(), serde_json::json!(v));
        }
    }
    if let Some(w) = &watch.warning {
        results.insert("coupling_warning".into(), serde_json::json!(w));
    }
}

/// Finds a participant program: a path as given, a project binary next to the coupler, or PATH.
pub fn resolve_program(scene: &Scene, name: &str, program: &str) -> Result<PathBuf, ConfigError> {
    let key = format!("participants.{name}.program");
    let exe_dir = std::env::current_exe().ok().and_then(|p| p.parent().map(Path::to_path_buf));
    let candidates: Vec<PathBuf> = if program.contains('/') {
        vec![PathBuf::from(program)]
    } else {
        exe_dir
            .iter()
            .cloned()
            .chain(std::env::var_os("PATH").iter().flat_map(std::env::split_paths))
            .map(|d| d.join(program))
            .collect()
    };
    candidates.into_iter().find(|p| p.is_file()).ok_or_else(|| {
        let next_to = exe_dir.map(|d| d.display().to_string()).unwrap_or_default();
        ConfigError::invalid(
            &scene.file,
            &key,
            program,
            &format!(
                "an existing program: a path, a project binary next to the coupler ({next_to}), or a program on PATH"
            ),
        )
    })
}

fn participant_args(
    scene: &Scene,
    name: &str,
    scene_file: &Path,
    run_id: &str,
    out: &Path,
    check: bool,
) -> ParticipantArgs {
    let base_dir = scene.file.parent().map(|d| if d.as_os_str().is_empty() { Path::new(".") } else { d });
    ParticipantArgs {
        base_dir: base_dir.map(Path::to_path_buf),
        scene: scene_file.to_path_buf(),
        name: name.to_string(),
        run_id: run_id.to_string(),
        out: out.to_path_buf(),
        check,
    }
}

/// A participant that exits with code 2 before its handshake rejected its scene section: that
/// is a scene error (exit code 2), quoted from its log with the scene the user wrote.
fn launch_error(
    scene: &Scene,
    name: &str,
    scene_file: &Path,
    launch: &Launch,
    e: protocol::connection::LinkError,
) -> RunError {
    match (&e.kind, &launch.log) {
        (LinkErrorKind::Exited { code: Some(2), .. }, Some(log)) => {
            let text = std::fs::read_to_string(log).unwrap_or_default();
            RunError::Scene(scene_rejection(scene, name, scene_file, &text))
        }
        _ => e.into(),
    }
}

/// The error a participant printed about its scene section, naming the user's scene file.
fn scene_rejection(scene: &Scene, name: &str, scene_file: &Path, stderr: &str) -> ConfigError {
    let mut message = stderr.trim().trim_start_matches("error: ").to_string();
    if message.is_empty() {
        message = "rejected its scene section (exit code 2) without a message".into();
    }
    ConfigError::Rejected {
        participant: name.to_string(),
        message: message.replace(&scene_file.display().to_string(), &scene.file.display().to_string()),
    }
}

/// Asks every participant program to validate its own section (`--check`): exit code 2 with
/// its message is a scene error. Needs the scene as a file (the resolved one). `coupler check`
/// uses it; a run instead learns the same from a participant that exits with 2 at launch.
pub fn check_participants(scene: &Scene, scene_file: &Path) -> Result<(), RunError> {
    for (name, p) in &scene.participants {
        // a participant the user starts checks its own configuration when it starts
        let Start::Program { program, args: extra, workdir } = &p.start else { continue };
        let program = resolve_program(scene, name, program)?;
        let out = std::env::temp_dir();
        let args = participant_args(scene, name, scene_file, "check", &out, true);
        let mut command = std::process::Command::new(&program);
        if let Some(w) = workdir {
            command.current_dir(scene_dir(scene).join(w));
        }
        let output =
            command.args(extra).args(args.to_args()).stdin(std::process::Stdio::null()).output().map_err(|e| {
                RunError::Setup(format!("participant '{name}': cannot start {}: {e}", program.display()))
            })?;
        if !output.status.success() {
            let rejection = scene_rejection(scene, name, scene_file, &String::from_utf8_lossy(&output.stderr));
            return Err(match output.status.code() {
                Some(2) => RunError::Scene(rejection),
                _ => RunError::Setup(format!("participant '{name}' failed its check ({}): {rejection}", output.status)),
            });
        }
    }
    Ok(())
}

/// A run id unique on this machine: service names carry it.
pub fn new_run_id(name: &str) -> String {
    let nanos =
        std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.subsec_nanos()).unwrap_or(0);
    let clean: String =
        name.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' { c } else { '_' }).take(40).collect();
    format!("{clean}-{}-{nanos:x}", std::process::id())
}

fn merge(results: &mut serde_json::Map<String, serde_json::Value>, metrics: Metrics, participant: &str) {
    for (k, v) in metrics {
        let key = if results.contains_key(&k) { format!("{participant}_{k}") } else { k };
        results.insert(key, serde_json::json!(v));
    }
}

/// Runs a loaded scene into `dir`. `watcher` sees every event after the run's own observers
/// (run folder, checkpoints, strength watch): a progress bar, or nothing.
pub fn run(scene: &Scene, dir: &Path, watcher: &mut dyn Observer) -> Result<RunReport, RunError> {
    run_from(scene, dir, None, watcher)
}

/// Continues the run in the run folder `dir` from its last checkpoint (`coupler run --resume`):
/// the scene of record with `overrides` (only `run.end_time` and `run.checkpoint_interval` may
/// change), the logs cut back to the checkpoint, the participants restarted from their snapshots.
pub fn resume(dir: &Path, overrides: &[String], watcher: &mut dyn Observer) -> Result<RunReport, RunError> {
    let saved = checkpoint::load(dir)?;
    let scene_path = dir.join("scene.toml");
    let mut scene = Scene::load(&scene_path, overrides)?;
    checkpoint::check_scene(&saved.state.scene, &scene.table, &scene_path)?;
    // relative file names in the scene stay relative to the scene the run started from
    scene.file = saved.state.scene_file.clone();
    run_from(&scene, dir, Some(saved), watcher)
}

/// The participants take their snapshots and the scheme its state (resumed run).
fn restore(saved: &SavedRun, peers: &mut [Box<dyn Peer + '_>], scheme: &mut Scheme) -> Result<(), RunError> {
    let names: Vec<&str> = peers.iter().map(|p| p.name()).collect();
    if names != saved.state.participants {
        return Err(CheckpointError::Restore(format!(
            "the checkpoint has participants {:?}, the scene {names:?}",
            saved.state.participants
        ))
        .into());
    }
    for peer in peers.iter_mut() {
        peer.read_snapshot(&saved.snapshot_file(peer.name())).map_err(|e| match e.kind {
            LinkErrorKind::Failed(protocol::messages::FailureKind::BadInput, _) => {
                CheckpointError::Restore(e.to_string()).into()
            }
            _ => RunError::Launch(e),
        })?;
    }
    scheme.restore(saved.state.scheme.clone()).map_err(|e| CheckpointError::Restore(e.to_string()).into())
}

/// A run from the start (`saved` None) or from a checkpoint.
fn run_from(
    scene: &Scene,
    dir: &Path,
    saved: Option<SavedRun>,
    watcher: &mut dyn Observer,
) -> Result<RunReport, RunError> {
    let started = Instant::now();
    let text = toml::to_string(&scene.table).map_err(|e| RunError::Setup(format!("cannot write the scene: {e}")))?;
    let folder_err = |source| RunError::Folder { dir: dir.to_path_buf(), source };
    let mut folder = match &saved {
        None => RunFolder::create(dir, &text).map_err(folder_err)?,
        // logs that no longer reach the checkpoint are a run folder that was changed: input error
        Some(s) => {
            RunFolder::resume(dir, &s.state.logs, Some(&text)).map_err(|e| CheckpointError::Restore(e.to_string()))?
        }
    };
    let scene_file = folder.scene_path();
    let wall_before = saved.as_ref().map_or(0.0, |s| s.state.wall_time_s);
    let mut checkpointer = Checkpointer::new(dir, scene.run.checkpoint_interval, &text, &scene.file, wall_before);

    let run_id = new_run_id(&scene.run.name);
    let transport = Rc::new(Transport::new(&format!("coupler-{}", std::process::id()))?);
    let mut peers: Vec<Box<dyn Peer>> = Vec::new();
    let links_result = connect_all(scene, &scene_file, &run_id, dir, &transport, &mut peers);
    let iterates = scene.coupling.scheme.is_implicit() && scene.participants.len() > 1;
    let mut watch = StrengthWatch::new(iterates.then_some(&scene.coupling.acceleration));
    let outcome = links_result.and_then(|()| {
        let specs: Vec<(&str, &protocol::InterfaceSpec)> = peers.iter().map(|p| (p.name(), p.interface())).collect();
        let routes = build_routes(&scene.coupling.exchange, &specs).map_err(|e| RunError::Setup(e.to_string()))?;
        let names: Vec<&str> = specs.iter().map(|(n, _)| *n).collect();
        crate::mapping_record::write(dir, &routes, &names).map_err(folder_err)?;
        // the scene's validation finds these before the launch; a setting only the announced
        // interfaces show wrong is bad input too (exit 2)
        let mut scheme = Scheme::new(&scene.coupling, &routes, peers.len()).map_err(|e| match e {
            SetupError::Acceleration(setting) => RunError::Scene(setting.in_file(&scene.file)),
        })?;
        if let Some(saved) = &saved {
            restore(saved, &mut peers, &mut scheme)?;
        }
        // the run folder first: the checkpointer records how far its logs are written
        let mut observers: [&mut dyn Observer; 4] = [&mut folder, &mut checkpointer, &mut watch, watcher];
        let result = scheme.run(&mut peers, scene.run.end_time, &mut observers);
        Ok((scheme.progress().clone(), result))
    });
    let mut hung = None;
    let (progress, status) = match outcome {
        Ok((progress, Ok(()))) => (progress, RunStatus::Completed),
        Ok((progress, Err(e))) => {
            hung = unresponsive(&e);
            // a checkpoint that does not fit the scene is an input error, as before the launch
            let input_error = matches!(e, crate::scheme::SchemeError::Restore(_));
            let exit_code = e.termination_code().map(|c| c as u8).unwrap_or(if input_error { 2 } else { 1 });
            (progress, RunStatus::Failed { reason: e.to_string(), exit_code })
        }
        Err(e) => {
            stop_all(&mut peers, &e.to_string(), None);
            transport.cleanup_dead_nodes();
            withdraw_rendezvous(scene);
            // the run did not start: its summary says why
            let summary = summarize(e.to_string(), started, &Progress::default(), serde_json::Map::new());
            if let Ok(json) = serde_json::to_string_pretty(&summary) {
                let _ = atomic_file::write(&dir.join("summary.json"), json.as_bytes());
            }
            return Err(e);
        }
    };
    let mut results = serde_json::Map::new();
    record_restart(&mut results, saved.as_ref(), &checkpointer);
    record_strength(&mut results, &watch);
    match &status {
        RunStatus::Completed => {
            for peer in peers.iter_mut() {
                let name = peer.name().to_string();
                match peer.finish("") {
                    Ok(m) => merge(&mut results, m, &name),
                    Err(e) => tracing::warn!("{e}"),
                }
            }
        }
        RunStatus::Failed { reason, .. } => stop_all(&mut peers, reason, hung.as_deref()),
    }
    drop(peers);
    transport.cleanup_dead_nodes();
    withdraw_rendezvous(scene);
    if let Err(e) = folder.refresh_collection() {
        tracing::warn!("{}: {e}", crate::collection::FILE);
    }
    let windows = progress.windows;
    tracing::info!(windows, total_iterations = progress.total_iterations, status = ?status, "run ended");
    let status_text = match &status {
        RunStatus::Completed => "completed".into(),
        RunStatus::Failed { reason, .. } => reason.clone(),
    };
    let summary = summarize(status_text.clone(), started, &progress, results);
    let json = serde_json::to_string_pretty(&summary).map_err(|e| RunError::Setup(e.to_string()))?;
    let summary_path = dir.join("summary.json");
    if let Err(source) = atomic_file::write(&summary_path, json.as_bytes()) {
        // what the file would have said, so that the run's results are not lost with it
        tracing::error!("{}: not written; it would have been:\n{json}", summary_path.display());
        return Err(RunError::Summary { path: summary_path, source, status: status_text, windows });
    }
    if windows > 0 {
        // plots are a convenience: a failure to draw never fails the run
        if let Err(e) = crate::plots::plot_series(dir) {
            tracing::warn!("plots: {e}");
        }
    }
    Ok(RunReport { status, progress, summary, dir: dir.to_path_buf() })
}

/// How the coupler starts one participant: its program, arguments and working directory.
fn launch_of(
    scene: &Scene,
    name: &str,
    scene_file: &Path,
    run_id: &str,
    dir: &Path,
) -> Result<Option<Launch>, RunError> {
    let p = &scene.participants[name];
    let Start::Program { program, args, workdir } = &p.start else { return Ok(None) };
    Ok(Some(Launch {
        program: resolve_program(scene, name, program)?,
        extra_args: args.clone(),
        args: participant_args(scene, name, scene_file, run_id, dir, false),
        log: Some(dir.join("logs").join(format!("{name}.log"))),
        timeout: participant_timeout(scene, name),
        workdir: workdir.as_ref().map(|w| scene_dir(scene).join(w)),
    }))
}

fn participant_timeout(scene: &Scene, name: &str) -> Duration {
    Duration::from_secs_f64(scene.participants[name].timeout.unwrap_or(scene.coupling.timeout))
}

/// The folder of the scene file (relative names in it are relative to this).
fn scene_dir(scene: &Scene) -> PathBuf {
    scene.file.parent().filter(|d| !d.as_os_str().is_empty()).map_or_else(|| PathBuf::from("."), Path::to_path_buf)
}

fn user_started(scene: &Scene) -> Vec<&str> {
    scene.participants.iter().filter(|(_, p)| p.start == Start::User).map(|(n, _)| n.as_str()).collect()
}

fn withdraw_rendezvous(scene: &Scene) {
    let users = user_started(scene);
    if !users.is_empty() {
        protocol::rendezvous::withdraw(&protocol::rendezvous::folder(&scene.file), &users);
    }
}

/// Starts the participants the coupler starts and waits for those the user starts, in the
/// scene's order; on error the peers connected so far are in `peers` (to be stopped).
fn connect_all(
    scene: &Scene,
    scene_file: &Path,
    run_id: &str,
    dir: &Path,
    transport: &Rc<Transport>,
    peers: &mut Vec<Box<dyn Peer>>,
) -> Result<(), RunError> {
    let mut links = Vec::new();
    let result = connect_links(scene, scene_file, run_id, dir, transport, &mut links);
    peers.extend(links.into_iter().map(|l| Box::new(l) as Box<dyn Peer>));
    result
}

fn connect_links(
    scene: &Scene,
    scene_file: &Path,
    run_id: &str,
    dir: &Path,
    transport: &Rc<Transport>,
    links: &mut Vec<ParticipantLink>,
) -> Result<(), RunError> {
    let users = user_started(scene);
    let rendezvous = protocol::rendezvous::folder(&scene.file);
    if !users.is_empty() {
        protocol::rendezvous::announce(&rendezvous, run_id, &users).map_err(|e| RunError::Setup(e.to_string()))?;
    }
    let mut waiting = Vec::new();
    for name in scene.order() {
        let link = match launch_of(scene, &name, scene_file, run_id, dir)? {
            Some(launch) => {
                let link = ParticipantLink::launch(transport.clone(), &launch)
                    .map_err(|e| launch_error(scene, &name, scene_file, &launch, e))?;
                tracing::info!(participant = %name, pid = ?link.pid(), program = %launch.program.display(), "participant connected");
                link
            }
            None => {
                waiting.push(links.len());
                ParticipantLink::await_user(
                    transport.clone(),
                    &name,
                    run_id,
                    &rendezvous,
                    participant_timeout(scene, &name),
                )?
            }
        };
        links.push(link);
    }
    wait_for_users(scene, run_id, transport, links, waiting)
}

/// Polls the user-started participants (indices `waiting` of `links`) until all have shaken
/// hands; the longest of their timeouts bounds the wait, and its error names who is missing.
fn wait_for_users(
    scene: &Scene,
    run_id: &str,
    transport: &Rc<Transport>,
    links: &mut [ParticipantLink],
    mut waiting: Vec<usize>,
) -> Result<(), RunError> {
    if waiting.is_empty() {
        return Ok(());
    }
    let names = |w: &[usize], links: &[ParticipantLink]| {
        w.iter().map(|&i| links[i].name.clone()).collect::<Vec<_>>().join(", ")
    };
    let rendezvous = protocol::rendezvous::folder(&scene.file);
    tracing::warn!(
        "waiting for the participants that the user starts: {} (run announced in {})",
        names(&waiting, links),
        rendezvous.display()
    );
    let longest = waiting.iter().map(|&i| participant_timeout(scene, &links[i].name)).max().unwrap_or_default();
    let deadline = Instant::now() + longest;
    while !waiting.is_empty() {
        let mut still = Vec::new();
        for &i in &waiting {
            if !links[i].poll_hello(run_id)? {
                still.push(i);
            }
        }
        waiting = still;
        if let Some(code) = transport.termination_requested() {
            let participant = names(&waiting, links);
            return Err(RunError::Launch(protocol::connection::LinkError {
                participant,
                kind: LinkErrorKind::Terminated(code),
            }));
        }
        if !waiting.is_empty() && Instant::now() > deadline {
            return Err(RunError::Setup(format!(
                "still waiting for participants {} after {:.1} s: start them (each in its own folder, on the configuration {}), or raise coupling.timeout",
                names(&waiting, links),
                longest.as_secs_f64(),
                scene.file.display()
            )));
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    tracing::info!("all participants connected");
    Ok(())
}

/// Summary entries of checkpoints and resumes (only when there were any).
fn record_restart(
    results: &mut serde_json::Map<String, serde_json::Value>,
    saved: Option<&SavedRun>,
    checkpointer: &Checkpointer,
) {
    if let Some(saved) = saved {
        results.insert("resumed_from_window".into(), serde_json::json!(saved.state.scheme.windows));
        results.insert("resumed_from_time_s".into(), serde_json::json!(saved.state.scheme.time));
        results.insert("wall_time_before_resume_s".into(), serde_json::json!(saved.state.wall_time_s));
    }
    let s = &checkpointer.stats;
    if s.written > 0 {
        results.insert("checkpoints_written".into(), serde_json::json!(s.written));
        results.insert("last_checkpoint_window".into(), serde_json::json!(s.last_window));
        results.insert("checkpoint_bytes".into(), serde_json::json!(s.last_bytes));
        results.insert("checkpoint_write_s".into(), serde_json::json!(s.total_write_s));
        results.insert("max_checkpoint_write_s".into(), serde_json::json!(s.max_write_s));
    }
}

fn summarize(
    status: String,
    started: Instant,
    progress: &Progress,
    results: serde_json::Map<String, serde_json::Value>,
) -> Summary {
    let windows = progress.windows;
    Summary {
        status,
        wall_time_s: started.elapsed().as_secs_f64(),
        windows,
        total_iterations: progress.total_iterations,
        mean_iterations: if windows > 0 { progress.total_iterations as f64 / windows as f64 } else { 0.0 },
        max_iterations: progress.max_iterations,
        timings: progress.timings.clone(),
        results,
    }
}

/// Stops every participant after a failure: ask them to finish, then kill what does not exit.
/// A `hung` participant is not asked (it would not answer either): dropping its link kills it.
fn stop_all(peers: &mut [Box<dyn Peer + '_>], reason: &str, hung: Option<&str>) {
    for peer in peers.iter_mut().filter(|p| Some(p.name()) != hung) {
        let _ = peer.finish(reason);
    }
}

/// The participant that did not reply within its timeout, if that is why the run stopped.
fn unresponsive(e: &crate::scheme::SchemeError) -> Option<String> {
    match e {
        crate::scheme::SchemeError::Peer { source, .. } if matches!(source.kind, LinkErrorKind::Timeout(_)) => {
            Some(source.participant.clone())
        }
        _ => None,
    }
}
