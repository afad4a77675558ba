//! IQN-IMVJ on affine fixed points, where the secant property gives the answers exactly: the
//! inverse Jacobian it carries across windows makes a later window's first step exact although
//! no columns are reused, and its restart modes fall back to IQN-ILS in the ways they promise.

#![allow(clippy::unwrap_used)] // in tests a failed unwrap is a failed test

use coupler::acceleration::{build, Acceleration, AccelerationConfig, DataLayout};
use nalgebra::{DMatrix, DVector};

const N: usize = 4;

/// x~ = A x + b with a fixed, non-symmetric A (spectral radius about 1.3, so plain iteration
/// diverges) and one b per window; returns the root of window `window`.
fn a_matrix() -> DMatrix<f64> {
    DMatrix::from_fn(N, N, |i, j| 0.9 * (((3 * i + 5 * j) % 7) as f64 - 3.0) / 3.0)
}

fn load(window: usize) -> DVector<f64> {
    DVector::from_fn(N, |i, _| 1.0 + i as f64 + 0.5 * ((window * 3 + i) as f64).sin())
}

fn returned(x: &[f64], window: usize) -> Vec<f64> {
    (a_matrix() * DVector::from_column_slice(x) + load(window)).as_slice().to_vec()
}

fn root(window: usize) -> Vec<f64> {
    (DMatrix::identity(N, N) - a_matrix()).lu().solve(&load(window)).unwrap().as_slice().to_vec()
}

fn distance(x: &[f64], window: usize) -> f64 {
    let r = root(window);
    let scale = r.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    x.iter().zip(&r).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max) / scale
}

fn acceleration(table: &str) -> Box<dyn Acceleration> {
    let config: AccelerationConfig = toml::from_str(table).unwrap();
    build(&config, DataLayout::new().with_block("x", N, true)).unwrap()
}

fn step(acc: &mut dyn Acceleration, sent: &[f64], window: usize) -> Vec<f64> {
    let mut next = vec![0.0; N];
    acc.accelerate(sent, &returned(sent, window), &mut next).unwrap();
    next
}

/// Window 1: N + 1 iterations from 0 (the columns span R^N), converged. Window 2: one
/// quasi-Newton step, then converged at that iterate. Returns the first iterate of window 3.
fn three_windows(acc: &mut dyn Acceleration) -> (Vec<f64>, Vec<f64>) {
    let mut x = vec![0.0; N];
    for _ in 0..N + 1 {
        x = step(acc, &x, 1);
    }
    acc.window_converged(&x, &returned(&x, 1)).unwrap();
    let start = returned(&x, 1);
    let second = step(acc, &start, 2);
    acc.window_converged(&second, &returned(&second, 2)).unwrap();
    let start = returned(&second, 2);
    (second, step(acc, &start, 3))
}

const COMMON: &str = r#"data = ["x"]
initial_relaxation = 0.1
time_windows_reused = 0
max_used_iterations = 50
preconditioner = { kind = "constant" }"#;

/// QR2 with a limit that drops only round-off: every column that carries information stays.
const KEEP_ALL: &str = r#"{ kind = "qr2", limit = 1e-12 }"#;

fn imvj(restart: &str) -> Box<dyn Acceleration> {
    imvj_with(restart, KEEP_ALL)
}

fn imvj_with(restart: &str, filter: &str) -> Box<dyn Acceleration> {
    acceleration(&format!("kind = \"iqn-imvj\"\n{COMMON}\nfilter = {filter}\nrestart = {restart}"))
}

fn ils() -> Box<dyn Acceleration> {
    acceleration(&format!("kind = \"iqn-ils\"\n{COMMON}\nfilter = {KEEP_ALL}"))
}

/// Window 1 alone is IQN-ILS (no Jacobian yet): the (N + 1)-th iterate is the root; window
/// 2's first step uses window 1's columns and J, both exact, so it is the root as well.
#[test]
fn the_first_windows_follow_the_secant_property() {
    for restart in [r#"{ kind = "none" }"#, r#"{ kind = "rs-svd", chunk_size = 1, truncation = 1e-14 }"#] {
        let (second, _) = three_windows(imvj(restart).as_mut());
        // Tolerance 1e-10 relative: exact in exact arithmetic, rounding grows with cond(I - A).
        assert!(distance(&second, 2) < 1e-10, "{restart}: {}", distance(&second, 2));
    }
    let (second, _) = three_windows(ils().as_mut());
    assert!(distance(&second, 2) < 1e-10);
}

/// Window 3 starts from window 2's single column. IQN-ILS without reuse knows only that
/// column and misses the root; IQN-IMVJ's J, exact since window 1 (J <- J + (W - J V) Z keeps
/// an exact J exact on an affine map), gives the root in one step. RS-SVD with a negligible
/// truncation keeps J through its restart.
#[test]
fn the_carried_jacobian_gives_a_later_windows_root_in_one_step() {
    let (_, ils_third) = three_windows(ils().as_mut());
    assert!(distance(&ils_third, 3) > 1e-4, "IQN-ILS: {}", distance(&ils_third, 3));
    for restart in [r#"{ kind = "none" }"#, r#"{ kind = "rs-svd", chunk_size = 1, truncation = 1e-14 }"#] {
        let (_, third) = three_windows(imvj(restart).as_mut());
        // Tolerance 1e-9 relative: two windows of rounding on top of the secant test's 1e-10.
        assert!(distance(&third, 3) < 1e-9, "{restart}: {}", distance(&third, 3));
    }
}

/// The same with every filter: window 1 has N + 1 columns in N rows, so one is dependent and
/// each filter (none: the failed insertion of the newest, oldest first) removes one; the
/// pseudo-inverse of the rest is still exact on R^N, and so is J.
#[test]
fn every_filter_keeps_the_carried_jacobian_exact() {
    for filter in [
        r#"{ kind = "none" }"#,
        r#"{ kind = "qr1", limit = 1e-9 }"#,
        r#"{ kind = "qr2", limit = 1e-9 }"#,
        r#"{ kind = "qr3", limit = 1e-9 }"#,
    ] {
        let mut acc = imvj_with(r#"{ kind = "none" }"#, filter);
        let (_, third) = three_windows(acc.as_mut());
        // Tolerance 1e-9 relative, as in the carried-Jacobian test.
        assert!(distance(&third, 3) < 1e-9, "{filter}: {}", distance(&third, 3));
        assert!(acc.stats().deleted <= 1, "{filter}: {:?}", acc.stats());
    }
}

/// With a chunk of one window, window 2 ends with a restart. RS-0 forgets J; RS-LS restarts
/// from the last window's single column pair (J0 = w v^T / v^T v), which maps the part of the
/// residual orthogonal to v, r + v c, to zero. Both then take IQN-ILS's step exactly.
#[test]
fn restarts_fall_back_to_iqn_ils() {
    let (_, ils_third) = three_windows(ils().as_mut());
    for restart in
        [r#"{ kind = "rs-0", chunk_size = 1 }"#, r#"{ kind = "rs-ls", chunk_size = 1, reused_time_windows = 1 }"#]
    {
        let (_, third) = three_windows(imvj(restart).as_mut());
        let scale = ils_third.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let diff = third.iter().zip(&ils_third).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        // Tolerance 1e-12 relative: the same least-squares step, rounding only.
        assert!(diff < 1e-12 * scale, "{restart}: differs from IQN-ILS by {diff}");
    }
    // without the restart RS-LS keeps J and finds the root, as the carried-Jacobian test shows
    let (_, third) = three_windows(imvj(r#"{ kind = "rs-ls", chunk_size = 4 }"#).as_mut());
    assert!(distance(&third, 3) < 1e-9, "{}", distance(&third, 3));
}

/// Bad restart settings are named with their key.
#[test]
fn restart_settings_are_validated() {
    let config: AccelerationConfig =
        toml::from_str("kind = \"iqn-imvj\"\ndata = [\"x\"]\nrestart = { kind = \"rs-svd\", truncation = 0.0 }")
            .unwrap();
    assert_eq!(config.validate().unwrap_err().key, "restart.truncation");
    // A zero chunk is refused by its type, at its key.
    for restart in [r#"{ kind = "rs-0", chunk_size = 0 }"#, r#"{ kind = "rs-ls", chunk_size = 0 }"#] {
        let table: toml::Value =
            toml::from_str(&format!("kind = \"iqn-imvj\"\ndata = [\"x\"]\nrestart = {restart}")).unwrap();
        let e = serde_path_to_error::deserialize::<_, AccelerationConfig>(table).unwrap_err();
        assert_eq!(e.path().to_string(), "restart.chunk_size", "{restart}");
        assert!(e.inner().to_string().contains("expected a nonzero usize"), "{e}");
    }
    let unknown =
        toml::from_str::<AccelerationConfig>("kind = \"iqn-imvj\"\ndata = [\"x\"]\nrestart = { kind = \"rs-slide\" }");
    assert!(unknown.is_err());
    let typo = toml::from_str::<AccelerationConfig>("kind = \"iqn-imvj\"\ndata = [\"x\"]\nmax_used_iteration = 3");
    assert!(typo.is_err(), "unknown keys are rejected");
}
