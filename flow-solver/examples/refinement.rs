//! Refinement study of the rigid-core sandwich case: max pressure, fill time and wall time per
//! mesh, relative to the finest run.
//!
//! cargo run --release -p flow-solver --example refinement [-- SCENE]

use std::path::PathBuf;
use std::time::Instant;

use flow_solver::{FlowSolver, Setup};

fn main() -> anyhow::Result<()> {
    let scene = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../cases/sandwich/rigid-core.toml"));
    let base = Setup::from_scene(&scene, "flow")?;
    let (end_time, window) = flow_solver::standalone::run_times(&scene)?;
    let meshes = [(25, 1), (50, 2), (100, 4), (200, 8), (400, 16)];
    let mut rows = Vec::new();
    for (nx, ny) in meshes {
        let setup = Setup { nx, ny, ..base.clone() };
        let started = Instant::now();
        let mut s = FlowSolver::new(setup)?;
        let windows = (end_time / window).round() as usize;
        for w in 1..=windows {
            let t = w as f64 * window;
            let u = s.prescribed_interface(t);
            s.advance_to(t, &u)?;
        }
        let wall = started.elapsed().as_secs_f64();
        let summary = s.summary();
        let get = |k: &str| summary.iter().find(|(n, _)| n == k).map(|(_, v)| *v).unwrap_or(f64::NAN);
        rows.push((nx, ny, get("max_pressure_pa"), get("fill_time_s"), wall));
    }
    let (_, _, p_ref, t_ref, _) = rows[rows.len() - 1];
    println!("nx,ny,max_pressure_pa,fill_time_s,rel_pressure_vs_finest,rel_fill_time_vs_finest,wall_s");
    for (nx, ny, p, t, wall) in rows {
        println!("{nx},{ny},{p:.6e},{t:.4},{:.2e},{:.2e},{wall:.3}", p / p_ref - 1.0, t / t_ref - 1.0);
    }
    Ok(())
}
