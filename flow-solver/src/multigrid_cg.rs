//! `numerics.pressure_solver = "multigrid"`: the rigid fabric's pressure system solved by
//! conjugate gradients (faer's) preconditioned by one smoothed-aggregation V-cycle
//! (multigrid.rs), on the symmetrically scaled matrix S A S with S = diag(A)^-1/2. The scaling
//! puts the known pressures' identity rows (1, in pascals) and the coupled rows (conductances,
//! some 1e-12 m^3/(s Pa)) on one footing, so the stopping criterion weighs every row alike.
//! The stopping rule is relative to the residual of a reference guess, exact on the identity
//! rows and, on the coupled ones, the mean of the known pressures: its residual is what drives
//! the flow (the gates' rates, the differences of the known pressures), not the ambient
//! pressure. The iterations start from the last substep's pressure when that is closer.
//!
//! From substep to substep the matrix changes in the rows of the cells that filled. The
//! hierarchy is kept and only its finest matrix takes the new values (multigrid.rs
//! `refresh_finest`), until a solve takes REBUILD_GROWTH times the iterations of the first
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

/// The whole scaled matrix, its hierarchy and the iterations' workspace.
pub struct MultigridSolver {
    /// For each entry of the whole (both triangles) matrix, its entry in the upper triangle.
    source: Vec<usize>,
    /// The upper triangle's diagonal entries.
    upper_diagonal: Vec<usize>,
    scale: Vec<f64>,
    coupled: Vec<bool>,
    /// The hierarchy of the last values; before the first, the whole matrix's pattern.
    hierarchy: Result<Multigrid, SparseColMat<usize, f64>>,
    /// Behind a lock so that a solved system solves more right-hand sides through `&self`.
    work: Mutex<Iteration>,
    builds: usize,
}

/// The conjugate gradients' vectors and workspace, kept from solve to solve.
struct Iteration {
    workspace: MemBuffer,
    workspace_bytes: usize,
    scaled_rhs: Vec<f64>,
    iterate: Vec<f64>,
    /// The last pressure solved for (unscaled; empty before the first): the next guess.
    last: Vec<f64>,
    /// Iterations of the first pressure solve on the current hierarchy, and of the last one.
    fresh_iterations: Option<usize>,
    last_iterations: usize,
}

/// Rows with an off-diagonal entry (the others are a known pressure's identity row).
fn coupled_rows(a: &SparseColMat<usize, f64>) -> Vec<bool> {
    let (col_ptr, row_idx, val) = (a.col_ptr(), a.row_idx(), a.val());
    (0..a.ncols()).map(|c| (col_ptr[c]..col_ptr[c + 1]).any(|k| row_idx[k] != c && val[k] != 0.0)).collect()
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
        let pattern = SymbolicSparseColMat::new_checked(n, n, full_ptr, None, full_rows);
        let whole = SparseColMat::new(pattern, vec![0.0; nnz]);
        Ok(MultigridSolver {
            source,
            upper_diagonal,
            scale: vec![1.0; n],
            coupled: vec![false; n],
            hierarchy: Err(whole),
            work: Mutex::new(Iteration {
                workspace: MemBuffer::new(StackReq::EMPTY),
                workspace_bytes: 0,
                scaled_rhs: vec![0.0; n],
                iterate: vec![0.0; n],
                last: Vec::new(),
                fresh_iterations: None,
                last_iterations: 0,
            }),
            builds: 0,
        })
    }

    /// Takes the upper-triangle `values`: into the kept hierarchy's finest level while its
    /// solves stay within REBUILD_GROWTH of their fresh count (and `rebuild` is false), else
    /// into a new hierarchy.
    pub fn update(&mut self, values: &[f64], rebuild: bool) -> Result<(), String> {
        for (s, &k) in self.scale.iter_mut().zip(&self.upper_diagonal) {
            if values[k] <= 0.0 {
                return Err(format!("pressure matrix diagonal {} is not positive", values[k]));
            }
            *s = 1.0 / values[k].sqrt();
        }
        let (source, scale) = (&self.source, &self.scale);
        let set = |whole: &mut SparseColMat<usize, f64>| {
            let n = whole.ncols();
            let (pattern, val) = whole.parts_mut();
            let (col_ptr, rows) = (pattern.col_ptr(), pattern.row_idx());
            for c in 0..n {
                for k in col_ptr[c]..col_ptr[c + 1] {
                    val[k] = values[source[k]] * scale[rows[k]] * scale[c];
                }
            }
        };
        let work = self.work.get_mut().unwrap_or_else(|poisoned| poisoned.into_inner());
        let slow = work
            .fresh_iterations
            .is_some_and(|fresh| work.last_iterations as f64 > REBUILD_GROWTH * fresh as f64 + 1.0);
        if let (Ok(kept), false, false) = (&mut self.hierarchy, rebuild, slow) {
            if kept.refresh_finest(set) {
                self.coupled = coupled_rows(kept.matrix());
                return Ok(());
            }
        }
        let placeholder = SparseColMat::new(SymbolicSparseColMat::new_checked(0, 0, vec![0], None, vec![]), vec![]);
        let mut whole = match std::mem::replace(&mut self.hierarchy, Err(placeholder)) {
            Ok(old) => old.into_matrix(),
            Err(whole) => whole,
        };
        set(&mut whole);
        self.coupled = coupled_rows(&whole);
        let hierarchy = Multigrid::new(whole)?;
        let need = conjugate_gradient_scratch(&hierarchy, hierarchy.matrix(), 1, Par::Seq);
        if work.workspace_bytes < need.unaligned_bytes_required() {
            work.workspace = MemBuffer::new(need);
            work.workspace_bytes = need.unaligned_bytes_required();
        }
        work.fresh_iterations = None;
        self.builds += 1;
        self.hierarchy = Ok(hierarchy);
        Ok(())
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
        let Ok(hierarchy) = &self.hierarchy else {
            return Err("the multigrid solver has no values yet".into());
        };
        let mut work = self.work.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        let Iteration { workspace, scaled_rhs, iterate, last, .. } = &mut *work;
        let n = rhs.len();
        let known = rhs.iter().zip(&self.coupled).filter(|(_, &c)| !c).map(|(&r, _)| r);
        let (sum, count) = known.fold((0.0, 0usize), |(s, k), r| (s + r, k + 1));
        let level = if count > 0 { sum / count as f64 } else { 0.0 };
        for i in 0..n {
            let s = self.scale[i];
            scaled_rhs[i] = s * rhs[i];
            // identity rows: their value (the scaled diagonal is 1); coupled rows: the mean known
            // pressure
            iterate[i] = if self.coupled[i] { level / s } else { s * rhs[i] };
        }
        let matrix = hierarchy.matrix();
        let reference = residual_norm(matrix, iterate, scaled_rhs);
        if reference == 0.0 {
            // exact already (every row an identity row, or a uniform pressure)
            rhs.iter_mut().zip(iterate.iter()).zip(&self.scale).for_each(|((r, &y), &s)| *r = s * y);
            return Ok(0);
        }
        if pressure && last.len() == n {
            let coupled = || (0..n).filter(|&i| self.coupled[i]);
            coupled().for_each(|i| iterate[i] = last[i] / self.scale[i]);
            if residual_norm(matrix, iterate, scaled_rhs) > reference {
                coupled().for_each(|i| iterate[i] = level / self.scale[i]);
            }
        }
        let result = conjugate_gradient(
            MatMut::from_column_major_slice_mut(iterate, n, 1),
            hierarchy,
            matrix,
            MatRef::from_column_major_slice(scaled_rhs, n, 1),
            crate::faer_cg::params(RELATIVE_RESIDUAL * reference, MAX_ITERATIONS),
            |_| {},
            Par::Seq,
            MemStack::new(workspace),
        )
        .map_err(|e| format!("multigrid-preconditioned CG: {e:?}"))?;
        for ((r, &y), &s) in rhs.iter_mut().zip(iterate.iter()).zip(&self.scale) {
            *r = s * y;
        }
        if pressure {
            last.clear();
            last.extend_from_slice(rhs);
            work.last_iterations = result.iter_count;
            work.fresh_iterations.get_or_insert(result.iter_count);
        }
        Ok(result.iter_count)
    }
}
