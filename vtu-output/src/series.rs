//! A time series of VTU files and the PVD collection that lists them.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use vtkio::model::Vtk;

use crate::atomic::{write_atomic, OutputError};
use crate::grid::write_vtu;

/// The files `<folder>/<stem>_NNNN.vtu`, listed with their times in `<folder>/<stem>.pvd`.
#[derive(Debug, Clone)]
pub struct VtkSeries {
    folder: PathBuf,
    stem: String,
    entries: Vec<(f64, String)>,
}

impl VtkSeries {
    pub fn new(folder: &Path, stem: &str) -> Self {
        VtkSeries { folder: folder.to_path_buf(), stem: stem.to_string(), entries: Vec::new() }
    }

    /// The collection file, `<folder>/<stem>.pvd`.
    pub fn collection_path(&self) -> PathBuf {
        self.folder.join(format!("{}.pvd", self.stem))
    }

    /// (time, file) of every snapshot written so far, for a restart.
    pub fn entries(&self) -> &[(f64, String)] {
        &self.entries
    }

    pub fn len(&self) -> usize {
        self.entries.len()
    }

    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// Goes on after the snapshots `entries` of an earlier part of the run (restart).
    pub fn resume_after(&mut self, entries: Vec<(f64, String)>) {
        self.entries = entries;
    }

    /// Writes `model` as the snapshot of `time` and rewrites the collection; returns the
    /// snapshot's path. On an error (a full disk) the series is as before: the snapshot is not
    /// listed, neither it nor a temporary file is left, and the error names the file.
    pub fn write(&mut self, time: f64, model: Vtk) -> Result<PathBuf, OutputError> {
        std::fs::create_dir_all(&self.folder)
            .map_err(|e| OutputError { path: self.folder.clone(), reason: e.to_string() })?;
        let file = format!("{}_{:04}.vtu", self.stem, self.entries.len());
        let path = self.folder.join(&file);
        write_vtu(&path, model)?;
        let mut pvd =
            String::from("<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n<Collection>\n");
        for (t, f) in self.entries.iter().map(|(t, f)| (*t, f.as_str())).chain([(time, file.as_str())]) {
            let _ = writeln!(pvd, "<DataSet timestep=\"{t:e}\" group=\"\" part=\"0\" file=\"{f}\"/>");
        }
        pvd.push_str("</Collection>\n</VTKFile>\n");
        if let Err(e) = write_atomic(&self.collection_path(), |out| out.write_all(pvd.as_bytes())) {
            // a snapshot no collection lists is not part of the series
            let _ = std::fs::remove_file(&path);
            return Err(e);
        }
        self.entries.push((time, file));
        Ok(path)
    }
}
