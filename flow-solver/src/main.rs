//! `flow-solver`: the coupling participant (launched by the coupler with --scene, --name,
//! --run-id, --out), or `flow-solver run --scene FILE [--name flow] [--out DIR]` to run a scene
//! alone (rigid or prescribed interface) and write its per-window CSV.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;
use flow_solver::participant::FlowParticipant;
use flow_solver::standalone;

/// Runs a scene with the flow solver alone.
#[derive(Parser)]
#[command(name = "flow-solver run")]
struct RunCli {
    /// Scene file (TOML).
    #[arg(long)]
    scene: PathBuf,
    /// Participant name in the scene ([participants.NAME]).
    #[arg(long, default_value = "flow")]
    name: String,
    /// Output folder (default runs/<run.name>-flow).
    #[arg(long)]
    out: Option<PathBuf>,
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().collect();
    if args.get(1).map(String::as_str) != Some("run") {
        return protocol::participant_main(FlowParticipant::from_args);
    }
    let cli = RunCli::parse_from(std::iter::once("flow-solver run".to_string()).chain(args.into_iter().skip(2)));
    let out = cli.out.unwrap_or_else(|| PathBuf::from("runs").join(format!("{}-flow", run_name(&cli.scene))));
    let started = std::time::Instant::now();
    match standalone::run_scene(&cli.scene, &cli.name, &out) {
        Ok(summary) => {
            println!("wall_time_s = {:.3}", started.elapsed().as_secs_f64());
            for (k, v) in summary {
                println!("{k} = {v}");
            }
            println!("outputs in {}", out.display());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            eprintln!("outputs so far in {}", out.display());
            ExitCode::from(e.exit_code())
        }
    }
}

fn run_name(scene: &std::path::Path) -> String {
    protocol::config::read_table(scene)
        .ok()
        .and_then(|t| t.get("run")?.get("name")?.as_str().map(String::from))
        .unwrap_or_else(|| "run".into())
}
