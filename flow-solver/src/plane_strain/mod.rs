//! The fabric as a plane-strain poro-elastic solid on the flow's moving mesh (2D), updated
//! Lagrangian in increments: each substep starts from the accepted configuration and stress.
//!
//! Discretisation: the cells are the flow's cells. Strain, stress, FVF and fibre orientation
//! live in the cells (2 x 2 Gauss points each); the unknowns are the node positions, and
//! quasi-static equilibrium div(sigma_eff - (p - p_ref) I) = 0 is the balance of the cells'
//! tractions on the control volume of each node (`element.rs`). The pore pressure acts through
//! the exact derivative of each cell's volume, so the pressure's work on the solid is the pore
//! volume change the flow sees, and the forces the solid puts on its supports sum to zero
//! (to the Newton tolerance). Solved together with the pressures by Newton (`monolithic.rs`).
//!
//! Supports: the mould wall (top) moves with the stroke and slides (no tangential traction);
//! the interface (bottom) takes the partner's displacement, both components (`bonded`) or the
//! normal one (`sliding`); each end (left, right) is a sliding wall (normal displacement zero,
//! e.g. a symmetry plane or the mould's end) or free (no total traction: a drained or open
//! face).

pub mod element;
pub mod monolithic;
pub mod tensor;

use std::sync::atomic::{AtomicBool, Ordering};

use faer::sparse::Triplet;
use serde::{Deserialize, Serialize};

use crate::law::{CompactionLaw, SVK_LIMIT_STRETCH};
use crate::mesh::{Topology, Vec3};
use element::{Corners, GaussPoint};

/// An end of the layer (left or right).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EndSupport {
    /// Normal displacement zero, tangential traction free.
    Sliding,
    /// Traction free.
    Free,
}

/// The interface side.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InterfaceSupport {
    /// Both displacement components from the partner.
    Bonded,
    /// The normal (y) component from the partner; tangential traction free.
    Sliding,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Supports {
    pub left: EndSupport,
    pub right: EndSupport,
    pub interface: InterfaceSupport,
}

/// The accepted state of the solid beyond the node positions: 4 Gauss points per cell.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct FabricState {
    pub points: Vec<GaussPoint>,
}

impl FabricState {
    /// Unloaded at the initial FVF.
    pub fn initial(cells: usize, fvf0: f64) -> FabricState {
        FabricState { points: vec![GaussPoint { stress: [0.0; 3], fvf: fvf0 }; 4 * cells] }
    }
}

/// The solid of one substep: the increment from `start` (nodes and state at the start).
pub struct Increment<'a> {
    pub topo: &'a Topology,
    pub law: &'a CompactionLaw,
    pub fvf0: f64,
    pub width: f64,
    pub supports: Supports,
    pub initial: &'a [Vec3],
    pub start: &'a [Vec3],
    pub start_state: &'a FabricState,
    pub time: f64,
}

/// The solid at the end of the substep.
pub struct Solution {
    pub nodes: Vec<Vec3>,
    pub state: FabricState,
    /// Rotation of each cell over the increment (rad).
    pub rotation: Vec<f64>,
    /// Largest effective stress component (Pa).
    pub stress_level: f64,
    pub newton_iterations: usize,
}

/// Once per run (process): the warning that a St. Venant-Kirchhoff cell passed its limit.
static LIMIT_WARNED: AtomicBool = AtomicBool::new(false);

pub(crate) struct Assembly {
    pub(crate) residual: Vec<f64>,
    pub(crate) triplets: Vec<Triplet<usize, usize, f64>>,
    pub(crate) points: Vec<GaussPoint>,
    pub(crate) rotation: Vec<f64>,
    /// Largest nodal force entry of a cell (N).
    pub(crate) force_level: f64,
    /// Largest stiffness entry of a cell (N/m).
    pub(crate) stiffness_level: f64,
    /// (stretch, cell) of the smallest principal stretch.
    pub(crate) min_stretch: (f64, usize),
}

pub(crate) fn corners(topo: &Topology, nodes: &[Vec3], c: usize) -> [[f64; 2]; 4] {
    let n = topo.cell_nodes(c);
    [0, 1, 2, 3].map(|a| [nodes[n[a]][0], nodes[n[a]][1]])
}

impl Increment<'_> {
    /// Prescribed values per degree of freedom (x, y per node) for a mould travel `travel` (m,
    /// downwards) and interface displacements `interface` (per interface vertex).
    pub fn prescribed(&self, travel: f64, interface: &[Vec3]) -> Vec<Option<f64>> {
        let t = self.topo;
        let mut fixed = vec![None; 2 * t.node_count()];
        for j in 0..=t.ny {
            for i in 0..=t.nx {
                let n = t.node(i, j, 0);
                let x0 = self.initial[n];
                if (i == 0 && self.supports.left == EndSupport::Sliding)
                    || (i == t.nx && self.supports.right == EndSupport::Sliding)
                {
                    fixed[2 * n] = Some(x0[0]);
                }
                if j == t.ny {
                    fixed[2 * n + 1] = Some(x0[1] - travel);
                }
                if j == 0 {
                    fixed[2 * n + 1] = Some(x0[1] + interface[i][1]);
                    if self.supports.interface == InterfaceSupport::Bonded {
                        fixed[2 * n] = Some(x0[0] + interface[i][0]);
                    }
                }
            }
        }
        fixed
    }

    /// A first guess: the start nodes with each column stretched evenly between its moved ends.
    pub fn guess(&self, fixed: &[Option<f64>]) -> Vec<Vec3> {
        let t = self.topo;
        let mut nodes = self.start.to_vec();
        for i in 0..=t.nx {
            let (bottom, top) = (t.node(i, 0, 0), t.node(i, t.ny, 0));
            let db = fixed[2 * bottom + 1].map_or(0.0, |y| y - self.start[bottom][1]);
            let dt = fixed[2 * top + 1].map_or(0.0, |y| y - self.start[top][1]);
            for j in 0..=t.ny {
                let n = t.node(i, j, 0);
                nodes[n][1] += db + (dt - db) * j as f64 / t.ny as f64;
            }
        }
        apply(&mut nodes, fixed);
        nodes
    }

    pub(crate) fn assemble(&self, nodes: &[Vec3], dp: &[f64]) -> Result<Assembly, (usize, f64)> {
        let t = self.topo;
        let mut a = Assembly {
            residual: vec![0.0; 2 * t.node_count()],
            triplets: Vec::with_capacity(64 * t.cell_count()),
            points: Vec::with_capacity(4 * t.cell_count()),
            rotation: Vec::with_capacity(t.cell_count()),
            force_level: 0.0,
            stiffness_level: 0.0,
            min_stretch: (f64::INFINITY, 0),
        };
        for c in 0..t.cell_count() {
            let x = Corners {
                start: corners(t, self.start, c),
                now: corners(t, nodes, c),
                initial: corners(t, self.initial, c),
            };
            let r = element::evaluate(
                self.law,
                self.fvf0,
                &x,
                &self.start_state.points[4 * c..4 * c + 4],
                dp[c],
                self.width,
            )
            .map_err(|det| (c, det))?;
            let dofs: Vec<usize> = t.cell_nodes(c).iter().flat_map(|&n| [2 * n, 2 * n + 1]).collect();
            for (p, &row) in dofs.iter().enumerate() {
                a.residual[row] += r.force[p];
                a.force_level = a.force_level.max(r.force[p].abs());
                for (q, &col) in dofs.iter().enumerate() {
                    a.stiffness_level = a.stiffness_level.max(r.stiffness[p][q].abs());
                    a.triplets.push(Triplet::new(row, col, r.stiffness[p][q]));
                }
            }
            a.points.extend_from_slice(&r.points);
            a.rotation.push(r.rotation);
            if r.min_stretch < a.min_stretch.0 {
                a.min_stretch = (r.min_stretch, c);
            }
        }
        Ok(a)
    }

    pub(crate) fn warn_past_limit(&self, (stretch, cell): (f64, usize)) {
        if matches!(self.law, CompactionLaw::StVenantKirchhoff(_))
            && stretch < SVK_LIMIT_STRETCH
            && !LIMIT_WARNED.swap(true, Ordering::Relaxed)
        {
            tracing::warn!(
                "St. Venant-Kirchhoff fabric: cell (i, j, k) = {:?} is compressed to a stretch of {stretch:.4} at t = {} s, past \
                 the confined compression limit 1/sqrt(3) = 0.5774 where its stress falls with further compression",
                self.topo.cell_ijk(cell),
                self.time
            );
        }
    }
}

fn apply(nodes: &mut [Vec3], fixed: &[Option<f64>]) {
    for (d, f) in fixed.iter().enumerate() {
        if let Some(v) = f {
            nodes[d / 2][d % 2] = *v;
        }
    }
}

/// The force each node's support exerts on the fabric (x, y; N, per `width`): the cells'
/// nodal forces in an accepted state; zero at free nodes up to the Newton tolerance.
pub fn support_forces(topo: &Topology, nodes: &[Vec3], state: &FabricState, dp: &[f64], width: f64) -> Vec<[f64; 2]> {
    let mut out = vec![[0.0; 2]; topo.node_count()];
    for c in 0..topo.cell_count() {
        let f = element::force_of(&corners(topo, nodes, c), &state.points[4 * c..4 * c + 4], dp[c], width);
        for (a, &n) in topo.cell_nodes(c).iter().enumerate() {
            out[n][0] += f[2 * a];
            out[n][1] += f[2 * a + 1];
        }
    }
    out
}
