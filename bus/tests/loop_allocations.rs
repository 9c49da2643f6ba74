//! The node's loop thread allocates nothing of its own: a counting global allocator watches it
//! through 5000 ticks of a loaded, faulted scenario while a peer subscribes, streams controller
//! commands and sends operator requests, on both paths (`hmi` request-response and the
//! `hmi_request` / `hmi_reply` publish-subscribe path).
//!
//! iceoryx2 0.10 itself allocates one small reference count per loan (each publish of a sample,
//! truth, status or event, and each reply), one per request received and about one more per
//! request for its connection bookkeeping, plus a few when a port connects; the bound below
//! allows those. One allocation per tick of the node's own
//! would add 5000 and fail it.

#[path = "common/loop_alloc.rs"]
mod loop_alloc;

use bus::client::{Bus, HmiTransport};
use bus::node::{self, NodeOptions, TimeMode};
use bus::rt::RtRequest;
use bus::wire::{ControlCommand, FOR_NEXT_TICK, HmiRequest};
use loop_alloc::{edge, loop_allocations, open_when_up};
use sim_core::command::Command;
use sim_core::fault::{FaultKind, FaultSpec};
use sim_core::scenario::TimedCommand;
use sim_core::{Params, Scenario};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// Subscribes, streams controller commands and sends requests on both paths until `done`;
/// returns the number of samples received and of replies over publish-subscribe.
fn peer(instance: String, done: Arc<AtomicBool>) -> (usize, usize) {
    // Before subscribing to the samples, which starts the node's loop.
    let (_routed_bus, mut routed) = loop {
        let bus = Bus::open_unchecked(&instance).unwrap().with_hmi_transport(HmiTransport::PubSub);
        if let Ok(hmi) = bus.hmi() {
            break (bus, hmi);
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let (bus, samples) = open_when_up(&instance);
    let ctl = bus.controller().unwrap();
    let mut hmi = bus.hmi().unwrap();
    assert!(routed.is_pubsub() && !hmi.is_pubsub());
    let mut got = Vec::new();
    let mut heartbeat = 0;
    let mut routed_replies = 0;
    while !done.load(Ordering::Relaxed) {
        samples.drain_into(&mut got).unwrap();
        heartbeat += 1;
        // Local control: the model refuses these, which must not allocate either.
        ctl.send(ControlCommand::all(FOR_NEXT_TICK, heartbeat, true)).unwrap();
        let _ = hmi.request(HmiRequest::set_load(0.5, 1_000_000), Duration::from_millis(200));
        let _ = hmi.request(HmiRequest::set_load(f64::NAN, 0), Duration::from_millis(200));
        for req in [HmiRequest::set_load(0.4, 1_000_000), HmiRequest::set_load(f64::NAN, 0)] {
            routed_replies += usize::from(routed.request(req, Duration::from_millis(200)).is_ok());
        }
    }
    samples.drain_into(&mut got).unwrap();
    (got.len(), routed_replies)
}

#[test]
fn the_loop_thread_allocates_nothing_of_its_own() {
    let instance = format!("t-alloc-{}", std::process::id());
    let mut opts = NodeOptions::new(&instance);
    opts.time = TimeMode::Afap;
    opts.ticks = Some(5000);
    opts.rt = RtRequest::NONE;
    opts.quiet = true;
    opts.wait_subscribers = 1;
    opts.on_loop_edge = Some(edge);
    let scenario: Scenario = "S7".parse().unwrap();
    opts.timeline = scenario.timeline(1_000_000);
    for f in [FaultKind::VnTransducer, FaultKind::LowerGutterDust] {
        let spec = FaultSpec::new(f, 1_000_000_000);
        opts.timeline.push(TimedCommand { tick: 0, command: Command::InjectFault(spec) });
    }

    let done = Arc::new(AtomicBool::new(false));
    let peer = {
        let (instance, done) = (instance.clone(), done.clone());
        std::thread::spawn(move || peer(instance, done))
    };
    let report = node::run(Params::joy_bls(), &opts, |_| {}).unwrap();
    done.store(true, Ordering::Relaxed);
    let (received, routed_replies) = peer.join().unwrap();

    let n = loop_allocations();
    // Per tick: sample, truth, status; per event one loan; per request a reply loan, the
    // request's own count and the connection updates a request-response exchange makes (about
    // one more); a few set-ups when ports connect.
    let iceoryx2 =
        3 * report.counters.ticks + report.counters.events + 4 * report.counters.hmi_requests + 256;
    eprintln!(
        "loop thread: {n} allocations in {} ticks ({} events, {} requests; iceoryx2's bound {iceoryx2}); \
         the peer received {received} samples and {routed_replies} replies over publish-subscribe",
        report.counters.ticks, report.counters.events, report.counters.hmi_requests
    );
    assert_eq!(report.counters.ticks, 5000);
    assert_eq!(received, 5000);
    assert!(report.counters.hmi_requests > 0, "the peer's requests reached the node");
    assert!(routed_replies > 0, "the node answered on hmi_reply");
    assert!(n <= iceoryx2, "{n} allocations on the loop thread, more than iceoryx2's {iceoryx2}");
}
