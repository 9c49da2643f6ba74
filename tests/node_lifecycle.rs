//! End-to-end tests of the node's life: a second node on an instance is refused, a node killed
//! with SIGKILL is replaced without manual cleanup, and clients tell "no simulator" apart.

use crate::node_support;

use bus::BusError;
use bus::client::Bus;
use node_support::*;
use std::time::{Duration, Instant};

fn first_sample(bus: &Bus) -> bus::wire::Sample {
    let s = bus.samples(16).unwrap();
    s.recv_timeout(PATIENCE).unwrap().expect("a sample")
}

#[test]
fn a_second_node_on_the_same_instance_is_refused() {
    let instance = unique_instance("second");
    let mut first = NodeProc::start(&instance, &["--rt", "off"]);
    let bus = first.bus();
    first_sample(&bus);
    let second =
        bin().args(["run", "--instance", &instance, "--rt", "off", "--duration", "1s"]).output().unwrap();
    let stderr = String::from_utf8_lossy(&second.stderr);
    assert_eq!(second.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains(&format!("instance `{instance}` already has a running node (pid {})", first.pid())),
        "{stderr}"
    );
    assert_eq!(stderr.lines().count(), 1, "one line: {stderr}");
    // The first one runs on undisturbed.
    assert!(first.running());
    first_sample(&bus);
    first.interrupt();
    assert!(first.finish().status.success());
}

#[test]
fn sigkill_then_restart_needs_no_manual_cleanup() {
    let instance = unique_instance("sigkill");
    // Its own iceoryx2 prefix: clients of the tests running beside it clean dead nodes too.
    let prefix = "scraper_test_sigkill_".to_owned();
    let mut a = NodeProc::start_with_prefix(&instance, &["--rt", "off"], Some(&prefix));
    let bus = a.bus();
    // A subscriber that stays open across the crash (like a dashboard).
    let survivor = bus.samples(64).unwrap();
    first_sample(&bus);
    a.kill();

    // No client looks at the node list in between (clients clean dead nodes too): the new node
    // finds the stale resources itself.
    let mut b = NodeProc::start_with_prefix(&instance, &["--rt", "off"], Some(&prefix));
    b.wait_announced();
    let bus_b = b.bus();
    let s = first_sample(&bus_b);
    assert!(s.tick < 60_000, "a fresh run starts from tick 0: {s:?}");
    assert!(b.stderr().contains("cleaned the stale resources of 1 dead node(s)"), "{}", b.stderr());
    // The old subscriber is served by the new node too.
    let t0 = Instant::now();
    let mut got = Vec::new();
    while got.is_empty() {
        survivor.drain_into(&mut got).unwrap();
        assert!(t0.elapsed() < PATIENCE, "the surviving subscriber got nothing from the new node");
        std::thread::sleep(Duration::from_millis(5));
    }

    // A client notices a dead node instead of waiting for it.
    let mut hmi = bus_b.hmi().unwrap();
    b.kill();
    assert!(!bus_b.node_alive());
    assert!(matches!(Bus::open_in(&instance, b.config.clone()), Err(BusError::NoNode { .. })));
    // Under the default prefix there never was a node of this instance.
    assert!(matches!(Bus::open(&instance), Err(BusError::NoNode { .. })));
    let r = hmi.request(bus::wire::HmiRequest::ping(), Duration::from_secs(5));
    assert!(matches!(r, Err(BusError::NoNode { .. })), "{r:?}");

    // And once more, with the survivor still open.
    let mut c = NodeProc::start_with_prefix(&instance, &["--rt", "off"], Some(&prefix));
    first_sample(&c.bus());
    c.interrupt();
    let done = c.finish();
    assert!(done.status.success(), "{}", done.stderr);
}

#[test]
fn sigterm_stops_the_node_cleanly() {
    let instance = unique_instance("sigterm");
    let mut node = NodeProc::start(&instance, &["--rt", "off", "--json"]);
    let bus = node.bus();
    first_sample(&bus);
    let s = std::process::Command::new("kill").args(["-TERM", &node.pid().to_string()]).status().unwrap();
    assert!(s.success());
    let done = node.finish();
    assert!(done.status.success(), "{}", done.stderr);
    let report: serde_json::Value = serde_json::from_str(&done.stdout).unwrap();
    assert_eq!(report["stop"], "signal");
    assert!(report["ticks"].as_u64().unwrap() > 0);
    assert!(report["lateness"]["p99_ns"].as_u64().is_some());
    drop(bus);
    // Nothing of it is left: the instance is free.
    assert!(matches!(Bus::open(&instance), Err(BusError::NoNode { .. })));
}

#[test]
fn clients_tell_no_simulator_apart() {
    let instance = unique_instance("nobody");
    assert!(matches!(Bus::open(&instance), Err(BusError::NoNode { .. })));
    let bus = Bus::open_unchecked(&instance).unwrap();
    assert!(matches!(bus.samples(8), Err(BusError::NoNode { .. })));
    assert!(matches!(bus.hmi(), Err(BusError::NoNode { .. })));
    assert!(BusError::NoNode { instance }.is_no_node());
}

#[test]
fn unsupported_or_contradictory_modes_are_refused_with_exit_2() {
    let cases: [(&[&str], &str); 7] = [
        (&["--time", "lockstep", "--lockstep-timeout", "0"], "lockstep timeout must be above 0"),
        (&["--time", "paused", "--speed", "0"], "speed 0 out of range"),
        (&["--time", "afap", "--control", "remote"], "use --time lockstep"),
        (&["--speed", "0"], "speed 0 out of range"),
        (&["--fault", "U9"], "unknown fault"),
        (&["--scenario", "S9"], "unknown scenario"),
        (&["--watchdog", "soon"], "not a duration"),
    ];
    for (args, why) in cases {
        let instance = unique_instance("refused");
        let o = bin()
            .args(["run", "--instance", &instance, "--rt", "off", "--duration", "1s"])
            .args(args)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.starts_with("error: ") && stderr.contains(why), "{args:?}: {stderr}");
    }
    let o = bin().args(["run", "--instance", "no/slashes", "--duration", "1s"]).output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("invalid instance name `no/slashes`"), "{stderr}");
}
