//! Checks of plain numbers for the test participants' configurations; a failed one is a
//! [`protocol::config::InvalidSetting`], placed in its scene file by the caller.

use protocol::config::InvalidSetting;

/// `Ok` if `value` is finite and > 0.
pub fn positive(key: &str, value: f64) -> Result<(), InvalidSetting> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(InvalidSetting::new(key, value, "a finite number > 0"))
    }
}

/// `Ok` if `value` is finite.
pub fn finite(key: &str, value: f64) -> Result<(), InvalidSetting> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(InvalidSetting::new(key, value, "a finite number"))
    }
}
