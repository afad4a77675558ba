//! Constant relaxation, Aitken and the plain fixed-point iteration on scalar linear maps
//! x = a x + b (root b / (1 - a)), where the iterates are known in closed form.

#![allow(clippy::unwrap_used)] // in tests a failed unwrap is a failed test

use coupler::acceleration::{build, Acceleration, AccelerationConfig, DataLayout, PreconditionerConfig};

fn scalar_layout() -> DataLayout {
    DataLayout::new().with_block("x", 1, true)
}

fn aitken(initial_relaxation: f64) -> Box<dyn Acceleration> {
    let config = AccelerationConfig::Aitken {
        initial_relaxation,
        data: vec![],
        preconditioner: PreconditionerConfig::default(),
    };
    build(&config, scalar_layout()).unwrap()
}

fn step(acc: &mut dyn Acceleration, sent: f64, returned: f64) -> f64 {
    let mut next = [0.0];
    acc.accelerate(&[sent], &[returned], &mut next).unwrap();
    next[0]
}

/// Error of constant relaxation on x = a x + b: e_{k+1} = (1 - w (1 - a)) e_k.
#[test]
fn constant_relaxation_contracts_at_the_predicted_rate() {
    for (a, b, w) in [(0.5, 1.0, 0.5), (-0.8, 2.0, 0.3), (-3.0, 1.0, 0.4), (0.9, 0.5, 1.6)] {
        let root = b / (1.0 - a);
        let mut acc = build(&AccelerationConfig::Constant { relaxation: w }, scalar_layout()).unwrap();
        let predicted: f64 = 1.0 - w * (1.0 - a);
        let mut x = root + 1.0;
        for _ in 0..8 {
            let next = step(acc.as_mut(), x, a * x + b);
            let observed = (next - root) / (x - root);
            // Tolerance 1e-9 relative: the error shrinks to ~1e-3, so rounding of x - root
            // (~1e-16 / 1e-3) dominates.
            assert!(
                (observed - predicted).abs() < 1e-9 * predicted.abs().max(1.0),
                "a {a} w {w}: {observed} vs {predicted}"
            );
            x = next;
        }
        assert!(predicted.abs() < 1.0, "the chosen cases all contract");
    }
}

#[test]
fn no_acceleration_passes_the_returned_values_on() {
    let mut acc = build(&AccelerationConfig::None, scalar_layout()).unwrap();
    assert_eq!(step(acc.as_mut(), 3.0, 7.5), 7.5);
}

/// Aitken on a scalar linear map: the first step relaxes with w_0, the second gets
/// w_1 = 1 / (1 - a) and lands on the root (the secant through two residuals is exact).
#[test]
fn aitken_reaches_the_root_of_a_scalar_linear_map_in_two_steps() {
    for (a, b, w0) in [(0.5, 1.0, 0.5), (3.0, -2.0, 0.1), (-2.0, 4.0, 0.7), (0.99, 0.01, 0.3)] {
        let root = b / (1.0 - a);
        let mut acc = aitken(w0);
        let x1 = 0.25;
        let x2 = step(acc.as_mut(), x1, a * x1 + b);
        // Tolerance 1e-15 relative: x1 + w0 (x~ - x1) evaluated once.
        assert!((x2 - (x1 + w0 * (a * x1 + b - x1))).abs() < 1e-15 * x2.abs().max(1.0));
        let x3 = step(acc.as_mut(), x2, a * x2 + b);
        // Exact in exact arithmetic. Rounding: the residuals carry errors ~eps X (X the size of
        // the values), so w_1 = -w_0 r_1 / (r_2 - r_1) has relative error ~eps X / |r_2 - r_1|
        // and x3 = x2 + w_1 r_2 an absolute one ~|w_1 r_2| eps X / |r_2 - r_1|; factor 100 margin.
        let r1 = a * x1 + b - x1;
        let r2 = a * x2 + b - x2;
        let scale = x1.abs().max(root.abs()).max(b.abs()).max(1.0);
        let tolerance = 100.0 * f64::EPSILON * scale * (1.0 + (r2 / (1.0 - a)).abs() / (r2 - r1).abs());
        assert!((x3 - root).abs() < tolerance, "a {a}: {x3} vs root {root}, tolerance {tolerance}");
    }
}

/// The first iteration of a later window uses sign(w_prev) min(w_init, |w_prev|), w_prev the
/// last factor of the previous window (here 1 / (1 - a)).
#[test]
fn aitken_first_iteration_of_later_windows() {
    for (a, w0) in [(0.5, 0.5), (3.0, 0.3), (-2.0, 0.5), (0.2, 0.9)] {
        let b = 1.0;
        let mut acc = aitken(w0);
        let x1 = 0.0;
        let x2 = step(acc.as_mut(), x1, a * x1 + b);
        let x3 = step(acc.as_mut(), x2, a * x2 + b);
        acc.window_converged(&[x3], &[a * x3 + b]).unwrap();
        let w_prev: f64 = 1.0 / (1.0 - a);
        let expected = w_prev.signum() * w0.min(w_prev.abs());
        let (sent, returned) = (1.0, 3.0);
        let observed = (step(acc.as_mut(), sent, returned) - sent) / (returned - sent);
        // Tolerance 1e-12: w_prev comes from the secant formula, rounding only.
        assert!((observed - expected).abs() < 1e-12, "a {a}: {observed} vs {expected}");
    }
}

/// Aitken relaxes secondary fields with the factor of the primary ones.
#[test]
fn aitken_relaxes_secondary_data_with_the_primary_factor() {
    let layout = DataLayout::new().with_block("x", 1, true).with_block("v", 2, false);
    let config = AccelerationConfig::Aitken {
        initial_relaxation: 0.4,
        data: vec!["x".to_string()],
        preconditioner: PreconditionerConfig::default(),
    };
    let mut acc = build(&config, layout).unwrap();
    let mut next = [0.0; 3];
    acc.accelerate(&[0.0, 1.0, 2.0], &[1.0, 3.0, 2.0], &mut next).unwrap();
    // w = 0.4 on all fields: [0 + 0.4, 1 + 0.4 * 2, 2].
    assert!((next[0] - 0.4).abs() < 1e-15 && (next[1] - 1.8).abs() < 1e-15 && next[2] == 2.0, "{next:?}");
    // Second iteration: the primary residual goes 1 -> 0.5, so w = -0.4 * 1 * (-0.5) / 0.25 = 0.8.
    acc.accelerate(&[0.0, 1.0, 2.0], &[0.5, 2.0, 4.0], &mut next).unwrap();
    let w = 0.8;
    let expected = [w * 0.5, 1.0 + w * 1.0, 2.0 + w * 2.0];
    for (n, e) in next.iter().zip(expected) {
        assert!((n - e).abs() < 1e-14, "{next:?} vs {expected:?}");
    }
}
