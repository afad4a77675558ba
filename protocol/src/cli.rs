//! The command line every participant program accepts when the coupler launches it.

use std::path::PathBuf;

/// Arguments the coupler passes to each participant it starts. Solver binaries flatten this
/// into their own clap parser (`#[command(flatten)]`).
#[derive(Debug, Clone, clap::Args)]
pub struct ParticipantArgs {
    /// The (resolved) scene file; the participant reads `[participants.<name>]` from it.
    #[arg(long)]
    pub scene: PathBuf,
    /// This participant's name in the scene.
    #[arg(long)]
    pub name: String,
    /// Run id: service names carry it so that runs at the same time never see each other.
    #[arg(long)]
    pub run_id: String,
    /// Run folder to write outputs (VTU, ...) into.
    #[arg(long)]
    pub out: PathBuf,
    /// Folder that relative file names in the scene are relative to (the original scene's
    /// folder; the scene passed in `--scene` may be a resolved copy elsewhere).
    #[arg(long)]
    pub base_dir: Option<PathBuf>,
    /// Only load and validate the scene section, then exit (0, or 2 with the error).
    #[arg(long)]
    pub check: bool,
}

impl ParticipantArgs {
    /// Where relative file names of the scene point: `--base-dir`, else the scene's folder.
    pub fn files_dir(&self) -> PathBuf {
        self.base_dir.clone().or_else(|| self.scene.parent().map(PathBuf::from)).unwrap_or_else(|| PathBuf::from("."))
    }

    /// The arguments as a command line, the way the coupler passes them.
    pub fn to_args(&self) -> Vec<String> {
        let mut args = vec![
            "--scene".into(),
            self.scene.display().to_string(),
            "--name".into(),
            self.name.clone(),
            "--run-id".into(),
            self.run_id.clone(),
            "--out".into(),
            self.out.display().to_string(),
        ];
        if let Some(dir) = &self.base_dir {
            args.push("--base-dir".into());
            args.push(dir.display().to_string());
        }
        if self.check {
            args.push("--check".into());
        }
        args
    }
}
