//! The coupler on fixed-point problems with known answers, through real participant
//! processes (two `stub`s): every acceleration reaches the root in the expected number of
//! iterations, and the explicit schemes reproduce their recurrences exactly.

// Test helpers unwrap what the test set up: a panic there is the failed test, with its line.
#![allow(clippy::unwrap_used)]

mod common;

use std::path::Path;
use std::time::Duration;

use common::*;

/// Two stubs on 5 vertices at X = 0, 0.25, .., 1: `a` writes y = cos(x) + c X, `b` writes x = y.
/// The coupled root per vertex solves x = cos(x) + c X.
fn scene(dir: &Path, scheme: &str, acceleration: &str, c: f64, end_time: f64, limit: f64) -> std::path::PathBuf {
    let text = format!(
        r#"
[run]
name = "fixed-point"
end_time = {end_time}

[coupling]
scheme = "{scheme}"
first = "a"
window = 1.0
max_iterations = 200
convergence = [ {{ data = "x", measure = "absolute", limit = {limit:e} }},
                {{ data = "y", measure = "absolute", limit = {limit:e} }} ]
acceleration = {acceleration}
exchange = [
  {{ data = "y", from = "a", to = "b", mapping = "nearest-neighbor" }},
  {{ data = "x", from = "b", to = "a", mapping = "nearest-projection" }},
]

[participants.a]
program = "stub"
mesh = {{ kind = "line", start = [0.0, 0.0], end = [1.0, 0.0], vertices = 5 }}
read = [{{ name = "x" }}]
write = [{{ name = "y" }}]
model = {{ kind = "function", expression = "cos(u) + {c} * x" }}

[participants.b]
program = "stub"
mesh = {{ kind = "line", start = [0.0, 0.0], end = [1.0, 0.0], vertices = 5 }}
read = [{{ name = "y" }}]
write = [{{ name = "x" }}]
model = {{ kind = "function", expression = "u" }}
"#
    );
    let path = dir.join("scene.toml");
    std::fs::write(&path, text).expect("write scene");
    path
}

/// Root of x = cos(x) + k by Newton (to round-off).
fn root(k: f64) -> f64 {
    let mut x: f64 = 0.7;
    for _ in 0..50 {
        x -= (x - x.cos() - k) / (1.0 + x.sin());
    }
    x
}

fn run(dir: &Path, scene: &Path) -> Outcome {
    let out = dir.join("run");
    let o = coupler(&["run", scene.to_str().unwrap(), "--out", out.to_str().unwrap()], Duration::from_secs(60));
    assert_eq!(o.code, Some(0), "coupler failed: {}", o.stderr);
    o
}

#[test]
fn every_acceleration_reaches_the_root_in_the_expected_iterations() {
    let _guard = lock();
    let c = 0.1;
    let expected = root(c); // the largest |x| is at X = 1
                            // Iteration bands. The residual r = g(x) - x = (1 - g') e must fall below 1e-10, so the
                            // error e below 1e-10 / 1.7 = 6e-11, from e ~ 1 at the start. Plain iteration contracts by
                            // |g'| = sin(x*) = 0.67 (X = 0) .. 0.70 (X = 1): ln(6e-11)/ln(0.70) = 67 steps. Constant
                            // w = 0.5 contracts by |1 - w (1 - g')| = 0.15: ln(6e-11)/ln(0.15) = 13 steps. The y
                            // criterion (y_k - y_(k-1)) lags x's by one iteration, the first iteration starts from 0:
                            // + 2. Aitken and IQN-ILS converge superlinearly; IQN-ILS on 5 independent unknowns needs
                            // about n + 1 = 6 secant steps plus a few for the nonlinearity.
    let cases = [
        ("{ kind = \"none\" }", 62..=75),
        ("{ kind = \"constant\", relaxation = 0.5 }", 12..=17),
        ("{ kind = \"aitken\", initial_relaxation = 0.5 }", 4..=12),
        ("{ kind = \"iqn-ils\", data = [\"x\"], initial_relaxation = 0.5 }", 4..=14),
    ];
    for (acceleration, band) in cases {
        let dir = scratch("fixed-point");
        let scene = scene(&dir, "serial-implicit", acceleration, c, 1.0, 1e-10);
        run(&dir, &scene);
        let iterations = column(&dir.join("run/series.csv"), "iterations")[0] as u32;
        let x = column(&dir.join("run/series.csv"), "b_max_abs_x")[0];
        eprintln!("{acceleration}: {iterations} iterations");
        assert!(band.contains(&iterations), "{acceleration}: {iterations} iterations, expected {band:?}");
        // the residual bound 1e-10 bounds the error by 1e-10 / (1 - 0.70) < 1e-9
        assert!((x - expected).abs() < 1e-9, "{acceleration}: x = {x}, root {expected}");
    }
}

#[test]
fn parallel_implicit_reaches_the_same_root() {
    let _guard = lock();
    let dir = scratch("parallel-implicit");
    let acc = "{ kind = \"iqn-ils\", data = [\"x\", \"y\"], initial_relaxation = 0.5 }";
    let scene = scene(&dir, "parallel-implicit", acc, 0.1, 1.0, 1e-10);
    run(&dir, &scene);
    let x = column(&dir.join("run/series.csv"), "b_max_abs_x")[0];
    assert!((x - root(0.1)).abs() < 1e-9, "x = {x}");
}

#[test]
fn explicit_schemes_follow_their_recurrences() {
    let _guard = lock();
    // With c = 0 every vertex carries x_n; no initial data, so x_0 = y_0 = 0.
    let windows = 6;
    for scheme in ["serial-explicit", "parallel-explicit"] {
        let dir = scratch(scheme);
        let scene = scene(&dir, scheme, "{ kind = \"none\" }", 0.0, windows as f64, 1e-10);
        run(&dir, &scene);
        let xs = column(&dir.join("run/series.csv"), "b_max_abs_x");
        let (mut x, mut y) = (0.0f64, 0.0f64);
        for (n, got) in xs.iter().enumerate() {
            // serial: a uses the x of the previous window, b the y of this one;
            // parallel: both use the previous window's values
            let (new_y, new_x): (f64, f64) =
                if scheme == "serial-explicit" { (x.cos(), x.cos()) } else { (x.cos(), y) };
            (x, y) = (new_x, new_y);
            assert!((got - x.abs()).abs() < 1e-12, "{scheme} window {}: {got} vs {x}", n + 1);
        }
        assert_eq!(xs.len(), windows);
        assert!(column(&dir.join("run/series.csv"), "iterations").iter().all(|&k| k == 1.0));
    }
}

#[test]
fn a_single_participant_runs_without_coupling() {
    let _guard = lock();
    let dir = scratch("single");
    let text = r#"
[run]
name = "alone"
end_time = 0.35

[coupling]
window = 0.1

[participants.only]
program = "stub"
mesh = { kind = "points", coords = [[0.0, 0.0], [1.0, 0.0]] }
write = [{ name = "p" }]
model = { kind = "prescribed", expression = "10 * t" }
"#;
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, text).unwrap();
    run(&dir, &scene);
    let series = dir.join("run/series.csv");
    // windows of 0.1 s, the last one shortened to end at 0.35 s
    let t = column(&series, "time_s");
    assert_eq!(t.len(), 4);
    assert!((t[3] - 0.35).abs() < 1e-12);
    let p = column(&series, "only_max_abs_p");
    for (ti, pi) in t.iter().zip(&p) {
        assert!((pi - 10.0 * ti).abs() < 1e-9, "p({ti}) = {pi}");
    }
}
