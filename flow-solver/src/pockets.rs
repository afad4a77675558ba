//! Air pockets: connected groups of cells that are not full of resin. Air is taken as inviscid
//! (its viscosity is 1e-4 of the resin's), so each pocket has one pressure: the vent pressure if
//! it touches an open vent, else (ideal gas, isothermal) its air content p V over its air volume.

use crate::mesh::{Neighbour, Topology};
use crate::setup::AirModel;

/// The pockets at one instant.
#[derive(Debug, Clone)]
pub struct Pockets {
    /// Pocket of each cell, `NONE` for full cells and hole cells.
    pub of_cell: Vec<usize>,
    pub cells: Vec<Vec<usize>>,
    pub vented: Vec<bool>,
    pub pressure: Vec<f64>,
}

pub const NONE: usize = usize::MAX;

impl Pockets {
    /// Groups the cells with `open[c]` into face-connected pockets and sets their pressures.
    /// `vent(f)`: the pressure of the open vent boundary face `f` is in, None for other faces.
    /// `air_volume` and `air_content` (p V, Pa m^3) are per cell.
    pub fn find(
        topo: &Topology,
        open: &[bool],
        vent: &dyn Fn(usize) -> Option<f64>,
        air: &AirModel,
        air_volume: &[f64],
        air_content: &[f64],
    ) -> Pockets {
        let n = topo.cell_count();
        let mut of_cell = vec![NONE; n];
        let mut cells = Vec::new();
        let mut vented = Vec::new();
        let mut vent_pressure = Vec::new();
        let mut stack = Vec::new();
        for seed in 0..n {
            if !open[seed] || of_cell[seed] != NONE {
                continue;
            }
            let id = cells.len();
            let mut members = Vec::new();
            let mut touches_vent: Option<f64> = None;
            of_cell[seed] = id;
            stack.push(seed);
            while let Some(c) = stack.pop() {
                members.push(c);
                for &f in &topo.cell_faces[c] {
                    let face = &topo.faces[f];
                    match face.neighbour {
                        Neighbour::Boundary(_) => touches_vent = touches_vent.or(vent(f)),
                        Neighbour::Cell(nb) => {
                            let other = if face.owner == c { nb } else { face.owner };
                            if open[other] && of_cell[other] == NONE {
                                of_cell[other] = id;
                                stack.push(other);
                            }
                        }
                    }
                }
            }
            cells.push(members);
            vented.push(touches_vent.is_some());
            vent_pressure.push(touches_vent.unwrap_or(f64::NAN));
        }
        let pressure = cells
            .iter()
            .zip(&vent_pressure)
            .map(|(members, &vent)| match *air {
                AirModel::Passive { pressure } => pressure,
                AirModel::IdealGas { .. } if !vent.is_nan() => vent,
                AirModel::IdealGas { .. } => {
                    let v: f64 = members.iter().map(|&c| air_volume[c]).sum();
                    let content: f64 = members.iter().map(|&c| air_content[c]).sum();
                    content / v
                }
            })
            .collect();
        Pockets { of_cell, cells, vented, pressure }
    }

    /// Ideal gas after a step: each closed pocket keeps its content, spread over its new air
    /// volumes at one pressure; vented pockets are at the vent pressure. Cells that filled during
    /// the step hand their air to the rest of their pocket.
    pub fn redistribute(&self, air_volume: &[f64], air_content: &mut [f64]) {
        for (k, members) in self.cells.iter().enumerate() {
            let v: f64 = members.iter().map(|&c| air_volume[c]).sum();
            let p = if self.vented[k] {
                self.pressure[k]
            } else {
                let content: f64 = members.iter().map(|&c| air_content[c]).sum();
                if v > 0.0 {
                    content / v
                } else {
                    continue;
                }
            };
            for &c in members {
                air_content[c] = p * air_volume[c];
            }
        }
    }
}

/// A dry spot: an air pocket that no open vent reaches, followed from the time it was cut off
/// (ideal-gas air).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DrySpot {
    /// When it lost its last path to an open vent (s).
    pub trapped_at: f64,
    /// Its air volume (m^3) and pressure (Pa) when cut off.
    pub trapped_volume: f64,
    pub trapped_pressure: f64,
    /// Its cells, centroid (air-volume weighted, m), air volume (m^3) and pressure (Pa) when
    /// last seen (a pocket that filled up keeps its last values).
    pub cells: Vec<usize>,
    pub centroid: [f64; 3],
    pub volume: f64,
    pub pressure: f64,
}

impl Pockets {
    /// Follows the dry spots to the pockets at `time`: a closed pocket that shares a cell with
    /// a dry spot is that spot (the first of several it split into; the others are new spots
    /// with the same trapping time), any other closed pocket a new one. `centre`: the cell
    /// centres; `air_volume` per cell.
    pub fn track(&self, spots: &mut Vec<DrySpot>, time: f64, centre: &[[f64; 3]], air_volume: &[f64]) {
        let mut claimed = vec![false; spots.len()];
        for (k, members) in self.cells.iter().enumerate() {
            let volume: f64 = members.iter().map(|&c| air_volume[c]).sum();
            if self.vented[k] || volume <= 0.0 {
                continue;
            }
            let mut centroid = [0.0; 3];
            for &c in members {
                for d in 0..3 {
                    centroid[d] += centre[c][d] * air_volume[c] / volume;
                }
            }
            let now = |trapped_at: f64, trapped_volume: f64, trapped_pressure: f64| DrySpot {
                trapped_at,
                trapped_volume,
                trapped_pressure,
                cells: members.clone(),
                centroid,
                volume,
                pressure: self.pressure[k],
            };
            match spots.iter().position(|s| s.cells.iter().any(|&c| self.of_cell[c] == k)) {
                Some(i) if !claimed[i] => {
                    claimed[i] = true;
                    let s = &spots[i];
                    spots[i] = now(s.trapped_at, s.trapped_volume, s.trapped_pressure);
                }
                Some(i) => {
                    let s = &spots[i];
                    spots.push(now(s.trapped_at, volume, self.pressure[k]));
                    claimed.push(true);
                }
                None => {
                    spots.push(now(time, volume, self.pressure[k]));
                    claimed.push(true);
                }
            }
        }
    }
}
