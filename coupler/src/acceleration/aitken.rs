//! Aitken's dynamic under-relaxation, as preCICE does it.
//!
//! w_k = -w_{k-1} r_{k-1}.(r_k - r_{k-1}) / |r_k - r_{k-1}|^2 on the primary residual (weighted
//! per field when there is more than one primary field); the first iteration of a window uses
//! sign(w_prev) min(w_init, |w_prev|). The factor relaxes all fields.

use super::preconditioner::Preconditioner;
use super::relaxation::{check_inputs, relax};
use super::{check_state_len, Acceleration, AccelerationError, AccelerationState, AccelerationStats, DataLayout};

/// Aitken's memory between windows: the factor and the preconditioner (the residuals of the
/// last iteration are kept too, so that a restore is exact at any point).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AitkenState {
    factor: f64,
    iteration: usize,
    old_residual: Vec<f64>,
    old_values: Vec<f64>,
    preconditioner: Preconditioner,
}

#[derive(Debug, Clone)]
pub struct Aitken {
    layout: DataLayout,
    initial_relaxation: f64,
    factor: f64,
    iteration: usize,
    /// Primary residual of the previous iteration of this window.
    old_residual: Vec<f64>,
    /// Returned primary values of the previous iteration (for the preconditioner at the end).
    old_values: Vec<f64>,
    preconditioner: Preconditioner,
    scratch_values: Vec<f64>,
    scratch_residual: Vec<f64>,
}

impl Aitken {
    /// `layout` must mark the primary fields.
    pub(crate) fn new(layout: DataLayout, initial_relaxation: f64, preconditioner: Preconditioner) -> Self {
        Self {
            layout,
            initial_relaxation,
            factor: initial_relaxation,
            iteration: 0,
            old_residual: Vec::new(),
            old_values: Vec::new(),
            preconditioner,
            scratch_values: Vec::new(),
            scratch_residual: Vec::new(),
        }
    }

    /// The factor used in the last iteration.
    pub fn factor(&self) -> f64 {
        self.factor
    }

    fn primary_residual(&mut self, sent: &[f64], returned: &[f64]) {
        self.layout.gather_primary(returned, &mut self.scratch_values);
        let mut sent_primary = Vec::new();
        self.layout.gather_primary(sent, &mut sent_primary);
        self.scratch_residual.clear();
        self.scratch_residual.extend(self.scratch_values.iter().zip(&sent_primary).map(|(x, s)| x - s));
    }

    fn uses_preconditioner(&self) -> bool {
        self.preconditioner.fields() > 1
    }
}

impl Acceleration for Aitken {
    fn accelerate(&mut self, sent: &[f64], returned: &[f64], next: &mut [f64]) -> Result<(), AccelerationError> {
        check_inputs(&self.layout, sent, returned, next)?;
        self.primary_residual(sent, returned);
        if self.uses_preconditioner() {
            self.preconditioner.update(false, &self.scratch_values, &self.scratch_residual);
        }
        if self.iteration == 0 {
            self.factor = self.factor.signum() * self.initial_relaxation.min(self.factor.abs());
        } else {
            let mut delta: Vec<f64> =
                self.scratch_residual.iter().zip(&self.old_residual).map(|(r, o)| r - o).collect();
            let mut old = self.old_residual.clone();
            if self.uses_preconditioner() {
                self.preconditioner.apply(&mut delta);
                self.preconditioner.apply(&mut old);
            }
            let numerator: f64 = old.iter().zip(&delta).map(|(a, b)| a * b).sum();
            let denominator: f64 = delta.iter().map(|d| d * d).sum();
            let at_fixed_point = self.scratch_residual.iter().all(|r| *r == 0.0);
            if denominator == 0.0 && at_fixed_point {
                // already a fixed point (min_iterations asks for more): any factor gives x~,
                // keep the current one for the next window
            } else if denominator == 0.0 {
                return Err(AccelerationError::Degenerate {
                    reason: "Aitken: the residual did not change between two iterations".to_string(),
                });
            } else {
                // the factor changes by -cos(r_old, dr) |r_old| / |dr|: it collapses when the
                // residual's change is near orthogonal to the residual
                let old_norm = old.iter().map(|a| a * a).sum::<f64>().sqrt();
                let cosine = numerator / (old_norm * denominator.sqrt());
                tracing::trace!(cosine, residual = old_norm, change = denominator.sqrt(), "aitken secant");
                self.factor *= -numerator / denominator;
            }
        }
        tracing::debug!(factor = self.factor, iteration = self.iteration, "aitken");
        relax(self.factor, sent, returned, next);
        std::mem::swap(&mut self.old_residual, &mut self.scratch_residual);
        std::mem::swap(&mut self.old_values, &mut self.scratch_values);
        self.iteration += 1;
        self.layout.check_finite("next", next)
    }

    fn window_converged(&mut self, _sent: &[f64], _returned: &[f64]) -> Result<(), AccelerationError> {
        if self.uses_preconditioner() && self.iteration > 0 {
            self.preconditioner.update(true, &self.old_values, &self.old_residual);
        }
        self.iteration = 0;
        Ok(())
    }

    fn stats(&self) -> AccelerationStats {
        AccelerationStats::default()
    }

    fn state(&self) -> AccelerationState {
        AccelerationState::Aitken(AitkenState {
            factor: self.factor,
            iteration: self.iteration,
            old_residual: self.old_residual.clone(),
            old_values: self.old_values.clone(),
            preconditioner: self.preconditioner.clone(),
        })
    }

    fn restore_state(&mut self, state: AccelerationState) -> Result<(), AccelerationError> {
        let AccelerationState::Aitken(s) = state else { return Err(state.mismatch("aitken")) };
        let primary = self.layout.primary_len();
        for (what, v) in [("old residual", &s.old_residual), ("old values", &s.old_values)] {
            if !v.is_empty() {
                check_state_len(what, v.len(), primary)?;
            }
        }
        self.preconditioner.check_same_shape(&s.preconditioner)?;
        self.factor = s.factor;
        self.iteration = s.iteration;
        self.old_residual = s.old_residual;
        self.old_values = s.old_values;
        self.preconditioner = s.preconditioner;
        Ok(())
    }
}
