//! A compaction law per zone (issue 13): a 2D strip whose left half is the preform's own fabric
//! (linear hypoelastic) and whose right half is the zone "stiff" (power law, exponent 2), on a
//! compliant interface (the Robin spring of DESIGN.md 3.3, compliance C, run alone: the bottom
//! of each column gives by C times its stress). Squeezed dry by the stroke, each node column
//! settles where its own law balances the spring: sigma_z(h) = (h - (h0 - stroke)) / C, the
//! lumped equilibrium of compaction.rs per law. Then filled at a small rate: behind the front
//! each zone's pressure gradient is what Darcy gives with its own K(FVF_z) and height h_z.
//! Mesh by gmsh from tests/meshes/strip-zones.geo.

mod common;

use std::path::Path;

use common::{error_of, gmsh, run, solver};
use flow_solver::FlowSolver;

const H0: f64 = 0.004;
const FVF0: f64 = 0.25;
const STROKE: f64 = 0.002;
const LENGTH: f64 = 0.2;
/// The interface compliance (m/Pa): 20 mm of foam with E = 10 MPa, nu = 0.3 (compaction.rs).
const COMPLIANCE: f64 = 1.5e-9;
/// Constrained modulus over Young's modulus at nu = 0.3.
const CONFINEMENT: f64 = (1.0 - 0.3) / ((1.0 + 0.3) * (1.0 - 2.0 * 0.3));

/// The preform's law (E = e_ref FVF / fvf_ref) and the zone's (E = e_ref (FVF / fvf_ref)^2).
const OWN: (f64, f64) = (1.0e6, 1.0);
const STIFF: (f64, f64) = (4.0e6, 2.0);

fn scene(msh: &Path, gate: &str) -> String {
    format!(
        r#"
fabric = {{ length = {LENGTH}, height = {H0}, fvf0 = {FVF0},
           law = {{ kind = "power-law", e_ref = {e1}, fvf_ref = 0.5, exponent = {n1}, nu = 0.3 }} }}
permeability = {{ kind = "exponential", c0 = 1.0e-8, c1 = -9.2103 }}
resin = {{ viscosity = 0.1 }}
mould = {{ stroke = {STROKE}, stroke_time = 0.5 }}
interface_compliance = {{ kind = "uniform", value = {COMPLIANCE} }}
{gate}
vents = [{{ group = "right", pressure = 1.0e5 }}]
zones = [{{ group = "stiff", permeability = {{ kind = "exponential", c0 = 1.0e-8, c1 = -9.2103 }},
           law = {{ kind = "power-law", e_ref = {e2}, fvf_ref = 0.5, exponent = {n2}, nu = 0.3 }} }}]
mesh = {{ surface = "{msh}", ny = 2 }}
"#,
        e1 = OWN.0,
        n1 = OWN.1,
        e2 = STIFF.0,
        n2 = STIFF.1,
        msh = msh.display()
    )
}

/// The confined stress of the power law integrated in closed form from h0 to h:
/// M0 / n ((FVF / fvf_ref)^n - (FVF0 / fvf_ref)^n), FVF = FVF0 h0 / h (compaction.rs's
/// quadrature of the same law agrees to 1e-6).
fn law_stress((e_ref, n): (f64, f64), h: f64) -> f64 {
    let fvf = FVF0 * H0 / h;
    CONFINEMENT * e_ref / n * ((fvf / 0.5).powf(n) - (FVF0 / 0.5).powf(n))
}

/// The column height where the law balances the spring: h - (h0 - stroke) = C sigma(h), by
/// bisection (the left side rises from -C sigma to the stroke over [h0 - stroke, h0]).
fn lumped_height(law: (f64, f64)) -> f64 {
    let f = |h: f64| h - (H0 - STROKE) - COMPLIANCE * law_stress(law, h);
    let (mut a, mut b) = (H0 - STROKE, H0);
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

/// Per node column, its base x and its height.
fn column_heights(s: &FlowSolver) -> Vec<(f64, f64)> {
    let t = s.topology();
    let nodes = &s.state().geometry.nodes;
    (0..t.column_count())
        .map(|v| {
            let (base, top) = (nodes[t.column_node(v, 0)], nodes[t.column_node(v, t.ny)]);
            (base[0], ((top[0] - base[0]).powi(2) + (top[1] - base[1]).powi(2)).sqrt())
        })
        .collect()
}

/// Which law a column at x has: the zone right of x = 0.1; the border column's tributary
/// length is half in each, a tie, which goes to the preform (column_laws.rs).
fn law_at(x: f64) -> (f64, f64) {
    if x > 0.1 + 1e-9 {
        STIFF
    } else {
        OWN
    }
}

#[test]
fn each_zone_compacts_dry_by_its_own_law() {
    let msh = gmsh("strip-zones", 1, &[], "dry");
    let mut s = solver(&scene(&msh, r#"gates = [{ group = "left", flow_rate = 1.0e-8, open = 100.0 }]"#));
    std::fs::remove_file(&msh).ok();
    run(&mut s, 0.6, 0.05, |_| {});
    let (h_own, h_stiff) = (lumped_height(OWN), lumped_height(STIFF));
    let mut worst: f64 = 0.0;
    for (x, h) in column_heights(&s) {
        worst = worst.max((h / lumped_height(law_at(x)) - 1.0).abs());
    }
    println!(
        "lumped heights: own {h_own:.6e} m, stiff {h_stiff:.6e} m ({:.2} % apart); columns off by at most {worst:.2e}",
        100.0 * (h_stiff / h_own - 1.0)
    );
    // The zones really differ (by far more than the tolerance): the stiff one is compacted less.
    assert!(h_stiff / h_own - 1.0 > 0.05);
    // The spring is inside each column's own solve (solid.rs, stopped at 1e-15 of the length):
    // each column is its lumped root to round-off; 1e-9 leaves room for the bisection above.
    assert!(worst < 1e-9, "a column is off its law's lumped height by {worst}");
    // FVF = FVF0 h0 / h_z in the cells between two columns of the same zone (fibre conserved).
    let dx = LENGTH / s.topology().nx as f64;
    let centres = &s.state().geometry.centre;
    let mut worst_fvf: f64 = 0.0;
    for (c, f) in s.fvf().iter().enumerate() {
        let x = centres[c][0];
        if (x - 0.1).abs() < dx {
            continue;
        }
        worst_fvf = worst_fvf.max((f / (FVF0 * H0 / lumped_height(law_at(x))) - 1.0).abs());
    }
    println!("FVF off by at most {worst_fvf:.2e}");
    assert!(worst_fvf < 1e-9, "FVF off by {worst_fvf}");
}

#[test]
fn each_zone_fills_with_the_permeability_of_its_own_compaction() {
    // Q per metre of width: the resin pressure stays ~300 Pa, so it moves the heights by about
    // C 300 Pa = 5e-7 m (2e-4 of h) and K(FVF) by 9.2 FVF 2e-4 = 1e-3 (printed below).
    let q = 1.0e-8;
    let msh = gmsh("strip-zones", 1, &[], "fill");
    let mut s = solver(&scene(&msh, &format!(r#"gates = [{{ group = "left", flow_rate = {q}, open = 1.0 }}]"#)));
    std::fs::remove_file(&msh).ok();
    let pores = |law| lumped_height(law) - FVF0 * H0;
    // Fill to 90 % of the strip: the left half and 80 % of the right one.
    let t_end = 1.0 + (0.1 * pores(OWN) + 0.08 * pores(STIFF)) / q;
    run(&mut s, t_end, t_end / 20.0, |_| {});
    let permeability = |law| 1.0e-8 * (-9.2103 * FVF0 * H0 / lumped_height(law)).exp();
    // Darcy in each zone: dp/dx = -Q mu / (K_z h_z), measured between the first-layer cell
    // centres at x = 0.02 and 0.08 (own), 0.12 and 0.16 (stiff), all full.
    let t = s.topology();
    let g = &s.state().geometry;
    let p = &s.state().pressure;
    let sat = s.saturation();
    let cell_at = |x: f64| (0..t.nx).min_by(|&a, &b| (g.centre[a][0] - x).abs().total_cmp(&(g.centre[b][0] - x).abs()));
    let gradient = |x1: f64, x2: f64| {
        let (a, b) = (cell_at(x1).expect("cells"), cell_at(x2).expect("cells"));
        assert!(sat[a] > 1.0 - 1e-9 && sat[b] > 1.0 - 1e-9, "cells at {x1}, {x2} not full");
        (p[b] - p[a]) / (g.centre[b][0] - g.centre[a][0])
    };
    let mut worst: f64 = 0.0;
    for (name, law, x1, x2) in [("own", OWN, 0.02, 0.08), ("stiff", STIFF, 0.12, 0.16)] {
        let exact = -q * 0.1 / (permeability(law) * lumped_height(law));
        let got = gradient(x1, x2);
        println!(
            "{name}: h {:.5e} m, K {:.4e} m^2, dp/dx {got:.5e} Pa/m against {exact:.5e} ({:+.2e})",
            lumped_height(law),
            permeability(law),
            got / exact - 1.0
        );
        worst = worst.max((got / exact - 1.0).abs());
    }
    let ratio = gradient(0.12, 0.16) / gradient(0.02, 0.08);
    println!("gradient ratio stiff / own {ratio:.4}");
    // The stiffer zone is compacted less, so it is more permeable and thicker: a clearly
    // smaller gradient.
    assert!(ratio < 0.8, "the zones' gradients differ by too little: {ratio}");
    // 2e-3: the resin pressure's own effect on the heights and K (~1e-3, header) and the
    // storage behind the moving front (C dp/dt over the filled length, ~1e-4 of Q); measured
    // 2.5e-4 and 8e-5.
    assert!(worst < 2e-3, "a zone's pressure gradient is off Darcy with its own K(FVF) by {worst}");
}

/// `text` with `from` replaced (which must be in it).
fn replaced(text: &str, from: &str, to: &str) -> String {
    assert!(text.contains(from), "{from:?} not in the scene");
    text.replace(from, to)
}

#[test]
fn bad_zone_laws_name_the_file_and_the_key() {
    let msh = gmsh("strip-zones", 1, &[], "bad");
    let text = scene(&msh, r#"gates = [{ group = "left", flow_rate = 1.0e-8 }]"#);
    let negative = error_of(&replaced(&text, "e_ref = 4000000", "e_ref = -1.0"));
    let rigid_zone = error_of(&replaced(
        &text,
        r#"law = { kind = "power-law", e_ref = 4000000, fvf_ref = 0.5, exponent = 2, nu = 0.3 }"#,
        r#"law = { kind = "rigid" }"#,
    ));
    let own_law = r#",
           law = { kind = "power-law", e_ref = 1000000, fvf_ref = 0.5, exponent = 1, nu = 0.3 }"#;
    let robin = r#"interface_compliance = { kind = "uniform", value = 0.0000000015 }"#;
    let rigid_preform = error_of(&replaced(&replaced(&text, own_law, ""), robin, ""));
    std::fs::remove_file(&msh).ok();
    for (msg, parts) in [
        (&negative, &["<inline>", "participants.flow.zones[0].law.e_ref", "-1", "> 0"][..]),
        (&rigid_zone, &["<inline>", "participants.flow.zones[0].law.kind", "rigid", "poro-elastic kinds"][..]),
        (&rigid_preform, &["<inline>", "participants.flow.zones[0].law.kind", "poro-elastic preform"][..]),
    ] {
        println!("{msg}");
        for p in parts {
            assert!(msg.contains(p), "{p:?} missing from: {msg}");
        }
    }
}
