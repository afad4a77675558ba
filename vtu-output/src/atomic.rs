//! Files written whole or not at all.

use std::path::{Path, PathBuf};

/// Why an output file was not written.
#[derive(Debug, thiserror::Error)]
#[error("{path}: {reason} (its temporary file was removed)")]
pub struct OutputError {
    pub path: PathBuf,
    pub reason: String,
}

/// The temporary name of `path`: `path.tmp` in the same folder (the rename stays on one file
/// system).
pub fn temporary_path(path: &Path) -> PathBuf {
    let mut name = path.as_os_str().to_owned();
    name.push(".tmp");
    PathBuf::from(name)
}

/// Writes what `write` produces to `path` through its [`temporary_path`], synced before the
/// rename; on any error the temporary file is removed and the error names `path`.
pub fn write_atomic(
    path: &Path,
    write: impl FnOnce(&mut dyn std::io::Write) -> std::io::Result<()>,
) -> Result<(), OutputError> {
    let tmp = temporary_path(path);
    let result = (|| {
        let file = std::fs::File::create(&tmp)?;
        let mut out = std::io::BufWriter::new(file);
        write(&mut out)?;
        let file = out.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    result.map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        OutputError { path: path.to_path_buf(), reason: e.to_string() }
    })
}
