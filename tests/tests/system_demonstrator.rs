//! The 3D demonstrator of issue 14 coupled end to end (cases/sandwich-3d/demonstrator.toml and
//! demonstrator-half.toml), at a coarse resolution for CI: the meshes made by gmsh from the
//! committed .geo files with `refine = 0.5` (the preform 16 mm quads, the core 12 mm tet10),
//! 0.05 s windows. The quarter model (symmetry planes x = 0, y = 0) against the half model of
//! the same part (symmetry plane y = 0; its preform and core meshes are the quarter's and
//! their mirror images), both through the coupler with real processes.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Duration;

use common::*;
use vtu_output::vtkio::model::{Attribute, DataSet, Piece};

/// gmsh on cases/sandwich-3d/GEO (`-DIM`, extra arguments) into `dir/OUT`.
fn gmsh(dir: &Path, geo: &str, out: &str, args: &[&str]) -> PathBuf {
    let path = dir.join(out);
    let status = std::process::Command::new("gmsh")
        .args(args)
        .args(["-format", "msh41", "-setnumber", "refine", "0.5", "-v", "1"])
        .arg(workspace().join("cases/sandwich-3d").join(geo))
        .arg("-o")
        .arg(&path)
        .status()
        .unwrap_or_else(|e| panic!("gmsh is needed (apt-get install gmsh; .ci/run installs it): {e}"));
    assert!(status.success(), "gmsh failed on {geo}");
    path
}

/// The coarse meshes of the quarter (`half` false) or the half model: (preform, core).
fn coarse_meshes(dir: &Path, half: bool) -> (PathBuf, PathBuf) {
    if half {
        (
            gmsh(dir, "demonstrator-preform.geo", "preform-half.msh", &["-2", "-setnumber", "half", "1"]),
            gmsh(dir, "core-half.geo", "core-half.msh", &["-3", "-order", "2"]),
        )
    } else {
        (
            gmsh(dir, "demonstrator-preform.geo", "preform.msh", &["-2"]),
            gmsh(dir, "core.geo", "core.msh", &["-3", "-order", "2"]),
        )
    }
}

/// The overrides that put a scene on the coarse meshes and windows.
fn coarse(preform: &Path, core: &Path) -> Vec<String> {
    [
        format!("participants.flow.mesh.surface={:?}", preform.display().to_string()),
        format!("participants.core.mesh.file={:?}", core.display().to_string()),
        "coupling.window=0.05".into(),
        "run.output_interval=4.0".into(),
    ]
    .into_iter()
    .flat_map(|s| ["--set".to_string(), s])
    .collect()
}

/// Runs `scene` on the coarse meshes into `out`; every window must converge.
fn run(scene: &str, meshes: &(PathBuf, PathBuf), out: &Path) -> serde_json::Value {
    let mut args = vec!["run".to_string(), scene.to_string(), "--out".into(), out.display().to_string()];
    args.extend(coarse(&meshes.0, &meshes.1));
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = coupler(&args, Duration::from_secs(900));
    assert_eq!(o.code, Some(0), "{scene}: {}", o.stderr);
    let converged = column(&out.join("iterations.csv"), "converged");
    assert_eq!(converged.len(), 320, "{scene}: 16 s in 0.05 s windows");
    assert!(converged.iter().all(|&c| c == 1.0), "{scene}: a window did not converge");
    summary(out)
}

fn value(s: &serde_json::Value, key: &str) -> f64 {
    s[key].as_f64().unwrap_or_else(|| panic!("no number {key} in the summary: {s}"))
}

/// The last flow snapshot holds the FVF field, every value in (FVF0, 1).
fn final_fvf_written(out: &Path) {
    let vtk = out.join("vtk");
    let pvd = std::fs::read_to_string(vtk.join("flow.pvd")).expect("flow.pvd");
    let last = pvd.rsplit("file=\"").next().and_then(|s| s.split('"').next()).expect("a snapshot in flow.pvd");
    // binary, LZ4-compressed VTU: read by vtkio, the writer's own reader
    let back = vtu_output::vtkio::Vtk::import(vtk.join(last)).expect("vtkio reads the last flow snapshot");
    let DataSet::UnstructuredGrid { pieces, .. } = back.data else { panic!("not an unstructured grid") };
    let Some(Piece::Inline(piece)) = pieces.into_iter().next() else { panic!("no inline piece") };
    let values: Vec<f64> = piece
        .data
        .cell
        .iter()
        .find_map(|a| match a {
            Attribute::DataArray(d) if d.name == "fvf" => d.data.clone().cast_into(),
            _ => None,
        })
        .expect("an fvf field in the last snapshot");
    assert!(!values.is_empty() && values.iter().all(|&f| f > 0.25 && f < 1.0), "FVF out of (0.25, 1): {values:?}");
}

/// The Python that has VTK: `$RTM_COSIM_PYTHON`, else .venv-precice (.ci/run installs `vtk`).
fn python_with_vtk() -> PathBuf {
    let path = std::env::var_os("RTM_COSIM_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| workspace().join(".venv-precice/bin/python"));
    assert!(path.is_file(), "{} is missing: .ci/run makes the venv and installs vtk into it", path.display());
    path
}

/// An array's length, NaN count, and least and largest value besides NaN (0 when none): what
/// tests/python/read_with_vtk.py reports of each array.
fn extremes(values: &[f64]) -> [f64; 4] {
    let numbers = values.iter().copied().filter(|v| !v.is_nan());
    let nan = values.len() - numbers.clone().count();
    let (lo, hi) = numbers.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    let (lo, hi) = if nan == values.len() { (0.0, 0.0) } else { (lo, hi) };
    [values.len() as f64, nan as f64, lo, hi]
}

/// What vtkio (the writer's own reader) decodes from `path`: points, cells, and each array's
/// [`extremes`] (the points under "points").
fn decoded_by_vtkio(path: &Path) -> (usize, usize, BTreeMap<String, [f64; 4]>) {
    let back = vtu_output::vtkio::Vtk::import(path).unwrap_or_else(|e| panic!("vtkio reads {}: {e}", path.display()));
    let DataSet::UnstructuredGrid { pieces, .. } = back.data else {
        panic!("{}: not an unstructured grid", path.display())
    };
    let Some(Piece::Inline(piece)) = pieces.into_iter().next() else { panic!("{}: no inline piece", path.display()) };
    let points: Vec<f64> = piece.points.cast_into().expect("f64 points");
    let mut arrays = BTreeMap::from([("points".to_string(), extremes(&points))]);
    for attribute in piece.data.point.iter().chain(&piece.data.cell) {
        if let Attribute::DataArray(a) = attribute {
            let values: Vec<f64> = a.data.clone().cast_into().expect("f64 values");
            arrays.insert(a.name.clone(), extremes(&values));
        }
    }
    (points.len() / 3, piece.cells.types.len(), arrays)
}

/// ParaView opens the run's one collection with both participants' fields: VTK's own XML
/// reader (ParaView's) reads every file that results.pvd lists, finds the cells the solvers
/// write (the flow's hexahedra, VTK type 12; the core's quadratic tetrahedra, 24), and gets
/// each array's length and extreme values exactly as vtkio decodes them from the same LZ4
/// blocks.
fn vtk_reads_the_collection(out: &Path) {
    let script = workspace().join("tests/python/read_with_vtk.py");
    let o = std::process::Command::new(python_with_vtk())
        .arg(&script)
        .arg(out.join("results.pvd"))
        .output()
        .expect("python runs");
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "VTK's reader on {}: {stderr}", out.join("results.pvd").display());
    let read: Vec<serde_json::Value> = serde_json::from_slice(&o.stdout).expect("JSON from read_with_vtk.py");
    let names: std::collections::BTreeSet<&str> = read.iter().filter_map(|e| e["name"].as_str()).collect();
    assert_eq!(names, ["core", "flow"].into(), "the parts of results.pvd");
    for entry in &read {
        let file = entry["file"].as_str().expect("a file name");
        let (points, cells, arrays) = decoded_by_vtkio(&out.join(file));
        assert_eq!(entry["points"].as_u64(), Some(points as u64), "{file}: points");
        assert_eq!(entry["cells"].as_u64(), Some(cells as u64), "{file}: cells");
        let expected_type = if entry["name"] == "core" { 24 } else { 12 };
        assert_eq!(entry["cell_types"], serde_json::json!([expected_type]), "{file}: VTK cell types");
        let by_vtk = entry["arrays"].as_object().expect("arrays");
        assert_eq!(by_vtk.len(), arrays.len(), "{file}: arrays {:?} against {:?}", by_vtk.keys(), arrays.keys());
        for (name, ours) in &arrays {
            let theirs = by_vtk[name].as_array().unwrap_or_else(|| panic!("{file}: VTK has no array {name}"));
            let theirs: Vec<f64> = theirs
                .iter()
                .enumerate()
                .map(|(k, v)| {
                    let v = v.as_u64().expect("an integer");
                    if k < 2 {
                        v as f64
                    } else {
                        f64::from_bits(v)
                    }
                })
                .collect();
            // == on the values: the same numbers (0 and -0 compare equal)
            assert_eq!(theirs, ours, "{file}: {name} (length, NaN count, least, largest) by VTK and by vtkio");
        }
    }
}

/// The air is an ideal gas in both scenes: the summary counts the dry spots (docs/run-folder.md;
/// the key is there for ideal-gas air only). On the coarse level the resin front closes round
/// no pocket before it reaches a vent: measured 0 (2026-12-25), and the quarter's fill time,
/// vent arrival, max pressure, core displacement and mean iterations equal to passive air's to
/// the last digit. The default resolution's dry spot (cut off at 14.24 s near (0.146, 0.091)
/// m, demonstrator.toml) has no counterpart on the 16 mm quads.
fn no_dry_spots(label: &str, s: &serde_json::Value) {
    let count = value(s, "dry_spots");
    assert_eq!(count, 0.0, "{label}: {count} dry spots on the coarse level (measured 0): {s}");
}

#[test]
fn demonstrator_quarter_and_half_models_agree_and_conserve_resin() {
    let _guard = lock();
    let before = ipc_files();
    let dir = scratch("demonstrator");
    let (quarter, half) = (dir.join("quarter"), dir.join("half"));
    let q = run("cases/sandwich-3d/demonstrator.toml", &coarse_meshes(&dir, false), &quarter);
    let h = run("cases/sandwich-3d/demonstrator-half.toml", &coarse_meshes(&dir, true), &half);

    for (label, s) in [("quarter", &q), ("half", &h)] {
        // resin: injected = in the part + out of the vents, to round-off (issue 14: 1e-8)
        let balance = value(s, "mass_balance_relative_error");
        assert!(balance.abs() <= 1e-8, "{label}: mass balance {balance:e}");
        println!(
            "{label}: fill time {} s, max pressure {} Pa, max core displacement {} m, mean iterations {}",
            value(s, "fill_time_s"),
            value(s, "max_pressure_pa"),
            value(s, "core_max_interface_displacement_m"),
            value(s, "mean_iterations")
        );
    }
    final_fvf_written(&quarter);
    final_fvf_written(&half);
    vtk_reads_the_collection(&quarter);
    for (label, s) in [("quarter", &q), ("half", &h)] {
        no_dry_spots(label, s);
    }

    // The quarter's symmetry planes stand for the half model's other half: within 0.5 %
    // (issue 14). The half's meshes are the quarter's and their mirror images (the preform's
    // node for node; the core's surfaces node for node, its volumes meshed from them, see
    // core-half.geo), and the point gate is the mould faces around its node in both (the
    // quarter's corner element with a quarter of the rate, the half's two with half of it).
    // Measured (coarse): fill time 9.1e-4, max pressure 1.3e-3, max core displacement
    // 8.8e-4; resin at the corner x = a 4.9e-4, at its mirror image x = -a 4.3e-3. Arrival is
    // seen at the end of a substep, which can be a whole window here (0.05 s, 0.4 % of the
    // arrival time), and the two halves of the core's volume mesh differ in a few nodes.
    let vent = value(&q, "vents_0_fill_time_s");
    let (right, left) = (value(&h, "vents_0_fill_time_s"), value(&h, "vents_1_fill_time_s"));
    println!("vent arrival: quarter {vent} s, half {right} s (x = a) and {left} s (x = -a)");
    for (corner, t) in [("x = a", right), ("x = -a", left)] {
        let rel = (vent / t - 1.0).abs();
        assert!(
            vent > 0.0 && rel <= 5e-3,
            "vent arrival: quarter {vent} s, half {t} s at {corner} ({rel:.2e} > 0.5 %)"
        );
    }
    for key in ["fill_time_s", "max_pressure_pa", "core_max_interface_displacement_m"] {
        let (a, b) = (value(&q, key), value(&h, key));
        let rel = (a / b - 1.0).abs();
        println!("{key}: quarter {a:.6e} half {b:.6e} relative difference {rel:.2e}");
        assert!(rel <= 5e-3, "{key}: quarter {a}, half {b} ({rel:.2e} > 0.5 %)");
    }
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(ipc_files(), before, "iceoryx2 files left behind");
}

/// A support group or the interface group missing from the core's mesh: `coupler check` stops
/// with exit 2 and names the group, the mesh file and the groups it has.
#[test]
fn demonstrator_with_a_group_missing_from_the_core_mesh_is_bad_input() {
    for (set, group) in [
        ("participants.core.supports={ bottom = \"fixed\", symmetry-z = \"symmetry\" }", "symmetry-z"),
        ("participants.core.interface=\"top\"", "top"),
    ] {
        let o = coupler(&["check", "cases/sandwich-3d/demonstrator.toml", "--set", set], Duration::from_secs(120));
        assert_eq!(o.code, Some(2), "{set}: {}", o.stderr);
        for part in [group, "core.msh", "symmetry-x", "interface"] {
            assert!(o.stderr.contains(part), "{set}: the message does not name '{part}': {}", o.stderr);
        }
    }
}
