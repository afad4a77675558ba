//! Acceleration of the coupling fixed point (constant, Aitken, IQN-ILS, IQN-IMVJ).
//!
//! The iteration loop lives in the coupling scheme; an acceleration only computes the next
//! iterate from what was sent (x_k) and what came back (x~_k), and is told when a window has
//! converged. All vectors are the concatenation of the accelerated fields ([`DataLayout`]).
//!
//! Use per window (preCICE's order):
//! ```text
//! x = accepted x~ of the last window (initial data in the first)
//! loop k = 1, 2, ...:
//!     x~ = participants(x)
//!     if converged(x, x~) (or max iterations accepted):
//!         acc.window_converged(x, x~)?; log acc.stats(); accept x~; break
//!     acc.accelerate(x, x~, &mut next)?; x = next
//! ```
//! The first iteration of the first window is a relaxation; later windows start with a
//! quasi-Newton step from the kept columns. With `time_windows_reused = 0` those are the last
//! window's columns (dropped after that step; if that window converged at once, the columns of
//! the last window that had any); if no column exists at all, the step is x_{k+1} = x~_k.

mod aitken;
mod column_qr;
mod config;
mod config_table;
mod imvj;
mod iqn_ils;
mod layout;
mod least_squares;
mod preconditioner;
mod relaxation;
mod tagged_table;

pub use aitken::{Aitken, AitkenState};
pub use config::{AccelerationConfig, FilterConfig, ImvjSettings, InvalidSetting, PreconditionerConfig, RestartConfig};
pub use imvj::JacobianState;
pub use iqn_ils::{IqnIls, IqnIlsState, IqnImvjState};
pub use layout::{Block, DataLayout};
pub use relaxation::{ConstantRelaxation, NoAcceleration};

use iqn_ils::IqnIlsSettings;
use least_squares::Filter;
use preconditioner::Preconditioner;

/// What went wrong in one acceleration step. The scheme adds window and iteration.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AccelerationError {
    /// A NaN or infinity in the computed next iterate (`role` "next"; received values are
    /// checked once, on arrival, by the scheme).
    #[error("{role} data of field '{field}' is not finite at index {index}: {value}")]
    NonFinite { role: &'static str, field: String, index: usize, value: f64 },
    /// A slice whose length differs from the layout (a programming error of the caller).
    #[error("{role} vector has {got} entries, the acceleration layout has {expected}")]
    Length { role: &'static str, expected: usize, got: usize },
    /// The step cannot be computed (singular least-squares system, stagnant residual).
    #[error("{reason}")]
    Degenerate { reason: String },
    /// A saved state (checkpoint) that does not fit this acceleration: other method or sizes.
    #[error("saved acceleration state does not fit: {reason}")]
    State { reason: String },
}

/// What an acceleration remembers between windows, for checkpoints: restoring it into an
/// acceleration built from the same settings continues bit for bit. Externally tagged, so that
/// the binary checkpoint codec can read it.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum AccelerationState {
    /// No memory (no acceleration, constant relaxation).
    Stateless,
    Aitken(aitken::AitkenState),
    IqnIls(iqn_ils::IqnIlsState),
    IqnImvj(iqn_ils::IqnImvjState),
}

impl AccelerationState {
    fn name(&self) -> &'static str {
        match self {
            AccelerationState::Stateless => "stateless (none or constant)",
            AccelerationState::Aitken(_) => "aitken",
            AccelerationState::IqnIls(_) => "iqn-ils",
            AccelerationState::IqnImvj(_) => "iqn-imvj",
        }
    }

    /// The error for a state of another method than `expected`.
    fn mismatch(&self, expected: &str) -> AccelerationError {
        AccelerationError::State { reason: format!("it is {}, this acceleration is {expected}", self.name()) }
    }
}

/// A saved vector of `got` entries where `expected` belong.
fn check_state_len(what: &str, got: usize, expected: usize) -> Result<(), AccelerationError> {
    if got == expected {
        Ok(())
    } else {
        Err(AccelerationError::State { reason: format!("{what} has {got} entries, this layout needs {expected}") })
    }
}

/// Counters for the iterations log (read after `window_converged` for the window's line).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct AccelerationStats {
    /// Quasi-Newton columns in use.
    pub columns: usize,
    /// Columns deleted by the filter in this window.
    pub deleted: usize,
    /// Columns dropped in this window by `max_used_iterations` or `time_windows_reused`.
    pub dropped: usize,
}

/// One acceleration method; the coupling scheme drives it.
pub trait Acceleration: Send {
    /// One coupling iteration that did not converge: `sent` = x_k as given to the participants,
    /// `returned` = x~_k (finite: the scheme checks them on arrival). Writes x_{k+1} into `next`.
    fn accelerate(&mut self, sent: &[f64], returned: &[f64], next: &mut [f64]) -> Result<(), AccelerationError>;

    /// The window converged with (sent, returned): keeps the last column pair and starts a new
    /// window (reuse, drop old windows). The accepted values are `returned`, un-accelerated.
    fn window_converged(&mut self, sent: &[f64], returned: &[f64]) -> Result<(), AccelerationError>;

    /// Counters for the iterations log.
    fn stats(&self) -> AccelerationStats;

    /// The memory kept between windows (call between windows, after `window_converged`).
    fn state(&self) -> AccelerationState;

    /// Takes the memory from `state` (from `state()` of an acceleration with the same settings
    /// and layout); errors when it belongs to another method or other sizes.
    fn restore_state(&mut self, state: AccelerationState) -> Result<(), AccelerationError>;
}

/// Builds the configured acceleration over `layout`. For IQN-ILS (and Aitken with a `data`
/// list) the primary flags of the layout are set from the config's `data`; an Aitken without
/// `data` treats every field as primary. Errors name the key relative to the acceleration table.
pub fn build(config: &AccelerationConfig, mut layout: DataLayout) -> Result<Box<dyn Acceleration>, InvalidSetting> {
    config.validate()?;
    layout.check().map_err(|e| InvalidSetting::new("data", "(layout)", &e))?;
    Ok(match config {
        AccelerationConfig::None => Box::new(NoAcceleration::new(layout)),
        AccelerationConfig::Constant { relaxation } => Box::new(ConstantRelaxation::new(layout, *relaxation)),
        AccelerationConfig::Aitken { initial_relaxation, data, preconditioner } => {
            if data.is_empty() {
                layout.blocks.iter_mut().for_each(|b| b.primary = true);
            } else {
                mark_primary(&mut layout, data)?;
            }
            let p = build_preconditioner(preconditioner, &layout)?;
            Box::new(Aitken::new(layout, *initial_relaxation, p))
        }
        AccelerationConfig::IqnIls {
            data,
            initial_relaxation,
            enforce_initial_relaxation,
            max_used_iterations,
            time_windows_reused,
            filter,
            preconditioner,
        } => {
            mark_primary(&mut layout, data)?;
            let p = build_preconditioner(preconditioner, &layout)?;
            let settings = IqnIlsSettings {
                initial_relaxation: *initial_relaxation,
                enforce_initial_relaxation: *enforce_initial_relaxation,
                max_used_iterations: max_used_iterations.get(),
                time_windows_reused: *time_windows_reused,
                filter: Filter::from(filter),
            };
            Box::new(IqnIls::new(layout, settings, p))
        }
        AccelerationConfig::IqnImvj(s) => {
            mark_primary(&mut layout, &s.data)?;
            let p = build_preconditioner(&s.preconditioner, &layout)?;
            let settings = IqnIlsSettings {
                initial_relaxation: s.initial_relaxation,
                enforce_initial_relaxation: s.enforce_initial_relaxation,
                max_used_iterations: s.max_used_iterations.get(),
                time_windows_reused: s.time_windows_reused,
                filter: Filter::from(&s.filter),
            };
            let restart = match s.restart {
                RestartConfig::None => imvj::Restart::None,
                RestartConfig::Zero { chunk_size } => imvj::Restart::Zero { chunk_size: chunk_size.get() },
                RestartConfig::LeastSquares { chunk_size, reused_time_windows } => {
                    imvj::Restart::LeastSquares { chunk_size: chunk_size.get(), reused_time_windows }
                }
                RestartConfig::Svd { chunk_size, truncation } => {
                    imvj::Restart::Svd { chunk_size: chunk_size.get(), truncation }
                }
            };
            let jacobian = imvj::JacobianMemory::new(restart, settings.filter, layout.len(), layout.primary_len());
            Box::new(IqnIls::with_jacobian(layout, settings, p, jacobian))
        }
    })
}

fn field_names(layout: &DataLayout) -> String {
    let names: Vec<String> = layout.blocks.iter().map(|b| format!("\"{}\"", b.name)).collect();
    format!("one of the accelerated fields [{}]", names.join(", "))
}

fn mark_primary(layout: &mut DataLayout, data: &[String]) -> Result<(), InvalidSetting> {
    for (i, name) in data.iter().enumerate() {
        if layout.block(name).is_none() {
            return Err(InvalidSetting::new(format!("data[{i}]"), format!("\"{name}\""), field_names(layout)));
        }
    }
    for b in &mut layout.blocks {
        b.primary = data.contains(&b.name);
    }
    if layout.primary_len() == 0 {
        return Err(InvalidSetting::new(
            "data",
            format!("{data:?}"),
            "fields with at least one value on the interface",
        ));
    }
    Ok(())
}

fn build_preconditioner(config: &PreconditionerConfig, layout: &DataLayout) -> Result<Preconditioner, InvalidSetting> {
    if let PreconditionerConfig::Constant { scaling } = config {
        for name in scaling.keys() {
            if !layout.primary_blocks().any(|b| &b.name == name) {
                return Err(InvalidSetting::new(
                    format!("preconditioner.scaling.{name}"),
                    format!("\"{name}\""),
                    "a primary field (listed in `data`)",
                ));
            }
        }
    }
    let names: Vec<&str> = layout.primary_blocks().map(|b| b.name.as_str()).collect();
    Ok(Preconditioner::new(config, &names, layout.primary_lengths()))
}
