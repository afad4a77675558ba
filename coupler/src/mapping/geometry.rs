//! Point-to-segment and point-to-triangle geometry. Everything works in 3D; 2D points get z = 0.

/// A point in space; 2D meshes use z = 0.
pub type Point = [f64; 3];

/// Sine squared of the smallest angle below which a triangle counts as degenerate (no plane).
const DEGENERATE_SIN2: f64 = 1e-24;

/// Lifts `dim` coordinates (2 or 3) into a 3D point.
pub fn lift(coords: &[f64]) -> Point {
    let mut p = [0.0; 3];
    for (slot, c) in p.iter_mut().zip(coords) {
        *slot = *c;
    }
    p
}

fn sub(a: &Point, b: &Point) -> Point {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn dot(a: &Point, b: &Point) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Squared Euclidean distance.
pub fn distance_2(a: &Point, b: &Point) -> f64 {
    let d = sub(a, b);
    dot(&d, &d)
}

/// The point `sum_k weights[k] * corners[k]`.
pub fn combine(corners: &[Point], weights: &[f64]) -> Point {
    let mut p = [0.0; 3];
    for (c, w) in corners.iter().zip(weights) {
        for (pk, ck) in p.iter_mut().zip(c) {
            *pk += w * ck;
        }
    }
    p
}

/// Parameter t of the orthogonal projection of `p` onto the line through `a` (t = 0) and `b`
/// (t = 1), unclamped; `None` if the segment has zero length.
pub fn segment_parameter(p: &Point, a: &Point, b: &Point) -> Option<f64> {
    let ab = sub(b, a);
    let length_2 = dot(&ab, &ab);
    (length_2 > 0.0).then(|| dot(&sub(p, a), &ab) / length_2)
}

/// Squared distance from `p` to the closed segment `a b`.
pub fn point_segment_distance_2(p: &Point, a: &Point, b: &Point) -> f64 {
    match segment_parameter(p, a, b) {
        None => distance_2(p, a),
        Some(t) => {
            let t = t.clamp(0.0, 1.0);
            distance_2(p, &combine(&[*a, *b], &[1.0 - t, t]))
        }
    }
}

/// Barycentric coordinates (for a, b, c) of the orthogonal projection of `p` onto the plane of the
/// triangle, unclamped; `None` if the triangle is degenerate (collinear or coincident corners).
pub fn triangle_barycentric(p: &Point, a: &Point, b: &Point, c: &Point) -> Option<[f64; 3]> {
    let v0 = sub(b, a);
    let v1 = sub(c, a);
    let v2 = sub(p, a);
    let d00 = dot(&v0, &v0);
    let d01 = dot(&v0, &v1);
    let d11 = dot(&v1, &v1);
    let d20 = dot(&v2, &v0);
    let d21 = dot(&v2, &v1);
    let denom = d00 * d11 - d01 * d01;
    // Also catches zero-length sides (d00 or d11 = 0 makes both sides 0).
    if denom <= DEGENERATE_SIN2 * d00 * d11 {
        return None;
    }
    let wb = (d11 * d20 - d01 * d21) / denom;
    let wc = (d00 * d21 - d01 * d20) / denom;
    Some([1.0 - wb - wc, wb, wc])
}

/// Squared distance from `p` to the closed triangle `a b c` (a degenerate one counts as its edges).
pub fn point_triangle_distance_2(p: &Point, a: &Point, b: &Point, c: &Point) -> f64 {
    match triangle_barycentric(p, a, b, c) {
        Some(w) if w.iter().all(|&x| x >= 0.0) => distance_2(p, &combine(&[*a, *b, *c], &w)),
        // The projection is outside (or there is no plane): the closest point is on the boundary.
        _ => point_segment_distance_2(p, a, b)
            .min(point_segment_distance_2(p, b, c))
            .min(point_segment_distance_2(p, c, a)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // Exact values by hand; tolerance 1e-15 covers one rounding per operation at unit scale.
    const TOL: f64 = 1e-15;
    const A: Point = [0.0, 0.0, 0.0];
    const B: Point = [2.0, 0.0, 0.0];
    const C: Point = [0.0, 2.0, 0.0];

    #[test]
    fn above_the_interior_the_distance_is_the_height() {
        let d2 = point_triangle_distance_2(&[0.5, 0.5, 3.0], &A, &B, &C);
        assert!((d2 - 9.0).abs() < TOL);
        let w = triangle_barycentric(&[0.5, 0.5, 3.0], &A, &B, &C).expect("regular triangle");
        assert!((w[0] - 0.5).abs() < TOL && (w[1] - 0.25).abs() < TOL && (w[2] - 0.25).abs() < TOL);
    }

    #[test]
    fn beyond_an_edge_the_closest_point_is_on_that_edge() {
        // Beyond the hypotenuse x + y = 2 at (1.5, 1.5, 0): closest point (1, 1, 0), distance^2 = 0.5.
        let d2 = point_triangle_distance_2(&[1.5, 1.5, 0.0], &A, &B, &C);
        assert!((d2 - 0.5).abs() < TOL);
    }

    #[test]
    fn beyond_a_corner_the_closest_point_is_the_corner() {
        let d2 = point_triangle_distance_2(&[-1.0, -2.0, 2.0], &A, &B, &C);
        assert!((d2 - 9.0).abs() < TOL);
    }

    #[test]
    fn degenerate_triangle_is_measured_as_its_edges() {
        let d2 = point_triangle_distance_2(&[1.0, 1.0, 0.0], &A, &B, &[1.0, 0.0, 0.0]);
        assert!(triangle_barycentric(&[1.0, 1.0, 0.0], &A, &B, &[1.0, 0.0, 0.0]).is_none());
        assert!((d2 - 1.0).abs() < TOL);
    }

    #[test]
    fn segment_distance_clamps_to_the_ends() {
        assert!((point_segment_distance_2(&[1.0, 1.0, 0.0], &A, &B) - 1.0).abs() < TOL);
        assert!((point_segment_distance_2(&[3.0, 1.0, 0.0], &A, &B) - 2.0).abs() < TOL);
        assert_eq!(segment_parameter(&[3.0, 1.0, 0.0], &A, &B), Some(1.5));
        assert_eq!(segment_parameter(&[3.0, 1.0, 0.0], &A, &A), None);
    }
}
