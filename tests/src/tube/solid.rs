//! The tube's solid participant: independent rings, reads the pressure, writes the cross-section.

use std::path::Path;

use protocol::config::{participant_section, ConfigError, InvalidSetting};
use protocol::{FieldSet, FieldSpec, InterfaceSpec, Metrics, Participant, ParticipantError, Sample, TimeWindow};

use super::config::{steps_in, wave_speed_squared, SolidConfig};
use super::fluid::{CROSS_SECTION, PRESSURE};
use super::mesh::tube_mesh;

pub const SOLID_MESH: &str = "solid-nodes";
/// Kind tag of the solid's snapshots.
const SNAPSHOT_KIND: &str = "tube-solid/1";

/// The wall of the elastic tube (DESIGN.md section 6): a = a0 ((p0 - 2 c^2) / (p - 2 c^2))^2.
pub struct TubeSolid {
    config: SolidConfig,
    a0: f64,
    c2: f64,
    /// Cross-section of the last advance, made final by `accept_window`.
    pending: Option<Vec<f64>>,
    min_cross_section: f64,
    max_cross_section: f64,
}

impl TubeSolid {
    pub fn new(config: SolidConfig) -> Result<Self, InvalidSetting> {
        config.validate()?;
        Ok(Self {
            a0: std::f64::consts::PI * config.r0 * config.r0,
            c2: wave_speed_squared(config.young_modulus, config.r0),
            config,
            pending: None,
            min_cross_section: f64::INFINITY,
            max_cross_section: f64::NEG_INFINITY,
        })
    }

    /// Reads `[participants.NAME]` of `scene` and validates it.
    pub fn from_scene(scene: &Path, name: &str) -> Result<Self, ConfigError> {
        let config: SolidConfig = participant_section(scene, name)?;
        Self::new(config).map_err(|e| e.in_scene(scene, &format!("participants.{name}")))
    }

    /// The ring law at every node, or the node where it has no equilibrium.
    fn rings(&self, window: &TimeWindow, p: &[f64]) -> Result<Vec<f64>, ParticipantError> {
        p.iter()
            .enumerate()
            .map(|(i, &pi)| {
                self.cross_section(pi).ok_or_else(|| {
                    ParticipantError::Failed(format!(
                        "window {} iteration {}: pressure {pi} at vertex {i} is not a finite value below 2 c^2 = {}",
                        window.index,
                        window.iteration,
                        2.0 * self.c2
                    ))
                })
            })
            .collect()
    }

    /// The ring law at one node; `None` where p >= 2 c^2 (the ring has no equilibrium there).
    pub fn cross_section(&self, p: f64) -> Option<f64> {
        let limit = 2.0 * self.c2;
        (p.is_finite() && p < limit).then(|| {
            let ratio = (self.config.p0 - limit) / (p - limit);
            self.a0 * ratio * ratio
        })
    }
}

impl Participant for TubeSolid {
    fn interface(&self) -> InterfaceSpec {
        InterfaceSpec {
            meshes: vec![tube_mesh(SOLID_MESH, self.config.length, self.config.cells.get())],
            reads: vec![FieldSpec { name: PRESSURE.into(), mesh: SOLID_MESH.into(), components: 1 }],
            writes: vec![FieldSpec { name: CROSS_SECTION.into(), mesh: SOLID_MESH.into(), components: 1 }],
        }
    }

    fn initial_data(&mut self) -> Result<Option<FieldSet>, ParticipantError> {
        Ok(Some(FieldSet::new().with(CROSS_SECTION, vec![self.a0; self.config.cells.get() + 1])))
    }

    fn save_checkpoint(&mut self) {
        // The rings have no memory: nothing to save.
        self.pending = None;
    }

    fn restore_checkpoint(&mut self) {
        self.pending = None;
    }

    fn advance(&mut self, window: &TimeWindow, read: &FieldSet) -> Result<FieldSet, ParticipantError> {
        let p = read.require(PRESSURE)?;
        if p.len() != self.config.cells.get() + 1 {
            return Err(ParticipantError::Protocol(format!(
                "'{PRESSURE}' has {} values, the mesh has {} vertices",
                p.len(),
                self.config.cells.get() + 1
            )));
        }
        // massless rings: each step's cross-section follows the pressure read at its end
        let steps = steps_in(window.size, self.config.time_step);
        let mut substeps = Vec::with_capacity(steps - 1);
        for step in 1..steps {
            let tau = step as f64 / steps as f64;
            let a = self.rings(window, &read.sample(PRESSURE, tau)?)?;
            substeps.push(Sample { time: tau, values: a });
        }
        let a = self.rings(window, p)?;
        self.pending = Some(a.clone());
        Ok(FieldSet::new().with_substeps(CROSS_SECTION, substeps, a))
    }

    fn accept_window(&mut self, window: &TimeWindow) -> Result<Metrics, ParticipantError> {
        let a = self.pending.take().ok_or_else(|| {
            ParticipantError::Protocol(format!("window {} accepted before any advance", window.index))
        })?;
        let max = a.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let min = a.iter().copied().fold(f64::INFINITY, f64::min);
        self.max_cross_section = self.max_cross_section.max(max);
        self.min_cross_section = self.min_cross_section.min(min);
        Ok(vec![("max_cross_section_m2".into(), max), ("min_cross_section_m2".into(), min)])
    }

    fn write_snapshot(&self) -> Result<Vec<u8>, ParticipantError> {
        // the rings have no memory; the run's extremes are all there is
        Ok(protocol::codec::encode_snapshot(SNAPSHOT_KIND, &(self.min_cross_section, self.max_cross_section)))
    }

    fn read_snapshot(&mut self, bytes: &[u8]) -> Result<(), ParticipantError> {
        let (min, max): (f64, f64) = protocol::codec::decode_snapshot(SNAPSHOT_KIND, bytes)
            .map_err(|e| protocol::participant::snapshot_error("tube-solid", e))?;
        self.min_cross_section = min;
        self.max_cross_section = max;
        self.pending = None;
        Ok(())
    }

    fn finish(&mut self) -> Result<Metrics, ParticipantError> {
        Ok(vec![
            ("run_max_cross_section_m2".into(), self.max_cross_section),
            ("run_min_cross_section_m2".into(), self.min_cross_section),
        ])
    }
}
