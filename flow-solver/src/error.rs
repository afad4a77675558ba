//! Errors of the flow solver library.

use protocol::config::ConfigError;
use protocol::ParticipantError;

#[derive(Debug, thiserror::Error)]
pub enum FlowError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error(
        "cell (i, j, k) = {cell:?} collapses at t = {time} s: volume {volume:e} m^3 is not above its fibre volume \
         {fibre_volume:e} m^3 (FVF would reach 1 or the cell inverts); reduce the stroke or the interface displacement"
    )]
    CellInverted { cell: [usize; 3], time: f64, volume: f64, fibre_volume: f64 },
    #[error(
        "the fabric inverts in cell (i, j, k) = {cell:?} at t = {time} s (a Gauss point's Jacobian determinant is {det:e}): \
         the prescribed stroke or interface displacement folds the plane-strain fabric; reduce them or refine the mesh"
    )]
    FabricInverted { cell: [usize; 3], time: f64, det: f64 },
    #[error(
        "at t = {time} s the resin region containing cell (i, j, k) = {cell:?} is full and has no pressure reference \
         (no front, outlet or pressure inlet): a closed, full mould cannot take more resin"
    )]
    NoPressureReference { cell: [usize; 3], time: f64 },
    #[error("pressure solve failed at t = {time} s: {reason}")]
    Solve { time: f64, reason: String },
    #[error("time stepping stalled at t = {time} s: {reason}")]
    Stalled { time: f64, reason: String },
    #[error("interface data: {0}")]
    Interface(String),
    #[error("output: {0}")]
    Output(String),
}

impl FlowError {
    /// Errors caused by the scene (exit code 2 when run alone).
    pub fn is_bad_input(&self) -> bool {
        matches!(self, FlowError::Config(_) | FlowError::CellInverted { .. } | FlowError::FabricInverted { .. })
    }
}

impl From<FlowError> for ParticipantError {
    fn from(e: FlowError) -> Self {
        match e {
            FlowError::Interface(m) => ParticipantError::Protocol(m),
            e if e.is_bad_input() => ParticipantError::BadInput(e.to_string()),
            e => ParticipantError::Failed(e.to_string()),
        }
    }
}
