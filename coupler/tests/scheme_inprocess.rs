//! The scheme loop driven in-process (no transport): min/max iterations and what happens at
//! max iterations, on a scalar fixed point with a known root.

use std::path::Path;

use coupler::exchange::build_routes;
use coupler::observer::{Observer, ObserverError, RunAccess, RunEvent, StopReason, WindowOutcome, WindowRecord};
use coupler::peer::{InProcess, Peer};
use coupler::scene::Scene;
use coupler::scheme::{Scheme, SchemeError};
use protocol::{
    Elements, FieldSet, FieldSpec, InterfaceMesh, InterfaceSpec, Metrics, Participant, ParticipantError, TimeWindow,
};

/// One vertex; writes `write` = f(read) with f chosen per participant.
struct Scalar {
    read: &'static str,
    write: &'static str,
    f: fn(f64) -> f64,
    last: f64,
}

impl Participant for Scalar {
    fn interface(&self) -> InterfaceSpec {
        let mesh = InterfaceMesh { name: "m".into(), dim: 2, coords: vec![0.0, 0.0], elements: Elements::None };
        let spec = |name: &str| FieldSpec { name: name.into(), mesh: "m".into(), components: 1 };
        InterfaceSpec { meshes: vec![mesh], reads: vec![spec(self.read)], writes: vec![spec(self.write)] }
    }
    fn save_checkpoint(&mut self) {}
    fn restore_checkpoint(&mut self) {}
    fn advance(&mut self, _: &TimeWindow, read: &FieldSet) -> Result<FieldSet, ParticipantError> {
        self.last = (self.f)(read.require(self.read)?[0]);
        Ok(FieldSet::new().with(self.write, vec![self.last]))
    }
    fn accept_window(&mut self, _: &TimeWindow) -> Result<Metrics, ParticipantError> {
        Ok(vec![(format!("{}_value", self.write), self.last)])
    }
}

fn scene(coupling_extra: &str) -> Scene {
    let text = format!(
        r#"
[run]
name = "inprocess"
end_time = 3.0
[coupling]
first = "a"
window = 1.0
convergence = [ {{ data = "x", measure = "absolute", limit = 1e-10 }} ]
exchange = [
  {{ data = "y", from = "a", to = "b", mapping = "nearest-neighbor" }},
  {{ data = "x", from = "b", to = "a", mapping = "nearest-neighbor" }},
]
{coupling_extra}
[participants.a]
program = "unused"
[participants.b]
program = "unused"
"#
    );
    Scene::from_table(Path::new("inprocess.toml"), text.parse().expect("toml")).expect("valid scene")
}

/// The events of a run, one line each, and the accepted windows' records.
#[derive(Default)]
struct Events {
    lines: Vec<String>,
    records: Vec<WindowRecord>,
}

impl Observer for Events {
    fn observe(&mut self, event: &RunEvent<'_>, run: &mut RunAccess<'_, '_, '_>) -> Result<(), ObserverError> {
        let line = match event {
            RunEvent::Started { measures, resumed } => format!("started {measures:?} resumed={resumed}"),
            RunEvent::WindowStarted(w) => format!("window {} at {}", w.index + 1, w.start),
            RunEvent::Iterated { window, converged, .. } => {
                format!("iteration {} converged={converged}", window.iteration)
            }
            RunEvent::Accepted(r) => {
                // the coupled state is there for a checkpoint, counting this window
                let state = run.state().expect("state of an accepted window");
                assert_eq!(state.windows, r.window.index + 1);
                self.records.push((*r).clone());
                format!("accepted {:?} after {}", r.outcome, r.iterations)
            }
            RunEvent::Finished(StopReason::Failed(reason)) => format!("failed: {reason}"),
            RunEvent::Finished(reason) => format!("finished {reason:?}"),
        };
        self.lines.push(line);
        Ok(())
    }
}

/// Runs a = cos, b = identity: the root of x = cos x is 0.7390851332151607.
fn run(scene: &Scene) -> (Result<(), SchemeError>, Vec<WindowRecord>) {
    let (result, events) = run_observed(scene);
    (result, events.records)
}

fn run_observed(scene: &Scene) -> (Result<(), SchemeError>, Events) {
    let mut peers: Vec<Box<dyn Peer>> = vec![
        Box::new(InProcess::new("a", Scalar { read: "x", write: "y", f: f64::cos, last: 0.0 })),
        Box::new(InProcess::new("b", Scalar { read: "y", write: "x", f: |u| u, last: 0.0 })),
    ];
    let specs: Vec<(&str, &InterfaceSpec)> = peers.iter().map(|p| (p.name(), p.interface())).collect();
    let routes = build_routes(&scene.coupling.exchange, &specs).expect("routes");
    let mut scheme = Scheme::new(&scene.coupling, &routes, 2).expect("scheme");
    let mut events = Events::default();
    let result = scheme.run(&mut peers, scene.run.end_time, &mut [&mut events]);
    (result, events)
}

/// Every observer sees the run's events in order, each window's outcome typed, and the stop
/// reason last: the end time, or the failure with its diagnosis.
#[test]
fn observers_see_every_event_in_order_and_the_stop_reason() {
    let (result, events) = run_observed(&scene(
        "max_iterations = 2
on_max_iterations = \"accept\"",
    ));
    result.expect("run");
    let window = |k: u32| {
        vec![
            format!("window {k} at {}", k - 1),
            "iteration 1 converged=false".to_string(),
            "iteration 2 converged=false".to_string(),
            "accepted AcceptedAtMaxIterations after 2".to_string(),
        ]
    };
    let mut expected = vec!["started [\"absolute_x\"] resumed=false".to_string()];
    (1..=3).for_each(|k| expected.extend(window(k)));
    expected.push("finished EndTime".to_string());
    assert_eq!(events.lines, expected);

    let (result, events) = run_observed(&scene("max_iterations = 2"));
    let message = result.expect_err("not converged in 2 iterations").to_string();
    assert_eq!(events.lines.len(), 5, "{:?}", events.lines);
    assert_eq!(events.lines.last(), Some(&format!("failed: {message}")));
}

const ROOT: f64 = 0.739_085_133_215_160_7;

#[test]
fn converges_to_the_root_and_reuses_it_in_later_windows() {
    let (result, records) = run(&scene("acceleration = { kind = \"aitken\", initial_relaxation = 0.5 }"));
    result.expect("run");
    assert_eq!(records.len(), 3);
    let x = records[0].metrics.iter().find(|(k, _)| k == "x_value").expect("x").1;
    // |r| <= 1e-10 and |g'| = sin(root) = 0.67 bound the error by 1e-10 / (1 - 0.67)
    assert!((x - ROOT).abs() < 4e-10, "x = {x}");
    // a window starts from the accepted value of the last one: already converged
    assert_eq!(records[1].iterations, 1);
    assert!(records.iter().all(|r| r.outcome == WindowOutcome::Converged));
}

/// An explicit scheme makes one pass per window and says so: nothing was converged or accepted.
#[test]
fn explicit_windows_are_one_pass_each() {
    let (result, records) = run(&scene("scheme = \"serial-explicit\""));
    result.expect("run");
    assert_eq!(records.len(), 3);
    assert!(records.iter().all(|r| r.iterations == 1 && r.outcome == WindowOutcome::Explicit));
    // x = cos(x) one pass per window from x = 0: 1, then cos 1, then cos(cos 1) (b copies y)
    let x: Vec<f64> = records.iter().map(|r| r.metrics.iter().find(|(k, _)| k == "x_value").expect("x").1).collect();
    assert!((x[0] - 1.0).abs() < 1e-15 && (x[1] - 1f64.cos()).abs() < 1e-15, "{x:?}");
}

#[test]
fn min_iterations_are_always_done() {
    // later windows start at the root: the extra iterations see a zero residual
    for acceleration in [
        "{ kind = \"aitken\", initial_relaxation = 0.5 }",
        "{ kind = \"iqn-ils\", data = [\"x\"], initial_relaxation = 0.5 }",
        "{ kind = \"constant\", relaxation = 0.5 }",
    ] {
        let (result, records) =
            run(&scene(&format!("min_iterations = 4\nmax_iterations = 100\nacceleration = {acceleration}")));
        result.unwrap_or_else(|e| panic!("{acceleration}: {e}"));
        assert!(
            records.iter().all(|r| r.iterations >= 4),
            "{acceleration}: {:?}",
            records.iter().map(|r| r.iterations).collect::<Vec<_>>()
        );
    }
}

#[test]
fn max_iterations_stop_the_run_by_default_and_name_the_window() {
    let (result, records) = run(&scene("max_iterations = 5"));
    assert!(records.is_empty());
    let message = result.expect_err("plain iteration needs ~60 iterations").to_string();
    assert!(message.contains("window 1") && message.contains("not converged after 5 iterations"), "{message}");
}

#[test]
fn max_iterations_can_be_accepted() {
    let (result, records) = run(&scene("max_iterations = 5\non_max_iterations = \"accept\""));
    result.expect("run goes on");
    assert_eq!(records.len(), 3);
    assert!(records.iter().all(|r| r.iterations == 5 && r.outcome == WindowOutcome::AcceptedAtMaxIterations));
}

/// One vertex; writes `write` = `gain` read + t^2, t the window's end (a = x / 2, b = y / 2 + t^2:
/// the fixed point x*(t) = 4 t^2 / 3 moves with time).
struct Ramp {
    read: &'static str,
    write: &'static str,
    gain: f64,
    forced: bool,
    last: f64,
}

impl Participant for Ramp {
    fn interface(&self) -> InterfaceSpec {
        Scalar { read: self.read, write: self.write, f: |u| u, last: 0.0 }.interface()
    }
    fn save_checkpoint(&mut self) {}
    fn restore_checkpoint(&mut self) {}
    fn advance(&mut self, window: &TimeWindow, read: &FieldSet) -> Result<FieldSet, ParticipantError> {
        let t = window.end();
        self.last = self.gain * read.require(self.read)?[0] + if self.forced { t * t } else { 0.0 };
        Ok(FieldSet::new().with(self.write, vec![self.last]))
    }
    fn accept_window(&mut self, _: &TimeWindow) -> Result<Metrics, ParticipantError> {
        Ok(vec![(format!("{}_value", self.write), self.last)])
    }
}

/// Per window, the first iteration's residual |x~ - x| and the iterations.
#[derive(Default)]
struct FirstResiduals {
    first: Vec<f64>,
    iterations: Vec<u32>,
}

impl Observer for FirstResiduals {
    fn observe(&mut self, event: &RunEvent<'_>, _: &mut RunAccess<'_, '_, '_>) -> Result<(), ObserverError> {
        match event {
            RunEvent::Iterated { window, measures, .. } if window.iteration == 1 => self.first.push(measures[0]),
            RunEvent::Accepted(r) => self.iterations.push(r.iterations),
            _ => {}
        }
        Ok(())
    }
}

fn ramp_run(extrapolation: &str) -> FirstResiduals {
    let text = format!(
        r#"
[run]
name = "ramp"
end_time = 1.0
[coupling]
first = "a"
window = 0.1
max_iterations = 100
extrapolation = "{extrapolation}"
convergence = [ {{ data = "x", measure = "absolute", limit = 1e-12 }} ]
exchange = [
  {{ data = "y", from = "a", to = "b", mapping = "nearest-neighbor" }},
  {{ data = "x", from = "b", to = "a", mapping = "nearest-neighbor" }},
]
[participants.a]
program = "unused"
[participants.b]
program = "unused"
"#
    );
    let scene = Scene::from_table(Path::new("ramp.toml"), text.parse().expect("toml")).expect("valid scene");
    let mut peers: Vec<Box<dyn Peer>> = vec![
        Box::new(InProcess::new("a", Ramp { read: "x", write: "y", gain: 0.5, forced: false, last: 0.0 })),
        Box::new(InProcess::new("b", Ramp { read: "y", write: "x", gain: 0.5, forced: true, last: 0.0 })),
    ];
    let specs: Vec<(&str, &InterfaceSpec)> = peers.iter().map(|p| (p.name(), p.interface())).collect();
    let routes = build_routes(&scene.coupling.exchange, &specs).expect("routes");
    let mut scheme = Scheme::new(&scene.coupling, &routes, 2).expect("scheme");
    let mut observed = FirstResiduals::default();
    scheme.run(&mut peers, scene.run.end_time, &mut [&mut observed]).expect("run");
    observed
}

/// The first iterate of a window: the last accepted value (constant) or the line through the
/// last two (linear). On x*(t) = 4 t^2 / 3 the first residual is x~ - x = t^2 - 3 x / 4 exactly
/// (b(a(x)) = x / 4 + t^2), so with window h it is t_{n+1}^2 - t_n^2 = (2n + 1) h^2 from the
/// constant iterate and the second difference t_{n+1}^2 - 2 t_n^2 + t_{n-1}^2 = 2 h^2 from
/// the linear one (window 2 on; window 1 starts from the initial data either way).
#[test]
fn linear_extrapolation_leaves_a_first_residual_of_the_second_difference() {
    let h: f64 = 0.1;
    // the accepted values are within 1e-12 / (1 - 1/4) of x*, which moves the residual (3/4 of
    // the iterate's error, twice over for the linear one) by at most 3e-12
    let tolerance = 3e-12;
    let constant = ramp_run("constant");
    let linear = ramp_run("linear");
    assert_eq!(constant.first.len(), 10);
    assert_eq!(linear.first.len(), 10);
    for n in 1..10 {
        let expected = (2 * n + 1) as f64 * h * h;
        assert!((constant.first[n] - expected).abs() < tolerance, "window {}: {:?}", n + 1, constant.first);
    }
    for n in 1..10 {
        assert!((linear.first[n] - 2.0 * h * h).abs() < tolerance, "window {}: {:?}", n + 1, linear.first);
    }
    // fewer iterations from a closer start (contraction 1/4 per iteration)
    let total = |r: &FirstResiduals| r.iterations.iter().sum::<u32>();
    assert!(total(&linear) < total(&constant), "{:?} against {:?}", linear.iterations, constant.iterations);
}

#[test]
fn linear_extrapolation_needs_an_implicit_scheme() {
    let text = r#"
[run]
name = "x"
end_time = 1.0
[coupling]
scheme = "serial-explicit"
first = "a"
window = 0.1
extrapolation = "linear"
exchange = [ { data = "y", from = "a", to = "b" }, { data = "x", from = "b", to = "a" } ]
[participants.a]
program = "unused"
[participants.b]
program = "unused"
"#;
    let e = Scene::from_table(Path::new("x.toml"), text.parse().expect("toml")).expect_err("explicit").to_string();
    assert!(e.contains("x.toml") && e.contains("coupling.extrapolation") && e.contains("implicit"), "{e}");
}
