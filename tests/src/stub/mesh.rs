//! Builds the stub's interface mesh from its spec, and the tributary measure of each vertex.

use protocol::{Elements, InterfaceMesh};

use protocol::config::InvalidSetting;

use super::config::MeshSpec;

/// The mesh of `spec`, validated; keys in errors are relative to the participant's table.
pub fn build_mesh(spec: &MeshSpec) -> Result<InterfaceMesh, InvalidSetting> {
    let mesh = match spec {
        MeshSpec::Line { name, start, end, vertices } => line(name, start, end, *vertices)?,
        MeshSpec::Points { name, coords } => points(name, coords)?,
        MeshSpec::BoxFace { name, min, max, face, cells } => box_face(name, min, max, face.axis(), *cells)?,
    };
    mesh.validate().map_err(|e| InvalidSetting::new("mesh", "(the mesh)", e))?;
    Ok(mesh)
}

fn check_dim(key: &str, point: &[f64]) -> Result<(), InvalidSetting> {
    if !(point.len() == 2 || point.len() == 3) {
        return Err(InvalidSetting::new(key, format!("{point:?}"), "2 or 3 coordinates"));
    }
    if point.iter().any(|c| !c.is_finite()) {
        return Err(InvalidSetting::new(key, format!("{point:?}"), "finite coordinates"));
    }
    Ok(())
}

fn line(name: &str, start: &[f64], end: &[f64], vertices: usize) -> Result<InterfaceMesh, InvalidSetting> {
    check_dim("mesh.start", start)?;
    check_dim("mesh.end", end)?;
    if end.len() != start.len() {
        return Err(InvalidSetting::new(
            "mesh.end",
            format!("{end:?}"),
            format!("{} coordinates like mesh.start", start.len()),
        ));
    }
    if start == end {
        return Err(InvalidSetting::new("mesh.end", format!("{end:?}"), "a point different from mesh.start"));
    }
    if vertices < 2 {
        return Err(InvalidSetting::new("mesh.vertices", vertices, "an integer >= 2"));
    }
    let segments = (vertices - 1) as f64;
    let coords = (0..vertices)
        .flat_map(|i| {
            let s = i as f64 / segments;
            start.iter().zip(end).map(move |(a, b)| a + s * (b - a))
        })
        .collect();
    let edges = (0..vertices as u32 - 1).map(|i| [i, i + 1]).collect();
    Ok(InterfaceMesh { name: name.to_string(), dim: start.len() as u8, coords, elements: Elements::Edges(edges) })
}

fn points(name: &str, coords: &[Vec<f64>]) -> Result<InterfaceMesh, InvalidSetting> {
    let first = coords.first().ok_or_else(|| InvalidSetting::new("mesh.coords", "[]", "at least one point"))?;
    for (i, c) in coords.iter().enumerate() {
        check_dim(&format!("mesh.coords[{i}]"), c)?;
        if c.len() != first.len() {
            return Err(InvalidSetting::new(
                format!("mesh.coords[{i}]"),
                format!("{c:?}"),
                format!("{} coordinates like mesh.coords[0]", first.len()),
            ));
        }
    }
    Ok(InterfaceMesh {
        name: name.to_string(),
        dim: first.len() as u8,
        coords: coords.iter().flatten().copied().collect(),
        elements: Elements::None,
    })
}

fn box_face(
    name: &str,
    min: &[f64; 3],
    max: &[f64; 3],
    (normal, at_max): (usize, bool),
    cells: [usize; 2],
) -> Result<InterfaceMesh, InvalidSetting> {
    let axes: Vec<usize> = (0..3).filter(|&a| a != normal).collect();
    for &a in &axes {
        if !(min[a].is_finite() && max[a].is_finite() && max[a] > min[a]) {
            return Err(InvalidSetting::new(
                "mesh.max",
                format!("{max:?}"),
                format!("finite, and > mesh.min along axis {a}"),
            ));
        }
    }
    if cells.contains(&0) {
        return Err(InvalidSetting::new("mesh.cells", format!("{cells:?}"), "two integers >= 1"));
    }
    let [n1, n2] = cells;
    let mut coords = Vec::with_capacity(3 * (n1 + 1) * (n2 + 1));
    for j in 0..=n2 {
        for i in 0..=n1 {
            let mut p = [0.0; 3];
            p[normal] = if at_max { max[normal] } else { min[normal] };
            p[axes[0]] = min[axes[0]] + (max[axes[0]] - min[axes[0]]) * i as f64 / n1 as f64;
            p[axes[1]] = min[axes[1]] + (max[axes[1]] - min[axes[1]]) * j as f64 / n2 as f64;
            coords.extend_from_slice(&p);
        }
    }
    let id = |i: usize, j: usize| (j * (n1 + 1) + i) as u32;
    let quads =
        (0..n2).flat_map(|j| (0..n1).map(move |i| [id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)])).collect();
    Ok(InterfaceMesh { name: name.to_string(), dim: 3, coords, elements: Elements::Quads(quads) })
}

/// Per vertex: half the adjacent edge lengths, a third of the adjacent triangle areas or a
/// quarter of the adjacent quad areas. `None` for a point cloud.
pub fn tributary_measures(mesh: &InterfaceMesh) -> Option<Vec<f64>> {
    let mut measure = vec![0.0; mesh.vertex_count()];
    let p = |i: u32| mesh.vertex(i as usize);
    let mut share = |vertices: &[u32], amount: f64| {
        for &v in vertices {
            measure[v as usize] += amount / vertices.len() as f64;
        }
    };
    match &mesh.elements {
        Elements::None => return None,
        Elements::Edges(edges) => edges.iter().for_each(|e| share(e, distance(p(e[0]), p(e[1])))),
        Elements::Triangles(tris) => {
            tris.iter().for_each(|t| share(t, 0.5 * cross_norm(&sub(p(t[1]), p(t[0])), &sub(p(t[2]), p(t[0])))))
        }
        // Half the cross product of the diagonals: exact for planar quads.
        Elements::Quads(quads) => {
            quads.iter().for_each(|q| share(q, 0.5 * cross_norm(&sub(p(q[2]), p(q[0])), &sub(p(q[3]), p(q[1])))))
        }
    }
    Some(measure)
}

fn sub(a: &[f64], b: &[f64]) -> [f64; 3] {
    let mut d = [0.0; 3];
    for (k, (x, y)) in a.iter().zip(b).enumerate() {
        d[k] = x - y;
    }
    d
}

fn distance(a: &[f64], b: &[f64]) -> f64 {
    sub(a, b).iter().map(|c| c * c).sum::<f64>().sqrt()
}

fn cross_norm(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    let c = [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
    c.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// The unit normal out of the body the mesh bounds, the direction a pressure on it acts
/// against: a box face's outward axis, or a 2D line's direction turned counter-clockwise (the
/// body lies on the right going from `start` to `end`). `None` where the mesh has no one
/// normal (points, a line in 3D).
pub fn outward_normal(spec: &MeshSpec) -> Option<[f64; 3]> {
    match spec {
        MeshSpec::BoxFace { face, .. } => {
            let (axis, at_max) = face.axis();
            let mut n = [0.0; 3];
            n[axis] = if at_max { 1.0 } else { -1.0 };
            Some(n)
        }
        MeshSpec::Line { start, end, .. } if start.len() == 2 => {
            let length = distance(end, start);
            Some([-(end[1] - start[1]) / length, (end[0] - start[0]) / length, 0.0])
        }
        MeshSpec::Line { .. } | MeshSpec::Points { .. } => None,
    }
}
