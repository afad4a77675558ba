//! Writes one snapshot the size of the coupled reference's core (3 000 points, 500 Hex20 cells;
//! points, connectivity, offsets, types, displacement, strain and stress: 7 arrays), for
//! `valgrind --tool=callgrind` of one write and its file size:
//! `cargo run --release -p vtu-output --example snapshot -- /tmp/snapshot.vtu`.

use std::path::PathBuf;

use vtu_output::vtkio::model::{CellType, ElementType};
use vtu_output::{point_array, unstructured_grid, write_vtu};

fn main() {
    let path = PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| "snapshot.vtu".to_string()));
    let (nx, ny, nz) = (30, 10, 10);
    let points: Vec<f64> = (0..nx * ny * nz)
        .flat_map(|n| [(n % nx) as f64 * 1e-3, (n / nx % ny) as f64 * 1e-3, (n / (nx * ny)) as f64 * 1e-4])
        .collect();
    let count = points.len() / 3;
    // smooth fields, as a solution is: the compressor sees varying mantissas, not zeros
    let field = |width: usize, scale: f64| -> Vec<f64> {
        (0..count * width).map(|i| scale * ((i / width) as f64 * 1e-3 + (i % width) as f64).sin()).collect()
    };
    let cells =
        (0..500u64).map(|c| (CellType::QuadraticHexahedron, (0..20).map(|k| (c * 6 + k) % count as u64).collect()));
    let point = vec![
        point_array("displacement", ElementType::Vectors, field(3, 1e-4)),
        point_array("strain", ElementType::Tensors, field(9, 1e-3)),
        point_array("stress", ElementType::Tensors, field(9, 1e6)),
    ];
    if let Err(e) = write_vtu(&path, unstructured_grid(points, cells, point, Vec::new())) {
        eprintln!("{e}");
        std::process::exit(1);
    }
}
