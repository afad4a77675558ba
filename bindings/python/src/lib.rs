//! `precice`: the preCICE v3 Python participant API on top of rtm-cosim's protocol. The
//! calls and their numpy arrays are those of the real bindings (pyprecice); [`session`] does
//! the work, this file converts arrays and errors.

pub mod session;

use std::path::PathBuf;

use pyo3::buffer::PyBuffer;
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;

use session::{ApiError, Session};

fn py_err(e: ApiError) -> PyErr {
    PyRuntimeError::new_err(e.0)
}

fn unsupported(call: &str, why: &str) -> PyErr {
    PyRuntimeError::new_err(format!("{call} is not supported by the rtm-cosim coupler: {why}"))
}

/// Any array-like as contiguous float64 values.
fn floats(obj: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    let py = obj.py();
    let array = py.import("numpy")?.getattr("ascontiguousarray")?.call1((obj, "float64"))?;
    PyBuffer::<f64>::get(&array)?.to_vec(py)
}

/// Any array-like of integers as int64 values.
fn ints(obj: &Bound<'_, PyAny>) -> PyResult<Vec<i64>> {
    let py = obj.py();
    let array = py.import("numpy")?.getattr("ascontiguousarray")?.call1((obj, "int64"))?;
    PyBuffer::<i64>::get(&array)?.to_vec(py)
}

/// A new float64 numpy array of `shape` holding `values`.
fn float_array<'py>(py: Python<'py>, values: &[f64], shape: Vec<usize>) -> PyResult<Bound<'py, PyAny>> {
    let array = py.import("numpy")?.getattr("empty")?.call1((shape, "float64"))?;
    PyBuffer::<f64>::get(&array)?.copy_from_slice(py, values)?;
    Ok(array)
}

/// A participant of a coupled run (preCICE's `precice.Participant`).
#[pyclass(unsendable, module = "precice")]
pub struct Participant {
    session: Session,
}

#[pymethods]
impl Participant {
    #[new]
    #[pyo3(signature = (participant_name, configuration_file_name, solver_process_index, solver_process_size, communicator=None))]
    fn new(
        participant_name: &str,
        configuration_file_name: PathBuf,
        solver_process_index: i64,
        solver_process_size: i64,
        communicator: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        if communicator.is_some_and(|c| !c.is_none()) {
            return Err(unsupported("an MPI communicator", "participants run as one process each"));
        }
        let session =
            Session::new(participant_name, &configuration_file_name, solver_process_index, solver_process_size)
                .map_err(py_err)?;
        Ok(Participant { session })
    }

    fn get_mesh_dimensions(&self, mesh_name: &str) -> PyResult<usize> {
        self.session.mesh_dimensions(mesh_name).map_err(py_err)
    }

    fn get_data_dimensions(&self, mesh_name: &str, data_name: &str) -> PyResult<usize> {
        self.session.data_dimensions(mesh_name, data_name).map_err(py_err)
    }

    fn set_mesh_vertex(&mut self, mesh_name: &str, position: &Bound<'_, PyAny>) -> PyResult<i64> {
        let coords = floats(position)?;
        let dim = self.session.mesh_dimensions(mesh_name).map_err(py_err)?;
        if coords.len() != dim {
            return Err(PyRuntimeError::new_err(format!("Input sizes are inconsistent attempting to set a vertex of mesh \"{mesh_name}\": {} coordinates, the mesh has {dim} dimensions.", coords.len())));
        }
        let ids = self.session.set_vertices(mesh_name, &coords).map_err(py_err)?;
        Ok(ids[0])
    }

    fn set_mesh_vertices<'py>(
        &mut self,
        py: Python<'py>,
        mesh_name: &str,
        positions: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let coords = floats(positions)?;
        let ids = self.session.set_vertices(mesh_name, &coords).map_err(py_err)?;
        let (first, end) = (ids.first().copied().unwrap_or(0), ids.last().map_or(0, |l| l + 1));
        py.import("numpy")?.getattr("arange")?.call1((first, end.max(first)))
    }

    fn get_mesh_vertex_size(&self, mesh_name: &str) -> PyResult<usize> {
        let dim = self.session.mesh_dimensions(mesh_name).map_err(py_err)?;
        self.session.vertex_coords(mesh_name).map(|c| c.len() / dim).map_err(py_err)
    }

    fn set_mesh_edge(&mut self, mesh_name: &str, first_vertex_id: i64, second_vertex_id: i64) -> PyResult<()> {
        self.session.set_elements(mesh_name, 2, &[first_vertex_id, second_vertex_id]).map_err(py_err)
    }

    fn set_mesh_edges(&mut self, mesh_name: &str, vertices: &Bound<'_, PyAny>) -> PyResult<()> {
        self.session.set_elements(mesh_name, 2, &ints(vertices)?).map_err(py_err)
    }

    fn set_mesh_triangle(
        &mut self,
        mesh_name: &str,
        first_vertex_id: i64,
        second_vertex_id: i64,
        third_vertex_id: i64,
    ) -> PyResult<()> {
        self.session.set_elements(mesh_name, 3, &[first_vertex_id, second_vertex_id, third_vertex_id]).map_err(py_err)
    }

    fn set_mesh_triangles(&mut self, mesh_name: &str, vertices: &Bound<'_, PyAny>) -> PyResult<()> {
        self.session.set_elements(mesh_name, 3, &ints(vertices)?).map_err(py_err)
    }

    fn set_mesh_quad(
        &mut self,
        mesh_name: &str,
        first_vertex_id: i64,
        second_vertex_id: i64,
        third_vertex_id: i64,
        fourth_vertex_id: i64,
    ) -> PyResult<()> {
        self.session
            .set_elements(mesh_name, 4, &[first_vertex_id, second_vertex_id, third_vertex_id, fourth_vertex_id])
            .map_err(py_err)
    }

    fn set_mesh_quads(&mut self, mesh_name: &str, vertices: &Bound<'_, PyAny>) -> PyResult<()> {
        self.session.set_elements(mesh_name, 4, &ints(vertices)?).map_err(py_err)
    }

    fn requires_mesh_connectivity_for(&self, mesh_name: &str) -> PyResult<bool> {
        self.session.requires_connectivity(mesh_name).map_err(py_err)
    }

    fn requires_initial_data(&self) -> PyResult<bool> {
        self.session.requires_initial_data().map_err(py_err)
    }

    fn requires_gradient_data_for(&self, _mesh_name: &str, _data_name: &str) -> bool {
        // gradient data cannot be configured for the coupler (an error at reading the XML)
        false
    }

    fn initialize(&mut self) -> PyResult<()> {
        self.session.initialize().map_err(py_err)
    }

    fn advance(&mut self, computed_timestep_length: f64) -> PyResult<()> {
        self.session.advance(computed_timestep_length).map_err(py_err)
    }

    fn finalize(&mut self) -> PyResult<()> {
        self.session.finalize().map_err(py_err)
    }

    fn get_max_time_step_size(&self) -> PyResult<f64> {
        self.session.max_time_step_size().map_err(py_err)
    }

    fn is_coupling_ongoing(&self) -> bool {
        self.session.is_coupling_ongoing()
    }

    fn is_time_window_complete(&self) -> bool {
        self.session.is_time_window_complete()
    }

    fn requires_writing_checkpoint(&self) -> bool {
        self.session.requires_writing_checkpoint()
    }

    fn requires_reading_checkpoint(&self) -> bool {
        self.session.requires_reading_checkpoint()
    }

    fn write_data(
        &mut self,
        mesh_name: &str,
        data_name: &str,
        vertex_ids: &Bound<'_, PyAny>,
        values: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let (ids, values) = (ints(vertex_ids)?, floats(values)?);
        self.session.write(mesh_name, data_name, &ids, &values).map_err(py_err)
    }

    fn read_data<'py>(
        &self,
        py: Python<'py>,
        mesh_name: &str,
        data_name: &str,
        vertex_ids: &Bound<'py, PyAny>,
        relative_read_time: f64,
    ) -> PyResult<Bound<'py, PyAny>> {
        let ids = ints(vertex_ids)?;
        let values = self.session.read(mesh_name, data_name, &ids, relative_read_time).map_err(py_err)?;
        let components = self.session.data_dimensions(mesh_name, data_name).map_err(py_err)?;
        let shape = if components == 1 { vec![ids.len()] } else { vec![ids.len(), components] };
        float_array(py, &values, shape)
    }

    fn write_gradient_data(
        &mut self,
        _mesh_name: &str,
        _data_name: &str,
        _vertex_ids: &Bound<'_, PyAny>,
        _gradients: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        Err(unsupported("write_gradient_data()", "gradient data are not exchanged"))
    }

    fn set_mesh_access_region(&mut self, _mesh_name: &str, _bounding_box: &Bound<'_, PyAny>) -> PyResult<()> {
        Err(unsupported(
            "set_mesh_access_region()",
            "direct access to received meshes is not offered; map to your own mesh",
        ))
    }

    fn get_mesh_vertex_ids_and_coordinates(&self, _mesh_name: &str) -> PyResult<()> {
        Err(unsupported(
            "get_mesh_vertex_ids_and_coordinates()",
            "direct access to received meshes is not offered; map to your own mesh",
        ))
    }

    fn set_mesh_tetrahedron(&mut self, _mesh_name: &str, _a: i64, _b: i64, _c: i64, _d: i64) -> PyResult<()> {
        Err(unsupported("set_mesh_tetrahedron()", "volume coupling; interface meshes take edges, triangles or quads"))
    }

    fn set_mesh_tetrahedra(&mut self, _mesh_name: &str, _vertices: &Bound<'_, PyAny>) -> PyResult<()> {
        Err(unsupported("set_mesh_tetrahedra()", "volume coupling; interface meshes take edges, triangles or quads"))
    }

    fn reset_mesh(&mut self, _mesh_name: &str) -> PyResult<()> {
        Err(unsupported("reset_mesh()", "meshes do not change during a run"))
    }
}

#[pyfunction]
fn get_version_information() -> String {
    format!("rtm-cosim coupler {} (preCICE v3 participant API)", env!("CARGO_PKG_VERSION"))
}

#[pymodule]
fn precice(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Participant>()?;
    m.add_function(wrap_pyfunction!(get_version_information, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
