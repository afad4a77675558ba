//! What `read_data` returns at a time inside the window. The coupler delivers one sample per
//! window (its end); time interpolation between samples plugs in here once the protocol carries
//! more than one.

/// How the configuration asks data to be sampled in time (preCICE's `waveform-degree`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sampling {
    /// Degree 0: the window's value at every time inside it.
    Constant,
    /// Degree >= 1: interpolation between the samples of a window.
    Interpolated(u32),
}

impl Sampling {
    pub fn from_degree(degree: u32) -> Self {
        if degree == 0 {
            Sampling::Constant
        } else {
            Sampling::Interpolated(degree)
        }
    }
}

/// The values of one field at a read time; `at_end` says the read time is the window's end,
/// where every degree gives the window's sample.
pub fn sample(sampling: Sampling, window_end: &[f64], at_end: bool) -> Result<&[f64], String> {
    match (sampling, at_end) {
        (Sampling::Constant, _) | (_, true) => Ok(window_end),
        (Sampling::Interpolated(degree), false) => Err(format!(
            "waveform-degree=\"{degree}\" asks for interpolation in time inside the window, and the coupler delivers one sample per window: read at the end of the window (relative_read_time = get_max_time_step_size()), or set waveform-degree=\"0\" for constant data"
        )),
    }
}
