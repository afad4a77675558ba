//! Convergence measures on hand-computed vectors.

#![allow(clippy::unwrap_used)] // in tests a failed unwrap is a failed test

use coupler::convergence::{ConvergenceCriterion, ConvergenceError, ConvergenceMonitor, CriterionMonitor, Measure};

fn criterion(measure: Measure, limit: f64) -> ConvergenceCriterion {
    ConvergenceCriterion { data: "p".to_string(), measure, limit, suffices: false }
}

// returned = [0, 3, 4] (|x~| = 5), sent = [0, 3, 3.9] -> r = [0, 0, 0.1], |r| = 0.1.
const SENT: [f64; 3] = [0.0, 3.0, 3.9];
const RETURNED: [f64; 3] = [0.0, 3.0, 4.0];

// Tolerance 1e-15: one subtraction and one square root of exact decimals.
const TOL: f64 = 1e-15;

#[test]
fn absolute_measure_is_the_residual_norm() {
    let mut m = CriterionMonitor::new(criterion(Measure::Absolute, 0.1 + 1e-12));
    let a = m.assess(&SENT, &RETURNED).unwrap();
    assert!((a.value - 0.1).abs() < TOL && (a.residual_norm - 0.1).abs() < TOL);
    assert!(a.converged);
    let mut strict = CriterionMonitor::new(criterion(Measure::Absolute, 0.099));
    assert!(!strict.assess(&SENT, &RETURNED).unwrap().converged);
}

#[test]
fn relative_measure_divides_by_the_returned_norm() {
    let mut m = CriterionMonitor::new(criterion(Measure::Relative, 0.021));
    let a = m.assess(&SENT, &RETURNED).unwrap();
    assert!((a.value - 0.02).abs() < TOL, "{}", a.value);
    assert!(a.converged);
    let mut strict = CriterionMonitor::new(criterion(Measure::Relative, 0.019));
    assert!(!strict.assess(&SENT, &RETURNED).unwrap().converged);
}

#[test]
fn relative_measure_with_zero_returned_values() {
    let mut m = CriterionMonitor::new(criterion(Measure::Relative, 1e-5));
    let both_zero = m.assess(&[0.0, 0.0], &[0.0, 0.0]).unwrap();
    assert_eq!((both_zero.value, both_zero.converged), (0.0, true));
    let moved_to_zero = m.assess(&[1.0, 0.0], &[0.0, 0.0]).unwrap();
    assert_eq!((moved_to_zero.value, moved_to_zero.converged), (f64::INFINITY, false));
}

#[test]
fn residual_relative_measure_uses_the_windows_first_residual() {
    let mut m = CriterionMonitor::new(criterion(Measure::ResidualRelative, 0.3));
    // First iteration: |r_1| = 0.1 -> ratio 1.
    let first = m.assess(&SENT, &RETURNED).unwrap();
    assert!((first.value - 1.0).abs() < TOL && !first.converged);
    // Second: r = [0, 0.04, -0.03], |r| = 0.05 -> 0.5.
    let second = m.assess(&[1.0, 1.0, 1.0], &[1.0, 1.04, 0.97]).unwrap();
    assert!((second.value - 0.5).abs() < 1e-14, "{}", second.value);
    // Third: |r| = 0.025 -> 0.25 <= 0.3.
    let third = m.assess(&[0.0, 0.0, 0.0], &[0.0, 0.015, 0.02]).unwrap();
    assert!((third.value - 0.25).abs() < 1e-14 && third.converged, "{}", third.value);
    // A new window measures against its own first residual again.
    m.start_window();
    let new_first = m.assess(&[0.0, 0.0, 0.0], &[0.0, 0.015, 0.02]).unwrap();
    assert!((new_first.value - 1.0).abs() < TOL);
}

/// preCICE's comparisons at the threshold itself (values exact in binary): absolute and
/// relative converge at equality (<=), residual-relative does not (<).
#[test]
fn comparisons_at_the_limit_follow_precice() {
    // |r| = 2 exactly
    let absolute = CriterionMonitor::new(criterion(Measure::Absolute, 2.0)).assess(&[2.0], &[4.0]).unwrap();
    assert!(absolute.converged, "absolute: 2 <= 2");
    let relative = CriterionMonitor::new(criterion(Measure::Relative, 0.5)).assess(&[2.0], &[4.0]).unwrap();
    assert!(relative.converged, "relative: 2 <= 0.5 * 4");
    let mut residual_relative = CriterionMonitor::new(criterion(Measure::ResidualRelative, 0.5));
    residual_relative.assess(&[0.0], &[4.0]).unwrap(); // r_1 = 4
    let at_limit = residual_relative.assess(&[2.0], &[4.0]).unwrap();
    assert_eq!(at_limit.value, 0.5);
    assert!(!at_limit.converged, "residual-relative: 2 < 0.5 * 4 is false");
    let below = residual_relative.assess(&[2.0], &[3.999]).unwrap();
    assert!(below.converged);
}

/// A window whose first residual is exactly zero never converges on residual-relative
/// (preCICE: |r_k| < limit * 0 is false), not even when later residuals are zero; the value is
/// infinite. The window then runs to max_iterations unless a sufficient criterion ends it.
#[test]
fn residual_relative_with_a_zero_first_residual_never_converges() {
    let mut m = CriterionMonitor::new(criterion(Measure::ResidualRelative, 0.5));
    for returned in [[1.0, 2.0], [1.0, 2.0], [1.5, 2.0]] {
        let a = m.assess(&[1.0, 2.0], &returned).unwrap();
        assert!(!a.converged && a.value == f64::INFINITY, "{returned:?}: {a:?}");
    }
    m.start_window();
    let fresh = m.assess(&[1.0, 2.0], &[1.5, 2.0]).unwrap();
    assert_eq!(fresh.value, 1.0, "a new window has its own first residual");
}

#[test]
fn a_window_converges_when_all_criteria_do() {
    let criteria = [
        ConvergenceCriterion { data: "p".to_string(), measure: Measure::Relative, limit: 0.03, suffices: false },
        ConvergenceCriterion { data: "a".to_string(), measure: Measure::Absolute, limit: 1e-3, suffices: false },
    ];
    let mut monitor = ConvergenceMonitor::new(&criteria);
    let a_sent = [1.0, 1.0];
    let close = [1.0, 1.0005];
    let far = [1.0, 1.1];
    let both = monitor
        .assess(|name| match name {
            "p" => Some((&SENT[..], &RETURNED[..])),
            "a" => Some((&a_sent[..], &close[..])),
            _ => None,
        })
        .unwrap();
    assert!(both.converged && both.assessments.len() == 2);
    let one = monitor
        .assess(|name| match name {
            "p" => Some((&SENT[..], &RETURNED[..])),
            "a" => Some((&a_sent[..], &far[..])),
            _ => None,
        })
        .unwrap();
    assert!(!one.converged && one.assessments[0].converged && !one.assessments[1].converged);

    let mut unknown = ConvergenceMonitor::new(&[criterion(Measure::Absolute, 1.0)]);
    let err = unknown.assess(|_| None).unwrap_err();
    assert_eq!(err, ConvergenceError::UnknownField { field: "p".to_string() });
}

#[test]
fn criteria_parse_and_validate() {
    #[derive(serde::Deserialize)]
    struct Coupling {
        convergence: Vec<ConvergenceCriterion>,
    }
    let c: Coupling = toml::from_str(
        r#"convergence = [ { data = "displacement", measure = "relative", limit = 1e-4 },
                           { data = "force", measure = "residual-relative", limit = 1e-3 } ]"#,
    )
    .unwrap();
    assert_eq!(c.convergence[1].measure, Measure::ResidualRelative);
    assert!(c.convergence.iter().all(|c| c.validate().is_ok()));
    let bad = ConvergenceCriterion { data: "x".to_string(), measure: Measure::Absolute, limit: -1.0, suffices: false };
    assert_eq!(bad.validate().unwrap_err().key, "limit");
    assert!(toml::from_str::<Coupling>(
        r#"convergence = [ { data = "x", measure = "relative", limit = 1e-4, stric = true } ]"#
    )
    .is_err());
    assert!(
        toml::from_str::<Coupling>(r#"convergence = [ { data = "x", measure = "relativ", limit = 1e-4 } ]"#).is_err()
    );
}

/// A criterion marked `suffices` converges the window on its own (preCICE's semantics).
#[test]
fn a_sufficient_criterion_converges_the_window_alone() {
    let criteria = [
        ConvergenceCriterion { data: "p".to_string(), measure: Measure::Relative, limit: 0.03, suffices: true },
        ConvergenceCriterion { data: "a".to_string(), measure: Measure::Absolute, limit: 1e-3, suffices: false },
    ];
    let mut monitor = ConvergenceMonitor::new(&criteria);
    let a_sent = [1.0, 1.0];
    let a_far = [1.0, 1.1];
    let p_far = [0.0, 3.0, 5.0];
    let verdict = monitor
        .assess(|name| match name {
            "p" => Some((&SENT[..], &RETURNED[..])),
            "a" => Some((&a_sent[..], &a_far[..])),
            _ => None,
        })
        .unwrap();
    assert!(verdict.converged && !verdict.assessments[1].converged);
    let verdict = monitor
        .assess(|name| match name {
            "p" => Some((&SENT[..], &p_far[..])),
            "a" => Some((&a_sent[..], &a_far[..])),
            _ => None,
        })
        .unwrap();
    assert!(!verdict.converged);
}
