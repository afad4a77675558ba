//! The participant-side message loop.

use std::process::ExitCode;

use crate::cli::ParticipantArgs;
use crate::config::ConfigError;
use crate::participant::Participant;

/// Why the serve loop ended other than by the coupler's "finish".
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    #[error("transport: {0}")]
    Transport(String),
    #[error("coupler is gone: {0}")]
    CouplerGone(String),
    #[error(transparent)]
    Participant(#[from] crate::participant::ParticipantError),
}

/// Runs `participant` under the coupler's control until the coupler says the run is over.
pub fn serve<P: Participant>(participant: &mut P, args: &ParticipantArgs) -> Result<(), ServeError> {
    let _ = (participant, args);
    Err(ServeError::Transport("not implemented yet".into()))
}

/// The whole `main` of a participant program: parse [`ParticipantArgs`], build the participant
/// from its scene section (a [`ConfigError`] exits with code 2), serve it, map errors to exit codes.
pub fn participant_main<P, F>(build: F) -> ExitCode
where
    P: Participant,
    F: FnOnce(&ParticipantArgs) -> Result<P, ConfigError>,
{
    use clap::Parser;
    #[derive(clap::Parser)]
    struct Cli {
        #[command(flatten)]
        args: ParticipantArgs,
    }
    let cli = Cli::parse();
    let mut participant = match build(&cli.args) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    match serve(&mut participant, &cli.args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: participant '{}': {e}", cli.args.name);
            ExitCode::FAILURE
        }
    }
}
