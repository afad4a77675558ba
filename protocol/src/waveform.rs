//! Time interpolation of coupling data inside a window, as preCICE 3's waveforms.
//!
//! A field's samples carry relative times tau in [0, 1] of their window (0 = start, 1 = end).
//! Reading at tau follows preCICE's `time::Storage::sample`: the degree used is the requested
//! one, at most (number of samples - 1); degree 0 returns the first sample at or after tau
//! (piecewise constant, the window-end value when only start and end are known); a stored
//! instant is returned as it is; otherwise an interpolating B-spline of that degree through
//! all samples (knots by averaging, as Eigen's `SplineFitting` that preCICE uses), so degree 1
//! is piecewise linear.

use nalgebra::DMatrix;

/// The highest waveform degree (preCICE's `Time::MAX_WAVEFORM_DEGREE`).
pub const MAX_DEGREE: u8 = 3;

/// Two relative times closer than this are the same instant (preCICE compares times with an
/// absolute 1e-14 on seconds; relative times of a window are of order one).
pub const SAME_TIME: f64 = 1e-12;

/// The values of a field at one relative time of its window.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// Relative time in the window, 0 (start) ..= 1 (end).
    pub time: f64,
    pub values: Vec<f64>,
}

/// Why samples cannot be interpolated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WaveformError {
    #[error("sample times must rise strictly inside 0 ..= 1; got {times:?}")]
    Times { times: Vec<f64> },
    #[error("samples have different sizes ({first} and {other} values)")]
    Sizes { first: usize, other: usize },
    #[error("relative time {tau} is outside the samples' range {from} ..= {to} (no extrapolation)")]
    Outside { tau: f64, from: f64, to: f64 },
    #[error("waveform degree {0} is above the maximum {MAX_DEGREE}")]
    Degree(u8),
}

/// Checks that `times` rise strictly and lie in 0 ..= 1.
pub fn check_times(times: &[f64]) -> Result<(), WaveformError> {
    let inside = times.iter().all(|t| t.is_finite() && (0.0..=1.0).contains(t));
    let rising = times.windows(2).all(|w| w[1] - w[0] > SAME_TIME);
    if inside && rising {
        Ok(())
    } else {
        Err(WaveformError::Times { times: times.to_vec() })
    }
}

/// The value at relative time `tau` of the samples `(times[i], values[i])`, interpolated with
/// `degree` (see the module comment). `times` must rise strictly.
pub fn sample_at(times: &[f64], values: &[&[f64]], degree: u8, tau: f64) -> Result<Vec<f64>, WaveformError> {
    let mut out = Vec::new();
    sample_at_into(times, values, degree, tau, &mut out)?;
    Ok(out)
}

/// As [`sample_at`], appended to `out`: degrees 0 and 1 allocate nothing when `out` has room,
/// higher degrees solve for the spline's control points.
pub fn sample_at_into(
    times: &[f64],
    values: &[&[f64]],
    degree: u8,
    tau: f64,
    out: &mut Vec<f64>,
) -> Result<(), WaveformError> {
    if degree > MAX_DEGREE {
        return Err(WaveformError::Degree(degree));
    }
    check_times(times)?;
    let (Some(&first), Some(&last)) = (times.first(), times.last()) else {
        return Err(WaveformError::Times { times: Vec::new() });
    };
    let dofs = values[0].len();
    if let Some(v) = values.iter().find(|v| v.len() != dofs) {
        return Err(WaveformError::Sizes { first: dofs, other: v.len() });
    }
    let used = (degree as usize).min(times.len() - 1);
    if !(tau.is_finite() && tau <= last + SAME_TIME) || (used > 0 && tau < first - SAME_TIME) {
        return Err(WaveformError::Outside { tau, from: first, to: last });
    }
    if used == 0 {
        // the first sample at or after tau (before the first one: the first one)
        let at = times.iter().position(|&t| t >= tau - SAME_TIME).unwrap_or(times.len() - 1);
        out.extend_from_slice(values[at]);
        return Ok(());
    }
    if let Some(at) = times.iter().position(|&t| (t - tau).abs() <= SAME_TIME) {
        out.extend_from_slice(values[at]);
        return Ok(());
    }
    let u = (tau - first) / (last - first);
    if used == 1 {
        linear_into(times, values, u, out);
    } else {
        out.extend(InterpolatingSpline::new(times, used).evaluate(values, u));
    }
    Ok(())
}

/// The degree-1 spline at parameter `u` in (0, 1), as [`InterpolatingSpline`] computes it (its
/// collocation matrix is the identity, its knots the sites): the two hat functions of the
/// sites around `u` weigh their samples.
fn linear_into(times: &[f64], values: &[&[f64]], u: f64, out: &mut Vec<f64>) {
    let (t0, t1) = (times[0], times[times.len() - 1]);
    let site = |i: usize| (times[i] - t0) / (t1 - t0);
    // the last site at or below u (knot spans are closed on the left)
    let i = (1..times.len() - 1).take_while(|&i| site(i) <= u).last().unwrap_or(0);
    let (left, right) = (site(i), site(i + 1));
    let (w0, w1) = ((right - u) / (right - left), (u - left) / (right - left));
    out.extend(values[i].iter().zip(values[i + 1]).map(|(a, b)| w0 * a + w1 * b));
}

/// An interpolating B-spline of one degree on fixed parameter sites: its knots and the
/// factorized collocation matrix, shared by every degree of freedom.
struct InterpolatingSpline {
    degree: usize,
    knots: Vec<f64>,
    collocation: nalgebra::LU<f64, nalgebra::Dyn, nalgebra::Dyn>,
}

impl InterpolatingSpline {
    /// `times` rise strictly (at least degree + 1 of them); they are mapped to 0 ..= 1.
    fn new(times: &[f64], degree: usize) -> Self {
        let n = times.len();
        let (t0, t1) = (times[0], times[n - 1]);
        let sites: Vec<f64> = times.iter().map(|t| (t - t0) / (t1 - t0)).collect();
        let knots = averaged_knots(&sites, degree);
        let mut a = DMatrix::zeros(n, n);
        a[(0, 0)] = 1.0;
        a[(n - 1, n - 1)] = 1.0;
        for (i, &u) in sites.iter().enumerate().take(n - 1).skip(1) {
            for (j, b) in basis(&knots, degree, n, u).into_iter().enumerate() {
                a[(i, j)] = b;
            }
        }
        Self { degree, knots, collocation: a.lu() }
    }

    /// The spline through `values` (one slice per site) at parameter `u` in (0, 1).
    fn evaluate(&self, values: &[&[f64]], u: f64) -> Vec<f64> {
        let n = values.len();
        let dofs = values[0].len();
        let rhs = DMatrix::from_fn(n, dofs, |i, d| values[i][d]);
        // the matrix is non-singular for strictly rising sites (Schoenberg-Whitney with averaged knots)
        let controls = self.collocation.solve(&rhs).unwrap_or_else(|| DMatrix::zeros(n, dofs));
        let weights = basis(&self.knots, self.degree, n, u);
        (0..dofs).map(|d| weights.iter().enumerate().map(|(j, w)| w * controls[(j, d)]).sum()).collect()
    }
}

/// Knots by averaging (de Boor; Eigen's `KnotAveraging`): degree + 1 zeros, the means of
/// `degree` consecutive interior sites, degree + 1 ones.
fn averaged_knots(sites: &[f64], degree: usize) -> Vec<f64> {
    let n = sites.len();
    let mut knots = vec![0.0; n + degree + 1];
    for j in 1..n - degree {
        knots[j + degree] = sites[j..j + degree].iter().sum::<f64>() / degree as f64;
    }
    for k in knots.iter_mut().skip(n) {
        *k = 1.0;
    }
    knots
}

/// The `n` B-spline basis functions of `degree` on `knots` at `u` in [0, 1) (Cox-de Boor).
fn basis(knots: &[f64], degree: usize, n: usize, u: f64) -> Vec<f64> {
    let mut b: Vec<f64> = (0..n + degree).map(|j| if knots[j] <= u && u < knots[j + 1] { 1.0 } else { 0.0 }).collect();
    for p in 1..=degree {
        for j in 0..n + degree - p {
            let left = knots[j + p] - knots[j];
            let right = knots[j + p + 1] - knots[j + 1];
            let a = if left > 0.0 { (u - knots[j]) / left * b[j] } else { 0.0 };
            let c = if right > 0.0 { (knots[j + p + 1] - u) / right * b[j + 1] } else { 0.0 };
            b[j] = a + c;
        }
    }
    b.truncate(n);
    b
}

#[cfg(test)]
mod tests {
    use super::*;

    fn poly(coefficients: &[f64], t: f64) -> f64 {
        coefficients.iter().rev().fold(0.0, |acc, c| acc * t + c)
    }

    #[test]
    fn a_spline_of_degree_p_reproduces_polynomials_of_degree_p() {
        // B-spline interpolation is exact on its own space, which holds the polynomials of its
        // degree: the error is round-off (1e-12 for these O(1) values)
        let times = [0.0, 0.2, 0.35, 0.5, 0.8, 1.0];
        for degree in 1..=3u8 {
            let c: Vec<f64> = (0..=degree).map(|k| 1.0 + 0.5 * k as f64).collect();
            let samples: Vec<Vec<f64>> = times.iter().map(|&t| vec![poly(&c, t), -poly(&c, t)]).collect();
            let refs: Vec<&[f64]> = samples.iter().map(Vec::as_slice).collect();
            for tau in [0.05, 0.3, 0.61, 0.97] {
                let got = sample_at(&times, &refs, degree, tau).unwrap();
                assert!(
                    (got[0] - poly(&c, tau)).abs() < 1e-12,
                    "degree {degree} at {tau}: {} vs {}",
                    got[0],
                    poly(&c, tau)
                );
                assert!((got[1] + poly(&c, tau)).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn degree_one_gives_the_splines_values_bit_for_bit() {
        // the allocation-free linear path must not move the reads of existing runs: it is
        // compared with the degree-1 spline it replaces, exactly (assert_eq on f64)
        let times = [0.0, 0.1, 0.37, 0.52, 0.9, 1.0];
        let samples: Vec<Vec<f64>> =
            times.iter().map(|&t: &f64| vec![(7.0 * t).sin() * 1e5, 1.0 / (1.0 + t)]).collect();
        let refs: Vec<&[f64]> = samples.iter().map(Vec::as_slice).collect();
        let spline = InterpolatingSpline::new(&times, 1);
        for k in 1..200 {
            let tau = f64::from(k) / 200.0;
            if times.iter().any(|t| (t - tau).abs() <= SAME_TIME) {
                continue;
            }
            let mut out = vec![-1.0];
            sample_at_into(&times, &refs, 1, tau, &mut out).unwrap();
            assert_eq!(out[1..], spline.evaluate(&refs, tau), "at {tau}");
        }
    }

    #[test]
    fn degree_one_is_piecewise_linear_and_degree_zero_takes_the_next_sample() {
        let times = [0.0, 0.25, 1.0];
        let samples = [vec![0.0], vec![1.0], vec![4.0]];
        let refs: Vec<&[f64]> = samples.iter().map(Vec::as_slice).collect();
        let linear = sample_at(&times, &refs, 1, 0.5).unwrap()[0];
        assert!((linear - (1.0 + 3.0 * (0.25 / 0.75))).abs() < 1e-14, "{linear}");
        assert_eq!(sample_at(&times, &refs, 0, 0.1).unwrap(), vec![1.0]);
        assert_eq!(sample_at(&times, &refs, 0, 0.25).unwrap(), vec![1.0]);
        assert_eq!(sample_at(&times, &refs, 0, 0.3).unwrap(), vec![4.0]);
    }

    #[test]
    fn the_degree_is_capped_by_the_samples_and_stored_instants_are_exact() {
        // two samples: degree 3 asked, linear used (preCICE's computeUsedDegree)
        let times = [0.0, 1.0];
        let samples = [vec![2.0], vec![6.0]];
        let refs: Vec<&[f64]> = samples.iter().map(Vec::as_slice).collect();
        assert!((sample_at(&times, &refs, 3, 0.25).unwrap()[0] - 3.0).abs() < 1e-14);
        assert_eq!(sample_at(&times, &refs, 2, 1.0).unwrap(), vec![6.0]);
        assert_eq!(sample_at(&[1.0], &[&[5.0][..]], 2, 0.5).unwrap(), vec![5.0], "one sample: constant");
    }

    #[test]
    fn bad_times_and_reads_outside_are_errors() {
        let refs: Vec<&[f64]> = vec![&[1.0], &[2.0]];
        assert!(matches!(sample_at(&[0.5, 0.5], &refs, 1, 0.5), Err(WaveformError::Times { .. })));
        assert!(matches!(sample_at(&[0.0, 1.5], &refs, 1, 0.5), Err(WaveformError::Times { .. })));
        assert!(matches!(sample_at(&[0.0, 1.0], &refs, 1, 1.2), Err(WaveformError::Outside { .. })));
        assert!(matches!(sample_at(&[0.5, 1.0], &refs, 1, 0.2), Err(WaveformError::Outside { .. })));
        assert!(matches!(sample_at(&[0.0, 1.0], &refs, 4, 0.2), Err(WaveformError::Degree(4))));
    }
}
