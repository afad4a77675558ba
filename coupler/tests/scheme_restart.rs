//! Restart of the scheme loop in-process (no transport): a run checkpointed after window 4 and
//! continued by a new scheme and new participants from that checkpoint takes exactly the steps
//! of the uninterrupted run (iterations and values bit for bit; the state is restored from f64
//! bits, so the same operations give the same round-off), for every acceleration with memory
//! and for the linear extrapolation of the first iterate.

use std::path::{Path, PathBuf};

use coupler::exchange::build_routes;
use coupler::observer::{Observer, ObserverError, OnAccepted, RunAccess, RunEvent, WindowRecord};
use coupler::peer::{InProcess, Peer};
use coupler::scene::Scene;
use coupler::scheme::{Scheme, SchemeState};
use protocol::codec::{decode_snapshot, encode_snapshot};
use protocol::participant::snapshot_error;
use protocol::{
    Elements, FieldSet, FieldSpec, InterfaceMesh, InterfaceSpec, Metrics, Participant, ParticipantError, TimeWindow,
};

/// Two vertices; writes f(read) + 0.05 memory, where the memory decays and collects the
/// accepted values: the fixed point moves from window to window, and the state matters.
struct Leaky {
    read: &'static str,
    write: &'static str,
    f: fn(f64) -> f64,
    memory: f64,
    saved: f64,
    last: Vec<f64>,
}

impl Leaky {
    fn new(read: &'static str, write: &'static str, f: fn(f64) -> f64) -> Self {
        Leaky { read, write, f, memory: 0.0, saved: 0.0, last: vec![0.0; 2] }
    }
}

impl Participant for Leaky {
    fn interface(&self) -> InterfaceSpec {
        let mesh =
            InterfaceMesh { name: "m".into(), dim: 2, coords: vec![0.0, 0.0, 1.0, 0.0], elements: Elements::None };
        let spec = |name: &str| FieldSpec { name: name.into(), mesh: "m".into(), components: 1 };
        InterfaceSpec { meshes: vec![mesh], reads: vec![spec(self.read)], writes: vec![spec(self.write)] }
    }
    fn save_checkpoint(&mut self) {
        self.saved = self.memory;
    }
    fn restore_checkpoint(&mut self) {
        self.memory = self.saved;
    }
    fn advance(&mut self, _: &TimeWindow, read: &FieldSet) -> Result<FieldSet, ParticipantError> {
        let x = read.require(self.read)?;
        self.last = x.iter().enumerate().map(|(i, v)| (self.f)(*v) + 0.05 * self.memory * (1.0 + i as f64)).collect();
        Ok(FieldSet::new().with(self.write, self.last.clone()))
    }
    fn accept_window(&mut self, _: &TimeWindow) -> Result<Metrics, ParticipantError> {
        self.memory = 0.7 * self.memory + self.last[0];
        Ok(vec![(format!("{}_value", self.write), self.last[1])])
    }
    fn write_snapshot(&self) -> Result<Vec<u8>, ParticipantError> {
        Ok(encode_snapshot("leaky/1", &(self.memory, &self.last)))
    }
    fn read_snapshot(&mut self, bytes: &[u8]) -> Result<(), ParticipantError> {
        (self.memory, self.last) = decode_snapshot("leaky/1", bytes).map_err(|e| snapshot_error("leaky", e))?;
        Ok(())
    }
}

fn scene(acceleration: &str) -> Scene {
    let text = format!(
        r#"
[run]
name = "restart"
end_time = 10.0
[coupling]
first = "a"
window = 1.0
convergence = [ {{ data = "x", measure = "absolute", limit = 1e-12 }} ]
acceleration = {acceleration}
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
    Scene::from_table(Path::new("restart.toml"), text.parse().expect("toml")).expect("valid scene")
}

fn peers() -> Vec<Box<dyn Peer>> {
    vec![
        Box::new(InProcess::new("a", Leaky::new("x", "y", f64::cos))),
        Box::new(InProcess::new("b", Leaky::new("y", "x", |u| 0.9 * u))),
    ]
}

/// Keeps the checkpoint after window `at`: the scheme state here, the snapshots in `dir`.
struct AtWindow {
    at: u64,
    dir: PathBuf,
    state: Option<SchemeState>,
}

impl Observer for AtWindow {
    fn observe(&mut self, event: &RunEvent<'_>, run: &mut RunAccess<'_, '_, '_>) -> Result<(), ObserverError> {
        let RunEvent::Accepted(record) = event else { return Ok(()) };
        if record.window.index + 1 != self.at {
            return Ok(());
        }
        let state = run.state().expect("an accepted window has a state");
        for peer in run.peers().iter_mut() {
            let file = self.dir.join(peer.name());
            peer.write_snapshot(&file).map_err(|source| ObserverError::Snapshot {
                window: state.windows,
                time: state.time,
                source,
            })?;
        }
        // through the checkpoint file format, as the coupler stores it
        let blob = encode_snapshot("scheme/test", &state);
        self.state = Some(decode_snapshot("scheme/test", &blob).expect("scheme state decodes"));
        Ok(())
    }
}

/// A comparable trace of accepted windows: index, iterations, QN counters, metric bits.
fn trace(records: &[WindowRecord]) -> Vec<String> {
    records
        .iter()
        .map(|r| {
            let bits: Vec<(String, u64)> = r.metrics.iter().map(|(k, v)| (k.clone(), v.to_bits())).collect();
            format!("{} {} {:?} {bits:?}", r.window.index, r.iterations, r.stats)
        })
        .collect()
}

#[test]
fn a_run_continued_from_its_checkpoint_repeats_the_uninterrupted_run() {
    let dir = std::env::temp_dir().join(format!("coupler-scheme-restart-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    for acceleration in [
        r#"{ kind = "aitken", initial_relaxation = 0.5 }"#,
        r#"{ kind = "iqn-ils", data = ["x"], initial_relaxation = 0.3, time_windows_reused = 3 }"#,
        r#"{ kind = "iqn-ils", data = ["x"], time_windows_reused = 0, preconditioner = { kind = "residual-sum" } }"#,
        // the first iterate from the last two windows: the state carries the earlier one
        "{ kind = \"iqn-ils\", data = [\"x\"], time_windows_reused = 3 }\nextrapolation = \"linear\"",
    ] {
        let scene = scene(acceleration);
        let mut full_peers = peers();
        let specs: Vec<(&str, &InterfaceSpec)> = full_peers.iter().map(|p| (p.name(), p.interface())).collect();
        let routes = build_routes(&scene.coupling.exchange, &specs).expect("routes");
        let mut sink = AtWindow { at: 4, dir: dir.clone(), state: None };
        let mut full = Vec::new();
        let mut scheme = Scheme::new(&scene.coupling, &routes, 2).expect("scheme");
        let mut collect = OnAccepted(|r: &WindowRecord| full.push(r.clone()));
        scheme.run(&mut full_peers, scene.run.end_time, &mut [&mut collect, &mut sink]).expect("uninterrupted run");
        let state = sink.state.expect("checkpoint after window 4");
        assert_eq!(state.windows, 4);

        let mut resumed_peers = peers();
        for peer in resumed_peers.iter_mut() {
            let file = dir.join(peer.name());
            peer.read_snapshot(&file).expect("snapshot");
        }
        let mut resumed_scheme = Scheme::new(&scene.coupling, &routes, 2).expect("scheme");
        resumed_scheme.restore(state).expect("restore");
        let mut rest = Vec::new();
        let mut collect = OnAccepted(|r: &WindowRecord| rest.push(r.clone()));
        resumed_scheme.run(&mut resumed_peers, scene.run.end_time, &mut [&mut collect]).expect("resumed run");
        assert_eq!(trace(&full[4..]), trace(&rest), "{acceleration}");
        assert_eq!(resumed_scheme.progress().total_iterations, scheme.progress().total_iterations, "{acceleration}");
        assert!(rest.iter().any(|r| r.iterations > 2), "{acceleration}: the windows iterate");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_checkpoint_of_other_routes_is_rejected() {
    let scene = scene(r#"{ kind = "aitken" }"#);
    let peers = peers();
    let specs: Vec<(&str, &InterfaceSpec)> = peers.iter().map(|p| (p.name(), p.interface())).collect();
    let routes = build_routes(&scene.coupling.exchange, &specs).expect("routes");
    let mut scheme = Scheme::new(&scene.coupling, &routes, 2).expect("scheme");
    let state = SchemeState {
        windows: 2,
        time: 2.0,
        values: vec![("y".into(), vec![0.0; 3]), ("x".into(), vec![0.0; 2])],
        window_start: vec![Vec::new(); 2],
        acceleration: coupler::acceleration::AccelerationState::Stateless,
        total_iterations: 4,
        max_iterations: 2,
        timings: Default::default(),
    };
    let e = scheme.restore(state).expect_err("3 values on a 2-vertex mesh").to_string();
    assert!(e.contains("'y' has 3 values, the mesh now needs 2"), "{e}");
}
