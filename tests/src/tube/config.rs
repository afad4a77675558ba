//! Scene keys of the tube participants (`[participants.NAME]` with program `tube-fluid` or
//! `tube-solid`). Every default is the value of DESIGN.md section 6 (preCICE's elastic-tube-1d).

use std::num::NonZeroUsize;

use serde::Deserialize;

use crate::invalid::{finite, positive};
use protocol::config::InvalidSetting;

/// Which cross-section the fluid uses as a^n (the start of the window) in its time derivatives.
/// Both agree to the coupling tolerance; they differ in the last digits, which shifts some
/// windows' iteration counts by one.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum WindowStartCrossSection {
    /// The cross-section of the last advance of the previous window (the value the fluid used
    /// when the window converged), as preCICE 3's tutorial fluid does.
    #[default]
    LastAdvance,
    /// The cross-section received in the window's first iteration, i.e. the value the coupler
    /// accepted for the previous window (preCICE 2's tutorial fluid).
    FirstRead,
}

/// `tube-fluid` keys.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FluidConfig {
    /// Tube length (m). Default 10.
    #[serde(default = "default_length")]
    pub length: f64,
    /// Number of cells N; the mesh has N + 1 nodes. Default 100, at least 3.
    #[serde(default = "default_cells")]
    pub cells: NonZeroUsize,
    /// Mean inlet velocity (m/s). Default 10.
    #[serde(default = "default_velocity_mean")]
    pub inlet_velocity_mean: f64,
    /// Inlet velocity amplitude (m/s). Default 3.
    #[serde(default = "default_velocity_amplitude")]
    pub inlet_velocity_amplitude: f64,
    /// Inlet frequency f (Hz): u_in(t) = mean + amplitude sin(2 pi f t). Default 5 (= sin(10 pi t)).
    #[serde(default = "default_frequency")]
    pub inlet_velocity_frequency_hz: f64,
    /// Newton stops when |R| / sqrt(|p|^2 + |u|^2) < this (after at least one update). Default 1e-10.
    #[serde(default = "default_newton_tolerance")]
    pub newton_tolerance: f64,
    /// Newton updates allowed per step before the advance fails. Default 100.
    #[serde(default = "default_newton_iterations")]
    pub max_newton_iterations: usize,
    /// Time step (s) for subcycling inside a window: the window is split into ceil(window / time_step)
    /// equal steps. Default: none (one step per window, dt = window).
    #[serde(default)]
    pub time_step: Option<f64>,
    /// Young's modulus of the wall (Pa), for the outlet wave speed c^2 = E / (2 r0). Default 10000.
    #[serde(default = "default_young_modulus")]
    pub young_modulus: f64,
    /// Tube radius at rest (m); initial cross-section pi r0^2. Default 1/sqrt(pi) (cross-section 1).
    #[serde(default = "default_r0")]
    pub r0: f64,
    /// a^n of the time derivatives: "last-advance" (default) or "first-read".
    #[serde(default)]
    pub window_start_cross_section: WindowStartCrossSection,
}

/// `tube-solid` keys.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolidConfig {
    /// Tube length (m); must match the fluid's. Default 10.
    #[serde(default = "default_length")]
    pub length: f64,
    /// Number of cells N (N + 1 nodes); must match the fluid's. Default 100, at least 1.
    #[serde(default = "default_cells")]
    pub cells: NonZeroUsize,
    /// Young's modulus of the wall (Pa). Default 10000.
    #[serde(default = "default_young_modulus")]
    pub young_modulus: f64,
    /// Tube radius at rest (m); a0 = pi r0^2. Default 1/sqrt(pi) (a0 = 1).
    #[serde(default = "default_r0")]
    pub r0: f64,
    /// Pressure at which the cross-section is a0 (Pa). Default 0.
    #[serde(default)]
    pub p0: f64,
    /// Time step (s) at which the rings answer the pressure inside a window: ceil(window /
    /// time_step) equal steps, each a = f(p(t)) with p read interpolated in time, the earlier
    /// ones sent as substeps. Default: none (the window end only).
    #[serde(default)]
    pub time_step: Option<f64>,
}

/// The steps a participant takes in a window of `size` s with `time_step` (none: one): the
/// window split into ceil(size / time_step) equal steps (a step within round-off of the size
/// counts as the size).
pub fn steps_in(size: f64, time_step: Option<f64>) -> usize {
    match time_step {
        Some(h) => ((size / h) * (1.0 - 1e-12)).ceil().max(1.0) as usize,
        None => 1,
    }
}

fn default_length() -> f64 {
    10.0
}
fn default_cells() -> NonZeroUsize {
    NonZeroUsize::new(100).expect("non-zero")
}
fn default_velocity_mean() -> f64 {
    10.0
}
fn default_velocity_amplitude() -> f64 {
    3.0
}
fn default_frequency() -> f64 {
    5.0
}
fn default_newton_tolerance() -> f64 {
    1e-10
}
fn default_newton_iterations() -> usize {
    100
}
fn default_young_modulus() -> f64 {
    10000.0
}
fn default_r0() -> f64 {
    1.0 / std::f64::consts::PI.sqrt()
}

impl Default for FluidConfig {
    fn default() -> Self {
        Self {
            length: default_length(),
            cells: default_cells(),
            inlet_velocity_mean: default_velocity_mean(),
            inlet_velocity_amplitude: default_velocity_amplitude(),
            inlet_velocity_frequency_hz: default_frequency(),
            newton_tolerance: default_newton_tolerance(),
            max_newton_iterations: default_newton_iterations(),
            time_step: None,
            young_modulus: default_young_modulus(),
            r0: default_r0(),
            window_start_cross_section: WindowStartCrossSection::default(),
        }
    }
}

impl Default for SolidConfig {
    fn default() -> Self {
        Self {
            length: default_length(),
            cells: default_cells(),
            young_modulus: default_young_modulus(),
            r0: default_r0(),
            p0: 0.0,
            time_step: None,
        }
    }
}

/// c^2 = E / (2 r0), the squared wave speed of the tube wall (density 1).
pub fn wave_speed_squared(young_modulus: f64, r0: f64) -> f64 {
    young_modulus / (2.0 * r0)
}

impl FluidConfig {
    pub fn validate(&self) -> Result<(), InvalidSetting> {
        positive("length", self.length)?;
        if self.cells.get() < 3 {
            return Err(InvalidSetting::new(
                "cells",
                self.cells,
                "an integer >= 3 (the boundary stencils use 3 nodes)",
            ));
        }
        finite("inlet_velocity_mean", self.inlet_velocity_mean)?;
        finite("inlet_velocity_amplitude", self.inlet_velocity_amplitude)?;
        finite("inlet_velocity_frequency_hz", self.inlet_velocity_frequency_hz)?;
        positive("newton_tolerance", self.newton_tolerance)?;
        if self.max_newton_iterations == 0 {
            return Err(InvalidSetting::new("max_newton_iterations", 0, "an integer >= 1"));
        }
        if let Some(dt) = self.time_step {
            positive("time_step", dt)?;
        }
        positive("young_modulus", self.young_modulus)?;
        positive("r0", self.r0)
    }

    /// u_in(t) = mean + amplitude sin(2 pi f t).
    pub fn inlet_velocity(&self, t: f64) -> f64 {
        self.inlet_velocity_mean
            + self.inlet_velocity_amplitude * (2.0 * std::f64::consts::PI * self.inlet_velocity_frequency_hz * t).sin()
    }
}

impl SolidConfig {
    pub fn validate(&self) -> Result<(), InvalidSetting> {
        positive("length", self.length)?;
        positive("young_modulus", self.young_modulus)?;
        positive("r0", self.r0)?;
        finite("p0", self.p0)?;
        if let Some(dt) = self.time_step {
            positive("time_step", dt)?;
        }
        let limit = 2.0 * wave_speed_squared(self.young_modulus, self.r0);
        if self.p0 >= limit {
            return Err(InvalidSetting::new("p0", self.p0, format!("a pressure below 2 c^2 = E / r0 = {limit}")));
        }
        Ok(())
    }
}
