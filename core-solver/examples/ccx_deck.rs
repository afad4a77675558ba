//! Writes the CalculiX deck of a scene's core model under its `load` (for the side-by-side
//! benchmark of `core-solver solve` and `ccx`, each timed as a whole process).
//!
//! cargo run --release -p core-solver --example ccx_deck -- SCENE NAME OUT.inp

use core_solver::calculix::{deck, DeckMaterial};
use core_solver::config::LoadConfig;
use core_solver::model::Law;
use core_solver::CoreSolver;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [scene, name, out] = args.as_slice() else {
        anyhow::bail!("usage: ccx_deck SCENE NAME OUT.inp");
    };
    let scene = std::path::Path::new(scene);
    let cfg = core_solver::config::load(scene, name)?;
    let model = core_solver::model::build(&cfg, scene, &format!("participants.{name}"))?;
    let law = model.law;
    let solver = CoreSolver::new(model)?;
    let length = solver.model.mesh.coords.iter().map(|c| c[0]).fold(0.0, f64::max);
    let forces = match cfg.load {
        Some(LoadConfig::Pressure { value }) => solver.pressure_forces(|_| value),
        Some(LoadConfig::LinearPressure { left, right }) => solver.pressure_forces(|x| left + (right - left) * x[0] / length),
        None => anyhow::bail!("the scene has no participants.{name}.load"),
    };
    let material = if matches!(law, Law::Linear) { DeckMaterial::Linear } else { DeckMaterial::NeoHookeNlgeom };
    std::fs::write(out, deck(&solver.model, &forces, material))?;
    Ok(())
}
