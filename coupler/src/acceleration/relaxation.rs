//! The accelerations without memory: plain fixed-point iteration and constant relaxation.

use super::{Acceleration, AccelerationError, AccelerationState, AccelerationStats, DataLayout};

/// x_{k+1} = x~_k (a plain fixed-point iteration).
#[derive(Debug, Clone)]
pub struct NoAcceleration {
    layout: DataLayout,
}

impl NoAcceleration {
    pub fn new(layout: DataLayout) -> Self {
        Self { layout }
    }
}

impl Acceleration for NoAcceleration {
    fn accelerate(&mut self, sent: &[f64], returned: &[f64], next: &mut [f64]) -> Result<(), AccelerationError> {
        check_inputs(&self.layout, sent, returned, next)?;
        next.copy_from_slice(returned);
        Ok(())
    }

    fn window_converged(&mut self, _sent: &[f64], _returned: &[f64]) -> Result<(), AccelerationError> {
        Ok(())
    }

    fn stats(&self) -> AccelerationStats {
        AccelerationStats::default()
    }

    fn state(&self) -> AccelerationState {
        AccelerationState::Stateless
    }

    fn restore_state(&mut self, state: AccelerationState) -> Result<(), AccelerationError> {
        restore_stateless(state)
    }
}

/// x_{k+1} = w x~_k + (1 - w) x_k with a fixed w, for all fields.
#[derive(Debug, Clone)]
pub struct ConstantRelaxation {
    layout: DataLayout,
    relaxation: f64,
}

impl ConstantRelaxation {
    pub fn new(layout: DataLayout, relaxation: f64) -> Self {
        Self { layout, relaxation }
    }
}

impl Acceleration for ConstantRelaxation {
    fn accelerate(&mut self, sent: &[f64], returned: &[f64], next: &mut [f64]) -> Result<(), AccelerationError> {
        check_inputs(&self.layout, sent, returned, next)?;
        relax(self.relaxation, sent, returned, next);
        Ok(())
    }

    fn window_converged(&mut self, _sent: &[f64], _returned: &[f64]) -> Result<(), AccelerationError> {
        Ok(())
    }

    fn stats(&self) -> AccelerationStats {
        AccelerationStats::default()
    }

    fn state(&self) -> AccelerationState {
        AccelerationState::Stateless
    }

    fn restore_state(&mut self, state: AccelerationState) -> Result<(), AccelerationError> {
        restore_stateless(state)
    }
}

/// Methods without memory accept only a state without memory.
fn restore_stateless(state: AccelerationState) -> Result<(), AccelerationError> {
    match state {
        AccelerationState::Stateless => Ok(()),
        other => Err(other.mismatch("stateless (none or constant)")),
    }
}

/// next = sent + w (returned - sent), i.e. w x~ + (1 - w) x.
pub(crate) fn relax(w: f64, sent: &[f64], returned: &[f64], next: &mut [f64]) {
    for ((n, s), r) in next.iter_mut().zip(sent).zip(returned) {
        *n = s + w * (r - s);
    }
}

/// Lengths of all three slices (the scheme checks received values finite on arrival).
pub(crate) fn check_inputs(
    layout: &DataLayout,
    sent: &[f64],
    returned: &[f64],
    next: &[f64],
) -> Result<(), AccelerationError> {
    layout.check_len("sent", sent)?;
    layout.check_len("returned", returned)?;
    layout.check_len("next", next)
}
