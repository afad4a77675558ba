//! Helpers shared by the flow-solver tests.
#![allow(dead_code)]

use flow_solver::{FlowSolver, Setup};

/// A solver from the text of a flow section.
pub fn solver(section: &str) -> FlowSolver {
    let setup = Setup::from_section_str(section).unwrap_or_else(|e| panic!("scene: {e}"));
    FlowSolver::new(setup).unwrap_or_else(|e| panic!("solver: {e}"))
}

/// Advances with the scene's own interface motion in windows of `window` seconds up to `t_end`,
/// calling `each` after every window.
pub fn run(s: &mut FlowSolver, t_end: f64, window: f64, mut each: impl FnMut(&FlowSolver)) {
    let n = (t_end / window).round() as usize;
    for w in 1..=n {
        let t = w as f64 * window;
        let u = s.prescribed_interface(t);
        s.advance_to(t, &u).unwrap_or_else(|e| panic!("advance to {t}: {e}"));
        each(s);
    }
}

/// Front position of a 1D run along x: the resin volume over (porosity x cross-section).
pub fn front_1d(s: &FlowSolver, porosity: f64, area: f64) -> f64 {
    s.resin_volume() / (porosity * area)
}

pub fn metric(m: &[(String, f64)], name: &str) -> f64 {
    m.iter().find(|(k, _)| k == name).unwrap_or_else(|| panic!("metric {name} missing")).1
}
