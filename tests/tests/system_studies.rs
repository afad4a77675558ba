//! The four parameter studies of DESIGN.md 3 (cases/sandwich/sweeps/), each member a full
//! coupled run of the reference case (hypoelastic fabric E = 1 MPa FVF / 0.5 with nu = 0,
//! K = 1e-8 exp(-9.2103 FVF) m^2, mu = 0.1 Pa s, 20 mm linear foam E = 10 MPa, nu = 0.3 in
//! core-solver (plane strain, rollers at the ends), 2 mm stroke in 0.5 s, then 0.01 m/s for 15 s;
//! serial-implicit IQN-ILS on the force with the Robin interface condition), through
//! `coupler sweep` with real processes. Checked: every member converges in every window, keeps
//! its resin books and fills; the calibration facts of DESIGN.md 3 (heights within 5 %,
//! pressures within 10 %, as DESIGN.md 3 states its tolerances) and its trends.

// Test helpers unwrap what the test set up: a panic there is the failed test, with its line.
#![allow(clippy::unwrap_used)]

mod common;

use std::path::{Path, PathBuf};
use std::time::Duration;

use common::member::{within, Member};
use common::*;

const OUTLET_PA: f64 = 1.0e5;
const INJECTION_START_S: f64 = 0.5;

/// Runs one sweep file of cases/sandwich/sweeps/ and returns its output folder.
fn sweep(name: &str) -> PathBuf {
    let out = scratch(&format!("study-{name}")).join("out");
    let file = format!("cases/sandwich/sweeps/{name}.toml");
    let o = coupler(&["sweep", &file, "--jobs", "2", "--out", out.to_str().unwrap()], Duration::from_secs(1800));
    assert_eq!(o.code, Some(0), "{file}: {}\n{}", o.stdout, o.stderr);
    out
}

fn members(out: &Path, labels: &[&str]) -> Vec<Member> {
    let members: Vec<Member> = labels.iter().map(|l| Member::load(out, l)).collect();
    for m in &members {
        m.assert_sound(1550); // 15.5 s in 0.01 s windows
    }
    members
}

/// Strictly increasing, with the labels in the message.
fn assert_increasing(what: &str, members: &[Member], value: impl Fn(&Member) -> f64) {
    let values: Vec<(String, f64)> = members.iter().map(|m| (m.label.clone(), value(m))).collect();
    assert!(values.windows(2).all(|w| w[1].1 > w[0].1), "{what} should increase along {values:?}");
}

/// Slope of the series `name` between two window ends.
fn slope(m: &Member, name: &str, t0: f64, t1: f64) -> f64 {
    (m.at(name, t1) - m.at(name, t0)) / (t1 - t0)
}

#[test]
fn foam_modulus_study_meets_the_calibration_facts_and_trends() {
    let _guard = lock();
    let before = ipc_files();
    let out = sweep("foam-modulus");
    let m = members(&out, &["5MPa", "10MPa", "50MPa", "100MPa", "rigid"]);
    let (soft, reference, rigid) = (&m[0], &m[1], &m[4]);

    // DESIGN.md 3, E_foam = 5 MPa: 2.65 mm after compaction, 3.5 mm at most, 3.94 bar after
    // 15 s of injection (gauge: the outlet is at 1 bar); E_foam = 10 MPa: 2.43 mm.
    within("5 MPa: height after compaction", soft.result("fluid_height_after_compaction_m"), 2.65e-3, 0.05);
    within("5 MPa: max height", soft.result("max_fluid_height_m"), 3.5e-3, 0.05);
    within(
        "5 MPa: pressure after 15 s of injection",
        soft.at("max_pressure_pa", INJECTION_START_S + 15.0) - OUTLET_PA,
        3.94e5,
        0.10,
    );
    within("10 MPa: height after compaction", reference.result("fluid_height_after_compaction_m"), 2.43e-3, 0.05);

    // rigid core: 19-21 bar at the end of filling (Darcy: mu u L / K = 20 bar at FVF 0.5),
    // filling in porosity L / u = 10 s, rising linearly and then flat.
    let fill_end = INJECTION_START_S + rigid.result("fill_time_s");
    within("rigid: fill time", rigid.result("fill_time_s"), 10.0, 0.01);
    let p_end = rigid.at("inlet_pressure_pa", (fill_end * 100.0).round() / 100.0) - OUTLET_PA;
    assert!((19.0e5..=21.0e5).contains(&p_end), "rigid: {p_end:e} Pa at the end of filling");
    for fraction in [0.25, 0.5, 0.75] {
        let t = ((INJECTION_START_S + fraction * (fill_end - INJECTION_START_S)) * 100.0).round() / 100.0;
        let linear = p_end * (t - INJECTION_START_S) / (fill_end - INJECTION_START_S);
        // linear to 2 % of the end value (the front advances by whole cells: 1/100 of L)
        let p = rigid.at("inlet_pressure_pa", t) - OUTLET_PA;
        assert!((p - linear).abs() <= 0.02 * p_end, "rigid at {t} s: {p:e} vs linear {linear:e}");
    }
    within("rigid: flat after filling", rigid.last("inlet_pressure_pa") - OUTLET_PA, p_end, 0.01);

    // the softer the foam, the lower the pressure; with a foam core up to 4-5 times lower
    assert_increasing("max pressure with E_foam", &m, |x| x.max("max_pressure_pa"));
    let ratio = (rigid.max("max_pressure_pa") - OUTLET_PA) / (soft.max("max_pressure_pa") - OUTLET_PA);
    assert!((4.0 * 0.9..=5.0 * 1.1).contains(&ratio), "rigid / 5 MPa pressure ratio {ratio}");
    // ... and the longer the filling
    assert_increasing(
        "fill time as the foam softens",
        &m.iter().rev().map(|x| Member::load(&out, &x.label)).collect::<Vec<_>>(),
        |x| x.result("fill_time_s"),
    );
    // flat-topped with a foam core: over the last 2 s of injection the pressure rises at most at
    // 0.7 times its rate over the first 2 s, where the rigid core rises at a constant rate (5 %)
    let (early, late) = (slope(soft, "max_pressure_pa", 0.5, 2.5), slope(soft, "max_pressure_pa", 13.5, 15.5));
    assert!(late < 0.7 * early, "5 MPa: rate {late:e} Pa/s late vs {early:e} early");
    let (early, late) = (slope(rigid, "inlet_pressure_pa", 0.5, 2.5), slope(rigid, "inlet_pressure_pa", 8.0, 10.0));
    within("rigid: constant rate of rise", late, early, 0.05);
    assert_eq!(ipc_files(), before, "iceoryx2 files left behind");
}

#[test]
fn permeability_study_lower_permeability_raises_pressure_and_opens_the_cavity() {
    let _guard = lock();
    let out = sweep("permeability");
    // labels from high to low permeability; K1e-11 is the member that stopped at 10.7 s in the
    // published runs and must get through 15 s here (assert_sound: all 1550 windows)
    let m = members(&out, &["K1e-8", "K1e-9", "K1e-10", "K1e-11"]);
    assert_increasing("max pressure as K falls", &m, |x| x.max("max_pressure_pa"));
    assert_increasing("max height as K falls", &m, |x| x.result("max_fluid_height_m"));
}

#[test]
fn fabric_modulus_study_stiffer_fabric_compacts_less() {
    let _guard = lock();
    let out = sweep("fabric-modulus");
    let m = members(&out, &["0.5MPa", "1MPa", "5MPa", "10MPa"]);
    assert_increasing("height after compaction with E_fabric", &m, |x| x.result("fluid_height_after_compaction_m"));
}

#[test]
fn initial_fvf_study_higher_initial_fvf_reaches_a_higher_final_fvf_below_twice_the_initial() {
    let _guard = lock();
    let out = sweep("initial-fvf");
    let m = members(&out, &["fvf0.20", "fvf0.25", "fvf0.30", "fvf0.35"]);
    assert_increasing("final max FVF with the initial FVF", &m, |x| x.last("max_fvf"));
    for (x, fvf0) in m.iter().zip([0.20, 0.25, 0.30, 0.35]) {
        let fvf = x.last("max_fvf");
        assert!(fvf > fvf0 && fvf < 2.0 * fvf0, "{}: final FVF {fvf} for an initial {fvf0}", x.label);
    }
}

/// DESIGN.md 3.3: plain Dirichlet-Neumann iteration (flow gets the core's displacement, core
/// the flow's interface pressure, no relaxation, no Robin condition) amplifies the slowest error mode by
/// lambda >> 1 once resin is in the fabric, so the reference diverges.
#[test]
fn plain_fixed_point_iteration_of_the_reference_diverges() {
    let _guard = lock();
    let before = ipc_files();
    let out = scratch("plain-fixed-point").join("run");
    let o = coupler(
        &[
            "run",
            "cases/sandwich/reference.toml",
            "--out",
            out.to_str().unwrap(),
            "--remove",
            "participants.flow.interface_compliance",
            "--set",
            "run.end_time=2.0",
            "--set",
            "coupling.first=\"flow\"",
            "--set",
            "coupling.acceleration={ kind = \"none\" }",
            "--set",
            "coupling.convergence=[{ data = \"displacement\", measure = \"relative\", limit = 1e-4 }]",
            "--set",
            "coupling.exchange=[{ data = \"pressure\", from = \"flow\", to = \"core\", mapping = \"nearest-projection\", constraint = \"consistent\" }, { data = \"displacement\", from = \"core\", to = \"flow\", mapping = \"nearest-projection\", constraint = \"consistent\" }]",
        ],
        Duration::from_secs(300),
    );
    assert_eq!(o.code, Some(1), "{}", o.stderr);
    assert!(o.stderr.contains("not converged"), "{}", o.stderr);
    let s = summary(&out);
    let windows = s["windows"].as_u64().expect("windows");
    // resin enters at 0.5 s (window 51); the iteration fails soon after
    assert!((50..200).contains(&windows), "{windows} windows before it stopped: {s}");
    // the coupling-strength watch said why beforehand
    assert!(s["coupling_warning"].as_str().is_some_and(|w| w.contains("plain iteration diverges")), "{s}");
    assert_eq!(ipc_files(), before, "iceoryx2 files left behind");
}
