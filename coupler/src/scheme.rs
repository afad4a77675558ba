//! The coupling schemes: one time-window loop for all four, with the implicit iteration inside.
//!
//! Data live on the sender's mesh; a route maps them when a participant reads them. In serial
//! schemes the second participant's written data are accelerated, in parallel schemes all
//! data are. The residual r = x~ - x is taken before acceleration, per field; on convergence
//! the un-accelerated x~ is accepted and starts the next window (preCICE's semantics).

use std::time::Instant;

use protocol::waveform::WaveformError;
use protocol::{FieldSet, Metrics, Sample, TimeWindow};

use crate::acceleration::{self, Acceleration, AccelerationError, AccelerationState, DataLayout};
use crate::convergence::{ConvergenceError, ConvergenceMonitor};
pub use crate::coupled_state::{SchemeState, Timings};
use crate::exchange::Route;
use crate::mapping::MappingError;
use crate::observer::{notify, Observer, ObserverError, RunEvent, StopReason, WindowOutcome, WindowRecord};
use crate::peer::{Peer, PeerError};
use crate::scene::{CouplingConfig, Extrapolation, OnMaxIterations, SchemeKind};
use crate::substep_grid::{grid_of, write_samples, WindowWaveform};

/// Why a coupled run stopped before its end time. `Display` is the one-line diagnosis;
/// windows are counted from 1 there, as in the logs (`TimeWindow::index` counts from 0).
#[derive(Debug, thiserror::Error)]
pub enum SchemeError {
    #[error("window {} (t = {time:.6} s), iteration {iteration}: {source}", .window + 1)]
    Peer { window: u64, time: f64, iteration: u32, source: PeerError },
    /// The one finiteness check of received values: on arrival, before any use.
    #[error("window {} (t = {time:.6} s), iteration {iteration}: field '{data}'{at} written by '{participant}' is not finite at vertex {vertex}, component {component} ({value})", .window + 1)]
    NonFinite {
        window: u64,
        time: f64,
        iteration: u32,
        data: String,
        /// Empty for window-end values, else " (substep at relative time t)".
        at: String,
        participant: String,
        vertex: usize,
        component: usize,
        value: f64,
    },
    /// Substeps of accelerated data that cannot be read on the acceleration's time grid.
    #[error("window {}, iteration {iteration}: substeps of the accelerated data: {source}", .window + 1)]
    Waveform { window: u64, iteration: u32, source: WaveformError },
    #[error("window {} (t = {time:.6} s): not converged after {iterations} iterations ({residuals}); raise coupling.max_iterations, use a stronger acceleration, a smaller window, or set coupling.on_max_iterations = \"accept\"", .window + 1)]
    NotConverged { window: u64, time: f64, iterations: u32, residuals: String },
    #[error("window {}, iteration {iteration}: acceleration: {source}", .window + 1)]
    Acceleration { window: u64, iteration: u32, source: AccelerationError },
    #[error("window {}, iteration {iteration}: convergence measure: {source}", .window + 1)]
    Convergence { window: u64, iteration: u32, source: ConvergenceError },
    #[error("mapping of '{data}': {source}")]
    Mapping { data: String, source: MappingError },
    #[error("initial data of '{data}' from '{participant}': {len} values, the mesh needs {expected}")]
    InitialData { data: String, participant: String, len: usize, expected: usize },
    #[error("window {}, iteration {iteration}: '{participant}' wrote {len} values of '{data}', its mesh needs {expected}", .window + 1)]
    WrongSize { window: u64, iteration: u32, data: String, participant: String, len: usize, expected: usize },
    #[error("writing the run's logs: {0}")]
    Output(#[from] std::io::Error),
    #[error("checkpoint after window {window}: {reason}")]
    Checkpoint { window: u64, reason: String },
    /// A saved state (resumed run) that does not fit this scene's routes or acceleration.
    #[error("the checkpoint does not fit the scene: {0}")]
    Restore(String),
}

impl From<ObserverError> for SchemeError {
    fn from(e: ObserverError) -> Self {
        match e {
            ObserverError::Output(e) => SchemeError::Output(e),
            ObserverError::Checkpoint { window, reason } => SchemeError::Checkpoint { window, reason },
            // named as the participant's failure in the last accepted window (a termination
            // request while it writes keeps its exit code)
            ObserverError::Snapshot { window, time, source } => {
                SchemeError::Peer { window: window.saturating_sub(1), time, iteration: 0, source }
            }
        }
    }
}

impl SchemeError {
    /// The exit code a termination request asked for, if this is one.
    pub fn termination_code(&self) -> Option<i32> {
        match self {
            SchemeError::Peer { source, .. } => match source.kind {
                protocol::connection::LinkErrorKind::Terminated(code) => Some(code),
                _ => None,
            },
            _ => None,
        }
    }
}

/// Counts of a run, whatever its end.
#[derive(Debug, Clone, Default)]
pub struct Progress {
    pub windows: u64,
    pub total_iterations: u64,
    pub max_iterations: u32,
    pub timings: Timings,
    /// The accepted values of each route at the end of the last window (sender mesh).
    pub final_values: Vec<(String, Vec<f64>)>,
}

/// The windows of a run: fixed size, the last one shortened to end exactly at `end_time`.
pub fn windows(end_time: f64, size: f64) -> impl Iterator<Item = (f64, f64)> {
    TimeWindow::grid(end_time, size).map(|w| (w.start, w.size))
}

/// One route's data in the coupling loop, all on the sender's mesh.
#[derive(Debug, Clone, Default)]
struct CouplingData {
    /// x: what the receiver reads in the next iteration (after a window: the accepted values).
    values: Vec<f64>,
    /// x_k: what the receiver read in this iteration (the previous iterate).
    sent: Vec<f64>,
    /// x~_k: what the sender wrote in this iteration (checked finite on arrival).
    returned: Vec<f64>,
    /// The accepted values of the last window: the window's start, the first sample of the
    /// receiver's waveform.
    window_start: Vec<f64>,
    /// The substeps (relative times below 1) the receiver reads with `values`: the sender's
    /// as they came, or for accelerated data the accelerated ones on `grid`.
    substeps: Vec<Sample>,
    /// The sender's substeps of this iteration (accelerated data only; `substeps` for others).
    returned_substeps: Vec<Sample>,
    /// The relative times at which accelerated substeps enter the acceleration (see
    /// substep_grid.rs); empty for window-end data.
    grid: Vec<f64>,
    /// Whether the acceleration computes `values` (else they are what came back).
    accelerated: bool,
    /// Whether the receiver reads `values` in a window's first iteration before the sender
    /// has written them (serial: the second participant's data; parallel: all): the first
    /// iterate that `coupling.extrapolation` sets.
    guessed: bool,
    /// Whether substeps that came after the acceleration's layout was fixed were reported.
    substeps_reported: bool,
}

impl CouplingData {
    /// Entries of this route in the accelerated vector: its values at each grid time and at
    /// the window end.
    fn accelerated_len(&self) -> usize {
        self.values.len() * (self.grid.len() + 1)
    }
}

/// The accelerated routes' data as the acceleration takes them: one vector per role, the
/// routes one after the other (the layout's order). Kept between iterations.
#[derive(Debug, Default)]
struct Stacked {
    sent: Vec<f64>,
    returned: Vec<f64>,
    next: Vec<f64>,
}

impl Stacked {
    fn gather(&mut self, data: &[CouplingData]) -> Result<(), WaveformError> {
        self.sent.clear();
        self.returned.clear();
        for d in data.iter().filter(|d| d.accelerated) {
            if !d.grid.is_empty() {
                let sent = WindowWaveform::new(&d.window_start, &d.substeps, &d.sent);
                let returned = WindowWaveform::new(&d.window_start, &d.returned_substeps, &d.returned);
                for &tau in &d.grid {
                    sent.push_linear_at(tau, &mut self.sent)?;
                    returned.push_linear_at(tau, &mut self.returned)?;
                }
            }
            self.sent.extend_from_slice(&d.sent);
            self.returned.extend_from_slice(&d.returned);
        }
        self.next.resize(self.sent.len(), 0.0);
        Ok(())
    }

    /// The next iterate into the accelerated routes' substeps and values.
    fn scatter_next(&self, data: &mut [CouplingData]) {
        let mut at = 0;
        for d in data.iter_mut().filter(|d| d.accelerated) {
            let (len, earlier) = (d.values.len(), d.values.len() * d.grid.len());
            write_samples(&d.grid, &self.next[at..at + earlier], &mut d.substeps);
            d.values.copy_from_slice(&self.next[at + earlier..at + earlier + len]);
            at += earlier + len;
        }
    }
}

/// Drives the peers through all windows. `peers` are in scheme order (first, second).
pub struct Scheme<'a> {
    config: &'a CouplingConfig,
    routes: &'a [Route],
    acceleration: Box<dyn Acceleration>,
    monitor: ConvergenceMonitor,
    progress: Progress,
    /// The accepted values to start from instead of initial data, and the end time of the
    /// last accepted window (resumed run).
    resumed: Option<(Vec<Vec<f64>>, f64)>,
    /// Per route, in scene order.
    data: Vec<CouplingData>,
    stacked: Stacked,
    /// Whether the acceleration has taken a step or a window: its layout (the substep grids)
    /// is fixed from then on.
    acceleration_started: bool,
    /// A restored acceleration state that fits only the layout with substeps (resumed run of
    /// subcycled accelerated data): taken when the grids are known.
    pending_state: Option<AccelerationState>,
}

/// A scene problem that only shows once the participants have announced their interfaces.
#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    /// A setting of `coupling.acceleration` (the key is placed under it).
    #[error("{0}")]
    Acceleration(protocol::config::InvalidSetting),
}

impl<'a> Scheme<'a> {
    pub fn new(config: &'a CouplingConfig, routes: &'a [Route], peers: usize) -> Result<Self, SetupError> {
        let second = peers.saturating_sub(1);
        // without acceleration the next iterate is what came back: those data pass on as they
        // come, with their substeps
        let accelerated: Vec<usize> = match (config.scheme, &config.acceleration) {
            (_, acceleration::AccelerationConfig::None) => Vec::new(),
            (SchemeKind::SerialImplicit, _) => (0..routes.len()).filter(|&r| routes[r].from == second).collect(),
            (SchemeKind::ParallelImplicit, _) => (0..routes.len()).collect(),
            _ => Vec::new(),
        };
        let guessed = |r: usize| match config.scheme {
            SchemeKind::SerialImplicit => routes[r].from == second,
            SchemeKind::ParallelImplicit => true,
            _ => false,
        };
        let data: Vec<CouplingData> = (0..routes.len())
            .map(|r| CouplingData {
                values: vec![0.0; routes[r].sender_len],
                accelerated: accelerated.contains(&r),
                guessed: guessed(r),
                ..Default::default()
            })
            .collect();
        let acceleration = build_acceleration(config, routes, &data)?;
        Ok(Self {
            config,
            routes,
            acceleration,
            monitor: ConvergenceMonitor::new(&config.convergence),
            progress: Progress {
                timings: Timings { participant_compute_s: vec![0.0; peers], ..Default::default() },
                ..Default::default()
            },
            resumed: None,
            data,
            stacked: Stacked::default(),
            acceleration_started: false,
            pending_state: None,
        })
    }

    /// Names of the convergence measures, as the convergence log's columns.
    pub fn measure_names(&self) -> Vec<String> {
        self.config
            .convergence
            .iter()
            .map(|c| format!("{}_{}", serde_plain_measure(c.measure), c.data.replace('-', "_")))
            .collect()
    }

    pub fn progress(&self) -> &Progress {
        &self.progress
    }

    /// Each route's name and values (after a window: the accepted ones).
    fn named_values(&self) -> Vec<(String, Vec<f64>)> {
        self.routes.iter().zip(&self.data).map(|(r, d)| (r.data.clone(), d.values.clone())).collect()
    }

    /// The state between windows, with `time` the end of the last accepted window.
    fn state(&self, time: f64) -> SchemeState {
        let p = &self.progress;
        SchemeState {
            windows: p.windows,
            time,
            values: self.named_values(),
            window_start: self.data.iter().map(|d| d.window_start.clone()).collect(),
            acceleration: self.acceleration.state(),
            total_iterations: p.total_iterations,
            max_iterations: p.max_iterations,
            timings: p.timings.clone(),
        }
    }

    /// Continues from a saved state (resumed run): `run` then starts at window `state.windows`
    /// from the saved values, without asking for initial data. The routes must be the same.
    pub fn restore(&mut self, state: SchemeState) -> Result<(), SchemeError> {
        let names: Vec<&str> = self.routes.iter().map(|r| r.data.as_str()).collect();
        let saved: Vec<&str> = state.values.iter().map(|(n, _)| n.as_str()).collect();
        if names != saved {
            return Err(SchemeError::Restore(format!("it exchanges {saved:?}, the scene {names:?}")));
        }
        let fits = |(route, start): (&Route, &Vec<f64>)| start.is_empty() || start.len() == route.sender_len;
        if state.window_start.len() != self.routes.len() || !self.routes.iter().zip(&state.window_start).all(fits) {
            let lengths: Vec<usize> = state.window_start.iter().map(Vec::len).collect();
            return Err(SchemeError::Restore(format!("its last window's start values have lengths {lengths:?}")));
        }
        for (route, (name, values)) in self.routes.iter().zip(&state.values) {
            if values.len() != route.sender_len {
                return Err(SchemeError::Restore(format!(
                    "'{name}' has {} values, the mesh now needs {}",
                    values.len(),
                    route.sender_len
                )));
            }
        }
        if state.timings.participant_compute_s.len() != self.progress.timings.participant_compute_s.len() {
            return Err(SchemeError::Restore(format!(
                "it has {} participants, the scene {}",
                state.timings.participant_compute_s.len(),
                self.progress.timings.participant_compute_s.len()
            )));
        }
        let substeps_may_come = self.routes.iter().zip(&self.data).any(|(r, d)| d.accelerated && r.substeps);
        if let Err(e) = self.acceleration.restore_state(state.acceleration.clone()) {
            // a state saved with accelerated substeps fits the layout those substeps give
            if !substeps_may_come {
                return Err(SchemeError::Restore(e.to_string()));
            }
            self.pending_state = Some(state.acceleration);
        }
        self.progress.windows = state.windows;
        self.progress.total_iterations = state.total_iterations;
        self.progress.max_iterations = state.max_iterations;
        self.progress.timings = state.timings;
        for (d, start) in self.data.iter_mut().zip(state.window_start) {
            d.window_start = start;
        }
        self.resumed = Some((state.values.into_iter().map(|(_, v)| v).collect(), state.time));
        Ok(())
    }

    /// Runs every window until `end_time`, or until something fails, telling `observers` every
    /// event (the last one `Finished`, also after a failure). After [`Scheme::restore`] the run
    /// goes on from the saved window. The progress so far stays readable after an error.
    pub fn run(
        &mut self,
        peers: &mut [Box<dyn Peer + '_>],
        end_time: f64,
        observers: &mut [&mut dyn Observer],
    ) -> Result<(), SchemeError> {
        let result = self.run_windows(peers, end_time, observers);
        let message = result.as_ref().err().map(ToString::to_string);
        let reason = match (&result, &message) {
            (Err(e), Some(message)) => e.termination_code().map_or(StopReason::Failed(message), StopReason::Terminated),
            _ => StopReason::EndTime,
        };
        let finished = notify(observers, &RunEvent::Finished(reason), peers, None);
        result?;
        Ok(finished?)
    }

    fn run_windows(
        &mut self,
        peers: &mut [Box<dyn Peer + '_>],
        end_time: f64,
        observers: &mut [&mut dyn Observer],
    ) -> Result<(), SchemeError> {
        // before the first window of a fresh or a resumed run: no snapshot holds them
        crate::announced::hand_over(self.routes, peers)?;
        let skip = self.progress.windows as usize;
        let measures = self.measure_names();
        let started = RunEvent::Started { measures: &measures, resumed: self.resumed.is_some() };
        notify(observers, &started, peers, None)?;
        match self.resumed.take() {
            Some((values, time)) => {
                // a run that ended with a shortened window cannot go on with full ones
                let end = windows(end_time, self.config.window).nth(skip.saturating_sub(1)).map(|(s, z)| s + z);
                if end != Some(time) {
                    return Err(SchemeError::Restore(format!(
                        "its last window ended at {time} s; with run.end_time = {end_time} s window {skip} ends at {}",
                        end.map_or("(none)".to_string(), |e| format!("{e} s"))
                    )));
                }
                self.data.iter_mut().zip(values).for_each(|(d, v)| d.values = v);
            }
            None => {
                self.initial_data(peers)?;
            }
        }
        let implicit = self.config.scheme.is_implicit() && peers.len() > 1;
        for (index, (start, size)) in windows(end_time, self.config.window).enumerate().skip(skip) {
            let index = index as u64;
            let _span = tracing::debug_span!("window", index).entered();
            self.monitor.start_window();
            let extrapolate = implicit && self.config.extrapolation == Extrapolation::Linear;
            for d in &mut self.data {
                // (the first window has no last window's start: it starts from the initial data)
                if extrapolate && d.guessed && d.window_start.len() == d.values.len() {
                    // window_start <- x_n, values <- 2 x_n - x_(n-1), in the same buffers
                    std::mem::swap(&mut d.window_start, &mut d.values);
                    d.values.iter_mut().zip(&d.window_start).for_each(|(previous, x)| *previous = 2.0 * x - *previous);
                } else {
                    d.window_start.clone_from(&d.values);
                }
                d.substeps.clear();
            }
            let max = if implicit { self.config.max_iterations.get() } else { 1 };
            let mut iteration = 1u32;
            notify(observers, &RunEvent::WindowStarted(TimeWindow { index, start, size, iteration }), peers, None)?;
            loop {
                let window = TimeWindow { index, start, size, iteration };
                self.iterate_once(peers, window, implicit)?;
                let converged = if implicit {
                    let (converged, measures) = self.assess(window)?;
                    notify(observers, &RunEvent::Iterated { window, measures: &measures, converged }, peers, None)?;
                    converged
                } else {
                    true
                };
                let done = converged && iteration >= self.config.min_iterations.get();
                let outcome = if !implicit {
                    Some(WindowOutcome::Explicit)
                } else if done {
                    Some(WindowOutcome::Converged)
                } else if iteration == max && self.config.on_max_iterations == OnMaxIterations::Accept {
                    Some(WindowOutcome::AcceptedAtMaxIterations)
                } else {
                    None
                };
                if let Some(outcome) = outcome {
                    self.accept(peers, window, outcome, observers)?;
                    break;
                }
                if iteration == max {
                    return Err(self.not_converged(window));
                }
                self.accelerate(window)?;
                iteration += 1;
            }
        }
        self.progress.final_values = self.named_values();
        Ok(())
    }

    fn initial_data(&mut self, peers: &mut [Box<dyn Peer + '_>]) -> Result<(), SchemeError> {
        for (p, peer) in peers.iter_mut().enumerate() {
            let data = peer.initial_data().map_err(|source| SchemeError::Peer {
                window: 0,
                time: 0.0,
                iteration: 0,
                source,
            })?;
            for (r, route) in self.routes.iter().enumerate().filter(|(_, r)| r.from == p) {
                if let Some(values) = data.get(&route.data) {
                    if values.len() != route.sender_len {
                        return Err(SchemeError::InitialData {
                            data: route.data.clone(),
                            participant: peer.name().to_string(),
                            len: values.len(),
                            expected: route.sender_len,
                        });
                    }
                    self.data[r].values = values.to_vec();
                }
            }
        }
        Ok(())
    }

    /// The read fields of participant `p` from the current values.
    fn read_for(&mut self, p: usize) -> Result<FieldSet, SchemeError> {
        let started = Instant::now();
        let mut read = FieldSet::new();
        for (route, d) in self.routes.iter().zip(&self.data).filter(|(r, _)| r.to == p) {
            route
                .deliver(&d.values, &d.window_start, &d.substeps, &mut read)
                .map_err(|source| SchemeError::Mapping { data: route.data.clone(), source })?;
        }
        self.progress.timings.mapping_s += started.elapsed().as_secs_f64();
        Ok(read)
    }

    /// One pass over the participants: each route's values become its `sent`, what comes back
    /// its `returned`. In serial schemes the second participant already reads the first one's
    /// new output (the values of its routes that are not accelerated are updated).
    fn iterate_once(
        &mut self,
        peers: &mut [Box<dyn Peer + '_>],
        window: TimeWindow,
        implicit: bool,
    ) -> Result<(), SchemeError> {
        let _span = tracing::debug_span!("iteration", k = window.iteration).entered();
        for d in &mut self.data {
            d.sent.clone_from(&d.values);
            d.returned.clone_from(&d.values);
        }
        let save = implicit && window.iteration == 1;
        let restore = implicit && window.iteration > 1;
        let groups: Vec<Vec<usize>> = if self.config.scheme.is_serial() {
            (0..peers.len()).map(|p| vec![p]).collect()
        } else {
            vec![(0..peers.len()).collect()]
        };
        for group in groups {
            let mut sent_at = Vec::new();
            for &p in &group {
                let read = self.read_for(p)?;
                peers[p]
                    .send_advance(window, save, restore, &read)
                    .map_err(|source| self.peer_error(window, source))?;
                sent_at.push(Instant::now());
            }
            for (&p, sent) in group.iter().zip(sent_at) {
                let (written, compute) = peers[p].wait_advanced().map_err(|source| self.peer_error(window, source))?;
                let waited = sent.elapsed().as_secs_f64();
                self.progress.timings.participant_compute_s[p] += compute;
                self.progress.timings.exchange_s += (waited - compute).max(0.0);
                for (r, route) in self.routes.iter().enumerate().filter(|(_, r)| r.from == p) {
                    let values = written.get(&route.data).unwrap_or(&[]);
                    if values.len() != route.sender_len {
                        return Err(SchemeError::WrongSize {
                            window: window.index,
                            iteration: window.iteration,
                            data: route.data.clone(),
                            participant: peers[p].name().to_string(),
                            len: values.len(),
                            expected: route.sender_len,
                        });
                    }
                    check_finite(window, route, None, peers[p].name(), values)?;
                    let d = &mut self.data[r];
                    d.returned.clear();
                    d.returned.extend_from_slice(values);
                    let substeps =
                        written.fields.iter().find(|f| f.name == route.data).map_or(&[][..], |f| f.earlier.as_slice());
                    for s in substeps {
                        if s.values.len() != route.sender_len {
                            return Err(SchemeError::WrongSize {
                                window: window.index,
                                iteration: window.iteration,
                                data: format!("{} (substep at relative time {})", route.data, s.time),
                                participant: peers[p].name().to_string(),
                                len: s.values.len(),
                                expected: route.sender_len,
                            });
                        }
                        check_finite(window, route, Some(s.time), peers[p].name(), &s.values)?;
                    }
                    // data that are not accelerated are passed on as they come; accelerated
                    // substeps go through the acceleration with the window-end values
                    let d = &mut self.data[r];
                    if !d.accelerated {
                        d.values.clone_from(&d.returned);
                        d.substeps.clear();
                        d.substeps.extend_from_slice(substeps);
                    } else if route.substeps {
                        d.returned_substeps.clear();
                        d.returned_substeps.extend_from_slice(substeps);
                        let late = d.grid.is_empty() && self.acceleration_started && !grid_of(substeps).is_empty();
                        if late && !d.substeps_reported {
                            tracing::warn!(data = %route.data, "substeps of accelerated data that start after the first accelerated window are not passed on: the receiver interpolates between the window start and the accelerated end values");
                            d.substeps_reported = true;
                        }
                    }
                }
            }
        }
        Ok(())
    }

    fn peer_error(&self, window: TimeWindow, source: PeerError) -> SchemeError {
        SchemeError::Peer { window: window.index, time: window.start, iteration: window.iteration, source }
    }

    fn assess(&mut self, window: TimeWindow) -> Result<(bool, Vec<f64>), SchemeError> {
        let started = Instant::now();
        let (routes, data) = (self.routes, &self.data);
        let lookup = |name: &str| {
            routes.iter().position(|r| r.data == name).map(|r| (data[r].sent.as_slice(), data[r].returned.as_slice()))
        };
        let verdict = self.monitor.assess(lookup).map_err(|source| SchemeError::Convergence {
            window: window.index,
            iteration: window.iteration,
            source,
        })?;
        let values: Vec<f64> = verdict.assessments.iter().map(|a| a.value).collect();
        tracing::trace!(window = window.index + 1, iteration = window.iteration, measures = ?values, converged = verdict.converged, "iteration");
        self.progress.timings.convergence_s += started.elapsed().as_secs_f64();
        Ok((verdict.converged, values))
    }

    /// The next iterate of the accelerated routes from their sent and returned values.
    fn accelerate(&mut self, window: TimeWindow) -> Result<(), SchemeError> {
        let started = Instant::now();
        self.fix_substep_grids(window)?;
        let stacked = &mut self.stacked;
        stacked.gather(&self.data).map_err(|source| SchemeError::Waveform {
            window: window.index,
            iteration: window.iteration,
            source,
        })?;
        self.acceleration.accelerate(&stacked.sent, &stacked.returned, &mut stacked.next).map_err(|source| {
            SchemeError::Acceleration { window: window.index, iteration: window.iteration, source }
        })?;
        stacked.scatter_next(&mut self.data);
        self.progress.timings.acceleration_s += started.elapsed().as_secs_f64();
        Ok(())
    }

    /// Before the acceleration's first step or window: the substep times each accelerated
    /// route's sender wrote become its grid, and the acceleration is built over values and
    /// substeps (unchanged, bit for bit, without substeps).
    fn fix_substep_grids(&mut self, window: TimeWindow) -> Result<(), SchemeError> {
        if self.acceleration_started {
            return Ok(());
        }
        self.acceleration_started = true;
        let mut with_substeps = false;
        for (route, d) in self.routes.iter().zip(&mut self.data).filter(|(_, d)| d.accelerated) {
            d.grid = if route.substeps { grid_of(&d.returned_substeps) } else { Vec::new() };
            with_substeps |= !d.grid.is_empty();
        }
        if with_substeps {
            self.acceleration = build_acceleration(self.config, self.routes, &self.data)
                .map_err(|SetupError::Acceleration(e)| SchemeError::Restore(e.to_string()))?;
        }
        if let Some(state) = self.pending_state.take() {
            self.acceleration.restore_state(state).map_err(|source| SchemeError::Acceleration {
                window: window.index,
                iteration: window.iteration,
                source,
            })?;
        }
        Ok(())
    }

    fn accept(
        &mut self,
        peers: &mut [Box<dyn Peer + '_>],
        window: TimeWindow,
        outcome: WindowOutcome,
        observers: &mut [&mut dyn Observer],
    ) -> Result<(), SchemeError> {
        if self.data.iter().any(|d| d.accelerated) {
            let started = Instant::now();
            self.fix_substep_grids(window)?;
            self.stacked.gather(&self.data).map_err(|source| SchemeError::Waveform {
                window: window.index,
                iteration: window.iteration,
                source,
            })?;
            let stacked = &self.stacked;
            self.acceleration.window_converged(&stacked.sent, &stacked.returned).map_err(|source| {
                SchemeError::Acceleration { window: window.index, iteration: window.iteration, source }
            })?;
            self.progress.timings.acceleration_s += started.elapsed().as_secs_f64();
        }
        for d in &mut self.data {
            d.values.clone_from(&d.returned);
        }
        let mut metrics: Metrics = Vec::new();
        let started = Instant::now();
        // all at once: the participants' wake-ups and their window ends overlap
        for peer in peers.iter_mut() {
            peer.send_accept(window).map_err(|source| self.peer_error(window, source))?;
        }
        for peer in peers.iter_mut() {
            let m = peer.wait_accepted().map_err(|source| self.peer_error(window, source))?;
            let name = peer.name().to_string();
            for (k, v) in m {
                let key = if metrics.iter().any(|(n, _)| *n == k) { format!("{name}_{k}") } else { k };
                metrics.push((key, v));
            }
        }
        let p = &mut self.progress;
        p.timings.window_end_s += started.elapsed().as_secs_f64();
        p.windows += 1;
        p.total_iterations += window.iteration as u64;
        p.max_iterations = p.max_iterations.max(window.iteration);
        let record = WindowRecord {
            window,
            iterations: window.iteration,
            total_iterations: p.total_iterations,
            outcome,
            stats: self.acceleration.stats(),
            metrics,
        };
        tracing::debug!(
            window = window.index + 1,
            time_s = window.end(),
            iterations = window.iteration,
            outcome = ?outcome,
            columns = record.stats.columns,
            "window accepted"
        );
        let started = Instant::now();
        let state = || self.state(window.end());
        notify(observers, &RunEvent::Accepted(&record), peers, Some(&state))?;
        self.progress.timings.output_s += started.elapsed().as_secs_f64();
        Ok(())
    }

    fn not_converged(&self, window: TimeWindow) -> SchemeError {
        let residuals: Vec<String> = self
            .routes
            .iter()
            .zip(&self.data)
            .map(|(route, d)| {
                let norm = d.sent.iter().zip(&d.returned).map(|(a, b)| (b - a) * (b - a)).sum::<f64>().sqrt();
                format!("|r({})| = {norm:.3e}", route.data)
            })
            .collect();
        SchemeError::NotConverged {
            window: window.index,
            time: window.start,
            iterations: window.iteration,
            residuals: residuals.join(", "),
        }
    }
}

/// The acceleration over the accelerated routes' values (and substeps on their grids).
fn build_acceleration(
    config: &CouplingConfig,
    routes: &[Route],
    data: &[CouplingData],
) -> Result<Box<dyn Acceleration>, SetupError> {
    let layout = routes
        .iter()
        .zip(data)
        .filter(|(_, d)| d.accelerated)
        .fold(DataLayout::new(), |l, (r, d)| l.with_block(&r.data, d.accelerated_len(), false));
    let acceleration_config =
        if layout.blocks.is_empty() { &acceleration::AccelerationConfig::None } else { &config.acceleration };
    acceleration::build(acceleration_config, layout)
        .map_err(|e| SetupError::Acceleration(e.under("coupling.acceleration")))
}

fn serde_plain_measure(m: crate::convergence::Measure) -> &'static str {
    match m {
        crate::convergence::Measure::Absolute => "absolute",
        crate::convergence::Measure::Relative => "relative",
        crate::convergence::Measure::ResidualRelative => "residual_relative",
    }
}

fn check_finite(
    window: TimeWindow,
    route: &Route,
    substep: Option<f64>,
    participant: &str,
    values: &[f64],
) -> Result<(), SchemeError> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(index) => Err(SchemeError::NonFinite {
            window: window.index,
            time: window.start,
            iteration: window.iteration,
            data: route.data.clone(),
            at: substep.map_or(String::new(), |t| format!(" (substep at relative time {t})")),
            participant: participant.to_string(),
            vertex: index / route.components.max(1),
            component: index % route.components.max(1),
            value: values[index],
        }),
    }
}
