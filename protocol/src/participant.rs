//! The participant trait: what every solver and stub implements.

use serde::{Deserialize, Serialize};

use crate::mesh::InterfaceMesh;
pub use crate::waveform::Sample;

/// One coupling time window as the coupler hands it to a participant.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TimeWindow {
    /// 0-based window index.
    pub index: u64,
    /// Start time of the window (s).
    pub start: f64,
    /// Window length (s). A participant may subcycle inside it.
    pub size: f64,
    /// 1-based coupling iteration inside the window (always 1 for explicit schemes).
    pub iteration: u32,
}

impl TimeWindow {
    pub fn end(&self) -> f64 {
        self.start + self.size
    }

    /// The windows of a run from 0 to `end_time`, of `size` each, the last one shortened to end
    /// exactly at `end_time` (at least one window; an end within 1e-9 windows of a full one
    /// adds none). Every runner walks this grid: the coupler's scheme and the standalone flow run.
    pub fn grid(end_time: f64, size: f64) -> impl Iterator<Item = TimeWindow> {
        let n = ((end_time / size) - 1e-9).ceil().max(1.0) as u64;
        (0..n).map(move |index| {
            let start = index as f64 * size;
            TimeWindow { index, start, size: (end_time - start).min(size), iteration: 1 }
        })
    }
}

/// A field a participant reads or writes on one of its interface meshes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FieldSpec {
    /// Data name as the scene's `exchange` entries use it, e.g. "displacement", "force".
    pub name: String,
    /// Name of the mesh (of this participant) the values live on.
    pub mesh: String,
    /// Values per vertex: 1 for scalars, the mesh dimension for vectors.
    pub components: u8,
}

/// Everything a participant announces at the handshake.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InterfaceSpec {
    pub meshes: Vec<InterfaceMesh>,
    pub reads: Vec<FieldSpec>,
    pub writes: Vec<FieldSpec>,
}

/// A property of a participant's own interface, one value per vertex of one of its meshes,
/// announced at the handshake for its partners: the coupler maps it onto each partner's mesh
/// along a consistent exchange from that mesh and hands it over before the first window
/// ([`Participant::partner_announced`]). The core's `interface_compliance` (m/Pa: how far the
/// interface gives way per unit pressure) is one, for the flow solver's Robin condition.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Announced {
    pub name: String,
    pub mesh: String,
    pub values: Vec<f64>,
}

/// Values of one field, vertex-major (`components` values per vertex).
#[derive(Debug, Clone, PartialEq)]
pub struct Field {
    pub name: String,
    /// The values at the end of the window.
    pub values: Vec<f64>,
    /// Samples before the window end, relative times rising in 0 ..= 1 (exclusive of 1): on a
    /// read field the window start and the writer's substeps, on a written one the substeps
    /// the participant exchanges. Empty: `values` hold for the whole window.
    pub earlier: Vec<Sample>,
    /// Interpolation degree in time of a read field (0 ..= 3, the scene's `waveform_degree`);
    /// unused on written fields.
    pub degree: u8,
}

impl Field {
    /// A field with window-end values only.
    pub fn new(name: &str, values: Vec<f64>) -> Self {
        Self { name: name.to_string(), values, earlier: Vec::new(), degree: 0 }
    }

    /// The values at relative time `tau` of the window (0 start, 1 end), interpolated in time
    /// over the samples as preCICE's waveforms do ([`crate::waveform`]).
    pub fn sample(&self, tau: f64) -> Result<Vec<f64>, ParticipantError> {
        if self.earlier.is_empty() {
            return Ok(self.values.clone());
        }
        let mut times: Vec<f64> = self.earlier.iter().map(|s| s.time).collect();
        times.push(1.0);
        let mut values: Vec<&[f64]> = self.earlier.iter().map(|s| s.values.as_slice()).collect();
        values.push(&self.values);
        crate::waveform::sample_at(&times, &values, self.degree, tau)
            .map_err(|e| ParticipantError::Protocol(format!("field '{}' at relative time {tau}: {e}", self.name)))
    }
}

/// A set of named fields, in the order of the participant's `reads` or `writes`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FieldSet {
    pub fields: Vec<Field>,
}

impl FieldSet {
    pub fn new() -> Self {
        Self::default()
    }
    pub fn with(mut self, name: &str, values: Vec<f64>) -> Self {
        self.fields.push(Field::new(name, values));
        self
    }
    /// Adds a written field with its substeps (relative times rising below 1) before the
    /// window-end `values`; the coupler passes them on where the exchange has `substeps = true`.
    pub fn with_substeps(mut self, name: &str, substeps: Vec<Sample>, values: Vec<f64>) -> Self {
        self.fields.push(Field { earlier: substeps, ..Field::new(name, values) });
        self
    }
    pub fn get(&self, name: &str) -> Option<&[f64]> {
        self.fields.iter().find(|f| f.name == name).map(|f| f.values.as_slice())
    }
    pub fn get_mut(&mut self, name: &str) -> Option<&mut Vec<f64>> {
        self.fields.iter_mut().find(|f| f.name == name).map(|f| &mut f.values)
    }
    /// The values of `name` at relative time `tau` of the window, interpolated in time
    /// ([`Field::sample`]); an error names a missing field.
    pub fn sample(&self, name: &str, tau: f64) -> Result<Vec<f64>, ParticipantError> {
        self.fields
            .iter()
            .find(|f| f.name == name)
            .ok_or_else(|| ParticipantError::Protocol(format!("field '{name}' missing from the message")))?
            .sample(tau)
    }
    /// The values of `name`, or an error naming the missing field.
    pub fn require(&self, name: &str) -> Result<&[f64], ParticipantError> {
        self.get(name).ok_or_else(|| ParticipantError::Protocol(format!("field '{name}' missing from the message")))
    }
}

/// Named scalar results, in a stable order: a row of the run's `series.csv` (per accepted window)
/// or entries of `summary.json` (at the end). Names carry SI units, e.g. `max_pressure_pa`.
pub type Metrics = Vec<(String, f64)>;

/// Why a participant could not go on. The serve loop reports it to the coupler, which names the
/// participant, the window and the iteration.
#[derive(Debug, thiserror::Error)]
pub enum ParticipantError {
    /// The scene or a file it names is wrong (exit code 2 when run alone).
    #[error("bad input: {0}")]
    BadInput(String),
    /// The solver failed on valid input (diverged, inverted cell, ...): say what, where, when.
    #[error("{0}")]
    Failed(String),
    /// Data from the coupler did not match what was announced.
    #[error("protocol: {0}")]
    Protocol(String),
}

/// A coupling participant. The coupler drives it window by window:
///
/// ```text
/// interface(), announced()         once, at the handshake
/// partner_announced(fields)        once, before the first window (also of a resumed run)
/// initial_data()                   once, before the first window
///   (a resumed run instead: read_snapshot(bytes), then the windows after the checkpoint)
/// per window:
///   save_checkpoint()              implicit schemes only
///   repeat: advance(window, read) -> written values
///           restore_checkpoint()   if the window is iterated again
///   accept_window(window)          the last advance stands; write outputs
///   write_snapshot()               every N windows when the scene asks for checkpoints
/// finish()                         summary values for summary.json
/// ```
pub trait Participant {
    /// Interface meshes and the fields read and written on them.
    fn interface(&self) -> InterfaceSpec;

    /// Properties of this participant's interface for its partners (see [`Announced`]).
    fn announced(&self) -> Vec<Announced> {
        Vec::new()
    }

    /// What the partners announced, mapped onto this participant's meshes (one value per
    /// vertex, named as announced); only the properties that reached it.
    fn partner_announced(&mut self, fields: &FieldSet) -> Result<(), ParticipantError> {
        let _ = fields;
        Ok(())
    }

    /// Values of (some of) the written fields before the first window, for schemes where this
    /// participant's data initialize the other side (e.g. the tube's solid sends a = 1).
    fn initial_data(&mut self) -> Result<Option<FieldSet>, ParticipantError> {
        Ok(None)
    }

    /// Remember the state at the start of the window (implicit coupling).
    fn save_checkpoint(&mut self);

    /// Go back to the state saved by the last `save_checkpoint`.
    fn restore_checkpoint(&mut self);

    /// Advance from `window.start` to `window.end()`; return the written fields (all of them,
    /// in `writes` order). A read field's `values` are its window-end values; a participant
    /// that subcycles reads [`FieldSet::sample`] at each substep's relative time, and may
    /// return its substeps with [`FieldSet::with_substeps`].
    fn advance(&mut self, window: &TimeWindow, read: &FieldSet) -> Result<FieldSet, ParticipantError>;

    /// The window converged: make the last advance final, write outputs; return this window's
    /// row of time-series values (may be empty).
    fn accept_window(&mut self, window: &TimeWindow) -> Result<Metrics, ParticipantError>;

    /// The run is over (normally or not): flush outputs and return summary values.
    fn finish(&mut self) -> Result<Metrics, ParticipantError> {
        Ok(Vec::new())
    }

    /// The accepted state at the end of the last window, as bytes (restart): everything that
    /// makes the following windows bit-identical to an uninterrupted run, output counters
    /// included. Encode with [`crate::codec::encode_snapshot`].
    fn write_snapshot(&self) -> Result<Vec<u8>, ParticipantError> {
        Err(ParticipantError::BadInput(
            "this participant does not support restart (no snapshot of its state); remove run.checkpoint_interval"
                .into(),
        ))
    }

    /// Replaces the state by one that `write_snapshot` wrote (after the handshake, before the
    /// first window of a resumed run). A blob of the wrong kind or shape is an error, never a panic.
    fn read_snapshot(&mut self, bytes: &[u8]) -> Result<(), ParticipantError> {
        let _ = bytes;
        Err(ParticipantError::BadInput("this participant does not support restart (it cannot read a snapshot)".into()))
    }
}

/// Where an output file that could not be written (a full disk) belongs: the window whose
/// accepted state it holds, or the end of the run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum OutputMoment {
    /// The state at the start, before the first window.
    Start,
    /// The state accepted at the end of this window.
    Window(TimeWindow),
    /// The final state, when the run ends.
    End { time: f64 },
}

/// The error of an output file a participant could not write during a run: which state it held
/// (`moment`), the file and the reason (`error`, which names the file and whether the temporary
/// file was removed), and what is lost and what is kept (`kept` earlier snapshots, listed in
/// `collection`). The run stops; the coupler keeps its logs of the completed windows.
pub fn output_failure(
    moment: OutputMoment,
    error: &dyn std::fmt::Display,
    kept: usize,
    collection: &std::path::Path,
) -> ParticipantError {
    let what = match moment {
        OutputMoment::Start => "the initial state (t = 0 s)".to_string(),
        OutputMoment::Window(w) => format!("window {} (its end, t = {:.6} s)", w.index + 1, w.end()),
        OutputMoment::End { time } => format!("the final state (t = {time:.6} s)"),
    };
    let lost = match moment {
        OutputMoment::End { .. } => "this snapshot".to_string(),
        _ => "this snapshot and the windows after it (the run stops)".to_string(),
    };
    ParticipantError::Failed(format!(
        "cannot write the output of {what}: {error}; lost: {lost}; kept: the {kept} earlier snapshot(s) listed in {} \
         and the coupler's logs of the completed windows",
        collection.display()
    ))
}

/// A snapshot that does not decode, as a participant error naming who could not read it.
pub fn snapshot_error(who: &str, e: crate::codec::SnapshotError) -> ParticipantError {
    ParticipantError::BadInput(format!("{who}: snapshot: {e}"))
}

#[cfg(test)]
mod tests {
    use super::TimeWindow;

    #[test]
    fn the_grid_covers_the_run_and_shortens_only_the_last_window() {
        let w: Vec<TimeWindow> = TimeWindow::grid(1.0, 0.3).collect();
        assert_eq!(w.len(), 4);
        assert!(w[..3].iter().all(|w| w.size == 0.3 && w.iteration == 1));
        // 1.0 - 0.9 in floating point: the last window ends at the run's end to round-off
        assert!((w[3].end() - 1.0).abs() < 1e-15 && w[3].size < 0.3, "{:?}", w[3]);
        // 100 windows of 0.01: 1.0 / 0.01 is 100.00000000000001 and adds no 101st window
        assert_eq!(TimeWindow::grid(1.0, 0.01).count(), 100);
        // a run shorter than one window still has one
        assert_eq!(TimeWindow::grid(0.005, 0.01).map(|w| w.size).collect::<Vec<_>>(), [0.005]);
    }
}
