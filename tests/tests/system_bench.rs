//! `coupler bench` end to end on the elastic tube (a fast scene): the table it prints reports
//! what the runs in its folder did, IQN-ILS (the scene) and IQN-IMVJ side by side; and the
//! tube's constant-relaxation comparison scene reaches the same solution as IQN-ILS.

mod common;

use std::path::Path;
use std::time::Duration;

use common::*;

const SCENE: &str = "cases/elastic-tube-1d/iqn-ils.toml";

/// One variant's line of the bench table: (label, windows, total iterations, error, status).
fn table_rows(stdout: &str) -> Vec<(String, u32, u32, Option<f64>, String)> {
    stdout
        .lines()
        .skip_while(|l| !l.starts_with("variant"))
        .skip(1)
        .filter_map(|l| {
            let (label, rest) = l.split_at(44.min(l.len()));
            let cols: Vec<&str> = rest.split_whitespace().collect();
            let status = cols.last()?.to_string();
            let error = cols.get(cols.len().checked_sub(2)?)?.parse().ok();
            Some((label.trim().to_string(), cols.first()?.parse().ok()?, cols.get(1)?.parse().ok()?, error, status))
        })
        .collect()
}

fn iterations_in(dir: &Path) -> u32 {
    column(&dir.join("iterations.csv"), "iterations").iter().sum::<f64>() as u32
}

#[test]
fn bench_runs_iqn_ils_and_iqn_imvj_side_by_side() {
    let _guard = lock();
    let before = ipc_files();
    let dir = scratch("bench");
    let out = dir.to_string_lossy().into_owned();
    let o =
        coupler(&["bench", SCENE, "--acceleration", "scene,iqn-imvj:0.01", "--out", &out], Duration::from_secs(120));
    assert_eq!(o.code, Some(0), "{}\n{}", o.stdout, o.stderr);
    let rows = table_rows(&o.stdout);
    assert_eq!(rows.len(), 2, "{}", o.stdout);
    for ((label, windows, total, error, status), folder) in rows.iter().zip(["0-scene", "1-iqn-imvj_0.01"]) {
        assert_eq!((*windows, status.as_str()), (100, "completed"), "{label}: {}", o.stdout);
        // the table's count is the run's own, from its run folder
        assert_eq!(*total, iterations_in(&dir.join(folder)), "{label}");
        // against the reference (limits / 100): each window converged to relative 1e-5, so the
        // final interface values agree to that order (measured 3e-7 and 5e-7)
        let error = error.unwrap_or(f64::INFINITY);
        assert!(error < 1e-5, "{label}: error {error}");
    }
    let reference = iterations_in(&dir.join("reference"));
    // tighter limits need more iterations than the scene's (measured 1039 against 856)
    assert!(reference > rows[0].2, "reference {reference} vs scene {}", rows[0].2);
    // IQN-IMVJ with preCICE's defaults (no reused windows, RS-SVD) against IQN-ILS reusing 8
    // windows: measured 831 against 856 (824 against 854 with other rounding). It must at
    // least not be far worse: within 10 %.
    assert!(rows[1].2 * 10 <= rows[0].2 * 11, "IMVJ {} vs ILS {}", rows[1].2, rows[0].2);
    assert_eq!(ipc_files(), before, "iceoryx2 files left behind");
}

/// The comparison scene with constant under-relaxation (w = 0.01; 0.05 and 0.02 make the solid
/// fail in window 1): every window converges, to the IQN-ILS run's solution.
#[test]
fn constant_relaxation_scene_reaches_the_iqn_ils_solution() {
    let _guard = lock();
    let dir = scratch("tube-constant");
    let runs = [("cases/elastic-tube-1d/constant.toml", "constant"), (SCENE, "iqn-ils")];
    for (scene, name) in runs {
        let out = dir.join(name).to_string_lossy().into_owned();
        let o = coupler(&["run", scene, "--out", &out], Duration::from_secs(120));
        assert_eq!(o.code, Some(0), "{name}: {}", o.stderr);
    }
    let converged = column(&dir.join("constant/iterations.csv"), "converged");
    assert!(
        converged.len() == 100 && converged.iter().all(|&c| c == 1.0),
        "constant: a window was accepted unconverged"
    );
    let iterations = iterations_in(&dir.join("constant"));
    // the linear rate of w = 0.01 against quasi-Newton: far more iterations (measured 31299)
    assert!(iterations > 10 * iterations_in(&dir.join("iqn-ils")), "{iterations}");
    let p = |name: &str| column(&dir.join(name).join("series.csv"), "inlet_pressure_pa");
    let (a, b) = (p("constant"), p("iqn-ils"));
    let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let worst = a.iter().zip(&b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    // both converged to relative 1e-5 per window: the accepted states agree to that order
    assert!(worst < 1e-3 * scale, "inlet pressures differ by {worst} (scale {scale})");
}
