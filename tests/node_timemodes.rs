//! End-to-end tests of the node's time modes over the real bus: `paused` + `step N`, switching
//! modes at run time without a burst, operator commands held while paused, and `lockstep` with
//! a controller in this process (bit-identical closed-loop runs, the timeout as a watchdog,
//! operator requests served while the node waits).

use crate::node_support;

use bus::client::{Bus, HmiClient, Subscription};
use bus::wire::*;
use node_support::*;
use std::sync::mpsc;
use std::time::{Duration, Instant};

const TICK_NS: u64 = 1_000_000;
const ANSWER: Duration = Duration::from_secs(30);

fn time(hmi: &mut HmiClient, mode: u8, speed: f64) -> HmiReply {
    hmi.request(HmiRequest::set_time_mode(mode, speed), ANSWER).unwrap()
}

/// Waits until `n` more samples arrived (appended to `got`).
fn samples_until(sub: &Subscription<Sample>, got: &mut Vec<Sample>, n: usize) {
    let want = got.len() + n;
    let t0 = Instant::now();
    while got.len() < want {
        sub.drain_into(got).unwrap();
        assert!(t0.elapsed() < PATIENCE, "only {} of {want} samples", got.len());
        std::thread::sleep(Duration::from_millis(1));
    }
}

/// The newest status, waiting for one if none is there yet.
fn latest_status(status: &Subscription<Status>) -> Status {
    let t0 = Instant::now();
    loop {
        if let Some(s) = status.latest().unwrap() {
            return s;
        }
        assert!(t0.elapsed() < PATIENCE, "no status");
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// A status with `pred` true, reading on from what is waiting.
fn status_where(status: &Subscription<Status>, pred: impl Fn(&Status) -> bool) -> Status {
    let t0 = Instant::now();
    loop {
        while let Some(s) = status.try_recv().unwrap() {
            if pred(&s) {
                return s;
            }
        }
        assert!(t0.elapsed() < PATIENCE, "no such status");
        std::thread::sleep(Duration::from_millis(2));
    }
}

#[test]
fn paused_steps_exactly_n_ticks_and_switches_modes_without_a_burst() {
    let instance = unique_instance("paused");
    let mut node = NodeProc::start(&instance, &["--time", "paused", "--rt", "off"]);
    let bus = node.bus();
    let samples = bus.samples(8192).unwrap();
    let status = bus.status(256).unwrap();
    let events = bus.events(1024).unwrap();
    let mut hmi = bus.hmi().unwrap();

    // The "ready" status: paused, nothing stepped.
    let ready = latest_status(&status);
    assert_eq!((ready.time_mode, ready.health.ticks), (TIME_PAUSED, 0), "{ready:?}");
    let ping = hmi.request(HmiRequest::ping(), ANSWER).unwrap();
    assert_eq!((ping.accepted, ping.tick), (1, 0));
    std::thread::sleep(Duration::from_millis(300));
    assert_eq!(samples.try_recv().unwrap(), None, "paused: sim time stands still");

    // step 5: exactly ticks 0 … 4, then paused again.
    let r = hmi.request(HmiRequest::step(5), ANSWER).unwrap();
    assert_eq!((r.accepted, r.tick), (1, 0), "{}", r.reason_text());
    let mut got = Vec::new();
    samples_until(&samples, &mut got, 5);
    std::thread::sleep(Duration::from_millis(300));
    samples.drain_into(&mut got).unwrap();
    assert_every_tick(&got, 0, TICK_NS);
    assert_eq!(got.len(), 5);
    let s = status_where(&status, |s| s.health.ticks == 5);
    assert_eq!(s.time_mode, TIME_PAUSED);

    let r = hmi.request(HmiRequest::step(3), ANSWER).unwrap();
    assert_eq!((r.accepted, r.tick), (1, 5));
    samples_until(&samples, &mut got, 3);
    assert_every_tick(&got, 0, TICK_NS);

    // An operator command while paused is held for the next tick stepped; its reply, with the
    // model's verdict and that tick, comes once it is stepped.
    let (tx, rx) = mpsc::channel();
    let (inst, config) = (instance.clone(), node.config.clone());
    let starter = std::thread::spawn(move || {
        let bus = Bus::open_in(&inst, config).unwrap();
        let mut hmi = bus.hmi().unwrap();
        tx.send(hmi.request(HmiRequest::start(), ANSWER).unwrap()).unwrap();
    });
    assert!(rx.recv_timeout(Duration::from_millis(400)).is_err(), "no reply before a tick is stepped");
    let r = hmi.request(HmiRequest::step(1), ANSWER).unwrap();
    assert_eq!(r.tick, 8);
    let started = rx.recv_timeout(ANSWER).unwrap();
    starter.join().unwrap();
    assert_eq!((started.accepted, started.tick), (1, 8), "{}", started.reason_text());
    samples_until(&samples, &mut got, 1);
    let s = status_where(&status, |s| s.health.ticks == 9);
    assert_eq!(s.run_state, 1, "starting since tick 8");

    // Stepping is refused unless paused; resume goes to realtime ×1 (the default --speed).
    std::thread::sleep(Duration::from_millis(500));
    let r = time(&mut hmi, TIME_RESUME, 0.0);
    assert_eq!((r.accepted, r.tick), (1, 9));
    let refused = hmi.request(HmiRequest::step(1), ANSWER).unwrap();
    assert_eq!(refused.reason_code, REASON_NOT_PAUSED, "{}", refused.reason_text());
    samples_until(&samples, &mut got, 400);
    assert_every_tick(&got, 0, TICK_NS);
    // No burst after the pause: the first 100 ms of realtime hold about 100 ticks, and the
    // time spent paused is not counted as missed deadlines.
    let first = got[9].wall_time_ns;
    let in_100ms = got[9..].iter().filter(|s| s.wall_time_ns < first + 100_000_000).count();
    assert!(in_100ms <= 130, "{in_100ms} ticks in the first 100 ms after resume");
    let s = latest_status(&status);
    assert_eq!((s.time_mode, s.speed), (TIME_REALTIME, 1.0));
    assert!(s.health.misses < 100, "{} misses: the pause counted as missed deadlines", s.health.misses);

    // pause at run time: the tick of the reply is the next one; nothing after it.
    let r = time(&mut hmi, TIME_PAUSED, 0.0);
    assert_eq!(r.accepted, 1);
    std::thread::sleep(Duration::from_millis(200));
    samples.drain_into(&mut got).unwrap();
    assert_eq!(got.last().unwrap().tick + 1, r.tick, "paused from the reply's tick on");
    std::thread::sleep(Duration::from_millis(200));
    assert_eq!(samples.try_recv().unwrap(), None);
    assert_eq!(latest_status(&status).time_mode, TIME_PAUSED);

    // afap, then realtime ×2, each from the tick of its reply.
    let r = time(&mut hmi, TIME_AFAP, 0.0);
    assert_eq!(r.accepted, 1);
    std::thread::sleep(Duration::from_millis(300));
    let s = latest_status(&status);
    assert_eq!(s.time_mode, TIME_AFAP);
    assert!(s.health.ticks > r.tick + 600, "afap stepped only {} ticks in 300 ms", s.health.ticks - r.tick);
    let r = time(&mut hmi, TIME_REALTIME, 2.0);
    assert_eq!(r.accepted, 1);
    let s = status_where(&status, |s| s.tick >= r.tick + 10);
    assert_eq!((s.time_mode, s.speed), (TIME_REALTIME, 2.0));
    let noop = time(&mut hmi, TIME_RESUME, 0.0);
    assert_eq!(noop.accepted, 1, "resume when not paused changes nothing");

    // Every change is an event with the tick it governs from.
    let mut ev = Vec::new();
    events.drain_into(&mut ev).unwrap();
    let modes: Vec<(u64, u64)> =
        ev.iter().filter(|e| e.kind == EVENT_TIME_MODE).map(|e| (e.tick, e.arg0)).collect();
    assert_eq!(modes.len(), 5, "{modes:?}");
    assert_eq!(modes[0], (9, TIME_REALTIME.into()));
    assert_eq!(modes[2].1, u64::from(TIME_AFAP));

    node.interrupt();
    let done = node.finish();
    assert!(done.status.success(), "{}", done.stderr);
}

/// A deterministic controller: a function of the samples only. Auxiliary drive (2) first at
/// tick 50, the main drives once its current has fallen below 300 A after tick 400, or at
/// tick 900 at the latest.
fn command_after(sample: Option<&Sample>, next: u64, mains: &mut bool) -> ControlCommand {
    if let Some(s) = sample
        && next >= 400
        && s.i2_a < 300.0
    {
        *mains = true;
    }
    if next >= 900 {
        *mains = true;
    }
    let mut c = ControlCommand { for_tick: next, heartbeat: next + 1, ..Default::default() };
    if next >= 50 {
        c.control_voltage[2] = 1;
        c.contactor[2] = 1;
    }
    if *mains {
        for d in 0..2 {
            c.control_voltage[d] = 1;
            c.contactor[d] = 1;
        }
    }
    c
}

/// A lockstep run under the controller above; `jitter` makes it answer late now and then
/// (wall time must not matter).
fn lockstep_run(seed: &str, jitter: bool) -> (Vec<Sample>, String) {
    let instance = unique_instance("lockstep");
    let mut node = NodeProc::start(
        &instance,
        &[
            "--time",
            "lockstep",
            "--control",
            "remote",
            "--rt",
            "off",
            "--duration",
            "2500ms",
            "--seed",
            seed,
            "--fault",
            "U6@1.5s",
            "--lockstep-timeout",
            "60s",
        ],
    );
    let (bus, samples) = subscribe_when_up(&mut node, 8192);
    let status = bus.status(16).unwrap();
    let ctl = bus.controller().unwrap();
    // Tick 0 has no sample to answer: the ready status says which tick is wanted.
    let ready = status_where(&status, |s| s.time_mode == TIME_LOCKSTEP);
    assert_eq!(ready.health.ticks, 0, "{ready:?}");
    let mut mains = false;
    ctl.send(command_after(None, ready.health.ticks, &mut mains)).unwrap();
    // After the last tick the node is gone: a send may fail then, never before.
    let send = |node: &mut NodeProc, c: ControlCommand| {
        if let Err(e) = ctl.send(c) {
            assert!(!node.running(), "{e}");
        }
    };
    let mut got: Vec<Sample> = Vec::new();
    let t0 = Instant::now();
    while node.running() {
        match samples.try_recv().unwrap() {
            Some(s) => {
                if jitter && s.tick % 97 == 0 {
                    std::thread::sleep(Duration::from_millis(3));
                }
                send(&mut node, command_after(Some(&s), s.tick + 1, &mut mains));
                got.push(s);
            }
            None => std::thread::sleep(Duration::from_micros(20)),
        }
        assert!(t0.elapsed() < PATIENCE, "lockstep run did not finish: {}", node.stderr());
    }
    samples.drain_into(&mut got).unwrap();
    let done = node.finish();
    assert!(done.status.success(), "{}", done.stderr);
    (got, done.stdout)
}

#[test]
fn closed_loop_lockstep_runs_are_bit_identical() {
    let (a, report) = lockstep_run("3", false);
    let (b, _) = lockstep_run("3", true);
    assert_eq!(a.len(), 2500);
    assert_every_tick(&a, 0, TICK_NS);
    assert!(!report.contains("lockstep timeouts"), "every tick came from the controller: {report}");
    let bits = |s: &Sample| s.channels().map(f64::to_bits);
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(bits(x), bits(y), "tick {} differs", x.tick);
    }
    // The controller did close the loop: the chain runs by the end.
    assert!(a.last().unwrap().v_n_m_s > 0.1, "{:?}", a.last());
}

#[test]
fn a_lockstep_timeout_trips_the_drives_and_the_hmi_is_served_while_waiting() {
    let instance = unique_instance("lockstep-timeout");
    let mut node = NodeProc::start(
        &instance,
        &["--time", "lockstep", "--control", "remote", "--rt", "off", "--lockstep-timeout", "500ms"],
    );
    let bus = node.bus();
    let ctl = bus.controller().unwrap();
    let samples = bus.samples(1024).unwrap();
    // The first command, before anything else: FOR_NEXT_TICK is for whichever tick the node
    // waits for.
    ctl.send(ControlCommand::all(FOR_NEXT_TICK, 1, false)).unwrap();
    let status = bus.status(1024).unwrap();
    let events = bus.events(1024).unwrap();
    let mut hmi = bus.hmi().unwrap();

    // Answer up to tick 49, then fall silent.
    let mut hb = 0;
    let mut last = 0;
    while last < 49 {
        let s = samples.recv_timeout(PATIENCE).unwrap().expect("a sample");
        last = s.tick;
        if last < 49 {
            hb += 1;
            ctl.send(ControlCommand::all(s.tick + 1, 100 + hb, false)).unwrap();
        }
    }
    let silent_from = last + 1;
    let t_silent = Instant::now();
    // Waiting for the controller, the node answers at once; afap with remote is refused.
    let ping = hmi.request(HmiRequest::ping(), ANSWER).unwrap();
    assert_eq!((ping.accepted, ping.tick), (1, silent_from));
    assert!(t_silent.elapsed() < Duration::from_millis(250), "ping took {:?}", t_silent.elapsed());
    let afap = time(&mut hmi, TIME_AFAP, 0.0);
    assert_eq!(afap.reason_code, REASON_CONFLICT, "{}", afap.reason_text());
    assert_eq!(latest_status(&status).time_mode, TIME_LOCKSTEP);

    // The node steps the awaited tick after the timeout, with WatchdogExpired latched at it.
    let mut ev = Vec::new();
    while !ev.iter().any(|e: &Event| e.kind == EVENT_WATCHDOG_EXPIRED) {
        events.drain_into(&mut ev).unwrap();
        assert!(t_silent.elapsed() < PATIENCE, "no watchdog event");
        std::thread::sleep(Duration::from_millis(5));
    }
    let waited = t_silent.elapsed();
    let e = ev.iter().find(|e| e.kind == EVENT_WATCHDOG_EXPIRED).unwrap();
    assert_eq!((e.tick, e.source), (silent_from, SOURCE_NODE));
    assert!(waited >= Duration::from_millis(400), "the timeout is 500 ms, it came after {waited:?}");
    let s = status_where(&status, |s| s.tick == silent_from);
    let watchdog = sim_core::switchgear::TripKind::Watchdog.code();
    assert!(s.drives.iter().all(|d| d.trip_code == watchdog), "{s:?}");
    assert_eq!(s.controller_alive, 0);
    // Without a controller it goes on at one tick per timeout.
    std::thread::sleep(Duration::from_millis(1600));
    let s = latest_status(&status);
    let slow = s.health.ticks - (silent_from + 1);
    assert!((1..=5).contains(&slow), "{slow} ticks in 1.6 s at a 500 ms timeout");

    // The controller comes back, and an operator resets from another process meanwhile.
    ctl.send(ControlCommand::all(FOR_NEXT_TICK, 5000, false)).unwrap();
    let (tx, rx) = mpsc::channel();
    let (inst, config) = (instance.clone(), node.config.clone());
    let resetter = std::thread::spawn(move || {
        std::thread::sleep(Duration::from_millis(100));
        let bus = Bus::open_in(&inst, config).unwrap();
        let mut hmi = bus.hmi().unwrap();
        tx.send(hmi.request(HmiRequest::reset(), ANSWER).unwrap()).unwrap();
    });
    let mut reset = None;
    let t0 = Instant::now();
    while reset.is_none() {
        while let Some(s) = samples.try_recv().unwrap() {
            hb += 1;
            ctl.send(ControlCommand::all(s.tick + 1, 100 + hb, false)).unwrap();
        }
        reset = rx.try_recv().ok();
        assert!(t0.elapsed() < PATIENCE, "no reply to the reset");
        std::thread::sleep(Duration::from_micros(50));
    }
    resetter.join().unwrap();
    let reset = reset.unwrap();
    assert_eq!(reset.accepted, 1, "{}", reset.reason_text());
    events.drain_into(&mut ev).unwrap();
    let alive = ev.iter().find(|e| e.kind == EVENT_CONTROLLER_ALIVE).expect("controller alive event");
    assert!(alive.tick > silent_from && alive.tick <= reset.tick, "{alive:?} {reset:?}");
    let s = status_where(&status, |s| s.tick >= reset.tick);
    assert!(s.drives.iter().all(|d| d.trip_code == 0), "{s:?}");
    assert_eq!(s.controller_alive, 1);

    node.interrupt();
    let done = node.finish();
    assert!(done.status.success(), "{}", done.stderr);
    assert!(done.stderr.contains("lockstep: no controller command within 500 ms"), "{}", done.stderr);
    assert!(done.stdout.contains("lockstep timeouts"), "{}", done.stdout);
}
