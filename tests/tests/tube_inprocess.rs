//! The elastic-tube participants driven in-process through the `Participant` trait.

use protocol::{FieldSet, Participant, TimeWindow};
use system_tests::tube::config::wave_speed_squared;
use system_tests::tube::equations::{jacobian, residual, StepData};
use system_tests::tube::{
    FlowState, FluidConfig, SolidConfig, TubeFluid, TubeSolid, WindowStartCrossSection, CROSS_SECTION, PRESSURE,
};

fn window(index: u64, size: f64, iteration: u32) -> TimeWindow {
    TimeWindow { index, start: index as f64 * size, size, iteration }
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

#[test]
fn analytic_jacobian_matches_central_differences() {
    let n = 12;
    let nodes = n + 1;
    let s = |i: usize, f: f64| (f * i as f64).sin();
    let a: Vec<f64> = (0..nodes).map(|i| 1.0 + 0.2 * s(i, 0.7)).collect();
    let a0: Vec<f64> = (0..nodes).map(|i| 1.0 + 0.1 * s(i, 1.3)).collect();
    let u0: Vec<f64> = (0..nodes).map(|i| 10.0 + s(i, 0.4)).collect();
    let p0: Vec<f64> = (0..nodes).map(|i| 50.0 * s(i, 0.9)).collect();
    let data = StepData {
        u0: &u0,
        p0: &p0,
        a0: &a0,
        a: &a,
        dx: 0.1,
        dt: 0.01,
        u_inlet: 11.0,
        c2: wave_speed_squared(1e4, 0.5),
    };
    let x: Vec<f64> = (0..nodes).flat_map(|i| [9.0 + 2.0 * s(i, 0.3), 80.0 * s(i, 0.5) + 10.0]).collect();
    let dim = x.len();
    let mut analytic = vec![vec![0.0; dim]; dim];
    jacobian(&data, &x, &mut |r, c, v| analytic[r][c] += v);
    let mut r_plus = vec![0.0; dim];
    let mut r_minus = vec![0.0; dim];
    for col in 0..dim {
        let h = 1e-5 * x[col].abs().max(1.0);
        let mut xp = x.clone();
        xp[col] += h;
        residual(&data, &xp, &mut r_plus);
        let mut xm = x.clone();
        xm[col] -= h;
        residual(&data, &xm, &mut r_minus);
        for row in 0..dim {
            let fd = (r_plus[row] - r_minus[row]) / (2.0 * h);
            // R is quadratic in x, so central differences are exact up to rounding
            // (~1e-16 |R| / h ~ 1e-9 here); 1e-6 relative leaves a wide margin.
            let scale = analytic[row].iter().fold(1.0_f64, |m, v| m.max(v.abs()));
            assert!(
                (fd - analytic[row][col]).abs() <= 1e-6 * scale,
                "dR{row}/dx{col}: analytic {} vs finite difference {fd}",
                analytic[row][col]
            );
        }
    }
}

/// Rigid tube (a = 1 read every window), inlet velocity jumps from 10 to 12 at t = 0.
/// Exact discrete solution of the first step: incompressibility forces u = 12 everywhere; the
/// momentum equation reduces to dp/dx = -(12 - 10) / dt; the outlet condition gives
/// p_N = 2 (c^2 - (c - 2/4)^2). Second step: u is steady, so dp/dx = 0 and the outlet keeps
/// p_N (sqrt(c^2 - p_N/2) = c - 1/2 makes the outlet condition p_N = p0_N).
#[test]
fn rigid_tube_velocity_jump_has_the_exact_discrete_solution() {
    let config = FluidConfig { inlet_velocity_mean: 12.0, inlet_velocity_amplitude: 0.0, ..FluidConfig::default() };
    let c2 = wave_speed_squared(config.young_modulus, config.r0);
    let mut fluid = TubeFluid::new(config.clone()).expect("valid config");
    let nodes = config.cells.get() + 1;
    fluid.set_state(FlowState { u: vec![10.0; nodes], p: vec![0.0; nodes], a: vec![1.0; nodes] });
    let rigid = FieldSet::new().with(CROSS_SECTION, vec![1.0; nodes]);
    let dt = 0.01;
    let p_outlet = 2.0 * (c2 - (c2.sqrt() - 0.5).powi(2));
    // Newton stops at |R| < 1e-10 |x| with |x| ~ 1e4 here, and the system is well conditioned:
    // 1e-8 absolute on u and p is the tolerance bound with a margin.
    let tol = 1e-8;
    let mut w = window(0, dt, 1);
    fluid.save_checkpoint();
    let p = fluid.advance(&w, &rigid).expect("step 1").fields[0].values.clone();
    fluid.accept_window(&w).expect("accept 1");
    for (i, (pi, ui)) in p.iter().zip(&fluid.state().u).enumerate() {
        let x = config.length * i as f64 / config.cells.get() as f64;
        let expected = p_outlet + (config.length - x) * (12.0 - 10.0) / dt;
        assert!((ui - 12.0).abs() < tol, "u[{i}] = {ui}");
        assert!((pi - expected).abs() < tol, "step 1: p[{i}] = {pi} expected {expected}");
    }
    w = window(1, dt, 1);
    fluid.save_checkpoint();
    let p = fluid.advance(&w, &rigid).expect("step 2").fields[0].values.clone();
    fluid.accept_window(&w).expect("accept 2");
    for (i, (pi, ui)) in p.iter().zip(&fluid.state().u).enumerate() {
        assert!((ui - 12.0).abs() < tol, "u[{i}] = {ui}");
        assert!((pi - p_outlet).abs() < tol, "step 2: p[{i}] = {pi} expected {p_outlet}");
    }
}

/// Rigid tube with steady inflow: the initial state u = 10, p = 0 is the exact solution
/// (inviscid, no acceleration), and subcycling must keep it.
#[test]
fn rigid_tube_steady_inflow_stays_uniform_with_subcycling() {
    let config = FluidConfig { inlet_velocity_amplitude: 0.0, time_step: Some(0.0025), ..FluidConfig::default() };
    let nodes = config.cells.get() + 1;
    let mut fluid = TubeFluid::new(config).expect("valid config");
    let rigid = FieldSet::new().with(CROSS_SECTION, vec![1.0; nodes]);
    for k in 0..5 {
        let w = window(k, 0.01, 1);
        fluid.save_checkpoint();
        let p = fluid.advance(&w, &rigid).expect("advance").fields[0].values.clone();
        fluid.accept_window(&w).expect("accept");
        // 1e-9 absolute: the start is already the solution, Newton's single update is ~0.
        assert!(p.iter().all(|v| v.abs() < 1e-9), "p = {p:?}");
        assert!(fluid.state().u.iter().all(|v| (v - 10.0).abs() < 1e-9));
    }
}

/// Subcycling a window of 0.01 s with time_step 0.005 s must give exactly the two windows of
/// 0.005 s (same equations, same inlet times; a goes from a0 to the read a in the first step and
/// stays there). The inlet velocity varies in time, so the steps differ. "last-advance" (the
/// default) makes both start from a0 = 1. Tolerance: both converge Newton to 1e-10 relative.
#[test]
fn subcycled_window_equals_two_half_windows() {
    let nodes = 101;
    let a: Vec<f64> = (0..nodes).map(|i| 1.0 + 0.01 * (0.1 * i as f64).sin()).collect();
    let read = FieldSet::new().with(CROSS_SECTION, a);
    let base =
        FluidConfig { window_start_cross_section: WindowStartCrossSection::LastAdvance, ..FluidConfig::default() };
    let mut sub = TubeFluid::new(FluidConfig { time_step: Some(0.005), ..base.clone() }).expect("valid");
    let mut halves = TubeFluid::new(base).expect("valid");
    let w = window(0, 0.01, 1);
    sub.advance(&w, &read).expect("subcycled");
    sub.accept_window(&w).expect("accept");
    for k in 0..2 {
        let half = TimeWindow { index: k, start: 0.005 * k as f64, size: 0.005, iteration: 1 };
        halves.advance(&half, &read).expect("half window");
        halves.accept_window(&half).expect("accept");
    }
    let (s, h) = (sub.state(), halves.state());
    let du = s.u.iter().zip(&h.u).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    let dp = s.p.iter().zip(&h.p).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    assert!(du < 1e-9 && dp < 1e-7, "max difference u {du}, p {dp}");
    assert!(s.p.iter().any(|v| v.abs() > 1.0), "the step did something");
}

/// restore_checkpoint must undo an advance: iterating a window with other cross-sections and
/// restoring in between, then advancing with the first iteration's a again, gives bit for bit
/// what a fresh fluid gives. (Iteration 1 is the same in both, as "first-read" takes a^n from it.)
#[test]
fn restore_checkpoint_undoes_an_advance() {
    let nodes = 101;
    let good = FieldSet::new().with(CROSS_SECTION, vec![1.0; nodes]);
    let bad = FieldSet::new().with(CROSS_SECTION, vec![1.05; nodes]);
    for mode in [WindowStartCrossSection::LastAdvance, WindowStartCrossSection::FirstRead] {
        let config = FluidConfig { window_start_cross_section: mode, ..FluidConfig::default() };
        let mut fresh = TubeFluid::new(config.clone()).expect("valid");
        let mut reused = TubeFluid::new(config).expect("valid");
        for n in 0..3 {
            reused.save_checkpoint();
            reused.advance(&window(n, 0.01, 1), &good).expect("advance");
            reused.restore_checkpoint();
            reused.advance(&window(n, 0.01, 2), &bad).expect("advance");
            reused.restore_checkpoint();
            let p1 = reused.advance(&window(n, 0.01, 3), &good).expect("advance").fields[0].values.clone();
            reused.accept_window(&window(n, 0.01, 3)).expect("accept");
            fresh.save_checkpoint();
            let p2 = fresh.advance(&window(n, 0.01, 1), &good).expect("advance").fields[0].values.clone();
            fresh.accept_window(&window(n, 0.01, 1)).expect("accept");
            assert_eq!(p1, p2, "{mode:?}, window {n}");
        }
    }
}

#[test]
fn solid_ring_law_known_values() {
    let mut solid = TubeSolid::new(SolidConfig::default()).expect("valid config");
    let c2 = wave_speed_squared(1e4, 1.0 / std::f64::consts::PI.sqrt());
    // a = a0 ((p0 - 2c^2)/(p - 2c^2))^2 with a0 = 1, p0 = 0: p = 0 -> 1; p = -2c^2 -> 1/4;
    // p = c^2 -> 4. Exact up to rounding (1e-12).
    let p = vec![0.0, -2.0 * c2, c2];
    let mut read = FieldSet::new().with(PRESSURE, vec![0.0; 101]);
    read.get_mut(PRESSURE).expect("field")[..3].copy_from_slice(&p);
    let a = solid.advance(&window(0, 0.01, 1), &read).expect("advance").fields[0].values.clone();
    for (got, want) in a.iter().zip([1.0, 0.25, 4.0]) {
        assert!((got - want).abs() < 1e-12, "{got} vs {want}");
    }
    let init = solid.initial_data().expect("ok").expect("solid initializes a");
    assert!(init.require(CROSS_SECTION).expect("field").iter().all(|&v| (v - 1.0).abs() < 1e-15));
    read.get_mut(PRESSURE).expect("field")[7] = 2.0 * c2;
    let err = solid.advance(&window(3, 0.01, 2), &read).expect_err("p = 2 c^2 has no equilibrium");
    let msg = err.to_string();
    assert!(msg.contains("window 3") && msg.contains("vertex 7"), "{msg}");
}

/// Serial-implicit coupling, fluid first, Aitken relaxation on the cross-section (DESIGN.md 2),
/// relative convergence 1e-5 on both fields as in preCICE's tutorial configuration. Calls
/// `on_window` after each accepted window with its iteration count.
fn run_coupled(fluid: &mut TubeFluid, solid: &mut TubeSolid, windows: u64, mut on_window: impl FnMut(&TubeFluid, u32)) {
    let size = 0.01;
    let mut x = solid.initial_data().expect("ok").expect("initial a").fields[0].values.clone();
    let mut omega: f64 = 0.1;
    for n in 0..windows {
        fluid.save_checkpoint();
        solid.save_checkpoint();
        let mut prev: Option<(Vec<f64>, Vec<f64>)> = None; // (residual, pressure) of the last iteration
        let mut converged = None;
        for k in 1..=1000u32 {
            let w = window(n, size, k);
            let p = fluid.advance(&w, &FieldSet::new().with(CROSS_SECTION, x.clone())).expect("fluid").fields[0]
                .values
                .clone();
            let a_tilde =
                solid.advance(&w, &FieldSet::new().with(PRESSURE, p.clone())).expect("solid").fields[0].values.clone();
            let r: Vec<f64> = a_tilde.iter().zip(&x).map(|(t, s)| t - s).collect();
            let p_change = prev.as_ref().map(|(_, pp)| {
                let d: Vec<f64> = p.iter().zip(pp).map(|(a, b)| a - b).collect();
                // floor 1: a pressure that is zero everywhere is converged when it stays ~0
                norm(&d) / norm(&p).max(1.0)
            });
            if norm(&r) / norm(&a_tilde) < 1e-5 && p_change.is_some_and(|c| c < 1e-5) {
                converged = Some((k, a_tilde));
                break;
            }
            omega = match &prev {
                None => omega.signum() * omega.abs().min(0.1),
                Some((r_prev, _)) => {
                    let dr: Vec<f64> = r.iter().zip(r_prev).map(|(a, b)| a - b).collect();
                    let dot: f64 = r_prev.iter().zip(&dr).map(|(a, b)| a * b).sum();
                    let dr2 = norm(&dr).powi(2);
                    if dr2 > 0.0 {
                        -omega * dot / dr2
                    } else {
                        omega
                    }
                }
            };
            for (xi, ri) in x.iter_mut().zip(&r) {
                *xi += omega * ri;
            }
            prev = Some((r, p));
            fluid.restore_checkpoint();
            solid.restore_checkpoint();
        }
        let (iterations, accepted) = converged.unwrap_or_else(|| panic!("window {n} did not converge"));
        let w = window(n, size, iterations);
        fluid.accept_window(&w).expect("fluid accept");
        solid.accept_window(&w).expect("solid accept");
        on_window(fluid, iterations);
        x = accepted;
    }
}

/// Discrete mass conservation of the coupled tube: summing the continuity equations over the
/// interior nodes telescopes to sum_i (a_i - a0_i) dx / dt = F_{1/2} - F_{N-1/2}, with the face
/// flux F_{i+1/2} = (a_i + a_{i+1}) (u_i + u_{i+1}) / 4. It holds to the Newton residual:
/// |sum of N-1 residual entries| <= sqrt(N-1) |R| < sqrt(N-1) 1e-10 |x| (Cauchy-Schwarz).
/// a0 is the cross-section of the previous window's last advance ("last-advance").
#[test]
fn coupled_tube_conserves_mass_in_every_window() {
    // A wall 10x stiffer than the benchmark's: Aitken then converges in ~18 iterations per window;
    // E = 1e4 needs quasi-Newton (the coupler's job), plain Aitken stalls there.
    let e = 1e5;
    let fluid_config = FluidConfig { young_modulus: e, ..FluidConfig::default() };
    let mut fluid = TubeFluid::new(fluid_config.clone()).expect("valid");
    let mut solid = TubeSolid::new(SolidConfig { young_modulus: e, ..SolidConfig::default() }).expect("valid");
    let n = fluid_config.cells.get();
    let dx = fluid_config.length / n as f64;
    let dt = 0.01;
    let mut total_iterations = 0;
    let mut max_a_change: f64 = 0.0;
    let mut a0 = fluid.state().a.clone();
    run_coupled(&mut fluid, &mut solid, 100, |fluid, iterations| {
        total_iterations += iterations;
        let s = fluid.state();
        let a = &s.a;
        let flux = |i: usize| (a[i] + a[i + 1]) * (s.u[i] + s.u[i + 1]) / 4.0;
        let storage: f64 = (1..n).map(|i| (a[i] - a0[i]) * dx / dt).sum();
        let x_norm = (norm(&s.u).powi(2) + norm(&s.p).powi(2)).sqrt();
        let bound = ((n - 1) as f64).sqrt() * 1e-10 * x_norm;
        let imbalance = storage - (flux(0) - flux(n - 1));
        assert!(imbalance.abs() <= bound, "mass imbalance {imbalance} > {bound}");
        max_a_change = max_a_change.max(a.iter().zip(&a0).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max));
        a0.clone_from(a);
    });
    // The wall does move (else the conservation check above is only the rigid case).
    assert!(max_a_change > 1e-3, "cross-section hardly changed: {max_a_change}");
    eprintln!("coupled tube: {total_iterations} Aitken iterations in 100 windows, max change {max_a_change}");
}

/// A nearly rigid wall (E = 1e12) with steady inflow: the coupled answer is the rigid one,
/// u = 10 and p = 0 everywhere (inviscid, no acceleration).
#[test]
fn coupled_stiff_tube_with_steady_inflow_is_uniform() {
    let e = 1e12;
    let mut fluid =
        TubeFluid::new(FluidConfig { inlet_velocity_amplitude: 0.0, young_modulus: e, ..FluidConfig::default() })
            .expect("valid");
    let mut solid = TubeSolid::new(SolidConfig { young_modulus: e, ..SolidConfig::default() }).expect("valid");
    run_coupled(&mut fluid, &mut solid, 10, |fluid, _| {
        let s = fluid.state();
        // Exact solution of the discrete system; Newton's tolerance 1e-10 relative to |x| ~ 100.
        assert!(s.p.iter().all(|v| v.abs() < 1e-9), "p = {:?}", s.p);
        assert!(s.u.iter().all(|v| (v - 10.0).abs() < 1e-9), "u = {:?}", s.u);
    });
}

#[test]
fn fluid_config_errors_name_the_key() {
    let dir = std::env::temp_dir().join(format!("tube-config-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, "[participants.fluid]\nprogram = \"tube-fluid\"\ncells = 2\n").expect("write");
    let msg = TubeFluid::from_scene(&scene, "fluid").err().expect("cells = 2 is rejected").to_string();
    assert!(msg.contains("participants.fluid.cells") && msg.contains("= 2"), "{msg}");
    // a zero count is refused by the key's type (NonZeroUsize), with serde's text and the key
    for (program, name) in [("tube-fluid", "fluid"), ("tube-solid", "solid")] {
        std::fs::write(&scene, format!("[participants.{name}]\nprogram = \"{program}\"\ncells = 0\n")).expect("write");
        let msg = match name {
            "fluid" => TubeFluid::from_scene(&scene, name).err().map(|e| e.to_string()),
            _ => TubeSolid::from_scene(&scene, name).err().map(|e| e.to_string()),
        }
        .expect("cells = 0 is rejected");
        let key = format!("participants.{name}.cells");
        assert!(msg.contains(&key) && msg.contains("`0`") && msg.contains("nonzero"), "{msg}");
    }
    std::fs::write(&scene, "[participants.fluid]\nprogram = \"tube-fluid\"\nnewton_tol = 1e-8\n").expect("write");
    let msg = TubeFluid::from_scene(&scene, "fluid").err().expect("unknown key is rejected").to_string();
    assert!(msg.contains("newton_tol"), "{msg}");
    std::fs::write(&scene, "[participants.wall]\nprogram = \"tube-solid\"\nyoung_modulus = -1.0\n").expect("write");
    let msg = TubeSolid::from_scene(&scene, "wall").err().expect("E < 0 is rejected").to_string();
    assert!(msg.contains("participants.wall.young_modulus"), "{msg}");
    std::fs::remove_dir_all(&dir).ok();
}

/// With a cross-section that varies linearly over the window (waveform degree 1: the window
/// start at tau = 0, the read value at tau = 1), the subcycled fluid reads the interpolated
/// cross-section in each step: it must give exactly the two half windows that read the midpoint
/// value and then the end value, and its written substep (tau = 0.5) must be the pressure after
/// the first half. Tolerance as above: both converge Newton to 1e-10 relative.
#[test]
fn subcycled_window_reads_the_interpolated_cross_section() {
    let nodes = 101;
    let end: Vec<f64> = (0..nodes).map(|i| 1.0 + 0.01 * (0.1 * i as f64).sin()).collect();
    let start = vec![1.0; nodes];
    let mid: Vec<f64> = start.iter().zip(&end).map(|(a, b)| 0.5 * (a + b)).collect();
    let read = FieldSet {
        fields: vec![protocol::Field {
            earlier: vec![protocol::Sample { time: 0.0, values: start }],
            degree: 1,
            ..protocol::Field::new(CROSS_SECTION, end.clone())
        }],
    };
    let base =
        FluidConfig { window_start_cross_section: WindowStartCrossSection::LastAdvance, ..FluidConfig::default() };
    let mut sub = TubeFluid::new(FluidConfig { time_step: Some(0.005), ..base.clone() }).expect("valid");
    let mut halves = TubeFluid::new(base).expect("valid");
    let w = window(0, 0.01, 1);
    let written = sub.advance(&w, &read).expect("subcycled");
    sub.accept_window(&w).expect("accept");
    let mut first_half_pressure = Vec::new();
    for (k, a) in [mid, end].into_iter().enumerate() {
        let half = TimeWindow { index: k as u64, start: 0.005 * k as f64, size: 0.005, iteration: 1 };
        let out = halves.advance(&half, &FieldSet::new().with(CROSS_SECTION, a)).expect("half window");
        if k == 0 {
            first_half_pressure = out.require(PRESSURE).unwrap().to_vec();
        }
        halves.accept_window(&half).expect("accept");
    }
    let max_diff = |x: &[f64], y: &[f64]| x.iter().zip(y).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    let (s, h) = (sub.state(), halves.state());
    assert!(max_diff(&s.u, &h.u) < 1e-9 && max_diff(&s.p, &h.p) < 1e-7);
    let substep = &written.fields[0].earlier;
    assert_eq!(substep.len(), 1, "one substep before the window end");
    assert_eq!(substep[0].time, 0.5);
    assert!(max_diff(&substep[0].values, &first_half_pressure) < 1e-7);
}

/// With `time_step` the massless rings answer the pressure at every step of the window: the
/// substeps the solid writes are the ring law of the pressure read at their times (here a
/// linear waveform from the window start to its end), exactly; the window end is the plain
/// solid's answer, bit for bit.
#[test]
fn a_subcycling_solid_writes_the_ring_law_at_its_substeps() {
    use protocol::participant::Field;
    use protocol::Sample;
    let nodes = 11;
    let (start, end): (Vec<f64>, Vec<f64>) = (0..nodes).map(|i| (10.0 * i as f64, 400.0 - 20.0 * i as f64)).unzip();
    let read = FieldSet {
        fields: vec![Field {
            earlier: vec![Sample { time: 0.0, values: start.clone() }],
            degree: 1,
            ..Field::new(PRESSURE, end.clone())
        }],
    };
    let config =
        SolidConfig { cells: std::num::NonZeroUsize::new(nodes - 1).expect("nodes > 1"), ..SolidConfig::default() };
    let w = window(0, 0.01, 1);
    let mut plain = TubeSolid::new(config.clone()).expect("solid");
    let mut subcycled = TubeSolid::new(SolidConfig { time_step: Some(0.0025), ..config }).expect("solid");
    let once = plain.advance(&w, &read).expect("advance");
    let written = subcycled.advance(&w, &read).expect("advance");
    let field = written.fields.iter().find(|f| f.name == CROSS_SECTION).expect("cross-section");
    assert_eq!(field.values, once.fields[0].values);
    assert!(once.fields[0].earlier.is_empty());
    let times: Vec<f64> = field.earlier.iter().map(|s| s.time).collect();
    assert_eq!(times, [0.25, 0.5, 0.75]);
    for s in &field.earlier {
        for (i, a) in s.values.iter().enumerate() {
            // the linear waveform at tau, then the ring law: the same operations as the solid's
            let p = start[i] + s.time * (end[i] - start[i]);
            let expected = subcycled.cross_section(p).expect("below 2 c^2");
            assert!((a - expected).abs() <= 1e-15 * expected, "tau {} vertex {i}: {a} vs {expected}", s.time);
        }
    }
}
