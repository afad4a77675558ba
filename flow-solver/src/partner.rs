//! What the flow solver learns of its coupling partner: the interface compliance S (m/Pa) the
//! partner announces through the protocol (protocol::Announced; the coupler maps it onto this
//! participant's interface vertices), for the Robin condition's S~ and the coupling-strength
//! estimate (DESIGN.md 3.3).

use protocol::{FieldSet, ParticipantError};

/// Name of the announced property.
pub const INTERFACE_COMPLIANCE: &str = "interface_compliance";

/// The partner's compliance from its announced per-vertex values on this participant's
/// `vertices` interface vertices: the largest (one S~ serves every column, and S~ >= S is the
/// side on which the Robin iteration contracts). Ok(None) if the partner announced none.
pub fn compliance(fields: &FieldSet, vertices: usize) -> Result<Option<f64>, ParticipantError> {
    let Some(values) = fields.get(INTERFACE_COMPLIANCE) else { return Ok(None) };
    if values.len() != vertices {
        return Err(ParticipantError::Protocol(format!(
            "the partner's '{INTERFACE_COMPLIANCE}' has {} values, this interface has {vertices} vertices",
            values.len()
        )));
    }
    if let Some(i) = values.iter().position(|v| !(v.is_finite() && *v >= 0.0)) {
        return Err(ParticipantError::Protocol(format!(
            "the partner's '{INTERFACE_COMPLIANCE}' at vertex {i} is {}, not a finite number >= 0 (m/Pa)",
            values[i]
        )));
    }
    Ok(values.iter().copied().reduce(f64::max).filter(|s| *s > 0.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_largest_announced_compliance_is_taken_and_bad_values_are_named() {
        let set = |v: Vec<f64>| FieldSet::new().with(INTERFACE_COMPLIANCE, v);
        assert_eq!(compliance(&set(vec![1e-9, 3e-9, 2e-9]), 3).unwrap(), Some(3e-9));
        assert_eq!(compliance(&FieldSet::new(), 3).unwrap(), None);
        assert_eq!(compliance(&set(vec![0.0; 3]), 3).unwrap(), None);
        let e = compliance(&set(vec![1e-9; 2]), 3).unwrap_err().to_string();
        assert!(e.contains("2 values") && e.contains("3 vertices"), "{e}");
        let e = compliance(&set(vec![1e-9, f64::NAN, 1e-9]), 3).unwrap_err().to_string();
        assert!(e.contains("vertex 1"), "{e}");
    }
}
