//! Everything that changes in time: the checkpointable state of the flow solver.

use std::sync::Arc;

use crate::mesh::{Geometry, Vec3};

/// The solver state at `time` (a checkpoint is a clone of it; a restart snapshot its encoding).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FlowState {
    pub time: f64,
    /// Shared with the substeps that do not move a node (the rigid fabric) and with checkpoints.
    pub geometry: Arc<Geometry>,
    /// Displacement of each interface vertex at `time` (global frame, m).
    pub interface_displacement: Vec<Vec3>,
    /// Its rate over the last substep (m/s).
    pub interface_velocity: Vec<Vec3>,
    /// Resin volume in each cell (m^3); the saturation is resin / pore volume.
    pub resin: Vec<f64>,
    /// Air content p V of each cell (Pa m^3), ideal-gas mode only.
    pub air_content: Vec<f64>,
    /// Cell pressure (Pa, absolute): solved in full cells, the pocket pressure elsewhere.
    pub pressure: Vec<f64>,
    /// Rate of each cell's solved pressure over the last substep (Pa/s; 0 where the pressure
    /// was not solved at both its ends): the next substep's Newton starts from the pressure it
    /// extrapolates.
    pub pressure_rate: Vec<f64>,
    /// The columns' Newton constant measured so far (a substep may stop after one step): in
    /// the state, so that a substep repeated from a checkpoint repeats bit for bit.
    pub newton_constant: crate::newton_loop::NewtonConstant,
    /// Principal permeability K1 of each cell (m^2).
    pub permeability: Vec<f64>,
    /// Angle of permeability axis 1 from x (rad), per cell.
    pub orientation: Vec<f64>,
    /// The plane-strain fabric's Gauss points (empty for the columns and the rigid fabric).
    pub fabric: crate::plane_strain::FabricState,
    /// Superficial (Darcy) velocity relative to the fabric, per cell (m/s).
    pub velocity: Vec<Vec3>,
    /// Time at which each cell became full (s), -1 while not full.
    pub fill_time: Vec<f64>,
    /// Resin that entered through the inlet (m^3).
    pub injected: f64,
    /// Resin that left through the outlet (m^3).
    pub outflow: f64,
    /// Pressure at the inlet gate (Pa, area mean over its faces).
    pub inlet_pressure: f64,
    /// When resin reached each vent (s; -1 while not yet).
    #[serde(default)]
    pub vent_arrival: Vec<f64>,
    /// Air pockets cut off from every open vent (ideal-gas air).
    #[serde(default)]
    pub dry_spots: Vec<crate::pockets::DrySpot>,
    /// Largest substep the last step's limits allowed (s).
    pub dt_hint: f64,
    /// Length of the last substep (s).
    pub last_dt: f64,
    pub substeps: u64,
    pub history: History,
}

/// Extremes and events over the run so far (for `finish()`).
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct History {
    pub max_pressure: f64,
    pub max_height: f64,
    pub max_fvf: f64,
    /// Mean fluid-domain height when the stroke ended.
    pub height_after_compaction: Option<f64>,
    /// Time at which every cell was full for the first time.
    pub fill_end_time: Option<f64>,
}
