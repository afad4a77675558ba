//! Bad meshes and fields give errors that name what is wrong; meshes without elements degrade
//! nearest-projection to nearest-neighbor; the scene's spellings deserialize.

use coupler::mapping::{build_mapping, Constraint, MappingError, MappingMethod};
use protocol::mesh::{Elements, InterfaceMesh};

fn line(name: &str, n: usize, elements: bool) -> InterfaceMesh {
    let coords = (0..n).flat_map(|i| [i as f64 / (n - 1) as f64, 0.0]).collect();
    let elements =
        if elements { Elements::Edges((0..n as u32 - 1).map(|i| [i, i + 1]).collect()) } else { Elements::None };
    InterfaceMesh { name: name.into(), dim: 2, coords, elements }
}

#[test]
fn different_dimensions_are_an_error_naming_both_meshes() {
    let a = line("flow", 4, true);
    let b = InterfaceMesh { name: "core".into(), dim: 3, coords: vec![0.0; 9], elements: Elements::None };
    let err = build_mapping(MappingMethod::NearestNeighbor, Constraint::Consistent, &a, &b).expect_err("dims differ");
    assert_eq!(err, MappingError::DimensionMismatch { from: "flow".into(), from_dim: 2, to: "core".into(), to_dim: 3 });
    assert!(err.to_string().contains("'flow' (dim 2)") && err.to_string().contains("'core' (dim 3)"));
}

#[test]
fn invalid_mesh_is_reported_with_the_reason() {
    let mut bad = line("core", 3, true);
    bad.elements = Elements::Edges(vec![[0, 7]]);
    let err = build_mapping(MappingMethod::NearestProjection, Constraint::Consistent, &bad, &line("flow", 3, true))
        .expect_err("vertex 7 does not exist");
    match err {
        MappingError::InvalidMesh { mesh, reason } => {
            assert_eq!(mesh, "core");
            assert!(reason.contains("vertex 7"), "{reason}");
        }
        other => panic!("unexpected error {other}"),
    }
}

#[test]
fn empty_source_is_an_error() {
    let empty = InterfaceMesh { name: "core".into(), dim: 2, coords: vec![], elements: Elements::None };
    let err = build_mapping(MappingMethod::NearestNeighbor, Constraint::Conservative, &line("flow", 3, true), &empty)
        .expect_err("nothing to map onto");
    assert_eq!(err, MappingError::EmptyMesh { empty: "core".into(), other: "flow".into(), other_vertices: 3 });
}

#[test]
fn triangles_in_2d_are_rejected_for_projection() {
    let mut tri = line("core", 3, false);
    tri.elements = Elements::Triangles(vec![[0, 1, 2]]);
    let err = build_mapping(MappingMethod::NearestProjection, Constraint::Consistent, &tri, &line("flow", 5, true))
        .expect_err("2D needs edges");
    assert!(matches!(err, MappingError::UnsupportedElements { dim: 2, kind: "Triangles", .. }), "{err}");
}

#[test]
fn projection_onto_a_point_cloud_degrades_to_nearest_neighbor() {
    let cloud = line("core", 5, false);
    let target = line("flow", 9, true);
    let np = build_mapping(MappingMethod::NearestProjection, Constraint::Consistent, &cloud, &target).expect("builds");
    let nn = build_mapping(MappingMethod::NearestNeighbor, Constraint::Consistent, &cloud, &target).expect("builds");
    assert_eq!(np.operator(), nn.operator());
    assert!(np.stats().degraded_to_nearest_neighbor);
    assert_eq!(np.stats().vertex_fallbacks, 9);
    // Conservative needs elements on `to`: a cloud there degrades too.
    let cons =
        build_mapping(MappingMethod::NearestProjection, Constraint::Conservative, &target, &cloud).expect("builds");
    assert!(cons.stats().degraded_to_nearest_neighbor);
}

#[test]
fn wrong_field_length_is_an_error() {
    let m = build_mapping(
        MappingMethod::NearestProjection,
        Constraint::Consistent,
        &line("a", 4, true),
        &line("b", 6, true),
    )
    .expect("builds");
    let mut out = vec![0.0; 12];
    let err = m.apply(&[0.0; 7], 2, &mut out).expect_err("4 vertices x 2 = 8 values");
    assert_eq!(err, MappingError::FieldLength { which: "input", len: 7, expected: 8, vertices: 4, components: 2 });
}

#[test]
fn scene_spellings_deserialize() {
    #[derive(serde::Deserialize)]
    struct Spec {
        method: MappingMethod,
        constraint: Constraint,
    }
    let s: Spec = toml::from_str("method = \"nearest-projection\"\nconstraint = \"conservative\"").expect("valid");
    assert_eq!((s.method, s.constraint), (MappingMethod::NearestProjection, Constraint::Conservative));
    let s: Spec = toml::from_str("method = \"nearest-neighbor\"\nconstraint = \"consistent\"").expect("valid");
    assert_eq!((s.method, s.constraint), (MappingMethod::NearestNeighbor, Constraint::Consistent));
    assert!(toml::from_str::<Spec>("method = \"rbf\"\nconstraint = \"consistent\"").is_err());
}
