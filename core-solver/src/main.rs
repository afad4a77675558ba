//! `core-solver`: the foam core as a coupling participant (the coupler's launch arguments), or
//! `core-solver solve ...` to run it alone under a prescribed interface load.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;
use core_solver::config::LoadConfig;
use core_solver::post::nodal_tensors;
use core_solver::vtu::VtkSeries;
use core_solver::{CoreParticipant, CoreSolver};
use protocol::config::ConfigError;

/// Static solve under a prescribed load on the interface surface (verification mode).
#[derive(Debug, Parser)]
#[command(name = "core-solver solve")]
struct SolveCli {
    /// Scene file; the core's settings are `[participants.NAME]`.
    #[arg(long)]
    scene: PathBuf,
    /// Participant name in the scene.
    #[arg(long, default_value = "core")]
    name: String,
    /// Folder for the VTU output (written to OUT/vtk).
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Uniform interface pressure (Pa); overrides the scene's `load`.
    #[arg(long)]
    pressure: Option<f64>,
}

enum Failure {
    Input(ConfigError),
    Run(anyhow::Error),
}

fn solve(cli: &SolveCli) -> Result<(), Failure> {
    let cfg = core_solver::config::load(&cli.scene, &cli.name).map_err(Failure::Input)?;
    let prefix = format!("participants.{}", cli.name);
    let load = match (cli.pressure, cfg.load) {
        (Some(p), _) => LoadConfig::Pressure { value: p },
        (None, Some(l)) => l,
        (None, None) => {
            return Err(Failure::Input(ConfigError::invalid(
                &cli.scene,
                &format!("{prefix}.load"),
                "missing",
                "a load table, e.g. { kind = \"pressure\", value = 1.0e5 }, or --pressure PA",
            )))
        }
    };
    let model = core_solver::model::build(&cfg, &cli.scene, &prefix).map_err(Failure::Input)?;
    let started = std::time::Instant::now();
    let mut solver = CoreSolver::new(model).map_err(|e| Failure::Run(e.into()))?;
    let length = solver.model.mesh.coords.iter().map(|c| c[0]).fold(0.0, f64::max);
    let forces = match load {
        LoadConfig::Pressure { value } => solver.pressure_forces(|_| value),
        LoadConfig::LinearPressure { left, right } => {
            solver.pressure_forces(|x| left + (right - left) * x[0] / length.max(f64::MIN_POSITIVE))
        }
    };
    let u = solver.solve(&forces).map_err(|e| Failure::Run(e.into()))?;
    let elapsed = started.elapsed().as_secs_f64();
    let dim = solver.dim();
    let iu = solver.interface_values(&u);
    let max = iu.chunks(dim).map(|c| c.iter().map(|v| v * v).sum::<f64>().sqrt()).fold(0.0, f64::max);
    // along the opening direction (against press_direction; +y by default)
    let opening = &solver.model.interface.opening;
    let min_uy =
        iu.chunks(dim).map(|c| c.iter().zip(opening).map(|(a, b)| a * b).sum::<f64>()).fold(f64::INFINITY, f64::min);
    let mut series = VtkSeries::new(&cli.out.join("vtk"), "core");
    let tensors = nodal_tensors(&solver.model, &u);
    let path = series
        .write(0.0, core_solver::vtu::vtu_model(&solver.model.mesh, &u, &tensors))
        .map_err(|e| Failure::Run(e.into()))?;
    println!("dofs: {} ({} free)", solver.model.dofs.total(), solver.model.dofs.free_count());
    println!("assemble + factorize + solve: {elapsed:.3} s");
    println!("max_interface_displacement_m: {max:.9e}");
    println!("min_interface_displacement_y_m: {min_uy:.9e}");
    if let Some(r) = solver.last_report() {
        println!(
            "newton iterations (last load step): {}, residuals: {}",
            r.iterations,
            r.residuals.iter().map(|v| format!("{v:.3e}")).collect::<Vec<_>>().join(" ")
        );
    }
    println!("vtu: {}", path.display());
    Ok(())
}

fn main() -> ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(tracing_subscriber::EnvFilter::from_default_env())
        .with_writer(std::io::stderr)
        .init();
    if std::env::args().nth(1).as_deref() == Some("solve") {
        let cli = SolveCli::parse_from(std::env::args().skip(1));
        return match solve(&cli) {
            Ok(()) => ExitCode::SUCCESS,
            Err(Failure::Input(e)) => {
                eprintln!("error: {e}");
                ExitCode::from(2)
            }
            Err(Failure::Run(e)) => {
                eprintln!("error: {e:#}");
                ExitCode::FAILURE
            }
        };
    }
    protocol::participant_main(CoreParticipant::from_args)
}
