//! Passing on resin that overfills a cell in a substep, and taking resin that a cell lost
//! beyond what it had (suction at the front, e.g. when the cavity grows), so the fill stays in
//! [0, 1] and the resin volume is conserved exactly. An excess goes first to the neighbours that
//! lie downstream of the cell's inflow (weighted by face area times the cosine between the flow
//! direction and the face normal), then breadth-first to the nearest cells with room; a deficit
//! is taken breadth-first from the nearest cells with resin (the front retreats).

use std::collections::VecDeque;

use crate::mesh::{dot, Geometry, Neighbour, Topology, Vec3};

/// Moves resin out of cells with `resin > room_total` (= pore volume). `hole` cells take none.
/// `face_flux` (out of each face's owner) gives the flow direction. Returns the volume that
/// found no room anywhere (the caller decides where it goes).
pub fn spill(
    topo: &Topology,
    g: &Geometry,
    pore_volume: &[f64],
    hole: &[bool],
    face_flux: &[f64],
    candidates: &[usize],
    resin: &mut [f64],
) -> f64 {
    let mut lost = 0.0;
    for &c in candidates {
        let excess = resin[c] - pore_volume[c];
        if excess <= 0.0 {
            continue;
        }
        resin[c] = pore_volume[c];
        let mut left = to_downstream(topo, g, pore_volume, hole, face_flux, c, excess, resin);
        if left > 0.0 {
            left = to_nearest(topo, pore_volume, hole, c, left, resin);
        }
        lost += left;
    }
    lost
}

/// The flow direction through cell c: the sum of inflows times their inward normals.
fn flow_direction(topo: &Topology, g: &Geometry, face_flux: &[f64], c: usize) -> Vec3 {
    let mut d = [0.0; 3];
    for &f in &topo.cell_faces[c] {
        let out_of_c = if topo.faces[f].owner == c { face_flux[f] } else { -face_flux[f] };
        if out_of_c < 0.0 {
            let n = outward(topo, g, f, c);
            d = [0, 1, 2].map(|k| d[k] - out_of_c * n[k]);
        }
    }
    d
}

fn outward(topo: &Topology, g: &Geometry, f: usize, c: usize) -> Vec3 {
    let n = g.normal[f];
    if topo.faces[f].owner == c {
        n
    } else {
        [-n[0], -n[1], -n[2]]
    }
}

fn other_cell(topo: &Topology, f: usize, c: usize) -> Option<usize> {
    match topo.faces[f].neighbour {
        Neighbour::Cell(n) => Some(if topo.faces[f].owner == c { n } else { topo.faces[f].owner }),
        Neighbour::Boundary(_) => None,
    }
}

#[allow(clippy::too_many_arguments)]
fn to_downstream(
    topo: &Topology,
    g: &Geometry,
    pore_volume: &[f64],
    hole: &[bool],
    face_flux: &[f64],
    c: usize,
    mut excess: f64,
    resin: &mut [f64],
) -> f64 {
    let dir = flow_direction(topo, g, face_flux, c);
    // Up to two rounds: a neighbour that fills passes its share back to the others.
    for _ in 0..2 {
        let weights: Vec<(usize, f64)> = topo.cell_faces[c]
            .iter()
            .filter_map(|&f| {
                let nb = other_cell(topo, f, c)?;
                if hole[nb] || resin[nb] >= pore_volume[nb] {
                    return None;
                }
                let w = g.area[f] * dot(dir, outward(topo, g, f, c)).max(0.0);
                Some((nb, w))
            })
            .collect();
        let total: f64 = weights.iter().map(|w| w.1).sum();
        if total <= 0.0 {
            return excess;
        }
        let mut given = 0.0;
        for (nb, w) in weights {
            let share = (excess * w / total).min(pore_volume[nb] - resin[nb]);
            resin[nb] += share;
            given += share;
        }
        excess -= given;
        if excess <= 0.0 {
            return 0.0;
        }
    }
    excess
}

/// Cells with negative resin take the deficit from the nearest cells with resin.
pub fn drain(topo: &Topology, hole: &[bool], candidates: &[usize], resin: &mut [f64]) {
    for &c in candidates {
        let mut deficit = -resin[c];
        if deficit <= 0.0 {
            continue;
        }
        resin[c] = 0.0;
        let mut seen = vec![false; topo.cell_count()];
        let mut queue = VecDeque::from([c]);
        seen[c] = true;
        while let Some(x) = queue.pop_front() {
            if x != c && resin[x] > 0.0 {
                let take = deficit.min(resin[x]);
                resin[x] -= take;
                deficit -= take;
                if deficit <= 0.0 {
                    break;
                }
            }
            for &f in &topo.cell_faces[x] {
                if let Some(nb) = other_cell(topo, f, x) {
                    if !seen[nb] && !hole[nb] {
                        seen[nb] = true;
                        queue.push_back(nb);
                    }
                }
            }
        }
        // Nothing left anywhere: keep the books exact.
        resin[c] -= deficit.max(0.0);
    }
}

fn to_nearest(
    topo: &Topology,
    pore_volume: &[f64],
    hole: &[bool],
    c: usize,
    mut excess: f64,
    resin: &mut [f64],
) -> f64 {
    let mut seen = vec![false; topo.cell_count()];
    let mut queue = VecDeque::from([c]);
    seen[c] = true;
    while let Some(x) = queue.pop_front() {
        if x != c && !hole[x] {
            let room = pore_volume[x] - resin[x];
            if room > 0.0 {
                let share = excess.min(room);
                resin[x] += share;
                excess -= share;
                if excess <= 0.0 {
                    return 0.0;
                }
            }
        }
        for &f in &topo.cell_faces[x] {
            if let Some(nb) = other_cell(topo, f, x) {
                if !seen[nb] && !hole[nb] {
                    seen[nb] = true;
                    queue.push_back(nb);
                }
            }
        }
    }
    excess
}
