//! The pressure system on a fixed sparsity pattern: one unknown per cell, a coupling per
//! interior face. Cells with a known pressure get an identity row and no couplings (their
//! values move to the right-hand side), so the matrix stays symmetric positive definite and the
//! symbolic Cholesky analysis is done once per mesh. The last factor is kept: it solves again
//! when the values have not changed, and with `PressureSolver::KeptFactor` it preconditions
//! conjugate gradients on changed values (kept_factor.rs) until they take too many iterations.
//! `PressureSolver::Multigrid` solves by conjugate gradients on an algebraic multigrid
//! hierarchy instead (multigrid_cg.rs), and factorizes only when they fail.

use std::collections::HashMap;

use faer::sparse::linalg::solvers::SymbolicLlt;
use faer::sparse::SymbolicSparseColMat;
use faer::Side as FaerSide;

use crate::config::PressureSolver;
use crate::kept_factor::KeptFactor;
use crate::mesh::{Neighbour, Topology};
use crate::multigrid_cg::MultigridSolver;

/// Matrix values in the upper triangle (column-major) and the factorization machinery.
pub struct PressureSystem {
    structure: SymbolicSparseColMat<usize>,
    /// The symbolic Cholesky analysis, made at the first factorization (the multigrid solver
    /// may never need it: at 1e6 cells it is itself some hundred MB).
    symbolic: Option<SymbolicLlt<usize>>,
    diagonal: Vec<usize>,
    /// Value index of the coupling of each face (None for boundary faces).
    coupling: Vec<Option<usize>>,
    /// Value index of each (upper, lower) pair of cells of one group, when the pattern has
    /// them: the poro-elastic fabric couples the cells beside a node column.
    column_pairs: HashMap<(usize, usize), usize>,
    pub values: Vec<f64>,
    kept: Option<KeptFactor>,
    /// How changed values are solved (`numerics.pressure_solver`).
    pub solver: PressureSolver,
    multigrid: Option<MultigridSolver>,
    /// Did the multigrid solver solve the current values (else the kept factor did)?
    multigrid_solved: bool,
    pub counts: SolveCounts,
}

/// How the solves went so far.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SolveCounts {
    pub factorizations: usize,
    /// Solves with a factor of the same values.
    pub exact_reuses: usize,
    /// Solves by conjugate gradients (on a kept factor or a multigrid hierarchy), and their
    /// iterations.
    pub iterated: usize,
    pub iterations: usize,
    /// Multigrid hierarchies built (the others' solves reused one).
    pub hierarchies: usize,
}

/// What a stored entry belongs to while the pattern is built.
#[derive(Clone, Copy, PartialEq)]
enum Slot {
    Diagonal,
    Face(usize),
    ColumnPair,
}

impl PressureSystem {
    /// The pattern of the face couplings, and with `groups` all pairs of cells within each
    /// group (the through-thickness fabric's response: the cells beside one node column).
    pub fn new(topo: &Topology, groups: Option<&[Vec<usize>]>) -> Result<PressureSystem, String> {
        faer::set_global_parallelism(faer::Par::Seq);
        let n = topo.cell_count();
        // rows[col] = (row, slot), upper triangle.
        let mut rows: Vec<Vec<(usize, Slot)>> = (0..n).map(|c| vec![(c, Slot::Diagonal)]).collect();
        for (f, face) in topo.faces.iter().enumerate() {
            if let Neighbour::Cell(nb) = face.neighbour {
                let (r, c) = (face.owner.min(nb), face.owner.max(nb));
                rows[c].push((r, Slot::Face(f)));
            }
        }
        if let Some(groups) = groups {
            for column in groups {
                for (a, &r) in column.iter().enumerate() {
                    for &c in &column[a + 1..] {
                        rows[r.max(c)].push((r.min(c), Slot::ColumnPair));
                    }
                }
            }
        }
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut row_idx: Vec<usize> = Vec::new();
        let mut diagonal = vec![0; n];
        let mut coupling = vec![None; topo.faces.len()];
        let mut pairs = HashMap::new();
        col_ptr.push(0);
        for (c, mut col) in rows.into_iter().enumerate() {
            col.sort_by_key(|e| e.0);
            let first = row_idx.len();
            for (r, slot) in col {
                if row_idx.len() == first || row_idx[row_idx.len() - 1] != r {
                    row_idx.push(r);
                }
                let index = row_idx.len() - 1;
                match slot {
                    Slot::Diagonal => diagonal[c] = index,
                    Slot::Face(f) => coupling[f] = Some(index),
                    Slot::ColumnPair => {}
                }
                if r != c && groups.is_some() {
                    pairs.insert((r, c), index);
                }
            }
            col_ptr.push(row_idx.len());
        }
        let nnz = row_idx.len();
        let structure = SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx);
        Ok(PressureSystem {
            structure,
            symbolic: None,
            diagonal,
            coupling,
            column_pairs: pairs,
            values: vec![0.0; nnz],
            kept: None,
            solver: PressureSolver::Direct,
            multigrid: None,
            multigrid_solved: false,
            counts: SolveCounts::default(),
        })
    }

    /// Adds `v` to the symmetric entry (a, b) of two cells of one cell column (the diagonal
    /// when a == b). Needs the pattern built with their group.
    pub fn add_column_entry(&mut self, a: usize, b: usize, v: f64) {
        if a == b {
            self.add_diagonal(a, v);
        } else {
            let slot = self.column_pairs[&(a.min(b), a.max(b))];
            self.values[slot] += v;
        }
    }

    pub fn clear(&mut self) {
        self.values.iter_mut().for_each(|v| *v = 0.0);
    }

    pub fn add_diagonal(&mut self, cell: usize, v: f64) {
        self.values[self.diagonal[cell]] += v;
    }

    /// Adds the conductance `t` of interior face `f` between two unknown cells.
    pub fn add_conductance(&mut self, f: usize, owner: usize, neighbour: usize, t: f64) {
        self.add_diagonal(owner, t);
        self.add_diagonal(neighbour, t);
        if let Some(slot) = self.coupling[f] {
            self.values[slot] -= t;
        }
    }

    /// The product of the (symmetric) matrix with `x`.
    pub fn multiply(&self, x: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; x.len()];
        let col_ptr = self.structure.col_ptr();
        let row_idx = self.structure.row_idx();
        for c in 0..x.len() {
            for k in col_ptr[c]..col_ptr[c + 1] {
                let (r, v) = (row_idx[k], self.values[k]);
                y[r] += v * x[c];
                if r != c {
                    y[c] += v * x[r];
                }
            }
        }
        y
    }

    /// Solves in place (`rhs` becomes the solution): with the kept factor if it factors these
    /// values, by conjugate gradients (on a multigrid hierarchy, or on it with `KeptFactor`) if they converge, else with a new
    /// factor, which is kept. The result solves further right-hand sides.
    pub fn solve(&mut self, rhs: &mut [f64]) -> Result<Factor<'_>, String> {
        self.multigrid_solved = false;
        if self.solver == PressureSolver::Multigrid {
            let multigrid = match &mut self.multigrid {
                Some(m) => m,
                None => self.multigrid.insert(MultigridSolver::new(&self.structure)?),
            };
            // a failed setup or iteration leaves `rhs` as it was: on a kept hierarchy, a new
            // one; then the factorization below
            let values = &self.values;
            let mut attempt =
                |m: &mut MultigridSolver, rebuild: bool| m.update(values, rebuild).and_then(|()| m.solve(rhs, true));
            let builds = multigrid.builds();
            let mut solved = attempt(multigrid, false);
            if solved.is_err() && multigrid.builds() == builds {
                solved = attempt(multigrid, true);
            }
            match solved {
                Ok(iterations) => {
                    self.counts.iterated += 1;
                    self.counts.iterations += iterations;
                    self.counts.hierarchies = multigrid.builds();
                    self.multigrid_solved = true;
                    return Ok(Factor { system: self });
                }
                Err(reason) => tracing::warn!("pressure solve by multigrid failed ({reason}): factorizing"),
            }
        }
        if let Some(kept) = &self.kept {
            if kept.factors(&self.values) {
                kept.solve(rhs);
                self.counts.exact_reuses += 1;
                return Ok(Factor { system: self });
            }
            if self.solver == PressureSolver::KeptFactor {
                if let Some(iterations) = kept.iterate(&self.structure, &self.values, rhs) {
                    self.counts.iterated += 1;
                    self.counts.iterations += iterations;
                    return Ok(Factor { system: self });
                }
            }
        }
        self.kept = None; // its memory back before the new factor takes its own
        if self.symbolic.is_none() {
            self.symbolic = Some(symbolic_cholesky(&self.structure)?);
        }
        let symbolic = self.symbolic.as_ref().expect("made just above");
        let kept = KeptFactor::new(symbolic, &self.structure, &self.values)?;
        kept.solve(rhs);
        self.kept = Some(kept);
        self.counts.factorizations += 1;
        Ok(Factor { system: self })
    }
}

/// The pressure matrix as solved: more right-hand sides are solved as the first was.
pub struct Factor<'a> {
    system: &'a PressureSystem,
}

impl Factor<'_> {
    pub fn solve(&self, rhs: &mut [f64]) {
        let s = self.system;
        if s.multigrid_solved {
            let multigrid = s.multigrid.as_ref().expect("the multigrid solver solved these values");
            if multigrid.solve(rhs, false).is_ok() {
                return;
            }
            return s.factorize_and_solve(rhs);
        }
        let kept = s.kept.as_ref().expect("a solved system keeps a factor");
        if kept.factors(&s.values) {
            return kept.solve(rhs);
        }
        match kept.iterate(&s.structure, &s.values, rhs) {
            Some(_) => {}
            // the rare path (the air's step limit when the iterations gave up): a factor of its own
            _ => s.factorize_and_solve(rhs),
        }
    }
}

impl PressureSystem {
    /// The rare path of a further right-hand side the iterations gave up on: a factor of its own.
    fn factorize_and_solve(&self, rhs: &mut [f64]) {
        let made;
        let symbolic = match &self.symbolic {
            Some(symbolic) => symbolic,
            None => {
                made = symbolic_cholesky(&self.structure);
                made.as_ref().unwrap_or_else(|e| panic!("the pressure pattern has no Cholesky analysis: {e}"))
            }
        };
        match KeptFactor::new(symbolic, &self.structure, &self.values) {
            Ok(exact) => exact.solve(rhs),
            // the system was solved with these values, so it is positive definite
            Err(e) => panic!("the pressure matrix that was just solved does not factorize: {e}"),
        }
    }
}

fn symbolic_cholesky(structure: &SymbolicSparseColMat<usize>) -> Result<SymbolicLlt<usize>, String> {
    SymbolicLlt::try_new(structure.as_ref(), FaerSide::Upper).map_err(|e| format!("{e:?}"))
}

impl crate::assembly::Assemble for PressureSystem {
    fn add_diagonal(&mut self, cell: usize, v: f64) {
        PressureSystem::add_diagonal(self, cell, v);
    }
    fn add_conductance(&mut self, f: usize, a: usize, b: usize, t: f64) {
        PressureSystem::add_conductance(self, f, a, b, t);
    }
}

impl crate::fluxes::Factorized for Factor<'_> {
    fn solve(&self, x: &mut [f64]) {
        Factor::solve(self, x);
    }
}
