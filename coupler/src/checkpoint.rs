//! Checkpoints of a coupled run, and reading them back for `coupler run --resume RUN_DIR`.
//!
//! Every `run.checkpoint_interval` accepted windows the run folder gets a new `checkpoint/`:
//!
//! ```text
//! checkpoint/
//!   manifest.json          what it holds (window, time, sizes, write times), for people
//!   coupler.state          the coupler's state: scheme values, acceleration, counters, log positions, scene
//!   <participant>.snapshot each participant's accepted state (written by the participant)
//! ```
//! It is built in `checkpoint.tmp/` and renamed into place; the previous one is kept as
//! `checkpoint.old/` until the new one is complete, so a crash at any moment leaves one whole
//! checkpoint. All `.state`/`.snapshot` files are protocol snapshots (format tag, checksum).

use std::path::{Path, PathBuf};
use std::time::Instant;

use protocol::codec::{decode_snapshot, encode_snapshot, verify_snapshot, SnapshotError};

use crate::coupled_state::SchemeState;
use crate::observer::{LogPosition, Observer, ObserverError, RunAccess, RunEvent};

/// The folder of the last complete checkpoint inside the run folder.
pub const CHECKPOINT_DIR: &str = "checkpoint";
const BUILDING_DIR: &str = "checkpoint.tmp";
const PREVIOUS_DIR: &str = "checkpoint.old";
const COUPLER_FILE: &str = "coupler.state";
const MANIFEST_FILE: &str = "manifest.json";
/// Kind tag of the coupler's state file; bump the number when [`CouplerCheckpoint`] changes.
// 2: the acceleration state carries QR2/QR3's followed factorization (an earlier build's
// "coupler/1" checkpoint is refused by name instead of failing to decode); 3: the scheme state
// carries the last window's start values (coupling.extrapolation = "linear")
const COUPLER_KIND: &str = "coupler/3";
/// Scene keys a resumed run may change: how long it goes on and how often it checkpoints.
pub const RESUMABLE_KEYS: [&str; 2] = ["run.end_time", "run.checkpoint_interval"];

/// Why a run cannot be resumed. All are input errors (exit code 2).
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    #[error("{dir}: no checkpoint to resume from (no {CHECKPOINT_DIR}/{COUPLER_FILE}); a run writes checkpoints when its scene sets run.checkpoint_interval > 0")]
    Missing { dir: PathBuf },
    #[error("{file}: corrupted checkpoint: {reason}")]
    Corrupted { file: PathBuf, reason: String },
    #[error("{file}: a checkpoint of another build (its state format is '{got}', this coupler reads '{expected}'): resume it with the build that wrote it, or run again")]
    OtherBuild { file: PathBuf, got: String, expected: String },
    #[error("{scene}: key {key} is {now}, the checkpoint was taken with {was}; a resumed run needs the scene it was checkpointed with (only {} may change)", RESUMABLE_KEYS.join(", "))]
    SceneChanged { scene: PathBuf, key: String, was: String, now: String },
    #[error("{0}")]
    Restore(String),
}

/// The coupler's own part of a checkpoint.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CouplerCheckpoint {
    pub scheme: SchemeState,
    pub logs: LogPosition,
    /// The scene of record when the checkpoint was taken (TOML text).
    pub scene: String,
    /// The scene file the run started from: relative file names in the scene are relative to
    /// its folder, in the resumed run too.
    pub scene_file: PathBuf,
    /// Participants in scheme order; each has `<name>.snapshot`.
    pub participants: Vec<String>,
    /// Wall time of the run up to the checkpoint (all its parts), s.
    pub wall_time_s: f64,
}

/// A checkpoint read back from a run folder.
#[derive(Debug)]
pub struct SavedRun {
    /// The checkpoint folder it came from.
    pub dir: PathBuf,
    pub state: CouplerCheckpoint,
}

impl SavedRun {
    /// The snapshot file of participant `name`.
    pub fn snapshot_file(&self, name: &str) -> PathBuf {
        self.dir.join(snapshot_name(name))
    }
}

fn snapshot_name(participant: &str) -> String {
    format!("{participant}.snapshot")
}

/// What the checkpoints of a run cost, for the summary.
#[derive(Debug, Clone, Default)]
pub struct CheckpointStats {
    pub written: u64,
    pub last_window: u64,
    /// Size of the last checkpoint (all files), bytes.
    pub last_bytes: u64,
    /// Wall time of all checkpoint writes, s, and of the slowest one.
    pub total_write_s: f64,
    pub max_write_s: f64,
}

#[derive(serde::Serialize)]
struct Manifest<'a> {
    window: u64,
    time_s: f64,
    total_iterations: u64,
    rows: [u64; 3],
    coupler_bytes: u64,
    participants: Vec<ManifestEntry<'a>>,
    write_s: f64,
}

#[derive(serde::Serialize)]
struct ManifestEntry<'a> {
    name: &'a str,
    file: String,
    bytes: u64,
    participant_write_s: f64,
}

/// Writes a checkpoint every `interval` windows into the run folder `dir`.
pub struct Checkpointer {
    dir: PathBuf,
    interval: u64,
    scene: String,
    scene_file: PathBuf,
    started: Instant,
    /// Wall time of earlier parts of the run (resumed runs), s.
    wall_before: f64,
    pub stats: CheckpointStats,
}

impl Checkpointer {
    /// `scene` is the scene of record, `scene_file` the file the run started from,
    /// `wall_before` the wall time of the run before this process took over (0 unless resumed).
    pub fn new(dir: &Path, interval: u64, scene: &str, scene_file: &Path, wall_before: f64) -> Self {
        Self {
            dir: dir.to_path_buf(),
            interval,
            scene: scene.to_string(),
            scene_file: scene_file.to_path_buf(),
            started: Instant::now(),
            wall_before,
            stats: CheckpointStats::default(),
        }
    }

    fn io(&self, window: u64, what: &Path, e: std::io::Error) -> ObserverError {
        ObserverError::Checkpoint { window, reason: format!("{}: {e}", what.display()) }
    }

    /// Swaps the complete `building` folder in for the current checkpoint, keeping the
    /// current one as `checkpoint.old` until the swap is done.
    fn publish(&self, window: u64, building: &Path) -> Result<(), ObserverError> {
        let current = self.dir.join(CHECKPOINT_DIR);
        let previous = self.dir.join(PREVIOUS_DIR);
        if previous.exists() {
            std::fs::remove_dir_all(&previous).map_err(|e| self.io(window, &previous, e))?;
        }
        if current.exists() {
            std::fs::rename(&current, &previous).map_err(|e| self.io(window, &current, e))?;
        }
        std::fs::rename(building, &current).map_err(|e| self.io(window, building, e))?;
        if previous.exists() {
            std::fs::remove_dir_all(&previous).map_err(|e| self.io(window, &previous, e))?;
        }
        Ok(())
    }
}

impl Observer for Checkpointer {
    fn observe(&mut self, event: &RunEvent<'_>, run: &mut RunAccess<'_, '_, '_>) -> Result<(), ObserverError> {
        // windows are accepted in order from 0, so window index + 1 is the count so far
        let RunEvent::Accepted(record) = event else { return Ok(()) };
        if !self.due(record.window.index + 1) {
            return Ok(());
        }
        match run.state() {
            Some(state) => self.save(&state, run),
            None => Ok(()),
        }
    }
}

impl Checkpointer {
    /// Whether a checkpoint is due after `windows` accepted windows.
    fn due(&self, windows: u64) -> bool {
        self.interval > 0 && windows > 0 && windows.is_multiple_of(self.interval)
    }

    /// Saves the participants' snapshots, `state` and the logs' position into a new checkpoint.
    fn save(&mut self, state: &SchemeState, run: &mut RunAccess<'_, '_, '_>) -> Result<(), ObserverError> {
        let started = Instant::now();
        let window = state.windows;
        let building = self.dir.join(BUILDING_DIR);
        if building.exists() {
            std::fs::remove_dir_all(&building).map_err(|e| self.io(window, &building, e))?;
        }
        std::fs::create_dir_all(&building).map_err(|e| self.io(window, &building, e))?;
        let peers = run.peers();
        let mut entries = Vec::with_capacity(peers.len());
        let mut names = Vec::with_capacity(peers.len());
        for peer in peers.iter_mut() {
            let file = snapshot_name(peer.name());
            let (bytes, seconds) = peer
                .write_snapshot(&building.join(&file))
                .map_err(|source| ObserverError::Snapshot { window, time: state.time, source })?;
            names.push(peer.name().to_string());
            entries.push((file, bytes, seconds));
        }
        let logs = run.log_position()?;
        let coupler = CouplerCheckpoint {
            scheme: state.clone(),
            logs,
            scene: self.scene.clone(),
            scene_file: self.scene_file.clone(),
            participants: names.clone(),
            wall_time_s: self.wall_before + self.started.elapsed().as_secs_f64(),
        };
        let blob = encode_snapshot(COUPLER_KIND, &coupler);
        let coupler_path = building.join(COUPLER_FILE);
        atomic_file::write(&coupler_path, &blob).map_err(|e| self.io(window, &coupler_path, e))?;
        let manifest = Manifest {
            window,
            time_s: state.time,
            total_iterations: state.total_iterations,
            rows: coupler.logs.files.map(|f| f.rows),
            coupler_bytes: blob.len() as u64,
            participants: names
                .iter()
                .zip(&entries)
                .map(|(name, (file, bytes, seconds))| ManifestEntry {
                    name,
                    file: file.clone(),
                    bytes: *bytes,
                    participant_write_s: *seconds,
                })
                .collect(),
            write_s: started.elapsed().as_secs_f64(),
        };
        let json = serde_json::to_string_pretty(&manifest).unwrap_or_default();
        let manifest_path = building.join(MANIFEST_FILE);
        atomic_file::write(&manifest_path, json.as_bytes()).map_err(|e| self.io(window, &manifest_path, e))?;
        self.publish(window, &building)?;
        let seconds = started.elapsed().as_secs_f64();
        let s = &mut self.stats;
        s.written += 1;
        s.last_window = window;
        s.last_bytes = blob.len() as u64 + entries.iter().map(|e| e.1).sum::<u64>();
        s.total_write_s += seconds;
        s.max_write_s = s.max_write_s.max(seconds);
        tracing::info!(window, bytes = s.last_bytes, seconds, "checkpoint written");
        Ok(())
    }
}

/// Reads the last complete checkpoint of the run folder `run_dir` (`checkpoint/`, or
/// `checkpoint.old/` if a crash hit the swap) and checks every file's envelope and checksum.
pub fn load(run_dir: &Path) -> Result<SavedRun, CheckpointError> {
    let dir = [CHECKPOINT_DIR, PREVIOUS_DIR]
        .iter()
        .map(|d| run_dir.join(d))
        .find(|d| d.join(COUPLER_FILE).is_file())
        .ok_or_else(|| CheckpointError::Missing { dir: run_dir.to_path_buf() })?;
    let coupler_path = dir.join(COUPLER_FILE);
    let corrupted = |file: &Path, reason: String| CheckpointError::Corrupted { file: file.to_path_buf(), reason };
    let bytes = std::fs::read(&coupler_path).map_err(|e| corrupted(&coupler_path, e.to_string()))?;
    let state: CouplerCheckpoint = decode_snapshot(COUPLER_KIND, &bytes).map_err(|e| match e {
        SnapshotError::Kind { got, expected } => {
            CheckpointError::OtherBuild { file: coupler_path.clone(), got, expected }
        }
        e => corrupted(&coupler_path, e.to_string()),
    })?;
    let saved = SavedRun { dir, state };
    for name in &saved.state.participants {
        let file = saved.snapshot_file(name);
        let bytes = std::fs::read(&file).map_err(|e| corrupted(&file, e.to_string()))?;
        verify_snapshot(&bytes).map_err(|e| corrupted(&file, e.to_string()))?;
    }
    Ok(saved)
}

/// The scene of a resumed run must be the checkpointed one, but for [`RESUMABLE_KEYS`].
pub fn check_scene(saved: &str, now: &toml::Table, scene: &Path) -> Result<(), CheckpointError> {
    let was: toml::Table = saved.parse().map_err(|e| CheckpointError::Corrupted {
        file: scene.to_path_buf(),
        reason: format!("its saved scene does not parse: {e}"),
    })?;
    match first_difference("", &toml::Value::Table(was), &toml::Value::Table(now.clone())) {
        None => Ok(()),
        Some((key, was, now)) => Err(CheckpointError::SceneChanged { scene: scene.to_path_buf(), key, was, now }),
    }
}

fn shown(v: Option<&toml::Value>) -> String {
    v.map_or_else(|| "(absent)".to_string(), |v| v.to_string())
}

/// The first key path (outside [`RESUMABLE_KEYS`]) where two scene values differ.
fn first_difference(path: &str, was: &toml::Value, now: &toml::Value) -> Option<(String, String, String)> {
    if RESUMABLE_KEYS.contains(&path) {
        return None;
    }
    let child = |k: &str| if path.is_empty() { k.to_string() } else { format!("{path}.{k}") };
    match (was, now) {
        (toml::Value::Table(a), toml::Value::Table(b)) => {
            let mut keys: Vec<&String> = a.keys().chain(b.keys()).collect();
            keys.sort();
            keys.dedup();
            keys.into_iter().find_map(|k| match (a.get(k), b.get(k)) {
                (Some(x), Some(y)) => first_difference(&child(k), x, y),
                _ if RESUMABLE_KEYS.contains(&child(k).as_str()) => None,
                (x, y) => Some((child(k), shown(x), shown(y))),
            })
        }
        (toml::Value::Array(a), toml::Value::Array(b)) if a.len() == b.len() => {
            a.iter().zip(b).enumerate().find_map(|(i, (x, y))| first_difference(&child(&i.to_string()), x, y))
        }
        _ if was == now => None,
        _ => Some((path.to_string(), was.to_string(), now.to_string())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(text: &str) -> toml::Table {
        text.parse().expect("toml")
    }

    #[test]
    fn only_end_time_and_interval_may_change() {
        let saved = "[run]\nname = \"a\"\nend_time = 1.0\n[coupling]\nwindow = 0.01\nlist = [1, 2]\n";
        let path = Path::new("runs/a/scene.toml");
        assert!(check_scene(saved, &table(saved), path).is_ok());
        let longer =
            "[run]\nname = \"a\"\nend_time = 2.0\ncheckpoint_interval = 5\n[coupling]\nwindow = 0.01\nlist = [1, 2]\n";
        assert!(check_scene(saved, &table(longer), path).is_ok());
        let other = "[run]\nname = \"a\"\nend_time = 1.0\n[coupling]\nwindow = 0.02\nlist = [1, 2]\n";
        let e = check_scene(saved, &table(other), path).expect_err("window changed").to_string();
        assert!(e.contains("coupling.window is 0.02") && e.contains("with 0.01"), "{e}");
        let entry = "[run]\nname = \"a\"\nend_time = 1.0\n[coupling]\nwindow = 0.01\nlist = [1, 3]\n";
        let e = check_scene(saved, &table(entry), path).expect_err("array entry changed").to_string();
        assert!(e.contains("coupling.list.1 is 3"), "{e}");
    }
}
