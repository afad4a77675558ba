//! Issue 14 case (a), the equivalence case: the reference strip extruded 5 cm along z
//! (cases/sandwich-3d/strip.toml: a Gmsh hex20 core with supports on its physical groups, the
//! preform layered over an imported quad surface, sliding side walls) coupled in 3D against the
//! 2D reference (cases/sandwich/reference.toml) run in the same test; and the run folder's
//! `results.pvd`, which lists both participants' VTU series.

mod common;

use std::collections::BTreeSet;
use std::path::Path;
use std::time::Duration;

use common::*;
use quick_xml::events::Event;

/// (timestep, part, file) of every `<DataSet>` of a PVD file, parsed as XML.
fn datasets(path: &Path) -> Vec<(f64, String, String)> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut reader = quick_xml::Reader::from_str(&text);
    let mut out = Vec::new();
    loop {
        match reader.read_event().unwrap_or_else(|e| panic!("{} is not XML: {e}", path.display())) {
            Event::Empty(e) | Event::Start(e) if e.name().as_ref() == "DataSet" => {
                let get = |key: &str| {
                    e.attributes()
                        .map(|a| a.expect("attribute"))
                        .find(|a| a.key.as_ref() == key)
                        .map(|a| a.value.to_string())
                        .unwrap_or_default()
                };
                let t = get("timestep").parse().expect("timestep is a number");
                out.push((t, get("part"), get("file")));
            }
            Event::Eof => break,
            _ => {}
        }
    }
    out
}

/// The top-level collection lists every snapshot of every participant's own collection (its
/// time, its file relative to the run folder, which exists), one part per participant.
fn assert_collection_lists_both(run: &Path) {
    let all = datasets(&run.join("results.pvd"));
    let mut parts = BTreeSet::new();
    for name in ["core", "flow"] {
        let own = datasets(&run.join("vtk").join(format!("{name}.pvd")));
        assert!(own.len() >= 2, "{name}: {own:?}");
        let listed: Vec<_> = all.iter().filter(|(_, _, f)| f.starts_with(&format!("vtk/{name}_"))).collect();
        assert_eq!(listed.len(), own.len(), "{name}: results.pvd has {listed:?}, its own {own:?}");
        for ((t, _, f), (t_all, part, f_all)) in own.iter().zip(&listed) {
            assert_eq!((*t, format!("vtk/{f}")), (*t_all, f_all.clone()));
            assert!(run.join(f_all).is_file(), "{f_all} listed but missing");
            parts.insert((name, part.clone()));
        }
    }
    let part_of = |n: &str| parts.iter().filter(|(name, _)| *name == n).map(|(_, p)| p.clone()).collect::<Vec<_>>();
    assert_eq!(part_of("core").len(), 1, "{parts:?}");
    assert_ne!(part_of("core"), part_of("flow"), "one part per participant: {parts:?}");
}

fn metrics(run: &Path) -> [f64; 4] {
    let s = summary(run);
    let get = |k: &str| s[k].as_f64().unwrap_or_else(|| panic!("{k} missing in {s}"));
    [get("fluid_height_after_compaction_m"), get("max_fluid_height_m"), get("max_pressure_pa"), get("fill_time_s")]
}

#[test]
fn extruded_strip_reproduces_the_2d_reference() {
    let _guard = lock();
    let before = ipc_files();
    let dir = scratch("sandwich-3d");
    let mut results = Vec::new();
    for (scene, run) in [("cases/sandwich/reference.toml", "2d"), ("cases/sandwich-3d/strip.toml", "3d")] {
        let out = dir.join(run);
        let o = coupler(&["run", scene, "--out", out.to_str().unwrap()], Duration::from_secs(900));
        assert_eq!(o.code, Some(0), "{scene}: {}", o.stderr);
        let converged = column(&out.join("iterations.csv"), "converged");
        assert_eq!(converged.len(), 1550, "{scene}");
        assert!(converged.iter().all(|&c| c == 1.0), "{scene}: a window did not converge");
        results.push(metrics(&out));
        eprintln!("{scene}: {:?} in {:.1} s", results.last(), o.elapsed.as_secs_f64());
    }
    // Issue 14's criterion: nothing varies along z with sliding side walls, so the 3D answer
    // is the plane-strain one; within 1 % (the 3D meshes have the 2D ones' cells along x and
    // through the thickness, mapped between non-matching 3D faces)
    let names = ["height after compaction", "max height", "max pressure", "fill time"];
    for ((name, two), three) in names.iter().zip(results[0]).zip(results[1]) {
        let dev = (three - two).abs() / two.abs();
        eprintln!("{name}: 2D {two:.6e}, 3D {three:.6e}, {:.3} %", 100.0 * dev);
        assert!(dev < 0.01, "{name}: 2D {two}, 3D {three} ({:.2} %)", 100.0 * dev);
    }
    assert_collection_lists_both(&dir.join("3d"));
    let mapping: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("3d/mapping.json")).expect("mapping.json"))
            .expect("JSON");
    for route in mapping["routes"].as_array().expect("routes") {
        assert_eq!(route["nearest_neighbor_fallbacks"].as_u64(), Some(0), "{route}");
    }
    assert_eq!(ipc_files(), before, "iceoryx2 files left behind");
    let _ = std::fs::remove_dir_all(&dir);
}
