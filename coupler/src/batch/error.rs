//! Why a batch did not run or could not write its results, and what it exits with.

use std::path::PathBuf;

use protocol::config::ConfigError;

use crate::runner::RunError;

/// Why a sweep or study did not run or could not write its results.
#[derive(Debug, thiserror::Error)]
pub enum VariantError {
    /// The sweep or study file is wrong (exit code 2).
    #[error("{0}")]
    Config(#[from] ConfigError),
    /// A derived scene is wrong: the file and entry that derive it, and the scene's own error.
    #[error("{file}: {entry} '{label}': {source}")]
    Derived { file: PathBuf, entry: String, label: String, source: Box<RunError> },
    /// A member's run could not be started, or the results could not be written (exit code 1).
    #[error("{0}")]
    Io(String),
    /// Slurm cannot take or track the members (exit code 2 for what the user must fix).
    #[error("{0}")]
    Slurm(#[from] SlurmError),
}

impl VariantError {
    pub fn exit_code(&self) -> u8 {
        match self {
            VariantError::Config(_) => 2,
            VariantError::Derived { source, .. } => source.exit_code(),
            VariantError::Io(_) => 1,
            VariantError::Slurm(e) => e.exit_code(),
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum SlurmError {
    /// A client command is not installed.
    #[error("--executor slurm: cannot run `{program}`: not found on PATH ({path}); install Slurm's client commands (Debian: slurm-client), or run with --executor local")]
    Missing { program: String, path: String },
    /// The controller does not answer.
    #[error("--executor slurm: the Slurm controller does not answer: `{command}` {what}; is slurmctld running, and does SLURM_CONF ({conf}) name this cluster?")]
    Controller { command: String, what: String, conf: String },
    /// A partition the cluster does not have.
    #[error("{origin} = '{partition}': not a partition of this cluster (sinfo lists: {known})")]
    UnknownPartition { origin: String, partition: String, known: String },
    /// sbatch refused the job (a bad time limit, account, argument ...).
    #[error("--executor slurm: sbatch refused the job: `{command}` said: {said}")]
    Refused { command: String, said: String },
    /// The record of a batch, a script or a command's output could not be written or read.
    #[error("{0}")]
    Io(String),
}

impl SlurmError {
    pub fn exit_code(&self) -> u8 {
        match self {
            SlurmError::Io(_) => 1,
            _ => 2,
        }
    }
}
