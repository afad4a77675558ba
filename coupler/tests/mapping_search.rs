//! The R-tree candidate search finds the same nearest elements as a brute-force scan.
//!
//! Random element soups (overlapping, degenerate and sliver elements included) and random query
//! points, inside and outside the soup. The k nearest distances from the tree must equal the k
//! smallest brute-force distances: nearest-projection tries the 4 nearest candidates, so the
//! whole candidate list matters, not only the first. Distances are the same function evaluated on
//! the same data, so they agree to rounding; 1e-12 (absolute, coordinates are O(1)) is far below
//! the gap between distinct elements' distances that a wrong search would produce.

use coupler::mapping::geometry::{distance_2, lift, point_segment_distance_2, point_triangle_distance_2, Point};
use coupler::mapping::index::{Hit, ProjectionIndex};
use coupler::mapping::CANDIDATES;
use proptest::prelude::*;
use proptest::test_runner::RngSeed;
use protocol::mesh::{Elements, InterfaceMesh};

const TOL: f64 = 1e-12;

fn config() -> ProptestConfig {
    ProptestConfig {
        cases: 96,
        rng_seed: RngSeed::Fixed(0x5eed_2026_1213),
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

fn coords(dim: usize, max_vertices: usize) -> impl Strategy<Value = Vec<f64>> {
    (3..max_vertices).prop_flat_map(move |n| prop::collection::vec(-1.0..1.0f64, n * dim))
}

fn queries(dim: usize) -> impl Strategy<Value = Vec<Point>> {
    prop::collection::vec(prop::collection::vec(-1.5..1.5f64, dim), 1..12)
        .prop_map(|qs| qs.iter().map(|q| lift(q)).collect())
}

fn index_tuples<const N: usize>(max: usize) -> impl Strategy<Value = Vec<[u32; N]>> {
    prop::collection::vec(prop::array::uniform::<_, N>(0..1000u32), 1..max)
}

fn mesh(dim: u8, coords: Vec<f64>, elements: Elements) -> InterfaceMesh {
    let n = (coords.len() / dim as usize) as u32;
    let wrap = |v: u32| v % n;
    let elements = match elements {
        Elements::Edges(e) => Elements::Edges(e.into_iter().map(|x| x.map(wrap)).collect()),
        Elements::Triangles(t) => Elements::Triangles(t.into_iter().map(|x| x.map(wrap)).collect()),
        Elements::Quads(q) => Elements::Quads(q.into_iter().map(|x| x.map(wrap)).collect()),
        Elements::None => Elements::None,
    };
    InterfaceMesh { name: "soup".into(), dim, coords, elements }
}

fn assert_same_candidates(tree: Vec<Hit>, mut brute: Vec<f64>, p: &Point) -> Result<(), TestCaseError> {
    brute.sort_by(f64::total_cmp);
    brute.truncate(CANDIDATES);
    prop_assert_eq!(tree.len(), brute.len());
    for (k, (hit, d)) in tree.iter().zip(&brute).enumerate() {
        prop_assert!(
            (hit.distance - d).abs() <= TOL,
            "query {:?}: candidate {} at {} but brute force has {}",
            p,
            k,
            hit.distance,
            d
        );
    }
    Ok(())
}

fn check_triangles(index: &ProjectionIndex, qs: &[Point]) -> Result<(), TestCaseError> {
    for p in qs {
        let tree: Vec<Hit> = index.nearest_triangles(p).take(CANDIDATES).collect();
        let brute = index
            .triangles()
            .iter()
            .map(|t| point_triangle_distance_2(p, &t.corners[0], &t.corners[1], &t.corners[2]).sqrt())
            .collect();
        assert_same_candidates(tree, brute, p)?;
    }
    Ok(())
}

fn check_segments(index: &ProjectionIndex, qs: &[Point]) -> Result<(), TestCaseError> {
    for p in qs {
        let tree: Vec<Hit> = index.nearest_segments(p).take(CANDIDATES).collect();
        let brute =
            index.segments().iter().map(|s| point_segment_distance_2(p, &s.corners[0], &s.corners[1]).sqrt()).collect();
        assert_same_candidates(tree, brute, p)?;
    }
    Ok(())
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn nearest_triangles_match_brute_force(c in coords(3, 40), t in index_tuples::<3>(60), qs in queries(3)) {
        let m = mesh(3, c, Elements::Triangles(t));
        let index = ProjectionIndex::new(&m).expect("3D triangles are indexable");
        check_triangles(&index, &qs)?;
        check_segments(&index, &qs)?;
    }

    #[test]
    fn nearest_quad_halves_match_brute_force(c in coords(3, 40), q in index_tuples::<4>(40), qs in queries(3)) {
        let m = mesh(3, c, Elements::Quads(q));
        let index = ProjectionIndex::new(&m).expect("3D quads are indexable");
        check_triangles(&index, &qs)?;
        check_segments(&index, &qs)?;
    }

    #[test]
    fn nearest_segments_match_brute_force_2d(c in coords(2, 40), e in index_tuples::<2>(60), qs in queries(2)) {
        let m = mesh(2, c, Elements::Edges(e));
        let index = ProjectionIndex::new(&m).expect("2D edges are indexable");
        check_segments(&index, &qs)?;
    }

    #[test]
    fn nearest_vertex_matches_brute_force(c in coords(3, 60), qs in queries(3)) {
        let m = mesh(3, c, Elements::None);
        let index = ProjectionIndex::new(&m).expect("a point cloud is indexable");
        for p in &qs {
            let hit = index.nearest_vertex(p).expect("cloud has vertices");
            let best = (0..m.vertex_count())
                .map(|i| distance_2(p, &lift(m.vertex(i))).sqrt())
                .fold(f64::INFINITY, f64::min);
            prop_assert!((hit.distance - best).abs() <= TOL);
            prop_assert!((distance_2(p, &lift(m.vertex(hit.index))).sqrt() - best).abs() <= TOL);
        }
    }
}
