//! `numerics.pressure_solver = "multigrid"`: the rigid fabric's pressure system solved by
//! conjugate gradients (faer's) preconditioned by one smoothed-aggregation V-cycle
//! (multigrid.rs), on the symmetrically scaled matrix S A S with S = diag(A)^-1/2. The scaling
//! gives every coupled row (conductances, some 1e-12 m^3/(s Pa), over cells of any size) a unit
//! diagonal, so the stopping criterion weighs every row alike.
//! The stopping rule is relative to the residual of a reference guess, exact on the identity
//! rows and, on the coupled ones, the mean of the known pressures: its residual is what drives
//! the flow (the gates' rates, the differences of the known pressures), not the ambient
//! pressure. The iterations start from the last substep's pressure when that is closer.
//!
//! The known pressures' identity rows have no couplings (the matrix is symmetric, so no coupled
//! row names them either): they are solved apart, and the iterations and the hierarchy see only
//! the coupled rows, the full cells. Early in a fill, when most advances happen, that is a small
//! part of the mesh.
//!
//! From substep to substep the matrix changes in the rows of the cells that filled. The
//! hierarchy is kept and only its finest matrix takes the new rows (multigrid.rs
//! `replace_finest`), until a solve takes REBUILD_GROWTH times the iterations of the first
//! solve on a fresh hierarchy: building it costs several solves.

use std::sync::Mutex;

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::matrix_free::conjugate_gradient::{conjugate_gradient, conjugate_gradient_scratch};
use faer::sparse::{SparseColMat, SymbolicSparseColMat};
use faer::{MatMut, MatRef, Par};

use crate::multigrid::Multigrid;

/// The iterations stop when the scaled residual is this fraction of the initial guess's:
/// ||S (b - A x)|| <= RELATIVE_RESIDUAL ||S (b - A x0)||. The error this leaves, relative to
/// the initial guess's, is at most cond(S A S) times it (tests/plate.rs derives the bound on
/// the coarse plate and measures it against the direct solve).
pub const RELATIVE_RESIDUAL: f64 = 1e-12;
/// More iterations than this mean the preconditioner failed: the caller factorizes instead.
const MAX_ITERATIONS: usize = 200;
/// A kept hierarchy is rebuilt when a solve takes this many times the iterations of the first
/// solve after its build (plus one, for the counts of a few iterations).
const REBUILD_GROWTH: f64 = 1.5;

/// Marks a row that is not in the coupled system.
const NOT_COUPLED: usize = usize::MAX;

/// The pattern of the whole matrix, the scaled coupled rows' matrix of the last values, its
/// hierarchy and the iterations' workspace.
pub struct MultigridSolver {
    /// Both triangles of the whole matrix (every cell), columns sorted.
    whole: SymbolicSparseColMat<usize>,
    /// For each entry of `whole`, its entry in the upper triangle.
    source: Vec<usize>,
    /// The upper triangle's diagonal entries.
    upper_diagonal: Vec<usize>,
    scale: Vec<f64>,
    /// Each row's place among the coupled rows (NOT_COUPLED for a known pressure's row).
    place: Vec<usize>,
    /// The whole matrix's row of each coupled one, in order.
    coupled: Vec<usize>,
    /// The hierarchy of the coupled rows' scaled matrix (none before the first values, or
    /// when every row is a known pressure).
    hierarchy: Option<Multigrid>,
    /// Behind a lock so that a solved system solves more right-hand sides through `&self`.
    work: Mutex<Iteration>,
    builds: usize,
}

/// The conjugate gradients' vectors and workspace, kept from solve to solve.
struct Iteration {
    workspace: MemBuffer,
    workspace_bytes: usize,
    /// The coupled rows' scaled right-hand side and iterate.
    scaled_rhs: Vec<f64>,
    iterate: Vec<f64>,
    /// The last pressure's coupled rows, scaled: a candidate first iterate.
    guess: Vec<f64>,
    /// The last pressure solved for (every row, unscaled; empty before the first): the next guess.
    last: Vec<f64>,
    /// Iterations of the first pressure solve on the current hierarchy, and of the last one.
    fresh_iterations: Option<usize>,
    last_iterations: usize,
}

/// The 2-norm of b - A x (A whole and symmetric: row i is column i).
fn residual_norm(a: &SparseColMat<usize, f64>, x: &[f64], b: &[f64]) -> f64 {
    let (col_ptr, row_idx, val) = (a.col_ptr(), a.row_idx(), a.val());
    (0..a.ncols())
        .map(|i| b[i] - (col_ptr[i]..col_ptr[i + 1]).map(|k| val[k] * x[row_idx[k]]).sum::<f64>())
        .map(|r| r * r)
        .sum::<f64>()
        .sqrt()
}

impl MultigridSolver {
    /// For the upper triangle `upper` (rows sorted in each column).
    pub fn new(upper: &SymbolicSparseColMat<usize>) -> Result<MultigridSolver, String> {
        let n = upper.ncols();
        let (col_ptr, row_idx) = (upper.col_ptr(), upper.row_idx());
        let mut count = vec![0usize; n];
        let mut upper_diagonal = vec![usize::MAX; n];
        for c in 0..n {
            for k in col_ptr[c]..col_ptr[c + 1] {
                let r = row_idx[k];
                count[c] += 1;
                if r == c {
                    upper_diagonal[c] = k;
                } else {
                    count[r] += 1;
                }
            }
        }
        if let Some(c) = upper_diagonal.iter().position(|&k| k == usize::MAX) {
            return Err(format!("the pressure pattern has no diagonal entry in row {c}"));
        }
        let mut full_ptr = vec![0usize; n + 1];
        for c in 0..n {
            full_ptr[c + 1] = full_ptr[c] + count[c];
        }
        let mut next = full_ptr[..n].to_vec();
        let nnz = full_ptr[n];
        let (mut full_rows, mut source) = (vec![0usize; nnz], vec![0usize; nnz]);
        // Column c's upper entries arrive first (rows <= c, ascending), then its lower ones from
        // the later columns (rows > c, ascending): every column comes out sorted.
        for c in 0..n {
            for k in col_ptr[c]..col_ptr[c + 1] {
                let r = row_idx[k];
                for (col, row) in [(c, r), (r, c)].into_iter().take(if r == c { 1 } else { 2 }) {
                    full_rows[next[col]] = row;
                    source[next[col]] = k;
                    next[col] += 1;
                }
            }
        }
        Ok(MultigridSolver {
            whole: SymbolicSparseColMat::new_checked(n, n, full_ptr, None, full_rows),
            source,
            upper_diagonal,
            scale: vec![1.0; n],
            place: vec![NOT_COUPLED; n],
            coupled: Vec::new(),
            hierarchy: None,
            work: Mutex::new(Iteration {
                workspace: MemBuffer::new(StackReq::EMPTY),
                workspace_bytes: 0,
                scaled_rhs: Vec::new(),
                iterate: Vec::new(),
                guess: Vec::new(),
                last: Vec::new(),
                fresh_iterations: None,
                last_iterations: 0,
            }),
            builds: 0,
        })
    }

    /// Takes the upper-triangle `values`: their coupled rows into the kept hierarchy's finest
    /// level while its solves stay within REBUILD_GROWTH of their fresh count (and `rebuild`
    /// is false), else into a new hierarchy.
    pub fn update(&mut self, values: &[f64], rebuild: bool) -> Result<(), String> {
        for (s, &k) in self.scale.iter_mut().zip(&self.upper_diagonal) {
            if values[k] <= 0.0 {
                return Err(format!("pressure matrix diagonal {} is not positive", values[k]));
            }
            *s = 1.0 / values[k].sqrt();
        }
        let previous = self.renumber(values);
        let matrix = self.coupled_matrix(values);
        let work = self.work.get_mut().unwrap_or_else(|poisoned| poisoned.into_inner());
        if matrix.nrows() == 0 {
            // every row a known pressure: nothing to iterate on
            self.hierarchy = None;
            return Ok(());
        }
        let slow = work
            .fresh_iterations
            .is_some_and(|fresh| work.last_iterations as f64 > REBUILD_GROWTH * fresh as f64 + 1.0);
        // taken out, so that a failed build leaves none (its finest level would be numbered
        // as before the renumbering)
        let mut kept = self.hierarchy.take();
        let fresh = match (&mut kept, rebuild, slow) {
            (Some(kept), false, false) => {
                let place = &self.place;
                kept.replace_finest(matrix, |row| Some(place[previous[row]]).filter(|&p| p != NOT_COUPLED)).err()
            }
            _ => Some(matrix),
        };
        self.hierarchy = match fresh {
            None => kept,
            Some(matrix) => {
                drop(kept); // its memory back first
                let built = Multigrid::new(matrix)?;
                work.fresh_iterations = None;
                self.builds += 1;
                Some(built)
            }
        };
        let hierarchy = self.hierarchy.as_ref().expect("kept or built just above");
        let need = conjugate_gradient_scratch(hierarchy, hierarchy.matrix(), 1, Par::Seq);
        if work.workspace_bytes < need.unaligned_bytes_required() {
            work.workspace = MemBuffer::new(need);
            work.workspace_bytes = need.unaligned_bytes_required();
        }
        Ok(())
    }

    /// Numbers the coupled rows of `values` (those with a nonzero off-diagonal entry) in order;
    /// returns the rows of the numbering before.
    fn renumber(&mut self, values: &[f64]) -> Vec<usize> {
        let (col_ptr, rows) = (self.whole.col_ptr(), self.whole.row_idx());
        let mut coupled = Vec::with_capacity(self.coupled.len());
        for c in 0..self.whole.ncols() {
            let is_coupled = (col_ptr[c]..col_ptr[c + 1]).any(|k| rows[k] != c && values[self.source[k]] != 0.0);
            self.place[c] = match is_coupled {
                true => {
                    coupled.push(c);
                    coupled.len() - 1
                }
                false => NOT_COUPLED,
            };
        }
        std::mem::replace(&mut self.coupled, coupled)
    }

    /// The scaled matrix S A S of the coupled rows, its zero entries left out.
    fn coupled_matrix(&self, values: &[f64]) -> SparseColMat<usize, f64> {
        let (col_ptr, rows) = (self.whole.col_ptr(), self.whole.row_idx());
        let m = self.coupled.len();
        let entries = self.coupled.iter().map(|&c| col_ptr[c + 1] - col_ptr[c]).sum();
        let (mut ptr, mut index, mut scaled) =
            (Vec::with_capacity(m + 1), Vec::with_capacity(entries), Vec::with_capacity(entries));
        ptr.push(0);
        for &c in &self.coupled {
            for k in col_ptr[c]..col_ptr[c + 1] {
                let (r, v) = (rows[k], values[self.source[k]]);
                if self.place[r] != NOT_COUPLED && (r == c || v != 0.0) {
                    index.push(self.place[r]);
                    scaled.push(v * self.scale[r] * self.scale[c]);
                }
            }
            ptr.push(index.len());
        }
        SparseColMat::new(SymbolicSparseColMat::new_checked(m, m, ptr, None, index), scaled)
    }

    /// Hierarchies built so far.
    pub fn builds(&self) -> usize {
        self.builds
    }

    /// Solves in place (`rhs` becomes the solution) for the values of the last `update`. A
    /// `pressure` solve (the substep's, not a further right-hand side) starts from the last
    /// one's solution when that is closer than the reference guess, and is kept for the next.
    /// Returns the iterations, or an error when they did not converge.
    pub fn solve(&self, rhs: &mut [f64], pressure: bool) -> Result<usize, String> {
        let mut work = self.work.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        let Iteration { workspace, scaled_rhs, iterate, guess, last, .. } = &mut *work;
        let n = rhs.len();
        let known = || (0..n).filter(|&i| self.place[i] == NOT_COUPLED);
        let (sum, count) = known().fold((0.0, 0usize), |(s, k), i| (s + rhs[i], k + 1));
        let level = if count > 0 { sum / count as f64 } else { 0.0 };
        // the whole solution: a known pressure's row is its diagonal times the pressure, a
        // coupled one scaled back from the iterate
        let write_solution = |rhs: &mut [f64], iterate: &[f64]| {
            known().for_each(|i| rhs[i] *= self.scale[i] * self.scale[i]);
            self.coupled.iter().zip(iterate).for_each(|(&i, &y)| rhs[i] = self.scale[i] * y);
        };
        let Some(hierarchy) = &self.hierarchy else {
            if !self.coupled.is_empty() {
                return Err("the multigrid solver has no values yet".into());
            }
            write_solution(rhs, &[]);
            return Ok(0);
        };
        let m = self.coupled.len();
        scaled_rhs.clear();
        scaled_rhs.extend(self.coupled.iter().map(|&i| self.scale[i] * rhs[i]));
        // the reference guess: the mean known pressure
        iterate.clear();
        iterate.extend(self.coupled.iter().map(|&i| level / self.scale[i]));
        let matrix = hierarchy.matrix();
        let reference = residual_norm(matrix, iterate, scaled_rhs);
        if reference == 0.0 {
            // exact already (a uniform pressure)
            write_solution(rhs, iterate);
            return Ok(0);
        }
        if pressure && last.len() == n {
            guess.clear();
            guess.extend(self.coupled.iter().map(|&i| last[i] / self.scale[i]));
            if residual_norm(matrix, guess, scaled_rhs) <= reference {
                iterate.copy_from_slice(guess);
            }
        }
        let result = conjugate_gradient(
            MatMut::from_column_major_slice_mut(iterate, m, 1),
            hierarchy,
            matrix,
            MatRef::from_column_major_slice(scaled_rhs, m, 1),
            crate::faer_cg::params(RELATIVE_RESIDUAL * reference, MAX_ITERATIONS),
            |_| {},
            Par::Seq,
            MemStack::new(workspace),
        )
        .map_err(|e| format!("multigrid-preconditioned CG: {e:?}"))?;
        write_solution(rhs, iterate);
        if pressure {
            last.clear();
            last.extend_from_slice(rhs);
            work.last_iterations = result.iter_count;
            work.fresh_iterations.get_or_insert(result.iter_count);
        }
        Ok(result.iter_count)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An m x m grid of cells, the upper triangle of its five-point pattern (rows sorted).
    fn grid_pattern(m: usize) -> SymbolicSparseColMat<usize> {
        let (mut ptr, mut rows) = (vec![0], Vec::new());
        for c in 0..m * m {
            let (i, j) = (c / m, c % m);
            if i > 0 {
                rows.push(c - m);
            }
            if j > 0 {
                rows.push(c - 1);
            }
            rows.push(c);
            ptr.push(rows.len());
        }
        SymbolicSparseColMat::new_checked(m * m, m * m, ptr, None, rows)
    }

    /// The pressure system's values on that pattern when the cells `full` are full: unit
    /// conductances between full cells, each empty cell a known pressure (its identity row),
    /// and a full cell's face to an empty one on its diagonal alone (the known pressure goes
    /// to the right-hand side).
    fn values(m: usize, pattern: &SymbolicSparseColMat<usize>, full: &[bool]) -> Vec<f64> {
        let (ptr, rows) = (pattern.col_ptr(), pattern.row_idx());
        let mut v = vec![0.0; rows.len()];
        let neighbours = |c: usize| {
            let (i, j) = (c / m, c % m);
            [(i > 0).then(|| c - m), (j > 0).then(|| c - 1), (j + 1 < m).then(|| c + 1), (i + 1 < m).then(|| c + m)]
        };
        for c in 0..m * m {
            for k in ptr[c]..ptr[c + 1] {
                let r = rows[k];
                v[k] = match (r == c, full[c]) {
                    (true, false) => 1.0,
                    (true, true) => neighbours(c).iter().flatten().count() as f64,
                    (false, _) if full[c] && full[r] => -1.0,
                    (false, _) => 0.0,
                };
            }
        }
        v
    }

    /// || b - A x || / || b || for the symmetric matrix given by its upper triangle.
    fn relative_residual(pattern: &SymbolicSparseColMat<usize>, values: &[f64], x: &[f64], b: &[f64]) -> f64 {
        let (ptr, rows) = (pattern.col_ptr(), pattern.row_idx());
        let mut r = b.to_vec();
        for c in 0..x.len() {
            for k in ptr[c]..ptr[c + 1] {
                let row = rows[k];
                r[row] -= values[k] * x[c];
                if row != c {
                    r[c] -= values[k] * x[row];
                }
            }
        }
        let norm = |v: &[f64]| v.iter().map(|a| a * a).sum::<f64>().sqrt();
        norm(&r) / norm(b)
    }

    #[test]
    fn a_kept_hierarchy_solves_after_cells_join_and_leave_the_coupled_rows() {
        // A disc of full cells, then one moved across: rows leave the coupled system and new
        // ones join it while the hierarchy is kept (its finest prolongator renumbered). The
        // solution must solve each system: the relative residual at most the stopping rule's
        // 1e-12 times cond(S A S) (about 1e3 for a 60 x 60 grid's Laplacian), so 1e-8.
        let m = 60;
        let pattern = grid_pattern(m);
        let disc = |ci: f64, cj: f64, r: f64| -> Vec<bool> {
            (0..m * m).map(|c| ((c / m) as f64 - ci).hypot((c % m) as f64 - cj) < r).collect()
        };
        let mut solver = MultigridSolver::new(&pattern).unwrap();
        for (step, full) in [disc(30.0, 30.0, 20.0), disc(34.0, 27.0, 21.0)].iter().enumerate() {
            let a = values(m, &pattern, full);
            solver.update(&a, false).unwrap();
            let b: Vec<f64> = (0..m * m).map(|c| if full[c] { 1e-3 * ((c * 7919) % 13) as f64 } else { 1e5 }).collect();
            let mut x = b.clone();
            let iterations = solver.solve(&mut x, true).unwrap();
            let residual = relative_residual(&pattern, &a, &x, &b);
            println!(
                "step {step}: {} coupled rows, {iterations} iterations, relative residual {residual:.2e}",
                solver.coupled.len()
            );
            assert!(residual < 1e-8, "step {step}: relative residual {residual:e}");
            // The renumbered prolongator still carries the old aggregates to their cells:
            // measured 37 iterations on the kept hierarchy (13 on the fresh one), 67 when the
            // rows keep their old numbers (the aggregates land on the wrong cells).
            assert!(step == 0 || iterations < 50, "step {step}: {iterations} iterations on the kept hierarchy");
            // the known pressures come back exactly
            assert!((0..m * m).filter(|&c| !full[c]).all(|c| x[c] == 1e5), "step {step}: a known pressure moved");
        }
        assert_eq!(solver.builds(), 1, "the hierarchy was kept across the change of coupled rows");
        let (left, joined) = {
            let (a, b) = (disc(30.0, 30.0, 20.0), disc(34.0, 27.0, 21.0));
            ((0..m * m).filter(|&c| a[c] && !b[c]).count(), (0..m * m).filter(|&c| !a[c] && b[c]).count())
        };
        assert!(left > 0 && joined > 0, "rows left ({left}) and joined ({joined})");
    }
}
