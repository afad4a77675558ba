//! Bad input: each error names the file, the key (or line / element) and what is allowed; the
//! binary exits with code 2.

mod common;

use std::process::Command;

use common::{scratch, scene};

const GOOD: &str = "geometry = { length = 0.2, height = 0.02 }\n\
                    material = { kind = \"linear\", e = 1.0e7, nu = 0.3 }\n\
                    mesh = { nx = 4, ny = 2 }\n";

fn config_error(core: &str) -> String {
    let dir = scratch("bad");
    let path = scene(&dir, core);
    match core_solver::config::load(&path, "core")
        .and_then(|cfg| core_solver::model::build(&cfg, &path, "participants.core"))
    {
        Ok(_) => panic!("accepted bad input:\n{core}"),
        Err(e) => e.to_string(),
    }
}

/// Runs `core-solver solve` on the scene; returns (exit code, stderr).
fn run_solve(core: &str) -> (Option<i32>, String) {
    let dir = scratch("bin");
    let path = scene(&dir, core);
    let out = Command::new(env!("CARGO_BIN_EXE_core-solver"))
        .args(["solve", "--scene"])
        .arg(&path)
        .args(["--name", "core", "--pressure", "1e5", "--out"])
        .arg(dir.join("out"))
        .output()
        .expect("runs");
    (out.status.code(), String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn poisson_ratio_of_one_half_is_rejected() {
    let msg = config_error(&GOOD.replace("nu = 0.3", "nu = 0.5"));
    assert!(msg.contains("participants.core.material.nu") && msg.contains("0.5") && msg.contains("(-1, 0.5)"), "{msg}");
    let (code, stderr) = run_solve(&GOOD.replace("nu = 0.3", "nu = 0.7"));
    assert_eq!(code, Some(2), "{stderr}");
    assert!(stderr.contains("scene.toml") && stderr.contains("material.nu"), "{stderr}");
}

#[test]
fn missing_boundary_set_is_named() {
    let msg = config_error(&format!("{GOOD}supports = {{ bottom = \"symmetry\", lft = \"roller\" }}"));
    assert!(msg.contains("participants.core.supports.lft") && msg.contains("left"), "{msg}");
    let (code, stderr) = run_solve(&format!("{GOOD}supports = {{ under = \"fixed\" }}"));
    assert_eq!(code, Some(2), "{stderr}");
    assert!(stderr.contains("supports.under"), "{stderr}");
}

#[test]
fn schema_errors_name_the_key() {
    let msg = config_error(&GOOD.replace("nx = 4", "nx = 0"));
    assert!(msg.contains("participants.core.mesh.nx") && msg.contains(">= 1"), "{msg}");
    let msg = config_error(&GOOD.replace("kind = \"linear\"", "kind = \"rubber\""));
    assert!(msg.contains("participants.core.material") && msg.contains("rubber"), "{msg}");
    let msg = config_error(&GOOD.replace("height = 0.02", "height = 0.02, depth = 1.0"));
    assert!(msg.contains("participants.core.geometry") && msg.contains("depth"), "{msg}");
    let msg = config_error(&GOOD.replace("length = 0.2", "length = -0.2"));
    assert!(msg.contains("participants.core.geometry.length") && msg.contains("> 0"), "{msg}");
    let msg = config_error(&format!("{GOOD}supports = {{ top = {{ displacement = [0.0] }} }}"));
    assert!(msg.contains("supports.top.displacement"), "{msg}");
}

/// A quad8 mesh file with one element numbered clockwise (negative area).
#[test]
fn inverted_element_in_mesh_file_is_named() {
    let dir = scratch("inverted");
    let deck = "*NODE\n1, 0, 0\n2, 1, 0\n3, 1, 1\n4, 0, 1\n5, 0.5, 0\n6, 1, 0.5\n7, 0.5, 1\n8, 0, 0.5\n\
                *ELEMENT, TYPE=CPE8, ELSET=core\n1, 1, 4, 3, 2, 8, 7, 6, 5\n*NSET, NSET=bottom\n1, 5, 2\n";
    std::fs::write(dir.join("part.inp"), deck).expect("write");
    let path = scene(&dir, "material = { kind = \"linear\", e = 1.0e7, nu = 0.3 }\nmesh = { file = \"part.inp\" }\nsupports = { bottom = \"fixed\" }\ninterface = \"bottom\"");
    let cfg = core_solver::config::load(&path, "core").expect("config is valid");
    let msg = core_solver::model::build(&cfg, &path, "participants.core").expect_err("inverted").to_string();
    assert!(msg.contains("participants.core.mesh") && msg.contains("element 1") && msg.contains("Jacobian"), "{msg}");
}

#[test]
fn unparsable_mesh_file_names_the_line() {
    let dir = scratch("garbage");
    std::fs::write(dir.join("part.inp"), "*NODE\n1, 0, 0\n2, 1.0.0, 0\n").expect("write");
    let path = scene(&dir, "material = { kind = \"linear\", e = 1.0e7, nu = 0.3 }\nmesh = { file = \"part.inp\" }");
    let cfg = core_solver::config::load(&path, "core").expect("config is valid");
    let msg = core_solver::model::build(&cfg, &path, "participants.core").expect_err("bad file").to_string();
    assert!(msg.contains("mesh.file") && msg.contains("line 3") && msg.contains("1.0.0"), "{msg}");
}
