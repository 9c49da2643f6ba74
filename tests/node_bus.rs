//! End-to-end tests of `scraper-sim run` over the real iceoryx2 bus: every tick arrives, commands
//! take effect at their tick, runs are bit-identical across time modes, and a stalled reader
//! does not slow the node.

use crate::node_support;

use bus::wire::*;
use node_support::*;
use std::time::{Duration, Instant};

const TICK_NS: u64 = 1_000_000;

#[test]
fn eight_deep_subscribers_see_every_tick() {
    let instance = unique_instance("every-tick");
    let mut node = NodeProc::start(
        &instance,
        &["--duration", "3s", "--rt", "off", "--wait-subscribers", "8", "--scenario", "S1"],
    );
    let (bus, first) = subscribe_when_up(&mut node, 8192);
    let mut subs = vec![first];
    for _ in 1..8 {
        subs.push(bus.samples(8192).unwrap());
    }
    let ticks = bus.ticks().unwrap();
    let got = node.samples_until_exit(&subs, &ticks);
    let done = node.finish();
    assert!(done.status.success(), "{}", done.stderr);
    for (i, g) in got.iter().enumerate() {
        assert_eq!(g.len(), 3000, "subscriber {i} lost samples");
        assert_every_tick(g, 0, TICK_NS);
        assert!(g.windows(2).all(|w| w[1].wall_time_ns >= w[0].wall_time_ns));
    }
    // Every subscriber saw the same samples.
    assert!(got.iter().all(|g| g == &got[0]));
    assert!(done.stdout.contains("3000 ticks"), "{}", done.stdout);
}

/// Reads statuses until one for `tick` or later arrived; returns all read.
fn statuses_until(status: &bus::client::Subscription<Status>, tick: u64, all: &mut Vec<Status>) {
    let t0 = Instant::now();
    while all.last().is_none_or(|s| s.tick < tick) {
        status.drain_into(all).unwrap();
        assert!(t0.elapsed() < PATIENCE, "no status for tick {tick}");
        std::thread::sleep(Duration::from_millis(2));
    }
}

fn status_at(all: &[Status], tick: u64) -> Status {
    *all.iter().find(|s| s.tick == tick).unwrap_or_else(|| panic!("no status for tick {tick}"))
}

#[test]
fn hmi_start_takes_effect_at_the_tick_of_its_reply() {
    let instance = unique_instance("hmi-start");
    let mut node = NodeProc::start(&instance, &["--rt", "off"]);
    let bus = node.bus();
    let status = bus.status(2048).unwrap();
    let events = bus.events(1024).unwrap();
    let mut hmi = bus.hmi().unwrap();
    let mut all = Vec::new();
    statuses_until(&status, 10, &mut all);

    let reply = hmi.request(HmiRequest::start(), Duration::from_secs(30)).unwrap();
    assert_eq!(reply.accepted, 1, "{}", reply.reason_text());
    let k = reply.tick;
    statuses_until(&status, k + 1, &mut all);
    let before = status_at(&all, k - 1);
    let at = status_at(&all, k);
    assert!(before.drives.iter().all(|d| d.contactor == 0 && d.control_voltage == 0));
    // The configured order closes the auxiliary drive first.
    assert!(at.drives.iter().any(|d| d.contactor == 1 && d.control_voltage == 1), "{at:?}");
    assert_eq!(at.run_state, 1, "starting");

    let mut ev = Vec::new();
    let t0 = Instant::now();
    while !ev.iter().any(|e: &Event| e.kind == EVENT_START) {
        events.drain_into(&mut ev).unwrap();
        assert!(t0.elapsed() < PATIENCE, "no start event");
        std::thread::sleep(Duration::from_millis(2));
    }
    let e = ev.iter().find(|e| e.kind == EVENT_START).unwrap();
    assert_eq!((e.tick, e.source, e.accepted), (k, SOURCE_HMI, 1));

    // Invalid values are rejected with a reason, and change nothing.
    let bad = hmi.request(HmiRequest::set_load(f64::NAN, 0), Duration::from_secs(30)).unwrap();
    assert_eq!((bad.accepted, bad.reason_code), (0, REASON_INVALID));
    assert!(bad.reason_text().contains("not a finite number"), "{}", bad.reason_text());
    // A refusal of the model carries its code and words.
    let again = hmi.request(HmiRequest::estop(), Duration::from_secs(30)).unwrap();
    assert_eq!(again.accepted, 1);
    let refused = hmi.request(HmiRequest::start(), Duration::from_secs(30)).unwrap();
    assert_eq!((refused.accepted, refused.reason_code), (0, 1), "{}", refused.reason_text());
    assert_eq!(refused.reason_text(), "e-stop latched, send reset first");

    // An operator plays S1: its first command (the initial load) is latched at the reply's tick.
    let mut play = HmiRequest { kind: HMI_PLAY_SCENARIO, ..Default::default() };
    play.u64_args[0] = 1;
    let played = hmi.request(play, Duration::from_secs(30)).unwrap();
    assert_eq!(played.accepted, 1, "{}", played.reason_text());
    let t0 = Instant::now();
    while !ev.iter().any(|e: &Event| e.kind == EVENT_SET_LOAD) {
        events.drain_into(&mut ev).unwrap();
        assert!(t0.elapsed() < PATIENCE, "no load event");
        std::thread::sleep(Duration::from_millis(2));
    }
    let e = ev.iter().find(|e| e.kind == EVENT_SET_LOAD).unwrap();
    assert_eq!((e.tick, e.source, e.accepted, e.value), (played.tick, SOURCE_HMI, 1, 0.0));

    node.interrupt();
    let done = node.finish();
    assert!(done.status.success(), "{}", done.stderr);
    assert!(done.stdout.contains("stopped by signal"), "{}", done.stdout);
}

#[test]
fn control_command_for_tick_k_takes_effect_at_k() {
    let instance = unique_instance("control");
    // A generous watchdog: the test process may be descheduled on a busy machine.
    let mut node = NodeProc::start(&instance, &["--rt", "off", "--control", "remote", "--watchdog", "30s"]);
    let bus = node.bus();
    let status = bus.status(2048).unwrap();
    let events = bus.events(1024).unwrap();
    let ctl = bus.controller().unwrap();
    let mut all = Vec::new();
    statuses_until(&status, 10, &mut all);
    assert_eq!(all.last().unwrap().control_mode, CONTROL_REMOTE);

    // An invalid contactor value, and a tick long past: rejected and counted.
    let mut bad = ControlCommand::all(FOR_NEXT_TICK, 1, true);
    bad.contactor[1] = 7;
    ctl.send(bad).unwrap();
    ctl.send(ControlCommand::all(0, 2, true)).unwrap();

    let now = all.last().unwrap().tick;
    let k = now + 200;
    ctl.send(ControlCommand::all(k, 3, true)).unwrap();
    statuses_until(&status, k + 1, &mut all);
    let before = status_at(&all, k - 1);
    let at = status_at(&all, k);
    assert!(before.drives.iter().all(|d| d.contactor == 0), "{before:?}");
    assert!(at.drives.iter().all(|d| d.contactor == 1 && d.control_voltage == 1), "{at:?}");
    assert!(at.rejected_commands >= 2, "{at:?}");
    assert_eq!(at.controller_heartbeat, 3);

    let mut ev = Vec::new();
    events.drain_into(&mut ev).unwrap();
    let rejected: Vec<u32> =
        ev.iter().filter(|e| e.kind == EVENT_CONTROL_REJECTED).map(|e| e.reason).collect();
    assert_eq!(rejected, vec![REASON_INVALID, REASON_PAST_TICK]);
    let latched = ev.iter().find(|e| e.kind == EVENT_CONTROL).expect("control event");
    assert_eq!((latched.tick, latched.accepted, latched.arg1), (k, 1, 3));

    node.interrupt();
    assert!(node.finish().status.success());
}

/// Runs a scenario in `time` mode and returns every sample.
fn recorded_run(time: &str) -> Vec<Sample> {
    let instance = unique_instance(&format!("det-{time}"));
    let mut node = NodeProc::start(
        &instance,
        &[
            "--time",
            time,
            "--rt",
            "off",
            "--duration",
            "2500ms",
            "--scenario",
            "S7",
            "--fault",
            "U6@1.5s",
            "--seed",
            "7",
            "--wait-subscribers",
            "1",
        ],
    );
    let (bus, sub) = subscribe_when_up(&mut node, 8192);
    let ticks = bus.ticks().unwrap();
    let mut got = node.samples_until_exit(std::slice::from_ref(&sub), &ticks);
    let done = node.finish();
    assert!(done.status.success(), "{}", done.stderr);
    got.pop().unwrap()
}

#[test]
fn same_seed_and_commands_are_bit_identical_in_afap_and_realtime() {
    let afap = recorded_run("afap");
    let realtime = recorded_run("realtime");
    assert_eq!(afap.len(), 2500);
    assert_eq!(realtime.len(), 2500);
    assert_every_tick(&afap, 0, TICK_NS);
    for (a, r) in afap.iter().zip(&realtime) {
        let bits = |s: &Sample| s.channels().map(f64::to_bits);
        assert_eq!(bits(a), bits(r), "tick {} differs", a.tick);
    }
    // The conveyor did run: the chain moves by the end.
    assert!(afap.last().unwrap().v_n_m_s > 0.1, "{:?}", afap.last());
}

#[test]
fn a_stalled_subscriber_does_not_slow_the_node() {
    let instance = unique_instance("stalled");
    let mut node =
        NodeProc::start(&instance, &["--duration", "3s", "--rt", "off", "--wait-subscribers", "2"]);
    let (bus, reader) = subscribe_when_up(&mut node, 8192);
    // Never read: its buffer of 8 overflows after 8 ticks (safe overflow drops its oldest).
    let stalled = bus.samples(8).unwrap();
    let status = bus.status(2048).unwrap();
    let ticks = bus.ticks().unwrap();
    let mut statuses = Vec::new();
    let mut got = Vec::new();
    while node.running() {
        let _ = ticks.wait(Duration::from_millis(50));
        reader.drain_into(&mut got).unwrap();
        status.drain_into(&mut statuses).unwrap();
    }
    reader.drain_into(&mut got).unwrap();
    status.drain_into(&mut statuses).unwrap();
    let done = node.finish();
    assert!(done.status.success(), "{}", done.stderr);
    assert_eq!(got.len(), 3000);
    assert_every_tick(&got, 0, TICK_NS);
    // The stalled subscriber holds the newest 8 ticks only.
    let mut held = Vec::new();
    stalled.drain_into(&mut held).unwrap();
    assert_eq!(held.len(), 8);
    assert_eq!(held.last().unwrap().tick, 2999);
    // Lateness p99 stays put: what it was after the first second, it is at the end (within
    // scheduling noise of a shared machine).
    let early = statuses.iter().find(|s| s.tick >= 1000).unwrap().health.lateness_ns[P99];
    let last = statuses.last().unwrap().health;
    eprintln!(
        "lateness p99 after 1 s {early} ns, at the end {} ns; misses {}",
        last.lateness_ns[P99], last.misses
    );
    assert!(
        last.lateness_ns[P99] <= early.max(200_000) * 10,
        "p99 grew from {early} to {}",
        last.lateness_ns[P99]
    );
    assert_eq!(last.ticks, 3000);
}

/// Not a test but a measurement (`cargo test --release --test node_bus -- --ignored --nocapture`):
/// sample publication → this subscriber's wake-up on the `tick` event, over 5 s of realtime.
#[test]
#[ignore]
fn probe_publish_to_wakeup_latency() {
    let instance = unique_instance("probe");
    let mut node = NodeProc::start(&instance, &["--duration", "5s", "--wait-subscribers", "1"]);
    let (bus, samples) = subscribe_when_up(&mut node, 64);
    let ticks = bus.ticks().unwrap();
    let mut lat = Vec::new();
    while node.running() {
        if ticks.wait(Duration::from_millis(50)).unwrap_or(0) == 0 {
            continue;
        }
        let woke = bus::rt::monotonic_ns();
        if let Some(s) = samples.latest().unwrap() {
            lat.push(woke.saturating_sub(s.wall_time_ns));
        }
    }
    lat.sort_unstable();
    let q = |p: f64| lat[((lat.len() - 1) as f64 * p) as usize] as f64 / 1000.0;
    eprintln!(
        "publish → wake-up over {} ticks: p50 {:.1} µs, p99 {:.1} µs, p99.9 {:.1} µs, max {:.1} µs",
        lat.len(),
        q(0.5),
        q(0.99),
        q(0.999),
        q(1.0)
    );
    assert!(node.finish().status.success());
}
