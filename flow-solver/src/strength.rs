//! The coupling strength of a window (DESIGN.md 3.3). A plain Dirichlet-Neumann iteration (the
//! flow solver gets the partner's displacement, the partner the flow solver's force) multiplies
//! an interface error mode by lambda = S J, S the partner's compliance and J the flow side's
//! traction per displacement for that mode. J has two parts: the fabric skeleton, M / h (its
//! confined tangent modulus over its height), and the resin, which has to drain the volume
//! change through the filled length L within the window; linearised (S dp/dt = d/dx (K h / mu
//! dp/dx), DESIGN.md 3.3) the slowest mode (quarter wave: inlet flux given, front at a fixed
//! pressure) gives (4 / pi^2) L^2 / (c dt), c = K h / (mu S). With the Robin condition
//! (compliance S~) the factor per iteration becomes lambda |r - 1| / (1 + lambda r), r = S~ / S,
//! which tends to |1 - S / S~| for strong coupling.

use crate::law::FabricLaw;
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
    let full: Vec<usize> =
        (0..state.resin.len()).filter(|&c| !solver.is_hole(c) && state.fill_time[c] >= 0.0).collect();
    let filled_length = solver.fill_fraction() * setup.length;
    let (_, _, h) = solver.heights();
    let skeleton = match &setup.law {
        FabricLaw::Rigid => 0.0,
        FabricLaw::Elastic(law) => {
            let fvf = solver.fvf();
            s * law.tangent(fvf.iter().sum::<f64>() / fvf.len() as f64) / h
        }
    };
    let resin = if full.is_empty() || filled_length <= 0.0 {
        0.0
    } else {
        let k = full.iter().map(|&c| state.permeability[c]).sum::<f64>() / full.len() as f64;
        let c = k * h / (setup.viscosity * s);
        4.0 / std::f64::consts::PI.powi(2) * filled_length.powi(2) / (c * window)
    };
    let strength = skeleton + resin;
    let r = setup.interface_compliance / s;
    let factor = strength * (r - 1.0).abs() / (1.0 + strength * r);
    Some(CouplingStrength { strength, factor })
}
