//! Structured meshes of a box [0, L] x [0, H] (x [0, W]): quad8 in 2D, hex20 in 3D, with named
//! node sets on the faces: left/right (x), bottom/top (y), front/back (z).

use std::collections::BTreeMap;

use crate::mesh::Mesh;
use crate::shape::ElementKind;

/// Size and subdivision of a box mesh.
#[derive(Debug, Clone, PartialEq)]
pub struct BoxSpec {
    pub kind: ElementKind,
    /// Edge lengths (m): x, y, z (z ignored in 2D).
    pub size: [f64; 3],
    /// Cells per direction (z ignored in 2D).
    pub cells: [usize; 3],
    /// Height of the bottom cell row over the top one (>1: finer toward the top, the interface).
    pub grading: f64,
}

/// Cell boundaries along y: a geometric progression with first/last cell height = `grading`.
fn graded_positions(height: f64, cells: usize, grading: f64) -> Vec<f64> {
    let ratio = if cells > 1 { (1.0 / grading).powf(1.0 / (cells as f64 - 1.0)) } else { 1.0 };
    let widths: Vec<f64> = (0..cells).map(|j| ratio.powi(j as i32)).collect();
    let total: f64 = widths.iter().sum();
    let mut y = vec![0.0];
    for w in &widths {
        y.push(y.last().copied().unwrap_or(0.0) + height * w / total);
    }
    y[cells] = height;
    y
}

/// Node positions along one direction on the doubled grid (cell boundaries and mid-points).
fn doubled(bounds: &[f64]) -> Vec<f64> {
    let mut p = Vec::with_capacity(2 * bounds.len() - 1);
    for w in bounds.windows(2) {
        p.push(w[0]);
        p.push(0.5 * (w[0] + w[1]));
    }
    p.push(bounds[bounds.len() - 1]);
    p
}

fn uniform(length: f64, cells: usize) -> Vec<f64> {
    (0..=cells).map(|i| length * i as f64 / cells as f64).collect()
}

/// Builds the mesh. Serendipity elements have no face or cell centre nodes, so a node of the
/// doubled grid exists where at most one of its indices is odd.
pub fn box_mesh(spec: &BoxSpec) -> Mesh {
    let dim = spec.kind.dim();
    let cells = if dim == 2 { [spec.cells[0], spec.cells[1], 0] } else { spec.cells };
    let axes = [
        doubled(&uniform(spec.size[0], cells[0])),
        doubled(&graded_positions(spec.size[1], cells[1], spec.grading)),
        if dim == 3 { doubled(&uniform(spec.size[2], cells[2])) } else { vec![0.0] },
    ];
    let len = [axes[0].len(), axes[1].len(), axes[2].len()];
    let mut index = vec![usize::MAX; len[0] * len[1] * len[2]];
    let grid = |i: usize, j: usize, k: usize| (k * len[1] + j) * len[0] + i;
    let mut coords = Vec::new();
    let mut grid_of_node = Vec::new();
    for k in 0..len[2] {
        for j in 0..len[1] {
            for i in 0..len[0] {
                if (i % 2) + (j % 2) + (k % 2) <= 1 {
                    index[grid(i, j, k)] = coords.len();
                    coords.push([axes[0][i], axes[1][j], axes[2][k]]);
                    grid_of_node.push([i, j, k]);
                }
            }
        }
    }
    let mut connectivity = Vec::new();
    for kc in 0..cells[2].max(1) {
        for jc in 0..cells[1] {
            for ic in 0..cells[0] {
                for a in 0..spec.kind.node_count() {
                    let xi = spec.kind.node_xi(a);
                    let at = |c: usize, base: usize| (2 * base as i64 + 1 + xi[c] as i64) as usize;
                    let k = if dim == 3 { at(2, kc) } else { 0 };
                    connectivity.push(index[grid(at(0, ic), at(1, jc), k)]);
                }
            }
        }
    }
    let last = [len[0] - 1, len[1] - 1, len[2] - 1];
    let mut faces: Vec<(&str, usize, usize)> =
        vec![("left", 0, 0), ("right", 0, last[0]), ("bottom", 1, 0), ("top", 1, last[1])];
    if dim == 3 {
        faces.push(("front", 2, 0));
        faces.push(("back", 2, last[2]));
    }
    let mut node_sets = BTreeMap::new();
    for (name, axis, at) in faces {
        let nodes = (0..coords.len()).filter(|&n| grid_of_node[n][axis] == at).collect();
        node_sets.insert(name.to_string(), nodes);
    }
    Mesh { kind: spec.kind, coords, connectivity, node_sets, element_ids: Vec::new() }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_and_volume() {
        let m = box_mesh(&BoxSpec { kind: ElementKind::Quad8, size: [2.0, 1.0, 0.0], cells: [4, 3, 0], grading: 2.0 });
        // (2nx+1)(2ny+1) - nx ny nodes for quad8.
        assert_eq!(m.node_count(), 9 * 7 - 12);
        assert_eq!(m.element_count(), 12);
        assert_eq!(m.node_set("top").map(|s| s.len()), Ok(9));
        m.validate().expect("valid");
        let y = graded_positions(1.0, 3, 2.0);
        assert!(((y[1] - y[0]) / (y[3] - y[2]) - 2.0).abs() < 1e-12);

        let h = box_mesh(&BoxSpec { kind: ElementKind::Hex20, size: [1.0, 1.0, 1.0], cells: [2, 2, 2], grading: 1.0 });
        assert_eq!(h.element_count(), 8);
        // Corners 27, edge mid-nodes 3 * 2 * 3 * 3 = 54.
        assert_eq!(h.node_count(), 81);
        h.validate().expect("valid");
        assert_eq!(h.surface("back").map(|s| s.len()), Ok(4));
    }
}
