//! The reference sandwich with the foam core swapped for the spring-bed stub (the lumped bed
//! of the same 20 mm foam, E = 10 MPa, nu = 0.3, laterally confined: compliance h / M_oed),
//! everything else as in cases/sandwich/reference.toml (Robin condition from the compliance
//! the stub announces, IQN-ILS on the pressure the bed reads, as in the reference), through the
//! coupler and real processes.

mod common;

use std::time::Duration;

use common::*;

const FOAM_HEIGHT: f64 = 0.02;
const FOAM_E: f64 = 1.0e7;
const FOAM_NU: f64 = 0.3;
/// Fabric: 4 mm at FVF 0.25, hypoelastic E = 1 MPa FVF / 0.5 (nu = 0), stroke 2 mm.
const H0: f64 = 0.004;
const FVF0: f64 = 0.25;
const E_REF: f64 = 1.0e6;
const FVF_REF: f64 = 0.5;
const STROKE: f64 = 0.002;

fn compliance() -> f64 {
    FOAM_HEIGHT * (1.0 + FOAM_NU) * (1.0 - 2.0 * FOAM_NU) / (FOAM_E * (1.0 - FOAM_NU))
}

/// The reference scene with its `[participants.core]` table replaced by the stub.
fn swapped_scene(dir: &std::path::Path) -> std::path::PathBuf {
    swapped("reference.toml", dir)
}

/// The sandwich scene `name` (in cases/sandwich) with its core replaced by the stub. The bed
/// reads the flow's normal traction `pressure`, mapped consistently (a scene that sends its
/// core the lumped `force` sends the pressure instead), so that a uniform traction is the
/// bed's whatever the two meshes.
fn swapped(name: &str, dir: &std::path::Path) -> std::path::PathBuf {
    let reference = std::fs::read_to_string(workspace().join("cases/sandwich").join(name)).expect("reference scene");
    let mut scene: toml::Table = reference.parse().expect("reference scene is TOML");
    let stub = format!(
        "program = \"stub\"
mesh = {{ kind = \"line\", start = [0.0, {FOAM_HEIGHT}], end = [0.2, {FOAM_HEIGHT}], vertices = 101 }}
read = [{{ name = \"pressure\" }}]
write = [{{ name = \"displacement\", components = 2 }}]
model = {{ kind = \"spring-bed\", compliance = {c:e} }}
",
        c = compliance()
    );
    scene["participants"]["core"] = toml::Value::Table(stub.parse().expect("stub table"));
    let coupling = scene["coupling"].as_table_mut().expect("a coupling table");
    let force_to_pressure = |v: &mut toml::Value| {
        if v.as_str() == Some("force") {
            *v = toml::Value::String("pressure".into());
        }
    };
    for list in ["exchange", "convergence"] {
        for entry in coupling[list].as_array_mut().expect("a list").iter_mut() {
            let entry = entry.as_table_mut().expect("a table");
            if entry["data"].as_str() == Some("force") && list == "exchange" {
                entry.insert("constraint".into(), toml::Value::String("consistent".into()));
            }
            force_to_pressure(&mut entry["data"]);
        }
    }
    coupling["acceleration"]["data"].as_array_mut().expect("accelerated data").iter_mut().for_each(force_to_pressure);
    let path = dir.join(format!("spring-bed-{name}"));
    std::fs::write(&path, toml::to_string(&scene).expect("scene as TOML")).expect("write scene");
    path
}

/// DESIGN.md 3's lumped equilibrium after the stroke: the dry fabric's confined stress
/// sigma(h) = (E_ref / FVF_ref) FVF0 (H0 / h - 1) (the hypoelastic law integrated: dsigma =
/// E(FVF) d ln(H0/h), FVF = FVF0 H0 / h) pushes the bed down by S sigma, so the fabric fills
/// h = H0 - STROKE + S sigma(h); the left side minus the right rises with h: bisection.
fn lumped_height() -> f64 {
    let s = compliance();
    let residual = |h: f64| h - (H0 - STROKE) - s * E_REF / FVF_REF * FVF0 * (H0 / h - 1.0);
    let (mut lo, mut hi) = (H0 - STROKE, H0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if residual(mid) > 0.0 {
            hi = mid
        } else {
            lo = mid
        }
    }
    0.5 * (lo + hi)
}

#[test]
fn reference_with_a_spring_bed_core_matches_the_lumped_model_and_the_finite_element_core() {
    let _guard = lock();
    let before = ipc_files();
    let dir = scratch("spring-bed-swap");
    let scene = swapped_scene(&dir);
    let (bed, core) = (dir.join("bed"), dir.join("core"));
    for (scene, out) in [(scene.to_str().unwrap(), &bed), ("cases/sandwich/reference.toml", &core)] {
        let o = coupler(&["run", scene, "--out", out.to_str().unwrap()], Duration::from_secs(600));
        assert_eq!(o.code, Some(0), "{scene}: {}", o.stderr);
        assert!(
            column(&out.join("iterations.csv"), "converged").iter().all(|&c| c == 1.0),
            "{scene}: a window did not converge"
        );
    }
    let (b, c) = (summary(&bed), summary(&core));
    let value = |s: &serde_json::Value, k: &str| s[k].as_f64().unwrap_or_else(|| panic!("no {k} in {s}"));

    // After the stroke the fabric is dry and uniform, the load on the bed or the core too. The
    // Robin condition's S~ is the compliance the partner announces, S~ = S for this uniform
    // mode, so the coupling iteration's factor |1 - S / S~| is 0 for it: only round-off is left
    // of the coupling tolerance (1e-4). Measured: 8.9e-16 (bed), 6.7e-16 relative (core).
    let h = value(&b, "fluid_height_after_compaction_m");
    let exact = lumped_height();
    assert!((h - exact).abs() <= 1e-12 * exact, "spring bed: {h} m after the stroke, lumped model {exact} m");
    // The finite-element core under a uniform load with rollers at its ends is in confined
    // compression too, which quad8 represents exactly. Since issue 14 the core gets the flow's
    // normal traction, interpolated consistently onto its quad8 nodes and integrated over its
    // faces (exact consistent loads for a uniform traction), so it meets the lumped model as
    // the bed does (2.46338 mm). Before, the conservative mapping of lumped forces put each
    // flow node's force on the quad8 corner it met and none on the mid-side nodes, which
    // indented the corners: 1.0 % higher (2.487 mm), and this test allowed 2 %.
    let h_core = value(&c, "fluid_height_after_compaction_m");
    assert!(
        (h_core - exact).abs() <= 1e-12 * exact,
        "core-solver: {h_core} m after the stroke, lumped model {exact} m"
    );

    // During injection the load is not uniform; the foam block spreads it where the bed cannot,
    // so the two differ, but as two models of the same foam they agree to within the 5 % (height)
    // and 10 % (pressure) that DESIGN.md 3 allows between a hand model and the published runs.
    let (hb, hc) = (value(&b, "max_fluid_height_m"), value(&c, "max_fluid_height_m"));
    assert!((hb - hc).abs() <= 0.05 * hc, "max height: bed {hb}, core {hc}");
    let gauge = |s: &serde_json::Value| value(s, "max_pressure_pa") - 1.0e5;
    let (pb, pc) = (gauge(&b), gauge(&c));
    assert!((pb - pc).abs() <= 0.10 * pc, "max pressure above the outlet's: bed {pb}, core {pc}");
    // None of this run's files are left (other runs on the machine may remove their own).
    let left: Vec<_> = ipc_files().difference(&before).cloned().collect();
    assert!(left.is_empty(), "iceoryx2 files left behind: {left:?}");
}

#[test]
fn plane_strain_fabric_on_a_spring_bed_matches_the_lumped_model_and_fills_past_the_old_stall() {
    // The plane-strain reference (its monolithic Newton) on the spring bed to t = 3.5 s: after
    // the stroke the lumped model holds as for the columns (1e-4: the coupling tolerance), and
    // the injection runs past t = 3.16 s, where the fixed-stress split's Newton at fixed pore
    // pressure stalled (issue 11).
    let _guard = lock();
    let before = ipc_files();
    let dir = scratch("spring-bed-plane-strain");
    let scene = swapped("reference-plane-strain.toml", &dir);
    let text = std::fs::read_to_string(&scene).expect("scene").replace("end_time = 15.5", "end_time = 3.5");
    std::fs::write(&scene, text).expect("write scene");
    let out = dir.join("run");
    let o = coupler(&["run", scene.to_str().unwrap(), "--out", out.to_str().unwrap()], Duration::from_secs(600));
    assert_eq!(o.code, Some(0), "{}", o.stderr);
    let converged = column(&out.join("iterations.csv"), "converged");
    assert_eq!(converged.len(), 350, "windows to 3.5 s");
    assert!(converged.iter().all(|&c| c == 1.0), "a window did not converge");
    let s = summary(&out);
    let h = s["fluid_height_after_compaction_m"].as_f64().expect("height");
    let exact = lumped_height();
    println!("plane strain on the spring bed: {h} m after the stroke, lumped model {exact} m");
    assert!((h - exact).abs() <= 1e-4 * exact, "{h} m after the stroke, lumped model {exact} m");
    // None of this run's files are left (other runs on the machine may remove their own).
    let left: Vec<_> = ipc_files().difference(&before).cloned().collect();
    assert!(left.is_empty(), "iceoryx2 files left behind: {left:?}");
}

#[test]
fn a_finer_non_matching_bed_takes_the_uniform_dry_stroke_to_round_off() {
    // The 2D strip on gmsh's polyline graded 3 to 7 mm (40 segments) over the bed's 101 equal
    // vertices, the stroke only (to 0.5 s): the consistently mapped pressure is uniform at
    // every bed vertex, so the fabric stands at the lumped height (round-off: 1e-12, as the
    // matching run above). A conservatively mapped force left bed vertices between the flow's
    // without force: 2.630 mm (issue 14's demonstrator, measured).
    let _guard = lock();
    let before = ipc_files();
    let dir = scratch("spring-bed-finer");
    let path = swapped("reference.toml", &dir);
    let mut scene: toml::Table = std::fs::read_to_string(&path).expect("scene").parse().expect("TOML");
    scene["run"].as_table_mut().expect("run table").insert("end_time".into(), toml::Value::Float(0.5));
    let polyline = gmsh_flow_mesh(&dir, "strip-line", 1, &[("grading", 1.02)]);
    let mesh = format!("surface = {:?}\nny = 4", polyline.display().to_string());
    let flow = scene["participants"]["flow"].as_table_mut().expect("flow table");
    flow.insert("mesh".into(), toml::Value::Table(mesh.parse().expect("mesh table")));
    let s = run_summary(&write_scene(&scene, dir.join("finer-bed.toml")), &dir.join("run"));
    let h = s["fluid_height_after_compaction_m"].as_f64().unwrap_or_else(|| panic!("no height in {s}"));
    let exact = lumped_height();
    println!("graded polyline on the 101-vertex bed: {h} m after the stroke, lumped {exact} m");
    assert!((h / exact - 1.0).abs() < 1e-12, "{h} m after the stroke against the lumped {exact} m");
    let left: Vec<_> = ipc_files().difference(&before).cloned().collect();
    assert!(left.is_empty(), "iceoryx2 files left behind: {left:?}");
    std::fs::remove_dir_all(&dir).ok();
}

/// The reference's flow as a 3D strip 5 cm wide (sliding side walls: the front and back are
/// walls of the flow) on the flow mesh `mesh` (a `[participants.flow.mesh]` table).
fn make_3d(scene: &mut toml::Table, mesh: &str) {
    let flow = scene["participants"]["flow"].as_table_mut().expect("flow table");
    flow["fabric"].as_table_mut().expect("fabric").insert("width".into(), toml::Value::Float(0.05));
    flow.insert("mesh".into(), toml::Value::Table(mesh.parse().expect("mesh table")));
}

fn write_scene(scene: &toml::Table, path: std::path::PathBuf) -> std::path::PathBuf {
    std::fs::write(&path, toml::to_string(scene).expect("scene as TOML")).expect("write scene");
    path
}

/// The 3D strip on the spring-bed stub (the bed holds no shear), the stub on the +y face of
/// the core's box with 40 x 2 quads, reading the flow's pressure mapped onto them.
fn strip_3d_scene(dir: &std::path::Path, tag: &str, mesh: &str) -> std::path::PathBuf {
    let path = swapped("reference.toml", dir);
    let mut scene: toml::Table = std::fs::read_to_string(&path).expect("scene").parse().expect("TOML");
    make_3d(&mut scene, mesh);
    let core = scene["participants"]["core"].as_table_mut().expect("core table");
    let stub: toml::Table = format!(
        "mesh = {{ kind = \"box-face\", min = [0.0, 0.0, 0.0], max = [0.2, {FOAM_HEIGHT}, 0.05], face = \"+y\", cells = [40, 2] }}
read = [{{ name = \"pressure\" }}]
write = [{{ name = \"displacement\", components = 3 }}]"
    )
    .parse()
    .expect("stub keys");
    core.extend(stub);
    write_scene(&scene, dir.join(format!("strip-3d-{tag}.toml")))
}

/// The 3D strip on a rigid core: the reference's flow alone (its base does not move).
fn rigid_3d_scene(dir: &std::path::Path, tag: &str, mesh: &str) -> std::path::PathBuf {
    let reference = std::fs::read_to_string(workspace().join("cases/sandwich/reference.toml")).expect("reference");
    let mut scene: toml::Table = reference.parse().expect("reference scene is TOML");
    let window = scene["coupling"]["window"].clone();
    scene.insert("coupling".into(), toml::Value::Table(toml::Table::from_iter([("window".into(), window)])));
    let participants = scene["participants"].as_table_mut().expect("participants");
    participants.remove("core");
    participants["flow"].as_table_mut().expect("flow table").remove("interface_compliance");
    make_3d(&mut scene, mesh);
    write_scene(&scene, dir.join(format!("rigid-3d-{tag}.toml")))
}

/// The summary of `scene`'s run into `out`, every window converged.
fn run_summary(scene: &std::path::Path, out: &std::path::Path) -> serde_json::Value {
    let name = scene.display();
    let (scene_path, out_path) = (scene.to_str().expect("a UTF-8 path"), out.to_str().expect("a UTF-8 path"));
    let o = coupler(&["run", scene_path, "--out", out_path], Duration::from_secs(900));
    assert_eq!(o.code, Some(0), "{name}: {}", o.stderr);
    assert!(column(&out.join("iterations.csv"), "converged").iter().all(|&c| c == 1.0), "{name}: not converged");
    summary(out)
}

/// Height after compaction, max pressure, fill time and mean iterations of `scene`'s run.
fn strip_results(scene: &std::path::Path, out: &std::path::Path) -> [f64; 4] {
    let name = scene.display();
    let s = run_summary(scene, out);
    let value = |k: &str| s[k].as_f64().unwrap_or_else(|| panic!("{name}: no {k} in {s}"));
    [value("fluid_height_after_compaction_m"), value("max_pressure_pa"), value("fill_time_s"), value("mean_iterations")]
}

#[test]
fn imported_3d_strips_on_the_spring_bed_stub_and_a_rigid_core_match_the_box() {
    // Issue 13: the box run against imported surfaces, 3D, 5 cm wide: height after compaction,
    // max pressure and fill time within 0.5 % of the box run (the tolerance), on the
    // spring-bed stub and on a rigid core. The surfaces: the box's quads in gmsh's numbering,
    // the same quads each split into two triangles (other tributary areas at the same
    // vertices), and quads graded 0.98 along x (vertices that are not the stub's). Measured
    // against the box: stub, triangles max pressure +4.0e-4, fill time equal; graded quads
    // -5.9e-4 and +7.8e-4 (one window); quads -3.7e-7; rigid core, every mesh 1.3e-12 or less.
    // When the bed read the lumped forces (conservatively mapped, divided by its own
    // tributary areas) the triangles' vertices got a third of 4 to 8 triangles where the bed
    // counts a quarter of 4 quads: the dry stroke pushed bed vertices up to 0.600 mm down
    // where the uniform answer is 0.463 mm, height -0.60 %, max pressure -15 %, fill +3.0 %.
    let _guard = lock();
    let before = ipc_files();
    let dir = scratch("spring-bed-imported");
    let surface = |name: &str, grading: f64| {
        format!("surface = {:?}\nny = 4", gmsh_flow_mesh(&dir, name, 2, &[("grading", grading)]).display().to_string())
    };
    let meshes = [
        ("box", "nx = 40\nny = 4\nnz = 2".to_string()),
        ("quads", surface("strip-quads", 1.0)),
        ("triangles", surface("strip-triangles", 1.0)),
        ("graded-quads", surface("strip-quads", 0.98)),
    ];
    let names = ["height after compaction", "max pressure", "fill time"];
    let exact = lumped_height();
    for (core, scene_of, height) in [
        ("spring bed", strip_3d_scene as fn(&std::path::Path, &str, &str) -> std::path::PathBuf, exact),
        ("rigid core", rigid_3d_scene, H0 - STROKE),
    ] {
        let results: Vec<[f64; 4]> = meshes
            .iter()
            .map(|(tag, mesh)| strip_results(&scene_of(&dir, tag, mesh), &dir.join(format!("{core}-{tag}"))))
            .collect();
        for ((tag, _), r) in meshes.iter().zip(&results) {
            println!(
                "{core}, {tag}: height {:.9e} m (lumped {height:.9e}), max pressure {:.6e} Pa, fill time {:.4} s, {:.3} iterations per window",
                r[0], r[1], r[2], r[3]
            );
            // After the uniform dry stroke every mesh is at the lumped height: the bed reads
            // the flow's pressure, interpolated consistently, which a uniform traction keeps
            // on any pair of meshes (round-off: measured 1.8e-16 relative on every mesh).
            assert!(
                (r[0] / height - 1.0).abs() < 1e-12,
                "{core}, {tag}: height after the stroke {} against {height}",
                r[0]
            );
            for (i, name) in names.iter().enumerate() {
                let rel = r[i] / results[0][i] - 1.0;
                println!("  {name} against the box: {rel:+.2e}");
                assert!(
                    rel.abs() <= 5e-3,
                    "{core}, {tag}: {name} {} against the box's {} ({rel:+.2e})",
                    r[i],
                    results[0][i]
                );
            }
        }
    }
    // None of this run's files are left (other runs on the machine may remove their own).
    let left: Vec<_> = ipc_files().difference(&before).cloned().collect();
    assert!(left.is_empty(), "iceoryx2 files left behind: {left:?}");
    std::fs::remove_dir_all(&dir).ok();
}
