//! The fabric as a poro-elastic solid through its thickness (1D per node column, y direction).
//!
//! The segments between successive nodes of a column are in series, so quasi-static
//! equilibrium d/dy (sigma_eff - p) = 0 (Terzaghi) says every segment carries the same total
//! compressive stress S: sigma(segment) + p(segment) = S, with sigma the compressive effective
//! stress of the law and p the mean pressure of the cells beside the segment. Both ends of the
//! column are prescribed (mould wall, interface). Newton on the interior node heights has a
//! tridiagonal Jacobian; eliminating the nodes leaves one equation per column, exactly:
//! sum_j h0_j stretch(S - p_j) = column length, decreasing in S, solved here by safeguarded
//! Newton. FVF follows from the cell volumes (fibre conserved).

use crate::column_laws::ColumnLaws;
use crate::error::FlowError;
use crate::law::CompactionLaw;
use crate::mesh::{norm, sub, Topology, Vec3};

/// Where the nodes of each column sit and the stress they carry.
#[derive(Default)]
pub struct Columns {
    /// Per column, ny + 1 fractions from bottom (0) to top (1), column after column in one
    /// buffer (one allocation per solve, not one per column).
    pub fractions: Vec<f64>,
    /// Per column, the total compressive stress S (Pa, relative to the pressure's datum).
    pub total_stress: Vec<f64>,
    /// Per column, the bottom end after the interface spring gave way (the given end when the
    /// interface is stiff).
    pub bottom: Vec<Vec3>,
    /// The mesh's segments (built on the first solve: a `Columns` serves one mesh).
    segments: Segments,
    /// Work space of one column: the mean pressures beside its segments.
    p: Vec<f64>,
}

/// Per column and segment (ny per column, column after column): the undeformed height and
/// the cells beside it. Fixed for a mesh; the column solve runs every Newton iteration, and
/// walking the mesh for these (index arithmetic, norms) was a third of its time.
#[derive(Default)]
struct Segments {
    h0: Vec<f64>,
    /// Cells beside segment s: `cells[start[s]..start[s + 1]]`.
    start: Vec<usize>,
    cells: Vec<usize>,
}

impl Segments {
    fn of(topo: &Topology, initial: &[Vec3]) -> Segments {
        let mut s = Segments { start: vec![0], ..Segments::default() };
        for v in 0..topo.column_count() {
            let nodes: Vec<usize> = topo.column_nodes(v).collect();
            for (j, w) in nodes.windows(2).enumerate() {
                s.h0.push(norm(sub(initial[w[1]], initial[w[0]])));
                s.cells.extend(cells_beside(topo, v, j));
                s.start.push(s.cells.len());
            }
        }
        s
    }

    /// The mean of `pressure` over the cells beside segment `s`.
    fn mean_pressure(&self, s: usize, pressure: &[f64]) -> f64 {
        let cells = &self.cells[self.start[s]..self.start[s + 1]];
        cells.iter().map(|&c| pressure[c]).sum::<f64>() / cells.len() as f64
    }
}

impl Columns {
    /// The ny + 1 node fractions of column `v`.
    pub fn column_fractions(&self, v: usize) -> &[f64] {
        let stride = self.fractions.len() / self.total_stress.len();
        &self.fractions[v * stride..(v + 1) * stride]
    }
}

/// A compliant interface under the columns (the Robin condition of DESIGN.md 3.3): the bottom
/// end given to `solve` is the spring's rest position, and the column's bottom moves away from
/// the fabric by `compliance` (m/Pa) times its total compressive stress above `datum` (Pa).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InterfaceSpring {
    pub compliance: f64,
    pub datum: f64,
}

/// Per node column, per layer j, the cells beside its segment j (each column's cells, for the
/// split's response and the pressure pattern).
pub fn node_column_cells(topo: &Topology) -> Vec<Vec<Vec<usize>>> {
    (0..topo.column_count()).map(|v| (0..topo.ny).map(|j| cells_beside(topo, v, j).collect()).collect()).collect()
}

/// Per node column, per segment, the compliance h / M (m / Pa) of the segment now.
pub fn segment_compliance(
    laws: ColumnLaws,
    fvf0: f64,
    topo: &Topology,
    initial: &[Vec3],
    nodes: &[Vec3],
) -> Vec<Vec<f64>> {
    let mut out = Vec::new();
    segment_compliance_into(laws, fvf0, topo, initial, nodes, &mut out);
    out
}

/// `segment_compliance` into `out`, reusing its rows.
pub fn segment_compliance_into(
    laws: ColumnLaws,
    fvf0: f64,
    topo: &Topology,
    initial: &[Vec3],
    nodes: &[Vec3],
    out: &mut Vec<Vec<f64>>,
) {
    let columns = topo.column_count();
    out.resize_with(columns, || Vec::with_capacity(topo.ny));
    for (v, row) in out.iter_mut().enumerate() {
        let law = laws.column(v);
        row.clear();
        let mut lower = topo.column_nodes(v);
        let Some(mut below) = lower.next() else { continue };
        for above in lower {
            let h0 = norm(sub(initial[above], initial[below]));
            let h = norm(sub(nodes[above], nodes[below]));
            row.push(h / law.tangent(fvf0 * h0 / h));
            below = above;
        }
    }
}

/// Cells beside the segment between node layers j and j + 1 of column v (an iterator: the
/// column solve walks it for every segment in every split iteration).
fn cells_beside(topo: &Topology, v: usize, j: usize) -> impl Iterator<Item = usize> + '_ {
    topo.cells_beside(v, j)
}

/// Solves every column (each by its law in `laws`) for the node positions under the cell
/// pressures `pressure` (Pa, any common datum), with the column ends `ends`; `initial` are the
/// undeformed nodes. With a `spring`, the bottom ends are the spring's rest positions and give
/// way under the stress.
/// `guess`: per column a total stress to start the column's Newton from.
#[allow(clippy::too_many_arguments)]
pub fn solve(
    laws: ColumnLaws,
    fvf0: f64,
    topo: &Topology,
    initial: &[Vec3],
    ends: &[(Vec3, Vec3)],
    pressure: &[f64],
    spring: Option<InterfaceSpring>,
    time: f64,
    guess: Option<&[f64]>,
) -> Result<Columns, FlowError> {
    let mut out = Columns::default();
    solve_into(laws, fvf0, topo, initial, ends, pressure, spring, time, guess, &mut out)?;
    Ok(out)
}

/// `solve` into `out`, its buffers reused (the columns' Newton solves every iteration).
#[allow(clippy::too_many_arguments)]
pub fn solve_into(
    laws: ColumnLaws,
    fvf0: f64,
    topo: &Topology,
    initial: &[Vec3],
    ends: &[(Vec3, Vec3)],
    pressure: &[f64],
    spring: Option<InterfaceSpring>,
    time: f64,
    guess: Option<&[f64]>,
    out: &mut Columns,
) -> Result<(), FlowError> {
    let Columns { fractions, total_stress, bottom: bottoms, segments, p } = out;
    let ny = topo.ny;
    if segments.h0.len() != topo.column_count() * ny {
        *segments = Segments::of(topo, initial);
    }
    fractions.clear();
    total_stress.clear();
    bottoms.clear();
    for (v, (bottom, top)) in ends.iter().enumerate() {
        let h0 = &segments.h0[v * ny..(v + 1) * ny];
        let law = laws.column(v);
        p.clear();
        p.extend((v * ny..(v + 1) * ny).map(|s| segments.mean_pressure(s, pressure)));
        let length = norm(sub(*top, *bottom));
        let s = column_stress(law, fvf0, h0, p, length, spring, guess.map(|g| g[v])).ok_or_else(|| FlowError::Solve {
            time,
            reason: format!(
                "fabric column {v}: no equilibrium for length {length:e} m (Newton on the column stress failed{})",
                if law.highest_stress().is_finite() { "; the law's peak stress is passed: a St. Venant-Kirchhoff column cannot be compressed below the stretch 1/sqrt(3), use fabric.solid = { kind = \"plane-strain\" }" } else { "" }
            ),
        })?;
        // Node fractions from the cumulative heights, normalised by their sum.
        let start = fractions.len();
        fractions.push(0.0);
        let mut acc = 0.0;
        for (h, pj) in h0.iter().zip(p.iter()) {
            acc += h * law.stretch(fvf0, s - pj).unwrap_or(f64::INFINITY);
            fractions.push(acc);
        }
        fractions[start..].iter_mut().for_each(|x| *x /= acc);
        total_stress.push(s);
        bottoms.push(match spring {
            // The spring shortens nothing: it moves the bottom along the column's axis.
            Some(k) => {
                let axis = sub(*top, *bottom);
                let give = k.compliance * (s - k.datum) / length;
                [0, 1, 2].map(|d| bottom[d] - give * axis[d])
            }
            None => *bottom,
        });
    }
    Ok(())
}

/// The total stress S with sum_j h0_j stretch(S - p_j) = length (+ the spring's give
/// c (S - datum)). The sum falls from +infinity (S at max p + the law's lowest stress) to 0
/// (S to infinity), with derivative -sum h_j / M_j, and the give grows with S, so the root is
/// unique; Newton steps are kept inside the bracket by bisection (or by doubling while a side
/// of it is open). Starts from `guess` when it is inside the bracket.
fn column_stress(
    law: &CompactionLaw,
    fvf0: f64,
    h0: &[f64],
    p: &[f64],
    length: f64,
    spring: Option<InterfaceSpring>,
    guess: Option<f64>,
) -> Option<f64> {
    let a = law.tangent(fvf0);
    let p_max = p.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let (c, datum) = spring.map_or((0.0, 0.0), |k| (k.compliance, k.datum));
    let residual = |s: f64| -> Option<(f64, f64)> {
        let mut r = -length - c * (s - datum);
        let mut d = -c;
        for (h, pj) in h0.iter().zip(p) {
            let stretch = law.stretch(fvf0, s - pj)?;
            r += h * stretch;
            d -= h * stretch / law.tangent(fvf0 / stretch);
        }
        Some((r, d))
    };
    let p_min = p.iter().copied().fold(f64::INFINITY, f64::min);
    let mut lo = p_max + law.lowest_stress(fvf0);
    // A law with a peak (St. Venant-Kirchhoff) has no state above it.
    let mut hi = p_min + law.highest_stress();
    // Start from the stress of the uniform stretch at the mean pressure.
    let h_total: f64 = h0.iter().sum();
    let p_mean = p.iter().zip(h0).map(|(p, h)| p * h).sum::<f64>() / h_total;
    let mut s = match guess {
        Some(g) if g > lo && g < hi && g.is_finite() => g,
        _ => law.stress(fvf0, length / h_total) + p_mean,
    };
    if s <= lo {
        s = lo + a.max(1.0);
    }
    if s >= hi {
        s = if lo.is_finite() { 0.5 * (lo + hi) } else { hi - a.max(1.0) };
    }
    for _ in 0..200 {
        let Some((r, d)) = residual(s) else {
            lo = s;
            s = if hi.is_finite() { 0.5 * (lo + hi) } else { s + a.max(1.0) };
            continue;
        };
        if r.abs() <= 1e-15 * length {
            return Some(s);
        }
        if r > 0.0 {
            lo = s;
        } else {
            hi = s;
        }
        let mut next = s - r / d;
        if !(next > lo && next < hi && next.is_finite()) {
            next = match (lo.is_finite(), hi.is_finite()) {
                (true, true) => 0.5 * (lo + hi),
                (true, false) => s + 2.0 * (s - lo).max(a),
                (false, _) => s - 2.0 * (hi - s).max(a),
            };
        }
        if (next - s).abs() <= 1e-15 * (s.abs() + a) {
            // Stalled at the bracket's end with a residual left: no root (a column squeezed
            // past a peaked law's limit).
            return (r.abs() <= 1e-9 * length).then_some(next);
        }
        s = next;
    }
    None
}

/// Compressive effective stress of the segment between nodes `lower` and `upper`.
pub fn segment_stress(
    law: &CompactionLaw,
    fvf0: f64,
    initial: &[Vec3],
    nodes: &[Vec3],
    lower: usize,
    upper: usize,
) -> f64 {
    let h0 = norm(sub(initial[upper], initial[lower]));
    let h = norm(sub(nodes[upper], nodes[lower]));
    law.stress(fvf0, h / h0)
}

/// Compressive effective stress on a bottom or top face: the mean over its nodes of the end
/// segment of their columns.
pub fn face_stress(
    laws: ColumnLaws,
    fvf0: f64,
    topo: &Topology,
    initial: &[Vec3],
    nodes: &[Vec3],
    face_nodes: &[usize],
) -> f64 {
    let sum: f64 = face_nodes
        .iter()
        .map(|&n| {
            let (v, j) = topo.node_column(n);
            let law = laws.column(v);
            if j == 0 {
                segment_stress(law, fvf0, initial, nodes, n, topo.column_node(v, 1))
            } else {
                segment_stress(law, fvf0, initial, nodes, topo.column_node(v, j - 1), n)
            }
        })
        .sum();
    sum / face_nodes.len() as f64
}
