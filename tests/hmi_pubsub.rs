//! `scraper-hmi` over the publish-subscribe request path (`hmi_request` / `hmi_reply`, the form
//! that crosses hosts), forced on one host with `SCRAPER_HMI_TRANSPORT=pubsub`: every command
//! works and the node's exit report shows that every request came that way; a session recorded
//! over it replays bit for bit; a frozen or gone node is unreachable (exit 3), never a hang,
//! and a thawed one answers again.

use crate::node_support;

use bus::client::{Bus, HMI_TRANSPORT_ENV, HmiTransport};
use bus::wire::HmiRequest;
use node_support::{NodeProc, PATIENCE, unique_instance};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

/// `scraper-hmi --instance <instance> <args>` over publish-subscribe.
fn hmi(instance: &str, args: &[&str]) -> Output {
    Command::new(node_support::workspace_bin("scraper-hmi"))
        .env(HMI_TRANSPORT_ENV, "pubsub")
        .args(["--instance", instance])
        .args(args)
        .output()
        .expect("run scraper-hmi")
}

fn ok(instance: &str, args: &[&str]) -> serde_json::Value {
    let mut a = vec!["--json"];
    a.extend_from_slice(args);
    let o = hmi(instance, &a);
    assert!(o.status.success(), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
    let first = String::from_utf8_lossy(&o.stdout).lines().next().unwrap_or_default().to_owned();
    serde_json::from_str(&first).unwrap_or_else(|e| panic!("{args:?}: {e}: {first}"))
}

fn wait_status(instance: &str, what: &str, pred: impl Fn(&serde_json::Value) -> bool) -> serde_json::Value {
    let t0 = Instant::now();
    loop {
        let s = ok(instance, &["status"]);
        if pred(&s) {
            return s;
        }
        assert!(t0.elapsed() < PATIENCE, "never reached {what}: {s}");
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// The node's JSON exit report after SIGINT.
fn report(node: NodeProc) -> serde_json::Value {
    node.interrupt();
    let f = node.finish();
    assert!(f.status.success(), "{}", f.stderr);
    serde_json::from_str(&f.stdout).unwrap_or_else(|e| panic!("{e}: {}", f.stdout))
}

#[test]
fn every_hmi_command_works_over_publish_subscribe() {
    let inst = unique_instance("hmips");
    let mut node = NodeProc::start(&inst, &["--time", "realtime", "--speed", "2", "--rt", "off", "--json"]);
    let bus = node.bus().with_hmi_transport(HmiTransport::PubSub);
    assert!(bus.hmi().unwrap().is_pubsub());
    assert!(!node.bus().hmi().unwrap().is_pubsub(), "auto: request-response on the node's host");

    assert_eq!(ok(&inst, &["status"])["run_state"], "Stopped");
    let start = ok(&inst, &["start"]);
    assert_eq!(start["accepted"], true);
    wait_status(&inst, "Running", |s| s["run_state"] == "Running");
    ok(&inst, &["load", "0.6", "--ramp", "0s"]);
    wait_status(&inst, "k_z = 0.6", |s| (s["k_z"].as_f64().unwrap() - 0.6).abs() < 1e-9);
    ok(&inst, &["fault", "inject", "U3"]);
    wait_status(&inst, "U3 active", |s| s["active_faults"].as_array().unwrap().iter().any(|f| f == "U3"));
    ok(&inst, &["fault", "clear", "all"]);
    ok(&inst, &["scenario", "run", "S1"]);
    let watched = hmi(&inst, &["--json", "watch", "--count", "5"]);
    assert!(watched.status.success(), "{}", String::from_utf8_lossy(&watched.stderr));
    assert_eq!(String::from_utf8_lossy(&watched.stdout).lines().count(), 5);
    let probe = ok(&inst, &["probe", "--samples", "20"]);
    assert_eq!(probe["samples"], 20);

    // Time modes and a snapshot while paused (answered once the file is written).
    ok(&inst, &["time", "pause"]);
    wait_status(&inst, "paused", |s| s["time_mode"] == "paused");
    let before = ok(&inst, &["status"])["tick"].as_u64().unwrap();
    ok(&inst, &["time", "step", "7"]);
    wait_status(&inst, "7 ticks stepped", |s| s["tick"].as_u64().unwrap() == before + 7);
    let snap = std::env::temp_dir().join(format!("{inst}.snap"));
    ok(&inst, &["snapshot", "save", snap.to_str().unwrap()]);
    assert!(std::fs::metadata(&snap).unwrap().len() > 0);
    let _ = std::fs::remove_file(&snap);
    ok(&inst, &["time", "resume"]);
    wait_status(&inst, "realtime again", |s| s["time_mode"] == "realtime");

    // E-stop on its tick, a refusal with the node's reason (exit 2), reset, remote control.
    let tick = ok(&inst, &["estop"])["tick"].as_u64().unwrap();
    let s = wait_status(&inst, "EStop", |s| s["run_state"] == "EStop");
    for d in s["drives"].as_array().unwrap() {
        assert_eq!(d["trip_tick"].as_u64().unwrap(), tick, "opened on the tick of effect");
    }
    let o = hmi(&inst, &["start"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("start refused") && err.contains("e-stop latched"), "{err}");
    ok(&inst, &["reset"]);
    ok(&inst, &["control", "remote"]);
    wait_status(&inst, "remote", |s| s["control_mode"] == "remote");

    // A request the node judges bad is refused over this path as over `hmi`.
    let mut hmi_client = bus.hmi().unwrap();
    let r = hmi_client.request(HmiRequest::set_load(f64::NAN, 0), Duration::from_secs(2)).unwrap();
    assert_eq!(r.accepted, 0, "NaN load refused");
    drop((hmi_client, bus));

    let r = report(node);
    let (all, routed) = (r["hmi_requests"].as_u64().unwrap(), r["hmi_routed_requests"].as_u64().unwrap());
    assert_eq!(all, 14, "one request per command sent: {r}");
    assert_eq!(routed, all, "every request came over hmi_request: {r}");
}

#[test]
fn a_session_recorded_over_publish_subscribe_replays_bit_identically() {
    let inst = unique_instance("hmipsrec");
    let mut node = NodeProc::start(&inst, &["--time", "realtime", "--rt", "off"]);
    let _bus = node.bus();
    let file = std::env::temp_dir().join(format!("{inst}.rec"));
    let recorder = Command::new(node_support::workspace_bin("scraper-hmi"))
        .env(HMI_TRANSPORT_ENV, "pubsub")
        .args(["--instance", &inst, "record"])
        .arg(&file)
        .args(["--duration", "3s"])
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(500));
    ok(&inst, &["start"]);
    std::thread::sleep(Duration::from_millis(500));
    ok(&inst, &["load", "0.8", "--ramp", "0.5s"]);
    ok(&inst, &["fault", "inject", "U2", "--for", "1s"]);
    std::thread::sleep(Duration::from_millis(500));
    ok(&inst, &["estop"]);
    ok(&inst, &["reset"]);
    assert!(recorder.wait_with_output().unwrap().status.success());
    let o = Command::new(env!("CARGO_BIN_EXE_scraper-sim"))
        .arg("replay")
        .arg(&file)
        .args(["--verify", "--json"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["identical"], true);
    let _ = std::fs::remove_file(&file);
    node.kill();
}

#[test]
fn a_frozen_or_gone_node_is_unreachable_and_a_thawed_one_answers() {
    let inst = unique_instance("hmipsgone");
    let mut node = NodeProc::start(&inst, &["--time", "realtime", "--rt", "off"]);
    let bus = node.bus();
    let remote = Bus::open_in(&inst, node.config.clone()).unwrap().with_hmi_transport(HmiTransport::PubSub);
    let mut client = remote.hmi().unwrap();
    client.request(HmiRequest::ping(), Duration::from_secs(2)).unwrap();
    assert!(remote.node_alive());

    // Frozen: on the node's host a hung node counts as alive (the request times out, exit 2);
    // seen by its status alone, as from another host, it is unreachable (exit 3).
    node.freeze();
    let o = hmi(&inst, &["estop"]);
    assert_eq!(o.status.code(), Some(3), "{}", String::from_utf8_lossy(&o.stderr));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("no simulator") && err.lines().count() == 1, "{err}");
    let o = hmi(&inst, &["status"]);
    assert_eq!(o.status.code(), Some(3), "{}", String::from_utf8_lossy(&o.stderr));
    let r = client.request(HmiRequest::ping(), Duration::from_secs(30));
    assert!(matches!(r, Err(bus::BusError::NoNode { .. })), "unreachable before the timeout: {r:?}");
    assert!(!remote.node_alive());
    let local = Command::new(node_support::workspace_bin("scraper-hmi"))
        .args(["--instance", &inst, "--timeout", "300ms", "estop"])
        .output()
        .unwrap();
    assert_eq!(local.status.code(), Some(2), "request-response: a hung node is alive, the request times out");

    // Thawed: the same client and bus see it again.
    node.thaw();
    let t0 = Instant::now();
    while !remote.node_alive() {
        assert!(t0.elapsed() < PATIENCE, "never seen alive again");
        std::thread::sleep(Duration::from_millis(10));
    }
    client.request(HmiRequest::ping(), Duration::from_secs(2)).unwrap();
    ok(&inst, &["time", "pause"]);

    // Gone: exit 3 at once.
    drop((client, remote, bus));
    node.kill();
    let o = hmi(&inst, &["start"]);
    assert_eq!(o.status.code(), Some(3), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn an_unknown_transport_is_bad_usage() {
    let o = Command::new(node_support::workspace_bin("scraper-hmi"))
        .env(HMI_TRANSPORT_ENV, "carrier-pigeon")
        .args(["--instance", &unique_instance("hmipsbad"), "start"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains(HMI_TRANSPORT_ENV) && err.lines().count() == 1, "{err}");
}
