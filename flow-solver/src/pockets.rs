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
    /// Whether its pressure is held: it touches an open vent, or has no air of its own.
    pub vented: Vec<bool>,
    pub pressure: Vec<f64>,
}

pub const NONE: usize = usize::MAX;

/// A filled cell's saturation deficit up to which it holds no air of its own (it does not link
/// pockets): 1e-3. A cell that has filled is full again above 1 - 1e-6 (step.rs's refill
/// tolerance), but on the 3D demonstrator, where the core gives way under a point gate, filled
/// cells dipped to 1 - 3e-5 .. 1 - 2.2e-4 for a substep (2026-12-25, beside a vent at 14.25 s):
/// the split's linearised pore change against the moved mesh's volumes, not air coming back.
/// Counted as open air cells they linked a one-cell pocket that the front had cut off at
/// 14.24 s to the vent again, and its air left through cells that held none. (Keeping such
/// cells full instead, a refill tolerance of 1e-3, took the same dry spot away but stalled the
/// study's r0.7071 level at 14.23 s: the coupling iterations did not converge.)
pub const AIR_LINK_DEFICIT: f64 = 1e-3;

/// The share of the initial pressure below which a closed pocket's air content counts as none.
pub const AIR_FREE_PRESSURE: f64 = 1e-6;

/// Whether an open cell passes air between its neighbours: not a cell that has filled
/// (`filled`) and lacks less than [`AIR_LINK_DEFICIT`] of its pore volume.
pub fn links_air(filled: bool, resin: f64, pore: f64) -> bool {
    !filled || resin < (1.0 - AIR_LINK_DEFICIT) * pore
}

impl Pockets {
    /// Groups the cells with `open[c]` into face-connected pockets and sets their pressures.
    /// Air passes only through the open cells with `links[c]`: the others (filled cells a
    /// little below saturation again, see [`links_air`]) join a pocket of a neighbour without
    /// joining two, or form their own when no neighbour is in one.
    /// `vent(f)`: the pressure of the open vent boundary face `f` is in, None for other faces.
    /// `air_volume` and `air_content` (p V, Pa m^3) are per cell.
    pub fn find(
        topo: &Topology,
        open: &[bool],
        links: &[bool],
        vent: &dyn Fn(usize) -> Option<f64>,
        air: &AirModel,
        air_volume: &[f64],
        air_content: &[f64],
    ) -> Pockets {
        let n = topo.cell_count();
        let mut of_cell = vec![NONE; n];
        let mut cells: Vec<Vec<usize>> = Vec::new();
        // per pocket: the pressure of an open vent it touches, and whether it has no air of its own
        let mut touches_vent: Vec<Option<f64>> = Vec::new();
        let mut air_free = Vec::new();
        let mut stack = Vec::new();
        let vent_of = |c: usize| {
            topo.cell_faces[c].iter().find_map(|&f| match topo.faces[f].neighbour {
                Neighbour::Boundary(_) => vent(f),
                Neighbour::Cell(_) => None,
            })
        };
        let neighbours = |c: usize| {
            topo.cell_faces[c].iter().filter_map(move |&f| match topo.faces[f].neighbour {
                Neighbour::Cell(nb) => Some(if topo.faces[f].owner == c { nb } else { topo.faces[f].owner }),
                Neighbour::Boundary(_) => None,
            })
        };
        let linking = |c: usize| open[c] && links[c];
        // the linking cells seed first; then a cell that does not link joins the pocket of a
        // neighbour (without joining two), or seeds its own when no neighbour is in one
        for seed in (0..n).filter(|&c| linking(c)).chain((0..n).filter(|&c| open[c] && !links[c])) {
            if of_cell[seed] != NONE {
                continue;
            }
            if !links[seed] {
                if let Some(k) = neighbours(seed).map(|nb| of_cell[nb]).find(|&k| k != NONE) {
                    of_cell[seed] = k;
                    cells[k].push(seed);
                    touches_vent[k] = touches_vent[k].or(vent_of(seed));
                    continue;
                }
            }
            let id = cells.len();
            let mut members = Vec::new();
            let mut touches: Option<f64> = None;
            of_cell[seed] = id;
            stack.push(seed);
            while let Some(c) = stack.pop() {
                members.push(c);
                touches = touches.or(vent_of(c));
                for nb in neighbours(c) {
                    if linking(nb) && of_cell[nb] == NONE {
                        of_cell[nb] = id;
                        stack.push(nb);
                    }
                }
            }
            // No air of its own: seeded by a cell that does not link (no linking cell beside
            // it), or an air content that would give it less than AIR_FREE_PRESSURE of the
            // initial pressure (cells that filled, spilled to exactly full with no air left, and
            // opened again).
            let v: f64 = members.iter().map(|&c| air_volume[c]).sum();
            let content: f64 = members.iter().map(|&c| air_content[c]).sum();
            air_free.push(!links[seed] || content <= AIR_FREE_PRESSURE * air.initial_pressure() * v);
            cells.push(members);
            touches_vent.push(touches);
        }
        // A pocket without air of its own is no dry spot: it is held at the air's initial
        // pressure, as the vented pocket such cells belonged to before.
        let held: Vec<Option<f64>> =
            touches_vent.iter().zip(&air_free).map(|(&t, &free)| t.or(free.then(|| air.initial_pressure()))).collect();
        let vented: Vec<bool> = held.iter().map(Option::is_some).collect();
        let vent_pressure: Vec<f64> = held.iter().map(|h| h.unwrap_or(f64::NAN)).collect();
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

#[cfg(test)]
mod tests {
    use super::*;

    const P0: f64 = 1.0e5;

    /// A row of four cells (2D, 4 x 1); the boundary faces of the last are an open vent at P0.
    fn row() -> (Topology, Vec<bool>) {
        let topo = Topology::new(2, 4, 1, 1);
        let mut at_vent = vec![false; topo.faces.len()];
        for &f in &topo.cell_faces[3] {
            if let Neighbour::Boundary(_) = topo.faces[f].neighbour {
                at_vent[f] = true;
            }
        }
        (topo, at_vent)
    }

    fn find(topo: &Topology, at_vent: &[bool], open: &[bool], links: &[bool], content: &[f64]) -> Pockets {
        let vent = |f: usize| at_vent[f].then_some(P0);
        let air = AirModel::IdealGas { initial_pressure: P0 };
        Pockets::find(topo, open, links, &vent, &air, &[1.0e-9; 4], content)
    }

    #[test]
    fn a_filled_cell_a_little_below_saturation_does_not_vent_a_trapped_pocket() {
        let (topo, at_vent) = row();
        // cell 0: air cut off by cell 1, a filled cell that opened again by a small deficit
        // (no air of its own); cells 2 and 3 reach the vent
        let open = [true, true, true, true];
        let content = [P0 * 1.0e-9, 0.0, P0 * 1.0e-9, P0 * 1.0e-9];
        let pockets = find(&topo, &at_vent, &open, &[true, false, true, true], &content);
        let k = pockets.of_cell[0];
        assert!(!pockets.vented[k], "the trapped pocket stays closed");
        assert_eq!(pockets.cells[k], [0, 1], "the refilled cell joins the first neighbour's pocket");
        assert!(pockets.vented[pockets.of_cell[2]]);
        // as an air cell (the rule before) it linked the pocket to the vent
        let linked = find(&topo, &at_vent, &open, &[true; 4], &content);
        assert!(linked.vented[linked.of_cell[0]] && linked.cells.len() == 1);
        // a deficit of at least AIR_LINK_DEFICIT links again
        assert!(!links_air(true, 1.0 - 0.5 * AIR_LINK_DEFICIT, 1.0));
        assert!(links_air(true, 1.0 - 2.0 * AIR_LINK_DEFICIT, 1.0) && links_air(false, 1.0, 1.0));
    }

    #[test]
    fn a_closed_pocket_without_air_is_held_at_the_initial_pressure_and_is_no_dry_spot() {
        let (topo, at_vent) = row();
        // cell 1 alone between full cells, with no air content left (it spilled to exactly full)
        let open = [false, true, false, true];
        let pockets = find(&topo, &at_vent, &open, &[true; 4], &[0.0, 0.0, 0.0, P0 * 1.0e-9]);
        let k = pockets.of_cell[1];
        assert!(pockets.vented[k] && pockets.pressure[k] == P0, "held at {}", pockets.pressure[k]);
        let mut spots = Vec::new();
        pockets.track(&mut spots, 1.0, &[[0.0; 3]; 4], &[1.0e-9; 4]);
        assert!(spots.is_empty(), "{spots:?}");
        // with air it is a dry spot at p = content / volume
        let pockets = find(&topo, &at_vent, &open, &[true; 4], &[0.0, 2.0 * P0 * 1.0e-9, 0.0, P0 * 1.0e-9]);
        let k = pockets.of_cell[1];
        assert!(!pockets.vented[k] && (pockets.pressure[k] - 2.0 * P0).abs() < 1e-6 * P0);
        pockets.track(&mut spots, 1.0, &[[0.0; 3]; 4], &[1.0e-9; 4]);
        assert_eq!(spots.len(), 1);
    }
}
