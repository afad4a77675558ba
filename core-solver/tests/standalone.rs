//! `core-solver solve`: the standalone verification mode as a process.

mod common;

use std::path::Path;
use std::process::Command;

use common::{scene, scratch};

fn run(scene: &Path, out: &Path, extra: &[&str]) -> f64 {
    let result = Command::new(env!("CARGO_BIN_EXE_core-solver"))
        .args(["solve", "--scene"])
        .arg(scene)
        .arg("--out")
        .arg(out)
        .args(extra)
        .output()
        .expect("runs");
    let stdout = String::from_utf8_lossy(&result.stdout);
    assert!(result.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&result.stderr));
    stdout
        .lines()
        .find_map(|l| l.strip_prefix("max_interface_displacement_m: "))
        .and_then(|v| v.trim().parse().ok())
        .unwrap_or_else(|| panic!("no max in:\n{stdout}"))
}

/// Confined strip under the scene's uniform pressure, then under `--pressure` twice as large:
/// the printed maximum is s h / M_oed (exact for these elements; 1e-8 relative covers the nine
/// printed digits), and the VTU and PVD files exist.
#[test]
fn solve_command_prints_and_writes_output() {
    let dir = scratch("standalone");
    let path = scene(
        &dir,
        "geometry = { length = 0.2, height = 0.02 }\nmaterial = { kind = \"linear\", e = 1.0e7, nu = 0.3 }\n\
         mesh = { nx = 40, ny = 4, grading = 2.0 }\nsupports = { bottom = \"symmetry\", left = \"roller\", right = \"roller\" }\n\
         load = { kind = \"pressure\", value = 2.0e5 }",
    );
    let m_oed = 1.0e7 * 0.7 / (1.3 * 0.4);
    for (extra, s) in [(vec![], 2.0e5), (vec!["--pressure", "4e5"], 4.0e5)] {
        let max = run(&path, &dir.join("run"), &extra);
        let expected = s * 0.02 / m_oed;
        assert!(((max - expected) / expected).abs() < 1e-8, "max {max:e} vs {expected:e}");
    }
    assert!(dir.join("run/vtk/core_0000.vtu").exists() && dir.join("run/vtk/core.pvd").exists());
}
