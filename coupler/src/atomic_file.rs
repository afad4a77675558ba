//! Files written whole or not at all.

use std::path::Path;

/// Writes `bytes` to `path` whole: a temporary name first, then a rename. On a failure (a full
/// disk) the temporary file is removed; callers name the file in their errors.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let tmp = path.with_extension("tmp");
    let result = std::fs::write(&tmp, bytes).and_then(|()| std::fs::rename(&tmp, path));
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}
