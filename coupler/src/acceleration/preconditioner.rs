//! Per-field weights that balance the primary fields in V and the residual (preCICE's
//! preconditioners). Weights act on the primary vector only.

use std::num::NonZeroU32;

use super::config::PreconditionerConfig;

/// Norms below this count as zero: the field's weight is then left as it was (preCICE warns
/// and does the same; its `NUMERICAL_ZERO_DIFFERENCE` is 1e-14).
const ZERO_NORM: f64 = 1e-14;

/// A weight renewed with the threshold rule only when it changes by more than this factor
/// (preCICE: "more than one order of magnitude").
const THRESHOLD_FACTOR: f64 = 10.0;

#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
enum Rule {
    Constant,
    Value { first_update_pending: bool },
    Residual,
    ResidualSum { update_on_threshold: bool, sums: Vec<f64>, completed_windows: usize },
}

#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub(crate) struct Preconditioner {
    rule: Rule,
    /// Lengths of the primary fields, in order.
    lengths: Vec<usize>,
    /// One weight per primary field.
    weights: Vec<f64>,
    freeze_after: Option<u32>,
    completed_windows: u32,
    frozen: bool,
}

impl Preconditioner {
    /// `names` and `lengths` are the primary fields in order.
    pub(crate) fn new(config: &PreconditionerConfig, names: &[&str], lengths: Vec<usize>) -> Self {
        let n = lengths.len();
        let mut weights = vec![1.0; n];
        let (rule, freeze_after) = match config {
            PreconditionerConfig::Constant { scaling } => {
                for (w, name) in weights.iter_mut().zip(names) {
                    *w = 1.0 / scaling.get(*name).copied().unwrap_or(1.0);
                }
                (Rule::Constant, None)
            }
            PreconditionerConfig::Value { freeze_after } => {
                (Rule::Value { first_update_pending: true }, freeze_after.map(NonZeroU32::get))
            }
            PreconditionerConfig::Residual { freeze_after } => (Rule::Residual, freeze_after.map(NonZeroU32::get)),
            PreconditionerConfig::ResidualSum { update_on_threshold, freeze_after } => (
                Rule::ResidualSum {
                    update_on_threshold: *update_on_threshold,
                    sums: vec![0.0; n],
                    completed_windows: 0,
                },
                freeze_after.map(NonZeroU32::get),
            ),
        };
        Self { rule, lengths, weights, freeze_after, completed_windows: 0, frozen: false }
    }

    /// Renews the weights. `window_complete` is false in a coupling iteration, true when the
    /// window has converged; `values` are the returned primary values, `residual` the primary
    /// residual of that iteration.
    pub(crate) fn update(&mut self, window_complete: bool, values: &[f64], residual: &[f64]) {
        if self.frozen {
            return;
        }
        if window_complete {
            self.completed_windows += 1;
            if self.freeze_after.is_some_and(|n| self.completed_windows >= n) {
                self.frozen = true;
            }
        }
        let Self { rule, lengths, weights, .. } = self;
        let lengths = lengths.as_slice();
        match rule {
            Rule::Constant => {}
            Rule::Value { first_update_pending } => {
                if window_complete || *first_update_pending {
                    *first_update_pending = false;
                    set_inverse_norms(weights, &block_norms(lengths, values));
                }
            }
            Rule::Residual => {
                if !window_complete {
                    set_inverse_norms(weights, &block_norms(lengths, residual));
                }
            }
            Rule::ResidualSum { update_on_threshold, sums, completed_windows } => {
                if window_complete {
                    *completed_windows += 1;
                    sums.iter_mut().for_each(|s| *s = 0.0);
                    return;
                }
                let norms = block_norms(lengths, residual);
                let total = norms.iter().map(|n| n * n).sum::<f64>().sqrt();
                if total > ZERO_NORM {
                    for (s, n) in sums.iter_mut().zip(&norms) {
                        *s += n / total;
                    }
                }
                let renew = *completed_windows == 0
                    || !*update_on_threshold
                    || sums.iter().zip(weights.iter()).any(|(s, w)| {
                        if *s <= ZERO_NORM {
                            return false;
                        }
                        let change = (1.0 / s) / w;
                        !(1.0 / THRESHOLD_FACTOR..=THRESHOLD_FACTOR).contains(&change)
                    });
                if renew {
                    for (w, s) in weights.iter_mut().zip(sums.iter()) {
                        if *s > ZERO_NORM {
                            *w = 1.0 / s;
                        }
                    }
                }
            }
        }
    }

    /// Multiplies a primary-length vector by the weights, field by field.
    pub(crate) fn apply(&self, v: &mut [f64]) {
        let mut offset = 0;
        for (len, w) in self.lengths.iter().zip(&self.weights) {
            v[offset..offset + len].iter_mut().for_each(|x| *x *= w);
            offset += len;
        }
    }

    /// One weight per primary field, in order.
    pub(crate) fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// Number of primary fields.
    pub(crate) fn fields(&self) -> usize {
        self.lengths.len()
    }

    /// A saved preconditioner fits when it weighs the same fields by the same rule.
    pub(crate) fn check_same_shape(&self, saved: &Preconditioner) -> Result<(), super::AccelerationError> {
        let same_rule = std::mem::discriminant(&self.rule) == std::mem::discriminant(&saved.rule);
        if saved.lengths != self.lengths || saved.weights.len() != self.weights.len() || !same_rule {
            return Err(super::AccelerationError::State {
                reason: format!(
                    "preconditioner of fields sized {:?} ({:?}), this one has {:?} ({:?})",
                    saved.lengths, saved.rule, self.lengths, self.rule
                ),
            });
        }
        Ok(())
    }
}

fn block_norms(lengths: &[usize], v: &[f64]) -> Vec<f64> {
    let mut offset = 0;
    lengths
        .iter()
        .map(|len| {
            let n = v[offset..offset + len].iter().map(|x| x * x).sum::<f64>().sqrt();
            offset += len;
            n
        })
        .collect()
}

fn set_inverse_norms(weights: &mut [f64], norms: &[f64]) {
    for (w, n) in weights.iter_mut().zip(norms) {
        if *n >= ZERO_NORM {
            *w = 1.0 / n;
        }
    }
}
