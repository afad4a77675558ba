//! Heap allocations of IQN-ILS's steps in the steady state, counted per thread (so
//! that the other tests of this binary do not count) by the alloc-counter allocator.
//! Issue 12: with QR2 and QR3 the columns, the factorization and the step's buffers are
//! reused, so a step allocates nothing once the column memory has reached its size.

use coupler::acceleration::{build, Acceleration, AccelerationConfig, DataLayout, FilterConfig, PreconditionerConfig};

// the allocation count of this test's thread (alloc-counter)
#[global_allocator]
static GLOBAL: alloc_counter::Counting = alloc_counter::Counting;

/// The tube's sizes: 100 primary values (the cross-section) and 100 secondary (pressure).
const N: usize = 100;

/// A contraction with a time-dependent fixed point: x~ = A x + b(t), A smooth and of norm
/// below 1, so that the quasi-Newton columns become nearly dependent as a window converges
/// and the filter deletes some (checked below).
fn returned(x: &[f64], t: f64, out: &mut [f64]) {
    for (i, o) in out.iter_mut().enumerate() {
        let coupled: f64 =
            x.iter().enumerate().map(|(j, xj)| (-((i % N) as f64 - (j % N) as f64).abs() / 8.0).exp() * xj).sum();
        *o = 0.05 * coupled + (t + i as f64 / N as f64).sin();
    }
}

/// Allocations per coupling iteration of windows 30..60 (8 iterations each), after 30
/// windows of warm-up, and the columns the filter deleted in them.
fn steady_state(filter: FilterConfig) -> (f64, usize) {
    let config = AccelerationConfig::IqnIls {
        data: vec!["cross-section".into()],
        initial_relaxation: 0.1,
        enforce_initial_relaxation: false,
        max_used_iterations: std::num::NonZeroUsize::new(50).expect("50 columns"),
        time_windows_reused: 8,
        filter,
        preconditioner: PreconditionerConfig::Constant { scaling: Default::default() },
    };
    let layout = DataLayout::new().with_block("cross-section", N, true).with_block("pressure", N, false);
    let mut acc: Box<dyn Acceleration> = build(&config, layout).expect("valid settings");
    let (mut sent, mut back, mut next) = (vec![0.0; 2 * N], vec![0.0; 2 * N], vec![0.0; 2 * N]);
    let (mut counted, mut iterations, mut deleted) = (0, 0, 0);
    for window in 0..60 {
        let t = 0.01 * window as f64;
        let measured = window >= 30;
        for _ in 0..8 {
            returned(&sent, t, &mut back);
            let before = alloc_counter::allocations();
            acc.accelerate(&sent, &back, &mut next).expect("a step");
            if measured {
                counted += alloc_counter::allocations() - before;
                iterations += 1;
            }
            sent.copy_from_slice(&next);
        }
        returned(&sent, t, &mut back);
        let before = alloc_counter::allocations();
        acc.window_converged(&sent, &back).expect("window end");
        if measured {
            counted += alloc_counter::allocations() - before;
            deleted += acc.stats().deleted;
        }
        sent.copy_from_slice(&back);
    }
    (counted as f64 / iterations as f64, deleted)
}

#[test]
fn iqn_ils_steps_allocate_nothing_in_the_steady_state() {
    for filter in [FilterConfig::Qr2 { limit: 1e-3 }, FilterConfig::Qr3 { limit: 1e-3 }] {
        let (per_iteration, deleted) = steady_state(filter.clone());
        // the filter's paths (deletion, rebuild) are part of what is counted
        assert!(deleted > 0, "{filter:?}: no column was filtered, the test would not see the filter's path");
        assert_eq!(per_iteration, 0.0, "{filter:?}: allocations per iteration");
    }
    // QR1 factorizes V afresh with nalgebra in every step: the counter sees those allocations
    let (per_iteration, _) = steady_state(FilterConfig::Qr1 { limit: 1e-3 });
    assert!(per_iteration > 1.0, "QR1: {per_iteration} allocations per iteration");
}
