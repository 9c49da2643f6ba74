//! End-to-end tests of `scraper-ctl`, the Rust reference controller, against the real node in
//! remote control over the real bus: it starts the conveyor and holds it at speed; killing it
//! trips every drive by the watchdog within the watchdog time + 1 tick; garbage from another
//! sender is rejected and counted while the node and the controller carry on; a repeated
//! heartbeat does not keep the watchdog happy; two lockstep runs are bit-identical.

use crate::controller_support;
use crate::node_support;

use bus::wire::*;
use controller_support::*;
use node_support::*;
use std::time::{Duration, Instant};

const WATCHDOG: &str = "100ms";
const WATCHDOG_NS: u64 = 100_000_000;

fn remote_node(tag: &str, watchdog: &str) -> NodeProc {
    let instance = unique_instance(tag);
    NodeProc::start(&instance, &["--control", "remote", "--rt", "off", "--watchdog", watchdog])
}

#[test]
fn starts_holds_at_speed_and_a_kill_trips_by_the_watchdog() {
    let mut node = remote_node("ctl-hold", WATCHDOG);
    let bus = node.bus();
    let mut watch = Watch::new(&bus);
    let mut ctl = CtlProc::rust(&node.instance, &[]);
    let held = start_and_hold(&mut node, &mut ctl, &mut watch, 3.0);

    // The sequence: the auxiliary drive first, the main drives once its current fell below
    // 2·I_n, no sooner than 0.5 s later.
    let actions = ctl.actions();
    let at = |name: &str| {
        actions.iter().find(|a| a["action"] == name).unwrap_or_else(|| panic!("no {name}: {actions:?}"))
    };
    let aux = at("close_aux")["tick"].as_u64().unwrap();
    let mains = at("close_mains");
    let mains_tick = mains["tick"].as_u64().unwrap();
    assert!(
        aux >= held.start_tick && aux <= held.start_tick + 50,
        "aux at {aux}, start at {}",
        held.start_tick
    );
    assert!(mains_tick >= aux + 500, "main drives {} ticks after the auxiliary one", mains_tick - aux);
    assert!(mains["aux_current_a"].as_f64().unwrap() < 2.0 * 268.0, "{mains}");
    // Between the two closings only the auxiliary contactor closes. It may close a few ticks
    // after `close_aux`: on a loaded host a command can arrive for a tick already past, and
    // the controller sends it again (REASON_PAST_TICK).
    let between: Vec<_> = watch.since(aux).filter(|s| s.tick < mains_tick).collect();
    assert!(
        between.iter().any(|s| s.drives.map(|d| d.contactor) == [0, 0, 1]),
        "no status with the auxiliary drive alone closed between ticks {aux} and {mains_tick}: {between:?}"
    );
    assert!(between.iter().all(|s| s.drives[0].contactor == 0 && s.drives[1].contactor == 0), "{between:?}");

    let k = kill_and_trip(&mut node, &mut ctl, &mut watch, WATCHDOG_NS);
    eprintln!(
        "scraper-ctl: time to Running {:.3} s (start at tick {}, main drives at {}, Running at {}), v_n {:.3} m/s; \
         after SIGKILL: last heartbeat tick {}, trip tick {} ({} ms sim, watchdog {WATCHDOG}), {:.1} ms wall",
        (held.running_tick - held.start_tick) as f64 * 1e-3,
        held.start_tick,
        mains_tick,
        held.running_tick,
        held.v_n_m_s,
        k.last_heartbeat_tick,
        k.trip_tick,
        k.trip_tick - k.last_heartbeat_tick,
        k.wall_to_trip_ns as f64 / 1e6
    );
    // The node carries on, tripped, waiting for a controller and a reset.
    let after = watch.until("the node going on", || None, |s| s.tick > k.trip_tick + 200);
    assert_eq!(after.run_state, 4, "Tripped: {after:?}");
    node.interrupt();
    assert!(node.finish().status.success());
}

#[test]
fn the_load_supervisor_asks_to_cut_the_load_then_stops_before_the_relay_trips() {
    // A 20 s thermal time constant on both sides (284 s in the config) keeps this short.
    let instance = unique_instance("ctl-load");
    let mut node = NodeProc::start(
        &instance,
        &[
            "--control",
            "remote",
            "--rt",
            "off",
            "--watchdog",
            "1s",
            "--set",
            "protection.thermal_time_constant_s=20",
        ],
    );
    let bus = node.bus();
    let mut watch = Watch::new(&bus);
    let mut ctl = CtlProc::rust(&instance, &["--thermal-tau", "20s"]);
    start_and_hold(&mut node, &mut ctl, &mut watch, 1.0);
    let load_tick = hmi(&instance, &["load", "2", "--ramp", "1s"])["tick"].as_u64().unwrap();

    // Request 1 once a measured current has stayed above I_pn = 321.6 A for more than 2 s.
    let cut = watch.until("the request to cut the load", || None, |s| s.controller_request == 1);
    let above = watch
        .sampled
        .iter()
        .filter(|x| x.tick > load_tick && x.tick <= cut.tick)
        .rev()
        .take_while(|x| [x.i0_a, x.i1_a, x.i2_a].iter().any(|i| *i > 321.6))
        .count() as u64;
    assert!((2000..=2100).contains(&above), "raised after {above} ticks above I_pn");
    assert_eq!(cut.run_state, RUNNING, "a request, not a stop: {cut:?}");

    // Then every drive opens on the thermal image (request 2), before the relay's own image
    // reaches its trip level: no overload trip, then or later.
    let stop = watch.until("the thermal stop", || None, |s| s.controller_request == 2);
    let opened = watch.until("every drive open", || None, |s| s.drives.iter().all(|d| d.contactor == 0));
    let hottest = opened.drives.iter().map(|d| d.thermal_fraction).fold(0.0, f64::max);
    assert!((0.8..1.0).contains(&hottest), "the relay's image at {hottest} of trip when opened");
    let later = watch.until("two seconds later", || None, |s| s.tick >= opened.tick + 2000);
    for s in watch.since(load_tick) {
        assert!(s.drives.iter().all(|d| d.trip_code == 0), "tick {}: a trip {s:?}", s.tick);
    }
    assert_ne!(later.run_state, RUNNING);
    let acts = ctl.actions();
    let thermal =
        acts.iter().find(|a| a["action"] == "open_all" && a["cause"] == "thermal").expect("a thermal stop");
    let fraction = thermal["thermal_fraction"].as_f64().unwrap();
    assert!((0.9..0.91).contains(&fraction), "{thermal}");
    eprintln!(
        "load supervisor: cut-load request {} ticks after the load, thermal stop at tick {} ({:.1} % by its image, the relay's {:.1} %)",
        cut.tick - load_tick,
        stop.tick,
        100.0 * fraction,
        100.0 * hottest
    );
    node.interrupt();
    assert!(node.finish().status.success());
}

#[test]
fn garbage_commands_are_rejected_and_counted_while_the_node_carries_on() {
    // A generous watchdog: this test is about rejections, not about the machine's scheduling.
    let mut node = remote_node("ctl-garbage", "1s");
    let bus = node.bus();
    let mut watch = Watch::new(&bus);
    let events = bus.events(1024).unwrap();
    let mut ctl = CtlProc::rust(&node.instance, &[]);
    start_and_hold(&mut node, &mut ctl, &mut watch, 1.0);

    let garbage = bus.controller().unwrap();
    let before = watch.last();
    let k = before.tick;
    let closed = || ControlCommand::all(FOR_NEXT_TICK, 0, true);
    let mut bad_contactor = closed();
    bad_contactor.contactor[1] = 7;
    let mut bad_voltage = closed();
    bad_voltage.control_voltage[0] = 2;
    let past = ControlCommand { for_tick: 0, ..closed() };
    let far = ControlCommand { for_tick: k + 10_000_000, ..closed() };
    let sent = [
        (bad_contactor, REASON_INVALID),
        (bad_voltage, REASON_INVALID),
        (past, REASON_PAST_TICK),
        (far, REASON_TOO_FAR_AHEAD),
    ];
    for (i, (c, _)) in sent.iter().enumerate() {
        garbage.send(ControlCommand { heartbeat: 0xBAD0_0000 + i as u64, ..*c }).unwrap();
    }

    // Each one rejected with its reason, as an event that carries its heartbeat.
    let mut ev = Vec::new();
    let t0 = Instant::now();
    let rejected =
        |ev: &[Event], hb: u64| ev.iter().find(|e| e.kind == EVENT_CONTROL_REJECTED && e.arg1 == hb).copied();
    while (0..sent.len()).any(|i| rejected(&ev, 0xBAD0_0000 + i as u64).is_none()) {
        events.drain_into(&mut ev).unwrap();
        assert!(t0.elapsed() < PATIENCE, "not every garbage command was rejected: {ev:?}");
        std::thread::sleep(Duration::from_millis(2));
    }
    for (i, (_, reason)) in sent.iter().enumerate() {
        let e = rejected(&ev, 0xBAD0_0000 + i as u64).unwrap();
        assert_eq!((e.reason, e.accepted, e.source), (*reason, 0, SOURCE_CONTROLLER), "garbage {i}: {e:?}");
    }

    // Counted in Status, and the node and the controller carry on: Running, nothing tripped,
    // the controller's heartbeat still advancing.
    let later = watch.until("a second after the garbage", || None, |s| s.tick >= k + 1000);
    assert!(
        later.rejected_commands >= before.rejected_commands + 4,
        "{} → {}",
        before.rejected_commands,
        later.rejected_commands
    );
    for s in watch.since(k) {
        assert_eq!(s.run_state, RUNNING, "tick {}: {s:?}", s.tick);
        assert!(s.drives.iter().all(|d| d.trip_code == 0 && d.contactor == 1), "tick {}: {s:?}", s.tick);
    }
    assert!(
        later.controller_heartbeat > before.controller_heartbeat && later.controller_heartbeat < 0xBAD0_0000
    );
    assert!(later.controller_alive == 1 && ctl.running(), "{}", ctl.describe());
    eprintln!(
        "garbage: rejected_commands {} → {} (4 garbage; the rest are the controller's own late commands)",
        before.rejected_commands, later.rejected_commands
    );
    ctl.interrupt();
    assert!(ctl.wait_exit().success(), "{}", ctl.describe());
    // A clean exit opens every drive before the process leaves.
    let opened =
        watch.until("the drives opened on exit", || None, |s| s.drives.iter().all(|d| d.contactor == 0));
    assert!(opened.drives.iter().all(|d| d.trip_code == 0 || d.trip_code == watchdog_code()));
    node.interrupt();
    assert!(node.finish().status.success());
}

#[test]
fn a_repeated_heartbeat_does_not_keep_the_watchdog_happy() {
    // The test process is the controller: valid frames every millisecond, first with a fresh
    // heartbeat each, then with the same one over and over.
    let watchdog_ns = 300_000_000;
    let mut node = remote_node("ctl-stale", "300ms");
    let bus = node.bus();
    let mut watch = Watch::new(&bus);
    let events = bus.events(1024).unwrap();
    let ctl = bus.controller().unwrap();
    let open = |hb| ControlCommand::all(FOR_NEXT_TICK, hb, false);
    let mut hb = 1;
    let t0 = Instant::now();
    while watch.statuses.last().is_none_or(|s| s.controller_alive != 1) {
        ctl.send(open(hb)).unwrap();
        hb += 1;
        watch.pump();
        assert!(t0.elapsed() < PATIENCE && node.running(), "never alive: {:?}", watch.statuses.last());
        std::thread::sleep(Duration::from_millis(1));
    }
    let frozen = hb - 1;
    let alive_tick = watch.last().tick;
    let mut ev = Vec::new();
    let fired =
        |ev: &[Event]| ev.iter().find(|e| e.kind == EVENT_WATCHDOG_EXPIRED && e.tick > alive_tick).copied();
    let t0 = Instant::now();
    while fired(&ev).is_none() {
        ctl.send(open(frozen)).unwrap();
        events.drain_into(&mut ev).unwrap();
        watch.pump();
        assert!(
            t0.elapsed() < PATIENCE && node.running(),
            "the watchdog never fired: {:?}",
            watch.statuses.last()
        );
        std::thread::sleep(Duration::from_millis(1));
    }
    let expired = fired(&ev).unwrap();
    // The frozen heartbeat kept arriving (the node saw it), yet the watchdog fired about the
    // watchdog time after it stopped changing.
    let changed = watch
        .statuses
        .windows(2)
        .rev()
        .find(|w| w[1].controller_heartbeat != w[0].controller_heartbeat && w[1].tick <= expired.tick)
        .map(|w| w[1].tick)
        .expect("a heartbeat change");
    let silent_ns = (expired.tick - changed) * DT_NS;
    assert!(
        silent_ns <= watchdog_ns + DT_NS && silent_ns >= watchdog_ns / 2,
        "fired {silent_ns} ns after the last change"
    );
    let after = watch.until("the trip", || None, |s| s.tick > expired.tick);
    assert_eq!(after.controller_heartbeat, frozen);
    assert_eq!(after.controller_alive, 0);
    assert!(after.drives.iter().all(|d| d.trip_code == watchdog_code()), "{after:?}");
    // Every repeat after the first was rejected as stale, counted, and published as such.
    assert!(after.rejected_commands > 100, "{} rejected", after.rejected_commands);
    assert!(ev.iter().any(|e| e.kind == EVENT_CONTROL_REJECTED && e.reason == REASON_STALE_HEARTBEAT));
    // A fresh heartbeat again: alive.
    let t0 = Instant::now();
    while !ev.iter().any(|e: &Event| e.kind == EVENT_CONTROLLER_ALIVE && e.tick > expired.tick) {
        ctl.send(open(hb)).unwrap();
        hb += 1;
        events.drain_into(&mut ev).unwrap();
        assert!(t0.elapsed() < PATIENCE, "never alive again");
        std::thread::sleep(Duration::from_millis(1));
    }
    node.interrupt();
    assert!(node.finish().status.success());
}

/// A lockstep run of `scraper-ctl` on S1 (the operator's start at 1 s, from the timeline):
/// every sample, and the controller's actions.
fn lockstep_run(seed: &str) -> (Vec<Sample>, Vec<serde_json::Value>) {
    // The controller notices the node is gone: exit 3 (checked in the helper).
    lockstep_s1("ctl-lockstep", seed, "5s", |instance| CtlProc::rust(instance, &[]))
}

#[test]
fn two_lockstep_runs_with_the_same_seed_are_bit_identical() {
    let (a, acts_a) = lockstep_run("7");
    let (b, acts_b) = lockstep_run("7");
    assert_eq!(a.len(), 5000);
    assert_eq!(b.len(), 5000);
    assert_every_tick(&a, 0, DT_NS);
    for (x, y) in a.iter().zip(&b) {
        let bits = |s: &Sample| (s.tick, s.sim_time_ns, s.channels().map(f64::to_bits));
        assert_eq!(bits(x), bits(y), "tick {} differs", x.tick);
    }
    assert_eq!(acts_a, acts_b, "the controller acted differently");
    let names: Vec<&str> = acts_a.iter().filter_map(|v| v["action"].as_str()).collect();
    assert!(names.contains(&"close_aux") && names.contains(&"close_mains"), "{names:?}");
    let aux = acts_a.iter().find(|v| v["action"] == "close_aux").unwrap()["tick"].as_u64().unwrap();
    assert_eq!(aux, 1000, "S1's start at 1 s reaches the controller at its tick");
    // The conveyor ran: at speed by the end.
    let end = &a[a.len() - 200..];
    let v = end.iter().map(|s| s.v_n_m_s).sum::<f64>() / end.len() as f64;
    assert!((1.1..1.3).contains(&v), "v_n {v} at the end");
}
