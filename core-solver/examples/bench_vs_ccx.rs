//! Side by side with CalculiX on a scene's core model and `load`: writes the deck, runs `ccx`
//! (one thread, whole process timed) in FOLDER, solves in-process, and compares the interface
//! displacements. Time `core-solver solve` as a whole process separately (e.g. /usr/bin/time).
//!
//! cargo run --release -p core-solver --example bench_vs_ccx -- SCENE NAME FOLDER

use std::time::Instant;

use core_solver::calculix::{deck, run, DeckMaterial};
use core_solver::config::LoadConfig;
use core_solver::model::Law;
use core_solver::CoreSolver;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [scene, name, folder] = args.as_slice() else {
        anyhow::bail!("usage: bench_vs_ccx SCENE NAME FOLDER");
    };
    let scene = std::path::Path::new(scene);
    let cfg = core_solver::config::load(scene, name)?;
    let model = core_solver::model::build(&cfg, scene, &format!("participants.{name}"))?;
    let law = model.law;
    let started = Instant::now();
    let mut solver = CoreSolver::new(model)?;
    let length = solver.model.mesh.coords.iter().map(|c| c[0]).fold(0.0, f64::max);
    let forces = match cfg.load {
        Some(LoadConfig::Pressure { value }) => solver.pressure_forces(|_| value),
        Some(LoadConfig::LinearPressure { left, right }) => {
            solver.pressure_forces(|x| left + (right - left) * x[0] / length)
        }
        None => anyhow::bail!("the scene has no participants.{name}.load"),
    };
    let ours = solver.solve(&forces)?;
    let ours_s = started.elapsed().as_secs_f64();
    let material = if matches!(law, Law::Linear) { DeckMaterial::Linear } else { DeckMaterial::NeoHookeNlgeom };
    let text = deck(&solver.model, &forces, material);
    let started = Instant::now();
    let theirs = run(std::path::Path::new(folder), &text, solver.dim(), solver.model.mesh.node_count())?;
    let ccx_s = started.elapsed().as_secs_f64();
    let (a, b) = (solver.interface_values(&ours), solver.interface_values(&theirs));
    let max = b.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let worst = a.iter().zip(&b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    println!("dofs {} (free {})", solver.model.dofs.total(), solver.model.dofs.free_count());
    println!("core-solver in-process (assemble, factorize, solve): {ours_s:.2} s");
    println!("ccx whole process (1 thread): {ccx_s:.2} s");
    println!("interface: max |u| {max:.6e} m, worst difference {:.3e} of max", worst / max);
    Ok(())
}
