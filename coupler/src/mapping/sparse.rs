//! A compressed-sparse-row operator: built once per mapping, applied to every exchanged field.

use super::MappingError;

/// Row-major sparse matrix (CSR). Row `i` holds the weights of output vertex `i`; the columns are
/// input vertices. Columns within a row are sorted and unique; exact zeros are not stored.
#[derive(Debug, Clone, PartialEq)]
pub struct SparseOperator {
    rows: usize,
    cols: usize,
    row_ptr: Vec<usize>,
    col_idx: Vec<usize>,
    weights: Vec<f64>,
}

impl SparseOperator {
    /// The n x n identity.
    pub fn identity(n: usize) -> Self {
        Self { rows: n, cols: n, row_ptr: (0..=n).collect(), col_idx: (0..n).collect(), weights: vec![1.0; n] }
    }

    pub fn rows(&self) -> usize {
        self.rows
    }

    pub fn cols(&self) -> usize {
        self.cols
    }

    /// Number of stored entries.
    pub fn nnz(&self) -> usize {
        self.weights.len()
    }

    /// The column indices and weights of row `i` (sorted by column). Panics if `i >= rows()`.
    pub fn row(&self, i: usize) -> (&[usize], &[f64]) {
        let span = self.row_ptr[i]..self.row_ptr[i + 1];
        (&self.col_idx[span.clone()], &self.weights[span])
    }

    /// Entry (i, j), zero where nothing is stored. Panics if `i >= rows()`.
    pub fn get(&self, i: usize, j: usize) -> f64 {
        let (cols, weights) = self.row(i);
        cols.binary_search(&j).map_or(0.0, |k| weights[k])
    }

    /// The transpose, entry by entry (no arithmetic on the weights).
    pub fn transpose(&self) -> Self {
        let mut counts = vec![0usize; self.cols + 1];
        for &j in &self.col_idx {
            counts[j + 1] += 1;
        }
        for j in 0..self.cols {
            counts[j + 1] += counts[j];
        }
        let row_ptr = counts.clone();
        let mut next = counts;
        let mut col_idx = vec![0; self.nnz()];
        let mut weights = vec![0.0; self.nnz()];
        // Visiting rows in order keeps the columns of every transposed row sorted.
        for i in 0..self.rows {
            let (cols, ws) = self.row(i);
            for (&j, &w) in cols.iter().zip(ws) {
                col_idx[next[j]] = i;
                weights[next[j]] = w;
                next[j] += 1;
            }
        }
        Self { rows: self.cols, cols: self.rows, row_ptr, col_idx, weights }
    }

    /// `output = A input` for vertex-major fields with `components` values per vertex.
    /// `output` is overwritten, not accumulated into.
    pub fn apply(&self, input: &[f64], components: usize, output: &mut [f64]) -> Result<(), MappingError> {
        if components == 0 {
            return Err(MappingError::ZeroComponents);
        }
        check_length("input", input.len(), self.cols, components)?;
        check_length("output", output.len(), self.rows, components)?;
        for (i, out) in output.chunks_exact_mut(components).enumerate() {
            out.fill(0.0);
            let (cols, ws) = self.row(i);
            for (&j, &w) in cols.iter().zip(ws) {
                let values = &input[j * components..(j + 1) * components];
                for (o, v) in out.iter_mut().zip(values) {
                    *o += w * v;
                }
            }
        }
        Ok(())
    }
}

fn check_length(which: &'static str, len: usize, vertices: usize, components: usize) -> Result<(), MappingError> {
    let expected = vertices * components;
    if len == expected {
        Ok(())
    } else {
        Err(MappingError::FieldLength { which, len, expected, vertices, components })
    }
}

/// Builds a `SparseOperator` row by row.
pub(crate) struct SparseBuilder {
    cols: usize,
    row_ptr: Vec<usize>,
    col_idx: Vec<usize>,
    weights: Vec<f64>,
}

impl SparseBuilder {
    pub(crate) fn new(cols: usize, expected_rows: usize) -> Self {
        let mut row_ptr = Vec::with_capacity(expected_rows + 1);
        row_ptr.push(0);
        Self { cols, row_ptr, col_idx: Vec::new(), weights: Vec::new() }
    }

    /// Appends one row; repeated columns are summed, exact zeros dropped.
    pub(crate) fn push_row(&mut self, entries: &mut [(usize, f64)]) {
        entries.sort_unstable_by_key(|&(j, _)| j);
        let start = self.col_idx.len();
        for &(j, w) in entries.iter() {
            debug_assert!(j < self.cols, "column {j} out of range {}", self.cols);
            if self.col_idx.len() > start && self.col_idx.last() == Some(&j) {
                if let Some(last) = self.weights.last_mut() {
                    *last += w;
                }
            } else {
                self.col_idx.push(j);
                self.weights.push(w);
            }
        }
        self.drop_zeros_from(start);
        self.row_ptr.push(self.col_idx.len());
    }

    fn drop_zeros_from(&mut self, start: usize) {
        let mut kept = start;
        for k in start..self.col_idx.len() {
            if self.weights[k] != 0.0 {
                self.col_idx[kept] = self.col_idx[k];
                self.weights[kept] = self.weights[k];
                kept += 1;
            }
        }
        self.col_idx.truncate(kept);
        self.weights.truncate(kept);
    }

    pub(crate) fn finish(self) -> SparseOperator {
        SparseOperator {
            rows: self.row_ptr.len() - 1,
            cols: self.cols,
            row_ptr: self.row_ptr,
            col_idx: self.col_idx,
            weights: self.weights,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn example() -> SparseOperator {
        // [[0.5, 0, 0.5], [0, 1, 0]] with a duplicate and a zero to merge/drop.
        let mut b = SparseBuilder::new(3, 2);
        b.push_row(&mut [(2, 0.25), (0, 0.5), (2, 0.25), (1, 0.0)]);
        b.push_row(&mut [(1, 1.0)]);
        b.finish()
    }

    #[test]
    fn builder_merges_duplicates_and_drops_zeros() {
        let a = example();
        assert_eq!(a.row(0), (&[0usize, 2][..], &[0.5, 0.5][..]));
        assert_eq!(a.nnz(), 3);
    }

    #[test]
    fn apply_two_components_matches_hand_product() {
        let a = example();
        let input = [1.0, 10.0, 2.0, 20.0, 3.0, 30.0];
        let mut out = [f64::NAN; 4];
        a.apply(&input, 2, &mut out).expect("sizes match");
        // Row 0: 0.5 * v0 + 0.5 * v2; row 1: v1.
        assert_eq!(out, [2.0, 20.0, 2.0, 20.0]);
    }

    #[test]
    fn transpose_moves_every_entry() {
        let a = example();
        let t = a.transpose();
        assert_eq!((t.rows(), t.cols()), (3, 2));
        for i in 0..2 {
            for j in 0..3 {
                assert_eq!(a.get(i, j), t.get(j, i));
            }
        }
        assert_eq!(t.transpose(), a);
    }

    #[test]
    fn apply_rejects_wrong_lengths() {
        let a = example();
        let mut out = [0.0; 2];
        let err = a.apply(&[1.0; 4], 1, &mut out).expect_err("input too long");
        assert_eq!(err, MappingError::FieldLength { which: "input", len: 4, expected: 3, vertices: 3, components: 1 });
        assert_eq!(a.apply(&[], 0, &mut []), Err(MappingError::ZeroComponents));
    }
}
