//! Terzaghi consolidation (DESIGN.md 5, issue 5): a saturated fabric column of height H,
//! drained at the top (the outlet), loaded at the bottom (the interface) by a total stress s0
//! from t = 0, incompressible resin and fibres. The load is applied the way a partner would:
//! each window, the interface displacement is iterated (secant) until the total compressive
//! stress on the interface is s0. Series solution, z from the drained side, T = c t / H^2,
//! c = K M / mu (M the constrained tangent modulus at the initial FVF):
//!   p - p_ref = s0 sum_m (2 / M_m) sin(M_m z / H) exp(-M_m^2 T), M_m = (2 m + 1) pi / 2,
//!   U = 1 - sum_m (2 / M_m^2) exp(-M_m^2 T).

mod common;

use common::solver;
use flow_solver::FlowSolver;
use std::f64::consts::PI;

const H: f64 = 0.01;
const K: f64 = 1.0e-10;
const MU: f64 = 0.1;
/// E(FVF0) = e_ref FVF0 / fvf_ref with FVF0 = fvf_ref, nu = 0: M = e_ref.
const MODULUS: f64 = 1.0e6;
/// Small against M (strain 1e-3): the linear theory applies to ~1e-3.
const S0: f64 = 1.0e3;
const P_REF: f64 = 1.0e5;
const SOLIDS: [&str; 2] = ["columns", "plane-strain"];

fn consolidation_time() -> f64 {
    H * H * MU / (K * MODULUS)
}

/// The column with the through-thickness solid (`columns`) or the plane-strain solid between
/// sliding end walls (`plane-strain`: laterally confined, so the same 1D problem).
fn column(solid: &str, ny: usize) -> FlowSolver {
    solver(&format!(
        r#"
fabric = {{ length = 0.01, height = {H}, fvf0 = 0.5, initial_saturation = 1.0, solid = {{ kind = "{solid}" }},
           law = {{ kind = "hypoelastic", e_ref = {MODULUS}, fvf_ref = 0.5, nu = 0.0 }} }}
permeability = {{ kind = "constant", k = {K} }}
resin = {{ viscosity = {MU} }}
inlet = {{ side = "left", superficial_velocity = 0.0, start = 1.0e9 }}
outlet = {{ side = "top", pressure = {P_REF} }}
mesh = {{ nx = 1, ny = {ny} }}
"#
    ))
}

fn series_pressure(z: f64, t: f64) -> f64 {
    (0..20000)
        .map(|m| {
            let mm = (2 * m + 1) as f64 * PI / 2.0;
            2.0 / mm * (mm * z / H).sin() * (-mm * mm * t).exp()
        })
        .sum::<f64>()
        * S0
}

fn series_degree(t: f64) -> f64 {
    1.0 - (0..20000)
        .map(|m| {
            let mm = (2 * m + 1) as f64 * PI / 2.0;
            2.0 / (mm * mm) * (-mm * mm * t).exp()
        })
        .sum::<f64>()
}

/// Total compressive stress on the interface (Pa).
fn interface_stress(s: &FlowSolver) -> f64 {
    -flow_solver::interface::force(s).chunks(2).map(|f| f[1]).sum::<f64>() / 0.01
}

/// Advances one window (to t, of length dt) with the interface moved until it carries s0;
/// returns its displacement.
fn loaded_window(s: &mut FlowSolver, t: f64, dt: f64, u_start: f64) -> f64 {
    let saved = s.state().clone();
    let mut eval = |u: f64| -> f64 {
        s.restore(saved.clone());
        s.advance_to(t, &[[0.0, u, 0.0]; 2]).unwrap_or_else(|e| panic!("t = {t}: {e}"));
        interface_stress(s) - S0
    };
    let (mut u0, mut r0) = (u_start, eval(u_start));
    // Second secant point: a small part of what the window can settle.
    let settlement_end = H * S0 / MODULUS;
    let mut u1 = u_start + 1e-2 * settlement_end * (dt / consolidation_time()).min(1.0);
    let mut r1 = eval(u1);
    for _ in 0..50 {
        if r1.abs() <= 1e-9 * S0 {
            return u1;
        }
        let u2 = u1 - r1 * (u1 - u0) / (r1 - r0);
        (u0, r0) = (u1, r1);
        u1 = u2;
        r1 = eval(u1);
    }
    panic!("t = {t}: the load iteration did not converge (residual {r1} Pa)");
}

/// Runs `windows` windows of `dt`; returns (T, degree of consolidation, largest pressure error
/// over the cells relative to s0, largest pressure relative to s0) after each.
fn consolidate(solid: &str, ny: usize, dt: f64, windows: usize) -> Vec<(f64, f64, f64, f64)> {
    let mut s = column(solid, ny);
    let a = MODULUS; // the law's tangent at FVF0
    let settlement_end = H - H * a / (S0 + a);
    let mut u = 0.0;
    let mut out = Vec::new();
    for w in 1..=windows {
        let t = w as f64 * dt;
        u = loaded_window(&mut s, t, dt, u);
        let big_t = t / consolidation_time();
        let g = &s.state().geometry;
        let top = H;
        let mut worst: f64 = 0.0;
        let mut highest: f64 = f64::NEG_INFINITY;
        for (c, p) in s.state().pressure.iter().enumerate() {
            let z = top - g.centre[c][1];
            worst = worst.max((p - P_REF - series_pressure(z, big_t)).abs() / S0);
            highest = highest.max((p - P_REF) / S0);
        }
        let (_, _, h) = s.heights();
        out.push((big_t, (H - h) / settlement_end, worst, highest));
    }
    out
}

#[test]
fn series_gives_the_published_degree_at_t_0_2() {
    // DESIGN.md 5: U(T = 0.2) = 0.5041 (4 digits).
    assert!((series_degree(0.2) - 0.5041).abs() < 1e-4, "{}", series_degree(0.2));
}

#[test]
fn small_steps_reproduce_the_series_at_t_0_2() {
    for solid in SOLIDS {
        // dt = 1e-3 H^2 / c: 200 windows to T = 0.2.
        let rows = consolidate(solid, 40, 1e-3 * consolidation_time(), 200);
        let &(t, u, worst, highest) = rows.last().expect("200 windows");
        println!(
            "{solid}: T = {t}: U = {u} (series {}), pressure error {worst} s0, max p {highest} s0",
            series_degree(t)
        );
        // Issue 5: within 1 % (implicit Euler in time, 40 cells).
        assert!((t - 0.2).abs() < 1e-9);
        assert!((u / series_degree(t) - 1.0).abs() < 0.01, "U = {u}");
        assert!(worst < 0.01, "pressure profile off by {worst} s0");
        for &(t, u, worst, _) in rows.iter().filter(|r| r.0 >= 0.05) {
            assert!(
                (u / series_degree(t) - 1.0).abs() < 0.01 && worst < 0.01,
                "{solid}: T = {t}: U = {u}, profile {worst}"
            );
        }
    }
}

#[test]
fn tiny_steps_stay_undrained_and_do_not_diverge() {
    // dt = 1e-7 H^2 / c: the fixed-strain staggering would diverge here (DESIGN.md 3.1). The
    // load goes to the resin: away from the drained top the pressure equals s0 (1 %) and it
    // never exceeds it.
    for solid in SOLIDS {
        let ny = 40;
        let rows = consolidate(solid, ny, 1e-7 * consolidation_time(), 10);
        let mut s = column(solid, ny);
        let mut u = 0.0;
        for w in 1..=10 {
            u = loaded_window(&mut s, w as f64 * 1e-7 * consolidation_time(), 1e-7 * consolidation_time(), u);
        }
        for (c, p) in s.state().pressure.iter().enumerate().take(ny - 4) {
            assert!(((p - P_REF) / S0 - 1.0).abs() < 0.01, "cell {c}: p - p_ref = {}", p - P_REF);
        }
        for &(t, _, _, highest) in &rows {
            assert!(highest <= 1.0 + 1e-6, "{solid}: T = {t}: pressure {highest} s0 above the load");
        }
    }
}

#[test]
fn large_steps_reach_the_drained_state() {
    // dt = 100 H^2 / c. Implicit Euler damps the slowest mode by 1 / (1 + (pi/2)^2 dT) per step
    // (L-stable), 1 % after one step of dT = 100, so each window must be within 1 % of the
    // drained series (U(100) = 1 to 1e-100).
    for solid in SOLIDS {
        let rows = consolidate(solid, 40, 100.0 * consolidation_time(), 3);
        for &(t, u, worst, highest) in &rows {
            println!("{solid}: T = {t}: U = {u}, pressure error {worst} s0, max p {highest} s0");
            assert!((u / series_degree(t) - 1.0).abs() < 0.01, "T = {t}: U = {u}");
            assert!(worst < 0.01, "{solid}: T = {t}: pressure off by {worst} s0");
        }
    }
}
