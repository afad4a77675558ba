//! `mapping.json` in the run folder: how well each exchange's mapping fits its meshes, written
//! once the routes are built (before the first window), so a run that fails still has it.

use std::path::Path;

use serde::Serialize;

use crate::exchange::Route;

/// File name in the run folder.
pub const FILE: &str = "mapping.json";

/// One route's mapping quality (the construction direction's vertices, see mapping::MappingStats).
#[derive(Debug, Serialize)]
struct RouteQuality<'a> {
    data: &'a str,
    from: &'a str,
    to: &'a str,
    from_mesh: &'a str,
    to_mesh: &'a str,
    method: String,
    constraint: String,
    /// Vertices projected (for a conservative mapping: those of `from`, onto `to`).
    vertices: usize,
    projected: usize,
    edge_fallbacks: usize,
    /// Vertices that fell back to nearest-neighbour (no element nearby contained them).
    nearest_neighbor_fallbacks: usize,
    /// Largest distance between a vertex and the point it takes its value from (m).
    max_projection_distance_m: f64,
    /// nearest-projection was asked for, the mesh had no elements: nearest-neighbour throughout.
    degraded_to_nearest_neighbor: bool,
}

/// Writes `mapping.json` into `dir`; `names[i]` is participant i's name. Also logs each line.
pub fn write(dir: &Path, routes: &[Route], names: &[&str]) -> std::io::Result<()> {
    let records: Vec<RouteQuality> = routes
        .iter()
        .map(|r| {
            let s = r.mapping.stats();
            tracing::info!(data = %r.data, from = names[r.from], to = names[r.to], "mapping: {s}");
            RouteQuality {
                data: &r.data,
                from: names[r.from],
                to: names[r.to],
                from_mesh: r.mapping.from_mesh(),
                to_mesh: r.mapping.to_mesh(),
                method: r.mapping.method().to_string(),
                constraint: r.mapping.constraint().to_string(),
                vertices: s.vertices,
                projected: s.projected,
                edge_fallbacks: s.edge_fallbacks,
                nearest_neighbor_fallbacks: s.vertex_fallbacks,
                max_projection_distance_m: s.max_distance,
                degraded_to_nearest_neighbor: s.degraded_to_nearest_neighbor,
            }
        })
        .collect();
    let json = serde_json::to_string_pretty(&serde_json::json!({ "routes": records }))
        .map_err(|e| std::io::Error::other(e.to_string()))?;
    atomic_file::write(&dir.join(FILE), json.as_bytes())
}
