//! Errors of the flow solver library.

use protocol::config::ConfigError;
use protocol::ParticipantError;

#[derive(Debug, thiserror::Error)]
pub enum FlowError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error(
        "cell (i, j, k) = {cell:?} collapses at t = {time} s: volume {volume:e} m^3 is not above its fibre volume \
         {fibre_volume:e} m^3 (FVF would reach 1 or the cell inverts); {squeeze}"
    )]
    CellInverted { cell: [usize; 3], time: f64, volume: f64, fibre_volume: f64, squeeze: Squeeze },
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
}

/// What squeezed a collapsing cell: the mould wall coming down, the interface coming up, or a
/// pore pressure that lags behind the rest of its column, so that the message can say what to
/// change.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Squeeze {
    /// Thickness of the cell's column now (m).
    pub height: f64,
    /// Thickness of the cell's column before the stroke (m).
    pub initial_height: f64,
    /// How far the mould wall has come down (m).
    pub stroke: f64,
    /// How far the interface has moved towards the mould wall (m; negative: away from it).
    pub interface_rise: f64,
    /// The cell's pore pressure and the highest in its column of cells (Pa above the
    /// reference pressure).
    pub pore_pressure: f64,
    pub column_max_pressure: f64,
}

/// Why a cell's fibres ran out of room.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SqueezeCause {
    /// The interface moved into the fabric by a tenth of the stroke or more.
    CoreBulge,
    /// Terzaghi per column: every layer carries the same total stress, so a layer whose pore
    /// pressure lags behind its column's (by more than a tenth) carries the difference on its
    /// fibres alone.
    LaggingLayer,
    /// The column is thicker than the stroke leaves it (by a tenth of the stroke or more: the
    /// interface gave way), yet the cell collapses: the columns under its corners moved
    /// unevenly, the interface bending under it.
    BentInterface,
    /// None of these: the stroke (or a prescribed interface motion) is more than the fabric takes.
    Stroke,
}

impl Squeeze {
    pub fn cause(&self) -> SqueezeCause {
        let lag = self.column_max_pressure - self.pore_pressure;
        if self.interface_rise > 0.1 * self.stroke.max(0.0) {
            SqueezeCause::CoreBulge
        } else if self.column_max_pressure > 0.0 && lag > 0.1 * self.column_max_pressure {
            SqueezeCause::LaggingLayer
        } else if self.height - (self.initial_height - self.stroke) > 0.1 * self.stroke.max(0.0) {
            SqueezeCause::BentInterface
        } else {
            SqueezeCause::Stroke
        }
    }
}

const LOWER_THE_INJECTION: &str = "lower the injection rate (inlet.superficial_velocity or inlet.flow_rate), inject at a \
     limited pressure (inlet.pressure), or use a fabric law that stiffens towards full packing (fabric.law kind = \"tabulated\")";

impl std::fmt::Display for Squeeze {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "its column is {:.4} mm thick, the mould wall has come down {:.4} mm and the interface has moved {:.4} mm towards it, \
             the cell's pore pressure is {:.4} bar (the highest in its column {:.4} bar, both above the reference); ",
            1e3 * self.height,
            1e3 * self.stroke,
            1e3 * self.interface_rise,
            1e-5 * self.pore_pressure,
            1e-5 * self.column_max_pressure
        )?;
        match self.cause() {
            SqueezeCause::CoreBulge => write!(
                f,
                "the core bulges into the fabric here, pushed away elsewhere by more resin pressure than it carries: \
                 stiffen the core, or {LOWER_THE_INJECTION}"
            ),
            SqueezeCause::LaggingLayer => write!(
                f,
                "the layer's pore pressure lags behind the rest of its column (the flow front crosses it), so its fibres \
                 carry the column's resin pressure alone, more than the fabric takes: {LOWER_THE_INJECTION}"
            ),
            SqueezeCause::BentInterface => write!(
                f,
                "its column is thicker than the stroke leaves it, yet the cell collapses: the interface bends under the \
                 cell, the columns under its corners moving unevenly under resin pressure: stiffen the core, or \
                 {LOWER_THE_INJECTION}"
            ),
            SqueezeCause::Stroke => f.write_str("reduce the stroke (mould.stroke) or use a stiffer fabric law (fabric.law)"),
        }
    }
}

impl FlowError {
    /// Errors caused by the scene (exit code 2 when run alone).
    pub fn is_bad_input(&self) -> bool {
        match self {
            FlowError::Config(_) | FlowError::FabricInverted { .. } => true,
            // What the injection's pressure or the partner did is the run's outcome, not the
            // scene's mistake.
            FlowError::CellInverted { squeeze, .. } => squeeze.cause() == SqueezeCause::Stroke,
            _ => false,
        }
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

#[cfg(test)]
mod tests {
    use super::*;

    fn squeeze(interface_rise: f64, pore_pressure: f64, column_max_pressure: f64) -> Squeeze {
        Squeeze {
            height: 1.5e-3,
            initial_height: 4.0e-3,
            stroke: 2.0e-3,
            interface_rise,
            pore_pressure,
            column_max_pressure,
        }
    }

    #[test]
    fn the_cause_names_what_squeezed_the_cell() {
        // The interface came up by more than a tenth of the 2 mm stroke.
        assert_eq!(squeeze(0.3e-3, 5.0e5, 5.0e5).cause(), SqueezeCause::CoreBulge);
        // A dry cell (0 Pa) beside 11.7 bar in its column (the K = 1e-12 member of the extreme matrix).
        assert_eq!(squeeze(-0.16e-3, 0.0, 11.7e5).cause(), SqueezeCause::LaggingLayer);
        // A uniform column: the stroke did it; the only cause that is the scene's mistake.
        assert_eq!(squeeze(0.0, 5.0e5, 5.2e5).cause(), SqueezeCause::Stroke);
        assert_eq!(squeeze(0.0, 0.0, 0.0).cause(), SqueezeCause::Stroke);
        // A uniform column 3.4 mm thick after the 2 mm stroke of a 4 mm fabric, the interface
        // 1.4 mm down (the K = 1e-12 member since 2026-12-17): not the stroke's doing.
        let bent = Squeeze { height: 3.4e-3, interface_rise: -1.4e-3, ..squeeze(-1.4e-3, 51.2e5, 51.2e5) };
        assert_eq!(bent.cause(), SqueezeCause::BentInterface);
        let inverted =
            |s| FlowError::CellInverted { cell: [1, 2, 0], time: 5.6, volume: 1.0, fibre_volume: 1.0, squeeze: s };
        assert!(inverted(squeeze(0.0, 0.0, 0.0)).is_bad_input());
        assert!(!inverted(squeeze(-0.16e-3, 0.0, 11.7e5)).is_bad_input());
        let msg = inverted(squeeze(-0.16e-3, 0.0, 11.7e5)).to_string();
        assert!(msg.contains("11.7000 bar") && msg.contains("inlet.pressure"), "{msg}");
    }
}
