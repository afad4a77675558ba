//! The rigid-core sandwich case (cases/sandwich/rigid-core.toml, DESIGN.md 3), driven through
//! the participant trait the way the coupler does when the scene has no core: windows of
//! coupling.window, an empty read set.

mod common;

use std::path::PathBuf;

use common::metric;
use flow_solver::participant::FlowParticipant;
use flow_solver::standalone::participant_args;
use protocol::{FieldSet, Participant, TimeWindow};

fn scene() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../cases/sandwich/rigid-core.toml")
}

fn out_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("flow-solver-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn rigid_core_pressure_rises_linearly_then_stays_flat() {
    let out = out_dir("rigid-core");
    let args = participant_args(&scene(), "flow", &out);
    let mut p = FlowParticipant::from_args(&args).expect("scene loads");
    let spec = p.interface();
    assert_eq!(spec.meshes[0].vertex_count(), p.solver().setup().nx + 1);
    assert!(spec.meshes[0].validate().is_ok());
    p.initial_data().expect("initial data");

    let (mu, u, length, p_out) = (0.1, 0.01, 0.2, 1.0e5);
    // K at FVF 0.5 from the scene's law (c1 = -9.2103 is ln(1e-4) rounded).
    let k = 1.0e-8 * (-9.2103f64 * 0.5).exp();
    let window = 0.01;
    let mut rows = Vec::new();
    for index in 0..1550u64 {
        let w = TimeWindow { index, start: index as f64 * window, size: window, iteration: 1 };
        let force = p.advance(&w, &FieldSet::new()).expect("advance");
        let m = p.accept_window(&w).expect("accept");
        rows.push((w.end(), m, force));
    }
    let summary = p.finish().expect("finish");

    // Compaction: 4 mm -> 2 mm, FVF 0.25 -> 0.5 exactly (fibre volume conserved).
    let h = metric(&summary, "fluid_height_after_compaction_m");
    assert!((h - 0.002).abs() < 1e-12, "height after compaction {h}");
    assert!((metric(&summary, "max_fvf") - 0.5).abs() < 1e-9);

    // Filling: porosity L / u = 10 s after the start at 0.5 s (1 %, issue 4).
    let fill = metric(&summary, "fill_time_s");
    assert!((fill / 10.0 - 1.0).abs() < 0.01, "fill time {fill}");

    // Linear rise during filling: dp = mu u x_f / K with x_f = u (t - 0.5) / porosity (1 %).
    for (t, m, _) in rows.iter().filter(|r| r.0 > 1.0 && r.0 < 10.4) {
        let exact = mu * u * u * (t - 0.5) / (k * 0.5);
        let dp = metric(m, "inlet_pressure_pa") - p_out;
        assert!((dp / exact - 1.0).abs() < 0.01, "t = {t}: dp {dp} vs {exact}");
    }
    // End of filling: 19-21 bar (DESIGN.md 3), and flat afterwards at mu u L / K.
    let at_fill = metric(&rows.iter().find(|r| r.0 >= 10.5 - 1e-9).expect("row").1, "inlet_pressure_pa");
    assert!((19.0e5..=21.0e5).contains(&(at_fill - p_out)), "dp at fill {at_fill}");
    let steady = mu * u * length / k;
    for (t, m, _) in rows.iter().filter(|r| r.0 > 10.6) {
        let dp = metric(m, "inlet_pressure_pa") - p_out;
        assert!((dp / steady - 1.0).abs() < 1e-3, "t = {t}: dp {dp} vs steady {steady}");
    }
    // Resin mass balance in = stored + out (1e-6, issue 4).
    for (t, m, _) in &rows {
        let e = metric(m, "mass_balance_relative_error");
        assert!(e.abs() < 1e-6, "t = {t}: mass balance {e}");
    }
    // The force on the rigid core: total = -(mean p - p_ref) L (per metre), pointing down.
    let (_, last, force) = rows.last().expect("rows");
    let fy: f64 = force.get("force").expect("force").chunks(2).map(|f| f[1]).sum();
    let mean_dp = 0.5 * (metric(last, "inlet_pressure_pa") - p_out);
    assert!((fy / (-mean_dp * length) - 1.0).abs() < 0.01, "force {fy} vs {}", -mean_dp * length);

    // Output files: VTU every 0.5 s plus the start, and the PVD.
    let vtus = std::fs::read_dir(out.join("vtk"))
        .expect("vtk dir")
        .filter(|e| e.as_ref().map(|e| e.path().extension().is_some_and(|x| x == "vtu")).unwrap_or(false));
    assert_eq!(vtus.count(), 32);
    assert!(out.join("vtk/flow.pvd").exists());
    let vtu = std::fs::read_to_string(out.join("vtk/flow_0010.vtu")).expect("snapshot at 5 s");
    for field in ["pressure", "saturation", "fvf", "permeability", "fill_time", "velocity", "principal_direction"] {
        assert!(vtu.contains(&format!("Name=\"{field}\"")), "VTU lacks {field}");
    }
    let pvd = std::fs::read_to_string(out.join("vtk/flow.pvd")).expect("pvd");
    assert!(pvd.contains("timestep=\"5e0\"") && pvd.contains("flow_0031.vtu"), "{pvd}");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn checkpoint_restore_repeats_a_window_exactly() {
    let out = out_dir("checkpoint");
    let args = participant_args(&scene(), "flow", &out);
    let mut p = FlowParticipant::from_args(&args).expect("scene loads");
    let window = |index: u64| TimeWindow { index, start: index as f64 * 0.01, size: 0.01, iteration: 1 };
    for i in 0..300 {
        p.advance(&window(i), &FieldSet::new()).expect("advance");
        p.accept_window(&window(i)).expect("accept");
    }
    p.save_checkpoint();
    let first = p.advance(&window(300), &FieldSet::new()).expect("advance");
    let m1 = p.solver().window_metrics();
    // A different interface displacement, then back to the checkpoint and the original input.
    let n = p.solver().setup().nx + 1;
    let push = FieldSet::new().with(
        "displacement",
        vec![0.0; 2 * n].iter().enumerate().map(|(i, _)| if i % 2 == 1 { -1e-4 } else { 0.0 }).collect(),
    );
    p.restore_checkpoint();
    p.advance(&window(300), &push).expect("advance with displacement");
    p.restore_checkpoint();
    let again = p.advance(&window(300), &FieldSet::new()).expect("advance again");
    assert_eq!(first, again);
    assert_eq!(m1, p.solver().window_metrics());
    let _ = std::fs::remove_dir_all(&out);
}
