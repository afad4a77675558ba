//! The solvers' ParaView output, one implementation for both: a solver builds its grid as a
//! vtkio model ([`unstructured_grid`]), [`VtkSeries`] writes it as binary, LZ4-compressed XML
//! VTU and lists it in a PVD collection, and every file goes through [`write_atomic`] (a
//! temporary name, then a rename), so a reader never sees half a file and a full disk leaves
//! no temporary file behind.

mod atomic;
mod grid;
mod series;

pub use atomic::{temporary_path, write_atomic, OutputError};
pub use grid::{cell_array, point_array, unstructured_grid, write_vtu};
pub use series::VtkSeries;
/// The vtkio version the files are written with, for the solvers' models and readers.
pub use vtkio;
