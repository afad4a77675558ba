//! Tet10 on Gmsh meshes: Gmsh's node order, exact consistent loads on quadratic faces, and
//! tet10 against hex20 on refined meshes of one block.

mod common;

use std::path::{Path, PathBuf};

use common::{scratch, solver};
use core_solver::shape::{ElementKind, TET10_EDGES};
use core_solver::CoreSolver;

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data").join(name)
}

fn demonstrator_core() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../cases/sandwich-3d/core.msh")
}

/// The demonstrator core has plane faces only, so Gmsh puts every mid-edge node at the middle
/// of its edge: with the node order mapped right, node 4 + k lies halfway along TET10_EDGES[k]
/// (to round-off of the 16-digit coordinates in the file).
#[test]
fn gmsh_tet10_mid_nodes_sit_on_their_edges() {
    let mesh = core_solver::msh::read_mesh(&demonstrator_core()).expect("reads");
    assert_eq!(mesh.kind, ElementKind::Tet10);
    mesh.validate().expect("valid");
    let mut worst = 0.0_f64;
    for e in 0..mesh.element_count() {
        let x = mesh.element_coords(e);
        for (k, [a, b]) in TET10_EDGES.iter().enumerate() {
            for (c, mid) in x[4 + k].iter().enumerate() {
                worst = worst.max((mid - 0.5 * (x[*a][c] + x[*b][c])).abs());
            }
        }
    }
    eprintln!("mid-edge nodes off their edge's middle by at most {worst:.2e} m");
    assert!(worst < 1e-12, "mid-edge node off its edge by {worst:e} m");
    assert!(mesh.element_count() > 1000 && mesh.element_ids.len() == mesh.element_count());
}

fn file_solver(mesh: &Path, rest: &str) -> CoreSolver {
    solver(&format!(
        "material = {{ kind = \"linear\", e = 1.0e7, nu = 0.3 }}\nmesh = {{ file = \"{}\" }}\n{rest}",
        mesh.display()
    ))
}

fn demonstrator_solver() -> CoreSolver {
    file_solver(
        &demonstrator_core(),
        "supports = { bottom = { normal = [0, 0, 1] }, symmetry-x = \"symmetry\", symmetry-y = \"symmetry\" }\ninterface = \"interface\"",
    )
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

/// Uniform pressure on plane faces: the consistent nodal forces of a 6-node triangle are zero at
/// the corners and p A / 3 at each mid-side node (Zienkiewicz & Taylor, vol. 1, 6-node triangle),
/// those of an 8-node rectangle -p A / 12 at the corners and p A / 3 at the mid-sides. Both are
/// assembled here face by face from the corners alone, independently of the solver's quadrature.
/// Gmsh's mid-edge nodes sit off the exact middle by up to ~1e-14 m (printed by the test above),
/// a relative 1e-12 of a 6 mm edge in the face normal: hence 1e-11.
#[test]
fn uniform_pressure_gives_the_exact_consistent_forces() {
    let p = 2.0e5;
    let tet = demonstrator_solver();
    let hex = solver(
        "geometry = { length = 0.1, height = 0.02, width = 0.04 }\nmaterial = { kind = \"linear\", e = 1.0e7, nu = 0.3 }\n\
         mesh = { nx = 3, ny = 2, nz = 2, element = \"hex20\" }",
    );
    for s in [tet, hex] {
        let mesh = &s.model.mesh;
        let nv = s.model.interface.nodes.len();
        let ours = s.vertex_pressure_forces(&vec![p; nv]);
        let mut expected = vec![0.0; ours.len()];
        for face in &s.model.interface.faces {
            let x = |k: usize| mesh.coords[face.nodes[k]];
            let centre =
                mesh.element_coords(face.element).iter().fold([0.0; 3], |c, y| [c[0] + y[0], c[1] + y[1], c[2] + y[2]]);
            // Area vector (|a| = A) of a triangle or of a parallelogram quad.
            let mut a = cross(sub(x(1), x(0)), sub(x(2), x(0)));
            let (corner, mid) = if face.nodes.len() == 6 {
                a = a.map(|v| 0.5 * v);
                (0.0, 1.0 / 3.0)
            } else {
                (-1.0 / 12.0, 1.0 / 3.0)
            };
            // Outward: away from the element's centroid.
            let n_c = face.nodes.len() / 2;
            let to_centre = sub(centre.map(|v| v / mesh.kind.node_count() as f64), x(0));
            if a[0] * to_centre[0] + a[1] * to_centre[1] + a[2] * to_centre[2] > 0.0 {
                a = a.map(|v| -v);
            }
            for (k, &node) in face.nodes.iter().enumerate() {
                let share = if k < n_c { corner } else { mid };
                for c in 0..3 {
                    expected[3 * node + c] -= p * a[c] * share;
                }
            }
        }
        let scale = expected.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        let worst = ours.iter().zip(&expected).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        eprintln!("{:?}: worst nodal force difference {:.2e} of the largest", mesh.kind, worst / scale);
        assert!(worst < 1e-11 * scale, "{:?}: {worst:e} vs {scale:e}", mesh.kind);
    }
}

/// A pressure linear in x given per vertex is reproduced by the faces' quadratic interpolation,
/// so it gives the same forces as the pressure evaluated at the quadrature points, and over the
/// top face of the block (0.1 m x 0.04 m) the total is -(p0 + k 0.05) 0.004 along y. Round-off:
/// 1e-12.
#[test]
fn pressure_per_vertex_matches_the_pressure_field() {
    let s = file_solver(&data("block_tet10_r1.msh"), "supports = { bottom = \"symmetry\", left = \"fixed\" }");
    let (p0, k) = (1.0e5, 2.0e6);
    let p = |x: [f64; 3]| p0 + k * x[0];
    let per_vertex: Vec<f64> = s.model.interface.nodes.iter().map(|&n| p(s.model.mesh.coords[n])).collect();
    let a = s.vertex_pressure_forces(&per_vertex);
    let b = s.pressure_forces(p);
    let scale = b.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let worst = a.iter().zip(&b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    assert!(worst < 1e-12 * scale, "{worst:e} vs {scale:e}");
    let total_y: f64 = a.iter().skip(1).step_by(3).sum();
    let exact = -(p0 + k * 0.05) * 0.1 * 0.04;
    assert!((total_y - exact).abs() < 1e-12 * exact.abs(), "{total_y} vs {exact}");
}

/// The same block, load and supports in tet10 (Gmsh, refined) and hex20 (generated): both
/// converge to one solution, so at the free corners and at the largest interface displacement
/// they agree within 1 % (the criterion). Left end fixed, bottom on rollers, a pressure
/// rising along x with a bump on top.
#[test]
fn tet10_and_hex20_agree_on_a_refined_block() {
    let supports = "supports = { bottom = \"symmetry\", left = \"fixed\" }";
    let mut tet = file_solver(&data("block_tet10_r3.msh"), supports);
    let mut hex = solver(&format!(
        "geometry = {{ length = 0.1, height = 0.02, width = 0.04 }}\nmaterial = {{ kind = \"linear\", e = 1.0e7, nu = 0.3 }}\n\
         mesh = {{ nx = 20, ny = 4, nz = 8, element = \"hex20\" }}\n{supports}"
    ));
    let load = |x: [f64; 3]| 1.0e5 * (1.0 + 2.0 * x[0] / 0.1) + 5.0e4 * (std::f64::consts::PI * x[0] / 0.1).sin();
    let probes = [[0.1, 0.02, 0.0], [0.1, 0.02, 0.04], [0.1, 0.0, 0.0], [0.1, 0.0, 0.04]];
    let mut results = Vec::new();
    for s in [&mut tet, &mut hex] {
        let forces = s.pressure_forces(load);
        let u = s.solve(&forces).expect("solves");
        let iu = s.interface_values(&u);
        let max = iu.chunks(3).map(|c| (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt()).fold(0.0, f64::max);
        let at: Vec<[f64; 3]> = probes
            .iter()
            .map(|p| {
                let n = (0..s.model.mesh.node_count())
                    .find(|&n| s.model.mesh.coords[n].iter().zip(p).all(|(a, b)| (a - b).abs() < 1e-9))
                    .expect("a node at each block corner");
                [u[3 * n], u[3 * n + 1], u[3 * n + 2]]
            })
            .collect();
        results.push((max, at, s.model.mesh.node_count()));
    }
    let (tet, hex) = (&results[0], &results[1]);
    let dev = (tet.0 - hex.0).abs() / hex.0;
    eprintln!(
        "max |u| on the interface: tet10 {:.6e} m ({} nodes), hex20 {:.6e} m ({} nodes), difference {:.3} %",
        tet.0,
        tet.2,
        hex.0,
        hex.2,
        100.0 * dev
    );
    assert!(dev < 0.01, "max |u|: {dev}");
    for (k, (a, b)) in tet.1.iter().zip(&hex.1).enumerate() {
        let norm = (b[0] * b[0] + b[1] * b[1] + b[2] * b[2]).sqrt();
        let d = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt() / norm;
        eprintln!("corner {:?}: tet10 {a:?}, hex20 {b:?}, difference {:.3} %", probes[k], 100.0 * d);
        assert!(d < 0.01, "corner {:?}: {d}", probes[k]);
    }
}

/// Every committed mesh is what Gmsh makes from the .geo beside it (same Gmsh version as CI's
/// Debian package): regenerated into a scratch folder, the files are identical.
#[test]
fn committed_meshes_are_gmsh_output_of_their_geo() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    // the preform's base surface (first-order quads) too: -3 on a geometry without volumes
    // writes what -2 does
    let cases: [(&str, &str, &[&str]); 16] = [
        ("../cases/sandwich-3d/core.geo", "../cases/sandwich-3d/core.msh", &["-order", "2"]),
        ("../cases/sandwich-3d/preform.geo", "../cases/sandwich-3d/preform.msh", &[]),
        ("../cases/sandwich-3d/core-half.geo", "../cases/sandwich-3d/core-half.msh", &["-order", "2"]),
        ("../cases/sandwich-3d/demonstrator-preform.geo", "../cases/sandwich-3d/demonstrator-preform.msh", &[]),
        (
            "../cases/sandwich-3d/demonstrator-preform.geo",
            "../cases/sandwich-3d/demonstrator-preform-half.msh",
            &["-setnumber", "half", "1"],
        ),
        // the coarser levels of cases/sandwich-3d/study.toml (refine by sqrt(2))
        (
            "../cases/sandwich-3d/core.geo",
            "../cases/sandwich-3d/core-r0.3536.msh",
            &["-order", "2", "-setnumber", "refine", "0.3536"],
        ),
        (
            "../cases/sandwich-3d/core.geo",
            "../cases/sandwich-3d/core-r0.5.msh",
            &["-order", "2", "-setnumber", "refine", "0.5"],
        ),
        (
            "../cases/sandwich-3d/core.geo",
            "../cases/sandwich-3d/core-r0.7071.msh",
            &["-order", "2", "-setnumber", "refine", "0.7071"],
        ),
        (
            "../cases/sandwich-3d/demonstrator-preform.geo",
            "../cases/sandwich-3d/demonstrator-preform-r0.3536.msh",
            &["-setnumber", "refine", "0.3536"],
        ),
        (
            "../cases/sandwich-3d/demonstrator-preform.geo",
            "../cases/sandwich-3d/demonstrator-preform-r0.5.msh",
            &["-setnumber", "refine", "0.5"],
        ),
        (
            "../cases/sandwich-3d/demonstrator-preform.geo",
            "../cases/sandwich-3d/demonstrator-preform-r0.7071.msh",
            &["-setnumber", "refine", "0.7071"],
        ),
        // the extruded strip (issue 14 case (a)): hex20 core, quad preform base
        ("../cases/sandwich-3d/strip-core.geo", "../cases/sandwich-3d/strip-core.msh", &["-order", "2"]),
        ("../cases/sandwich-3d/strip-preform.geo", "../cases/sandwich-3d/strip-preform.msh", &[]),
        ("tests/data/block_tet10.geo", "tests/data/block_tet10_r1.msh", &["-order", "2", "-setnumber", "refine", "1"]),
        ("tests/data/block_tet10.geo", "tests/data/block_tet10_r3.msh", &["-order", "2", "-setnumber", "refine", "3"]),
        ("tests/data/block_tet10.geo", "tests/data/block_tet4.msh", &["-order", "1", "-setnumber", "refine", "0.25"]),
    ];
    let dir = scratch("gmsh");
    for (geo, msh, extra) in cases {
        let out = dir.join("regenerated.msh");
        let status = std::process::Command::new("gmsh")
            .args(["-3", "-format", "msh41"])
            .args(extra)
            .arg(root.join(geo))
            .arg("-o")
            .arg(&out)
            .output()
            .unwrap_or_else(|e| panic!("cannot run gmsh ({e}); install it with: apt-get install gmsh"));
        assert!(status.status.success(), "gmsh failed on {geo}: {}", String::from_utf8_lossy(&status.stdout));
        let made = std::fs::read_to_string(&out).expect("gmsh wrote the mesh");
        let committed = std::fs::read_to_string(root.join(msh)).expect("committed mesh");
        assert!(
            periodic_sorted(&made) == periodic_sorted(&committed),
            "{msh} differs from gmsh's output of {geo}: regenerate it"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The participant's stored pressure load (faces' geometry evaluated once) adds the same
/// products in the same order as the full assembly, so its interface forces equal those of
/// `vertex_pressure_forces` to the bit, on quad8, hex20 and tet10 faces alike.
#[test]
fn the_stored_pressure_load_gives_the_assembled_forces_to_the_bit() {
    let quad = solver(
        "geometry = { length = 0.2, height = 0.02 }\nmaterial = { kind = \"linear\", e = 1.0e7, nu = 0.3 }\n\
         mesh = { nx = 10, ny = 2, element = \"quad8\" }",
    );
    let hex = solver(
        "geometry = { length = 0.1, height = 0.02, width = 0.04 }\nmaterial = { kind = \"linear\", e = 1.0e7, nu = 0.3 }\n\
         mesh = { nx = 3, ny = 2, nz = 2, element = \"hex20\" }",
    );
    for s in [quad, hex, demonstrator_solver()] {
        let mesh = &s.model.mesh;
        // a pressure that varies over every face, so each shape function's weight counts
        let pressure: Vec<f64> = s
            .model
            .interface
            .nodes
            .iter()
            .map(|&n| 1.0e5 * (1.0 + 3.0 * mesh.coords[n][0] + 7.0 * mesh.coords[n][1] * mesh.coords[n][2]))
            .collect();
        let assembled = s.interface_values(&s.vertex_pressure_forces(&pressure));
        let stored = s.vertex_pressure_load().forces(&pressure);
        assert_eq!(stored, assembled, "{:?}", mesh.kind);
    }
}

/// The mesh text with the lines of its `$Periodic` section sorted: Gmsh 4.8 writes the node
/// pairs of periodic surfaces (core-half.geo's mirror image) in an order that changes from run
/// to run (the nodes and elements do not), so the section is compared as a set of lines.
fn periodic_sorted(msh: &str) -> String {
    let Some((head, rest)) = msh.split_once("$Periodic\n") else { return msh.to_string() };
    let (section, tail) = rest.split_once("$EndPeriodic\n").expect("a closed $Periodic section");
    let mut lines: Vec<&str> = section.lines().collect();
    lines.sort_unstable();
    format!("{head}$Periodic\n{}\n$EndPeriodic\n{tail}", lines.join("\n"))
}
