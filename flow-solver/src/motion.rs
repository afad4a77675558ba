//! Where the mesh nodes are at a given time: the mould side follows the stroke, the interface
//! side the received displacement, and (rigid fabric) the nodes of each column are spread
//! linearly between the two (rigid fabric) or where the solid solve puts them (`solid.rs`).

use crate::mesh::{dot, norm, sub, Topology, Vec3};
use crate::setup::Setup;

/// Node positions of the undeformed block.
pub fn initial_nodes(setup: &Setup, topo: &Topology) -> Vec<Vec3> {
    if let Some(p) = &setup.preform {
        return p.initial_nodes.clone();
    }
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

/// Unit direction of column v in the undeformed mesh (core to mould: the surface normal;
/// exactly +y for the box).
pub fn column_axis(topo: &Topology, initial: &[Vec3], v: usize) -> Vec3 {
    let along = sub(initial[topo.column_node(v, topo.ny)], initial[topo.column_node(v, 0)]);
    // divided, not scaled by the reciprocal: h / h is exactly 1, so the box's axis is exactly +y
    let length = norm(along);
    along.map(|a| a / length)
}

/// Bottom (interface) and top (mould) end of every node column at time `t`, with the interface
/// vertices displaced by `interface` (one vector per interface vertex, global frame; the whole
/// vector, so a tangential motion of the core carries the column's base along, on a surface of
/// any orientation alike). The top moves towards the core along the column by the stroke's
/// component along it.
pub fn column_ends(setup: &Setup, topo: &Topology, initial: &[Vec3], t: f64, interface: &[Vec3]) -> Vec<(Vec3, Vec3)> {
    let mut ends = Vec::with_capacity(topo.column_count());
    column_ends_into(setup, topo, initial, t, interface, &mut ends);
    ends
}

/// `column_ends` into `ends` (its buffer reused).
pub fn column_ends_into(
    setup: &Setup,
    topo: &Topology,
    initial: &[Vec3],
    t: f64,
    interface: &[Vec3],
    ends: &mut Vec<(Vec3, Vec3)>,
) {
    let travel = setup.stroke.travel(t);
    ends.clear();
    ends.extend((0..topo.column_count()).map(|v| topo.column_node(v, 0)).enumerate().map(|(v, bottom_node)| {
        let top_node = topo.column_nodes(v).last().expect("a column has nodes");
        let axis = column_axis(topo, initial, v);
        let u = interface[v];
        let bottom = [0, 1, 2].map(|d| initial[bottom_node][d] + u[d]);
        let along = setup.stroke.press.map_or(travel, |d| -travel * dot(d, axis));
        let top = [0, 1, 2].map(|d| initial[top_node][d] - along * axis[d]);
        (bottom, top)
    }));
}

/// Node positions at time `t` for the rigid fabric: each column spread evenly between its ends.
pub fn nodes_at(setup: &Setup, topo: &Topology, initial: &[Vec3], t: f64, interface: &[Vec3]) -> Vec<Vec3> {
    let ends = column_ends(setup, topo, initial, t, interface);
    let even: Vec<f64> = (0..=topo.ny).map(|j| j as f64 / topo.ny as f64).collect();
    place(topo, &ends, |_| &even[..], initial)
}

/// Node positions with the nodes of column v at `fractions(v)[j]` of the way from its bottom to
/// its top end (ny + 1 values from 0 to 1).
pub fn place<'a>(
    topo: &Topology,
    ends: &[(Vec3, Vec3)],
    fractions: impl Fn(usize) -> &'a [f64],
    initial: &[Vec3],
) -> Vec<Vec3> {
    let mut nodes = initial.to_vec();
    place_into(topo, ends, fractions, &mut nodes);
    nodes
}

/// `place` over `nodes` (which hold the initial positions of nodes outside the columns).
pub fn place_into<'a>(
    topo: &Topology,
    ends: &[(Vec3, Vec3)],
    fractions: impl Fn(usize) -> &'a [f64],
    nodes: &mut [Vec3],
) {
    for (v, (bottom, top)) in ends.iter().enumerate() {
        let s = fractions(v);
        for (j, node) in topo.column_nodes(v).enumerate() {
            nodes[node] = [0, 1, 2].map(|d| bottom[d] + s[j] * (top[d] - bottom[d]));
        }
    }
}
