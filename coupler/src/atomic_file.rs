//! Files written whole or not at all.

use std::path::Path;

/// Writes `bytes` to `path` whole: a temporary name first, then a rename.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, bytes)?;
    std::fs::rename(tmp, path)
}
