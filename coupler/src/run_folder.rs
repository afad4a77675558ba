//! The run folder, a contract scripts rely on (DESIGN.md 4): `scene.toml`, `series.csv`,
//! `iterations.csv`, `convergence.csv`, `summary.json`, `results.pvd`, `logs/`, `vtk/`, `plots/`.
//! CSV rows are flushed every window, so a run that stops keeps every completed window.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use crate::collection::Collection;
use crate::observer::{LogFile, LogPosition, Observer, ObserverError, RunAccess, RunEvent, WindowRecord};

pub struct RunFolder {
    pub dir: PathBuf,
    series: BufWriter<File>,
    iterations: BufWriter<File>,
    convergence: BufWriter<File>,
    series_columns: Option<Vec<String>>,
    rows: [u64; 3],
    /// `results.pvd`: the participants' VTU series in one collection.
    collection: Collection,
}

/// The three logs in the order of [`LogPosition::files`].
const LOGS: [&str; 3] = ["series.csv", "iterations.csv", "convergence.csv"];

fn create(path: PathBuf) -> std::io::Result<BufWriter<File>> {
    Ok(BufWriter::new(File::create(path)?))
}

/// Cuts `path` back to `bytes` and opens it for appending; an error if it is shorter.
fn reopen_at(path: &Path, bytes: u64) -> std::io::Result<BufWriter<File>> {
    let file = std::fs::OpenOptions::new().write(true).open(path).map_err(|e| with_path(path, e))?;
    let len = file.metadata()?.len();
    if len < bytes {
        return Err(std::io::Error::other(format!(
            "{} has {len} bytes, the checkpoint was taken at {bytes}: the log was cut or replaced since",
            path.display()
        )));
    }
    file.set_len(bytes)?;
    drop(file);
    let file = std::fs::OpenOptions::new().append(true).open(path).map_err(|e| with_path(path, e))?;
    Ok(BufWriter::new(file))
}

fn with_path(path: &Path, e: std::io::Error) -> std::io::Error {
    std::io::Error::new(e.kind(), format!("{}: {e}", path.display()))
}

impl RunFolder {
    /// Creates the folder (emptying the coupler's files of an earlier run of the same name)
    /// and writes the scene of record.
    pub fn create(dir: &Path, scene_text: &str) -> std::io::Result<Self> {
        std::fs::create_dir_all(dir)?;
        for sub in ["logs", "vtk", "plots"] {
            std::fs::create_dir_all(dir.join(sub))?;
        }
        atomic_file::write(&dir.join("scene.toml"), scene_text.as_bytes())?;
        let _ = std::fs::remove_file(dir.join("summary.json"));
        Ok(Self {
            dir: dir.to_path_buf(),
            series: create(dir.join("series.csv"))?,
            iterations: create(dir.join("iterations.csv"))?,
            convergence: create(dir.join("convergence.csv"))?,
            series_columns: None,
            rows: [0; 3],
            collection: Collection::new(dir),
        })
    }

    /// Opens the logs of an earlier run in `dir` to go on at `position` (resumed run): every
    /// log is cut back to where the checkpoint was taken. `scene_text`, if given, replaces the
    /// scene of record (a resume that changed `run.end_time`).
    pub fn resume(dir: &Path, position: &LogPosition, scene_text: Option<&str>) -> std::io::Result<Self> {
        let [series, iterations, convergence] = position.files;
        let folder = Self {
            dir: dir.to_path_buf(),
            series: reopen_at(&dir.join(LOGS[0]), series.bytes)?,
            iterations: reopen_at(&dir.join(LOGS[1]), iterations.bytes)?,
            convergence: reopen_at(&dir.join(LOGS[2]), convergence.bytes)?,
            series_columns: position.series_columns.clone(),
            rows: [series.rows, iterations.rows, convergence.rows],
            collection: Collection::new(dir),
        };
        if let Some(text) = scene_text {
            atomic_file::write(&dir.join("scene.toml"), text.as_bytes())?;
        }
        let _ = std::fs::remove_file(dir.join("summary.json"));
        Ok(folder)
    }

    pub fn scene_path(&self) -> PathBuf {
        self.dir.join("scene.toml")
    }

    /// Rewrites `results.pvd` if a participant's VTU series changed (at the end of a run,
    /// after the participants wrote their last snapshots).
    pub fn refresh_collection(&mut self) -> std::io::Result<bool> {
        self.collection.refresh()
    }
}

impl Observer for RunFolder {
    fn observe(&mut self, event: &RunEvent<'_>, _: &mut RunAccess<'_, '_, '_>) -> Result<(), ObserverError> {
        match *event {
            // a resumed run's logs have their headers
            RunEvent::Started { measures, resumed: false } => self.start(measures)?,
            RunEvent::Iterated { window, measures, .. } => self.iteration(window.index, window.iteration, measures)?,
            RunEvent::Accepted(record) => self.window(record)?,
            RunEvent::Finished(_) => self.flush()?,
            RunEvent::Started { .. } | RunEvent::WindowStarted(_) => {}
        }
        Ok(())
    }

    fn log_position(&mut self) -> std::io::Result<Option<LogPosition>> {
        let mut files = [LogFile::default(); 3];
        for (k, writer) in [&mut self.series, &mut self.iterations, &mut self.convergence].into_iter().enumerate() {
            writer.flush()?;
            files[k] = LogFile { bytes: writer.get_ref().metadata()?.len(), rows: self.rows[k] };
        }
        Ok(Some(LogPosition { files, series_columns: self.series_columns.clone() }))
    }
}

impl RunFolder {
    /// The headers of iterations.csv and convergence.csv (a fresh run).
    fn start(&mut self, measures: &[String]) -> std::io::Result<()> {
        writeln!(
            self.iterations,
            "window,time_s,total_iterations,iterations,converged,qn_columns,deleted_columns,dropped_columns"
        )?;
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
        self.rows[2] += 1;
        write!(self.convergence, "{},{}", window + 1, iteration)?;
        for v in values {
            write!(self.convergence, ",{v:.6e}")?;
        }
        writeln!(self.convergence)
    }

    /// The window's rows of series.csv and iterations.csv; every log is flushed, so a run that
    /// stops keeps every completed window.
    fn window(&mut self, r: &WindowRecord) -> std::io::Result<()> {
        self.rows[0] += 1;
        self.rows[1] += 1;
        let end = r.window.end();
        writeln!(
            self.iterations,
            "{},{end:.9},{},{},{},{},{},{}",
            r.window.index + 1,
            r.total_iterations,
            r.iterations,
            u8::from(r.outcome.converged()),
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
        self.flush()
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.series.flush()?;
        self.iterations.flush()?;
        self.convergence.flush()?;
        // a participant writes the snapshot of an accepted window after this record: the
        // collection lists it at a later window's look (or at the end)
        self.collection.refresh_due().map(|_| ())
    }
}
