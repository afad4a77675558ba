//! What a study measured: per level its values and their errors (against the finest level,
//! exact values and the Richardson extrapolation), computed from the levels' runs alone.

use std::collections::BTreeMap;

use super::richardson::{Extrapolation, NoExtrapolation};
use crate::batch::child_runs::ChildRun;

/// A study's results: what its report (table, CSV, plot) shows.
#[derive(Debug, Clone)]
pub struct StudyResults {
    /// summary.json keys, in the study's order.
    pub quantities: Vec<String>,
    /// Exact values of some of the quantities (SI units).
    pub analytic: BTreeMap<String, f64>,
    /// Ratio of the spacings of consecutive levels.
    pub refinement_ratio: f64,
    /// Per quantity, the Richardson extrapolation of the three finest levels.
    pub extrapolations: Vec<Result<Extrapolation, NoExtrapolation>>,
    /// Per level, coarsest first.
    pub levels: Vec<LevelResult>,
}

impl StudyResults {
    /// The results of these runs (one per level, coarsest first).
    pub fn new(
        quantities: &[String],
        analytic: &BTreeMap<String, f64>,
        refinement_ratio: f64,
        runs: &[ChildRun],
    ) -> StudyResults {
        let extrapolations = extrapolations(quantities, refinement_ratio, runs);
        let levels = level_results(quantities, analytic, &extrapolations, runs);
        StudyResults {
            quantities: quantities.to_vec(),
            analytic: analytic.clone(),
            refinement_ratio,
            extrapolations,
            levels,
        }
    }
}

/// |value - reference| / |reference|; `None` when either is missing or not finite.
pub fn relative_error(value: Option<f64>, reference: Option<f64>) -> Option<f64> {
    match (value, reference) {
        (Some(v), Some(r)) if v.is_finite() && r.is_finite() && r != 0.0 => Some((v - r).abs() / r.abs()),
        _ => None,
    }
}

/// One level's results: its values and their errors, per quantity in the study's order.
#[derive(Debug, Clone)]
pub struct LevelResult {
    pub run: ChildRun,
    pub values: Vec<Option<f64>>,
    /// Against the finest level (0 for the finest itself; `None` if either run failed).
    pub error_finest: Vec<Option<f64>>,
    /// Against the study's exact value, where it gives one.
    pub error_analytic: Vec<Option<f64>>,
    /// Against the Richardson-extrapolated value of the three finest levels, where there is one.
    pub error_extrapolated: Vec<Option<f64>>,
    /// Roache's grid convergence index of this level's value against its next coarser level
    /// (relative): for the two finest levels, the fine levels of the pairs that gave the order.
    pub gci: Vec<Option<f64>>,
}

/// Per quantity, the Richardson extrapolation of the three finest levels (all completed).
fn extrapolations(
    quantities: &[String],
    refinement_ratio: f64,
    runs: &[ChildRun],
) -> Vec<Result<Extrapolation, NoExtrapolation>> {
    let finest = &runs[runs.len().saturating_sub(3)..];
    quantities
        .iter()
        .map(|q| {
            let values: Option<Vec<f64>> = finest
                .iter()
                .map(|r| if r.completed() { r.value(q).filter(|v| v.is_finite()) } else { None })
                .collect();
            match values {
                Some(v) => Extrapolation::from_levels(&v, refinement_ratio),
                None => Err(NoExtrapolation::TooFewLevels),
            }
        })
        .collect()
}

/// The errors of every level from the runs (in the levels' order, the finest last).
fn level_results(
    quantities: &[String],
    analytic: &BTreeMap<String, f64>,
    extrapolated: &[Result<Extrapolation, NoExtrapolation>],
    runs: &[ChildRun],
) -> Vec<LevelResult> {
    let value = |run: &ChildRun, q: &str| if run.completed() { run.value(q) } else { None };
    let finest = runs.last();
    runs.iter()
        .enumerate()
        .map(|(i, run)| {
            let values: Vec<Option<f64>> = quantities.iter().map(|q| value(run, q)).collect();
            let error_finest = quantities
                .iter()
                .zip(&values)
                .map(|(q, v)| relative_error(*v, finest.and_then(|f| value(f, q))))
                .collect();
            let error_analytic =
                quantities.iter().zip(&values).map(|(q, v)| relative_error(*v, analytic.get(q).copied())).collect();
            let error_extrapolated = values
                .iter()
                .zip(extrapolated)
                .map(|(v, e)| relative_error(*v, e.as_ref().ok().map(|e| e.value)))
                .collect();
            // Roache's GCI belongs to the fine level of each pair of the three finest levels,
            // where the observed order was measured
            let coarser = i.checked_sub(1).filter(|_| i + 2 >= runs.len()).map(|c| &runs[c]);
            let gci = quantities
                .iter()
                .zip(&values)
                .zip(extrapolated)
                .map(|((q, v), e)| match (v, coarser.and_then(|c| value(c, q)), e) {
                    (Some(fine), Some(coarse), Ok(e)) => e.gci(*fine, coarse),
                    _ => None,
                })
                .collect();
            LevelResult { run: run.clone(), values, error_finest, error_analytic, error_extrapolated, gci }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::batch::child_runs::Outcome;

    fn run(label: &str, completed: bool, pressure: f64, fill: Option<f64>) -> ChildRun {
        let summary = serde_json::json!({ "max_pressure_pa": pressure, "fill_time_s": fill, "wall_time_s": 1.0 });
        ChildRun {
            label: label.into(),
            dir: label.into(),
            outcome: if completed { Outcome::Completed } else { Outcome::Failed("diverged".into()) },
            summary: summary.as_object().cloned(),
            process_time_s: 1.0,
        }
    }

    #[test]
    fn errors_are_relative_to_the_finest_level_and_the_exact_values() {
        let quantities = ["max_pressure_pa".to_string(), "fill_time_s".to_string()];
        let analytic = BTreeMap::from([("fill_time_s".to_string(), 10.0)]);
        let runs = [run("a", true, 2.2e6, Some(10.5)), run("b", false, 2.0e6, Some(10.0)), run("c", true, 2.0e6, None)];
        let results = StudyResults::new(&quantities, &analytic, 2.0, &runs).levels;
        let close = |a: Option<f64>, b: f64| a.is_some_and(|a| (a - b).abs() < 1e-12);
        assert!(close(results[0].error_finest[0], 0.1), "{:?}", results[0].error_finest);
        assert_eq!(results[0].error_finest[1], None, "the finest never filled");
        assert!(close(results[0].error_analytic[1], 0.05));
        assert_eq!(results[0].error_analytic[0], None, "no exact pressure given");
        assert_eq!(results[1].values, [None, None], "a failed level has no values");
        assert!(close(results[2].error_finest[0], 0.0));
    }
}
