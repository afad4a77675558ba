//! IQN-ILS against hand-computed values, the secant property on linear problems, filters,
//! column bookkeeping (reuse, column limit) and preconditioner scaling invariance.

#![allow(clippy::unwrap_used)] // in tests a failed unwrap is a failed test

use coupler::acceleration::{
    build, Acceleration, AccelerationConfig, AccelerationError, DataLayout, FilterConfig, PreconditionerConfig,
};
use nalgebra::{DMatrix, DVector};

/// Deterministic pseudo-random numbers in [-1, 1) (64-bit LCG, Knuth's constants).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
    fn vector(&mut self, n: usize) -> Vec<f64> {
        (0..n).map(|_| self.next()).collect()
    }
}

fn iqn(data: &[&str], relaxation: f64, max_used: usize, reused: usize, filter: FilterConfig) -> AccelerationConfig {
    iqn_with(data, relaxation, max_used, reused, filter, PreconditionerConfig::default())
}

fn iqn_with(
    data: &[&str],
    relaxation: f64,
    max_used: usize,
    reused: usize,
    filter: FilterConfig,
    preconditioner: PreconditionerConfig,
) -> AccelerationConfig {
    AccelerationConfig::IqnIls {
        data: data.iter().map(|s| s.to_string()).collect(),
        initial_relaxation: relaxation,
        enforce_initial_relaxation: false,
        max_used_iterations: std::num::NonZeroUsize::new(max_used).expect("at least one column"),
        time_windows_reused: reused,
        filter,
        preconditioner,
    }
}

fn step(acc: &mut dyn Acceleration, sent: &[f64], returned: &[f64]) -> Vec<f64> {
    let mut next = vec![0.0; sent.len()];
    acc.accelerate(sent, returned, &mut next).expect("finite data");
    next
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// The golden values of reference/elastic-tube-1d/README.md (preCICE's serial acceleration
/// test): primary vector d (4 values), secondary scalar f.
#[test]
fn golden_two_iterations_with_secondary_data() {
    let layout = DataLayout::new().with_block("d", 4, true).with_block("f", 1, false);
    let mut acc = build(&iqn(&["d"], 0.01, 50, 8, FilterConfig::default()), layout).unwrap();
    let x0 = [1.0, 1.0, 1.0, 1.0, 0.2];

    let first = step(acc.as_mut(), &x0, &[1.0, 2.0, 3.0, 4.0, 0.1]);
    // Tolerance 1e-12: the README's values are exact decimals of the formulas; rounding ~1e-16.
    let expected_first = [1.0, 1.01, 1.02, 1.03, 0.199];
    assert!(max_abs_diff(&first, &expected_first) < 1e-12, "{first:?}");

    // The test keeps x0 as the sent values of the second iteration (as preCICE's test does).
    let second = step(acc.as_mut(), &x0, &[10.0, 10.0, 10.0, 10.0, 0.199]);
    let expected_second =
        [-0.565217391304349, 0.608695652173912, 1.78260869565217, 2.95652173913043, 0.0827826086956522];
    // Tolerance 1e-12: the README prints 15 significant digits (last digit +-1e-14).
    assert!(max_abs_diff(&second, &expected_second) < 1e-12, "{second:?}");
    assert_eq!(acc.stats().columns, 1);
}

/// Random affine map x -> A x + b with a known root (solved with LU).
fn affine_problem(rng: &mut Lcg, n: usize, spread: f64) -> (DMatrix<f64>, DVector<f64>, DVector<f64>) {
    let a = DMatrix::from_fn(n, n, |_, _| spread * rng.next());
    let b = DVector::from_vec(rng.vector(n));
    let root = (DMatrix::identity(n, n) - &a).lu().solve(&b).expect("I - A regular");
    (a, b, root)
}

fn apply(a: &DMatrix<f64>, b: &DVector<f64>, x: &[f64]) -> Vec<f64> {
    (a * DVector::from_column_slice(x) + b).as_slice().to_vec()
}

/// Secant property: on x = A x + b in R^n, the quasi-Newton iterate after n columns is the
/// root, i.e. the (n+1)-th accelerate call returns it (GMRES-equivalence of IQN-ILS on linear
/// problems), while the n-th does not yet. Maps with spectral radius above 1 included.
#[test]
fn linear_fixed_point_root_after_n_plus_one_iterations() {
    for (seed, n, spread) in [(1, 3, 0.9), (2, 5, 1.5), (3, 8, 0.6), (4, 8, 2.0)] {
        let mut rng = Lcg(seed);
        let (a, b, root) = affine_problem(&mut rng, n, spread);
        let layout = DataLayout::new().with_block("x", n, true);
        let mut acc = build(&iqn(&["x"], 0.1, 100, 8, FilterConfig::None), layout).unwrap();
        let mut sent = vec![0.0; n];
        let mut distances = Vec::new();
        for _ in 0..n + 1 {
            let returned = apply(&a, &b, &sent);
            sent = step(acc.as_mut(), &sent, &returned);
            distances.push(max_abs_diff(&sent, root.as_slice()) / root.amax());
        }
        // Tolerance 1e-10 relative: exact in exact arithmetic, rounding grows with cond(I - A).
        assert!(distances[n] < 1e-10, "n = {n}: distances {distances:?}");
        assert!(distances[n - 1] > 1e-6, "n = {n}: converged too early, distances {distances:?}");
    }
}

/// Reuse: the columns of a window that spans R^n give the exact root of the next window's
/// affine problem (same A, new b) in its first, quasi-Newton iteration; with
/// `enforce_initial_relaxation` the first iteration is a plain relaxation instead.
#[test]
fn reused_columns_give_the_next_windows_root_in_one_step() {
    let n = 6;
    for (reused, enforce) in [(1, false), (0, false), (3, false), (3, true)] {
        let mut rng = Lcg(11);
        let (a, b, _) = affine_problem(&mut rng, n, 1.2);
        let b2 = DVector::from_vec(rng.vector(n));
        let root2 = (DMatrix::identity(n, n) - &a).lu().solve(&b2).unwrap();
        let layout = DataLayout::new().with_block("x", n, true);
        let mut config = iqn(&["x"], 0.1, 100, reused, FilterConfig::None);
        if let AccelerationConfig::IqnIls { enforce_initial_relaxation, .. } = &mut config {
            *enforce_initial_relaxation = enforce;
        }
        let mut acc = build(&config, layout).unwrap();
        let mut sent = vec![0.0; n];
        for _ in 0..n + 1 {
            let returned = apply(&a, &b, &sent);
            sent = step(acc.as_mut(), &sent, &returned);
        }
        let returned = apply(&a, &b, &sent);
        acc.window_converged(&sent, &returned).unwrap();
        // n + 1 pairs in the window in n rows: preCICE keeps up to rows + 1 columns (it adds
        // one while there are no more columns than rows); the next step's filter drops one.
        assert_eq!(acc.stats().columns, n + 1, "reused {reused}");
        assert_eq!(acc.stats().dropped, 0, "reused {reused}");

        let start = returned;
        let returned2 = apply(&a, &b2, &start);
        let first = step(acc.as_mut(), &start, &returned2);
        let distance = max_abs_diff(&first, root2.as_slice()) / root2.amax();
        if enforce {
            let relaxed: Vec<f64> = start.iter().zip(&returned2).map(|(s, r)| s + 0.1 * (r - s)).collect();
            // Tolerance 1e-14: x + 0.1 (x~ - x) evaluated the same way, rounding only.
            assert!(max_abs_diff(&first, &relaxed) < 1e-14);
            assert!(distance > 1e-3);
        } else {
            // Tolerance 1e-10 relative, as in the secant test.
            assert!(distance < 1e-10, "reused {reused}: distance {distance}");
        }
        // No reused windows: the last window's columns served the first step only. Otherwise
        // the step's filter (none: a failed QR insertion) dropped the dependent column.
        let expected_columns = match (reused, enforce) {
            (0, _) => 0,
            (_, true) => n + 1,
            (_, false) => n,
        };
        assert_eq!(acc.stats().columns, expected_columns, "reused {reused} enforce {enforce}");
    }
}

/// Runs `windows` windows of `iterations` iterations with random returned values (so the
/// columns are independent) and gives the stats after each window.
fn run_windows(config: &AccelerationConfig, n: usize, windows: usize, iterations: usize) -> Vec<(usize, usize, usize)> {
    let layout = DataLayout::new().with_block("x", n, true).with_block("y", 2, false);
    let mut acc = build(config, layout).unwrap();
    let mut rng = Lcg(5);
    let mut sent = rng.vector(n + 2);
    let mut out = Vec::new();
    for _ in 0..windows {
        for _ in 0..iterations - 1 {
            let returned = rng.vector(n + 2);
            sent = step(acc.as_mut(), &sent, &returned);
        }
        let returned = rng.vector(n + 2);
        acc.window_converged(&sent, &returned).unwrap();
        let s = acc.stats();
        out.push((s.columns, s.deleted, s.dropped));
        sent = returned;
    }
    out
}

/// A window of k iterations adds k - 1 columns; with R reused windows, the oldest window's
/// columns are dropped when R + 1 windows are stored.
#[test]
fn time_windows_reused_drops_the_oldest_window() {
    for (reused, iterations) in [(2, 3), (1, 4), (3, 2)] {
        let stats = run_windows(&iqn(&["x"], 0.1, 100, reused, FilterConfig::None), 40, 6, iterations);
        let per_window = iterations - 1;
        for (w, &(columns, deleted, dropped)) in stats.iter().enumerate() {
            let stored = (w + 1).min(reused);
            assert_eq!(columns, stored * per_window, "R {reused}, window {}", w + 1);
            assert_eq!(deleted, 0);
            let expect_drop = if w + 1 > reused { per_window } else { 0 };
            assert_eq!(dropped, expect_drop, "R {reused}, window {}", w + 1);
        }
    }
}

/// time_windows_reused = 0: only the last window's columns are kept at convergence.
#[test]
fn no_reuse_keeps_only_the_last_window() {
    let stats = run_windows(&iqn(&["x"], 0.1, 100, 0, FilterConfig::None), 40, 4, 4);
    for &(columns, _, _) in &stats {
        assert_eq!(columns, 3);
    }
}

/// max_used_iterations caps the columns; each column beyond it drops the oldest.
#[test]
fn max_used_iterations_caps_the_columns() {
    for (max_used, iterations) in [(3, 7), (5, 6), (2, 10)] {
        let stats = run_windows(&iqn(&["x"], 0.1, max_used, 10, FilterConfig::None), 40, 1, iterations);
        let added = iterations - 1;
        assert_eq!(stats[0].0, max_used.min(added));
        assert_eq!(stats[0].2, added.saturating_sub(max_used));
    }
}

/// Three iterations whose last residual difference is 2 d + delta e (e orthogonal to d) after
/// d: the older column's part orthogonal to the newer one has relative size
/// ~ delta |e| / |d| for QR2 and |R_11| / |R|_F for QR1. Returns (next, columns, deleted).
fn dependent_columns_case(filter: FilterConfig, delta: f64) -> (Vec<f64>, usize, usize, Vec<f64>) {
    let layout = DataLayout::new().with_block("x", 4, true);
    let mut acc = build(&iqn(&["x"], 0.5, 100, 8, filter), layout).unwrap();
    let d = [1.0, 2.0, 0.0, 1.0];
    let e = [0.0, 0.0, 1.0, 0.0];
    let sent = [0.0; 4];
    let r1 = [1.0, 1.0, 1.0, 1.0];
    let r2: Vec<f64> = r1.iter().zip(&d).map(|(r, d)| r + d).collect();
    // The older column is d; the newer is 2 d + delta e, so d's orthogonal part is ~ delta/2.
    let r3: Vec<f64> = r2.iter().zip(&d).zip(&e).map(|((r, d), e)| r + 2.0 * d + delta * e).collect();
    step(acc.as_mut(), &sent, &r1);
    step(acc.as_mut(), &sent, &r2);
    let next = step(acc.as_mut(), &sent, &r3);
    let s = acc.stats();
    (next, s.columns, s.deleted, r3)
}

#[test]
fn qr_filters_drop_a_dependent_column() {
    // Without a filter the newer column (2 d) cannot be inserted after d and is dropped; the
    // filters drop the older d. Both leave the same span, hence the same step.
    for filter in [
        FilterConfig::None,
        FilterConfig::Qr1 { limit: 1e-6 },
        FilterConfig::Qr2 { limit: 1e-2 },
        FilterConfig::Qr3 { limit: 1e-2 },
    ] {
        let (next, columns, deleted, r3) = dependent_columns_case(filter.clone(), 0.0);
        assert_eq!((columns, deleted), (1, 1), "{filter:?}");
        // One column v = 2 d (= w, sent is constant): c = -(v.r3)/(v.v), next = r3 + w c.
        let v = [2.0, 4.0, 0.0, 2.0];
        let c = -(v.iter().zip(&r3).map(|(a, b)| a * b).sum::<f64>()) / v.iter().map(|a| a * a).sum::<f64>();
        let expected: Vec<f64> = r3.iter().zip(&v).map(|(r, v)| r + c * v).collect();
        // Tolerance 1e-12: a 4x1 least-squares problem, rounding only.
        assert!(max_abs_diff(&next, &expected) < 1e-12, "{filter:?}: {next:?} vs {expected:?}");
    }
}

/// The filters' thresholds: QR2 compares the orthogonal part with the column's own norm,
/// QR1 compares |R_ii| with |R|_F.
#[test]
fn qr_filter_thresholds() {
    let delta = 0.01;
    // |d| = sqrt(6); newer column u = 2 d + delta e, older d. Orthogonal part of d w.r.t. u:
    // |d| sin(angle) = |d| * delta |e| / |u| * ... computed exactly below.
    let d: DVector<f64> = DVector::from_vec(vec![1.0, 2.0, 0.0, 1.0]);
    let u: DVector<f64> = DVector::from_vec(vec![2.0, 4.0, delta, 2.0]);
    let orthogonal = (&d - &u * (u.dot(&d) / u.dot(&u))).norm();
    let qr2_ratio = orthogonal / d.norm();
    let qr1_ratio = orthogonal / f64::sqrt(u.norm_squared() + d.norm_squared());
    // QR3 tests QR2's criterion (on the Householder QR) and decides alike
    for (limit, dropped) in [(qr2_ratio * 1.5, true), (qr2_ratio / 1.5, false)] {
        for filter in [FilterConfig::Qr2 { limit }, FilterConfig::Qr3 { limit }] {
            let (_, columns, deleted, _) = dependent_columns_case(filter.clone(), delta);
            assert_eq!((columns, deleted), if dropped { (1, 1) } else { (2, 0) }, "{filter:?}");
        }
    }
    for (limit, dropped) in [(qr1_ratio * 1.5, true), (qr1_ratio / 1.5, false)] {
        let (_, columns, deleted, _) = dependent_columns_case(FilterConfig::Qr1 { limit }, delta);
        assert_eq!((columns, deleted), if dropped { (1, 1) } else { (2, 0) }, "QR1 limit {limit}");
    }
}

/// Two primary fields; the second is expressed in a unit 1e6 times smaller (values x 1e6).
/// Runs two windows of an affine problem and returns the sent iterates.
fn scaled_run(preconditioner: &PreconditionerConfig, scale: f64) -> Vec<Vec<f64>> {
    let n = 4;
    let mut rng = Lcg(21);
    let (a, b, _) = affine_problem(&mut rng, 2 * n, 0.8);
    let b2 = DVector::from_vec(rng.vector(2 * n));
    let s = DVector::from_fn(2 * n, |i, _| if i < n { 1.0 } else { scale });
    let to_scaled = |x: &[f64]| -> Vec<f64> { x.iter().zip(s.iter()).map(|(x, s)| x * s).collect() };
    let to_plain = |x: &[f64]| -> Vec<f64> { x.iter().zip(s.iter()).map(|(x, s)| x / s).collect() };
    let layout = DataLayout::new().with_block("a", n, true).with_block("b", n, true);
    let config = iqn_with(&["a", "b"], 0.1, 100, 8, FilterConfig::Qr2 { limit: 1e-3 }, preconditioner.clone());
    let mut acc = build(&config, layout).unwrap();
    let mut sent = to_scaled(&rng.vector(2 * n));
    let mut iterates = Vec::new();
    for rhs in [&b, &b2] {
        for _ in 0..5 {
            let returned = to_scaled(&apply(&a, rhs, &to_plain(&sent)));
            sent = step(acc.as_mut(), &sent, &returned);
            iterates.push(to_plain(&sent));
        }
        let returned = to_scaled(&apply(&a, rhs, &to_plain(&sent)));
        acc.window_converged(&sent, &returned).unwrap();
        sent = returned;
    }
    iterates
}

#[test]
fn value_and_residual_preconditioners_are_scaling_invariant() {
    let scale = 1e6;
    let mut scaling = std::collections::BTreeMap::new();
    scaling.insert("b".to_string(), scale);
    let cases = [
        (PreconditionerConfig::Value { freeze_after: None }, PreconditionerConfig::Value { freeze_after: None }),
        (PreconditionerConfig::Residual { freeze_after: None }, PreconditionerConfig::Residual { freeze_after: None }),
        (
            PreconditionerConfig::Constant { scaling: Default::default() },
            PreconditionerConfig::Constant { scaling: scaling.clone() },
        ),
    ];
    for (plain_config, scaled_config) in cases {
        let plain = scaled_run(&plain_config, 1.0);
        let scaled = scaled_run(&scaled_config, scale);
        for (p, s) in plain.iter().zip(&scaled) {
            // Tolerance 1e-9 relative: identical weighted systems up to rounding of the 1e6
            // scaling (about 1e-16 x conditioning of the small least-squares problems).
            assert!(max_abs_diff(p, s) < 1e-9 * norm(p), "{scaled_config:?}: {p:?} vs {s:?}");
        }
    }
    // Sensitivity check: without weights the scaled field dominates and the iterates differ.
    let unweighted = PreconditionerConfig::Constant { scaling: Default::default() };
    let plain = scaled_run(&unweighted, 1.0);
    let scaled = scaled_run(&unweighted, scale);
    let worst = plain.iter().zip(&scaled).map(|(p, s)| max_abs_diff(p, s) / norm(p)).fold(0.0, f64::max);
    assert!(worst > 1e-3, "unweighted run should not be scaling invariant, worst {worst}");
}

/// Received values are checked finite once, on arrival (the scheme); the accelerations check
/// what they compute: a relaxation step whose difference overflows (1e308 - (-1e308) = inf)
/// is named by field and index.
#[test]
fn a_non_finite_next_iterate_names_field_and_index() {
    let layout = DataLayout::new().with_block("displacement", 3, true).with_block("velocity", 2, false);
    let configs = [
        toml::from_str::<AccelerationConfig>("kind = \"aitken\"").unwrap(),
        iqn(&["displacement"], 0.1, 10, 2, FilterConfig::default()),
    ];
    for config in configs {
        let mut acc = build(&config, layout.clone()).unwrap();
        let sent = [0.0, 0.0, 0.0, 0.0, -1e308];
        let mut next = [0.0; 5];
        let err = acc.accelerate(&sent, &[1.0, 2.0, 3.0, 4.0, 1e308], &mut next).unwrap_err();
        assert!(
            matches!(&err, AccelerationError::NonFinite { role: "next", field, index: 1, .. } if field == "velocity"),
            "{config:?}: {err}"
        );
    }
}

/// QR2 (Gram-Schmidt newest first), QR3 (Householder when nothing fails QR2's test) and the
/// unfiltered path (insertion oldest first) solve the same least-squares problems when nothing
/// is filtered.
#[test]
fn qr2_without_rejections_equals_the_unfiltered_solve() {
    let run = |filter: FilterConfig| {
        let layout = DataLayout::new().with_block("x", 30, true).with_block("y", 2, false);
        let mut acc = build(&iqn(&["x"], 0.3, 100, 3, filter), layout).unwrap();
        let mut rng = Lcg(9);
        let mut sent = rng.vector(32);
        let mut iterates = Vec::new();
        for window in 0..4 {
            for _ in 0..5 {
                let returned = rng.vector(32);
                sent = step(acc.as_mut(), &sent, &returned);
                iterates.push(sent.clone());
            }
            let returned = rng.vector(32);
            acc.window_converged(&sent, &returned).unwrap();
            assert_eq!(acc.stats().deleted, 0, "window {window}");
            sent = returned;
        }
        iterates
    };
    let unfiltered = run(FilterConfig::None);
    let gram_schmidt = run(FilterConfig::Qr2 { limit: 1e-12 });
    let householder = run(FilterConfig::Qr3 { limit: 1e-12 });
    for ((u, g), h) in unfiltered.iter().zip(&gram_schmidt).zip(&householder) {
        // Tolerance 1e-10 relative: backward-stable solves of the same random, well
        // conditioned problems (up to 15 columns in 30 rows).
        assert!(max_abs_diff(u, g) < 1e-10 * norm(u));
        assert!(max_abs_diff(h, g) < 1e-10 * norm(h));
    }
}

/// One weighted least-squares step by SVD: next = x~ + W c, c = argmin |P (V c + r)|.
fn weighted_step(v: &[Vec<f64>], w: &[Vec<f64>], r: &[f64], returned: &[f64], weights: &[f64]) -> Vec<f64> {
    let rows = r.len();
    let pv = DMatrix::from_fn(rows, v.len(), |i, j| weights[i] * v[j][i]);
    let pr = DVector::from_fn(rows, |i, _| -weights[i] * r[i]);
    let c = pv.svd(true, true).solve(&pr, 1e-14).unwrap();
    let mut next = returned.to_vec();
    for (cj, wj) in c.iter().zip(w) {
        for (n, x) in next.iter_mut().zip(wj) {
            *n += cj * x;
        }
    }
    next
}

fn sub(a: &[f64], b: &[f64]) -> Vec<f64> {
    a.iter().zip(b).map(|(x, y)| x - y).collect()
}

/// Residual-sum weights 1 / sum_iterations(|r_field| / |r|): in the first window renewed every
/// iteration; later (update_on_threshold) only when one changes by more than a factor 10.
#[test]
fn residual_sum_weights_and_threshold() {
    let entry_weights = |r: &[f64]| -> Vec<f64> {
        let total = norm(r);
        let (na, nb) = (norm(&r[..2]), norm(&r[2..]));
        vec![total / na, total / na, total / nb, total / nb]
    };
    // Second-window returned values: field b 3x smaller (weights change < 10x: kept) or 100x
    // smaller than field a (change > 10x: renewed).
    for (y1, renewed) in [(vec![3.0, 0.0, 0.0, 1.0], false), (vec![100.0, 0.0, 0.0, 1.0], true)] {
        let layout = DataLayout::new().with_block("a", 2, true).with_block("b", 2, true);
        let preconditioner = PreconditionerConfig::ResidualSum { update_on_threshold: true, freeze_after: None };
        let mut acc = build(&iqn_with(&["a", "b"], 0.5, 100, 4, FilterConfig::None, preconditioner), layout).unwrap();
        let sent = [0.0; 4];
        let (x1, x2, x3) = (vec![1.0, 2.0, 1.0, -1.0], vec![2.0, 1.0, 2.0, 0.5], vec![0.5, 1.5, -1.0, 1.0]);
        step(acc.as_mut(), &sent, &x1);
        // First quasi-Newton step: weights from r2 alone (sent = 0, so r = x~ and W = V).
        let first_window_weights = entry_weights(&x2);
        let next = step(acc.as_mut(), &sent, &x2);
        let expected = weighted_step(&[sub(&x2, &x1)], &[sub(&x2, &x1)], &x2, &x2, &first_window_weights);
        // Tolerance 1e-12: 4x1 weighted least squares, rounding only.
        assert!(max_abs_diff(&next, &expected) < 1e-12, "{next:?} vs {expected:?}");
        acc.window_converged(&sent, &x3).unwrap();

        let next = step(acc.as_mut(), &sent, &y1);
        let columns = [sub(&x3, &x2), sub(&x2, &x1)];
        let weights = if renewed { entry_weights(&y1) } else { first_window_weights };
        let expected = weighted_step(&columns, &columns, &y1, &y1, &weights);
        assert!(max_abs_diff(&next, &expected) < 1e-12, "renewed {renewed}: {next:?} vs {expected:?}");
        let other =
            weighted_step(&columns, &columns, &y1, &y1, &if renewed { entry_weights(&x2) } else { entry_weights(&y1) });
        assert!(max_abs_diff(&next, &other) > 1e-6, "the two weightings must give different steps");
    }
}
