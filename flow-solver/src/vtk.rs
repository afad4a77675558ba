//! VTU snapshots (ASCII XML unstructured grid) and the PVD collection that indexes them. Files
//! are written under a temporary name and renamed, so a reader never sees half a file.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::error::FlowError;
use crate::solver::FlowSolver;

/// The snapshots written so far, `DIR/NAME_0000.vtu` ... and `DIR/NAME.pvd`.
#[derive(Debug, Clone)]
pub struct VtkSeries {
    dir: PathBuf,
    name: String,
    entries: Vec<(f64, String)>,
}

impl VtkSeries {
    pub fn new(dir: &Path, name: &str) -> VtkSeries {
        VtkSeries { dir: dir.to_path_buf(), name: name.to_string(), entries: Vec::new() }
    }

    pub fn len(&self) -> usize {
        self.entries.len()
    }
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// (time, file) of every snapshot written so far, for a restart.
    pub fn entries(&self) -> &[(f64, String)] {
        &self.entries
    }

    /// Goes on after the snapshots `entries` of an earlier part of the run (restart).
    pub fn resume_after(&mut self, entries: Vec<(f64, String)>) {
        self.entries = entries;
    }

    /// The collection file, `DIR/NAME.pvd`.
    pub fn collection_path(&self) -> PathBuf {
        self.dir.join(format!("{}.pvd", self.name))
    }

    /// Writes a snapshot of `solver` and rewrites the PVD. On an error (a full disk) the
    /// series is as before: the snapshot is not listed, and neither it nor a temporary file is
    /// left behind; the error names the file.
    pub fn write(&mut self, solver: &FlowSolver) -> Result<(), FlowError> {
        std::fs::create_dir_all(&self.dir).map_err(|e| io_error(&self.dir, e))?;
        let file = format!("{}_{:04}.vtu", self.name, self.entries.len());
        let path = self.dir.join(&file);
        write_atomically(&path, &vtu(solver))?;
        let time = solver.state().time;
        let mut pvd =
            String::from("<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n<Collection>\n");
        for (t, f) in self.entries.iter().map(|(t, f)| (*t, f.as_str())).chain([(time, file.as_str())]) {
            let _ = writeln!(pvd, "<DataSet timestep=\"{t}\" part=\"0\" file=\"{f}\"/>");
        }
        pvd.push_str("</Collection>\n</VTKFile>\n");
        if let Err(e) = write_atomically(&self.collection_path(), &pvd) {
            // a snapshot no collection lists is not part of the series
            let _ = std::fs::remove_file(&path);
            return Err(e);
        }
        self.entries.push((time, file));
        Ok(())
    }
}

fn io_error(path: &Path, e: std::io::Error) -> FlowError {
    FlowError::Output(format!("{}: {e}", path.display()))
}

/// `text` to `path` through `path.tmp`; on a failure the temporary file is removed.
fn write_atomically(path: &Path, text: &str) -> Result<(), FlowError> {
    let tmp = path.with_extension("tmp");
    if let Err(e) = std::fs::write(&tmp, text) {
        let _ = std::fs::remove_file(&tmp);
        return Err(FlowError::Output(format!("{}: {e} (its temporary file was removed)", path.display())));
    }
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        io_error(path, e)
    })
}

fn vtu(solver: &FlowSolver) -> String {
    let topo = solver.topology();
    let st = solver.state();
    let g = &st.geometry;
    let nc = topo.cell_count();
    let mut s = String::new();
    let _ = writeln!(
        s,
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"0.1\" byte_order=\"LittleEndian\">"
    );
    let _ = writeln!(s, "<UnstructuredGrid>\n<Piece NumberOfPoints=\"{}\" NumberOfCells=\"{nc}\">", g.nodes.len());
    s.push_str("<Points>\n<DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">\n");
    for p in &g.nodes {
        let _ = writeln!(s, "{:e} {:e} {:e}", p[0], p[1], p[2]);
    }
    s.push_str("</DataArray>\n</Points>\n<Cells>\n<DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">\n");
    let mut offsets = Vec::with_capacity(nc);
    let mut total = 0;
    let mut types = Vec::with_capacity(nc);
    for c in 0..nc {
        let mut nodes = topo.cell_nodes(c);
        // VTK: quad 9, hexahedron 12, wedge 13 (whose first triangle faces away from the second)
        types.push(match nodes.len() {
            4 => "9",
            6 => {
                nodes.swap(1, 2);
                nodes.swap(4, 5);
                "13"
            }
            _ => "12",
        });
        total += nodes.len();
        offsets.push(total);
        let line: Vec<String> = nodes.iter().map(|n| n.to_string()).collect();
        let _ = writeln!(s, "{}", line.join(" "));
    }
    s.push_str("</DataArray>\n<DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n");
    let _ = writeln!(s, "{}", offsets.iter().map(|o| o.to_string()).collect::<Vec<_>>().join(" "));
    s.push_str("</DataArray>\n<DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">\n");
    let _ = writeln!(s, "{}", types.join(" "));
    s.push_str("</DataArray>\n</Cells>\n<CellData Scalars=\"pressure\">\n");
    let fvf = solver.fvf();
    scalar(&mut s, "pressure", &st.pressure);
    scalar(&mut s, "saturation", &solver.saturation());
    scalar(&mut s, "fvf", &fvf);
    scalar(&mut s, "porosity", &fvf.iter().map(|f| 1.0 - f).collect::<Vec<_>>());
    scalar(&mut s, "permeability", &st.permeability);
    scalar(&mut s, "fill_time", &st.fill_time);
    scalar(&mut s, "trapped", &solver.trapped());
    s.push_str("<DataArray type=\"Float64\" Name=\"velocity\" NumberOfComponents=\"3\" format=\"ascii\">\n");
    for v in &st.velocity {
        let _ = writeln!(s, "{:e} {:e} {:e}", v[0], v[1], v[2]);
    }
    s.push_str("</DataArray>\n</CellData>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n");
    s
}

fn scalar(s: &mut String, name: &str, values: &[f64]) {
    let _ = writeln!(s, "<DataArray type=\"Float64\" Name=\"{name}\" format=\"ascii\">");
    for v in values {
        let _ = writeln!(s, "{v:e}");
    }
    s.push_str("</DataArray>\n");
}
