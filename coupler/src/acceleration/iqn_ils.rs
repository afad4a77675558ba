//! IQN-ILS (interface quasi-Newton, inverse Jacobian from least squares), following preCICE 3.x.
//!
//! V holds differences of primary residuals, W differences of all returned values, newest
//! column first. Each step solves min |P V c + P r_k| (P the preconditioner) and sends
//! x~_k + W c. Bookkeeping mirrors preCICE: columns are counted per window (`window_columns`,
//! newest window first) so that `time_windows_reused` can drop the oldest window's columns.
//!
//! With a [`JacobianMemory`] the same machinery is IQN-IMVJ: the step adds the previous windows'
//! inverse Jacobian applied to what the columns leave of the residual, and every converged
//! window passes its secant information on to that Jacobian (see `imvj`).

use std::collections::VecDeque;

use nalgebra::DMatrix;

use super::column_qr::{ColumnQr, ColumnQrState};
use super::imvj::{weighted_pseudo_inverse, JacobianMemory, JacobianState};
use super::least_squares::{filter, Filter, Filtered};
use super::preconditioner::Preconditioner;
use super::relaxation::{check_inputs, relax};
use super::{check_state_len, Acceleration, AccelerationError, AccelerationState, AccelerationStats, DataLayout};

/// The settings of one IQN-ILS instance (validated scene values).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct IqnIlsSettings {
    pub initial_relaxation: f64,
    pub enforce_initial_relaxation: bool,
    pub max_used_iterations: usize,
    pub time_windows_reused: usize,
    pub filter: Filter,
}

/// Columns of the least-squares system and how many of them each window contributed.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
struct Columns {
    v: VecDeque<Vec<f64>>,
    w: VecDeque<Vec<f64>>,
    /// Columns per window, newest window first; the front is the current window.
    window_columns: VecDeque<usize>,
}

impl Columns {
    fn len(&self) -> usize {
        self.v.len()
    }

    /// Removes every column; their vectors go to `spare` for reuse.
    fn clear(&mut self, spare: &mut Vec<Vec<f64>>) {
        spare.extend(self.v.drain(..).chain(self.w.drain(..)));
        self.window_columns.clear();
    }

    fn front_window(&mut self) -> &mut usize {
        if self.window_columns.is_empty() {
            self.window_columns.push_front(0);
        }
        &mut self.window_columns[0]
    }

    fn push_newest(&mut self, dv: Vec<f64>, dw: Vec<f64>) {
        self.v.push_front(dv);
        self.w.push_front(dw);
        *self.front_window() += 1;
    }

    /// Drops the oldest column (column limit reached).
    fn pop_oldest(&mut self, spare: &mut Vec<Vec<f64>>) {
        spare.extend(self.v.pop_back().into_iter().chain(self.w.pop_back()));
        if let Some(back) = self.window_columns.back_mut() {
            *back -= 1;
            if *back == 0 {
                self.window_columns.pop_back();
            }
        }
    }

    /// Removes column `index` (filter), charging it to the window that owns it; a window left
    /// without columns disappears from the count (as in preCICE, even the current one).
    fn remove(&mut self, index: usize, spare: &mut Vec<Vec<f64>>) {
        spare.extend(self.v.remove(index).into_iter().chain(self.w.remove(index)));
        let mut seen = 0;
        for k in 0..self.window_columns.len() {
            seen += self.window_columns[k];
            if seen > index {
                self.window_columns[k] -= 1;
                if self.window_columns[k] == 0 {
                    self.window_columns.remove(k);
                }
                break;
            }
        }
    }

    /// V columns must have `primary` entries, W columns `total`, and the per-window counts add up.
    fn check_shape(&self, primary: usize, total: usize) -> Result<(), AccelerationError> {
        let counted: usize = self.window_columns.iter().sum();
        if self.v.len() != self.w.len() || counted != self.v.len() {
            return Err(AccelerationError::State {
                reason: format!("{} V and {} W columns, {counted} counted by window", self.v.len(), self.w.len()),
            });
        }
        self.v.iter().try_for_each(|c| check_state_len("a V column", c.len(), primary))?;
        self.w.iter().try_for_each(|c| check_state_len("a W column", c.len(), total))
    }

    /// Drops all columns of the oldest window; returns how many.
    fn drop_oldest_window(&mut self, spare: &mut Vec<Vec<f64>>) -> usize {
        let n = self.window_columns.pop_back().unwrap_or(0);
        for _ in 0..n {
            spare.extend(self.v.pop_back().into_iter().chain(self.w.pop_back()));
        }
        n
    }
}

/// IQN-ILS's memory: the columns (V, W, per window) with their backup, the last iteration's
/// residual and values, where in the window and run it is, and the preconditioner.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct IqnIlsState {
    columns: Columns,
    backup: Option<Columns>,
    old_primary_residual: Vec<f64>,
    old_returned: Vec<f64>,
    first_iteration: bool,
    first_window: bool,
    deleted: usize,
    dropped: usize,
    preconditioner: Preconditioner,
    /// QR2 and QR3's followed factorization and the weights it was built with.
    qr: ColumnQrState,
    qr_weights: Vec<f64>,
}

#[derive(Debug, Clone)]
pub struct IqnIls {
    layout: DataLayout,
    settings: IqnIlsSettings,
    preconditioner: Preconditioner,
    columns: Columns,
    /// Columns kept for a window that converges in one iteration when no windows are reused.
    backup: Option<Columns>,
    old_primary_residual: Vec<f64>,
    old_returned: Vec<f64>,
    first_iteration: bool,
    first_window: bool,
    deleted: usize,
    dropped: usize,
    primary_values: Vec<f64>,
    primary_residual: Vec<f64>,
    /// IQN-IMVJ's inverse Jacobian of the previous windows; `None` for IQN-ILS.
    jacobian: Option<JacobianMemory>,
    /// QR2 and QR3: the factorization of the preconditioned V, updated column by column.
    qr: ColumnQr,
    /// The preconditioner's weights when `qr` was built.
    qr_weights: Vec<f64>,
    /// Vectors of dropped columns, reused for new ones.
    spare: Vec<Vec<f64>>,
    /// Buffers of one step, kept so that a step allocates nothing.
    sent_primary: Vec<f64>,
    weighted: Vec<f64>,
    rhs: Vec<f64>,
    coefficients: Vec<f64>,
    unexplained: Vec<f64>,
}

impl IqnIls {
    /// `layout` must mark the primary fields (at least one entry).
    pub(crate) fn new(layout: DataLayout, settings: IqnIlsSettings, preconditioner: Preconditioner) -> Self {
        let mut columns = Columns::default();
        columns.window_columns.push_front(0);
        Self {
            layout,
            settings,
            preconditioner,
            columns,
            backup: None,
            old_primary_residual: Vec::new(),
            old_returned: Vec::new(),
            first_iteration: true,
            first_window: true,
            deleted: 0,
            dropped: 0,
            primary_values: Vec::new(),
            primary_residual: Vec::new(),
            jacobian: None,
            qr: ColumnQr::default(),
            qr_weights: Vec::new(),
            spare: Vec::new(),
            sent_primary: Vec::new(),
            weighted: Vec::new(),
            rhs: Vec::new(),
            coefficients: Vec::new(),
            unexplained: Vec::new(),
        }
    }

    /// IQN-IMVJ: IQN-ILS on top of the inverse Jacobian kept in `jacobian`.
    pub(crate) fn with_jacobian(
        layout: DataLayout,
        settings: IqnIlsSettings,
        preconditioner: Preconditioner,
        jacobian: JacobianMemory,
    ) -> Self {
        Self { jacobian: Some(jacobian), ..Self::new(layout, settings, preconditioner) }
    }

    fn method(&self) -> &'static str {
        if self.jacobian.is_some() {
            "iqn-imvj"
        } else {
            "iqn-ils"
        }
    }

    fn relaxes_this_iteration(&self) -> bool {
        self.first_iteration && (self.first_window || self.settings.enforce_initial_relaxation)
    }

    fn compute_primary(&mut self, sent: &[f64], returned: &[f64]) {
        self.layout.gather_primary(returned, &mut self.primary_values);
        self.layout.gather_primary(sent, &mut self.sent_primary);
        self.primary_residual.clear();
        self.primary_residual.extend(self.primary_values.iter().zip(&self.sent_primary).map(|(x, s)| x - s));
    }

    /// Adds the column pair of this and the previous iteration of the same window, then stores
    /// this iteration's residual and returned values (preCICE's updateDifferenceMatrices).
    fn update_difference_matrices(&mut self, returned: &[f64]) {
        if !self.first_iteration {
            let mut dv = self.spare.pop().unwrap_or_default();
            dv.clear();
            dv.extend(self.primary_residual.iter().zip(&self.old_primary_residual).map(|(a, b)| a - b));
            let mut dw = self.spare.pop().unwrap_or_default();
            dw.clear();
            dw.extend(returned.iter().zip(&self.old_returned).map(|(a, b)| a - b));
            // preCICE adds a column while there are no more columns than rows (all accelerated
            // values), so up to rows + 1; the filter (or a failed insertion) drops dependent ones.
            let limit = self.settings.max_used_iterations.min(self.layout.len() + 1);
            let at_limit = self.columns.len() >= limit;
            if let Some(j) = &mut self.jacobian {
                j.column_added(&dv, &dw);
            }
            self.follow_new_column(&dv);
            self.columns.push_newest(dv, dw);
            if at_limit {
                self.qr.delete_oldest();
                self.columns.pop_oldest(&mut self.spare);
                self.dropped += 1;
            }
        }
        self.old_primary_residual.clone_from(&self.primary_residual);
        self.old_returned.clear();
        self.old_returned.extend_from_slice(returned);
    }

    fn quasi_newton_step(&mut self, returned: &[f64], next: &mut [f64]) -> Result<(), AccelerationError> {
        let reuses_nothing = self.settings.time_windows_reused == 0 && !self.settings.enforce_initial_relaxation;
        if !self.first_window && self.columns.len() == 0 && reuses_nothing {
            if let Some(backup) = &self.backup {
                self.columns.clone_from(backup);
                self.qr.clear(false);
            }
        }
        self.preconditioner.update(false, &self.primary_values, &self.primary_residual);

        self.rhs.clone_from(&self.primary_residual);
        self.preconditioner.apply(&mut self.rhs);
        if !self.solve_least_squares() {
            return Err(AccelerationError::Degenerate {
                reason: format!("{}: the least-squares system of the kept columns is singular", self.method()),
            });
        }
        let c = &self.coefficients;

        next.copy_from_slice(returned);
        for (cj, wj) in c.iter().zip(&self.columns.w) {
            for (n, w) in next.iter_mut().zip(wj) {
                *n += cj * w;
            }
        }
        if let Some(j) = &self.jacobian {
            // x~ + W c - J (r + V c): J maps what the window's columns leave of the residual.
            let unexplained = &mut self.unexplained;
            unexplained.clear();
            unexplained.extend(self.primary_residual.iter().map(|r| -r));
            for (cj, vj) in c.iter().zip(&self.columns.v) {
                unexplained.iter_mut().zip(vj).for_each(|(u, v)| *u -= cj * v);
            }
            j.add_product(unexplained, next);
        }

        // With no reused windows, the last window's columns served this first step only.
        if self.first_iteration && reuses_nothing {
            if self.columns.len() > 0 {
                match &mut self.backup {
                    Some(backup) => backup.clone_from(&self.columns),
                    None => self.backup = Some(self.columns.clone()),
                }
            }
            if !self.first_window {
                self.clear_columns();
                self.columns.window_columns.push_front(0);
            }
        }
        Ok(())
    }
}

impl IqnIls {
    /// QR2's limit where `qr` holds the factorization (QR2 and QR3, followed column by
    /// column); `None` where V is factorized afresh by least_squares (no filter, QR1).
    fn followed_limit(&self) -> Option<f64> {
        match self.settings.filter {
            Filter::Qr2 { limit } | Filter::Qr3 { limit } => Some(limit),
            Filter::None | Filter::Qr1 { .. } => None,
        }
    }

    /// A new newest column `dv` goes into the followed factorization (QR2, QR3; preconditioned).
    fn follow_new_column(&mut self, dv: &[f64]) {
        if self.followed_limit().is_none() {
            return;
        }
        if self.qr_weights.as_slice() != self.preconditioner.weights() {
            self.qr.clear(false);
        }
        self.weighted.clear();
        self.weighted.extend_from_slice(dv);
        self.preconditioner.apply(&mut self.weighted);
        self.qr.push_front(&self.weighted);
    }

    fn clear_columns(&mut self) {
        self.columns.clear(&mut self.spare);
        self.qr.clear(true);
    }

    /// Factorizes the preconditioned V newest to oldest, leaving out (deleting) the columns
    /// that fail QR2's test against the kept newer ones.
    fn rebuild_qr(&mut self, limit: f64) {
        self.qr.clear(true);
        self.qr_weights.clear();
        self.qr_weights.extend_from_slice(self.preconditioner.weights());
        let mut j = 0;
        while j < self.columns.len() {
            self.weighted.clear();
            self.weighted.extend_from_slice(&self.columns.v[j]);
            self.preconditioner.apply(&mut self.weighted);
            if self.qr.push_back(&self.weighted, limit) {
                j += 1;
            } else {
                self.columns.remove(j, &mut self.spare);
                self.deleted += 1;
            }
        }
    }

    /// QR2's decisions on the followed factorization, whose |R_jj| is the part of v_j
    /// orthogonal to the newer columns. QR2 deletes the first column that fails the test (a
    /// Givens update) and tests on from there: it keeps and drops the columns that preCICE's
    /// rebuild newest to oldest does, with a different rounding. QR3 rebuilds when a column
    /// fails (preCICE), so the scenes that use it by default keep their results bit for bit.
    /// Both rebuild when the factorization could not follow a change (a column without an
    /// orthogonal part, new weights, restored state).
    fn filter_followed(&mut self, limit: f64) {
        let followed =
            self.qr.follows(self.columns.len()) && self.qr_weights.as_slice() == self.preconditioner.weights();
        let rebuilds_on_failure = matches!(self.settings.filter, Filter::Qr3 { .. });
        if !followed || (rebuilds_on_failure && self.qr.first_failing(limit, 0).is_some()) {
            self.rebuild_qr(limit);
            return;
        }
        let mut from = 0;
        while let Some(j) = self.qr.first_failing(limit, from) {
            self.qr.delete(j);
            self.columns.remove(j, &mut self.spare);
            self.deleted += 1;
            from = j;
        }
    }

    /// Filters V and solves min |P V c + rhs| for `coefficients` (V's order); false if the
    /// kept columns' system is singular.
    fn solve_least_squares(&mut self) -> bool {
        match self.followed_limit() {
            Some(limit) => {
                self.filter_followed(limit);
                self.qr.coefficients(&self.rhs, &mut self.coefficients)
            }
            None => match self.filter_columns().coefficients(&self.rhs) {
                Some(c) => {
                    self.coefficients = c;
                    true
                }
                None => false,
            },
        }
    }

    /// The filtered pseudo-inverse (V^T V)^-1 V^T of the preconditioned V (IQN-IMVJ).
    fn filtered_pseudo_inverse(&mut self) -> Option<DMatrix<f64>> {
        match self.followed_limit() {
            Some(limit) => {
                self.filter_followed(limit);
                self.qr.pseudo_inverse(self.layout.primary_len())
            }
            None => self.filter_columns().pseudo_inverse(),
        }
    }

    /// The preconditioned V factorized afresh and filtered; the rejected columns leave V and W
    /// (counted as deleted).
    fn filter_columns(&mut self) -> Filtered {
        let rows = self.layout.primary_len();
        let mut v = DMatrix::<f64>::zeros(rows, self.columns.len());
        for (j, col) in self.columns.v.iter().enumerate() {
            let mut weighted = col.clone();
            self.preconditioner.apply(&mut weighted);
            v.set_column(j, &nalgebra::DVector::from_vec(weighted));
        }
        let filtered = filter(&v, self.settings.filter);
        for &i in filtered.removed.iter().rev() {
            self.columns.remove(i, &mut self.spare);
            self.deleted += 1;
        }
        filtered
    }

    /// IQN-IMVJ at the end of a window: the filtered columns' secant information goes into J
    /// (with the weights of this window, before the preconditioner's end-of-window update).
    fn pass_columns_to_jacobian(&mut self) {
        if self.jacobian.is_none() {
            return;
        }
        let primary = self.layout.primary_len();
        let z = match self.filtered_pseudo_inverse() {
            Some(z) => z,
            None => DMatrix::zeros(0, primary),
        };
        let preconditioner = &self.preconditioner;
        let weigh = |x: &mut [f64]| preconditioner.apply(x);
        let z = weighted_pseudo_inverse(&z, &weigh, primary);
        let as_matrix = |columns: &VecDeque<Vec<f64>>, rows: usize| {
            let mut m = DMatrix::<f64>::zeros(rows, columns.len());
            for (j, c) in columns.iter().enumerate() {
                m.set_column(j, &nalgebra::DVector::from_column_slice(c));
            }
            m
        };
        let v = as_matrix(&self.columns.v, primary);
        let w = as_matrix(&self.columns.w, self.layout.len());
        if let Some(j) = &mut self.jacobian {
            j.window_converged(&v, &w, &z, &weigh);
        }
    }

    fn core_state(&self) -> IqnIlsState {
        IqnIlsState {
            columns: self.columns.clone(),
            backup: self.backup.clone(),
            old_primary_residual: self.old_primary_residual.clone(),
            old_returned: self.old_returned.clone(),
            first_iteration: self.first_iteration,
            first_window: self.first_window,
            deleted: self.deleted,
            dropped: self.dropped,
            preconditioner: self.preconditioner.clone(),
            qr: self.qr.state(),
            qr_weights: self.qr_weights.clone(),
        }
    }

    fn restore_core(&mut self, s: IqnIlsState) -> Result<(), AccelerationError> {
        let (primary, total) = (self.layout.primary_len(), self.layout.len());
        s.columns.check_shape(primary, total)?;
        if let Some(b) = &s.backup {
            b.check_shape(primary, total)?;
        }
        if !s.old_primary_residual.is_empty() {
            check_state_len("the last primary residual", s.old_primary_residual.len(), primary)?;
        }
        if !s.old_returned.is_empty() {
            check_state_len("the last returned values", s.old_returned.len(), total)?;
        }
        self.preconditioner.check_same_shape(&s.preconditioner)?;
        self.qr.restore(s.qr, primary, s.columns.len()).map_err(|reason| AccelerationError::State { reason })?;
        self.columns = s.columns;
        self.backup = s.backup;
        self.old_primary_residual = s.old_primary_residual;
        self.old_returned = s.old_returned;
        self.first_iteration = s.first_iteration;
        self.first_window = s.first_window;
        self.deleted = s.deleted;
        self.dropped = s.dropped;
        self.preconditioner = s.preconditioner;
        self.qr_weights = s.qr_weights;
        Ok(())
    }
}

/// IQN-IMVJ's memory: IQN-ILS's and the inverse Jacobian of the previous windows.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct IqnImvjState {
    core: IqnIlsState,
    jacobian: JacobianState,
}

impl Acceleration for IqnIls {
    fn accelerate(&mut self, sent: &[f64], returned: &[f64], next: &mut [f64]) -> Result<(), AccelerationError> {
        check_inputs(&self.layout, sent, returned, next)?;
        if self.first_iteration {
            self.deleted = 0;
            self.dropped = 0;
        }
        self.compute_primary(sent, returned);
        self.update_difference_matrices(returned);
        if self.relaxes_this_iteration() {
            relax(self.settings.initial_relaxation, sent, returned, next);
        } else {
            self.quasi_newton_step(returned, next)?;
        }
        self.first_iteration = false;
        self.layout.check_finite("next", next)
    }

    fn window_converged(&mut self, sent: &[f64], returned: &[f64]) -> Result<(), AccelerationError> {
        self.layout.check_len("sent", sent)?;
        self.layout.check_len("returned", returned)?;
        self.compute_primary(sent, returned);
        self.update_difference_matrices(returned);
        if self.columns.window_columns.front() == Some(&0) {
            self.columns.window_columns.pop_front();
        }
        // A first window that converged in its first iteration leaves nothing to reuse: the
        // next window starts with relaxation again (preCICE).
        self.pass_columns_to_jacobian();
        if !self.first_iteration {
            self.first_window = false;
        }
        self.preconditioner.update(true, &self.primary_values, &self.primary_residual);

        if self.settings.time_windows_reused == 0 {
            if self.settings.enforce_initial_relaxation {
                self.clear_columns();
            }
        } else if self.columns.window_columns.len() > self.settings.time_windows_reused {
            for _ in 0..self.columns.window_columns.back().copied().unwrap_or(0) {
                self.qr.delete_oldest();
            }
            self.dropped += self.columns.drop_oldest_window(&mut self.spare);
        }
        self.columns.window_columns.push_front(0);
        self.first_iteration = true;
        Ok(())
    }

    fn stats(&self) -> AccelerationStats {
        AccelerationStats { columns: self.columns.len(), deleted: self.deleted, dropped: self.dropped }
    }

    fn state(&self) -> AccelerationState {
        match &self.jacobian {
            None => AccelerationState::IqnIls(self.core_state()),
            Some(j) => AccelerationState::IqnImvj(IqnImvjState { core: self.core_state(), jacobian: j.state() }),
        }
    }

    fn restore_state(&mut self, state: AccelerationState) -> Result<(), AccelerationError> {
        match (state, self.jacobian.is_some()) {
            (AccelerationState::IqnIls(s), false) => self.restore_core(s),
            (AccelerationState::IqnImvj(s), true) => {
                // Check both parts before anything changes.
                let mut jacobian = self.jacobian.clone();
                if let Some(j) = &mut jacobian {
                    j.restore(s.jacobian)?;
                }
                self.restore_core(s.core)?;
                self.jacobian = jacobian;
                Ok(())
            }
            (state, _) => Err(state.mismatch(self.method())),
        }
    }
}
