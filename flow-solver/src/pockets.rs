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
