//! The run folder, a contract scripts rely on (DESIGN.md 4): `scene.toml`, `series.csv`,
//! `iterations.csv`, `convergence.csv`, `summary.json`, `logs/`, `vtk/`, `plots/`.
//! CSV rows are flushed every window, so a run that stops keeps every completed window.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use crate::scheme::{Recorder, WindowRecord};

pub struct RunFolder {
    pub dir: PathBuf,
    series: BufWriter<File>,
    iterations: BufWriter<File>,
    convergence: BufWriter<File>,
    series_columns: Option<Vec<String>>,
}

fn create(path: PathBuf) -> std::io::Result<BufWriter<File>> {
    Ok(BufWriter::new(File::create(path)?))
}

/// Writes `bytes` to `path` whole: a temporary name first, then a rename.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, bytes)?;
    std::fs::rename(tmp, path)
}

impl RunFolder {
    /// Creates the folder (emptying the coupler's files of an earlier run of the same name)
    /// and writes the scene of record.
    pub fn create(dir: &Path, scene_text: &str) -> std::io::Result<Self> {
        std::fs::create_dir_all(dir)?;
        for sub in ["logs", "vtk", "plots"] {
            std::fs::create_dir_all(dir.join(sub))?;
        }
        write_atomically(&dir.join("scene.toml"), scene_text.as_bytes())?;
        let _ = std::fs::remove_file(dir.join("summary.json"));
        Ok(Self {
            dir: dir.to_path_buf(),
            series: create(dir.join("series.csv"))?,
            iterations: create(dir.join("iterations.csv"))?,
            convergence: create(dir.join("convergence.csv"))?,
            series_columns: None,
        })
    }

    pub fn scene_path(&self) -> PathBuf {
        self.dir.join("scene.toml")
    }
}

impl Recorder for RunFolder {
    fn start(&mut self, measures: &[String]) -> std::io::Result<()> {
        writeln!(self.iterations, "window,time_s,total_iterations,iterations,converged,qn_columns,deleted_columns,dropped_columns")?;
        let mut header = String::from("window,iteration");
        for m in measures {
            header.push(',');
            header.push_str(m);
        }
        writeln!(self.convergence, "{header}")?;
        self.iterations.flush()?;
        self.convergence.flush()
    }

    fn iteration(&mut self, window: u64, iteration: u32, values: &[f64]) -> std::io::Result<()> {
        write!(self.convergence, "{},{}", window + 1, iteration)?;
        for v in values {
            write!(self.convergence, ",{v:.6e}")?;
        }
        writeln!(self.convergence)
    }

    fn window(&mut self, r: &WindowRecord) -> std::io::Result<()> {
        let end = r.window.end();
        writeln!(
            self.iterations,
            "{},{end:.9},{},{},{},{},{},{}",
            r.window.index + 1,
            r.total_iterations,
            r.iterations,
            u8::from(r.converged),
            r.stats.columns,
            r.stats.deleted,
            r.stats.dropped
        )?;
        let columns = self.series_columns.get_or_insert_with(|| r.metrics.iter().map(|(k, _)| k.clone()).collect());
        if r.window.index == 0 {
            let mut header = String::from("time_s,iterations");
            for c in columns.iter() {
                header.push(',');
                header.push_str(c);
            }
            writeln!(self.series, "{header}")?;
        }
        write!(self.series, "{end:.9},{}", r.iterations)?;
        for c in columns.iter() {
            match r.metrics.iter().find(|(k, _)| k == c) {
                Some((_, v)) => write!(self.series, ",{v:e}")?,
                None => write!(self.series, ",")?,
            }
        }
        writeln!(self.series)?;
        self.series.flush()?;
        self.iterations.flush()?;
        self.convergence.flush()
    }
}
