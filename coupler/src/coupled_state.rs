//! What a coupled run knows between two windows (checkpoints), and where its wall time went.

use crate::acceleration::AccelerationState;

/// What the scheme knows between two windows: with the participants' snapshots, everything a
/// resumed run needs to go on exactly as the uninterrupted one. The convergence monitor has
/// nothing to save: its only memory (the first residual) is reset at every window start.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SchemeState {
    /// Windows accepted so far: the index of the next window.
    pub windows: u64,
    /// End time of the last accepted window, s.
    pub time: f64,
    /// Per route (scene order): its data name and the accepted values that start the next
    /// window, on the sender's mesh.
    pub values: Vec<(String, Vec<f64>)>,
    /// Per route (scene order): the accepted values that started the last window (the linear
    /// extrapolation's second point; empty before a window was accepted).
    pub window_start: Vec<Vec<f64>>,
    pub acceleration: AccelerationState,
    pub total_iterations: u64,
    pub max_iterations: u32,
    pub timings: Timings,
}

/// Where the wall time went (s).
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Timings {
    /// Applying the mappings.
    pub mapping_s: f64,
    /// Acceleration steps (including the end-of-window column update).
    pub acceleration_s: f64,
    /// Convergence measurement and the convergence log.
    pub convergence_s: f64,
    /// Waiting for replies beyond the participants' own compute time: transport and scheduling.
    pub exchange_s: f64,
    /// Accepting windows: the participants' window ends (their output and series rows) and
    /// the round trips to them.
    #[serde(default)]
    pub window_end_s: f64,
    /// The coupler's own output at each accepted window (logs, series, checkpoints).
    #[serde(default)]
    pub output_s: f64,
    /// Each participant's own compute time in `advance`, in scheme order.
    pub participant_compute_s: Vec<f64>,
}
