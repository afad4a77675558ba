//! Bad input: each error names the file, the key (or line / element) and what is allowed; the
//! binary exits with code 2.

mod common;

use std::process::Command;

use common::{scene, scratch};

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

fn data(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data").join(name)
}

/// A core on the Gmsh tet10 block (`mesh` replaces the file), with `rest` as further keys.
fn gmsh_core(mesh: &std::path::Path, rest: &str) -> String {
    format!(
        "material = {{ kind = \"linear\", e = 1.0e7, nu = 0.3 }}\nmesh = {{ file = \"{}\" }}\n{rest}",
        mesh.display()
    )
}

/// Support and interface groups missing from a Gmsh mesh: exit 2, the message names the mesh
/// file and lists the groups it has.
#[test]
fn group_missing_from_gmsh_mesh_lists_the_groups() {
    let mesh = data("block_tet10_r1.msh");
    for (rest, key) in [
        ("supports = { bottom = \"symmetry\", side-wall = \"roller\" }", "supports.side-wall"),
        ("supports = { bottom = \"fixed\" }\ninterface = \"preform\"", "interface"),
    ] {
        let (code, stderr) = run_solve(&gmsh_core(&mesh, rest));
        assert_eq!(code, Some(2), "{stderr}");
        eprintln!("{stderr}");
        assert!(
            stderr.contains(key)
                && stderr.contains("block_tet10_r1.msh")
                && stderr.contains("back, bottom, core, front, left, right, top"),
            "{stderr}"
        );
    }
}

/// First-order tetrahedra (Gmsh type 4) have no shape functions here: exit 2 naming the file,
/// the first such element and the types that are allowed.
#[test]
fn element_kind_without_shape_functions_is_named() {
    let (code, stderr) = run_solve(&gmsh_core(&data("block_tet4.msh"), "supports = { bottom = \"fixed\" }"));
    assert_eq!(code, Some(2), "{stderr}");
    eprintln!("{stderr}");
    assert!(
        stderr.contains("block_tet4.msh")
            && stderr.contains("Tet4")
            && stderr.contains("element ")
            && stderr.contains("Tet10"),
        "{stderr}"
    );
}

/// Rewrites the node list of the first tet10 of an MSH 4.1 file with `edit`; returns the new
/// file (in a scratch folder) and the element's tag.
fn edit_first_tet10(edit: impl Fn(&mut Vec<String>)) -> (std::path::PathBuf, String) {
    let text = std::fs::read_to_string(data("block_tet10_r1.msh")).expect("read");
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let header = lines
        .iter()
        .position(|l| {
            let f: Vec<&str> = l.split_whitespace().collect();
            f.len() == 4 && f[0] == "3" && f[2] == "11"
        })
        .expect("a tet10 block");
    let mut fields: Vec<String> = lines[header + 1].split_whitespace().map(str::to_string).collect();
    let tag = fields[0].clone();
    let mut nodes = fields.split_off(1);
    edit(&mut nodes);
    fields.extend(nodes);
    lines[header + 1] = fields.join(" ");
    let path = scratch("edited-msh").join("edited.msh");
    std::fs::write(&path, lines.join("\n") + "\n").expect("write");
    (path, tag)
}

/// A tet10 whose mid-side node sits on the wrong edge (Gmsh's nodes 4 and 9 swapped), and one
/// inverted (corners 1 and 2 swapped, with their mid-side nodes): exit 2 naming the file and the
/// element's tag in it.
#[test]
fn flipped_mid_side_node_and_inverted_tet10_are_named() {
    let flipped = edit_first_tet10(|n| n.swap(4, 9));
    // Gmsh order: corners 0-3, mid-edges 01, 12, 20, 30, 32, 31. Swapping corners 1 and 2
    // mirrors the element; its mid-edge nodes follow (01 <-> 02, 31 <-> 32).
    let inverted = edit_first_tet10(|n| {
        n.swap(1, 2);
        n.swap(4, 6);
        n.swap(8, 9);
    });
    for (path, tag) in [flipped, inverted] {
        let (code, stderr) = run_solve(&gmsh_core(&path, "supports = { bottom = \"fixed\" }"));
        assert_eq!(code, Some(2), "{stderr}");
        eprintln!("{stderr}");
        assert!(
            stderr.contains("edited.msh") && stderr.contains(&format!("element {tag} ")) && stderr.contains("Jacobian"),
            "{stderr}"
        );
    }
}
