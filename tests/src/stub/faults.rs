//! Injected failures for the coupler's fault tests.

use protocol::{ParticipantError, TimeWindow};

use protocol::config::InvalidSetting;

use super::config::FaultSpec;

/// Default exit code of `exit_at_window` (1 and 2 already mean "failed" and "bad input").
pub const DEFAULT_EXIT_CODE: i32 = 3;

impl FaultSpec {
    pub fn validate(&self) -> Result<(), InvalidSetting> {
        if self.exit_code.is_some() && self.exit_at_window.is_none() {
            return Err(InvalidSetting::new(
                "faults.exit_code",
                self.exit_code.unwrap_or_default(),
                "only together with faults.exit_at_window",
            ));
        }
        Ok(())
    }

    /// Called at the start of `advance`: fails, exits, aborts or hangs if a fault is due.
    pub fn before_advance(&self, window: &TimeWindow) -> Result<(), ParticipantError> {
        let due = |at: Option<u64>| at == Some(window.index);
        if due(self.error_at_window) {
            return Err(ParticipantError::Failed(format!(
                "injected fault: error in window {} (iteration {})",
                window.index, window.iteration
            )));
        }
        if due(self.exit_at_window) {
            let code = self.exit_code.unwrap_or(DEFAULT_EXIT_CODE);
            eprintln!("stub: injected fault: exit with code {code} in window {}", window.index);
            std::process::exit(code);
        }
        if due(self.abort_at_window) {
            eprintln!("stub: injected fault: abort in window {}", window.index);
            std::process::abort();
        }
        if due(self.hang_at_window) {
            eprintln!("stub: injected fault: hanging in window {}", window.index);
            loop {
                std::thread::sleep(std::time::Duration::from_secs(3600));
            }
        }
        Ok(())
    }

    /// Whether the written field of this window loses its last value.
    pub fn short_write_due(&self, window: &TimeWindow) -> bool {
        self.short_write_at_window == Some(window.index)
    }

    /// Whether the written values of this window get a NaN.
    pub fn nan_due(&self, window: &TimeWindow) -> bool {
        self.nan_at_window == Some(window.index)
    }
}
