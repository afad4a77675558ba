//! The coupled sandwich (flow-solver + core-solver through the coupler) on its compaction
//! stroke, against the calibration fact of DESIGN.md 3 for E_foam = 10 MPa.

mod common;

use std::time::Duration;

use common::*;

#[test]
fn reference_compaction_leaves_the_fabric_at_the_calibrated_height() {
    let _guard = lock();
    let before = ipc_files();
    let dir = scratch("sandwich");
    let out = dir.join("run");
    // the stroke ends at 0.5 s; 0.6 s includes the first windows of injection
    let o = coupler(
        &["run", "cases/sandwich/reference.toml", "--out", out.to_str().unwrap(), "--set", "run.end_time=0.6"],
        Duration::from_secs(120),
    );
    assert_eq!(o.code, Some(0), "{}", o.stderr);
    let s = summary(&out);
    let height = s["fluid_height_after_compaction_m"].as_f64().expect("height");
    // DESIGN.md 3: E_foam = 10 MPa leaves the fabric 2.43 mm high; heights within 5 %
    // (hypoelastic fabric E = 1 MPa FVF/0.5, linear foam E = 10 MPa, nu = 0.3, confined)
    assert!((height - 2.43e-3).abs() < 0.05 * 2.43e-3, "height after compaction {height}");
    let converged = column(&out.join("iterations.csv"), "converged");
    assert_eq!(converged.len(), 60);
    assert!(converged.iter().all(|&c| c == 1.0));
    // issue 6's target for the best variant is a mean of at most 5 iterations per window
    assert!(s["mean_iterations"].as_f64().unwrap_or(99.0) <= 5.0, "{s}");
    assert!(out.join("vtk").read_dir().map(|d| d.count()).unwrap_or(0) > 0, "no VTU output");
    // mapping.json: both interfaces lie on y = 20 mm, the core's quad8 top has the flow's 101
    // nodes and 100 mid-side nodes between them, so every vertex projects inside a segment at
    // distance 0 (round-off of y = 0.02: 1e-15 m bounds it) and none falls back
    let mapping: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("mapping.json")).expect("mapping.json")).expect("JSON");
    let pressure =
        mapping["routes"].as_array().expect("routes").iter().find(|r| r["data"] == "pressure").expect("pressure");
    assert_eq!((pressure["vertices"].as_u64(), pressure["projected"].as_u64()), (Some(201), Some(201)), "{pressure}");
    assert_eq!(pressure["nearest_neighbor_fallbacks"].as_u64(), Some(0), "{pressure}");
    assert!(pressure["max_projection_distance_m"].as_f64().is_some_and(|d| d < 1e-15), "{pressure}");
    assert_eq!(ipc_files(), before, "iceoryx2 files left behind");
}
