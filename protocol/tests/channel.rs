//! The transport between two threads of one process: frames arrive whole, in order, and each
//! run's services are separate.

use protocol::messages::{Command, Reply};
use protocol::transport::{Side, Transport};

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
        let mut ok = || Ok(());
        p.wait_for_peer(&mut ok).unwrap();
        loop {
            let cmd: Command = match p.receive(&mut values, &mut ok) {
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
    let mut ok = || Ok(());
    c.wait_for_peer(&mut ok).unwrap();
    let mut values = Vec::new();
    // sizes beyond the initial shared-memory slice exercise the growing allocation
    for n in [1usize, 100, 10_000, 100_000] {
        eprintln!("size {n}");
        let data: Vec<f64> = (0..n).map(|i| i as f64).collect();
        c.send(&Command::Welcome, &[&data]).unwrap();
        let reply: Reply = c.receive(&mut values, &mut ok).unwrap();
        assert_eq!(reply, Reply::Accepted { metrics: vec![] });
        assert_eq!(values.len(), n);
        assert!(values.iter().enumerate().all(|(i, v)| *v == 2.0 * i as f64));
    }
    let started = std::time::Instant::now();
    let rounds = 2000;
    let data = vec![1.0; 100];
    let mut checks = 0usize;
    let mut counted = || {
        checks += 1;
        Ok(())
    };
    for _ in 0..rounds {
        c.send(&Command::Welcome, &[&data]).unwrap();
        let _: Reply = c.receive(&mut values, &mut counted).unwrap();
    }
    eprintln!("round trip, 100 values: {:.1} us", started.elapsed().as_secs_f64() / rounds as f64 * 1e6);
    // the caller's liveness check runs only after a wait slice (20 ms) that brought nothing,
    // not on the wake-up that brings the reply (before: once per reply, a /proc read in the
    // coupler for a user-started participant); only a reply that takes a whole slice, on a
    // machine loaded far beyond its cores, counts here
    assert!(checks <= rounds / 10, "{checks} liveness checks in {rounds} round trips");
    c.send(&Command::Finish { reason: String::new() }, &[]).unwrap();
    echo.join().unwrap();
}

#[test]
fn a_wait_stops_when_the_caller_says_so() {
    let run = unique_run("stop");
    let t = Transport::new("coupler-stop").unwrap();
    let mut c = t.channel(&run, "nobody", Side::Coupler).unwrap();
    let mut polls = 0;
    let mut values = Vec::new();
    let mut give_up = || {
        polls += 1;
        if polls > 3 {
            Err("peer gone".to_string())
        } else {
            Ok(())
        }
    };
    let r = c.receive::<Reply>(&mut values, &mut give_up);
    assert!(matches!(r, Err(protocol::transport::TransportError::Stopped(m)) if m == "peer gone"));
}
