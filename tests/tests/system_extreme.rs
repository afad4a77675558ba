//! The stability matrix of issue 6 (cases/sandwich/extreme/matrix.toml: the reference case
//! pushed to stiff and extreme settings one at a time), a representative part of it through
//! `coupler sweep --only` with real processes: the softest and the stiffest core, the stiffest
//! fabric, the longest window and the lowest permeability, beside the reference. Every member
//! either completes soundly (converged in every window, no NaN, resin mass balance within 1e-6,
//! filled) or stops with a diagnosis that says what, where, when and what to change. All twelve
//! members: `coupler sweep cases/sandwich/extreme/matrix.toml --jobs 2` (README).
//!
//! The reference: hypoelastic fabric E = 1 MPa FVF / 0.5 (nu = 0), fvf0 = 0.25, K = 1e-8
//! exp(-9.2103 FVF) m^2, mu = 0.1 Pa s, 20 mm linear foam E = 10 MPa, nu = 0.3 (plane strain,
//! rollers), 2 mm stroke in 0.5 s, then 0.01 m/s for 15 s, 0.01 s windows, serial-implicit
//! IQN-ILS on the force with the Robin interface condition.

mod common;

use std::path::Path;
use std::time::Duration;

use common::member::{within, Member};
use common::*;

const OUTLET_PA: f64 = 1.0e5;

const MEMBERS: [&str; 6] = ["reference", "foam-1MPa", "foam-1GPa", "fabric-100MPa", "window-x10", "K-1e-12"];

fn run_matrix_part(out: &Path) -> (Option<i32>, String) {
    let mut args =
        vec!["sweep", "cases/sandwich/extreme/matrix.toml", "--jobs", "2", "--out", out.to_str().expect("utf-8 path")];
    for m in MEMBERS {
        args.extend(["--only", m]);
    }
    let o = coupler(&args, Duration::from_secs(1800));
    (o.code, format!("{}\n{}", o.stdout, o.stderr))
}

#[test]
fn extreme_members_complete_soundly_or_stop_with_a_diagnosis() {
    let _guard = lock();
    let before = ipc_files();
    let out = scratch("extreme").join("out");
    let (code, text) = run_matrix_part(&out);
    // the K = 1e-12 member stops (below), so the sweep reports one failure
    assert_eq!(code, Some(1), "{text}");
    assert!(text.contains("1 of 6 members failed"), "{text}");

    let reference = Member::load(&out, "reference");
    reference.assert_sound(1550);
    let soft = Member::load(&out, "foam-1MPa");
    soft.assert_sound(1550);
    let stiff = Member::load(&out, "foam-1GPa");
    stiff.assert_sound(1550);
    let fabric = Member::load(&out, "fabric-100MPa");
    fabric.assert_sound(1550);
    let long_window = Member::load(&out, "window-x10");
    long_window.assert_sound(155);

    // A 1 GPa core is nearly rigid: DESIGN.md 3's rigid-core facts, 20 bar (gauge) at the end
    // of filling after 10 s, within its 10 % on pressure (measured 19.1 bar, 10.11 s).
    within("1 GPa core: max pressure", stiff.result("max_pressure_pa") - OUTLET_PA, 20.0e5, 0.10);
    within("1 GPa core: fill time", stiff.result("fill_time_s"), 10.0, 0.03);
    // A 1 MPa core gives way most: a lower pressure and a higher cavity than the reference.
    assert!(soft.result("max_pressure_pa") < 0.6 * reference.result("max_pressure_pa"), "1 MPa core: pressure");
    assert!(soft.result("max_fluid_height_m") > reference.result("max_fluid_height_m") + 1.0e-3, "1 MPa core: height");
    // A 100 MPa fabric hardly compacts (the foam takes the stroke): within 0.2 mm of its 4 mm.
    let h = fabric.result("fluid_height_after_compaction_m");
    assert!(h > 3.8e-3 && h < 4.0e-3, "100 MPa fabric: {h:e} m after the stroke");
    // Ten times the window: the same answers to 1 % (measured 0.12 % on the max pressure,
    // 0.03 % on the max height, 0.05 % on the fill time), in fewer coupling windows.
    for key in ["max_pressure_pa", "max_fluid_height_m", "fluid_height_after_compaction_m", "fill_time_s"] {
        within(&format!("window x10: {key}"), long_window.result(key), reference.result(key), 0.01);
    }

    // K = 1e-12 at FVF 0.5 needs 100 times the reference's pressure: the dry layers ahead of
    // the front carry their column's resin pressure on their fibres alone and collapse (FVF 1).
    // The diagnosis names what (collapse, the pressures), where (the cell), when (the window
    // and time) and what to change.
    let low_k = Member::load(&out, "K-1e-12");
    let status = low_k.summary["status"].as_str().expect("a failure reason").to_string();
    for needle in [
        "window ",
        "participant 'flow'",
        "cell (i, j, k) = [",
        "collapses at t = ",
        "bar",
        "inlet.superficial_velocity",
        "inlet.pressure",
    ] {
        assert!(status.contains(needle), "K = 1e-12: '{needle}' not in the diagnosis: {status}");
    }
    // Why: a layer whose pressure lags behind its column (the split of 2026-12-16 stopped
    // there at t = 5.59 s), or, since the columns' Newton carries the run further (t = 7.36
    // s), the core bulging into the fabric where more resin pressure pushes it away elsewhere,
    // or (the acceleration's QR updated by Givens rotations, 2026-12-17: the member's stop moves
    // with round-off, 5.20 to 6.23 s seen) the interface bending under a cell of a column that
    // is thicker than the stroke leaves it.
    assert!(
        status.contains("lags behind") || status.contains("bulges into the fabric") || status.contains("bends under"),
        "K = 1e-12: no cause in the diagnosis: {status}"
    );
    assert!(!status.contains("bad input"), "the injection's outcome is not the scene's mistake: {status}");
    // it stops after the injection started, and keeps every completed window
    let windows = low_k.result("windows") as usize;
    assert!(windows > 50 && windows < 1550, "K = 1e-12 stopped after {windows} windows");
    // no earlier than the fixed-stress split did (t = 5.6 s, issue 11)
    assert!(windows >= 559, "K = 1e-12 stopped after {windows} windows, before t = 5.6 s");
    assert_eq!(low_k.column("time_s").len(), windows, "rows of the completed windows kept");
    let pressure = low_k.column("max_pressure_pa");
    assert!(pressure.iter().all(|p| p.is_finite()), "no NaN before the stop");
    assert!(*pressure.last().expect("rows") > 3.0 * reference.result("max_pressure_pa"), "the pressure that did it");
    let table = std::fs::read_to_string(out.join("table.csv")).expect("table.csv");
    assert!(
        table.lines().any(|l| l.starts_with("K-1e-12,") && l.contains("collapses")),
        "the reason is in the table:\n{table}"
    );

    assert_eq!(ipc_files(), before, "iceoryx2 files left behind");
    let _ = std::fs::remove_dir_all(out.parent().expect("scratch"));
}
