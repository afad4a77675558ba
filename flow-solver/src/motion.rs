//! Where the mesh nodes are at a given time: the mould side follows the stroke, the interface
//! side the received displacement, and (rigid fabric) the nodes of each column are spread
//! linearly between the two. A deforming fabric (part 2) replaces `spread_columns` by its solid
//! solve for the interior nodes.

use crate::mesh::{Topology, Vec3};
use crate::setup::Setup;

/// Node positions of the undeformed block.
pub fn initial_nodes(setup: &Setup, topo: &Topology) -> Vec<Vec3> {
    let mut nodes = vec![[0.0; 3]; topo.node_count()];
    let (dx, dy) = (setup.length / setup.nx as f64, setup.height / setup.ny as f64);
    let dz = if setup.dim == 2 { 0.0 } else { setup.width / setup.nz as f64 };
    for k in 0..topo.node_layers() {
        for j in 0..=topo.ny {
            for i in 0..=topo.nx {
                nodes[topo.node(i, j, k)] = [i as f64 * dx, setup.bottom + j as f64 * dy, k as f64 * dz];
            }
        }
    }
    nodes
}

/// Node positions at time `t` with the interface vertices displaced by `interface` (one
/// vector per interface vertex, global frame).
pub fn nodes_at(setup: &Setup, topo: &Topology, initial: &[Vec3], t: f64, interface: &[Vec3]) -> Vec<Vec3> {
    let travel = setup.stroke.travel(t);
    let mut nodes = initial.to_vec();
    for (v, bottom_node) in topo.interface_nodes().into_iter().enumerate() {
        let column: Vec<usize> = topo.column_nodes(v).collect();
        let top_node = column[column.len() - 1];
        let u = interface[v];
        let bottom = [initial[bottom_node][0] + u[0], initial[bottom_node][1] + u[1], initial[bottom_node][2] + u[2]];
        let top = [initial[top_node][0], initial[top_node][1] - travel, initial[top_node][2]];
        spread_columns(&column, bottom, top, &mut nodes);
    }
    nodes
}

/// Interior nodes of one column evenly between its bottom and top.
fn spread_columns(column: &[usize], bottom: Vec3, top: Vec3, nodes: &mut [Vec3]) {
    let n = column.len() - 1;
    for (j, &node) in column.iter().enumerate() {
        let s = j as f64 / n as f64;
        nodes[node] = [0, 1, 2].map(|d| bottom[d] + s * (top[d] - bottom[d]));
    }
}
