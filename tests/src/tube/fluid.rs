//! The tube's fluid participant: reads the cross-section, writes the pressure.

use std::path::Path;

use protocol::config::{participant_section, ConfigError, InvalidSetting};
use protocol::{FieldSet, FieldSpec, InterfaceSpec, Metrics, Participant, ParticipantError, Sample, TimeWindow};

use super::config::{steps_in, wave_speed_squared, FluidConfig, WindowStartCrossSection};
use super::equations::{p_index, u_index, StepData};
use super::mesh::tube_mesh;
use super::newton::{NewtonSettings, TubeNewton};

pub const FLUID_MESH: &str = "fluid-nodes";
pub const PRESSURE: &str = "pressure";
pub const CROSS_SECTION: &str = "cross-section";

/// Velocity, pressure and cross-section at every node at one instant.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FlowState {
    pub u: Vec<f64>,
    pub p: Vec<f64>,
    pub a: Vec<f64>,
}

/// Run-wide extremes for `finish()`.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
struct RunSummary {
    windows: u64,
    max_inlet_pressure: f64,
    max_pressure: f64,
    min_pressure: f64,
    newton_iterations: usize,
}

/// Kind tag of the fluid's snapshots.
const SNAPSHOT_KIND: &str = "tube-fluid/1";

/// The fluid of the elastic tube (DESIGN.md section 6).
pub struct TubeFluid {
    config: FluidConfig,
    c2: f64,
    /// State at the start of the current window. `advance` never changes u and p here, so the
    /// checkpoint of the implicit schemes is this state itself.
    start: FlowState,
    /// Result of the last advance of the current window, made final by `accept_window`.
    pending: Option<(FlowState, usize)>,
    newton: TubeNewton,
    summary: RunSummary,
}

impl TubeFluid {
    /// A fluid in the initial state of DESIGN.md 6: u = u_in(0), p = 0, a = pi r0^2.
    pub fn new(config: FluidConfig) -> Result<Self, InvalidSetting> {
        config.validate()?;
        let nodes = config.cells.get() + 1;
        let a_rest = std::f64::consts::PI * config.r0 * config.r0;
        let start =
            FlowState { u: vec![config.inlet_velocity(0.0); nodes], p: vec![0.0; nodes], a: vec![a_rest; nodes] };
        let newton = TubeNewton::new(config.cells.get()).map_err(|e| {
            InvalidSetting::new("cells", config.cells.get(), format!("a size the sparse solver accepts ({e})"))
        })?;
        Ok(Self {
            c2: wave_speed_squared(config.young_modulus, config.r0),
            config,
            start,
            pending: None,
            newton,
            summary: RunSummary {
                min_pressure: f64::INFINITY,
                max_pressure: f64::NEG_INFINITY,
                max_inlet_pressure: f64::NEG_INFINITY,
                ..Default::default()
            },
        })
    }

    /// Reads `[participants.NAME]` of `scene` and validates it.
    pub fn from_scene(scene: &Path, name: &str) -> Result<Self, ConfigError> {
        let config: FluidConfig = participant_section(scene, name)?;
        Self::new(config).map_err(|e| e.in_scene(scene, &format!("participants.{name}")))
    }

    /// The state at the start of the current window (after `accept_window`: the accepted one).
    pub fn state(&self) -> &FlowState {
        &self.start
    }

    /// Replaces the window-start state (tests start from chosen states). Lengths must be N + 1.
    pub fn set_state(&mut self, state: FlowState) {
        self.start = state;
        self.pending = None;
    }

    pub fn config(&self) -> &FluidConfig {
        &self.config
    }

    fn check_cross_section<'a>(&self, window: &TimeWindow, read: &'a FieldSet) -> Result<&'a [f64], ParticipantError> {
        let a = read.require(CROSS_SECTION)?;
        if a.len() != self.config.cells.get() + 1 {
            return Err(ParticipantError::Protocol(format!(
                "'{CROSS_SECTION}' has {} values, the mesh has {} vertices",
                a.len(),
                self.config.cells.get() + 1
            )));
        }
        if let Some(i) = a.iter().position(|v| !(v.is_finite() && *v > 0.0)) {
            return Err(ParticipantError::Failed(format!(
                "window {} iteration {}: cross-section {} at vertex {i} is not a positive number",
                window.index, window.iteration, a[i]
            )));
        }
        Ok(a)
    }
}

impl Participant for TubeFluid {
    fn interface(&self) -> InterfaceSpec {
        InterfaceSpec {
            meshes: vec![tube_mesh(FLUID_MESH, self.config.length, self.config.cells.get())],
            reads: vec![FieldSpec { name: CROSS_SECTION.into(), mesh: FLUID_MESH.into(), components: 1 }],
            writes: vec![FieldSpec { name: PRESSURE.into(), mesh: FLUID_MESH.into(), components: 1 }],
        }
    }

    fn save_checkpoint(&mut self) {
        // `start` is the checkpoint: advance leaves it alone.
        self.pending = None;
    }

    fn restore_checkpoint(&mut self) {
        self.pending = None;
    }

    fn advance(&mut self, window: &TimeWindow, read: &FieldSet) -> Result<FieldSet, ParticipantError> {
        let a = self.check_cross_section(window, read)?.to_vec();
        if window.iteration == 1 && self.config.window_start_cross_section == WindowStartCrossSection::FirstRead {
            self.start.a.clone_from(&a);
        }
        let n = self.config.cells.get();
        if self.start.p[n] >= 2.0 * self.c2 {
            return Err(ParticipantError::Failed(format!(
                "window {}: outlet pressure {} is not below 2 c^2 = {}: the non-reflecting outlet is undefined",
                window.index,
                self.start.p[n],
                2.0 * self.c2
            )));
        }
        let steps = steps_in(window.size, self.config.time_step);
        let dt = window.size / steps as f64;
        let settings = NewtonSettings {
            tolerance: self.config.newton_tolerance,
            max_iterations: self.config.max_newton_iterations,
        };
        let mut x: Vec<f64> = (0..=n).flat_map(|i| [self.start.u[i], self.start.p[i]]).collect();
        let mut u0 = self.start.u.clone();
        let mut p0 = self.start.p.clone();
        let mut a0 = self.start.a.clone();
        let mut iterations = 0;
        let mut substeps = Vec::with_capacity(steps - 1);
        for step in 0..steps {
            // the cross-section at the step's end, interpolated in time over the window
            // (the window-end values themselves in the last step)
            let tau = (step + 1) as f64 / steps as f64;
            let a_step = if step + 1 == steps { a.clone() } else { read.sample(CROSS_SECTION, tau)? };
            let data = StepData {
                u0: &u0,
                p0: &p0,
                a0: &a0,
                a: &a_step,
                dx: self.config.length / n as f64,
                dt,
                u_inlet: self.config.inlet_velocity(window.start + (step + 1) as f64 * dt),
                c2: self.c2,
            };
            let outcome = self.newton.solve(&data, &mut x, settings).map_err(|e| {
                ParticipantError::Failed(format!(
                    "window {} iteration {} (t = {}), step {} of {steps}: {e}",
                    window.index,
                    window.iteration,
                    window.start,
                    step + 1
                ))
            })?;
            iterations += outcome.iterations;
            for i in 0..=n {
                u0[i] = x[u_index(i)];
                p0[i] = x[p_index(i)];
            }
            if step + 1 < steps {
                substeps.push(Sample { time: tau, values: p0.clone() });
            }
            a0 = a_step;
        }
        let pressure = p0.clone();
        self.pending = Some((FlowState { u: u0, p: p0, a }, iterations));
        Ok(FieldSet::new().with_substeps(PRESSURE, substeps, pressure))
    }

    fn accept_window(&mut self, window: &TimeWindow) -> Result<Metrics, ParticipantError> {
        let (state, iterations) = self.pending.take().ok_or_else(|| {
            ParticipantError::Protocol(format!("window {} accepted before any advance", window.index))
        })?;
        self.start = state;
        let s = &self.start;
        let n = self.config.cells.get();
        let max_p = s.p.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let min_p = s.p.iter().copied().fold(f64::INFINITY, f64::min);
        let sum = &mut self.summary;
        sum.windows += 1;
        sum.max_inlet_pressure = sum.max_inlet_pressure.max(s.p[0]);
        sum.max_pressure = sum.max_pressure.max(max_p);
        sum.min_pressure = sum.min_pressure.min(min_p);
        sum.newton_iterations += iterations;
        Ok(vec![
            ("inlet_pressure_pa".into(), s.p[0]),
            ("outlet_pressure_pa".into(), s.p[n]),
            ("max_pressure_pa".into(), max_p),
            ("min_pressure_pa".into(), min_p),
            ("inlet_velocity_m_s".into(), s.u[0]),
            ("mean_velocity_m_s".into(), s.u.iter().sum::<f64>() / (n + 1) as f64),
            ("outlet_velocity_m_s".into(), s.u[n]),
            ("newton_iterations".into(), iterations as f64),
        ])
    }

    fn write_snapshot(&self) -> Result<Vec<u8>, ParticipantError> {
        Ok(protocol::codec::encode_snapshot(SNAPSHOT_KIND, &(&self.start, &self.summary)))
    }

    fn read_snapshot(&mut self, bytes: &[u8]) -> Result<(), ParticipantError> {
        let (start, summary): (FlowState, RunSummary) = protocol::codec::decode_snapshot(SNAPSHOT_KIND, bytes)
            .map_err(|e| protocol::participant::snapshot_error("tube-fluid", e))?;
        let nodes = self.config.cells.get() + 1;
        if [start.u.len(), start.p.len(), start.a.len()] != [nodes; 3] {
            return Err(ParticipantError::BadInput(format!(
                "tube-fluid: snapshot of {} nodes, this tube has {nodes}",
                start.u.len()
            )));
        }
        self.set_state(start);
        self.summary = summary;
        Ok(())
    }

    fn finish(&mut self) -> Result<Metrics, ParticipantError> {
        let s = &self.summary;
        Ok(vec![
            ("fluid_windows".into(), s.windows as f64),
            ("max_inlet_pressure_pa".into(), s.max_inlet_pressure),
            ("max_pressure_pa".into(), s.max_pressure),
            ("min_pressure_pa".into(), s.min_pressure),
            ("final_inlet_pressure_pa".into(), self.start.p[0]),
            ("total_newton_iterations".into(), s.newton_iterations as f64),
        ])
    }
}
