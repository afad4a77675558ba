//! The transport between two threads of one process: frames arrive whole, in order, and each
//! run's services are separate.

use protocol::messages::{Command, Reply};
use protocol::transport::{Checks, NeverStop, Side, Transport, TransportError};

fn unique_run(tag: &str) -> String {
    format!("test-{tag}-{}", std::process::id())
}

#[test]
fn frames_round_trip_between_two_nodes() {
    let run = unique_run("roundtrip");
    let coupler = Transport::new("coupler-test").unwrap();
    let mut c = coupler.channel(&run, "echo", Side::Coupler).unwrap();
    let run2 = run.clone();
    let echo = std::thread::spawn(move || {
        let t = Transport::new("echo-test").unwrap();
        let mut p = t.channel(&run2, "echo", Side::Participant).unwrap();
        let mut values = Vec::new();
        p.wait_for_peer(&mut NeverStop).unwrap();
        loop {
            let cmd: Command = match p.receive(&mut values, &mut NeverStop) {
                Ok(c) => c,
                Err(e) => {
                    eprintln!("echo receive: {e}");
                    return;
                }
            };

            if matches!(cmd, Command::Finish { .. }) {
                return;
            }
            let doubled: Vec<f64> = values.iter().map(|v| 2.0 * v).collect();
            if let Err(e) = p.send(&Reply::Accepted { metrics: vec![] }, &[&doubled]) {
                eprintln!("echo send: {e}");
                return;
            }
        }
    });
    c.wait_for_peer(&mut NeverStop).unwrap();
    let mut values = Vec::new();
    // sizes beyond the initial shared-memory slice exercise the growing allocation
    for n in [1usize, 100, 10_000, 100_000] {
        eprintln!("size {n}");
        let data: Vec<f64> = (0..n).map(|i| i as f64).collect();
        c.send(&Command::Welcome, &[&data]).unwrap();
        let reply: Reply = c.receive(&mut values, &mut NeverStop).unwrap();
        assert_eq!(reply, Reply::Accepted { metrics: vec![] });
        assert_eq!(values.len(), n);
        assert!(values.iter().enumerate().all(|(i, v)| *v == 2.0 * i as f64));
    }
    let started = std::time::Instant::now();
    let rounds = 2000;
    let data = vec![1.0; 100];
    let (mut cheap_checks, mut liveness_checks) = (0usize, 0usize);
    for _ in 0..rounds {
        c.send(&Command::Welcome, &[&data]).unwrap();
        let mut counted = Checks {
            cheap: || {
                cheap_checks += 1;
                Ok(())
            },
            liveness: || {
                liveness_checks += 1;
                Ok(())
            },
        };
        let _: Reply = c.receive(&mut values, &mut counted).unwrap();
    }
    eprintln!("round trip, 100 values: {:.1} us", started.elapsed().as_secs_f64() / rounds as f64 * 1e6);
    eprintln!("{cheap_checks} cheap and {liveness_checks} liveness checks in {rounds} round trips");
    // the cheap check (a termination flag) runs on every receive, so a request is seen before
    // the next message is taken however quickly replies come
    assert!(cheap_checks >= rounds, "{cheap_checks} cheap checks in {rounds} round trips");
    // the liveness check runs only after a wait slice (20 ms) that brought nothing, not on the
    // wake-up that brings the reply (before: once per reply, a /proc read in the coupler for a
    // user-started participant); only a reply that takes a whole slice, on a machine loaded far
    // beyond its cores, counts here
    assert!(liveness_checks <= rounds / 10, "{liveness_checks} liveness checks in {rounds} round trips");
    c.send(&Command::Finish { reason: String::new() }, &[]).unwrap();
    echo.join().unwrap();
}

#[test]
fn a_wait_stops_when_the_liveness_check_says_so() {
    let run = unique_run("stop");
    let t = Transport::new("coupler-stop").unwrap();
    let mut c = t.channel(&run, "nobody", Side::Coupler).unwrap();
    let mut polls = 0;
    let mut values = Vec::new();
    let mut give_up = Checks {
        cheap: || Ok(()),
        liveness: || {
            polls += 1;
            if polls > 3 {
                Err("peer gone".to_string())
            } else {
                Ok(())
            }
        },
    };
    let r = c.receive::<Reply>(&mut values, &mut give_up);
    assert!(matches!(r, Err(TransportError::Stopped(m)) if m == "peer gone"));
}

/// A termination request that came while this side computed stops the next receive, although
/// the peer's message is already there: the cheap check runs before the first look.
#[test]
fn the_cheap_check_stops_a_receive_whose_message_has_arrived() {
    let run = unique_run("cheap");
    let coupler = Transport::new("coupler-cheap").unwrap();
    let participant = Transport::new("participant-cheap").unwrap();
    let mut c = coupler.channel(&run, "p", Side::Coupler).unwrap();
    let mut p = participant.channel(&run, "p", Side::Participant).unwrap();
    c.wait_for_peer(&mut NeverStop).unwrap();
    c.send(&Command::Welcome, &[]).unwrap();
    let mut values = Vec::new();
    let mut liveness_checks = 0;
    let mut terminated = Checks {
        cheap: || Err("termination requested".to_string()),
        liveness: || {
            liveness_checks += 1;
            Ok(())
        },
    };
    let r = p.receive::<Command>(&mut values, &mut terminated);
    assert!(matches!(r, Err(TransportError::Stopped(m)) if m == "termination requested"));
    assert_eq!(liveness_checks, 0);
    // the message is still there for a receive that goes on
    let command: Command = p.receive(&mut values, &mut NeverStop).unwrap();
    assert_eq!(command, Command::Welcome);
}
