//! Conformance of every mapping method x constraint x dimension on non-matching meshes.
//!
//! Oracles: a consistent operator reproduces constants (rows sum to 1) and, for nearest-projection
//! on a piecewise-linear interface, linear fields (linear interpolation is exact for linear
//! functions); a conservative operator keeps the sum (its columns sum to 1) and is by definition the
//! transpose of the consistent operator built the other way; matching meshes give the identity;
//! vertices outside the source mesh take the value documented in `coupler::mapping`.
//!
//! Tolerances: 1e-12 relative. The operations are a few dozen additions and multiplications of
//! O(1) numbers per value (rounding ~1e-16 each), so 1e-12 leaves a margin of 1e3 while still
//! catching any wrong weight (a wrong weight errs by the mesh spacing, 1e-3 or more).

use coupler::mapping::{build_mapping, Constraint, Mapping, MappingMethod, SparseOperator};
use protocol::mesh::{Elements, InterfaceMesh};

const REL_TOL: f64 = 1e-12;

type Vec3 = [f64; 3];

fn add(a: Vec3, b: Vec3, s: f64) -> Vec3 {
    [a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2]]
}

fn normalized(a: Vec3) -> Vec3 {
    let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    [a[0] / n, a[1] / n, a[2] / n]
}

fn cross(a: Vec3, b: Vec3) -> Vec3 {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

fn dot(a: Vec3, b: Vec3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn lerp(a: Vec3, b: Vec3, t: f64) -> Vec3 {
    [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), a[2] + t * (b[2] - a[2])]
}

fn point(mesh: &InterfaceMesh, i: usize) -> Vec3 {
    let v = mesh.vertex(i);
    [v[0], v[1], if v.len() == 3 { v[2] } else { 0.0 }]
}

fn mesh_from_points(name: &str, dim: u8, points: &[Vec3], elements: Elements) -> InterfaceMesh {
    let coords = points.iter().flat_map(|p| p[..dim as usize].to_vec()).collect();
    InterfaceMesh { name: name.into(), dim, coords, elements }
}

// ---------------------------------------------------------------------------------------------
// 2D: two polylines along the same kinked curve, different (graded) spacing, one numbered backwards.

/// Kinks of the curve: up to a convex peak at K1, down to a valley at K2, up to the end.
const KINKS: [Vec3; 4] = [[0.0, 0.0, 0.0], [0.08, 0.01, 0.0], [0.15, -0.005, 0.0], [0.2, 0.0, 0.0]];

fn polyline(name: &str, interior_per_segment: &[usize], grading: f64, reversed: bool) -> InterfaceMesh {
    let mut points = vec![KINKS[0]];
    for (k, &n) in interior_per_segment.iter().enumerate() {
        for j in 1..=n + 1 {
            let t = (j as f64 / (n + 1) as f64).powf(grading);
            points.push(if j == n + 1 { KINKS[k + 1] } else { lerp(KINKS[k], KINKS[k + 1], t) });
        }
    }
    if reversed {
        points.reverse();
    }
    let edges = (0..points.len() as u32 - 1).map(|i| [i, i + 1]).collect();
    mesh_from_points(name, 2, &points, Elements::Edges(edges))
}

// ---------------------------------------------------------------------------------------------
// 3D: two meshes of the same tilted rectangle, quads (coarse) and triangles (fine), graded grids.

struct Plane {
    origin: Vec3,
    e1: Vec3,
    e2: Vec3,
    normal: Vec3,
}

const PATCH_U: f64 = 0.2;
const PATCH_V: f64 = 0.1;

fn plane() -> Plane {
    let e1 = normalized([1.0, 0.3, 0.2]);
    let a = [0.0, 1.0, -0.4];
    let e2 = normalized(add(a, e1, -dot(a, e1)));
    Plane { origin: [0.1, 0.2, 0.3], e1, e2, normal: cross(e1, e2) }
}

impl Plane {
    fn at(&self, u: f64, v: f64) -> Vec3 {
        add(add(self.origin, self.e1, u), self.e2, v)
    }
}

fn grid_points(nu: usize, nv: usize, grading: f64) -> Vec<Vec3> {
    let p = plane();
    let mut points = Vec::new();
    for j in 0..=nv {
        for i in 0..=nu {
            let u = PATCH_U * (i as f64 / nu as f64).powf(grading);
            let v = PATCH_V * (j as f64 / nv as f64).powf(1.0 / grading);
            points.push(p.at(u, v));
        }
    }
    points
}

fn quad_patch(name: &str, nu: usize, nv: usize, grading: f64) -> InterfaceMesh {
    let id = |i: usize, j: usize| (j * (nu + 1) + i) as u32;
    let quads =
        (0..nv).flat_map(|j| (0..nu).map(move |i| [id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)])).collect();
    mesh_from_points(name, 3, &grid_points(nu, nv, grading), Elements::Quads(quads))
}

/// Every cell split along its (i, j) -> (i + 1, j + 1) diagonal.
fn triangle_patch(name: &str, nu: usize, nv: usize, grading: f64) -> InterfaceMesh {
    let id = |i: usize, j: usize| (j * (nu + 1) + i) as u32;
    let triangles = (0..nv)
        .flat_map(|j| {
            (0..nu).flat_map(move |i| {
                [[id(i, j), id(i + 1, j), id(i + 1, j + 1)], [id(i, j), id(i + 1, j + 1), id(i, j + 1)]]
            })
        })
        .collect();
    mesh_from_points(name, 3, &grid_points(nu, nv, grading), Elements::Triangles(triangles))
}

/// The coarse and the fine interface mesh of a dimension.
fn meshes(dim: u8) -> (InterfaceMesh, InterfaceMesh) {
    match dim {
        2 => (polyline("coarse", &[2, 1, 1], 1.0, true), polyline("fine", &[6, 5, 3], 1.3, false)),
        _ => (quad_patch("coarse", 5, 3, 1.15), triangle_patch("fine", 9, 7, 0.9)),
    }
}

// ---------------------------------------------------------------------------------------------
// Outside points and where the documented fallback takes their value from.

struct Outside {
    points: Vec<Vec3>,
    /// For nearest-projection: the point whose (linearly interpolated) value each one takes.
    np_source: Vec<Vec3>,
    np_edge_fallbacks: usize,
    np_vertex_fallbacks: usize,
}

fn outside(dim: u8) -> Outside {
    if dim == 2 {
        let first = normalized(add(KINKS[1], KINKS[0], -1.0));
        let last = normalized(add(KINKS[3], KINKS[2], -1.0));
        Outside {
            points: vec![
                // Before the start, off to the side: the start vertex.
                add(add(KINKS[0], first, -0.02), [-first[1], first[0], 0.0], 0.005),
                // After the end: the end vertex.
                add(add(KINKS[3], last, 0.03), [-last[1], last[0], 0.0], -0.004),
                // Above the convex peak, outside both adjacent segments' normal bands: the peak.
                add(KINKS[1], [0.0, 1.0, 0.0], 0.01),
            ],
            np_source: vec![KINKS[0], KINKS[3], KINKS[1]],
            np_edge_fallbacks: 0,
            np_vertex_fallbacks: 3,
        }
    } else {
        let p = plane();
        Outside {
            points: vec![
                // Beyond the boundary edge v = 0, above the plane: the foot on that edge.
                add(p.at(0.07, -0.01), p.normal, 0.003),
                // Beyond the corner (u, v) = (PATCH_U, PATCH_V), below the plane: the corner.
                add(p.at(PATCH_U + 0.01, PATCH_V + 0.02), p.normal, -0.002),
            ],
            np_source: vec![p.at(0.07, 0.0), p.at(PATCH_U, PATCH_V)],
            np_edge_fallbacks: 1,
            np_vertex_fallbacks: 1,
        }
    }
}

fn nearest_vertex_brute_force(mesh: &InterfaceMesh, p: Vec3) -> Vec3 {
    let d2 = |q: Vec3| dot(add(q, p, -1.0), add(q, p, -1.0));
    (0..mesh.vertex_count())
        .map(|i| point(mesh, i))
        .min_by(|a, b| d2(*a).total_cmp(&d2(*b)))
        .expect("mesh has vertices")
}

// ---------------------------------------------------------------------------------------------
// Fields and checks.

/// A linear vector field, `dim` components, different coefficients per component.
fn linear_field(dim: u8, x: Vec3) -> Vec<f64> {
    (0..dim as usize)
        .map(|c| {
            let c = c as f64;
            (1.5 - c) + (2.0 + c) * x[0] - (3.0 - 0.5 * c) * x[1] + (0.7 + c) * x[2]
        })
        .collect()
}

fn sample(mesh: &InterfaceMesh, f: impl Fn(Vec3) -> Vec<f64>) -> Vec<f64> {
    (0..mesh.vertex_count()).flat_map(|i| f(point(mesh, i))).collect()
}

fn assert_close(actual: &[f64], expected: &[f64], scale: f64, what: &str) {
    assert_eq!(actual.len(), expected.len(), "{what}: lengths");
    for (k, (a, e)) in actual.iter().zip(expected).enumerate() {
        assert!((a - e).abs() <= REL_TOL * scale, "{what}: value {k} is {a}, expected {e} (scale {scale})");
    }
}

fn max_abs(values: &[f64]) -> f64 {
    values.iter().fold(0.0, |m, v| m.max(v.abs()))
}

fn map(mapping: &Mapping, input: &[f64], components: usize) -> Vec<f64> {
    let mut out = vec![f64::NAN; mapping.operator().rows() * components];
    mapping.apply(input, components, &mut out).expect("field sizes match the meshes");
    out
}

fn check_consistent(method: MappingMethod, from: &InterfaceMesh, to: &InterfaceMesh, m: &Mapping) {
    let dim = from.dim;
    let what = format!("{method} consistent {} -> {}", from.name, to.name);
    for i in 0..m.operator().rows() {
        let sum: f64 = m.operator().row(i).1.iter().sum();
        assert!((sum - 1.0).abs() <= REL_TOL, "{what}: row {i} sums to {sum}");
    }
    let constant: Vec<f64> = (0..from.vertex_count()).flat_map(|_| [4.25, -1.5]).collect();
    let expected: Vec<f64> = (0..to.vertex_count()).flat_map(|_| [4.25, -1.5]).collect();
    assert_close(&map(m, &constant, 2), &expected, 4.25, &format!("{what}: constant"));
    match method {
        MappingMethod::NearestProjection => {
            let mapped = map(m, &sample(from, |x| linear_field(dim, x)), dim as usize);
            let exact = sample(to, |x| linear_field(dim, x));
            assert_close(&mapped, &exact, max_abs(&exact), &format!("{what}: linear field"));
            assert_eq!(m.stats().fallback_vertices(), 0, "{what}: {}", m.stats());
        }
        MappingMethod::NearestNeighbor => {
            // Each row is weight 1 on a vertex as near as the brute-force nearest one (distances
            // are compared, so that a tie between two vertices cannot fail the test).
            let mapped = map(m, &from.coords, dim as usize);
            for i in 0..to.vertex_count() {
                let (cols, weights) = m.operator().row(i);
                assert_eq!((cols.len(), weights), (1, &[1.0][..]), "{what}: row {i}");
                let p = point(to, i);
                let q = nearest_vertex_brute_force(from, p);
                let mut got = [0.0; 3];
                got[..dim as usize].copy_from_slice(&mapped[i * dim as usize..(i + 1) * dim as usize]);
                let (d_got, d_best) = (distance(p, got), distance(p, q));
                assert!(
                    (d_got - d_best).abs() <= REL_TOL * d_best.max(1.0),
                    "{what}: vertex {i} at {d_got}, nearest {d_best}"
                );
            }
        }
    }
}

fn distance(a: Vec3, b: Vec3) -> f64 {
    let d = add(a, b, -1.0);
    dot(d, d).sqrt()
}

fn check_conservative(method: MappingMethod, from: &InterfaceMesh, to: &InterfaceMesh, m: &Mapping) {
    let dim = from.dim as usize;
    let what = format!("{method} conservative {} -> {}", from.name, to.name);
    let forces: Vec<f64> = (0..from.vertex_count() * dim).map(|k| ((k * 7919) % 97) as f64 - 40.0).collect();
    let mapped = map(m, &forces, dim);
    for c in 0..dim {
        let total_in: f64 = forces.iter().skip(c).step_by(dim).sum();
        let total_out: f64 = mapped.iter().skip(c).step_by(dim).sum();
        let scale: f64 = forces.iter().skip(c).step_by(dim).map(|f| f.abs()).sum();
        assert!(
            (total_out - total_in).abs() <= REL_TOL * scale,
            "{what}: component {c} total {total_out} != {total_in}"
        );
    }
    let reverse = build_mapping(method, Constraint::Consistent, to, from).expect("reverse consistent builds");
    assert_eq!(*m.operator(), reverse.operator().transpose(), "{what}: not the transposed consistent operator");
}

fn check_identity(method: MappingMethod, constraint: Constraint, mesh: &InterfaceMesh) {
    let copy = InterfaceMesh { name: format!("{}-copy", mesh.name), ..mesh.clone() };
    let m = build_mapping(method, constraint, mesh, &copy).expect("matching meshes build");
    let op = m.operator();
    assert_eq!((op.rows(), op.cols()), (mesh.vertex_count(), mesh.vertex_count()));
    for i in 0..op.rows() {
        for (&j, &w) in op.row(i).0.iter().zip(op.row(i).1) {
            let expected = if i == j { 1.0 } else { 0.0 };
            assert!((w - expected).abs() <= REL_TOL, "{method} {constraint} identity: entry ({i},{j}) = {w}");
        }
        assert!(op.get(i, i) != 0.0, "{method} {constraint} identity: no diagonal entry in row {i}");
    }
}

fn check_fallback(method: MappingMethod, constraint: Constraint, source: &InterfaceMesh) {
    let dim = source.dim;
    let out = outside(dim);
    let cloud = mesh_from_points("outside", dim, &out.points, Elements::None);
    let expected_source: Vec<Vec3> = match method {
        MappingMethod::NearestProjection => out.np_source.clone(),
        MappingMethod::NearestNeighbor => out.points.iter().map(|p| nearest_vertex_brute_force(source, *p)).collect(),
    };
    let what = format!("{method} {constraint} fallback on {}", source.name);
    let m = match constraint {
        Constraint::Consistent => build_mapping(method, constraint, source, &cloud),
        Constraint::Conservative => build_mapping(method, constraint, &cloud, source),
    }
    .expect("outside cloud builds");
    for (i, q) in expected_source.iter().enumerate() {
        // The point the outside vertex takes its value from (consistent: the weights of its row;
        // conservative: where its force goes, the same weights in its column).
        let weights: Vec<(usize, f64)> = match constraint {
            Constraint::Consistent => {
                m.operator().row(i).0.iter().copied().zip(m.operator().row(i).1.iter().copied()).collect()
            }
            Constraint::Conservative => {
                (0..m.operator().rows()).map(|r| (r, m.operator().get(r, i))).filter(|e| e.1 != 0.0).collect()
            }
        };
        assert!(weights.iter().all(|&(_, w)| w >= 0.0), "{what}: negative weight at vertex {i}: {weights:?}");
        let mut used = [0.0; 3];
        for &(j, w) in &weights {
            used = add(used, point(source, j), w);
        }
        assert_close(&used, q, 1.0, &format!("{what}: outside vertex {i}"));
    }
    if method == MappingMethod::NearestProjection {
        assert_eq!(m.stats().edge_fallbacks, out.np_edge_fallbacks, "{what}: {}", m.stats());
        assert_eq!(m.stats().vertex_fallbacks, out.np_vertex_fallbacks, "{what}: {}", m.stats());
    }
}

/// The whole contract for one method x constraint x dimension.
fn conformance(method: MappingMethod, constraint: Constraint, dim: u8) {
    let (coarse, fine) = meshes(dim);
    for (from, to) in [(&coarse, &fine), (&fine, &coarse)] {
        let m = build_mapping(method, constraint, from, to).expect("conformance meshes build");
        assert_eq!((m.operator().rows(), m.operator().cols()), (to.vertex_count(), from.vertex_count()));
        assert_eq!(
            (m.method(), m.constraint(), m.from_mesh(), m.to_mesh()),
            (method, constraint, &*from.name, &*to.name)
        );
        match constraint {
            Constraint::Consistent => check_consistent(method, from, to, &m),
            Constraint::Conservative => check_conservative(method, from, to, &m),
        }
    }
    check_identity(method, constraint, &coarse);
    check_identity(method, constraint, &fine);
    check_fallback(method, constraint, &coarse);
    check_fallback(method, constraint, &fine);
}

macro_rules! conformance_tests {
    ($($name:ident: $method:ident, $constraint:ident, $dim:expr;)*) => {$(
        #[test]
        fn $name() {
            conformance(MappingMethod::$method, Constraint::$constraint, $dim);
        }
    )*};
}

conformance_tests! {
    nearest_neighbor_consistent_2d: NearestNeighbor, Consistent, 2;
    nearest_neighbor_consistent_3d: NearestNeighbor, Consistent, 3;
    nearest_neighbor_conservative_2d: NearestNeighbor, Conservative, 2;
    nearest_neighbor_conservative_3d: NearestNeighbor, Conservative, 3;
    nearest_projection_consistent_2d: NearestProjection, Consistent, 2;
    nearest_projection_consistent_3d: NearestProjection, Consistent, 3;
    nearest_projection_conservative_2d: NearestProjection, Conservative, 2;
    nearest_projection_conservative_3d: NearestProjection, Conservative, 3;
}

/// The identity check itself must be able to fail: a permuted copy is not the identity.
#[test]
fn permuted_copy_is_a_permutation_not_the_identity() {
    let (coarse, _) = meshes(2);
    let n = coarse.vertex_count();
    let mut reversed = coarse.clone();
    reversed.name = "reversed".into();
    reversed.coords = (0..n).rev().flat_map(|i| coarse.vertex(i).to_vec()).collect();
    reversed.elements = Elements::Edges((0..n as u32 - 1).map(|i| [i, i + 1]).collect());
    let m =
        build_mapping(MappingMethod::NearestProjection, Constraint::Consistent, &coarse, &reversed).expect("builds");
    let expected: SparseOperator = SparseOperator::identity(n);
    assert_ne!(*m.operator(), expected);
    for i in 0..n {
        assert!((m.operator().get(i, n - 1 - i) - 1.0).abs() <= REL_TOL);
    }
}

/// preCICE's rule (src/query/Index.cpp, findEdgeProjection): of the nearest elements whose
/// projection lies inside, the closest one is used unless the nearest vertex is closer. Corner
/// A(-1,0)-B(0,0)-C(0,-1) and a separate segment D-E at height h: outside the corner the closest
/// point of the corner is the vertex B, and P projects onto D-E inside it.
/// - P = (0.1, 0.1), D-E at y = 0.3: B is 0.141 away, D-E 0.2: the vertex B wins.
/// - P = (0.15, 0.2), D-E at y = 0.4: B is 0.25 away, D-E 0.2: the farther element D-E wins
///   (t = (0.15 - 0.05) / 0.25 = 0.4), although the corner's edges are the nearest elements.
#[test]
fn the_nearest_vertex_wins_when_it_is_closer_than_every_projection() {
    let case = |p: [f64; 3], height: f64| {
        let points = [[-1.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.05, height, 0.0], [0.3, height, 0.0]];
        let source = mesh_from_points("corner+de", 2, &points, Elements::Edges(vec![[0, 1], [1, 2], [3, 4]]));
        let target = mesh_from_points("p", 2, &[p], Elements::None);
        let m =
            build_mapping(MappingMethod::NearestProjection, Constraint::Consistent, &source, &target).expect("builds");
        (map(&m, &[0.0, 1.0, 2.0, 10.0, 20.0], 1)[0], *m.stats())
    };
    let (value, stats) = case([0.1, 0.1, 0.0], 0.3);
    assert_eq!(value, 1.0, "the vertex B (0.141) is closer than the projection on D-E (0.2)");
    assert_eq!((stats.projected, stats.vertex_fallbacks), (0, 1));
    assert!((stats.max_distance - 0.02f64.sqrt()).abs() <= REL_TOL);
    let (value, stats) = case([0.15, 0.2, 0.0], 0.4);
    assert!((value - (0.6 * 10.0 + 0.4 * 20.0)).abs() <= REL_TOL * 20.0, "got {value}");
    assert_eq!((stats.projected, stats.vertex_fallbacks), (1, 0));
    assert!((stats.max_distance - 0.2).abs() <= REL_TOL);
}

/// The same rule on faces (findTriangleProjection): a triangle whose projection contains P but
/// lies farther than the nearest vertex gives way to the edges and then to that vertex.
/// Square face z = 0 over [0,1]^2 (two triangles) and a separate triangle high above it; P just
/// outside the square's corner (1,1) but under the high triangle.
#[test]
fn a_face_projection_farther_than_the_nearest_vertex_is_not_used() {
    let points = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.5, 0.5, 2.0],
        [3.0, 0.5, 2.0],
        [0.5, 3.0, 2.0],
    ];
    let source =
        mesh_from_points("square+roof", 3, &points, Elements::Triangles(vec![[0, 1, 2], [0, 2, 3], [4, 5, 6]]));
    let value_at = |p: [f64; 3]| {
        let target = mesh_from_points("p", 3, &[p], Elements::None);
        let m =
            build_mapping(MappingMethod::NearestProjection, Constraint::Consistent, &source, &target).expect("builds");
        (map(&m, &[0.0, 1.0, 2.0, 3.0, 40.0, 50.0, 60.0], 1)[0], *m.stats())
    };
    // (1.1, 1.1, 0.1): vertex (1,1,0) at 0.173, the roof 1.9 above: the vertex's value 2
    let (value, stats) = value_at([1.1, 1.1, 0.1]);
    assert_eq!(value, 2.0);
    assert_eq!(stats.vertex_fallbacks, 1);
    // (1.1, 1.1, 1.9): the roof 0.1 above is closer than the vertex (1.9 away): interpolated there
    let (value, stats) = value_at([1.1, 1.1, 1.9]);
    assert!(value > 40.0 && value < 60.0, "roof value, got {value}");
    assert_eq!(stats.projected, 1);
}
