//! DESIGN.md 5 / issue 5: the poro-elastic fabric (hypoelastic law, E = e_ref FVF / fvf_ref, and
//! the other laws) compacted by the mould stroke, dry and saturated, against the law integrated
//! in 1D and the static force balance, with both fabric solids (`fabric.solid`): the
//! through-thickness columns and the plane-strain solid.

mod common;

use common::{run, solver};
use flow_solver::FlowSolver;

const H0: f64 = 0.004;
const FVF0: f64 = 0.25;
const LENGTH: f64 = 0.2;

fn section(nu: f64, saturation: f64, nx: usize) -> String {
    format!(
        r#"
fabric = {{ length = {LENGTH}, height = {H0}, bottom = 0.02, fvf0 = {FVF0}, initial_saturation = {saturation},
           law = {{ kind = "hypoelastic", e_ref = 1.0e6, fvf_ref = 0.5, nu = {nu} }} }}
permeability = {{ kind = "exponential", c0 = 1.0e-8, c1 = -9.2103 }}
resin = {{ viscosity = 0.1 }}
mould = {{ stroke = 0.002, stroke_time = 0.5 }}
inlet = {{ side = "left", superficial_velocity = 0.01, start = 100.0 }}
outlet = {{ side = "right", pressure = 1.0e5 }}
mesh = {{ nx = {nx}, ny = 4 }}
"#
    )
}

/// The two fabric solids.
const SOLIDS: [&str; 2] = ["columns", "plane-strain"];

/// The section with `fabric.solid = { kind = solid }`.
fn on(solid: &str, text: &str) -> String {
    let out = text.replacen("fabric = { ", &format!("fabric = {{ solid = {{ kind = \"{solid}\" }}, "), 1);
    assert!(out.contains(solid));
    out
}

/// Compressive stress of the law integrated in 1D from h0 to h: the integral of the constrained
/// modulus M(FVF) = E(FVF) (1 - nu) / ((1 + nu) (1 - 2 nu)) over d ln(h0 / h), FVF = FVF0 h0 / h,
/// by the midpoint rule on 100000 intervals (relative error ~ 1e-11).
fn law_integrated(nu: f64, h: f64) -> f64 {
    let confinement = (1.0 - nu) / ((1.0 + nu) * (1.0 - 2.0 * nu));
    let n = 100_000;
    let total = (H0 / h).ln();
    (0..n)
        .map(|k| {
            let e = (k as f64 + 0.5) * total / n as f64;
            let fvf = FVF0 * e.exp();
            confinement * 1.0e6 * fvf / 0.5 * total / n as f64
        })
        .sum()
}

/// Sum of the y components of the force on the core (N per metre of width).
fn interface_force_y(s: &FlowSolver) -> f64 {
    flow_solver::interface::force(s).chunks(2).map(|f| f[1]).sum()
}

#[test]
fn dry_stroke_follows_the_law_integrated_in_1d() {
    for (solid, nu) in SOLIDS.iter().flat_map(|s| [(*s, 0.0), (*s, 0.3)]) {
        let mut s = solver(&on(solid, &section(nu, 0.0, 10)));
        let mut worst_stress: f64 = 0.0;
        let mut worst_fvf: f64 = 0.0;
        let mut windows = 0;
        run(&mut s, 0.5, 0.01, |s| {
            let (_, _, h) = s.heights();
            let expect = law_integrated(nu, h);
            let stress = s.mould_force() / LENGTH;
            worst_stress = worst_stress.max((stress / expect - 1.0).abs());
            for f in s.fvf() {
                worst_fvf = worst_fvf.max((f / (FVF0 * H0 / h) - 1.0).abs());
            }
            windows += 1;
        });
        let (_, _, h) = s.heights();
        println!("{solid}, nu {nu}: stress-height curve off by {worst_stress:e}, FVF by {worst_fvf:e}");
        // The interface is fixed: the stroke alone sets the height.
        assert!((h - 0.002).abs() < 1e-15, "{solid}, nu {nu}: height {h}");
        // 1e-6: issue 5 (the stress-height curve to 1e-6 relative).
        assert!(worst_stress < 1e-6, "{solid}, nu {nu}: stress off by {worst_stress}");
        // Fibre conserved: FVF = FVF0 h0 / h to round-off.
        assert!(worst_fvf < 1e-12, "{solid}, nu {nu}: FVF off by {worst_fvf}");
        assert_eq!(windows, 50);
    }
}

#[test]
fn force_on_the_core_balances_the_mould_force() {
    // Dry at the end of the stroke and saturated in the middle of it (squeeze flow, pressure
    // varying along x): quasi-static equilibrium of every column, so the force on the core
    // equals the force on the mould wall (issue 5: to 1e-8 relative).
    // Both solids, the plane-strain one by its Newton on nodes and pressures together.
    let cases =
        [("columns", 0.0, 0.5), ("columns", 1.0, 0.25), ("plane-strain", 0.0, 0.5), ("plane-strain", 1.0, 0.25)];
    for (solid, saturation, t_end) in cases {
        let mut s = solver(&on(solid, &section(0.3, saturation, 20)));
        run(&mut s, t_end, 0.01, |_| {});
        let mould = s.mould_force();
        let core = -interface_force_y(&s);
        assert!(mould > 0.0);
        println!("{solid}, saturation {saturation}: core {core} N, mould {mould} N, relative {:e}", core / mould - 1.0);
        assert!((core / mould - 1.0).abs() < 1e-8, "{solid}, saturation {saturation}: core {core} vs mould {mould}");
        if saturation > 0.0 {
            let p = &s.state().pressure;
            assert!(p[0] - p[19] > 1.0, "no squeeze pressure gradient: {} {}", p[0], p[19]);
        }
    }
}

/// Lumped equilibrium of DESIGN.md 3: sigma(h) = (stroke - (h0 - h)) / C, by bisection.
fn lumped_height(compliance: f64, nu_fabric: f64) -> f64 {
    let f = |h: f64| law_closed(nu_fabric, h) - (0.002 - (H0 - h)) / compliance;
    let (mut a, mut b) = (0.002, H0);
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        if f(a) * f(m) <= 0.0 {
            b = m;
        } else {
            a = m;
        }
    }
    0.5 * (a + b)
}

/// The law integrated in closed form: M(FVF0) (h0 / h - 1) (checked against the quadrature).
fn law_closed(nu: f64, h: f64) -> f64 {
    let confinement = (1.0 - nu) / ((1.0 + nu) * (1.0 - 2.0 * nu));
    confinement * 1.0e6 * FVF0 / 0.5 * (H0 / h - 1.0)
}

/// Spring-bed compliance of the 20 mm foam of modulus `e_foam`, nu = 0.3: h / M_oed.
fn spring_bed(e_foam: f64) -> f64 {
    let nu = 0.3;
    0.02 / (e_foam * (1.0 - nu) / ((1.0 + nu) * (1.0 - 2.0 * nu)))
}

/// Runs the stroke against a spring bed (the stub's model: displacement = C force / tributary
/// length), iterating each window to convergence (fixed point with Aitken relaxation).
fn compact_against_spring_bed(solid: &str, nx: usize, compliance: f64) -> (f64, usize) {
    let mut s = solver(&on(solid, &section(0.0, 0.0, nx)));
    let dx = LENGTH / nx as f64;
    let tributary: Vec<f64> = (0..=nx).map(|v| if v == 0 || v == nx { 0.5 * dx } else { dx }).collect();
    let mut u: Vec<[f64; 3]> = vec![[0.0; 3]; nx + 1];
    let mut max_iterations = 0;
    for w in 1..=50 {
        let t = w as f64 * 0.01;
        let saved = s.state().clone();
        let mut omega = 0.5;
        let mut previous_residual: Option<Vec<f64>> = None;
        let mut iterations = 0;
        loop {
            iterations += 1;
            assert!(iterations < 100, "window {w}: spring-bed iteration does not converge");
            s.restore(saved.clone());
            s.advance_to(t, &u).expect("advance");
            let f = flow_solver::interface::force(&s);
            let target: Vec<f64> = (0..=nx).map(|v| compliance * f[2 * v + 1] / tributary[v]).collect();
            let residual: Vec<f64> = (0..=nx).map(|v| target[v] - u[v][1]).collect();
            let size = residual.iter().map(|r| r.abs()).fold(0.0, f64::max);
            let scale = target.iter().map(|r| r.abs()).fold(1e-30, f64::max);
            // Round-off of the node positions (~1e-18 m) bounds what can be reached.
            if size <= 1e-12 * scale + 1e-16 {
                break;
            }
            if let Some(prev) = &previous_residual {
                let d: Vec<f64> = residual.iter().zip(prev).map(|(a, b)| a - b).collect();
                let dd: f64 = d.iter().map(|x| x * x).sum();
                if dd > 0.0 {
                    omega = -omega * prev.iter().zip(&d).map(|(a, b)| a * b).sum::<f64>() / dd;
                }
            }
            for v in 0..=nx {
                u[v][1] += omega * residual[v];
            }
            previous_residual = Some(residual);
        }
        max_iterations = max_iterations.max(iterations);
    }
    (s.heights().2, max_iterations)
}

#[test]
fn lumped_model_reproduces_the_published_heights() {
    // DESIGN.md 3: 2.43 mm at E_foam = 10 MPa, 2.65 mm at 5 MPa; within 5 % (calibration targets).
    for (e_foam, published) in [(10.0e6, 2.43e-3), (5.0e6, 2.65e-3)] {
        let h = lumped_height(spring_bed(e_foam), 0.0);
        println!("E_foam {e_foam:e}: lumped height {h:e} m, published {published:e} m");
        assert!((h / published - 1.0).abs() < 0.05, "E_foam {e_foam}: {h}");
    }
    // The closed form used by the lumped model is the law integrated in 1D.
    for h in [0.0035, 0.0025, 0.002] {
        assert!((law_closed(0.3, h) / law_integrated(0.3, h) - 1.0).abs() < 1e-9);
    }
}

#[test]
fn spring_bed_compaction_matches_the_lumped_equilibrium() {
    for e_foam in [10.0e6, 5.0e6] {
        let c = spring_bed(e_foam);
        let exact = lumped_height(c, 0.0);
        let (h1, it1) = compact_against_spring_bed("columns", 1, c);
        // Issue 5: the lumped root to 1e-4 relative in 1D; the 2D runs with a uniform stroke
        // match their 1D counterpart (same 1e-4).
        assert!((h1 / exact - 1.0).abs() < 1e-4, "1D: {h1} vs {exact}");
        for (solid, nx) in [("columns", 20), ("plane-strain", 1), ("plane-strain", 20)] {
            let (h2, it2) = compact_against_spring_bed(solid, nx, c);
            println!("E_foam {e_foam:e}: lumped {exact:e}, 1D {h1:e} ({it1} it), {solid} nx = {nx} {h2:e} ({it2} it)");
            assert!((h2 / h1 - 1.0).abs() < 1e-4, "{solid} nx = {nx}: {h2} vs 1D {h1}");
        }
    }
}

#[test]
fn split_converges_at_tiny_steps_behind_a_front() {
    // Filling (inlet at 3 bar, the mould held after a 1 mm stroke) with an interface that
    // tilts along x, then windows of 1e-6 s: full columns next to front columns share node
    // columns, and neighbouring node columns differ in height. The split must converge in
    // numerics.max_solid_iterations (an error otherwise), and the resin is conserved.
    for solid in SOLIDS {
        let text = on(solid, &section(0.3, 0.0, 20))
            .replace("stroke = 0.002", "stroke = 0.001")
            .replace("superficial_velocity = 0.01, start = 100.0", "pressure = 3.0e5, start = 0.5");
        let mut s = solver(&text);
        let nv = 21;
        let tilt =
            |t: f64| -> Vec<[f64; 3]> { (0..nv).map(|v| [0.0, -4e-4 * t.min(1.0) * v as f64 / 20.0, 0.0]).collect() };
        let mut t = 0.0;
        for _ in 0..150 {
            t += 0.01;
            s.advance_to(t, &tilt(t)).unwrap_or_else(|e| panic!("t = {t}: {e}"));
        }
        let fill = s.fill_fraction();
        assert!(fill > 0.1 && fill < 0.9, "fill {fill}");
        for _ in 0..5 {
            t += 1e-6;
            s.advance_to(t, &tilt(t)).unwrap_or_else(|e| panic!("t = {t}: {e}"));
        }
        let (hmin, hmax, _) = s.heights();
        assert!(hmax - hmin > 1e-4, "heights {hmin} {hmax}");
        assert!(s.mass_balance_error().abs() < 1e-12 * s.resin_volume(), "{solid}");
    }
}

#[test]
fn force_balance_holds_with_heights_varying_along_x() {
    // A saturated layer whose interface tilts (rises 0.4 mm at the right end), in windows of
    // 1e-6 s and 1e-2 s: neighbouring node columns of different heights share cells; each
    // column is in equilibrium, so the core sees the mould's force (1e-8, issue 5).
    // The plane-strain solid at 1e-2 s only: at 1e-6 s the tilt drives the pore volume out at a
    // lateral pressure gradient of ~1e12 Pa/m (35000 bar measured), a million times the
    // fabric's modulus per length, which washes the solid sideways until a cell collapses
    // (the columns cannot move sideways and carry it).
    for (solid, window) in [("columns", 1e-6), ("columns", 1e-2), ("plane-strain", 1e-2)] {
        let mut s = solver(&on(solid, &section(0.3, 1.0, 20)));
        let nv = 21;
        for w in 1..=5 {
            let t = w as f64 * window;
            let u: Vec<[f64; 3]> = (0..nv).map(|v| [0.0, 4e-4 * (w as f64 / 5.0) * v as f64 / 20.0, 0.0]).collect();
            s.advance_to(t, &u).unwrap_or_else(|e| panic!("window {window}: {e}"));
        }
        let (hmin, hmax, _) = s.heights();
        assert!(hmax - hmin > 3e-4, "heights {hmin} {hmax}");
        let mould = s.mould_force();
        let core = -interface_force_y(&s);
        assert!((core / mould - 1.0).abs() < 1e-8, "{solid}, window {window}: core {core} vs mould {mould}");
    }
}

#[test]
fn dry_stroke_follows_the_power_law_integrated_in_1d() {
    // E = e_ref (FVF / fvf_ref)^n: the stress-height curve is the integral of the constrained
    // modulus over d ln(h0 / h) (midpoint rule, 1e5 intervals), to 1e-6 (issue 5).
    for exponent in [0.0, 3.0] {
        let law =
            format!(r#"law = {{ kind = "power-law", e_ref = 1.0e6, fvf_ref = 0.5, exponent = {exponent}, nu = 0.3 }}"#);
        let text = section(0.3, 0.0, 10)
            .replace(r#"law = { kind = "hypoelastic", e_ref = 1.0e6, fvf_ref = 0.5, nu = 0.3 }"#, &law);
        assert!(text.contains("power-law"));
        let mut s = solver(&text);
        let confinement = (1.0 - 0.3) / ((1.0 + 0.3) * (1.0 - 2.0 * 0.3));
        let mut worst: f64 = 0.0;
        run(&mut s, 0.5, 0.01, |s| {
            let (_, _, h) = s.heights();
            let n = 100_000;
            let total = (H0 / h).ln();
            let expect: f64 = (0..n)
                .map(|k| {
                    let fvf = FVF0 * ((k as f64 + 0.5) * total / n as f64).exp();
                    confinement * 1.0e6 * (fvf / 0.5).powf(exponent) * total / n as f64
                })
                .sum();
            worst = worst.max((s.mould_force() / LENGTH / expect - 1.0).abs());
        });
        println!("power law n = {exponent}: stress-height curve off by {worst:e}");
        assert!(worst < 1e-6, "n = {exponent}: stress off by {worst}");
    }
}

#[test]
fn restoring_a_checkpoint_repeats_a_poro_elastic_window_exactly() {
    // The coupler repeats windows from a checkpoint: the fabric's state must be all in it.
    let mut s = solver(&section(0.3, 1.0, 20));
    run(&mut s, 0.1, 0.01, |_| {});
    let saved = s.state().clone();
    let u: Vec<[f64; 3]> = (0..21).map(|v| [0.0, -1e-5 * v as f64 / 20.0, 0.0]).collect();
    s.advance_to(0.11, &u).expect("advance");
    let first = flow_solver::interface::force(&s);
    s.restore(saved);
    s.advance_to(0.11, &u).expect("advance again");
    assert_eq!(first, flow_solver::interface::force(&s));
}

#[test]
fn dry_stroke_follows_the_tabulated_and_st_venant_kirchhoff_laws() {
    // Tabulated: the confined stress is the table (linear in FVF) minus its value at FVF0;
    // St. Venant-Kirchhoff: M l (1 - l^2) / 2, l = h / h0, to a stroke of 1.68 mm (l = 0.58,
    // just above its limit 1/sqrt(3)). Both to 1e-6 (issue 5), with both solids.
    let table = r#"law = { kind = "tabulated", fvf = [0.2, 0.3, 0.4, 0.55], stress = [-2.0e4, 3.0e4, 2.0e5, 9.0e5], nu = 0.3 }"#;
    let svk = r#"law = { kind = "st-venant-kirchhoff", e = 1.0e6, nu = 0.3 }"#;
    let table_stress = |fvf: f64| -> f64 {
        let (f, s) = ([0.2, 0.3, 0.4, 0.55], [-2.0e4, 3.0e4, 2.0e5, 9.0e5]);
        let k = if fvf < 0.3 {
            0
        } else if fvf < 0.4 {
            1
        } else {
            2
        };
        s[k] + (s[k + 1] - s[k]) / (f[k + 1] - f[k]) * (fvf - f[k])
    };
    let m = 1.0e6 * (1.0 - 0.3) / ((1.0 + 0.3) * (1.0 - 0.6));
    for solid in SOLIDS {
        for (law, stroke) in [(table, 0.002), (svk, 0.00168)] {
            let text = on(solid, &section(0.3, 0.0, 10))
                .replace(r#"law = { kind = "hypoelastic", e_ref = 1.0e6, fvf_ref = 0.5, nu = 0.3 }"#, law)
                .replace("stroke = 0.002", &format!("stroke = {stroke}"));
            let mut s = solver(&text);
            let mut worst: f64 = 0.0;
            run(&mut s, 0.5, 0.01, |s| {
                let (_, _, h) = s.heights();
                let expect = if law == table {
                    table_stress(FVF0 * H0 / h) - table_stress(FVF0)
                } else {
                    let l = h / H0;
                    0.5 * m * l * (1.0 - l * l)
                };
                worst = worst.max((s.mould_force() / LENGTH / expect - 1.0).abs());
            });
            println!("{solid}, {law}: stress-height curve off by {worst:e}");
            assert!(worst < 1e-6, "{solid}, {law}: off by {worst}");
        }
    }
}
