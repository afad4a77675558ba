//! Exact solutions of a block: the patch test on distorted meshes, confined (oedometric) and
//! unconfined compression.

mod common;

use common::{solver, Lcg};
use core_solver::box_mesh::{box_mesh, BoxSpec};
use core_solver::dofs::Constraints;
use core_solver::linear::LinearSystem;
use core_solver::material::LinearElastic;
use core_solver::model::{Interface, Law, Model};
use core_solver::post::nodal_tensors;
use core_solver::shape::ElementKind;

/// Linear displacement field u_i = a_i + sum_j G_ij x_j.
fn linear_field(x: [f64; 3]) -> [f64; 3] {
    let a = [1.0e-4, -2.0e-4, 0.5e-4];
    let g = [[1.0e-3, 2.0e-3, -0.5e-3], [-1.5e-3, 0.7e-3, 1.2e-3], [0.3e-3, -0.8e-3, 2.1e-3]];
    let mut u = a;
    for i in 0..3 {
        for j in 0..3 {
            u[i] += g[i][j] * x[j];
        }
    }
    u
}

/// Patch test: prescribe a linear field on the boundary of a mesh whose interior nodes are moved
/// at random (distorted, curved-edged elements); the interior must reproduce it exactly.
/// Tolerance 1e-10 relative to the largest displacement: isoparametric serendipity elements
/// contain linear fields, and the 3-point Gauss rules integrate the equilibrium of a constant
/// stress exactly (DESIGN.md 5: "patch test (exact)"); what remains is round-off.
fn patch_test(kind: ElementKind, cells: [usize; 3]) {
    let mut mesh = box_mesh(&BoxSpec { kind, size: [1.0, 0.8, 0.6], cells, grading: 1.5 });
    let dim = mesh.dim();
    let boundary: std::collections::BTreeSet<usize> = mesh.node_sets.values().flat_map(|s| s.iter().copied()).collect();
    let mut rng = Lcg(42);
    let h = 0.6 / cells[0].max(cells[1]) as f64;
    for n in 0..mesh.node_count() {
        if !boundary.contains(&n) {
            for c in 0..dim {
                mesh.coords[n][c] += 0.15 * h * rng.next();
            }
        }
    }
    mesh.validate().expect("the distorted mesh is still valid");
    check_patch(mesh, &boundary, &format!("{kind:?}"));
}

/// Prescribes the linear field on the `boundary` nodes and checks every node and the stress.
fn check_patch(mesh: core_solver::mesh::Mesh, boundary: &std::collections::BTreeSet<usize>, kind: &str) {
    let dim = mesh.dim();
    assert!(boundary.len() < mesh.node_count(), "{kind}: the patch has interior nodes");
    let mut constraints = Constraints::new(dim, mesh.node_count());
    for &n in boundary {
        let u = linear_field(mesh.coords[n]);
        for (c, uc) in u.iter().enumerate().take(dim) {
            constraints.prescribe(n, c, *uc).expect("consistent");
        }
    }
    let material = LinearElastic { e: 1.0e7, nu: 0.3 };
    let dofs = constraints.into_dof_map();
    let system = LinearSystem::new(&mesh, &material, dofs.clone()).expect("factorizes");
    let u = system.solve(&vec![0.0; dim * mesh.node_count()]);
    let scale = u.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let mut worst = 0.0_f64;
    for n in 0..mesh.node_count() {
        let exact = linear_field(mesh.coords[n]);
        for c in 0..dim {
            worst = worst.max((u[dim * n + c] - exact[c]).abs() / scale);
        }
    }
    eprintln!("{kind}: patch test error {worst:.2e} of the largest displacement");
    assert!(worst < 1e-10, "{kind}: patch test error {worst:e}");
    // The stress is the constant D eps of the field, at every node.
    let model = Model {
        mesh,
        dofs,
        material,
        law: Law::Linear,
        interface: Interface { nodes: vec![], faces: vec![], load: Default::default(), opening: vec![0.0, 1.0, 0.0] },
    };
    let t = nodal_tensors(&model, &u);
    let g = |i: usize, j: usize| linear_field(unit(j))[i] - linear_field([0.0; 3])[i];
    let exx = g(0, 0);
    let eyy = g(1, 1);
    let ezz = if dim == 3 { g(2, 2) } else { 0.0 };
    let sxx = material.lambda() * (exx + eyy + ezz) + 2.0 * material.mu() * exx;
    for s in &t.stress {
        assert!((s[0] - sxx).abs() < 1e-8 * sxx.abs(), "{kind}: sxx {} vs {sxx}", s[0]);
    }
}

fn unit(j: usize) -> [f64; 3] {
    let mut x = [0.0; 3];
    x[j] = 1.0;
    x
}

#[test]
fn patch_test_quad8_distorted() {
    patch_test(ElementKind::Quad8, [5, 4, 0]);
}

#[test]
fn patch_test_hex20_distorted() {
    patch_test(ElementKind::Hex20, [3, 3, 2]);
}

/// Tet10 on an unstructured Gmsh mesh (straight edges: the 4-point rule integrates the
/// equilibrium of a constant stress exactly there, as CalculiX's C3D10). The boundary is every
/// physical surface; "core" is the volume group.
#[test]
fn patch_test_tet10_gmsh() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/block_tet10_r1.msh");
    let mesh = core_solver::msh::read_mesh(&path).expect("reads");
    assert_eq!(mesh.kind, ElementKind::Tet10);
    mesh.validate().expect("valid");
    let boundary =
        mesh.node_sets.iter().filter(|(name, _)| *name != "core").flat_map(|(_, s)| s.iter().copied()).collect();
    check_patch(mesh, &boundary, "Tet10");
}

const E: f64 = 1.0e7;
const NU: f64 = 0.3;
const S: f64 = 1.0e5;

fn oedometric() -> f64 {
    E * (1.0 - NU) / ((1.0 + NU) * (1.0 - 2.0 * NU))
}

/// Vertical displacements of the top surface under a uniform pressure `S`.
fn top_uy(core: &str) -> Vec<f64> {
    let s = solver(core);
    let mut s = s;
    let forces = s.pressure_forces(|_| S);
    let u = s.solve(&forces).expect("linear solve");
    s.interface_values(&u).chunks(s.dim()).map(|c| c[1]).collect()
}

/// Confined compression: u = s h / M_oed, M_oed = E (1-nu)/((1+nu)(1-2nu)) (DESIGN.md 5);
/// linear fields are exact in these elements, so 1e-8 relative leaves room for round-off only.
#[test]
fn confined_compression_2d_and_3d() {
    let h = 0.02;
    let expected = -S * h / oedometric();
    let two_d = format!(
        "geometry = {{ length = 0.2, height = {h} }}\nmaterial = {{ kind = \"linear\", e = {E}, nu = {NU} }}\n\
         mesh = {{ nx = 20, ny = 4, grading = 3.0 }}\nsupports = {{ bottom = \"symmetry\", left = \"roller\", right = \"roller\" }}"
    );
    let three_d = format!(
        "geometry = {{ length = 0.1, height = {h}, width = 0.05 }}\nmaterial = {{ kind = \"linear\", e = {E}, nu = {NU} }}\n\
         mesh = {{ nx = 4, ny = 3, nz = 2, element = \"hex20\" }}\n\
         supports = {{ bottom = \"symmetry\", left = \"roller\", right = \"roller\", front = \"roller\", back = \"roller\" }}"
    );
    for core in [two_d, three_d] {
        for uy in top_uy(&core) {
            assert!(((uy - expected) / expected).abs() < 1e-8, "uy = {uy:e}, expected {expected:e}");
        }
    }
}

/// Unconfined compression: uniaxial stress, u = s h / E in 3D; in plane strain the
/// out-of-plane constraint stiffens it to u = s h (1 - nu^2) / E (Hooke's law with eps_zz = 0).
#[test]
fn unconfined_compression_2d_and_3d() {
    let h = 0.03;
    let two_d = format!(
        "geometry = {{ length = 0.1, height = {h} }}\nmaterial = {{ kind = \"linear\", e = {E}, nu = {NU} }}\n\
         mesh = {{ nx = 5, ny = 3 }}\nsupports = {{ bottom = \"symmetry\", left = \"symmetry\" }}"
    );
    let three_d = format!(
        "geometry = {{ length = 0.1, height = {h}, width = 0.05 }}\nmaterial = {{ kind = \"linear\", e = {E}, nu = {NU} }}\n\
         mesh = {{ nx = 3, ny = 2, nz = 2, element = \"hex20\" }}\nsupports = {{ bottom = \"symmetry\", left = \"symmetry\", front = \"symmetry\" }}"
    );
    for (core, expected) in [(two_d, -S * h * (1.0 - NU * NU) / E), (three_d, -S * h / E)] {
        for uy in top_uy(&core) {
            assert!(((uy - expected) / expected).abs() < 1e-8, "uy = {uy:e}, expected {expected:e}");
        }
    }
}
