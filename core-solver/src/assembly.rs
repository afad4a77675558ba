//! Sparse assembly of the reduced (free-dof) stiffness matrix, upper triangle in CSC form.

use nalgebra::DMatrix;

use crate::dofs::DofMap;
use crate::mesh::Mesh;

/// Sparsity of the upper triangle (row <= column) of the free-dof matrix, CSC with sorted rows.
#[derive(Debug, Clone)]
pub struct UpperPattern {
    pub size: usize,
    pub col_ptr: Vec<usize>,
    pub row_idx: Vec<usize>,
}

impl UpperPattern {
    /// All couplings between dofs of nodes that share an element.
    pub fn new(mesh: &Mesh, dofs: &DofMap) -> Self {
        let dim = mesh.dim();
        let mut adjacent: Vec<Vec<usize>> = vec![Vec::new(); mesh.node_count()];
        for e in 0..mesh.element_count() {
            let nodes = mesh.element(e);
            for &a in nodes {
                adjacent[a].extend_from_slice(nodes);
            }
        }
        for list in &mut adjacent {
            list.sort_unstable();
            list.dedup();
        }
        let size = dofs.free_count();
        let mut col_ptr = Vec::with_capacity(size + 1);
        let mut row_idx = Vec::new();
        col_ptr.push(0);
        for (node, list) in adjacent.iter().enumerate() {
            for comp in 0..dim {
                let Some(col) = dofs.free(dim * node + comp) else { continue };
                // Free indices grow with the global dof, so rows come out sorted.
                for &m in list {
                    for c2 in 0..dim {
                        if let Some(row) = dofs.free(dim * m + c2) {
                            if row <= col {
                                row_idx.push(row);
                            }
                        }
                    }
                }
                col_ptr.push(row_idx.len());
            }
        }
        UpperPattern { size, col_ptr, row_idx }
    }

    /// Position of entry (row, col), row <= col, in the value array.
    fn position(&self, row: usize, col: usize) -> Option<usize> {
        let rows = &self.row_idx[self.col_ptr[col]..self.col_ptr[col + 1]];
        rows.binary_search(&row).ok().map(|p| self.col_ptr[col] + p)
    }

    /// Adds an element matrix: free-free entries into `values` (upper triangle only), and,
    /// when `prescribed` is given, -K_fp u_p into `rhs` (the effect of prescribed displacements).
    pub fn scatter(
        &self,
        dofs: &DofMap,
        element_dofs: &[usize],
        ke: &DMatrix<f64>,
        values: &mut [f64],
        rhs: Option<(&[f64], &mut [f64])>,
    ) {
        let free: Vec<Option<usize>> = element_dofs.iter().map(|&d| dofs.free(d)).collect();
        for (j, fj) in free.iter().enumerate() {
            let Some(col) = *fj else { continue };
            for (i, fi) in free.iter().enumerate() {
                if let Some(row) = *fi {
                    if row <= col {
                        if let Some(p) = self.position(row, col) {
                            values[p] += ke[(i, j)];
                        }
                    }
                }
            }
        }
        if let Some((up, rhs)) = rhs {
            for (i, fi) in free.iter().enumerate() {
                let Some(row) = *fi else { continue };
                for (j, fj) in free.iter().enumerate() {
                    if fj.is_none() {
                        rhs[row] -= ke[(i, j)] * up[element_dofs[j]];
                    }
                }
            }
        }
    }
}
