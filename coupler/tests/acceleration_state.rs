//! Conformance of `Acceleration::state` / `restore_state` (checkpoints) for every method: an
//! acceleration rebuilt from the same settings and given the saved state (through the binary
//! snapshot codec, as a checkpoint file carries it) continues exactly like the original, bit
//! for bit, on a coupled affine fixed point whose load changes every window. Restoring the
//! state of another method or of another layout is an error, never a panic.

#![allow(clippy::unwrap_used)] // in tests a failed unwrap is a failed test

use coupler::acceleration::{
    build, Acceleration, AccelerationConfig, AccelerationError, AccelerationState, DataLayout,
};
use protocol::codec::{decode_snapshot, encode_snapshot};

/// Every method and the state-bearing variants of their settings.
const CONFIGS: [&str; 13] = [
    r#"kind = "none""#,
    r#"kind = "constant"
relaxation = 0.4"#,
    r#"kind = "aitken""#,
    r#"kind = "aitken"
data = ["d", "p"]
preconditioner = { kind = "residual-sum" }"#,
    r#"kind = "iqn-ils"
data = ["d"]
time_windows_reused = 2
filter = { kind = "qr2", limit = 1e-3 }"#,
    r#"kind = "iqn-ils"
data = ["d"]
time_windows_reused = 0"#,
    r#"kind = "iqn-ils"
data = ["d", "p"]
max_used_iterations = 5
preconditioner = { kind = "value", freeze_after = 2 }
filter = { kind = "qr1" }"#,
    r#"kind = "iqn-ils"
data = ["d", "p"]
preconditioner = { kind = "residual-sum", update_on_threshold = false }"#,
    r#"kind = "iqn-ils"
data = ["d"]
enforce_initial_relaxation = true
preconditioner = { kind = "residual" }"#,
    r#"kind = "iqn-imvj"
data = ["d"]
restart = { kind = "none" }"#,
    r#"kind = "iqn-imvj"
data = ["d", "p"]
restart = { kind = "rs-svd", chunk_size = 2 }"#,
    r#"kind = "iqn-imvj"
data = ["d"]
time_windows_reused = 1
restart = { kind = "rs-ls", chunk_size = 2, reused_time_windows = 2 }"#,
    r#"kind = "iqn-imvj"
data = ["d"]
restart = { kind = "rs-0", chunk_size = 1 }"#,
];

/// "d" (4 values, primary) and "p" (3 values; primary where the config lists it).
fn layout() -> DataLayout {
    DataLayout::new().with_block("d", 4, false).with_block("p", 3, false)
}

fn acceleration(config: &str) -> Box<dyn Acceleration> {
    acceleration_on(config, layout())
}

fn acceleration_on(config: &str, layout: DataLayout) -> Box<dyn Acceleration> {
    let config: AccelerationConfig = toml::from_str(config).unwrap();
    build(&config, layout).unwrap()
}

/// x~ = A x + b(window): a contraction coupled across both fields (the spectral radius is
/// about 0.8, so plain iteration needs many iterations and the methods keep memory).
fn returned(x: &[f64], window: usize) -> Vec<f64> {
    let n = x.len();
    (0..n)
        .map(|i| {
            let coupling: f64 =
                (0..n).map(|j| x[j] * 0.8 * (((i * 7 + j * 3) % 5) as f64 - 2.0) / (2.0 * n as f64)).sum();
            coupling + (1.0 + i as f64) * (1.0 + 0.3 * (window as f64 * 0.7 + i as f64).sin())
        })
        .collect()
}

/// Runs `windows` windows from `x`; records every iterate's bits and the stats per window.
fn run(acc: &mut dyn Acceleration, x: &mut Vec<f64>, windows: std::ops::Range<usize>) -> Vec<String> {
    let mut trace = Vec::new();
    for w in windows {
        for _ in 0..40 {
            let xt = returned(x, w);
            let r: f64 = x.iter().zip(&xt).map(|(a, b)| (b - a) * (b - a)).sum::<f64>().sqrt();
            if r < 1e-9 {
                acc.window_converged(x, &xt).unwrap();
                *x = xt;
                break;
            }
            let mut next = vec![0.0; x.len()];
            acc.accelerate(x, &xt, &mut next).unwrap();
            trace.push(format!("{:?}", next.iter().map(|v| v.to_bits()).collect::<Vec<_>>()));
            *x = next;
        }
        trace.push(format!("window {w}: {:?}", acc.stats()));
    }
    trace
}

#[test]
fn a_restored_acceleration_continues_bit_for_bit() {
    for config in CONFIGS {
        continues_bit_for_bit(config, layout);
    }
}

#[test]
fn quasi_newton_factorizations_followed_across_windows_survive_a_restore() {
    // 40 primary rows take more columns than the small layout's 7: QR2 and QR3 then follow V
    // by Givens updates across windows instead of rebuilding it, and a restore that rebuilt
    // it from V would round differently (the elastic tube's restarts drifted so with QR2)
    let wide = || DataLayout::new().with_block("d", 40, false).with_block("p", 30, false);
    for filter in ["qr2", "qr3"] {
        let config =
            format!("kind = \"iqn-ils\"\ndata = [\"d\", \"p\"]\nfilter = {{ kind = \"{filter}\", limit = 1e-2 }}");
        continues_bit_for_bit(&config, wide);
    }
}

/// Runs windows 0..4, saves the state through the snapshot codec, and runs windows 4..9 with
/// the original and with a new acceleration given that state: the same bits.
fn continues_bit_for_bit(config: &str, layout: impl Fn() -> DataLayout) {
    {
        let mut original = acceleration_on(config, layout());
        let mut x = vec![0.0; layout().len()];
        run(original.as_mut(), &mut x, 0..4);
        // through the checkpoint file format
        let blob = encode_snapshot("test/1", &original.state());
        let state: AccelerationState = decode_snapshot("test/1", &blob).unwrap();
        assert_eq!(state, original.state(), "{config}: the codec keeps the state");
        let mut restored = acceleration_on(config, layout());
        restored.restore_state(state).unwrap();
        let mut y = x.clone();
        let ahead = run(original.as_mut(), &mut x, 4..9);
        let again = run(restored.as_mut(), &mut y, 4..9);
        assert_eq!(ahead, again, "{config}");
        let steps = ahead.iter().filter(|l| !l.starts_with("window")).count();
        assert!(steps >= 5, "{config}: every window iterates ({steps} steps in 5 windows)");
    }
}

#[test]
fn the_state_matters_for_methods_with_memory() {
    // without the restore, a fresh acceleration takes other steps: the test above could fail
    for config in &CONFIGS[2..] {
        let mut original = acceleration(config);
        let mut x = vec![0.0; 7];
        run(original.as_mut(), &mut x, 0..4);
        let mut fresh = acceleration(config);
        let mut y = x.clone();
        assert_ne!(run(original.as_mut(), &mut x, 4..9), run(fresh.as_mut(), &mut y, 4..9), "{config}");
    }
}

#[test]
fn a_state_of_another_method_or_layout_is_rejected() {
    let states: Vec<(usize, AccelerationState)> = CONFIGS
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let mut acc = acceleration(c);
            run(acc.as_mut(), &mut vec![0.0; 7], 0..3);
            (i, acc.state())
        })
        .collect();
    let method = |c: &str| c.lines().next().unwrap_or("").to_string();
    for (i, config) in CONFIGS.iter().enumerate() {
        for (j, state) in &states {
            let mut acc = acceleration(config);
            let result = acc.restore_state(state.clone());
            let stateless = |c: &str| matches!(method(c).as_str(), r#"kind = "none""# | r#"kind = "constant""#);
            let same_method = method(config) == method(CONFIGS[*j]) || (stateless(config) && stateless(CONFIGS[*j]));
            if i == *j || (same_method && stateless(config)) {
                assert!(result.is_ok(), "{config} <- {}: {result:?}", CONFIGS[*j]);
            } else if !same_method {
                assert!(
                    matches!(result, Err(AccelerationError::State { .. })),
                    "{config} <- {}: {result:?}",
                    CONFIGS[*j]
                );
            }
        }
    }
    // the same method over a longer field: the saved columns do not fit
    let longer = DataLayout::new().with_block("d", 5, false).with_block("p", 3, false);
    for (i, state) in &states {
        let config: AccelerationConfig = toml::from_str(CONFIGS[*i]).unwrap();
        let mut acc = build(&config, longer.clone()).unwrap();
        let result = acc.restore_state(state.clone());
        if !matches!(state, AccelerationState::Stateless) {
            let e = result.expect_err(CONFIGS[*i]).to_string();
            assert!(e.contains("entries") || e.contains("sized"), "{e}");
        }
    }
}
