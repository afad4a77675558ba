//! Convergence measures on the un-accelerated residual r = x~ - x of one field (global L2
//! norms), as preCICE measures them. A window has converged when every criterion has (or one
//! marked `suffices`);
//! `min_iterations` is the scheme's business.

use serde::{Deserialize, Serialize};

use crate::acceleration::InvalidSetting;

/// One entry of `[coupling] convergence = [...]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConvergenceCriterion {
    /// Name of the exchanged field the criterion watches. Required.
    pub data: String,
    /// What is compared with `limit`. Required.
    pub measure: Measure,
    /// Threshold: dimensionless for `relative` and `residual-relative`, in the field's unit
    /// for `absolute`. Required, > 0.
    pub limit: f64,
    /// When true, this criterion alone converges the window once it is met (preCICE's
    /// `suffices`). Default false: the window needs all criteria.
    #[serde(default)]
    pub suffices: bool,
}

/// How the residual norm is turned into the number compared with the limit. The decisions
/// are preCICE's (3.x, `AbsoluteConvergenceMeasure`, `RelativeConvergenceMeasure`,
/// `ResidualRelativeConvergenceMeasure`), comparisons included.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Measure {
    /// Converged when |r| <= limit; the value is |r|.
    Absolute,
    /// Converged when |r| <= limit |x~|; the value is |r| / |x~|. With |x~| = 0 only r = 0
    /// converges; the value is then 0 (0/0) or infinite.
    Relative,
    /// Converged when |r_k| < limit |r_1| (strictly, as preCICE), r_1 the residual of the
    /// window's first iteration; the value is |r_k| / |r_1|. A first residual of exactly zero
    /// never converges (preCICE: 0 < 0 is false; the value is infinite): the window then runs
    /// to `max_iterations` unless another criterion that `suffices` ends it.
    ResidualRelative,
}

impl ConvergenceCriterion {
    /// Checks `limit`; the key is relative to this entry.
    pub fn validate(&self) -> Result<(), InvalidSetting> {
        if self.limit.is_finite() && self.limit > 0.0 {
            Ok(())
        } else {
            Err(InvalidSetting::new("limit", self.limit, "a positive finite number"))
        }
    }
}

/// Mismatched slices or an unknown field. (Values are checked finite once, on arrival, by
/// the scheme.)
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConvergenceError {
    #[error("field '{field}': sent has {sent} entries, returned has {returned}")]
    Length { field: String, sent: usize, returned: usize },
    #[error("convergence criterion on field '{field}', which is not exchanged")]
    UnknownField { field: String },
}

/// The verdict of one criterion in one iteration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Assessment {
    /// The number compared with the limit (what the convergence log shows).
    pub value: f64,
    /// |r|, the L2 norm of the residual.
    pub residual_norm: f64,
    pub converged: bool,
}

/// Evaluates one criterion; remembers the first residual of the window.
#[derive(Debug, Clone)]
pub struct CriterionMonitor {
    criterion: ConvergenceCriterion,
    first_residual_norm: Option<f64>,
}

impl CriterionMonitor {
    pub fn new(criterion: ConvergenceCriterion) -> Self {
        Self { criterion, first_residual_norm: None }
    }

    pub fn criterion(&self) -> &ConvergenceCriterion {
        &self.criterion
    }

    /// Forgets the first residual (call at the start of every window).
    pub fn start_window(&mut self) {
        self.first_residual_norm = None;
    }

    /// Measures r = returned - sent of the criterion's field.
    pub fn assess(&mut self, sent: &[f64], returned: &[f64]) -> Result<Assessment, ConvergenceError> {
        let field = &self.criterion.data;
        if sent.len() != returned.len() {
            return Err(ConvergenceError::Length { field: field.clone(), sent: sent.len(), returned: returned.len() });
        }
        let residual_norm = sent.iter().zip(returned).map(|(s, r)| (r - s) * (r - s)).sum::<f64>().sqrt();
        let limit = self.criterion.limit;
        // The decisions in preCICE's multiplied-out form, so that rounding at the threshold
        // falls the same way.
        let (value, converged) = match self.criterion.measure {
            Measure::Absolute => (residual_norm, residual_norm <= limit),
            Measure::Relative => {
                let norm = l2(returned);
                (ratio(residual_norm, norm), residual_norm <= limit * norm)
            }
            Measure::ResidualRelative => {
                let first = *self.first_residual_norm.get_or_insert(residual_norm);
                let value = if first > 0.0 { residual_norm / first } else { f64::INFINITY };
                (value, residual_norm < limit * first)
            }
        };
        Ok(Assessment { value, residual_norm, converged })
    }
}

/// All criteria of a coupling scheme.
#[derive(Debug, Clone)]
pub struct ConvergenceMonitor {
    monitors: Vec<CriterionMonitor>,
}

/// The verdicts of all criteria in one iteration, in the order of the criteria.
#[derive(Debug, Clone, PartialEq)]
pub struct IterationAssessment {
    pub assessments: Vec<Assessment>,
    /// True when every criterion converged (and there is at least one), or one that
    /// `suffices` did.
    pub converged: bool,
}

impl ConvergenceMonitor {
    pub fn new(criteria: &[ConvergenceCriterion]) -> Self {
        Self { monitors: criteria.iter().cloned().map(CriterionMonitor::new).collect() }
    }

    pub fn criteria(&self) -> impl Iterator<Item = &ConvergenceCriterion> {
        self.monitors.iter().map(|m| m.criterion())
    }

    pub fn start_window(&mut self) {
        self.monitors.iter_mut().for_each(CriterionMonitor::start_window);
    }

    /// `field(name)` gives (sent, returned) of an exchanged field.
    pub fn assess<'a>(
        &mut self,
        field: impl Fn(&str) -> Option<(&'a [f64], &'a [f64])>,
    ) -> Result<IterationAssessment, ConvergenceError> {
        let mut assessments = Vec::with_capacity(self.monitors.len());
        for m in &mut self.monitors {
            let name = &m.criterion().data;
            let (sent, returned) = field(name).ok_or_else(|| ConvergenceError::UnknownField { field: name.clone() })?;
            assessments.push(m.assess(sent, returned)?);
        }
        let all = !assessments.is_empty() && assessments.iter().all(|a| a.converged);
        let sufficient = self.monitors.iter().zip(&assessments).any(|(m, a)| m.criterion().suffices && a.converged);
        let converged = all || sufficient;
        Ok(IterationAssessment { assessments, converged })
    }
}

fn l2(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// numerator / denominator, with 0/0 = 0 and x/0 = infinity for x > 0.
fn ratio(numerator: f64, denominator: f64) -> f64 {
    if denominator > 0.0 {
        numerator / denominator
    } else if numerator == 0.0 {
        0.0
    } else {
        f64::INFINITY
    }
}
