//! Time interpolation inside a window (waveforms) on a split oscillator with a known solution:
//! participant a integrates x' = v, participant b integrates v' = -x, each with the trapezoidal
//! rule over its own substeps, reading the other's data at the substep times. x = cos t,
//! v = -sin t.
//!
//! With the writers' substeps exchanged and linear interpolation, a window's converged
//! waveform iteration solves the trapezoidal equations of the whole system at every substep:
//! the subcycled run equals the run without subcycling at window = substep, and both converge
//! to the exact solution with the rule's order 2 as the substeps shrink. Data constant over the
//! window (degree 0, the coupler's behaviour before waveforms) or only window-end values
//! (`substeps = false`) leave an error set by the window that substeps do not remove.

use std::path::Path;

use coupler::exchange::build_routes;
use coupler::observer::{OnAccepted, WindowRecord};
use coupler::peer::{InProcess, Peer};
use coupler::scene::Scene;
use coupler::scheme::Scheme;
use protocol::{
    Elements, FieldSet, FieldSpec, InterfaceMesh, InterfaceSpec, Metrics, Participant, ParticipantError, Sample,
    TimeWindow,
};

/// One state variable y' = sign * (the read field), trapezoidal rule over `substeps` steps.
struct Half {
    read: &'static str,
    write: &'static str,
    sign: f64,
    substeps: usize,
    /// Value at the window start (the checkpoint) and after the last advance.
    start: f64,
    pending: f64,
}

impl Participant for Half {
    fn interface(&self) -> InterfaceSpec {
        let mesh = InterfaceMesh { name: "m".into(), dim: 2, coords: vec![0.0, 0.0], elements: Elements::None };
        let spec = |name: &str| FieldSpec { name: name.into(), mesh: "m".into(), components: 1 };
        InterfaceSpec { meshes: vec![mesh], reads: vec![spec(self.read)], writes: vec![spec(self.write)] }
    }
    fn initial_data(&mut self) -> Result<Option<FieldSet>, ParticipantError> {
        Ok(Some(FieldSet::new().with(self.write, vec![self.start])))
    }
    fn save_checkpoint(&mut self) {}
    fn restore_checkpoint(&mut self) {}
    fn advance(&mut self, window: &TimeWindow, read: &FieldSet) -> Result<FieldSet, ParticipantError> {
        let h = window.size / self.substeps as f64;
        let mut y = self.start;
        let mut before = read.sample(self.read, 0.0)?[0];
        let mut samples = Vec::new();
        for k in 1..=self.substeps {
            let tau = k as f64 / self.substeps as f64;
            let after = read.sample(self.read, tau)?[0];
            y += self.sign * 0.5 * h * (before + after);
            before = after;
            if k < self.substeps {
                samples.push(Sample { time: tau, values: vec![y] });
            }
        }
        self.pending = y;
        Ok(FieldSet::new().with_substeps(self.write, samples, vec![y]))
    }
    fn accept_window(&mut self, _: &TimeWindow) -> Result<Metrics, ParticipantError> {
        self.start = self.pending;
        Ok(vec![(self.write.to_string(), self.start)])
    }
}

const END: f64 = 1.0;

/// x and v at `END` for windows of `window` s, `substeps` steps per window in both
/// participants, the interpolation degree and the substep exchange of both fields.
fn run(window: f64, substeps: usize, degree: u8, exchange_substeps: bool) -> (f64, f64) {
    run_with(window, substeps, degree, exchange_substeps, r#"{ kind = "none" }"#)
}

/// As [`run`], with the acceleration table `acceleration` (of b's "v", the second
/// participant's data in the serial scheme).
fn run_with(window: f64, substeps: usize, degree: u8, exchange_substeps: bool, acceleration: &str) -> (f64, f64) {
    let text = format!(
        r#"
[run]
name = "waveform"
end_time = {END}
[coupling]
scheme = "serial-implicit"
first = "a"
window = {window}
max_iterations = 100
acceleration = {acceleration}
convergence = [
  {{ data = "x", measure = "absolute", limit = 1e-13 }},
  {{ data = "v", measure = "absolute", limit = 1e-13 }},
]
exchange = [
  {{ data = "x", from = "a", to = "b", mapping = "nearest-neighbor", waveform_degree = {degree}, substeps = {exchange_substeps} }},
  {{ data = "v", from = "b", to = "a", mapping = "nearest-neighbor", waveform_degree = {degree}, substeps = {exchange_substeps} }},
]
[participants.a]
program = "unused"
[participants.b]
program = "unused"
"#
    );
    let scene = Scene::from_table(Path::new("waveform.toml"), text.parse().expect("toml")).expect("valid scene");
    let a = Half { read: "v", write: "x", sign: 1.0, substeps, start: 1.0, pending: 1.0 };
    let b = Half { read: "x", write: "v", sign: -1.0, substeps, start: 0.0, pending: 0.0 };
    let mut peers: Vec<Box<dyn Peer>> = vec![Box::new(InProcess::new("a", a)), Box::new(InProcess::new("b", b))];
    let specs: Vec<(&str, &InterfaceSpec)> = peers.iter().map(|p| (p.name(), p.interface())).collect();
    let routes = build_routes(&scene.coupling.exchange, &specs).expect("routes");
    let mut scheme = Scheme::new(&scene.coupling, &routes, 2).expect("scheme");
    let mut last = Vec::new();
    let mut keep_last = OnAccepted(|r: &WindowRecord| last.clone_from(&r.metrics));
    scheme.run(&mut peers, scene.run.end_time, &mut [&mut keep_last]).expect("run");
    let value = |name: &str| last.iter().find(|(k, _)| k == name).expect(name).1;
    (value("x"), value("v"))
}

/// Distance from the exact solution at `END`.
fn error((x, v): (f64, f64)) -> f64 {
    ((x - END.cos()).powi(2) + (v + END.sin()).powi(2)).sqrt()
}

const WINDOW: f64 = 0.1;

#[test]
fn exchanged_substeps_make_the_subcycled_run_the_run_at_the_substep_size() {
    for n in [2usize, 4, 8] {
        let subcycled = run(WINDOW, n, 1, true);
        let fine = run(WINDOW / n as f64, 1, 1, true);
        // both converged each window to 1e-13 (absolute, O(1) values); over 10..80 windows
        // the differences stay below 1e-11
        let d = ((subcycled.0 - fine.0).powi(2) + (subcycled.1 - fine.1).powi(2)).sqrt();
        assert!(d < 1e-11, "{n} substeps: {subcycled:?} vs window {}: {fine:?} ({d:e})", WINDOW / n as f64);
    }
}

#[test]
fn with_interpolation_the_error_falls_with_the_trapezoidal_order_as_substeps_shrink() {
    let errors: Vec<f64> = [2usize, 4, 8].iter().map(|&n| error(run(WINDOW, n, 1, true))).collect();
    for pair in errors.windows(2) {
        let order = (pair[0] / pair[1]).log2();
        // the trapezoidal rule is second order; its error constant at h = 0.05 .. 0.0125 moves
        // the observed order by well under 0.05
        assert!((order - 2.0).abs() < 0.05, "errors {errors:?}: observed order {order}");
    }
}

#[test]
fn constant_or_window_end_data_leave_an_error_that_substeps_do_not_remove() {
    let linear: Vec<f64> = [2usize, 4, 8].iter().map(|&n| error(run(WINDOW, n, 1, true))).collect();
    for (degree, substeps) in [(0u8, false), (1, false)] {
        let errors: Vec<f64> = [2usize, 4, 8].iter().map(|&n| error(run(WINDOW, n, degree, substeps))).collect();
        // the data's own error (O(window) for constant, O(window^2) for linear between the
        // window's ends) stays: 8 substeps gain less than a factor 2 over 2 substeps, while
        // exchanged substeps gain 16 (second order)
        assert!(errors[2] > 0.5 * errors[0], "degree {degree}, substeps {substeps}: {errors:?}");
        assert!(errors[2] > 10.0 * linear[2], "degree {degree}, substeps {substeps}: {errors:?} vs {linear:?}");
    }
}

/// The accelerations act on the whole waveform of b's "v" (its substeps and window end, as
/// preCICE 3 with `substeps = true`): converged, the subcycled run is still the run at
/// window = substep. Before, the acceleration saw window-end values only and the substeps of
/// "v" were dropped.
#[test]
fn accelerated_substeps_keep_the_subcycled_run_the_run_at_the_substep_size() {
    for acceleration in [
        r#"{ kind = "constant", relaxation = 0.7 }"#,
        r#"{ kind = "aitken" }"#,
        r#"{ kind = "iqn-ils", data = ["v"] }"#,
        r#"{ kind = "iqn-imvj", data = ["v"] }"#,
    ] {
        for n in [2usize, 4] {
            let subcycled = run_with(WINDOW, n, 1, true, acceleration);
            let fine = run_with(WINDOW / n as f64, 1, 1, true, acceleration);
            // each window converged to 1e-13 absolute (O(1) values), as in the test without
            // acceleration above
            let d = ((subcycled.0 - fine.0).powi(2) + (subcycled.1 - fine.1).powi(2)).sqrt();
            assert!(d < 1e-11, "{acceleration}, {n} substeps: {subcycled:?} vs {fine:?} ({d:e})");
        }
    }
    // and with quasi-Newton the subcycled run converges at the trapezoidal order as the
    // substeps shrink (same bound as without acceleration above)
    let iqn = r#"{ kind = "iqn-ils", data = ["v"] }"#;
    let errors: Vec<f64> = [2usize, 4, 8].iter().map(|&n| error(run_with(WINDOW, n, 1, true, iqn))).collect();
    for pair in errors.windows(2) {
        let order = (pair[0] / pair[1]).log2();
        println!("iqn-ils, errors {errors:?}: observed order {order}");
        assert!((order - 2.0).abs() < 0.05, "iqn-ils, errors {errors:?}: observed order {order}");
    }
}
