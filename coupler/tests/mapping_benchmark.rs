//! Build and apply time of mappings between two ~10,000-vertex meshes. Prints, asserts no time.
//! Run: cargo test --release -p coupler --test mapping_benchmark -- --ignored --nocapture

use std::time::Instant;

use coupler::mapping::{build_mapping, Constraint, Mapping, MappingMethod};
use protocol::mesh::{Elements, InterfaceMesh};

/// A gently curved polyline of `n` vertices over x in [0, 0.2].
fn polyline(name: &str, n: usize) -> InterfaceMesh {
    let coords = (0..n)
        .flat_map(|i| {
            let x = 0.2 * i as f64 / (n - 1) as f64;
            [x, 0.02 + 0.001 * (x * 30.0).sin()]
        })
        .collect();
    let edges = (0..n as u32 - 1).map(|i| [i, i + 1]).collect();
    InterfaceMesh { name: name.into(), dim: 2, coords, elements: Elements::Edges(edges) }
}

/// An (nu + 1) x (nv + 1) grid on a gently curved surface, as quads or triangles.
fn surface(name: &str, nu: usize, nv: usize, triangles: bool) -> InterfaceMesh {
    let mut coords = Vec::new();
    for j in 0..=nv {
        for i in 0..=nu {
            let (x, z) = (0.2 * i as f64 / nu as f64, 0.1 * j as f64 / nv as f64);
            coords.extend([x, 0.02 + 0.001 * (x * 30.0).sin() * (z * 20.0).cos(), z]);
        }
    }
    let id = |i: usize, j: usize| (j * (nu + 1) + i) as u32;
    let cells = (0..nv).flat_map(|j| (0..nu).map(move |i| [id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)]));
    let elements = if triangles {
        Elements::Triangles(cells.flat_map(|[a, b, c, d]| [[a, b, c], [a, c, d]]).collect())
    } else {
        Elements::Quads(cells.collect())
    };
    InterfaceMesh { name: name.into(), dim: 3, coords, elements }
}

fn time_build(method: MappingMethod, constraint: Constraint, from: &InterfaceMesh, to: &InterfaceMesh) -> Mapping {
    let start = Instant::now();
    let m = build_mapping(method, constraint, from, to).expect("benchmark meshes build");
    let build = start.elapsed();
    let components = from.dim as usize;
    let input = vec![1.0; from.vertex_count() * components];
    let mut output = vec![0.0; to.vertex_count() * components];
    let start = Instant::now();
    m.apply(&input, components, &mut output).expect("sizes match");
    let apply = start.elapsed();
    println!(
        "{}D {method} {constraint}: {} -> {} vertices, build {:.1} ms, apply ({components} comp.) {:.3} ms, nnz {}; {}",
        from.dim,
        from.vertex_count(),
        to.vertex_count(),
        build.as_secs_f64() * 1e3,
        apply.as_secs_f64() * 1e3,
        m.operator().nnz(),
        m.stats()
    );
    m
}

#[test]
#[ignore = "benchmark: run with --ignored --nocapture"]
fn build_time_10k_by_10k() {
    let pairs = [
        (polyline("flow", 10_000), polyline("core", 9_973)),
        (surface("flow", 99, 100, false), surface("core", 100, 98, true)),
    ];
    for (a, b) in &pairs {
        for method in [MappingMethod::NearestNeighbor, MappingMethod::NearestProjection] {
            for constraint in [Constraint::Consistent, Constraint::Conservative] {
                time_build(method, constraint, a, b);
            }
        }
    }
}
