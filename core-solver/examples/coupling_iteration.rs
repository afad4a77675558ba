//! Times one coupling iteration of the core (new interface forces or pressures -> substitution
//! -> interface displacements) on the reference mesh (nx = 100, ny = 10 quad8), through the
//! Participant trait.
//!
//! cargo run --release -p core-solver --example coupling_iteration [-- linear|neo-hookean [force|pressure]]

use std::time::Instant;

use core_solver::participant::{FORCE, PRESSURE};
use core_solver::CoreParticipant;
use protocol::{FieldSet, Participant, TimeWindow};

fn main() -> anyhow::Result<()> {
    let kind = std::env::args().nth(1).unwrap_or_else(|| "linear".to_string());
    let load = std::env::args().nth(2).unwrap_or_else(|| "force".to_string());
    anyhow::ensure!(load == "force" || load == "pressure", "load: 'force' or 'pressure', not '{load}'");
    let dir = std::env::temp_dir().join(format!("core-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let scene = dir.join("scene.toml");
    std::fs::write(
        &scene,
        "[run]\nname = \"bench\"\n[participants.core]\ngeometry = { length = 0.2, height = 0.02 }\n\
         material = { kind = \"KIND\", e = 1.0e7, nu = 0.3 }\nmesh = { nx = 100, ny = 10, element = \"quad8\" }\n\
         supports = { bottom = \"symmetry\", left = \"roller\", right = \"roller\" }\n\
         interface_load = \"LOAD\"\n"
            .replace("KIND", &kind)
            .replace("LOAD", &load),
    )?;
    let started = Instant::now();
    let mut core = CoreParticipant::from_scene(&scene, "core", &dir.join("out"))?;
    let setup = started.elapsed();
    let spec = core.interface();
    let n = spec.meshes[0].vertex_count();
    let repeats = if kind == "linear" { 2000 } else { 20 };
    let started = Instant::now();
    let mut checksum = 0.0;
    for k in 0..repeats {
        // About 0.1 to 0.7 MPa on the 1 mm tributary width of a vertex, changing every iteration.
        let pressure = |i: usize| 1.0e5 * (1.0 + ((i + k) % 7) as f64);
        let read = if load == "force" {
            FieldSet::new().with(FORCE, (0..n).flat_map(|i| [0.0, -1.0e-3 * pressure(i)]).collect())
        } else {
            FieldSet::new().with(PRESSURE, (0..n).map(pressure).collect())
        };
        let window = TimeWindow { index: 0, start: 0.0, size: 0.01, iteration: k as u32 + 1 };
        let out = core.advance(&window, &read)?;
        checksum += out.fields[0].values[1];
        core.restore_checkpoint();
    }
    let per = started.elapsed().as_secs_f64() / repeats as f64;
    println!(
        "material {kind}, {load} load, mesh 100 x 10 quad8: {} dofs, {n} interface vertices",
        2 * core.solver().model.mesh.node_count()
    );
    println!("setup (mesh, assembly, factorization): {:.3} ms", setup.as_secs_f64() * 1e3);
    println!("one coupling iteration (advance): {:.1} us (mean of {repeats}; checksum {checksum:.3e})", per * 1e6);
    if kind != "linear" {
        std::fs::remove_dir_all(&dir)?;
        return Ok(());
    }
    let mut solver = core.solver().clone();
    let forces = vec![-1.0; 2 * solver.model.mesh.node_count()];
    let started = Instant::now();
    for _ in 0..repeats {
        checksum += solver.solve(&forces)?[1];
    }
    println!(
        "for comparison, one sparse substitution (CoreSolver::solve): {:.1} us (checksum {checksum:.3e})",
        started.elapsed().as_secs_f64() / repeats as f64 * 1e6
    );
    std::fs::remove_dir_all(&dir)?;
    Ok(())
}
