//! Helpers shared by the flow-solver tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;

use flow_solver::{FlowSolver, Setup};

/// A solver from the text of a flow section.
pub fn solver(section: &str) -> FlowSolver {
    let setup = Setup::from_section_str(section).unwrap_or_else(|e| panic!("scene: {e}"));
    FlowSolver::new(setup).unwrap_or_else(|e| panic!("solver: {e}"))
}

/// Advances with the scene's own interface motion in windows of `window` seconds up to `t_end`,
/// calling `each` after every window.
pub fn run(s: &mut FlowSolver, t_end: f64, window: f64, mut each: impl FnMut(&FlowSolver)) {
    let n = (t_end / window).round() as usize;
    for w in 1..=n {
        let t = w as f64 * window;
        let u = s.prescribed_interface(t);
        s.advance_to(t, &u).unwrap_or_else(|e| panic!("advance to {t}: {e}"));
        each(s);
    }
}

/// Front position of a 1D run along x: the resin volume over (porosity x cross-section).
pub fn front_1d(s: &FlowSolver, porosity: f64, area: f64) -> f64 {
    s.resin_volume() / (porosity * area)
}

pub fn metric(m: &[(String, f64)], name: &str) -> f64 {
    m.iter().find(|(k, _)| k == name).unwrap_or_else(|| panic!("metric {name} missing")).1
}

/// Meshes `tests/meshes/NAME.geo` (gmsh -DIM, `numbers` as -setnumber) into a file of its own
/// per test binary, `numbers` and `tag` (the tests of a file run in parallel).
pub fn gmsh(name: &str, dim: usize, numbers: &[(&str, f64)], tag: &str) -> PathBuf {
    let geo = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/meshes").join(format!("{name}.geo"));
    let numbered: String = numbers.iter().map(|(k, v)| format!("-{k}{v}")).collect();
    let out = std::env::temp_dir().join(format!("flow-{}-{name}{numbered}-{tag}.msh", std::process::id()));
    gmsh_file(&geo, dim, numbers, &out);
    out
}

/// gmsh -DIM on `geo` with `numbers` as -setnumber, into `out`.
pub fn gmsh_file(geo: &Path, dim: usize, numbers: &[(&str, f64)], out: &Path) {
    let mut cmd = Command::new("gmsh");
    cmd.arg(format!("-{dim}")).arg(geo);
    for (k, v) in numbers {
        cmd.args(["-setnumber", k, &v.to_string()]);
    }
    let status = cmd
        .args(["-v", "1", "-o"])
        .arg(out)
        .status()
        .unwrap_or_else(|e| panic!("gmsh is needed (apt-get install gmsh; .ci/run installs it): {e}"));
    assert!(status.success(), "gmsh failed on {}", geo.display());
}

/// The message of the error `section` must give.
pub fn error_of(section: &str) -> String {
    match Setup::from_section_str(section) {
        Ok(_) => panic!("accepted:\n{section}"),
        Err(e) => e.to_string(),
    }
}

pub fn assert_mentions(msg: &str, parts: &[&str]) {
    for p in parts {
        assert!(msg.contains(p), "'{msg}' does not mention '{p}'");
    }
}

/// `v` turned by `degrees` about the unit axis `k` (Rodrigues), as gmsh's Rotate does.
pub fn rotate(v: [f64; 3], k: [f64; 3], degrees: f64) -> [f64; 3] {
    let (s, c) = degrees.to_radians().sin_cos();
    let kv = k[0] * v[0] + k[1] * v[1] + k[2] * v[2];
    let kxv = [k[1] * v[2] - k[2] * v[1], k[2] * v[0] - k[0] * v[2], k[0] * v[1] - k[1] * v[0]];
    [0, 1, 2].map(|d| v[d] * c + kxv[d] * s + k[d] * kv * (1.0 - c))
}
