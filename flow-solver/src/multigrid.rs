//! Smoothed-aggregation algebraic multigrid (Vanek, Mandel and Brezina 1996), one V-cycle as
//! the preconditioner of conjugate gradients on the rigid fabric's pressure system. The cost of
//! a cycle and of its setup grows with the number of matrix entries, where the fill of a
//! Cholesky factor grows faster than the cell count (benches/plate.rs).
//!
//! Our own: no maintained Rust crate does this on faer's matrices (checked for this module:
//! scirs2-sparse, a large stack on ndarray with its own matrix types; nalgebra-sparse-linalg 0.1,
//! a young one-author crate; oxicuda-sparse, GPU only). faer does the sparse products, the
//! coarsest level's dense Cholesky and the conjugate gradients.
//!
//! Every matrix here is symmetric and stored whole (both triangles) by columns, so a column is
//! also its row.

use std::sync::Mutex;

use faer::dyn_stack::{MemStack, StackReq};
use faer::linalg::solvers::{Llt, Solve};
use faer::matrix_free::{LinOp, Precond};
use faer::sparse::linalg::matmul::sparse_sparse_matmul;
use faer::sparse::{SparseColMat, SymbolicSparseColMat, Triplet};
use faer::{MatMut, MatRef, Par, Side};

/// Strength of connection: |a_ij| >= theta sqrt(a_ii a_jj), on every level (Vanek et al.'s
/// 0.08). On the plate it joins the cells of a through-thickness column first (their
/// conductances are the largest), then neighbours in the plane. Halving it per level, as
/// before, let weak couplings into the coarse levels: at 1e4 cells they held 10 times the
/// original's entries.
const STRENGTH: f64 = 0.08;
/// Levels at most this size are solved exactly (dense Cholesky).
const COARSEST: usize = 500;
/// A level that aggregates this badly (coarse / fine unknowns) ends the hierarchy.
const POOR_COARSENING: f64 = 0.8;
/// The coarsest level, when it stays larger than a dense factor should be (a matrix without
/// couplings: every cell a known pressure), is smoothed this many times instead.
const COARSEST_SWEEPS: usize = 4;

/// A multigrid hierarchy of one matrix: the V-cycle applies an approximate inverse.
pub struct Multigrid {
    levels: Vec<Level>,
    coarsest: Coarsest,
    /// The finest level's unknowns.
    size: usize,
    work: Mutex<Vec<Work>>,
}

/// One level: its matrix and the smoothed prolongator to it from the next coarser one.
struct Level {
    matrix: SparseColMat<usize, f64>,
    diagonal: Diagonal,
    prolongator: SparseColMat<usize, f64>,
}

/// The coarsest level: solved by its dense Cholesky factor when it is small, else smoothed.
struct Coarsest {
    matrix: SparseColMat<usize, f64>,
    diagonal: Diagonal,
    dense: Option<Llt<f64>>,
}

/// A level's vectors during a cycle: solution, right-hand side, residual.
struct Work {
    x: Vec<f64>,
    b: Vec<f64>,
    r: Vec<f64>,
}

impl std::fmt::Debug for Multigrid {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let sizes: Vec<usize> = self.levels.iter().map(|l| l.matrix.nrows()).collect();
        write!(f, "Multigrid {{ levels: {sizes:?} }}")
    }
}

impl Multigrid {
    /// The hierarchy of a symmetric positive definite `matrix` (both triangles stored).
    pub fn new(matrix: SparseColMat<usize, f64>) -> Result<Multigrid, String> {
        let mut levels = Vec::new();
        let mut a = matrix;
        while a.nrows() > COARSEST {
            let strong = Strength::of(&a, STRENGTH);
            let (aggregate, count) = aggregates(&strong);
            if count == 0 || count as f64 > POOR_COARSENING * a.nrows() as f64 {
                break;
            }
            let prolongator = smoothed_prolongator(&a, &strong, &aggregate, count)?;
            let restrictor = prolongator.as_ref().transpose().to_col_major().map_err(|e| format!("{e:?}"))?;
            let ap =
                sparse_sparse_matmul(a.as_ref(), prolongator.as_ref(), 1.0, Par::Seq).map_err(|e| format!("{e:?}"))?;
            let coarse =
                sparse_sparse_matmul(restrictor.as_ref(), ap.as_ref(), 1.0, Par::Seq).map_err(|e| format!("{e:?}"))?;
            levels.push(Level { diagonal: Diagonal::of(&a), matrix: a, prolongator });
            a = coarse;
        }
        let dense = match a.nrows() <= COARSEST {
            true => Some(Llt::new(a.to_dense().as_ref(), Side::Lower).map_err(|e| format!("coarsest level: {e:?}"))?),
            false => None,
        };
        let coarsest = Coarsest { diagonal: Diagonal::of(&a), matrix: a, dense };
        let mut sizes: Vec<usize> = levels.iter().map(|l| l.matrix.nrows()).collect();
        sizes.push(coarsest.matrix.nrows());
        let work = sizes.iter().map(|&n| Work { x: vec![0.0; n], b: vec![0.0; n], r: vec![0.0; n] }).collect();
        Ok(Multigrid { levels, coarsest, size: sizes[0], work: Mutex::new(work) })
    }

    /// The finest level's matrix (the one the hierarchy was built for).
    pub fn matrix(&self) -> &SparseColMat<usize, f64> {
        self.levels.first().map_or(&self.coarsest.matrix, |level| &level.matrix)
    }

    /// A new finest matrix, on the unknowns of the old one that `renumber` maps to it (the
    /// others leave the finest prolongator; new unknowns are in no aggregate, the smoother
    /// alone reaches them), keeping the coarse levels. The cycle stays a symmetric positive
    /// definite operator whatever the coarse matrices are (they are positive definite, and the
    /// smoother converges on the new finest matrix), so conjugate gradients still converge;
    /// they need more iterations the more the matrix moved. `renumber` keeps the unknowns'
    /// order. Gives the matrix back, changing nothing, when the hierarchy is its coarsest level
    /// alone (its dense factor would be stale: build anew).
    pub fn replace_finest(
        &mut self,
        matrix: SparseColMat<usize, f64>,
        renumber: impl Fn(usize) -> Option<usize>,
    ) -> Result<(), SparseColMat<usize, f64>> {
        let Some(finest) = self.levels.first_mut() else {
            return Err(matrix);
        };
        let n = matrix.nrows();
        let p = &finest.prolongator;
        let (col_ptr, row_idx, val) = (p.col_ptr(), p.row_idx(), p.val());
        let (mut ptr, mut rows, mut values) = (Vec::with_capacity(p.ncols() + 1), Vec::new(), Vec::new());
        ptr.push(0);
        for j in 0..p.ncols() {
            for k in col_ptr[j]..col_ptr[j + 1] {
                if let Some(r) = renumber(row_idx[k]) {
                    rows.push(r);
                    values.push(val[k]);
                }
            }
            ptr.push(rows.len());
        }
        // the map keeps the order, so each column's rows stay sorted
        let pattern = SymbolicSparseColMat::new_checked(n, p.ncols(), ptr, None, rows);
        finest.prolongator = SparseColMat::new(pattern, values);
        finest.diagonal = Diagonal::of(&matrix);
        finest.matrix = matrix;
        self.size = n;
        let work = self.work.get_mut().unwrap_or_else(|poisoned| poisoned.into_inner());
        work[0] = Work { x: vec![0.0; n], b: vec![0.0; n], r: vec![0.0; n] };
        Ok(())
    }

    /// Levels, finest first (with the coarsest).
    pub fn level_count(&self) -> usize {
        self.levels.len() + 1
    }

    /// The operator complexity: the entries of every level's matrix over the finest's (Vanek
    /// et al. report 1.2-1.6 for their problems; it is what a cycle costs in finest matvecs).
    pub fn complexity(&self) -> f64 {
        let entries = |a: &SparseColMat<usize, f64>| a.val().len() as f64;
        let all: f64 = self.levels.iter().map(|l| entries(&l.matrix)).sum::<f64>() + entries(&self.coarsest.matrix);
        all / entries(self.matrix())
    }

    /// x = (one V-cycle) b.
    fn cycle(&self, b: &[f64], x: &mut [f64]) {
        let mut work = self.work.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        work[0].b.copy_from_slice(b);
        self.cycle_from(0, &mut work);
        x.copy_from_slice(&work[0].x);
    }

    /// The V-cycle from `level` on work[level].b into work[level].x: symmetric Gauss-Seidel
    /// before (forward) and after (backward), so the cycle is a symmetric operator.
    fn cycle_from(&self, level: usize, work: &mut [Work]) {
        let Some(l) = self.levels.get(level) else {
            let w = &mut work[level];
            let c = &self.coarsest;
            match &c.dense {
                Some(llt) => {
                    w.x.copy_from_slice(&w.b);
                    let n = w.x.len();
                    llt.solve_in_place(MatMut::from_column_major_slice_mut(&mut w.x, n, 1));
                }
                None => {
                    w.x.iter_mut().for_each(|v| *v = 0.0);
                    for _ in 0..COARSEST_SWEEPS {
                        gauss_seidel(&c.matrix, &c.diagonal, &w.b, &mut w.x, false);
                        gauss_seidel(&c.matrix, &c.diagonal, &w.b, &mut w.x, true);
                    }
                }
            }
            return;
        };
        {
            let (here, below) = work.split_at_mut(level + 1);
            let (w, c) = (&mut here[level], &mut below[0]);
            forward_from_zero(&l.matrix, &l.diagonal, &w.b, &mut w.x, &mut w.r);
            restrict(&l.prolongator, &w.r, &mut c.b);
        }
        self.cycle_from(level + 1, work);
        let (here, below) = work.split_at_mut(level + 1);
        let (w, c) = (&mut here[level], &below[0]);
        prolong_add(&l.prolongator, &c.x, &mut w.x);
        gauss_seidel(&l.matrix, &l.diagonal, &w.b, &mut w.x, true);
    }
}

/// Where each column's diagonal entry sits in the values (the column's end where it has none).
fn diagonal_positions(a: &SparseColMat<usize, f64>) -> Vec<usize> {
    let (col_ptr, row_idx) = (a.col_ptr(), a.row_idx());
    (0..a.ncols()).map(|c| (col_ptr[c]..col_ptr[c + 1]).find(|&k| row_idx[k] == c).unwrap_or(col_ptr[c + 1])).collect()
}

/// The diagonal of a whole symmetric matrix (zero where it has none).
fn diagonal(a: &SparseColMat<usize, f64>) -> Vec<f64> {
    let (col_ptr, val) = (a.col_ptr(), a.val());
    diagonal_positions(a).iter().enumerate().map(|(c, &k)| if k < col_ptr[c + 1] { val[k] } else { 0.0 }).collect()
}

/// What the smoother needs of a level's matrix: each row's inverse diagonal (infinite where
/// there is none) and where the diagonal sits in its column (the column's end where there is
/// none).
struct Diagonal {
    inverse: Vec<f64>,
    at: Vec<usize>,
}

impl Diagonal {
    fn of(a: &SparseColMat<usize, f64>) -> Diagonal {
        let at = diagonal_positions(a);
        let (col_ptr, val) = (a.col_ptr(), a.val());
        let inverse = at
            .iter()
            .enumerate()
            .map(|(c, &k)| if k < col_ptr[c + 1] { 1.0 / val[k] } else { f64::INFINITY })
            .collect();
        Diagonal { inverse, at }
    }
}

/// One Gauss-Seidel sweep over the rows of a whole symmetric matrix (forward or backward).
/// The sweep is bound by the latency of each row's sum, not by memory (the finest level fits
/// in the cache): a row's entries before and after its diagonal are two sums over slices,
/// without index checks on the matrix and without a test against the diagonal, the two parts
/// summed apart (two short chains of additions instead of one), and the inverse diagonal
/// kept. On the half-full 1e5-cell plate the cost per advance went from 187 to 136 ms with the
/// same CG iterations. (A greedy colouring of the rows, which frees each row of the one
/// before, was slower there: 150 ms, the colours' rows far apart in memory.)
fn gauss_seidel(a: &SparseColMat<usize, f64>, diagonal: &Diagonal, b: &[f64], x: &mut [f64], backward: bool) {
    let (col_ptr, row_idx, val) = (a.col_ptr(), a.row_idx(), a.val());
    let n = x.len();
    let mut relax = |i: usize| {
        let (start, at, end) = (col_ptr[i], diagonal.at[i], col_ptr[i + 1]);
        let after = (at + 1).min(end);
        let (mut lower, mut upper) = (0.0, 0.0);
        for (&j, &v) in row_idx[start..at].iter().zip(&val[start..at]) {
            lower += v * x[j];
        }
        for (&j, &v) in row_idx[after..end].iter().zip(&val[after..end]) {
            upper += v * x[j];
        }
        x[i] = (b[i] - upper - lower) * diagonal.inverse[i];
    };
    if backward {
        (0..n).rev().for_each(&mut relax);
    } else {
        (0..n).for_each(&mut relax);
    }
}

/// A forward Gauss-Seidel sweep from x = 0 and the residual r = b - A x it leaves, in one
/// pass over the entries before each row's diagonal. From zero, row i's sweep reads only
/// x_j, j < i (the later ones are still zero); afterwards b_i minus those and the diagonal's
/// term is zero, so r_i = -sum_{j > i} a_ij x_j: row i's later entries, which by symmetry are
/// the earlier entries of the later rows j, each subtracted when x_j is known. Half the
/// entries of a sweep and a residual apart, the same operator.
fn forward_from_zero(a: &SparseColMat<usize, f64>, diagonal: &Diagonal, b: &[f64], x: &mut [f64], r: &mut [f64]) {
    let (col_ptr, row_idx, val) = (a.col_ptr(), a.row_idx(), a.val());
    r.iter_mut().for_each(|v| *v = 0.0);
    for i in 0..x.len() {
        let (start, at) = (col_ptr[i], diagonal.at[i]);
        let (rows, values) = (&row_idx[start..at], &val[start..at]);
        let mut lower = 0.0;
        for (&j, &v) in rows.iter().zip(values) {
            lower += v * x[j];
        }
        let xi = (b[i] - lower) * diagonal.inverse[i];
        x[i] = xi;
        for (&j, &v) in rows.iter().zip(values) {
            r[j] -= v * xi;
        }
    }
}

/// coarse = P^T fine (a dot product per column of P).
fn restrict(p: &SparseColMat<usize, f64>, fine: &[f64], coarse: &mut [f64]) {
    let (col_ptr, row_idx, val) = (p.col_ptr(), p.row_idx(), p.val());
    for (j, c) in coarse.iter_mut().enumerate() {
        *c = (col_ptr[j]..col_ptr[j + 1]).map(|k| val[k] * fine[row_idx[k]]).sum();
    }
}

/// fine += P coarse.
fn prolong_add(p: &SparseColMat<usize, f64>, coarse: &[f64], fine: &mut [f64]) {
    let (col_ptr, row_idx, val) = (p.col_ptr(), p.row_idx(), p.val());
    for (j, &c) in coarse.iter().enumerate() {
        for k in col_ptr[j]..col_ptr[j + 1] {
            fine[row_idx[k]] += val[k] * c;
        }
    }
}

/// The strong couplings of each unknown (|a_ij| >= theta sqrt(a_ii a_jj), and always its
/// strongest one), as (neighbour, entry of the matrix) pairs: what the aggregates are made of
/// and what the filtered matrix keeps.
struct Strength {
    ptr: Vec<usize>,
    strong: Vec<(usize, usize)>,
}

impl Strength {
    fn of(a: &SparseColMat<usize, f64>, theta: f64) -> Strength {
        let n = a.ncols();
        let d = diagonal(a);
        let (col_ptr, row_idx, val) = (a.col_ptr(), a.row_idx(), a.val());
        let mut ptr = Vec::with_capacity(n + 1);
        let mut strong = Vec::new();
        ptr.push(0);
        for i in 0..n {
            let start = strong.len();
            let mut strongest: Option<(usize, f64)> = None;
            for k in col_ptr[i]..col_ptr[i + 1] {
                let (j, v) = (row_idx[k], val[k].abs());
                if j == i || v == 0.0 {
                    continue;
                }
                let relative = v / (d[i] * d[j]).sqrt();
                if relative >= theta {
                    strong.push((j, k));
                }
                if strongest.is_none_or(|(_, s)| relative > s) {
                    strongest = Some((k, relative));
                }
            }
            if let (true, Some((k, _))) = (strong.len() == start, strongest) {
                strong.push((row_idx[k], k));
            }
            ptr.push(strong.len());
        }
        Strength { ptr, strong }
    }

    fn len(&self) -> usize {
        self.ptr.len() - 1
    }

    /// The strong couplings of unknown i: (neighbour, entry).
    fn of_unknown(&self, i: usize) -> &[(usize, usize)] {
        &self.strong[self.ptr[i]..self.ptr[i + 1]]
    }
}

/// Aggregates of strongly connected unknowns (Vanek et al.'s three passes): whole
/// neighbourhoods first, then the rest joined to their strongest aggregated neighbour, then
/// what is left as new aggregates. An unknown without couplings (a known pressure's identity
/// row) joins none: the smoother solves it exactly. Returns the aggregate of each unknown
/// (usize::MAX: none) and their number.
fn aggregates(strength: &Strength) -> (Vec<usize>, usize) {
    const NONE: usize = usize::MAX;
    let n = strength.len();
    let neighbours = |i: usize| strength.of_unknown(i).iter().map(|&(j, _)| j);
    let mut aggregate = vec![NONE; n];
    let mut count = 0;
    // Roots with the most strong neighbours first: in a through-thickness column of four
    // cells (strong vertically, weak in the plane) the second cell then takes the first and
    // the third, and the fourth joins them in the second pass: one aggregate per column, a
    // two-dimensional coarse level. In index order the first cell took only the second, and
    // two aggregates per column left an operator complexity of 2.
    let mut roots: Vec<usize> = (0..n).collect();
    roots.sort_by_key(|&i| std::cmp::Reverse(strength.of_unknown(i).len()));
    for i in roots {
        let nb = strength.of_unknown(i);
        if !nb.is_empty() && aggregate[i] == NONE && neighbours(i).all(|j| aggregate[j] == NONE) {
            aggregate[i] = count;
            neighbours(i).for_each(|j| aggregate[j] = count);
            count += 1;
        }
    }
    let first = aggregate.clone();
    for i in 0..n {
        if aggregate[i] == NONE {
            if let Some(j) = neighbours(i).find(|&j| first[j] != NONE) {
                aggregate[i] = first[j];
            }
        }
    }
    for i in 0..n {
        if aggregate[i] == NONE && !strength.of_unknown(i).is_empty() {
            aggregate[i] = count;
            for j in neighbours(i) {
                if aggregate[j] == NONE {
                    aggregate[j] = count;
                }
            }
            count += 1;
        }
    }
    (aggregate, count)
}

/// P = (I - omega D_F^-1 A_F) P0, P0 the aggregates' indicator, A_F the filtered matrix (the
/// strong couplings, the weak ones lumped onto the diagonal D_F: row sums kept), omega =
/// 4 / (3 rho(D_F^-1 A_F)) with rho bounded by Gershgorin's circles (Vanek et al.'s damped
/// Jacobi on the filtered matrix). Smoothing with the weak couplings too widens P by them
/// and the coarse matrices fill in.
fn smoothed_prolongator(
    a: &SparseColMat<usize, f64>,
    strength: &Strength,
    aggregate: &[usize],
    count: usize,
) -> Result<SparseColMat<usize, f64>, String> {
    let n = a.ncols();
    let d = diagonal(a);
    let val = a.val();
    let (col_ptr, row_idx) = (a.col_ptr(), a.row_idx());
    let filtered_diagonal: Vec<f64> = (0..n)
        .map(|i| {
            let all: f64 = (col_ptr[i]..col_ptr[i + 1]).filter(|&k| row_idx[k] != i).map(|k| val[k]).sum();
            let strong: f64 = strength.of_unknown(i).iter().map(|&(_, k)| val[k]).sum();
            let lumped = d[i] + all - strong;
            if lumped > 0.0 {
                lumped
            } else {
                d[i]
            }
        })
        .collect();
    let rho = (0..n)
        .filter(|&i| filtered_diagonal[i] != 0.0)
        .map(|i| {
            let off: f64 = strength.of_unknown(i).iter().map(|&(_, k)| val[k].abs()).sum();
            (filtered_diagonal[i].abs() + off) / filtered_diagonal[i]
        })
        .fold(0.0, f64::max);
    let omega = 4.0 / (3.0 * rho.max(f64::MIN_POSITIVE));
    let mut entries = Vec::with_capacity(strength.strong.len() + n);
    for i in 0..n {
        if aggregate[i] != usize::MAX {
            entries.push(Triplet::new(i, aggregate[i], 1.0 - omega));
        }
        for &(j, k) in strength.of_unknown(i) {
            if aggregate[j] != usize::MAX {
                entries.push(Triplet::new(i, aggregate[j], -omega * val[k] / filtered_diagonal[i]));
            }
        }
    }
    SparseColMat::try_new_from_triplets(n, count, &entries).map_err(|e| format!("prolongator: {e:?}"))
}

impl LinOp<f64> for Multigrid {
    fn apply_scratch(&self, _rhs_ncols: usize, _par: Par) -> StackReq {
        StackReq::EMPTY
    }
    fn nrows(&self) -> usize {
        self.size
    }
    fn ncols(&self) -> usize {
        self.nrows()
    }
    fn apply(&self, out: MatMut<'_, f64>, rhs: MatRef<'_, f64>, _par: Par, _stack: &mut MemStack) {
        let (b, x) = crate::faer_cg::columns(rhs, out);
        self.cycle(b, x);
    }
    fn conj_apply(&self, out: MatMut<'_, f64>, rhs: MatRef<'_, f64>, par: Par, stack: &mut MemStack) {
        self.apply(out, rhs, par, stack);
    }
}

impl Precond<f64> for Multigrid {}

#[cfg(test)]
mod tests {
    use super::*;

    /// r = b - A x (the two passes that the cycle's `forward_from_zero` fuses).
    fn residual(a: &SparseColMat<usize, f64>, x: &[f64], b: &[f64], r: &mut [f64]) {
        let (col_ptr, row_idx, val) = (a.col_ptr(), a.row_idx(), a.val());
        for i in 0..x.len() {
            // row i is column i
            r[i] = b[i] - (col_ptr[i]..col_ptr[i + 1]).map(|k| val[k] * x[row_idx[k]]).sum::<f64>();
        }
    }

    /// The 5-point Laplacian on an m x m grid with Dirichlet rows around it (both triangles).
    fn laplacian(m: usize) -> SparseColMat<usize, f64> {
        let id = |i: usize, j: usize| i * m + j;
        let mut t = Vec::new();
        for i in 0..m {
            for j in 0..m {
                t.push(Triplet::new(id(i, j), id(i, j), 4.0));
                if i + 1 < m {
                    t.push(Triplet::new(id(i, j), id(i + 1, j), -1.0));
                    t.push(Triplet::new(id(i + 1, j), id(i, j), -1.0));
                }
                if j + 1 < m {
                    t.push(Triplet::new(id(i, j), id(i, j + 1), -1.0));
                    t.push(Triplet::new(id(i, j + 1), id(i, j), -1.0));
                }
            }
        }
        SparseColMat::try_new_from_triplets(m * m, m * m, &t).unwrap()
    }

    /// The plate's matrix in miniature: m x m columns of 4 cells, the vertical couplings 1e3
    /// times the in-plane ones (cells 31 mm wide, 1 mm thick), one column a known pressure
    /// (its identity rows), both triangles.
    fn layered(m: usize) -> SparseColMat<usize, f64> {
        let id = |i: usize, j: usize, k: usize| (i * m + j) * 4 + k;
        let mut t = Vec::new();
        let couple = |a: usize, b: usize, v: f64, t: &mut Vec<Triplet<usize, usize, f64>>| {
            t.extend([Triplet::new(a, a, v), Triplet::new(b, b, v), Triplet::new(a, b, -v), Triplet::new(b, a, -v)]);
        };
        let known = |i: usize, j: usize| i == m / 2 && j == m / 2;
        for i in 0..m {
            for j in 0..m {
                for k in 0..4 {
                    let here = id(i, j, k);
                    if known(i, j) {
                        t.push(Triplet::new(here, here, 1.0));
                        continue;
                    }
                    // a Dirichlet edge keeps the matrix definite
                    if i == 0 {
                        t.push(Triplet::new(here, here, 1.0));
                    }
                    let mut link = |other: usize, v: f64, open: bool| match open {
                        true => couple(here, other, v, &mut t),
                        false => t.push(Triplet::new(here, here, v)),
                    };
                    if k + 1 < 4 {
                        link(id(i, j, k + 1), 1e3, true);
                    }
                    if i + 1 < m {
                        link(id(i + 1, j, k), 1.0, !known(i + 1, j));
                    }
                    if j + 1 < m {
                        link(id(i, j + 1, k), 1.0, !known(i, j + 1));
                    }
                }
            }
        }
        SparseColMat::try_new_from_triplets(4 * m * m, 4 * m * m, &t).unwrap()
    }

    #[test]
    fn the_hierarchy_of_a_layered_plate_stays_sparse() {
        // Smoothed aggregation's operator complexity is 1.2-1.6 on Vanek et al.'s problems
        // (1996, section 5); smoothing the prolongator with the weak couplings too made it 10
        // on the 1e4-cell plate (measured, stops.txt of session 4). Here each 4-cell column
        // becomes one aggregate (roots with the most strong neighbours first), so the first
        // coarse level is the plane's: measured 1.24 at 2500 and 1.26 at 40000 unknowns (2.01
        // and 2.03 with roots in index order, two aggregates per column).
        for m in [25, 100] {
            let mg = Multigrid::new(layered(m)).unwrap();
            println!("{} unknowns: {mg:?}, operator complexity {:.3}", 4 * m * m, mg.complexity());
            assert!(mg.level_count() >= 2, "levels {}", mg.level_count());
            assert!(mg.complexity() < 1.5, "complexity {}", mg.complexity());
        }
    }

    #[test]
    fn the_fused_forward_sweep_is_a_sweep_from_zero_and_its_residual() {
        // forward_from_zero against the two passes it replaces, on the layered plate (identity
        // rows included); the same operator, so they differ by rounding only (1e-12 of the
        // right-hand side, 1e3 times the unit round-off of sums of tens of terms).
        let a = layered(20);
        let n = a.nrows();
        let diagonal = Diagonal::of(&a);
        let b: Vec<f64> = (0..n).map(|i| ((i * 7919) % 13) as f64 - 6.0).collect();
        let (mut x, mut r) = (vec![0.0; n], vec![0.0; n]);
        gauss_seidel(&a, &diagonal, &b, &mut x, false);
        residual(&a, &x, &b, &mut r);
        let (mut fused_x, mut fused_r) = (vec![1.0; n], vec![1.0; n]);
        forward_from_zero(&a, &diagonal, &b, &mut fused_x, &mut fused_r);
        let largest = |u: &[f64], v: &[f64]| u.iter().zip(v).map(|(p, q)| (p - q).abs()).fold(0.0, f64::max);
        let scale = b.iter().fold(0.0, |m: f64, v| m.max(v.abs()));
        assert!(largest(&x, &fused_x) == 0.0, "the sweeps differ by {:e}", largest(&x, &fused_x));
        assert!(largest(&r, &fused_r) < 1e-12 * scale, "the residuals differ by {:e}", largest(&r, &fused_r));
        assert!(r.iter().any(|&v| v.abs() > 1e-3 * scale), "a sweep that leaves no residual tests nothing");
    }

    #[test]
    fn v_cycles_contract_the_error_of_a_laplacian_independently_of_its_size() {
        // Stationary V-cycle iterations x <- x + M (b - A x): the contraction per cycle of
        // smoothed aggregation on the Poisson problem is about 0.1-0.3 (Vanek et al. 1996,
        // table 1); what matters is that it does not degrade with the grid.
        let mut rates = Vec::new();
        for m in [50, 200] {
            let a = laplacian(m);
            let n = m * m;
            let mg = Multigrid::new(a.clone()).unwrap();
            assert!(mg.level_count() >= 2, "levels {}", mg.level_count());
            let b: Vec<f64> = (0..n).map(|i| ((i * 7919) % 13) as f64 - 6.0).collect();
            let mut x = vec![0.0; n];
            let (mut r, mut dx) = (vec![0.0; n], vec![0.0; n]);
            let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
            let mut last = norm(&b);
            let mut rate = 0.0;
            for _ in 0..8 {
                residual(&a, &x, &b, &mut r);
                mg.cycle(&r, &mut dx);
                x.iter_mut().zip(&dx).for_each(|(x, d)| *x += d);
                residual(&a, &x, &b, &mut r);
                let now = norm(&r);
                rate = now / last;
                last = now;
            }
            rates.push(rate);
        }
        println!("V-cycle contraction at 2500 and 40000 unknowns: {rates:?}");
        assert!(rates.iter().all(|&r| r < 0.5), "rates {rates:?}");
        assert!(rates[1] < 1.5 * rates[0] + 0.05, "rates {rates:?}");
    }
}
