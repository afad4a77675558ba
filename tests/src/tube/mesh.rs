//! The tube's interface mesh: its nodes on the x axis, edges between neighbours.

use protocol::{Elements, InterfaceMesh};

/// N + 1 vertices at (i L / N, 0), dim 2, with the N edges between neighbours.
pub fn tube_mesh(name: &str, length: f64, cells: usize) -> InterfaceMesh {
    let coords = (0..=cells).flat_map(|i| [node_x(length, cells, i), 0.0]).collect();
    let edges = (0..cells as u32).map(|i| [i, i + 1]).collect();
    InterfaceMesh { name: name.to_string(), dim: 2, coords, elements: Elements::Edges(edges) }
}

/// x of node i.
pub fn node_x(length: f64, cells: usize, i: usize) -> f64 {
    length * i as f64 / cells as f64
}
