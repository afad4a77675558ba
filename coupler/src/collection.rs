//! `results.pvd` in the run folder: one ParaView collection of every participant's VTU series.
//! Each participant writes its own `vtk/NAME.pvd`; this file lists all of them per output time,
//! one `part` per participant (ParaView opens it as a multiblock with a block per
//! participant), so both participants' fields open together. It is rewritten, whole or not at
//! all, whenever a participant's collection changed (checked as windows complete, at most once
//! per [`RECHECK`] of wall time) and once at the end of the run.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant, SystemTime};

use quick_xml::events::Event;
use quick_xml::{Reader, XmlVersion};

/// The file name in the run folder.
pub const FILE: &str = "results.pvd";

/// Least wall time between two looks at the participants' collections while windows complete:
/// a look lists and stats `vtk/`, which cost a fifth of the coupler's CPU time on the 2D
/// reference when done after each of its 1550 windows (perf, 2026-12-17); the end of the run
/// always looks.
pub const RECHECK: Duration = Duration::from_secs(1);

/// One snapshot of one participant's series.
#[derive(Debug, Clone, PartialEq)]
pub struct DataSet {
    pub time: f64,
    /// Relative to the run folder, e.g. `vtk/flow_0003.vtu`.
    pub file: String,
}

/// Why a participant's collection could not be read.
#[derive(Debug, thiserror::Error)]
#[error("{path}: {reason}")]
pub struct ReadError {
    pub path: PathBuf,
    pub reason: String,
}

/// The `<DataSet>` entries of a PVD file, in file order: `timestep` and `file` of each.
pub fn read_pvd(path: &Path) -> Result<Vec<(f64, String)>, ReadError> {
    let bad = |reason: String| ReadError { path: path.to_path_buf(), reason };
    let text = std::fs::read_to_string(path).map_err(|e| bad(e.to_string()))?;
    let mut reader = Reader::from_str(&text);
    let mut sets = Vec::new();
    loop {
        match reader.read_event().map_err(|e| bad(format!("not XML: {e}")))? {
            Event::Empty(e) | Event::Start(e) if e.name().as_ref() == "DataSet" => {
                let (mut time, mut file) = (None, None);
                for a in e.attributes() {
                    let a = a.map_err(|e| bad(format!("in <DataSet>: {e}")))?;
                    let value = a
                        .normalized_value(XmlVersion::Implicit1_0)
                        .map_err(|e| bad(format!("in <DataSet>: {e}")))?
                        .into_owned();
                    match a.key.as_ref() {
                        "timestep" => time = Some(value),
                        "file" => file = Some(value),
                        _ => {}
                    }
                }
                let (Some(time), Some(file)) = (time, file) else {
                    return Err(bad("a <DataSet> without timestep or file".into()));
                };
                let t = time.parse::<f64>().map_err(|_| bad(format!("timestep \"{time}\" is not a number")))?;
                sets.push((t, file));
            }
            Event::Eof => break,
            _ => {}
        }
    }
    Ok(sets)
}

/// The participants' collections in `vtk/` of the run folder and when each last changed.
#[derive(Debug)]
pub struct Collection {
    dir: PathBuf,
    seen: Vec<(PathBuf, u64, Option<SystemTime>)>,
    /// When [`Collection::refresh_due`] last looked.
    looked: Option<Instant>,
}

impl Collection {
    pub fn new(dir: &Path) -> Self {
        Collection { dir: dir.to_path_buf(), seen: Vec::new(), looked: None }
    }

    /// [`Collection::refresh`] if [`RECHECK`] has passed since the last look (or there was
    /// none); false if it did not look or nothing changed.
    pub fn refresh_due(&mut self) -> std::io::Result<bool> {
        if self.looked.is_some_and(|t| t.elapsed() < RECHECK) {
            return Ok(false);
        }
        self.looked = Some(Instant::now());
        self.refresh()
    }

    /// The participants' `vtk/*.pvd`, by name, with their sizes and modification times.
    fn sources(&self) -> Vec<(PathBuf, u64, Option<SystemTime>)> {
        let Ok(entries) = std::fs::read_dir(self.dir.join("vtk")) else { return Vec::new() };
        let mut found: Vec<_> = entries
            .filter_map(Result::ok)
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|x| x == "pvd"))
            .filter_map(|p| std::fs::metadata(&p).ok().map(|m| (p, m.len(), m.modified().ok())))
            .collect();
        found.sort_by(|a, b| a.0.cmp(&b.0));
        found
    }

    /// Rewrites `results.pvd` if a participant's collection appeared or changed since the last
    /// call; true if it was written.
    pub fn refresh(&mut self) -> std::io::Result<bool> {
        let sources = self.sources();
        if sources == self.seen {
            return Ok(false);
        }
        let mut parts = Vec::with_capacity(sources.len());
        for (path, _, _) in &sources {
            let name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
            let sets =
                read_pvd(path).map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidData, e.to_string()))?;
            let sets = sets.into_iter().map(|(time, file)| DataSet { time, file: format!("vtk/{file}") }).collect();
            parts.push((name, sets));
        }
        let path = self.dir.join(FILE);
        atomic_file::write(&path, render(&parts).as_bytes())
            .map_err(|e| std::io::Error::new(e.kind(), format!("{}: {e}", path.display())))?;
        self.seen = sources;
        Ok(true)
    }
}

/// The collection of `parts` (participant name, its snapshots): every snapshot with its
/// participant's index as `part` (and its name), ordered by time, then part.
pub fn render(parts: &[(String, Vec<DataSet>)]) -> String {
    let mut rows: Vec<(f64, usize, &str, &str)> = parts
        .iter()
        .enumerate()
        .flat_map(|(k, (name, sets))| sets.iter().map(move |s| (s.time, k, name.as_str(), s.file.as_str())))
        .collect();
    rows.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let mut out =
        String::from("<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n<Collection>\n");
    for (t, part, name, file) in rows {
        let _ =
            writeln!(out, "<DataSet timestep=\"{t:e}\" group=\"\" part=\"{part}\" name=\"{name}\" file=\"{file}\"/>");
    }
    out.push_str("</Collection>\n</VTKFile>\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two participants' series in one collection: every snapshot once, its own part, the
    /// file relative to the run folder, and parsed back by the same reader.
    #[test]
    fn both_series_are_listed_per_time_and_read_back() {
        let dir = std::env::temp_dir().join(format!("collection-test-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(dir.join("vtk")).unwrap();
        let pvd = |sets: &[(&str, &str)]| {
            let mut s = String::from("<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\"><Collection>\n");
            for (t, f) in sets {
                s.push_str(&format!("<DataSet timestep=\"{t}\" part=\"0\" file=\"{f}\"/>\n"));
            }
            s + "</Collection></VTKFile>\n"
        };
        std::fs::write(dir.join("vtk/flow.pvd"), pvd(&[("0", "flow_0000.vtu"), ("0.5", "flow_0001.vtu")])).unwrap();
        std::fs::write(dir.join("vtk/core.pvd"), pvd(&[("0e0", "core_0000.vtu"), ("5e-1", "core_0001.vtu")])).unwrap();
        let mut c = Collection::new(&dir);
        assert!(c.refresh().unwrap());
        assert!(!c.refresh().unwrap(), "nothing changed: not rewritten");
        assert!(!c.refresh_due().unwrap(), "nothing changed: not rewritten");
        std::fs::write(dir.join("vtk/solid.pvd"), pvd(&[("0", "solid_0000.vtu")])).unwrap();
        assert!(!c.refresh_due().unwrap(), "looked less than RECHECK ago: not rewritten");
        assert!(c.refresh().unwrap(), "a new collection: rewritten");
        std::fs::remove_file(dir.join("vtk/solid.pvd")).unwrap();
        assert!(c.refresh().unwrap());
        let sets = read_pvd(&dir.join(FILE)).unwrap();
        let expected = [
            (0.0, "vtk/core_0000.vtu"),
            (0.0, "vtk/flow_0000.vtu"),
            (0.5, "vtk/core_0001.vtu"),
            (0.5, "vtk/flow_0001.vtu"),
        ];
        assert_eq!(sets, expected.map(|(t, f)| (t, f.to_string())).to_vec());
        let text = std::fs::read_to_string(dir.join(FILE)).unwrap();
        assert_eq!(text.matches("part=\"0\" name=\"core\"").count(), 2, "{text}");
        assert_eq!(text.matches("part=\"1\" name=\"flow\"").count(), 2, "{text}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_broken_collection_names_its_file() {
        let dir = std::env::temp_dir().join(format!("collection-broken-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("x.pvd");
        std::fs::write(&path, "<VTKFile><Collection><DataSet timestep=\"soon\" file=\"a.vtu\"/>").unwrap();
        let e = read_pvd(&path).unwrap_err();
        assert!(e.to_string().contains("x.pvd") && e.to_string().contains("soon"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
