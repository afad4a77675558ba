//! The output files go through the workspace's one atomic writer (the atomic-file crate); this
//! module names the file in the error.

use std::path::{Path, PathBuf};

pub use atomic_file::temporary_path;

/// Why an output file was not written.
#[derive(Debug, thiserror::Error)]
#[error("{path}: {reason} (its temporary file was removed)")]
pub struct OutputError {
    pub path: PathBuf,
    pub reason: String,
}

/// Writes what `write` produces to `path` whole ([`atomic_file::write_with`]); the error names
/// `path`.
pub fn write_atomic(
    path: &Path,
    write: impl FnOnce(&mut dyn std::io::Write) -> std::io::Result<()>,
) -> Result<(), OutputError> {
    atomic_file::write_with(path, write).map_err(|e| OutputError { path: path.to_path_buf(), reason: e.to_string() })
}
