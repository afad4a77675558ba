//! Watches the coupling strength that a participant reports per window (`coupling_factor`:
//! the error factor of one plain fixed-point iteration, DESIGN.md 3.3; the flow solver reports
//! it) against what the scene's acceleration can cope with, and warns once when it cannot.

use crate::acceleration::AccelerationConfig;
use crate::observer::{Observer, ObserverError, RunAccess, RunEvent, WindowRecord};

/// The largest strength seen and the first warning given.
#[derive(Debug, Clone, Default)]
pub struct StrengthWatch {
    acceleration: Option<AccelerationConfig>,
    pub max_strength: Option<f64>,
    pub max_factor: Option<f64>,
    pub warning: Option<String>,
}

impl StrengthWatch {
    /// `acceleration` None: the scheme does not iterate (explicit), nothing to judge.
    pub fn new(acceleration: Option<&AccelerationConfig>) -> StrengthWatch {
        StrengthWatch { acceleration: acceleration.cloned(), ..Default::default() }
    }

    fn window(&mut self, record: &WindowRecord) {
        let get =
            |name: &str| record.metrics.iter().find(|(n, _)| n == name).map(|(_, v)| *v).filter(|v| v.is_finite());
        if let Some(s) = get("coupling_strength") {
            self.max_strength = Some(self.max_strength.map_or(s, |m| m.max(s)));
        }
        let Some(factor) = get("coupling_factor") else { return };
        self.max_factor = Some(self.max_factor.map_or(factor, |m| m.max(factor)));
        if self.warning.is_some() {
            return;
        }
        if let Some(problem) = self.acceleration.as_ref().and_then(|a| cannot_cope(a, factor)) {
            let message = format!(
                "window {} (t = {:.4} s): coupling factor {factor:.3e} per iteration (DESIGN.md 3.3): {problem}",
                record.window.index + 1,
                record.window.end()
            );
            tracing::warn!("{message}");
            self.warning = Some(message);
        }
    }
}

impl Observer for StrengthWatch {
    fn observe(&mut self, event: &RunEvent<'_>, _: &mut RunAccess<'_, '_, '_>) -> Result<(), ObserverError> {
        if let RunEvent::Accepted(record) = event {
            self.window(record);
        }
        Ok(())
    }
}

/// Why `acceleration` cannot cope with an error factor `factor` per plain iteration, if so.
/// Plain iteration needs factor < 1; constant relaxation w contracts the slowest mode only for
/// w < 2 / (1 + factor); Aitken adapts to one mode at a time; IQN-ILS needs enough columns.
pub fn cannot_cope(acceleration: &AccelerationConfig, factor: f64) -> Option<String> {
    const ROBIN: &str = "set participants.<flow>.interface_compliance = { kind = \"partner\" } (Robin condition)";
    match acceleration {
        AccelerationConfig::None if factor >= 1.0 => Some(format!("plain iteration diverges for a factor >= 1; {ROBIN} or use iqn-ils")),
        AccelerationConfig::Constant { relaxation } if *relaxation >= 2.0 / (1.0 + factor) => Some(format!(
            "constant relaxation {relaxation} diverges above 2 / (1 + factor) = {:.3e}; lower it, {ROBIN} or use iqn-ils",
            2.0 / (1.0 + factor)
        )),
        AccelerationConfig::Aitken { .. } if factor > 10.0 => {
            Some(format!("Aitken relaxation handles one error mode and stalls for factors well above 1; {ROBIN} or use iqn-ils"))
        }
        AccelerationConfig::IqnIls { max_used_iterations, time_windows_reused, .. }
            if factor > 100.0 && (*time_windows_reused == 0 || max_used_iterations.get() < 20) =>
        {
            Some(format!(
                "IQN-ILS with max_used_iterations = {max_used_iterations} and time_windows_reused = {time_windows_reused} needs many iterations at this strength; reuse windows (>= 10) and keep >= 50 columns, or {ROBIN}"
            ))
        }
        _ => None,
    }
}
