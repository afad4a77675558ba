//! The flat tables the acceleration settings are read from, and their conversion to the typed
//! settings by kind.
//!
//! Each table has every key of every kind as an optional field, so serde follows the key path
//! into it (a 0 in `coupling.acceleration.max_used_iterations` is reported at that key); the
//! conversion then refuses keys of another kind and fills in each kind's defaults.

use std::collections::BTreeMap;
use std::num::{NonZeroU32, NonZeroUsize};

use serde::Deserialize;

use super::config::{AccelerationConfig, FilterConfig, ImvjSettings, PreconditionerConfig, RestartConfig};
use super::tagged_table::{check_keys, required, KindKeyError};

/// preCICE's default `max-used-iterations` of IQN-ILS.
const ILS_MAX_USED_ITERATIONS: NonZeroUsize = NonZeroUsize::new(100).expect("100 is not zero");
/// preCICE's default `max-used-iterations` of IQN-IMVJ.
const IMVJ_MAX_USED_ITERATIONS: NonZeroUsize = NonZeroUsize::new(20).expect("20 is not zero");
/// preCICE's default `chunk-size` of IMVJ's restart.
pub(super) const CHUNK_SIZE: NonZeroUsize = NonZeroUsize::new(8).expect("8 is not zero");
/// preCICE's default `reused-time-windows-at-restart` (as many as the chunk).
const RESTART_REUSED_TIME_WINDOWS: usize = 8;
/// preCICE's default truncation of RS-SVD.
pub(super) const TRUNCATION: f64 = 1e-4;
/// preCICE 3.x's default `time-windows-reused` of IQN-ILS.
const ILS_TIME_WINDOWS_REUSED: usize = 10;
/// preCICE's default initial relaxation of Aitken.
const AITKEN_RELAXATION: f64 = 0.5;
/// preCICE's default initial relaxation of the quasi-Newton methods.
const IQN_RELAXATION: f64 = 0.1;

#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(rename_all = "kebab-case")]
enum AccelerationKind {
    None,
    Constant,
    Aitken,
    IqnIls,
    IqnImvj,
}

/// The `acceleration` table: `kind` and the keys of all kinds.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct AccelerationTable {
    kind: AccelerationKind,
    relaxation: Option<f64>,
    initial_relaxation: Option<f64>,
    data: Option<Vec<String>>,
    enforce_initial_relaxation: Option<bool>,
    max_used_iterations: Option<NonZeroUsize>,
    time_windows_reused: Option<usize>,
    filter: Option<FilterConfig>,
    preconditioner: Option<PreconditionerConfig>,
    restart: Option<RestartConfig>,
}

const IQN_KEYS: [&str; 7] = [
    "data",
    "initial_relaxation",
    "enforce_initial_relaxation",
    "max_used_iterations",
    "time_windows_reused",
    "filter",
    "preconditioner",
];
const IMVJ_KEYS: [&str; 8] = [
    "data",
    "initial_relaxation",
    "enforce_initial_relaxation",
    "max_used_iterations",
    "time_windows_reused",
    "filter",
    "preconditioner",
    "restart",
];

impl TryFrom<AccelerationTable> for AccelerationConfig {
    type Error = KindKeyError;

    fn try_from(t: AccelerationTable) -> Result<Self, KindKeyError> {
        let given = [
            ("relaxation", t.relaxation.is_some()),
            ("initial_relaxation", t.initial_relaxation.is_some()),
            ("data", t.data.is_some()),
            ("enforce_initial_relaxation", t.enforce_initial_relaxation.is_some()),
            ("max_used_iterations", t.max_used_iterations.is_some()),
            ("time_windows_reused", t.time_windows_reused.is_some()),
            ("filter", t.filter.is_some()),
            ("preconditioner", t.preconditioner.is_some()),
            ("restart", t.restart.is_some()),
        ];
        Ok(match t.kind {
            AccelerationKind::None => {
                check_keys("none", &given, &[])?;
                AccelerationConfig::None
            }
            AccelerationKind::Constant => {
                check_keys("constant", &given, &["relaxation"])?;
                AccelerationConfig::Constant { relaxation: required("constant", "relaxation", t.relaxation)? }
            }
            AccelerationKind::Aitken => {
                check_keys("aitken", &given, &["initial_relaxation", "data", "preconditioner"])?;
                AccelerationConfig::Aitken {
                    initial_relaxation: t.initial_relaxation.unwrap_or(AITKEN_RELAXATION),
                    data: t.data.unwrap_or_default(),
                    preconditioner: t.preconditioner.unwrap_or_default(),
                }
            }
            AccelerationKind::IqnIls => {
                check_keys("iqn-ils", &given, &IQN_KEYS)?;
                AccelerationConfig::IqnIls {
                    data: required("iqn-ils", "data", t.data)?,
                    initial_relaxation: t.initial_relaxation.unwrap_or(IQN_RELAXATION),
                    enforce_initial_relaxation: t.enforce_initial_relaxation.unwrap_or(false),
                    max_used_iterations: t.max_used_iterations.unwrap_or(ILS_MAX_USED_ITERATIONS),
                    time_windows_reused: t.time_windows_reused.unwrap_or(ILS_TIME_WINDOWS_REUSED),
                    filter: t.filter.unwrap_or_default(),
                    preconditioner: t.preconditioner.unwrap_or_default(),
                }
            }
            AccelerationKind::IqnImvj => {
                check_keys("iqn-imvj", &given, &IMVJ_KEYS)?;
                AccelerationConfig::IqnImvj(ImvjSettings {
                    data: required("iqn-imvj", "data", t.data)?,
                    initial_relaxation: t.initial_relaxation.unwrap_or(IQN_RELAXATION),
                    enforce_initial_relaxation: t.enforce_initial_relaxation.unwrap_or(false),
                    max_used_iterations: t.max_used_iterations.unwrap_or(IMVJ_MAX_USED_ITERATIONS),
                    time_windows_reused: t.time_windows_reused.unwrap_or(0),
                    filter: t.filter.unwrap_or_default(),
                    preconditioner: t.preconditioner.unwrap_or_default(),
                    restart: t.restart.unwrap_or_default(),
                })
            }
        })
    }
}

#[derive(Debug, Clone, Copy, Deserialize)]
enum RestartKind {
    #[serde(rename = "none")]
    None,
    #[serde(rename = "rs-0")]
    Zero,
    #[serde(rename = "rs-ls")]
    LeastSquares,
    #[serde(rename = "rs-svd")]
    Svd,
}

/// The `restart` table of IQN-IMVJ.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RestartTable {
    kind: RestartKind,
    chunk_size: Option<NonZeroUsize>,
    reused_time_windows: Option<usize>,
    truncation: Option<f64>,
}

impl TryFrom<RestartTable> for RestartConfig {
    type Error = KindKeyError;

    fn try_from(t: RestartTable) -> Result<Self, KindKeyError> {
        let given = [
            ("chunk_size", t.chunk_size.is_some()),
            ("reused_time_windows", t.reused_time_windows.is_some()),
            ("truncation", t.truncation.is_some()),
        ];
        let chunk_size = t.chunk_size.unwrap_or(CHUNK_SIZE);
        Ok(match t.kind {
            RestartKind::None => {
                check_keys("none", &given, &[])?;
                RestartConfig::None
            }
            RestartKind::Zero => {
                check_keys("rs-0", &given, &["chunk_size"])?;
                RestartConfig::Zero { chunk_size }
            }
            RestartKind::LeastSquares => {
                check_keys("rs-ls", &given, &["chunk_size", "reused_time_windows"])?;
                let reused_time_windows = t.reused_time_windows.unwrap_or(RESTART_REUSED_TIME_WINDOWS);
                RestartConfig::LeastSquares { chunk_size, reused_time_windows }
            }
            RestartKind::Svd => {
                check_keys("rs-svd", &given, &["chunk_size", "truncation"])?;
                RestartConfig::Svd { chunk_size, truncation: t.truncation.unwrap_or(TRUNCATION) }
            }
        })
    }
}

#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(rename_all = "kebab-case")]
enum PreconditionerKind {
    Constant,
    Value,
    Residual,
    ResidualSum,
}

/// The `preconditioner` table of Aitken and the quasi-Newton methods.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct PreconditionerTable {
    kind: PreconditionerKind,
    scaling: Option<BTreeMap<String, f64>>,
    update_on_threshold: Option<bool>,
    freeze_after: Option<NonZeroU32>,
}

impl TryFrom<PreconditionerTable> for PreconditionerConfig {
    type Error = KindKeyError;

    fn try_from(t: PreconditionerTable) -> Result<Self, KindKeyError> {
        let given = [
            ("scaling", t.scaling.is_some()),
            ("update_on_threshold", t.update_on_threshold.is_some()),
            ("freeze_after", t.freeze_after.is_some()),
        ];
        let freeze_after = t.freeze_after;
        Ok(match t.kind {
            PreconditionerKind::Constant => {
                check_keys("constant", &given, &["scaling"])?;
                PreconditionerConfig::Constant { scaling: t.scaling.unwrap_or_default() }
            }
            PreconditionerKind::Value => {
                check_keys("value", &given, &["freeze_after"])?;
                PreconditionerConfig::Value { freeze_after }
            }
            PreconditionerKind::Residual => {
                check_keys("residual", &given, &["freeze_after"])?;
                PreconditionerConfig::Residual { freeze_after }
            }
            PreconditionerKind::ResidualSum => {
                check_keys("residual-sum", &given, &["update_on_threshold", "freeze_after"])?;
                // preCICE's `update-on-threshold` defaults to true.
                let update_on_threshold = t.update_on_threshold.unwrap_or(true);
                PreconditionerConfig::ResidualSum { update_on_threshold, freeze_after }
            }
        })
    }
}
