//! Bad input: clear errors naming the key (or the cell and time), exit code 2 from the binary,
//! results so far kept.

mod common;

use std::path::PathBuf;
use std::process::Command;

use flow_solver::{FlowSolver, Setup};

const BASE: &str = r#"
fabric = { length = 0.2, height = 0.004, fvf0 = 0.25 }
permeability = { kind = "exponential", c0 = 1.0e-8, c1 = -9.2103 }
resin = { viscosity = 0.1 }
mould = { stroke = 0.002, stroke_time = 0.5 }
inlet = { side = "left", superficial_velocity = 0.01, start = 0.5 }
outlet = { side = "right", pressure = 1.0e5 }
mesh = { nx = 20, ny = 2 }
"#;

fn error_of(section: &str) -> String {
    match Setup::from_section_str(section) {
        Ok(_) => panic!("accepted:\n{section}"),
        Err(e) => e.to_string(),
    }
}

fn assert_mentions(msg: &str, parts: &[&str]) {
    for p in parts {
        assert!(msg.contains(p), "'{msg}' does not mention '{p}'");
    }
}

#[test]
fn base_scene_is_valid() {
    assert!(Setup::from_section_str(BASE).is_ok());
}

#[test]
fn negative_permeability_is_named() {
    let msg = error_of(&BASE.replace("c0 = 1.0e-8", "c0 = -1.0e-8"));
    assert_mentions(&msg, &["participants.flow.permeability.c0", "-0.00000001", "> 0"]);
}

#[test]
fn fvf_outside_unit_interval_is_named() {
    for bad in ["0.0", "1.0", "1.2"] {
        let msg = error_of(&BASE.replace("fvf0 = 0.25", &format!("fvf0 = {bad}")));
        assert_mentions(&msg, &["participants.flow.fabric.fvf0", "(0, 1)"]);
    }
}

#[test]
fn inlet_side_that_is_not_a_boundary_is_named() {
    let msg = error_of(&BASE.replace("side = \"left\"", "side = \"front\""));
    assert_mentions(&msg, &["participants.flow.inlet.side", "front", "left, right, bottom, top"]);
    let msg = error_of(&BASE.replace("side = \"left\"", "side = \"middle\""));
    assert_mentions(&msg, &["participants.flow.inlet.side", "middle"]);
}

#[test]
fn unknown_key_and_missing_drive_are_named() {
    let msg = error_of(&BASE.replace("resin = { viscosity = 0.1 }", "resin = { viscosity = 0.1, density = 1100 }"));
    assert_mentions(&msg, &["participants.flow.resin", "density"]);
    let msg = error_of(&BASE.replace("superficial_velocity = 0.01, ", ""));
    assert_mentions(&msg, &["participants.flow.inlet", "exactly one of superficial_velocity, flow_rate, pressure"]);
}

#[test]
fn cell_collapsing_under_the_stroke_names_cell_and_time() {
    // FVF0 h0 / h reaches 1 at h = 1 mm, i.e. 3 mm of stroke: at 0.375 s of a 4 mm / 0.5 s ramp.
    let setup = Setup::from_section_str(&BASE.replace("stroke = 0.002", "stroke = 0.004")).expect("valid scene");
    let mut s = FlowSolver::new(setup).expect("solver");
    let mut err = None;
    for w in 1..=50 {
        let t = w as f64 * 0.01;
        if let Err(e) = s.advance_to(t, &s.prescribed_interface(t)) {
            err = Some(e);
            break;
        }
    }
    let e = err.expect("the stroke must fail");
    assert!(e.is_bad_input());
    let msg = e.to_string();
    assert_mentions(&msg, &["cell (i, j, k) = [0, 0, 0]", "t = 0.38"]);
}

fn write_scene(name: &str, flow: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("flow-solver-bad-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join("scene.toml");
    let text = format!("[run]\nname = \"{name}\"\nend_time = 1.0\noutput_interval = 0.1\n[coupling]\nwindow = 0.01\n[participants.flow]\n{flow}");
    std::fs::write(&path, text).expect("write scene");
    path
}

#[test]
fn binary_exits_with_2_and_keeps_results() {
    let bin = env!("CARGO_BIN_EXE_flow-solver");
    // A bad value: exit code 2 before anything runs, the message names file and key.
    let scene = write_scene("badvalue", &BASE.replace("viscosity = 0.1", "viscosity = -0.1"));
    let out = scene.parent().expect("dir").join("out");
    let r = Command::new(bin).args(["run", "--scene"]).arg(&scene).arg("--out").arg(&out).output().expect("run");
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{stderr}");
    assert_mentions(&stderr, &["scene.toml", "participants.flow.resin.viscosity", "-0.1"]);

    // A collapsing cell mid-run: exit code 2, the rows and snapshots so far are on disk.
    let scene = write_scene("collapse", &BASE.replace("stroke = 0.002", "stroke = 0.004"));
    let out = scene.parent().expect("dir").join("out");
    let r = Command::new(bin).args(["run", "--scene"]).arg(&scene).arg("--out").arg(&out).output().expect("run");
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{stderr}");
    assert_mentions(&stderr, &["cell (i, j, k)", "collapses at t = 0.3"]);
    let csv = std::fs::read_to_string(out.join("series.csv")).expect("series.csv kept");
    assert!(csv.lines().count() > 30, "rows kept: {}", csv.lines().count());
    assert!(out.join("vtk/flow.pvd").exists());
    let _ = std::fs::remove_dir_all(scene.parent().expect("dir"));
}

const HYPOELASTIC: &str = r#"fvf0 = 0.25, law = { kind = "hypoelastic", e_ref = 1.0e6, fvf_ref = 0.5, nu = 0.3 }"#;

#[test]
fn compaction_law_values_out_of_range_are_named() {
    let base = BASE.replace("fvf0 = 0.25", HYPOELASTIC);
    assert!(Setup::from_section_str(&base).is_ok());
    for (from, to, key, allowed) in [
        ("e_ref = 1.0e6", "e_ref = 0.0", "fabric.law.e_ref", "> 0"),
        ("e_ref = 1.0e6", "e_ref = -5.0", "fabric.law.e_ref", "> 0"),
        ("fvf_ref = 0.5", "fvf_ref = 1.5", "fabric.law.fvf_ref", "(0, 1)"),
        ("nu = 0.3", "nu = 0.5", "fabric.law.nu", "[0, 0.5)"),
        ("nu = 0.3", "nu = -0.1", "fabric.law.nu", "[0, 0.5)"),
    ] {
        let msg = error_of(&base.replace(from, to));
        assert_mentions(&msg, &[&format!("participants.flow.{key}"), allowed]);
    }
    let msg = error_of(&base.replace("kind = \"hypoelastic\"", "kind = \"elastic\""));
    assert_mentions(&msg, &["participants.flow.fabric", "elastic"]);
}

#[test]
fn poro_elastic_cell_collapse_names_cell_and_time() {
    // A 3.5 mm stroke on 4 mm at FVF 0.25 would need FVF 2: the cells collapse when the
    // height reaches 1 mm (FVF 1); the error comes in the window where that happens.
    let text = BASE
        .replace("fvf0 = 0.25", HYPOELASTIC)
        .replace("stroke = 0.002, stroke_time = 0.5", "stroke = 0.0035, stroke_time = 0.5");
    let mut s = common::solver(&text);
    let mut failure = None;
    for w in 1..=50 {
        let t = w as f64 * 0.01;
        let u = s.prescribed_interface(t);
        if let Err(e) = s.advance_to(t, &u) {
            failure = Some((t, e.to_string()));
            break;
        }
    }
    let (t, msg) = failure.expect("the stroke must fail");
    // Height 1 mm at travel 3 mm: t = 0.5 * 3 / 3.5 = 0.4286 s, the window ending at 0.43 s.
    assert!((t - 0.43).abs() < 1e-9, "failed at {t}: {msg}");
    assert_mentions(&msg, &["cell (i, j, k)", "collapses at t = 0.43"]);
}

#[test]
fn power_law_exponent_out_of_range_is_named() {
    let law = r#"fvf0 = 0.25, law = { kind = "power-law", e_ref = 1.0e6, exponent = -1.0 }"#;
    let msg = error_of(&BASE.replace("fvf0 = 0.25", law));
    assert_mentions(&msg, &["participants.flow.fabric.law.exponent", "-1", ">= 0"]);
}

#[test]
fn st_venant_kirchhoff_and_table_values_are_named() {
    let svk = r#"fvf0 = 0.25, law = { kind = "st-venant-kirchhoff", e = 1.0e6, nu = 0.3 }"#;
    assert!(Setup::from_section_str(&BASE.replace("fvf0 = 0.25", svk)).is_ok());
    for (from, to, key, allowed) in [
        ("e = 1.0e6", "e = 0.0", "fabric.law.e", "> 0"),
        ("e = 1.0e6", "e = -2.0e6", "fabric.law.e", "> 0"),
        ("nu = 0.3", "nu = 0.5", "fabric.law.nu", "[0, 0.5)"),
        ("nu = 0.3", "nu = -0.2", "fabric.law.nu", "[0, 0.5)"),
    ] {
        let msg = error_of(&BASE.replace("fvf0 = 0.25", &svk.replace(from, to)));
        assert_mentions(&msg, &[&format!("participants.flow.{key}"), allowed]);
    }
    let table = r#"fvf0 = 0.25, law = { kind = "tabulated", fvf = [0.2, 0.4, 0.6], stress = [0.0, 1.0e5, 8.0e5] }"#;
    assert!(Setup::from_section_str(&BASE.replace("fvf0 = 0.25", table)).is_ok());
    for (from, to, key, value) in [
        ("stress = [0.0, 1.0e5, 8.0e5]", "stress = [0.0, 1.0e5, 5.0e4]", "fabric.law.stress[2]", "50000"),
        ("fvf = [0.2, 0.4, 0.6]", "fvf = [0.2, 0.2, 0.6]", "fabric.law.fvf[1]", "0.2"),
        ("fvf = [0.2, 0.4, 0.6]", "fvf = [0.2, 0.4, 1.6]", "fabric.law.fvf[2]", "1.6"),
        ("stress = [0.0, 1.0e5, 8.0e5]", "stress = [0.0, 1.0e5]", "fabric.law.fvf", "same length"),
    ] {
        let msg = error_of(&BASE.replace("fvf0 = 0.25", &table.replace(from, to)));
        assert_mentions(&msg, &[&format!("participants.flow.{key}"), value]);
    }
}

#[test]
fn plane_strain_needs_a_2d_mesh_and_an_elastic_fabric() {
    let solid = r#"fvf0 = 0.25, solid = { kind = "plane-strain" }"#;
    let msg = error_of(&BASE.replace("fvf0 = 0.25", solid));
    assert_mentions(&msg, &["participants.flow.fabric.solid.kind", "plane-strain", "poro-elastic"]);
    let text = BASE
        .replace("fvf0 = 0.25", &format!("{HYPOELASTIC}, solid = {{ kind = \"plane-strain\" }}"))
        .replace("ny = 2 }", "ny = 2, nz = 2 }");
    let msg = error_of(&text);
    assert_mentions(&msg, &["participants.flow.fabric.solid.kind", "2D mesh"]);
    let msg = error_of(
        &BASE
            .replace("fvf0 = 0.25", &format!("{HYPOELASTIC}, solid = {{ kind = \"plane-strain\", left = \"glued\" }}")),
    );
    assert_mentions(&msg, &["glued"]);
}

#[test]
fn plane_strain_cell_collapse_names_cell_and_time() {
    // As the columns: a 3.5 mm stroke on 4 mm at FVF 0.25 collapses the cells (FVF 1) at
    // 1 mm, in the window ending at 0.43 s.
    let text = BASE
        .replace("fvf0 = 0.25", &format!("{HYPOELASTIC}, solid = {{ kind = \"plane-strain\" }}"))
        .replace("stroke = 0.002, stroke_time = 0.5", "stroke = 0.0035, stroke_time = 0.5");
    let mut s = common::solver(&text);
    let mut failure = None;
    for w in 1..=50 {
        let t = w as f64 * 0.01;
        let u = s.prescribed_interface(t);
        if let Err(e) = s.advance_to(t, &u) {
            failure = Some((t, e.to_string()));
            break;
        }
    }
    let (t, msg) = failure.expect("the stroke must fail");
    assert!((t - 0.43).abs() < 1e-9, "failed at {t}: {msg}");
    assert_mentions(&msg, &["cell (i, j, k)", "t = 0.43"]);
}

/// Two quads on the plane y = 0.02 facing +y (Gmsh tags 7 and 8, physical surface "plate"
/// holding both, physical curve "left" on x = 0) and a physical point "stray" on a node no
/// element has; `second` gives the second quad's nodes.
fn two_quads(second: &str) -> String {
    format!(
        "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n\
         $PhysicalNames\n3\n0 3 \"stray\"\n1 1 \"left\"\n2 2 \"plate\"\n$EndPhysicalNames\n\
         $Entities\n1 1 1 0\n1 0.5 0.02 0.5 1 3\n1 0 0.02 0 0 0.02 0.1 1 1 0\n1 0 0.02 0 0.2 0.02 0.1 1 2 0\n$EndEntities\n\
         $Nodes\n3 7 1 7\n1 1 0 2\n1\n2\n0 0.02 0\n0 0.02 0.1\n\
         2 1 0 4\n3\n4\n5\n6\n0.1 0.02 0.1\n0.1 0.02 0\n0.2 0.02 0.1\n0.2 0.02 0\n0 1 0 1\n7\n0.5 0.02 0.5\n$EndNodes\n\
         $Elements\n3 4 1 9\n0 1 15 1\n9 7\n1 1 1 1\n1 1 2\n2 1 3 2\n7 1 2 3 4\n8 {second}\n$EndElements\n"
    )
}

/// Each bad input of issue 13 on an imported surface, through the binary: exit code 2 and a
/// message naming the scene file and the key (and what the mesh has, or the element).
#[test]
fn imported_surface_errors_exit_2_naming_the_file_and_the_key() {
    let bin = env!("CARGO_BIN_EXE_flow-solver");
    let dir = std::env::temp_dir().join(format!("flow-solver-bad-imported-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    std::fs::write(dir.join("good.msh"), two_quads("4 3 5 6")).expect("write mesh");
    std::fs::write(dir.join("inverted.msh"), two_quads("3 4 6 5")).expect("write mesh");
    std::fs::write(dir.join("degenerate.msh"), two_quads("4 6 6 4")).expect("write mesh");
    let flow = |mesh: &str, height: &str, gates: &str, zones: &str| {
        format!(
            r#"fabric = {{ length = 0.2, height = {height}, width = 0.1, fvf0 = 0.25 }}
permeability = {{ kind = "constant", k = 1.0e-10 }}
resin = {{ viscosity = 0.1 }}
gates = [{gates}]
mesh = {{ surface = "{mesh}", ny = 2 }}
{zones}
"#
        )
    };
    let good_gate = r#"{ group = "left", flow_rate = 1.0e-6 }"#;
    let zone = r#"{ group = "plate", permeability = { kind = "constant", k = 1.0e-9 } }"#;
    let cases = [
        (
            "missing-group",
            flow("good.msh", "0.004", r#"{ group = "sprue", flow_rate = 1.0e-6 }"#, ""),
            &["participants.flow.gates[0].group", "sprue", "\"left\"", "\"plate\""][..],
        ),
        (
            "inverted",
            flow("inverted.msh", "0.004", good_gate, ""),
            &["participants.flow.mesh.surface", "inverted.msh", "elements 7 and 8"][..],
        ),
        (
            "degenerate",
            flow("degenerate.msh", "0.004", good_gate, ""),
            &["participants.flow.mesh.surface", "degenerate.msh", "Gmsh tag 8"][..],
        ),
        ("zero-thickness", flow("good.msh", "0.0", good_gate, ""), &["participants.flow.fabric.height", "> 0"][..]),
        (
            "negative-thickness",
            flow("good.msh", "-0.004", good_gate, ""),
            &["participants.flow.fabric.height", "-0.004"][..],
        ),
        (
            "stray-gate",
            flow("good.msh", "0.004", r#"{ group = "stray", flow_rate = 1.0e-6 }"#, ""),
            &["participants.flow.gates[0].group", "stray", "touches none"][..],
        ),
        (
            "overlapping-zones",
            flow("good.msh", "0.004", good_gate, &format!("zones = [{zone}, {zone}]")),
            &["participants.flow.zones[1].group", "plate", "must not overlap", "zones[0]"][..],
        ),
    ];
    for (name, section, parts) in cases {
        let scene = dir.join(format!("{name}.toml"));
        let text = format!(
            "[run]\nname = \"{name}\"\nend_time = 1.0\noutput_interval = 0.1\n[coupling]\nwindow = 0.01\n[participants.flow]\n{section}"
        );
        std::fs::write(&scene, text).expect("write scene");
        let r = Command::new(bin)
            .args(["run", "--scene"])
            .arg(&scene)
            .arg("--out")
            .arg(dir.join(format!("out-{name}")))
            .output()
            .expect("run");
        let stderr = String::from_utf8_lossy(&r.stderr);
        println!("{name}: {}", stderr.lines().next().unwrap_or(""));
        assert_eq!(r.status.code(), Some(2), "{name}: {stderr}");
        assert_mentions(&stderr, &[&format!("{name}.toml")]);
        assert_mentions(&stderr, parts);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The mesh's cell counts are non-zero types: a 0 is refused when the section is read, at its
/// full key, and the binary exits 2 with the file, the key, the value and what is allowed.
#[test]
fn zero_cell_counts_are_refused_at_their_key_with_exit_2() {
    let bin = env!("CARGO_BIN_EXE_flow-solver");
    for (mesh, key) in [
        ("mesh = { nx = 0, ny = 2 }", "participants.flow.mesh.nx"),
        ("mesh = { nx = 20, ny = 0 }", "participants.flow.mesh.ny"),
        ("mesh = { nx = 20, ny = 2, nz = 0 }", "participants.flow.mesh.nz"),
    ] {
        let section = BASE.replace("mesh = { nx = 20, ny = 2 }", mesh);
        assert_mentions(&error_of(&section), &[key, "`0`", "expected a nonzero usize"]);
        let scene = write_scene("zerocount", &section);
        let r = Command::new(bin)
            .args(["run", "--scene"])
            .arg(&scene)
            .arg("--out")
            .arg(scene.with_file_name("out"))
            .output()
            .expect("run");
        let stderr = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{mesh}: {stderr}");
        assert_mentions(&stderr, &["scene.toml", key, "`0`", "expected a nonzero usize"]);
    }
    // The box needs nx: leaving it out is named too.
    let msg = error_of(&BASE.replace("mesh = { nx = 20, ny = 2 }", "mesh = { ny = 2 }"));
    assert_mentions(&msg, &["participants.flow.mesh.nx", "absent", "required on the box"]);
}
