//! Mandel's problem (DESIGN.md 5, issue 5) with the plane-strain fabric: a saturated slab of
//! width 2a squeezed between rigid frictionless plates by a constant total force from t = 0,
//! drained (and traction free) at its lateral faces x = +-a, incompressible resin and fibres
//! (Biot coefficient B = 1, undrained Poisson ratio nu_u = 1/2). Modelled by symmetry on the
//! quarter 0 <= x <= a: the left end (x = 0) is a sliding wall, the right end is free and is
//! the outlet; the mould wall on top is held (a symmetry plane for the solid), the interface at
//! the bottom is the loaded plate, sliding (`interface = "sliding"`).
//!
//! The force control is a harness around the solver, as a coupling partner would do it: each
//! window the uniform plate displacement is iterated (secant) until the total compressive
//! force on the interface is the load (to 1e-9 of it).
//!
//! Series solution (Abousleiman et al. 1996, with B = 1, nu_u = 1/2), sigma the mean plate
//! stress (force over a), c = K M / mu (M the drained constrained modulus), T = c t / a^2:
//!   p(x, t) - p_ref = 2 p0 sum_n sin(a_n) / (a_n - sin(a_n) cos(a_n)) (cos(a_n x / a) - cos(a_n)) exp(-a_n^2 T),
//!   p0 = (1 + nu_u) sigma / 3 = sigma / 2, tan(a_n) = (1 - nu) / (nu_u - nu) a_n.
//! Near the centre the pressure first rises above p0 (Mandel-Cryer): the drained faces soften,
//! the load moves to the stiffer undrained core.

mod common;

use common::solver;
use flow_solver::FlowSolver;
use std::f64::consts::PI;

const A: f64 = 0.01;
const B: f64 = 0.005;
const K: f64 = 1.0e-10;
const MU: f64 = 0.1;
const E: f64 = 1.0e6;
const NU: f64 = 0.2;
/// Mean plate stress (Pa): a strain of ~1e-3, where the linear theory holds to ~1e-3.
const SIGMA: f64 = 1.0e3;
const P_REF: f64 = 1.0e5;

fn constrained_modulus() -> f64 {
    E * (1.0 - NU) / ((1.0 + NU) * (1.0 - 2.0 * NU))
}

fn consolidation_time() -> f64 {
    A * A * MU / (K * constrained_modulus())
}

fn slab(nx: usize, ny: usize) -> FlowSolver {
    slab_on(nx, ny, "sliding", "")
}

/// The slab with its interface support `interface` and the scene lines `extra`.
fn slab_on(nx: usize, ny: usize, interface: &str, extra: &str) -> FlowSolver {
    // power-law with exponent 0: a constant modulus (the linear theory's material).
    solver(&format!(
        r#"
fabric = {{ length = {A}, height = {B}, fvf0 = 0.5, initial_saturation = 1.0,
           law = {{ kind = "power-law", e_ref = {E}, fvf_ref = 0.5, exponent = 0.0, nu = {NU} }},
           solid = {{ kind = "plane-strain", left = "sliding", right = "free", interface = "{interface}" }} }}
permeability = {{ kind = "constant", k = {K} }}
resin = {{ viscosity = {MU} }}
inlet = {{ side = "left", superficial_velocity = 0.0, start = 1.0e9 }}
outlet = {{ side = "right", pressure = {P_REF} }}
mesh = {{ nx = {nx}, ny = {ny} }}
{extra}
"#
    ))
}

/// The roots a_n of tan(a) = k a, k = (1 - nu) / (nu_u - nu) > 1: one in (0, pi/2), then one
/// in each (n pi, n pi + pi/2); bisection on sin(a) - k a cos(a).
fn roots(count: usize) -> Vec<f64> {
    let k = (1.0 - NU) / (0.5 - NU);
    let g = |a: f64| a.sin() - k * a * a.cos();
    (0..count)
        .map(|n| {
            let (mut lo, mut hi) = (n as f64 * PI + 1e-9, n as f64 * PI + PI / 2.0 - 1e-12);
            for _ in 0..200 {
                let mid = 0.5 * (lo + hi);
                if g(lo) * g(mid) <= 0.0 {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            0.5 * (lo + hi)
        })
        .collect()
}

/// Series pressure above p_ref over p0 at x (m) and T.
fn series(alphas: &[f64], x: f64, big_t: f64) -> f64 {
    alphas
        .iter()
        .map(|&a| 2.0 * a.sin() / (a - a.sin() * a.cos()) * ((a * x / A).cos() - a.cos()) * (-a * a * big_t).exp())
        .sum()
}

/// Compressive force on the plate (N per metre of width).
fn plate_force(s: &FlowSolver) -> f64 {
    -flow_solver::interface::force(s).chunks(2).map(|f| f[1]).sum::<f64>()
}

/// One window to `t` with the plate moved until it carries the load; returns its displacement.
fn loaded_window(s: &mut FlowSolver, t: f64, u_start: f64, nv: usize) -> f64 {
    let load = SIGMA * A;
    let saved = s.state().clone();
    let mut eval = |u: f64| -> f64 {
        s.restore(saved.clone());
        s.advance_to(t, &vec![[0.0, u, 0.0]; nv]).unwrap_or_else(|e| panic!("t = {t}: {e}"));
        plate_force(s) - load
    };
    let (mut u0, mut r0) = (u_start, eval(u_start));
    let mut u1 = u_start + 1e-3 * B * SIGMA / E;
    let mut r1 = eval(u1);
    for _ in 0..30 {
        if r1.abs() <= 1e-9 * load {
            return u1;
        }
        let u2 = u1 - r1 * (u1 - u0) / (r1 - r0);
        (u0, r0) = (u1, r1);
        u1 = u2;
        r1 = eval(u1);
    }
    panic!("t = {t}: the load iteration did not converge (residual {r1} N)");
}

#[test]
fn the_series_starts_at_p0_and_rises_above_it_at_the_centre() {
    // Checks of the reference itself: sum = 1 at T -> 0 away from the drained face (the
    // series converges like 1/n^2 there: 4000 terms, 1e-3), and the Mandel-Cryer rise.
    let alphas = roots(4000);
    for x in [0.0, 0.3 * A, 0.7 * A] {
        assert!((series(&alphas, x, 0.0) - 1.0).abs() < 1e-3, "x = {x}: {}", series(&alphas, x, 0.0));
    }
    let peak = (1..200).map(|k| series(&alphas, 0.0, k as f64 * 1e-3)).fold(0.0, f64::max);
    assert!(peak > 1.05, "peak {peak}");
}

#[test]
fn centre_pressure_follows_the_series_with_the_mandel_cryer_rise() {
    let (nx, ny) = (40, 2);
    let mut s = slab(nx, ny);
    let alphas = roots(400);
    let tc = consolidation_time();
    let p0 = 0.5 * SIGMA;
    // Windows of dT = 1e-3 to T = 0.1, then 5e-3 to T = 1 (implicit Euler: first order).
    let mut times: Vec<f64> = (1..=100).map(|k| k as f64 * 1e-3).collect();
    times.extend((1..=180).map(|k| 0.1 + k as f64 * 5e-3));
    let mut u = 0.0;
    let mut worst: f64 = 0.0;
    let (mut peak_numeric, mut peak_series): (f64, f64) = (0.0, 0.0);
    for &big_t in &times {
        u = loaded_window(&mut s, big_t * tc, u, nx + 1);
        // The centre: the pressure of the cells at the left end, at x = dx / 2.
        let x = 0.5 * A / nx as f64;
        let numeric = (0..ny).map(|j| s.state().pressure[j * nx] - P_REF).sum::<f64>() / ny as f64 / p0;
        let exact = series(&alphas, x, big_t);
        if big_t >= 0.01 {
            worst = worst.max((numeric - exact).abs());
        }
        peak_numeric = peak_numeric.max(numeric);
        peak_series = peak_series.max(exact);
    }
    println!("centre pressure: worst error {worst:e} p0, peak {peak_numeric} p0 (series {peak_series} p0)");
    // Issue 5: within 2 % (of p0, from T = 0.01 on, where the first windows have settled).
    assert!(worst < 0.02, "centre pressure off by {worst} p0");
    // The Mandel-Cryer rise above the initial pressure, and its size within 2 % of p0.
    assert!(peak_numeric > 1.02, "no rise above p0: peak {peak_numeric}");
    assert!((peak_numeric - peak_series).abs() < 0.02, "peak {peak_numeric} vs {peak_series}");
}

/// Largest pressure difference between neighbouring cells (Pa): cells c and c + 1 along x,
/// c and c + nx along y.
fn largest_jump(s: &FlowSolver, nx: usize, ny: usize) -> f64 {
    let p = &s.state().pressure;
    let mut jump: f64 = 0.0;
    for j in 0..ny {
        for i in 0..nx {
            let c = j * nx + i;
            if i + 1 < nx {
                jump = jump.max((p[c + 1] - p[c]).abs());
            }
            if j + 1 < ny {
                jump = jump.max((p[c + nx] - p[c]).abs());
            }
        }
    }
    jump
}

#[test]
fn the_pressure_has_no_checkerboard_at_tiny_and_huge_steps() {
    // Issue 11: the monolithic Newton converges at dt = 1e-7 a^2 / c (undrained: the nodal
    // displacements with cell pressures are not inf-sup stable, so without the stabilisation
    // the pressure may oscillate from cell to cell) and at 100 a^2 / c (drained), and the
    // pressure, smooth in both (uniform p0 undrained: Mandel's initial state; p_ref drained),
    // jumps by less than 1e-3 p0 between neighbouring cells. The drained face is a diffusion
    // length of 3e-4 a into the first step, well inside its cell (dx = a / 20): implicit
    // Euler lowers that cell by ~ c dt / (dx dx / 2) = 8e-5 p0.
    let (nx, ny) = (20, 4);
    let mut s = slab(nx, ny);
    let tc = consolidation_time();
    let p0 = 0.5 * SIGMA;
    let mut u = 0.0;
    for (t, what) in [(1e-7 * tc, "undrained"), (100.0 * tc, "draining"), (200.0 * tc, "drained")] {
        u = loaded_window(&mut s, t, u, nx + 1);
        let jump = largest_jump(&s, nx, ny);
        let p = &s.state().pressure;
        let mean = p.iter().map(|v| v - P_REF).sum::<f64>() / p.len() as f64;
        println!("{what}: largest jump {:e} p0, mean pressure {} p0", jump / p0, mean / p0);
        assert!(jump < 1e-3 * p0, "{what}: pressure jumps by {} p0 between neighbours", jump / p0);
        // Undrained the slab carries half the load in its pore pressure (p0 = sigma / 2, to
        // the boundary cells' 8e-5 and the linear theory's 1e-3). A step of 100 a^2 / c
        // leaves the slowest mode at 1 / (1 + a_1^2 100) ~ 6e-3 of it (implicit Euler, a_1 =
        // 1.3), a second one at ~4e-5.
        match what {
            "undrained" => assert!((mean / p0 - 1.0).abs() < 2e-3, "{what}: mean pressure {} p0", mean / p0),
            "draining" => assert!(mean > 0.0 && mean < 1e-2 * p0, "{what}: mean pressure {} p0", mean / p0),
            _ => assert!(mean.abs() < 1e-3 * p0, "{what}: mean pressure {} p0", mean / p0),
        }
    }
}

/// The slab bonded to its core, with `stabilisation` as numerics.pressure_stabilisation (the
/// test indents it by a cosine, deepest at the sliding end, nothing at the free one).
fn indented_slab(nx: usize, ny: usize, stabilisation: f64) -> FlowSolver {
    slab_on(nx, ny, "bonded", &format!("numerics = {{ pressure_stabilisation = {stabilisation} }}"))
}

/// The largest checkerboard amplitude |p00 - p10 - p01 + p11| / 4 over the 2 x 2 blocks of
/// cells in the first half of the slab, over the largest |p - p_ref|. A checkerboard of
/// amplitude a gives a; a smooth field h^2 |p_xy| / 4.
fn checkerboard_in_first_half(s: &FlowSolver, nx: usize, ny: usize) -> f64 {
    let p = &s.state().pressure;
    let level = p.iter().fold(0.0, |m: f64, v| m.max((v - P_REF).abs()));
    let mut amplitude: f64 = 0.0;
    for j in 0..ny - 1 {
        for i in 0..nx / 2 - 1 {
            let c = j * nx + i;
            amplitude = amplitude.max((p[c] - p[c + 1] - p[c + nx] + p[c + nx + 1]).abs() / 4.0);
        }
    }
    amplitude / level
}

#[test]
fn the_stabilisation_removes_the_checkerboard_of_an_undrained_indentation() {
    // Issue 11: cell pressures with nodal displacements are not inf-sup stable. Undrained
    // (dt = 1e-7 a^2 / c), a bonded slab indented by a cosine and free at one end checkerboards
    // without the stabilisation: measured 4.1e-3 of the pressure level in the slab's first
    // half (away from the free end, whose bonded corner is singular). With Rodrigo et al.'s
    // coefficient 1/4: 5.2e-4, which bounds the smooth field's own h^2 p_xy / 4 too. The
    // bound is the issue's 1e-3; the unstabilised run shows that the case excites the mode,
    // so the test can fail. (With both ends sliding there was none either way, below 2e-6:
    // the mode needs the free end.)
    let (nx, ny) = (40, 16);
    let tc = consolidation_time();
    let indentation = |s: &FlowSolver| -> Vec<[f64; 3]> {
        let n = s.topology().nx;
        (0..=n).map(|i| [0.0, 0.5e-3 * B * (1.0 + (PI * i as f64 / n as f64).cos()), 0.0]).collect()
    };
    let mut measured = Vec::new();
    for stabilisation in [0.25, 0.0] {
        let mut s = indented_slab(nx, ny, stabilisation);
        let u = indentation(&s);
        s.advance_to(1e-7 * tc, &u).unwrap_or_else(|e| panic!("stabilisation {stabilisation}: {e}"));
        let amplitude = checkerboard_in_first_half(&s, nx, ny);
        println!("stabilisation {stabilisation}: checkerboard {amplitude:.2e} of the pressure level");
        measured.push(amplitude);
    }
    assert!(measured[0] < 1e-3, "stabilised: checkerboard {:e} of the pressure level", measured[0]);
    assert!(measured[1] > 1e-3, "unstabilised: {:e}; the case no longer excites the mode", measured[1]);
}
