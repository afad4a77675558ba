//! The substeps of accelerated data as the acceleration sees them (preCICE 3 accelerates the
//! whole waveform when an exchange has `substeps = true`): a route's accelerated vector is its
//! values at each time of a fixed grid inside the window, then at the window end. The grid is
//! the sender's substep times in the first window it wrote any, as preCICE fixes the time grid
//! of its quasi-Newton matrices in the first window; a window with other substep times (a
//! shortened last window) is read on that grid, piecewise linearly.

use protocol::waveform::{sample_at_into, WaveformError, SAME_TIME};
use protocol::Sample;

/// The relative times strictly inside the window of `samples`, in their order.
pub(crate) fn grid_of(samples: &[Sample]) -> Vec<f64> {
    samples.iter().map(|s| s.time).filter(|&t| t > SAME_TIME && t < 1.0 - SAME_TIME).collect()
}

/// A window's waveform as the acceleration reads it: (0, `start`), the samples strictly inside
/// the window (rising times), (1, `end`).
pub(crate) struct WindowWaveform<'a> {
    times: Vec<f64>,
    values: Vec<&'a [f64]>,
}

impl<'a> WindowWaveform<'a> {
    pub(crate) fn new(start: &'a [f64], samples: &'a [Sample], end: &'a [f64]) -> Self {
        let inside = samples.iter().filter(|s| s.time > SAME_TIME && s.time < 1.0 - SAME_TIME);
        let times = std::iter::once(0.0).chain(inside.clone().map(|s| s.time)).chain([1.0]).collect();
        let values = std::iter::once(start).chain(inside.map(|s| s.values.as_slice())).chain([end]).collect();
        Self { times, values }
    }

    /// Appends to `out` the piecewise-linear values at relative time `tau` (a sample at `tau`
    /// as it is).
    pub(crate) fn push_linear_at(&self, tau: f64, out: &mut Vec<f64>) -> Result<(), WaveformError> {
        sample_at_into(&self.times, &self.values, 1, tau, out)
    }
}

/// Writes `values` (one sample after the other, at the `grid` times) into `samples`, reusing
/// their buffers.
pub(crate) fn write_samples(grid: &[f64], values: &[f64], samples: &mut Vec<Sample>) {
    let len = if grid.is_empty() { 0 } else { values.len() / grid.len() };
    samples.truncate(grid.len());
    while samples.len() < grid.len() {
        samples.push(Sample { time: 0.0, values: Vec::new() });
    }
    for ((s, &time), chunk) in samples.iter_mut().zip(grid).zip(values.chunks_exact(len.max(1))) {
        s.time = time;
        s.values.clear();
        s.values.extend_from_slice(chunk);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(time: f64, v: f64) -> Sample {
        Sample { time, values: vec![v, 2.0 * v] }
    }

    #[test]
    fn a_sample_on_the_grid_is_copied_and_others_are_linear_between_neighbours() {
        let samples = [sample(0.25, 1.0), sample(0.5, 3.0)];
        let waveform = WindowWaveform::new(&[0.0, 0.0], &samples, &[7.0, 14.0]);
        let mut out = Vec::new();
        for tau in [0.5, 0.125, 0.75] {
            waveform.push_linear_at(tau, &mut out).unwrap();
        }
        // exact in binary: 3, 0.5 (half of 1), 5 (half way from 3 to 7)
        assert_eq!(out, [3.0, 6.0, 0.5, 1.0, 5.0, 10.0]);
    }

    #[test]
    fn samples_are_written_back_on_the_grid() {
        let grid = grid_of(&[sample(0.0, 9.0), sample(0.5, 1.0), sample(1.0, 2.0)]);
        assert_eq!(grid, [0.5]);
        let mut samples = vec![sample(0.2, 1.0), sample(0.4, 1.0)];
        write_samples(&grid, &[4.0, 5.0], &mut samples);
        assert_eq!(samples, [Sample { time: 0.5, values: vec![4.0, 5.0] }]);
    }
}
