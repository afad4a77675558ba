//! The coupler's end of a link against a hand-driven participant: a thread speaks the protocol
//! on the participant's channel, while `ParticipantLink::launch` starts a placeholder process
//! (`sleep`) whose liveness it watches. Inconsistent handshakes and replies whose field sizes do
//! not match the frame or the announced mesh are rejected, naming participant, mesh and field.

// Test helpers unwrap what the test set up: a panic there is the failed test, with its line.
#![allow(clippy::unwrap_used)]

use std::rc::Rc;
use std::time::Duration;

use protocol::cli::ParticipantArgs;
use protocol::connection::{Launch, LinkError, LinkErrorKind, ParticipantLink};
use protocol::messages::{Command, FieldHeader, Reply};
use protocol::transport::{Checks, Side, Transport};
use protocol::{Announced, Elements, FieldSet, FieldSpec, InterfaceMesh, InterfaceSpec, TimeWindow, PROTOCOL_VERSION};

/// A 3-vertex line mesh "m" on which the participant reads "x" and writes "y" (scalars).
fn interface() -> InterfaceSpec {
    InterfaceSpec {
        meshes: vec![InterfaceMesh {
            name: "m".into(),
            dim: 2,
            coords: vec![0.0, 0.0, 0.5, 0.0, 1.0, 0.0],
            elements: Elements::Edges(vec![[0, 1], [1, 2]]),
        }],
        reads: vec![FieldSpec { name: "x".into(), mesh: "m".into(), components: 1 }],
        writes: vec![FieldSpec { name: "y".into(), mesh: "m".into(), components: 1 }],
    }
}

/// What the hand-driven participant sends after its handshake, per Advance received.
#[derive(Clone)]
struct AdvancedReply {
    headers: Vec<FieldHeader>,
    values: Vec<f64>,
}

/// Runs a hand-driven participant in a thread: sends `hello`, then answers every Advance with
/// `reply`; returns what the coupler said to the handshake (Welcome or Reject).
fn hand_participant(run: &str, hello: Reply, reply: Option<AdvancedReply>) -> std::thread::JoinHandle<Command> {
    let run = run.to_string();
    std::thread::spawn(move || {
        let t = Transport::new(&format!("hand-{}", std::process::id())).unwrap();
        let mut c = t.channel(&run, "p", Side::Participant).unwrap();
        let started = std::time::Instant::now();
        let mut bounded = Checks {
            cheap: || Ok(()),
            liveness: || {
                if started.elapsed() < Duration::from_secs(10) {
                    Ok(())
                } else {
                    Err("test took too long".to_string())
                }
            },
        };
        c.wait_for_peer(&mut bounded).unwrap();
        c.send(&hello, &[]).unwrap();
        let mut values = Vec::new();
        let answer: Command = c.receive(&mut values, &mut bounded).unwrap();
        if let (Command::Welcome, Some(r)) = (&answer, reply) {
            while let Ok(command) = c.receive::<Command>(&mut values, &mut bounded) {
                match command {
                    Command::Advance { .. } => c
                        .send(&Reply::Advanced { fields: r.headers.clone(), compute_seconds: 0.0 }, &[&r.values])
                        .unwrap(),
                    Command::Finish { .. } => {
                        c.send(&Reply::Finished { metrics: vec![] }, &[]).unwrap();
                        break;
                    }
                    _ => {}
                }
            }
        }
        answer
    })
}

fn launch(run: &str) -> Result<ParticipantLink, LinkError> {
    // `sh -c 'sleep 30'` ignores the participant arguments the link appends: it only stands
    // for the process whose liveness the link watches (and kills when it is dropped)
    let launch = Launch {
        program: "sh".into(),
        extra_args: vec!["-c".into(), "sleep 30".into()],
        args: ParticipantArgs {
            scene: "unused.toml".into(),
            name: "p".into(),
            run_id: run.into(),
            out: std::env::temp_dir(),
            base_dir: None,
            check: false,
        },
        log: None,
        timeout: Duration::from_secs(5),
        workdir: None,
    };
    ParticipantLink::launch(Rc::new(Transport::new(&format!("coupler-{run}")).unwrap()), &launch)
}

fn hello(run: &str, interface: InterfaceSpec) -> Reply {
    Reply::Hello { version: PROTOCOL_VERSION, run_id: run.into(), name: "p".into(), interface, announced: vec![] }
}

fn protocol_message(result: Result<ParticipantLink, LinkError>) -> String {
    match result {
        Err(LinkError { participant, kind: LinkErrorKind::Protocol(message) }) => {
            assert_eq!(participant, "p");
            message
        }
        Err(e) => panic!("expected a protocol error, got {e}"),
        Ok(_) => panic!("expected a protocol error, the link was accepted"),
    }
}

#[test]
fn inconsistent_handshakes_are_rejected_and_the_participant_told_why() {
    let mut odd = interface();
    odd.meshes[0].coords.push(2.0);
    let mut dangling = interface();
    dangling.meshes[0].elements = Elements::Edges(vec![[0, 1], [1, 5]]);
    let mut not_finite = interface();
    not_finite.meshes[0].coords[3] = f64::NAN;
    type MakeHello = Box<dyn Fn(&str) -> Reply>;
    let cases: Vec<(&str, MakeHello, &str)> = vec![
        ("coords", Box::new(move |run| hello(run, odd.clone())), "7 coordinates is not a multiple of dim 2"),
        ("element", Box::new(move |run| hello(run, dangling.clone())), "uses vertex 5 but the mesh has 3 vertices"),
        ("nan", Box::new(move |run| hello(run, not_finite.clone())), "coordinate 3 is not finite"),
        (
            "announced",
            Box::new(|run| Reply::Hello {
                version: PROTOCOL_VERSION,
                run_id: run.into(),
                name: "p".into(),
                interface: interface(),
                announced: vec![Announced {
                    name: "interface_compliance".into(),
                    mesh: "m".into(),
                    values: vec![1e-9; 2],
                }],
            }),
            "announced 'interface_compliance' with 2 values on mesh 'm' of 3 vertices",
        ),
        (
            "version",
            Box::new(|run| Reply::Hello {
                version: PROTOCOL_VERSION + 1,
                run_id: run.into(),
                name: "p".into(),
                interface: interface(),
                announced: vec![],
            }),
            "protocol version",
        ),
        (
            "run",
            Box::new(|_| Reply::Hello {
                version: PROTOCOL_VERSION,
                run_id: "another-run".into(),
                name: "p".into(),
                interface: interface(),
                announced: vec![],
            }),
            "handshake for run 'another-run'",
        ),
    ];
    for (tag, hello, expected) in cases {
        let run = format!("link-{tag}-{}", std::process::id());
        let participant = hand_participant(&run, hello(&run), None);
        let message = protocol_message(launch(&run));
        assert!(message.contains(expected), "{tag}: {message}");
        match participant.join().unwrap() {
            Command::Reject { reason } => assert_eq!(reason, message, "{tag}"),
            other => panic!("{tag}: the participant got {other:?}"),
        }
    }
}

/// One advance of a linked hand participant whose reply is `reply`; the link's verdict.
fn advance_with(tag: &str, reply: AdvancedReply) -> Result<(FieldSet, f64), LinkError> {
    let run = format!("link-{tag}-{}", std::process::id());
    let participant = hand_participant(&run, hello(&run, interface()), Some(reply));
    let mut link = launch(&run).expect("a consistent handshake is accepted");
    let window = TimeWindow { index: 4, start: 4.0, size: 1.0, iteration: 2 };
    link.send_advance(window, true, false, &FieldSet::new().with("x", vec![1.0, 2.0, 3.0])).unwrap();
    let result = link.wait_advanced();
    let _ = link.finish("test over", Duration::from_secs(1));
    assert!(matches!(participant.join().unwrap(), Command::Welcome));
    result
}

#[test]
fn a_reply_of_the_announced_size_is_accepted() {
    let reply = AdvancedReply {
        headers: vec![FieldHeader { name: "y".into(), len: 3, times: Vec::new(), degree: 0 }],
        values: vec![1.0, 2.0, 3.0],
    };
    let (fields, _) = advance_with("ok", reply).expect("accepted");
    assert_eq!(fields.get("y"), Some(&[1.0, 2.0, 3.0][..]));
}

#[test]
fn replies_whose_sizes_do_not_match_are_rejected() {
    let y = |len: u32, values: Vec<f64>| AdvancedReply {
        headers: vec![FieldHeader { name: "y".into(), len, times: Vec::new(), degree: 0 }],
        values,
    };
    for (tag, reply, expected) in [
        ("short-frame", y(3, vec![1.0, 2.0]), "ends inside field 'y'"),
        ("long-frame", y(3, vec![1.0, 2.0, 3.0, 4.0]), "reply carries 4 values, its field headers account for 3"),
        (
            "wrong-mesh-size",
            y(2, vec![1.0, 2.0]),
            "field 'y' has 2 values, mesh 'm' announced 3 vertices x 1 components",
        ),
    ] {
        match advance_with(tag, reply) {
            Err(LinkError { participant, kind: LinkErrorKind::Protocol(message) }) => {
                assert_eq!(participant, "p");
                assert!(message.contains(expected), "{tag}: {message}");
            }
            Err(e) => panic!("{tag}: expected a protocol error, got {e}"),
            Ok((fields, _)) => panic!("{tag}: accepted {fields:?}"),
        }
    }
}
