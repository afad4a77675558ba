//! Scene settings of the acceleration (the `acceleration` key of `[coupling]`).
//!
//! Defaults follow preCICE 3.x where that is sensible; every deviation is said at the field.

use std::collections::BTreeMap;
use std::num::{NonZeroU32, NonZeroUsize};

use serde::{Deserialize, Serialize};

use super::config_table::{AccelerationTable, PreconditionerTable, RestartTable, CHUNK_SIZE, TRUNCATION};

/// A setting that parsed but is not allowed: the scene's one error type for such values.
pub use protocol::config::InvalidSetting;

/// How the coupler computes the next iterate from the values sent and returned.
///
/// Read through [`AccelerationTable`] (the same keys, one flat table), so that an error in a
/// key carries its full path, e.g. `coupling.acceleration.max_used_iterations`; serde's
/// internally tagged enums lose it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", try_from = "AccelerationTable")]
pub enum AccelerationConfig {
    /// Plain fixed-point iteration: the next iterate is what the solver returned.
    None,
    /// Constant under-relaxation x = w x~ + (1 - w) x, applied to all accelerated fields.
    Constant {
        /// Relaxation factor w, dimensionless, required, in (0, 2].
        relaxation: f64,
    },
    /// Aitken's dynamic under-relaxation (one factor for all accelerated fields).
    Aitken {
        /// Factor of the first iteration of the first window; later windows start with
        /// sign(w_prev) min(initial_relaxation, |w_prev|). Dimensionless, in (0, 1], default 0.5
        /// (preCICE's default).
        initial_relaxation: f64,
        /// Fields whose residual determines the factor (primary data). Default: empty, meaning
        /// all accelerated fields.
        data: Vec<String>,
        /// Scaling of the fields in the factor's dot products; used only with more than one
        /// primary field (as in preCICE). Default: residual-sum.
        preconditioner: PreconditionerConfig,
    },
    /// Interface quasi-Newton with an inverse Jacobian from least squares (IQN-ILS, Anderson).
    IqnIls {
        /// Fields that form the residual and V (primary data), at least one; the other
        /// accelerated fields are secondary (W update only). Required.
        data: Vec<String>,
        /// Relaxation factor of the very first iteration (first window only unless
        /// `enforce_initial_relaxation`). Dimensionless, in (0, 1], default 0.1 (preCICE).
        initial_relaxation: f64,
        /// Relax the first iteration of every window instead of a quasi-Newton step from the
        /// reused columns (preCICE's `enforce`). Default false.
        enforce_initial_relaxation: bool,
        /// Maximum number of columns of V and W; the oldest column is dropped when a new one
        /// would exceed it. Integer >= 1, default 100 (preCICE).
        max_used_iterations: NonZeroUsize,
        /// Number of past windows whose columns are kept; 0 keeps only the last window's
        /// columns for the first iteration of the next window. Integer >= 0, default 10
        /// (preCICE 3.x configuration reference).
        time_windows_reused: usize,
        /// Removal of (nearly) linearly dependent columns. Default: qr3 with limit 1e-2
        /// (preCICE's default).
        filter: FilterConfig,
        /// Scaling of the primary fields against each other. Default: residual-sum (preCICE).
        preconditioner: PreconditionerConfig,
    },
    /// Interface quasi-Newton with a multi-vector inverse Jacobian carried across windows
    /// (IQN-IMVJ; Lindner, Mehl, Uekermann 2015), with preCICE's restart modes.
    IqnImvj(ImvjSettings),
}

/// The settings of IQN-IMVJ: IQN-ILS's keys (with preCICE's IMVJ defaults) and the restart.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ImvjSettings {
    /// Fields that form the residual and V (primary data), at least one. Required.
    pub data: Vec<String>,
    /// Relaxation factor of the very first iteration, in (0, 1], default 0.1 (preCICE).
    pub initial_relaxation: f64,
    /// Relax the first iteration of every window. Default false.
    pub enforce_initial_relaxation: bool,
    /// Maximum number of columns of V and W, integer >= 1, default 20 (preCICE's IMVJ default).
    pub max_used_iterations: NonZeroUsize,
    /// Past windows whose columns are kept besides the Jacobian, integer >= 0, default 0
    /// (preCICE's IMVJ default: the Jacobian carries the past windows).
    pub time_windows_reused: usize,
    /// Default: qr3 with limit 1e-2 (preCICE).
    pub filter: FilterConfig,
    /// Default: residual-sum (preCICE).
    pub preconditioner: PreconditionerConfig,
    /// How the memory of past windows is bounded. Default: rs-svd, chunk_size 8, truncation
    /// 1e-4 (preCICE's default restart).
    pub restart: RestartConfig,
}

/// IQN-IMVJ's restart modes (preCICE's `imvj-restart-mode`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", try_from = "RestartTable")]
pub enum RestartConfig {
    /// Keep the whole inverse Jacobian as a dense matrix (values x primary values).
    #[serde(rename = "none")]
    None,
    /// After `chunk_size` windows forget the Jacobian (start from zero).
    #[serde(rename = "rs-0")]
    Zero {
        /// Windows between restarts, integer >= 1, default 8 (preCICE).
        chunk_size: NonZeroUsize,
    },
    /// After `chunk_size` windows restart from the least-squares Jacobian of the first 5
    /// columns of each of the last `reused_time_windows` windows.
    #[serde(rename = "rs-ls")]
    LeastSquares {
        /// Windows between restarts, integer >= 1, default 8 (preCICE).
        chunk_size: NonZeroUsize,
        /// Windows whose columns seed the restart, integer >= 0, default 8 (preCICE).
        reused_time_windows: usize,
    },
    /// After `chunk_size` windows replace the Jacobian by its truncated SVD.
    #[serde(rename = "rs-svd")]
    Svd {
        /// Windows between restarts, integer >= 1, default 8 (preCICE).
        chunk_size: NonZeroUsize,
        /// Singular values below this fraction of the largest are cut, in (0, 1), default
        /// 1e-4 (preCICE).
        truncation: f64,
    },
}

impl Default for RestartConfig {
    fn default() -> Self {
        RestartConfig::Svd { chunk_size: CHUNK_SIZE, truncation: TRUNCATION }
    }
}

/// Filter of the least-squares system, applied to the preconditioned V before every
/// quasi-Newton step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum FilterConfig {
    /// No filter. A new column with nothing orthogonal to the older ones (exactly dependent,
    /// or the system already square) is dropped, as preCICE drops a column whose insertion
    /// into its QR factorization fails.
    None,
    /// Deletes column i while |R_ii| < limit |R|_F (newest column first), never the last one.
    Qr1 {
        /// Relative limit, dimensionless, in (0, 1), default 1e-6 (preCICE's recommendation
        /// for QR1).
        #[serde(default = "default_qr1_limit")]
        limit: f64,
    },
    /// Rebuilds the QR newest to oldest and drops a column whose part orthogonal to the kept
    /// newer ones is below limit times its norm.
    Qr2 {
        /// Relative limit, dimensionless, in (0, 1), default 1e-2 (preCICE's default limit).
        #[serde(default = "default_qr2_limit")]
        limit: f64,
    },
    /// QR2's test on the factorization that exists, with the QR2 rebuild only when a column
    /// fails it (preCICE's default filter, Davis, Schulte, Uekermann 2022): the same columns
    /// are dropped as by QR2.
    Qr3 {
        /// Relative limit, dimensionless, in (0, 1), default 1e-2 (preCICE's default limit).
        #[serde(default = "default_qr2_limit")]
        limit: f64,
    },
}

impl Default for FilterConfig {
    fn default() -> Self {
        FilterConfig::Qr3 { limit: default_qr2_limit() }
    }
}

/// Per-field weights of V and the residual (preCICE's preconditioners).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", try_from = "PreconditionerTable")]
pub enum PreconditionerConfig {
    /// Fixed weights 1/scaling per field.
    Constant {
        /// Field name -> scaling factor (in the field's unit, > 0); fields not listed: 1.
        scaling: BTreeMap<String, f64>,
    },
    /// Weight 1/|x~| per field, from the returned values of the first quasi-Newton iteration,
    /// then renewed at the end of every window.
    Value {
        /// Freeze the weights after this many windows (integer >= 1). Default: never.
        freeze_after: Option<NonZeroU32>,
    },
    /// Weight 1/|r| per field, renewed every iteration.
    Residual {
        /// Freeze the weights after this many windows (integer >= 1). Default: never.
        freeze_after: Option<NonZeroU32>,
    },
    /// Weight 1/sum over the window's iterations of |r_field|/|r|, reset every window.
    ResidualSum {
        /// After the first window, renew the weights only when one changes by more than a
        /// factor 10 (preCICE's `update-on-threshold`). Default true (preCICE).
        update_on_threshold: bool,
        /// Freeze the weights after this many windows (integer >= 1). Default: never.
        freeze_after: Option<NonZeroU32>,
    },
}

impl Default for PreconditionerConfig {
    fn default() -> Self {
        PreconditionerConfig::ResidualSum { update_on_threshold: true, freeze_after: None }
    }
}

fn default_qr1_limit() -> f64 {
    1e-6
}
fn default_qr2_limit() -> f64 {
    1e-2
}

impl AccelerationConfig {
    /// A short description for logs and benchmark tables, e.g. `iqn-ils(M=50, R=8, qr2 1e-3)`.
    pub fn label(&self) -> String {
        match self {
            AccelerationConfig::None => "none".to_string(),
            AccelerationConfig::Constant { relaxation } => format!("constant({relaxation})"),
            AccelerationConfig::Aitken { initial_relaxation, .. } => format!("aitken({initial_relaxation})"),
            AccelerationConfig::IqnIls { max_used_iterations, time_windows_reused, filter, .. } => {
                format!("iqn-ils(M={max_used_iterations}, R={time_windows_reused}, {})", filter.label())
            }
            AccelerationConfig::IqnImvj(s) => {
                let restart = match &s.restart {
                    RestartConfig::None => "no restart".to_string(),
                    RestartConfig::Zero { chunk_size } => format!("rs-0 {chunk_size}"),
                    RestartConfig::LeastSquares { chunk_size, reused_time_windows } => {
                        format!("rs-ls {chunk_size}/{reused_time_windows}")
                    }
                    RestartConfig::Svd { chunk_size, truncation } => format!("rs-svd {chunk_size} {truncation:e}"),
                };
                format!(
                    "iqn-imvj(M={}, R={}, {}, {restart})",
                    s.max_used_iterations,
                    s.time_windows_reused,
                    s.filter.label()
                )
            }
        }
    }

    /// The primary field names it lists (empty: none listed) and its preconditioner.
    pub fn data_and_preconditioner(&self) -> (&[String], Option<&PreconditionerConfig>) {
        match self {
            AccelerationConfig::None | AccelerationConfig::Constant { .. } => (&[], None),
            AccelerationConfig::Aitken { data, preconditioner, .. }
            | AccelerationConfig::IqnIls { data, preconditioner, .. } => (data, Some(preconditioner)),
            AccelerationConfig::IqnImvj(s) => (&s.data, Some(&s.preconditioner)),
        }
    }

    /// Checks the values that serde cannot (ranges); keys are relative to this table.
    pub fn validate(&self) -> Result<(), InvalidSetting> {
        match self {
            AccelerationConfig::None => Ok(()),
            AccelerationConfig::Constant { relaxation } => {
                check_range("relaxation", *relaxation, |w| w > 0.0 && w <= 2.0, "a relaxation factor in (0, 2]")
            }
            AccelerationConfig::Aitken { initial_relaxation, data, preconditioner } => {
                check_initial_relaxation(*initial_relaxation)?;
                check_names("data", data)?;
                preconditioner.validate("preconditioner")
            }
            AccelerationConfig::IqnIls { data, initial_relaxation, filter, preconditioner, .. } => {
                if data.is_empty() {
                    return Err(InvalidSetting::new("data", "[]", "at least one field name (the primary data)"));
                }
                check_names("data", data)?;
                check_initial_relaxation(*initial_relaxation)?;
                filter.validate("filter")?;
                preconditioner.validate("preconditioner")
            }
            AccelerationConfig::IqnImvj(s) => {
                if s.data.is_empty() {
                    return Err(InvalidSetting::new("data", "[]", "at least one field name (the primary data)"));
                }
                check_names("data", &s.data)?;
                check_initial_relaxation(s.initial_relaxation)?;
                s.filter.validate("filter")?;
                s.preconditioner.validate("preconditioner")?;
                s.restart.validate("restart")
            }
        }
    }
}

impl RestartConfig {
    fn validate(&self, key: &str) -> Result<(), InvalidSetting> {
        match self {
            RestartConfig::Svd { truncation, .. } => check_range(
                &format!("{key}.truncation"),
                *truncation,
                |t| t > 0.0 && t < 1.0,
                "a fraction of the largest singular value in (0, 1), typically 1e-4",
            ),
            RestartConfig::None | RestartConfig::Zero { .. } | RestartConfig::LeastSquares { .. } => Ok(()),
        }
    }
}

impl FilterConfig {
    fn label(&self) -> String {
        match self {
            FilterConfig::None => "no filter".to_string(),
            FilterConfig::Qr1 { limit } => format!("qr1 {limit:e}"),
            FilterConfig::Qr2 { limit } => format!("qr2 {limit:e}"),
            FilterConfig::Qr3 { limit } => format!("qr3 {limit:e}"),
        }
    }

    fn validate(&self, key: &str) -> Result<(), InvalidSetting> {
        match self {
            FilterConfig::None => Ok(()),
            FilterConfig::Qr1 { limit } | FilterConfig::Qr2 { limit } | FilterConfig::Qr3 { limit } => check_range(
                &format!("{key}.limit"),
                *limit,
                |l| l > 0.0 && l < 1.0,
                "a relative limit in (0, 1), typically 1e-6 (qr1) or 1e-3..1e-2 (qr2, qr3)",
            ),
        }
    }
}

impl PreconditionerConfig {
    fn validate(&self, key: &str) -> Result<(), InvalidSetting> {
        if let PreconditionerConfig::Constant { scaling } = self {
            for (name, factor) in scaling {
                check_range(
                    &format!("{key}.scaling.{name}"),
                    *factor,
                    |f| f > 0.0,
                    "a positive finite scaling factor",
                )?;
            }
        }
        Ok(())
    }
}

fn check_initial_relaxation(w: f64) -> Result<(), InvalidSetting> {
    check_range("initial_relaxation", w, |w| w > 0.0 && w <= 1.0, "a relaxation factor in (0, 1]")
}

fn check_range(key: &str, value: f64, ok: impl Fn(f64) -> bool, allowed: &str) -> Result<(), InvalidSetting> {
    if value.is_finite() && ok(value) {
        Ok(())
    } else {
        Err(InvalidSetting::new(key, value, allowed))
    }
}

fn check_names(key: &str, names: &[String]) -> Result<(), InvalidSetting> {
    for (i, name) in names.iter().enumerate() {
        if names[..i].contains(name) {
            return Err(InvalidSetting::new(format!("{key}[{i}]"), format!("\"{name}\""), "each field listed once"));
        }
    }
    Ok(())
}
