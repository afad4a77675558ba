//! Files written whole or not at all, the one way the workspace writes a file that someone may
//! read while it is being written (a run's summary, VTU and PVD files, checkpoints, snapshots,
//! rendezvous files): what is written goes to [`temporary_path`] beside the file, is synced, and
//! is renamed over the file, so a reader sees the old file or the new one, never a part. On any
//! error the temporary file is removed and the file is left as it was; callers name the file
//! in their errors.

use std::io::Write;
use std::path::{Path, PathBuf};

/// The temporary name of `path`: `<path>.tmp` in the same folder, so that the rename stays on
/// one file system. The name is fixed (no process id or random part): a writer killed midway
/// leaves one file that the next write of the same file replaces, and tests can put a full
/// disk in its place before the writer starts (tests/tests/system_full_disk.rs). Every file
/// has one writer at a time in this workspace.
pub fn temporary_path(path: &Path) -> PathBuf {
    let mut name = path.as_os_str().to_owned();
    name.push(".tmp");
    PathBuf::from(name)
}

/// Writes what `write` produces to `path` whole (see the crate's comment), buffered.
pub fn write_with(path: &Path, write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>) -> std::io::Result<()> {
    let tmp = temporary_path(path);
    let result = (|| {
        let mut out = std::io::BufWriter::new(std::fs::File::create(&tmp)?);
        write(&mut out)?;
        let file = out.into_inner().map_err(std::io::IntoInnerError::into_error)?;
        // the data before the name: a crash of the machine after the rename finds the data
        file.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Writes `bytes` to `path` whole (see the crate's comment).
pub fn write(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    write_with(path, |out| out.write_all(bytes))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A folder of its own per test under the system's temporary folder.
    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("atomic-file-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("scratch folder");
        dir
    }

    #[test]
    fn a_file_is_replaced_whole_and_no_temporary_stays() {
        let dir = scratch("replace");
        let path = dir.join("summary.json");
        write(&path, b"old").expect("first write");
        write(&path, b"new and longer").expect("second write");
        assert_eq!(std::fs::read(&path).expect("read"), b"new and longer");
        let names: Vec<_> = std::fs::read_dir(&dir).expect("list").map(|e| e.expect("entry").file_name()).collect();
        assert_eq!(names, ["summary.json"]);
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn a_failed_write_keeps_the_old_file_and_removes_the_temporary() {
        let dir = scratch("fail");
        let path = dir.join("flow.pvd");
        write(&path, b"old").expect("first write");
        let err = write_with(&path, |out| {
            out.write_all(b"half")?;
            Err(std::io::Error::other("the writer failed"))
        })
        .expect_err("the writer's error");
        assert_eq!(err.to_string(), "the writer failed");
        assert_eq!(std::fs::read(&path).expect("read"), b"old");
        assert!(std::fs::symlink_metadata(temporary_path(&path)).is_err(), "temporary file left behind");
        std::fs::remove_dir_all(&dir).ok();
    }

    /// A full disk: the temporary file is a link to /dev/full, whose writes fail with ENOSPC.
    #[test]
    fn a_full_disk_is_an_error_and_leaves_nothing() {
        let dir = scratch("full");
        let path = dir.join("coupler.state");
        std::os::unix::fs::symlink("/dev/full", temporary_path(&path)).expect("link");
        let err = write(&path, &[0u8; 1 << 16]).expect_err("no space");
        assert_eq!(err.raw_os_error(), Some(28), "{err}"); // ENOSPC
        assert!(std::fs::symlink_metadata(temporary_path(&path)).is_err(), "temporary link left behind");
        assert!(!path.exists());
        std::fs::remove_dir_all(&dir).ok();
    }
}
