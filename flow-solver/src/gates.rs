//! Gates and vents: where resin enters and air (and resin) leaves, by physical group of the
//! surface mesh or, on the box, by side. The single `inlet` / `outlet` of a simple scene are
//! the one-gate, one-vent case.
//!
//! A group names boundary faces of the layered mesh by its dimension:
//! - a point on a 3D surface (a node column): the mould faces of the elements around its
//!   node, wherever the node lies (a port in the mould wall). A symmetry plane through the
//!   port then cuts it into the model's share of the whole part's port (the quarter model's
//!   corner element against the full part's four), which side faces cannot do: the flow's
//!   symmetry planes are walls, and a side-face port on them would inject along the planes;
//! - a point of a 2D polyline (a line across the width) or a line on a 3D surface: the side
//!   faces along the part's boundary where the group lies on it (the strip's end, an edge
//!   gate), else the mould faces of the elements that touch it (a runner along the line);
//! - an area (a group of surface elements): the mould faces of its elements.

use std::collections::BTreeSet;

use crate::layered::{Across, LayeredMesh};
use crate::mesh::{Neighbour, Topology};
use crate::setup::{InletDrive, Side};
use crate::surface::Surface;

/// Where a gate or vent lies.
#[derive(Debug, Clone, PartialEq)]
pub enum Place {
    /// A side of the box.
    Side(Side),
    /// Faces of the layered mesh (indices into its faces, ascending).
    Faces(Vec<usize>),
}

impl Place {
    /// Does face `f` of `topo` belong to this place?
    fn holds(&self, topo: &Topology, f: usize) -> bool {
        match self {
            Place::Side(side) => topo.faces[f].neighbour == Neighbour::Boundary(*side),
            Place::Faces(faces) => faces.binary_search(&f).is_ok(),
        }
    }
}

/// A gate: a volume rate (shared by face area), a superficial velocity or a pressure, between
/// its opening and closing times.
#[derive(Debug, Clone, PartialEq)]
pub struct Gate {
    /// The key it came from, e.g. `gates[1]` or `inlet`.
    pub key: String,
    pub place: Place,
    pub drive: InletDrive,
    pub open: f64,
    /// Closing time (s), infinite if it never closes.
    pub close: f64,
}

/// A vent holds a pressure until its closing time or, if asked, until resin reaches it.
#[derive(Debug, Clone, PartialEq)]
pub struct Vent {
    pub key: String,
    pub place: Place,
    pub pressure: f64,
    pub close: f64,
    pub close_on_arrival: bool,
}

/// Is `t` at or after `event` (the substeps land on events, up to round-off)?
pub fn reached(t: f64, event: f64) -> bool {
    t >= event - 1e-12 * event.abs().max(1.0)
}

impl Gate {
    /// Open for a substep starting at `t`.
    pub fn is_open(&self, t: f64) -> bool {
        reached(t, self.open) && !reached(t, self.close)
    }
}

impl Vent {
    /// Open for a substep starting at `t`; `arrival`: when resin reached it (negative: not yet).
    pub fn is_open(&self, t: f64, arrival: f64) -> bool {
        let arrived = self.close_on_arrival && arrival >= 0.0;
        !(reached(t, self.close) || arrived)
    }
}

/// What a boundary face is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Patch {
    Wall,
    Gate(usize),
    Vent(usize),
}

/// Which gates and vents are open during one substep, and each gate's face area.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Openings {
    pub gate: Vec<bool>,
    pub vent: Vec<bool>,
    pub gate_area: Vec<f64>,
}

/// The patch of every face of `topo` (inner faces: `Wall`, unused).
pub fn patches(topo: &Topology, gates: &[Gate], vents: &[Vent]) -> Vec<Patch> {
    (0..topo.faces.len())
        .map(|f| {
            if !matches!(topo.faces[f].neighbour, Neighbour::Boundary(_)) {
                return Patch::Wall;
            }
            if let Some(g) = gates.iter().position(|g| g.place.holds(topo, f)) {
                return Patch::Gate(g);
            }
            vents.iter().position(|v| v.place.holds(topo, f)).map_or(Patch::Wall, Patch::Vent)
        })
        .collect()
}

/// The faces of a layered mesh that the surface group `name` names (module docs); None if
/// the surface has no such group. May be empty: the group touches no node of the elements.
pub fn group_faces(surface: &Surface, mesh: &LayeredMesh, name: &str) -> Option<Vec<usize>> {
    let group = surface.groups.get(name)?;
    let nodes: BTreeSet<usize> = group.nodes.iter().copied().collect();
    let segments: BTreeSet<[usize; 2]> = group.segments.iter().flat_map(|&[a, b]| [[a, b], [b, a]]).collect();
    let area = group.dim + 1 == surface.dim;
    let on_edge = |[a, b]: [usize; 2]| {
        if surface.dim == 2 {
            nodes.contains(&a)
        } else {
            group.dim == 1 && segments.contains(&[a, b])
        }
    };
    let port = group.dim == 0 && surface.dim == 3;
    let side: Vec<usize> = if area || port {
        Vec::new()
    } else {
        (0..mesh.faces.len())
            .filter(|&f| matches!(mesh.faces[f].across, Across::Side { edge } if on_edge(mesh.edges[edge])))
            .collect()
    };
    if !side.is_empty() {
        return Some(side);
    }
    let elements: BTreeSet<usize> = if area {
        group.elements.iter().copied().collect()
    } else {
        // the elements that touch the point, or that hold a segment of the line
        (0..surface.elements.len())
            .filter(|&e| {
                let el = &surface.elements[e];
                if group.dim == 1 && surface.dim == 3 {
                    (0..el.len()).any(|k| segments.contains(&[el[k], el[(k + 1) % el.len()]]))
                } else {
                    el.iter().any(|v| nodes.contains(v))
                }
            })
            .collect()
    };
    Some(
        (0..mesh.faces.len())
            .filter(|&f| {
                mesh.faces[f].across == Across::Top && elements.contains(&mesh.element_of_cell[mesh.faces[f].owner])
            })
            .collect(),
    )
}

/// The box side called `name`.
pub fn box_side(name: &str) -> Option<Side> {
    Some(match name {
        "left" => Side::Left,
        "right" => Side::Right,
        "bottom" => Side::Bottom,
        "top" => Side::Top,
        "front" => Side::Front,
        "back" => Side::Back,
        _ => return None,
    })
}
