//! End-to-end test of the operator request expiry over the real bus: while the node is frozen
//! (SIGSTOP) an operator request waits in its queue and its client gives up; once the node
//! resumes (SIGCONT) the request is refused as expired and never takes effect: no event, the
//! state unchanged.

use crate::node_support;

use bus::client::Bus;
use bus::services::{self, Leaf};
use bus::wire::*;
use iceoryx2::prelude::*;
use node_support::{NodeProc, PATIENCE, unique_instance, workspace_bin};
use std::process::Command;
use std::time::{Duration, Instant};

fn signal(pid: u32, sig: &str) {
    let s = Command::new("kill").args([sig, &pid.to_string()]).status().expect("run kill");
    assert!(s.success(), "kill {sig} {pid}");
}

/// The newest status, waiting for one if none is there yet.
fn latest_status(status: &bus::client::Subscription<Status>) -> Status {
    let t0 = Instant::now();
    loop {
        if let Some(s) = status.latest().unwrap() {
            return s;
        }
        assert!(t0.elapsed() < PATIENCE, "no status");
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// Waits until the node has stepped `ticks` more ticks than in `from` (it runs again).
fn wait_ticks(status: &bus::client::Subscription<Status>, from: &Status, ticks: u64) -> Status {
    let t0 = Instant::now();
    loop {
        let s = latest_status(status);
        if s.tick >= from.tick + ticks {
            return s;
        }
        assert!(t0.elapsed() < PATIENCE, "the node does not step after SIGCONT");
        std::thread::sleep(Duration::from_millis(5));
    }
}

#[test]
fn a_request_its_client_gave_up_on_never_takes_effect() {
    let instance = unique_instance("expiry");
    let mut node = NodeProc::start(&instance, &["--rt", "off"]);
    let bus: Bus = node.bus();
    let events = bus.events(1024).unwrap();
    let status = bus.status(64).unwrap();
    let mut hmi = bus.hmi().unwrap();
    assert_eq!(hmi.request(HmiRequest::ping(), PATIENCE).unwrap().accepted, 1);
    let before = latest_status(&status);
    let target = if (before.k_z - 0.37).abs() < 1e-9 { 0.42 } else { 0.37 };

    // A raw client of the test's own, so that the node's answer to the expired request can be
    // read: proof that the node saw it and refused it, rather than never seeing it.
    let iox = NodeBuilder::new().config(&node.config).create::<ipc::Service>().unwrap();
    let service = iox
        .service_builder(&services::service_name(&instance, Leaf::Hmi).unwrap())
        .request_response::<HmiRequest, HmiReply>()
        .open_with_attributes(&services::wire_attributes())
        .unwrap();
    let client = service.client_builder().create().unwrap();

    signal(node.pid(), "-STOP");
    // 1. The operator's CLI, with a short timeout: it gives up and says so.
    let o = Command::new(workspace_bin("scraper-hmi"))
        .args(["--instance", &instance, "--timeout", "300ms", "load", &target.to_string()])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("no reply from the node"), "{err}");
    // 2. The same request, sent by hand with an expiry 300 ms ahead; its answer is kept.
    let mut req = HmiRequest::set_load(target, 0);
    req.request_id = 7;
    req.expires_unix_ns = bus::rt::realtime_ns() + 300_000_000;
    let pending = client.send_copy(req).unwrap();
    std::thread::sleep(Duration::from_millis(600));
    signal(node.pid(), "-CONT");

    let t0 = Instant::now();
    let reply = loop {
        if let Some(r) = pending.receive().unwrap() {
            break *r.payload();
        }
        assert!(t0.elapsed() < PATIENCE, "no answer to the expired request");
        std::thread::sleep(Duration::from_millis(2));
    };
    assert_eq!((reply.request_id, reply.accepted, reply.reason_code), (7, 0, REASON_EXPIRED), "{reply:?}");
    assert!(reply.reason_text().contains("expired"), "{}", reply.reason_text());

    // Neither request took effect: no load event, k_z unchanged while the node steps on.
    let after = wait_ticks(&status, &before, 200);
    assert_eq!(hmi.request(HmiRequest::ping(), PATIENCE).unwrap().accepted, 1);
    let after = wait_ticks(&status, &after, 50);
    assert_eq!(after.k_z, before.k_z, "a request its client gave up on took effect");
    let mut seen = Vec::new();
    events.drain_into(&mut seen).unwrap();
    assert!(
        seen.iter().all(|e| e.kind != EVENT_SET_LOAD),
        "a load event after the client gave up: {:?}",
        seen.iter().filter(|e| e.kind == EVENT_SET_LOAD).collect::<Vec<_>>()
    );
    // A request with time to spare is still applied.
    let ok = hmi.request(HmiRequest::set_load(target, 0), PATIENCE).unwrap();
    assert_eq!(ok.accepted, 1, "{}", ok.reason_text());
    node.interrupt();
    assert!(node.finish().status.success());
}
