//! The coupling strength of a window (DESIGN.md 3.3). Linearised, the filled gap between the
//! mould and a spring-like core obeys S dp/dt = d/dx (K h / mu dp/dx), so a plain
//! Dirichlet-Neumann iteration amplifies the slowest error mode of the filled length L by
//! lambda = (4 / pi^2) L^2 / (c dt), c = K h / (mu S). With the Robin condition (compliance S~)
//! the factor per iteration becomes lambda |r - 1| / (1 + lambda r), r = S~ / S, which tends to
//! |1 - S / S~| for strong coupling.

use crate::solver::FlowSolver;

/// The estimate for one window.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CouplingStrength {
    /// lambda of plain fixed-point iteration.
    pub strength: f64,
    /// Error factor per coupling iteration with the interface condition in use.
    pub factor: f64,
}

/// The estimate for a window of length `window` (s) in the current state; None when the
/// partner's compliance is not known (running alone, or a partner it cannot estimate).
pub fn estimate(solver: &FlowSolver, window: f64) -> Option<CouplingStrength> {
    let setup = solver.setup();
    let s = setup.partner_compliance.filter(|s| *s > 0.0)?;
    let state = solver.state();
    let full: Vec<usize> = (0..state.resin.len()).filter(|&c| !solver.is_hole(c) && state.fill_time[c] >= 0.0).collect();
    let filled_length = solver.fill_fraction() * setup.length;
    let strength = if full.is_empty() || filled_length <= 0.0 {
        0.0
    } else {
        let k = full.iter().map(|&c| state.permeability[c]).sum::<f64>() / full.len() as f64;
        let (_, _, h) = solver.heights();
        let c = k * h / (setup.viscosity * s);
        4.0 / std::f64::consts::PI.powi(2) * filled_length.powi(2) / (c * window)
    };
    let r = setup.interface_compliance / s;
    let factor = strength * (r - 1.0).abs() / (1.0 + strength * r);
    Some(CouplingStrength { strength, factor })
}
