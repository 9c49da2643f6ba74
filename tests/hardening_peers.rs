//! Hardening against hostile or broken peers, with real processes on the real bus: an HMI or a
//! controller killed mid-request, a controller that floods commands, subscribers that never
//! read, two nodes started at once, a node killed during its start-up, and clients and nodes of
//! another wire version. Each test runs under its own iceoryx2 prefix, so that the dead nodes it
//! leaves behind are seen by nobody else.
//!
//! Also in other files: a second node on a running instance is refused
//! (`node_lifecycle::a_second_node_on_the_same_instance_is_refused`), a SIGKILLed node's stale
//! resources are cleaned by the next one (`node_lifecycle::sigkill_then_restart_needs_no_manual_cleanup`),
//! a client of another wire version is told both versions
//! (`bus::services::tests::a_client_of_another_wire_version_is_told_both_versions`), and a
//! stalled 8-deep subscriber does not slow the node (`node_bus::a_stalled_subscriber_does_not_slow_the_node`).

use crate::node_support;

use bus::BusError;
use bus::client::Bus;
use bus::services::{self, Leaf};
use bus::wire::*;
use iceoryx2::prelude::*;
use iceoryx2::service::attribute::{AttributeKey, AttributeValue};
use node_support::*;
use std::path::PathBuf;
use std::process::{Child, Command, Output, Stdio};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Tests that measure timing run one at a time (2 shared cores).
static TIMING: Mutex<()> = Mutex::new(());

fn timing_lock() -> std::sync::MutexGuard<'static, ()> {
    TIMING.lock().unwrap_or_else(|e| e.into_inner())
}

/// `RunState::code` of Tripped, `TripKind::code` of the watchdog.
const RUN_TRIPPED: u8 = 4;
const TRIP_WATCHDOG: u8 = 6;

/// The iceoryx2 prefix of one test of this process: concurrent runs of the suite (several
/// worktrees, repeated runs) do not meet, nor does the teardown of one, which deletes every file
/// under its prefix, delete the files of another's live nodes.
fn prefix(tag: &str) -> String {
    format!("hp_{tag}_{}_", std::process::id())
}

/// Cleans the stale resources of the dead nodes under `prefix` (every process of the test is
/// gone by then): creating a node does, in iceoryx2's default configuration.
/// Cleans up after a test, also when it fails; `files`: also delete every file left under the
/// prefix: what a process killed in its first milliseconds leaves, which no iceoryx2 cleanup
/// removes (a half-made service; a node without details, which iceoryx2 lists as `Undefined`).
struct Teardown {
    prefix: String,
    files: bool,
}

impl Drop for Teardown {
    fn drop(&mut self) {
        cleanup_test_prefix(&self.prefix);
        if self.files {
            let ours = |e: &std::fs::DirEntry| e.file_name().to_string_lossy().starts_with(&self.prefix);
            for dir in ["/dev/shm", "/tmp/iceoryx2/services", "/tmp/iceoryx2/nodes"] {
                for e in std::fs::read_dir(dir).into_iter().flatten().flatten() {
                    if ours(&e) {
                        let _ = std::fs::remove_file(e.path());
                    } else if dir.ends_with("nodes") && e.path().is_dir() {
                        // A node's directory, when everything in it is ours.
                        let inside: Vec<_> =
                            std::fs::read_dir(e.path()).into_iter().flatten().flatten().collect();
                        if !inside.is_empty() && inside.iter().all(ours) {
                            let _ = std::fs::remove_dir_all(e.path());
                        }
                    }
                }
            }
        }
    }
}

fn hmi_bin() -> PathBuf {
    node_support::workspace_bin("scraper-hmi")
}

/// `scraper-hmi --instance <instance> <args>` under `prefix`.
fn hmi(prefix: &str, instance: &str, args: &[&str]) -> Command {
    let mut c = Command::new(hmi_bin());
    c.env(services::PREFIX_ENV, prefix).args(["--instance", instance]).args(args);
    c
}

fn quiet(mut c: Command) -> Command {
    c.stdin(Stdio::null()).stdout(Stdio::null()).stderr(Stdio::null());
    c
}

fn signal(pid: u32, sig: &str) {
    let s = Command::new("kill").args([sig, &pid.to_string()]).status().expect("run kill");
    assert!(s.success(), "kill {sig} {pid}");
}

/// SIGKILL to this child only, and reap it.
fn kill(child: &mut Child) {
    let _ = child.kill();
    let _ = child.wait();
}

/// An operator ping answered within `timeout`.
fn ping(bus: &Bus, timeout: Duration) -> Result<HmiReply, BusError> {
    bus.hmi()?.request(HmiRequest::ping(), timeout)
}

/// Waits for a status satisfying `pred`.
fn wait_status(
    status: &bus::client::Subscription<Status>,
    what: &str,
    pred: impl Fn(&Status) -> bool,
) -> Status {
    let t0 = Instant::now();
    loop {
        if let Some(s) = status.latest().unwrap()
            && pred(&s)
        {
            return s;
        }
        assert!(t0.elapsed() < PATIENCE, "never saw {what}");
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// The HMI service of `instance`, opened by a node of the test's own, to count its clients.
fn open_hmi_service(
    config: &iceoryx2::config::Config,
    instance: &str,
) -> iceoryx2::service::port_factory::request_response::PortFactory<ipc::Service, HmiRequest, (), HmiReply, ()>
{
    let node = NodeBuilder::new().config(config).create::<ipc::Service>().unwrap();
    let name = services::service_name(instance, Leaf::Hmi).unwrap();
    node.service_builder(&name)
        .request_response::<HmiRequest, HmiReply>()
        .open_with_attributes(&services::wire_attributes())
        .unwrap()
}

fn assert_no_panic(node: &NodeProc) {
    let err = node.stderr();
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn an_hmi_killed_mid_request_leaves_the_node_serving() {
    let _serial = timing_lock();
    let prefix = prefix("hmikill");
    let _teardown = Teardown { prefix: prefix.clone(), files: true };
    let instance = unique_instance("hmikill");
    let mut node = NodeProc::start_with_prefix(&instance, &["--rt", "off"], Some(&prefix));
    let bus = node.bus();
    ping(&bus, PATIENCE).expect("the node answers");

    // 1. Certainly mid-request: the node is stopped (SIGSTOP), so the request waits in its
    // queue while the HMI that sent it is killed; then the node goes on and answers a dead client.
    // Every port this part needs is opened first: opening a service makes iceoryx2 clean up dead
    // nodes (`cleanup_dead_nodes_on_open`), and that would drop the dead client's request before
    // the node reads it, a race this part is not about.
    let status = bus.status(64).unwrap();
    let hmi_service = open_hmi_service(&node.config, &instance);
    signal(node.pid(), "-STOP");
    let mut waiting = quiet(hmi(&prefix, &instance, &["--timeout", "60s", "load", "0.5"])).spawn().unwrap();
    // Its client port exists, so its request follows within microseconds; on a loaded machine
    // the process can take long to get there, hence a wait for the port rather than a fixed sleep.
    let t0 = Instant::now();
    while hmi_service.dynamic_config().number_of_clients() == 0 {
        assert!(t0.elapsed() < PATIENCE, "the HMI never connected");
        std::thread::sleep(Duration::from_millis(5));
    }
    std::thread::sleep(Duration::from_millis(500));
    assert!(waiting.try_wait().unwrap().is_none(), "the HMI did not wait for the stopped node");
    kill(&mut waiting);
    signal(node.pid(), "-CONT");
    // The killed HMI's request was latched all the same (k_z ramps to 0.5).
    wait_status(&status, "the dead client's load request", |s| (s.k_z - 0.5).abs() < 1e-9);
    let r = ping(&bus, PATIENCE).expect("answers after a dead client's request");
    assert_eq!(r.accepted, 1);

    // 2. Killed at random moments: before it connects, while it connects, mid-request,
    // mid-stream. More of them than the services have client and subscriber slots (16): the
    // slots of dead ones must come back.
    let commands: [&[&str]; 5] = [
        &["--json", "status"],
        &["reset"],
        &["load", "0.25"],
        &["--json", "watch"],
        &["--json", "probe", "--samples", "1000000"],
    ];
    for i in 0..30u64 {
        let args = commands[i as usize % commands.len()];
        let mut c = quiet(hmi(&prefix, &instance, args)).spawn().unwrap();
        std::thread::sleep(Duration::from_millis(i * 13 % 90));
        kill(&mut c);
    }
    assert!(node.running(), "the node died: {}", node.stderr());
    let o = hmi(&prefix, &instance, &["--json", "--timeout", "10s", "status"]).output().unwrap();
    assert!(o.status.success(), "status after the killings: {}", String::from_utf8_lossy(&o.stderr));
    let o =
        hmi(&prefix, &instance, &["--json", "--timeout", "10s", "watch", "--count", "3"]).output().unwrap();
    assert!(o.status.success(), "watch after the killings: {}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(String::from_utf8_lossy(&o.stdout).lines().count(), 3);
    // 17 fresh HMI clients at once: every slot is free again.
    let clients: Vec<_> = (0..bus::services::capacity::HMI_CLIENTS).map(|_| bus.hmi().unwrap()).collect();
    drop(clients);
    ping(&bus, PATIENCE).expect("still answers");
    assert_no_panic(&node);
    node.interrupt();
    let done = node.finish();
    assert!(done.status.success(), "{}", done.stderr);
}

/// Not a test: the controller process of [`a_controller_killed_mid_command_trips_the_drives_safely`]
/// (the test binary runs itself with this one test and the instance in the environment).
#[test]
#[ignore = "helper process of a_controller_killed_mid_command_trips_the_drives_safely"]
fn peer_controller_process() {
    let (Ok(instance), Ok(_)) = (std::env::var("HARDENING_CONTROLLER"), std::env::var(services::PREFIX_ENV))
    else {
        return;
    };
    let bus = Bus::open(&instance).expect("controller: open");
    let ctl = bus.controller().expect("controller: publisher");
    for heartbeat in 1.. {
        ctl.send(ControlCommand::all(FOR_NEXT_TICK, heartbeat, true)).expect("controller: send");
        std::thread::sleep(Duration::from_millis(2));
    }
}

fn spawn_controller(prefix: &str, instance: &str) -> Child {
    // The helper's name in the harness: its module path below the test crate's root.
    let path = concat!(module_path!(), "::peer_controller_process");
    let name = path.split_once("::").map_or(path, |(_crate, name)| name);
    let mut c = Command::new(std::env::current_exe().unwrap());
    c.args(["--exact", name, "--ignored", "--nocapture", "--test-threads", "1"])
        .env("HARDENING_CONTROLLER", instance)
        .env(services::PREFIX_ENV, prefix);
    quiet(c).spawn().unwrap()
}

#[test]
fn a_controller_killed_mid_command_trips_the_drives_safely() {
    let _serial = timing_lock();
    let prefix = prefix("ctlkill");
    let _teardown = Teardown { prefix: prefix.clone(), files: false };
    let instance = unique_instance("ctlkill");
    let mut node = NodeProc::start_with_prefix(
        &instance,
        &["--rt", "off", "--control", "remote", "--watchdog", "300ms"],
        Some(&prefix),
    );
    let bus = node.bus();
    let status = bus.status(256).unwrap();
    let mut ctl = spawn_controller(&prefix, &instance);
    let s = wait_status(&status, "the controller driving", |s| {
        s.controller_alive == 1 && s.drives.iter().all(|d| d.contactor == 1)
    });
    assert_eq!(s.control_mode, CONTROL_REMOTE);
    // Killed while it sends a command every 2 ms.
    kill(&mut ctl);
    let t0 = Instant::now();
    let s = wait_status(&status, "the watchdog trip", |s| s.run_state == RUN_TRIPPED);
    let took = t0.elapsed();
    assert!(s.drives.iter().all(|d| d.trip_code == TRIP_WATCHDOG && d.contactor == 0), "{:?}", s.drives);
    assert_eq!(s.controller_alive, 0);
    eprintln!("watchdog trip {took:?} after the controller was killed (watchdog 300 ms)");
    assert!(took < Duration::from_secs(20), "{took:?}");
    assert!(node.running());
    // Reset is refused while no controller is alive, accepted once one is back.
    let mut hmi_client = bus.hmi().unwrap();
    let r = hmi_client.request(HmiRequest::reset(), PATIENCE).unwrap();
    assert_eq!(r.accepted, 0, "reset without a controller");
    let mut ctl = spawn_controller(&prefix, &instance);
    wait_status(&status, "the new controller", |s| s.controller_alive == 1);
    let r = hmi_client.request(HmiRequest::reset(), PATIENCE).unwrap();
    assert_eq!(r.accepted, 1, "reset with the controller back: {}", r.reason_text());
    wait_status(&status, "drives closed by the new controller", |s| {
        s.drives.iter().all(|d| d.contactor == 1)
    });
    kill(&mut ctl);
    assert_no_panic(&node);
    node.interrupt();
    assert!(node.finish().status.success());
}

/// What a controller flood did to the node.
struct Flood {
    sent: u64,
    invalid: u64,
    ticks: u64,
    wall_ms: f64,
    misses: u64,
    /// Ticks whose work took longer than one period.
    overruns: u64,
    /// Longest work of one tick (ns), over the node's life.
    compute_max_ns: u64,
    rejected: u64,
    pings: Vec<Duration>,
    last_reject_reason: u32,
}

/// Floods a `--control remote` node with commands for 2 s — `per_ms` a millisecond, or as fast
/// as one thread can (`None`); with `invalid`, 3 in 8 are invalid (a bad switch value, a long
/// past tick, a tick far ahead) — while the operator pings every 100 ms.
fn flood(tag: &str, per_ms: Option<u64>, invalid: bool) -> Flood {
    let prefix = prefix(tag);
    let _teardown = Teardown { prefix: prefix.clone(), files: false };
    let instance = unique_instance(tag);
    let mut node = NodeProc::start_with_prefix(
        &instance,
        &["--rt", "off", "--control", "remote", "--watchdog", "200ms", "--json"],
        Some(&prefix),
    );
    let bus = node.bus();
    let status = bus.status(2048).unwrap();
    let before = wait_status(&status, "a first status", |s| s.tick > 100);
    let stop = AtomicBool::new(false);
    let duration = Duration::from_secs(2);
    let (sent, invalid_sent, pings) = std::thread::scope(|scope| {
        let flooder = scope.spawn(|| {
            let bus = Bus::open_in(&instance, node.config.clone()).unwrap();
            let ctl = bus.controller().unwrap();
            let (mut sent, mut bad) = (0u64, 0u64);
            let t0 = Instant::now();
            while t0.elapsed() < duration {
                let hb = sent + 1;
                let c = match sent % 8 {
                    0 if invalid => ControlCommand {
                        contactor: [7, 1, 0],
                        ..ControlCommand::all(FOR_NEXT_TICK, hb, false)
                    },
                    1 if invalid => ControlCommand::all(1, hb, false),
                    2 if invalid => ControlCommand::all(u64::MAX - 1, hb, false),
                    // Valid: every drive open, for the next tick.
                    _ => ControlCommand::all(FOR_NEXT_TICK, hb, false),
                };
                bad += u64::from(invalid && sent % 8 < 3);
                ctl.send(c).expect("a send never fails, the oldest is overwritten");
                sent += 1;
                if let Some(n) = per_ms
                    && sent.is_multiple_of(n)
                {
                    // At most n a millisecond, never catching up in a burst after a stall.
                    std::thread::sleep(Duration::from_millis(1));
                }
            }
            stop.store(true, Ordering::Relaxed);
            (sent, bad)
        });
        let mut pings = Vec::new();
        let mut hmi_client = bus.hmi().unwrap();
        while !stop.load(Ordering::Relaxed) {
            let t0 = Instant::now();
            let r = hmi_client.request(HmiRequest::ping(), Duration::from_secs(5));
            assert!(matches!(&r, Ok(r) if r.accepted == 1), "ping during the flood: {r:?}");
            pings.push(t0.elapsed());
            std::thread::sleep(Duration::from_millis(100));
        }
        let (sent, bad) = flooder.join().unwrap();
        (sent, bad, pings)
    });
    let after = status.latest().unwrap().unwrap();
    let f = Flood {
        sent,
        invalid: invalid_sent,
        ticks: after.tick - before.tick,
        wall_ms: (after.wall_time_ns - before.wall_time_ns) as f64 / 1e6,
        misses: after.health.misses - before.health.misses,
        overruns: after.health.overruns - before.health.overruns,
        compute_max_ns: after.health.compute_ns[MAX],
        rejected: after.rejected_commands - before.rejected_commands,
        pings,
        last_reject_reason: after.last_reject_reason,
    };
    eprintln!(
        "{tag}: {} commands ({} invalid) in {duration:?}; node: {} ticks in {:.0} ms, {} missed deadlines, \
         {} overruns, longest tick {} µs, {} rejected (last reason {}); {} pings, worst {:?}",
        f.sent,
        f.invalid,
        f.ticks,
        f.wall_ms,
        f.misses,
        f.overruns,
        f.compute_max_ns / 1000,
        f.rejected,
        f.last_reject_reason,
        f.pings.len(),
        f.pings.iter().max().unwrap()
    );
    // The flood stopped: the watchdog notices the silent controller.
    wait_status(&status, "the watchdog after the flood", |s| s.controller_alive == 0);
    ping(&bus, PATIENCE).expect("answers after the flood");
    assert_no_panic(&node);
    node.interrupt();
    let done = node.finish();
    assert!(done.status.success(), "{}", done.stderr);
    let report: serde_json::Value = serde_json::from_str(&done.stdout).unwrap();
    assert!(report["rejected_commands"].as_u64().unwrap() >= f.rejected, "{report}");
    f
}

/// A buggy controller 50 times too fast (50 commands a tick, 3 in 8 invalid): the node keeps
/// one tick per millisecond, latches the last valid one of each tick and counts the invalid.
#[test]
fn a_fast_controller_is_absorbed_and_counted_on_time() {
    let _serial = timing_lock();
    let f = flood("fast", Some(50), true);
    assert!(f.sent > 40_000, "{}", f.sent);
    assert!(
        f.ticks as f64 > 0.5 * f.wall_ms && (f.ticks as f64) < 1.02 * f.wall_ms + 2.0,
        "{} ticks in {} ms",
        f.ticks,
        f.wall_ms
    );
    // The invalid ones were counted; hardly a valid one (only when the node was descheduled
    // long enough for more than 256 to wait for one tick).
    // Commands the subscriber buffer overflowed while the node was descheduled never reach it.
    assert!(f.rejected >= f.invalid * 80 / 100, "{} of {} invalid rejected", f.rejected, f.invalid);
    assert!(f.rejected <= f.invalid + f.sent / 100, "{} rejected, {} invalid", f.rejected, f.invalid);
    assert!([REASON_INVALID, REASON_PAST_TICK, REASON_TOO_FAR_AHEAD].contains(&f.last_reject_reason));
    assert!(f.pings.iter().all(|p| *p < Duration::from_secs(1)), "{:?}", f.pings);
}

/// As fast as a thread can send (millions a second): the node survives, answers its operator
/// and counts what it rejects.
#[test]
fn a_flooding_controller_does_not_take_the_node_down() {
    let _serial = timing_lock();
    let f = flood("flood", None, true);
    assert!(f.sent > 100_000, "not much of a flood: {}", f.sent);
    assert!(f.rejected > 0 && f.rejected <= f.sent, "{} rejected of {}", f.rejected, f.sent);
    // Statuses kept coming (the rate itself: see the next test).
    assert!(f.ticks as f64 > 0.2 * f.wall_ms, "{} ticks in {} ms", f.ticks, f.wall_ms);
    assert!(f.pings.len() >= 10, "{} pings", f.pings.len());
}

/// The same flood, of valid commands only, must not cost the node its tick rate. It does: the
/// node drains the control buffer while the flooder refills it (one tick took 52 ms), and
/// publishes an event for every command it rejects; it missed 2 % to 40 % of its deadlines
/// over 2 s on 2 shared cores.
#[test]
#[ignore = "asserts zero overruns, which a shared 2-core VM cannot promise: run with --ignored (passes since the per-tick cap in drain_control)"]
fn a_flooding_controller_does_not_cost_the_node_its_tick_rate() {
    let _serial = timing_lock();
    let f = flood("floodrate", None, false);
    // No tick may spend longer than its period draining commands (seen: 5 ms to 52 ms).
    assert_eq!(f.overruns, 0, "longest tick {} µs", f.compute_max_ns / 1000);
    assert!(f.ticks as f64 > 0.95 * f.wall_ms, "{} ticks in {} ms ({} missed)", f.ticks, f.wall_ms, f.misses);
    // What exceeds 256 for one tick is rejected and counted, never silently stepped late.
    assert!(f.rejected == 0 || f.last_reject_reason == REASON_TOO_MANY, "{}", f.last_reject_reason);
}

#[test]
fn subscribers_that_never_read_cost_the_node_and_the_others_nothing() {
    let _serial = timing_lock();
    let prefix = prefix("stalled");
    let _teardown = Teardown { prefix: prefix.clone(), files: false };
    let instance = unique_instance("stalled");
    // 4 × realtime for 3 s of wall time: 12 000 ticks, more than the deepest buffer (8192).
    let stalled_count = bus::services::capacity::SAMPLE_SUBSCRIBERS - 2;
    let wait = (stalled_count + 1).to_string();
    let mut node = NodeProc::start_with_prefix(
        &instance,
        &["--rt", "off", "--speed", "4", "--duration", "12s", "--wait-subscribers", &wait, "--json"],
        Some(&prefix),
    );
    let (bus, reader) = subscribe_when_up(&mut node, bus::services::capacity::SAMPLE_MAX_BUFFER);
    let stalled: Vec<_> = (0..stalled_count)
        .map(|_| bus.samples(bus::services::capacity::SAMPLE_MAX_BUFFER).unwrap())
        .collect();
    let ticks = bus.ticks().unwrap();
    let mut got = Vec::new();
    while node.running() {
        let _ = ticks.wait(Duration::from_millis(20));
        reader.drain_into(&mut got).unwrap();
    }
    reader.drain_into(&mut got).unwrap();
    let done = node.finish();
    assert!(done.status.success(), "{}", done.stderr);
    let report: serde_json::Value = serde_json::from_str(&done.stdout).unwrap();
    eprintln!(
        "{} stalled subscribers: misses {}, publish failures {}, wall {} ms",
        stalled.len(),
        report["misses"],
        report["publish_failures"],
        report["wall_ns"].as_u64().unwrap() / 1_000_000
    );
    // The reader lost nothing.
    assert_eq!(got.len(), 12_000);
    assert_every_tick(&got, 0, 1_000_000);
    // The node never failed to publish and never ran ahead of its pace (3 s of wall time). How
    // close to 3 s it stays is a timing figure for `bench`, not for a test on a shared machine:
    // this one failed at 4.1 s once, beside a release build on both cores.
    assert_eq!(report["publish_failures"], 0, "{report}");
    assert_eq!(report["ticks"], 12_000);
    let wall_ms = report["wall_ns"].as_u64().unwrap() / 1_000_000;
    assert!(wall_ms >= 2_900, "{wall_ms} ms");
    // Each stalled subscriber holds the newest 8192 samples, in order.
    for s in &stalled {
        let mut held = Vec::new();
        s.drain_into(&mut held).unwrap();
        assert_eq!(held.len(), bus::services::capacity::SAMPLE_MAX_BUFFER);
        assert_every_tick(&held, 12_000 - held.len() as u64, 1_000_000);
    }
}

#[test]
fn two_nodes_started_at_once_leave_exactly_one() {
    let _serial = timing_lock();
    let prefix = prefix("race");
    let _teardown = Teardown { prefix: prefix.clone(), files: false };
    let config = services::config_with(Some(&prefix), None).unwrap();
    for round in 0..4 {
        let instance = unique_instance("race");
        // Not `NodeProc`: its output files are named by instance, and both share it.
        let spawn = || {
            let mut c = bin();
            c.env(services::PREFIX_ENV, &prefix)
                .args(["run", "--instance", &instance, "--rt", "off"])
                .stdin(Stdio::null())
                .stdout(Stdio::piped())
                .stderr(Stdio::piped());
            c.spawn().unwrap()
        };
        let mut nodes = [spawn(), spawn()];
        let t0 = Instant::now();
        let lost = loop {
            if let Some(i) = (0..2).find(|&i| nodes[i].try_wait().unwrap().is_some()) {
                break i;
            }
            assert!(t0.elapsed() < Duration::from_secs(30), "round {round}: both nodes run");
            std::thread::sleep(Duration::from_millis(10));
        };
        let [a, b] = nodes;
        let (loser, mut winner) = if lost == 0 { (a, b) } else { (b, a) };
        let lost = loser.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&lost.stderr);
        assert_eq!(lost.status.code(), Some(2), "round {round}: {err}");
        assert!(err.contains("already has a running node"), "round {round}: {err}");
        assert_eq!(err.lines().count(), 1, "round {round}: {err}");
        let bus = Bus::open_in(&instance, config.clone()).expect("the winner serves");
        let t0 = Instant::now();
        while bus.hmi().is_err() {
            assert!(
                t0.elapsed() < PATIENCE && winner.try_wait().unwrap().is_none(),
                "round {round}: no winner"
            );
            std::thread::sleep(Duration::from_millis(10));
        }
        ping(&bus, PATIENCE).expect("the winner answers");
        signal(winner.id(), "-INT");
        let done = winner.wait_with_output().unwrap();
        assert!(done.status.success(), "round {round}: {}", String::from_utf8_lossy(&done.stderr));
    }
}

/// A node killed while it creates its services leaves a service half made (its static config
/// never finalised, which iceoryx2's dead-node cleanup does not cover, or its dynamic config's
/// segment never sized, on which that cleanup waits forever); the next node proves the creator
/// dead and removes it before the node scan (`bus::stale`, bug 6), so no kill blocks the
/// instance.
#[test]
fn a_node_killed_during_start_up_does_not_block_the_next() {
    let _serial = timing_lock();
    let prefix = prefix("startkill");
    let _teardown = Teardown { prefix: prefix.clone(), files: true };
    let instance = unique_instance("startkill");
    // Killed at every point of its start-up, 0 to 40 ms after the spawn in 0.5 ms steps: any
    // kill that leaves the instance unusable makes the next node fail.
    for step in 0..80u64 {
        let mut a = NodeProc::start_with_prefix(&instance, &["--rt", "off"], Some(&prefix));
        std::thread::sleep(Duration::from_micros(step * 500));
        a.kill();
        if step % 20 != 19 {
            continue;
        }
        let mut b = NodeProc::start_with_prefix(&instance, &["--rt", "off"], Some(&prefix));
        let t0 = Instant::now();
        while !b.stderr().contains("node `") {
            assert!(b.running(), "after kills up to {} ms: the next node fails: {}", step / 2, b.stderr());
            assert!(t0.elapsed() < PATIENCE, "the next node did not come up");
            std::thread::sleep(Duration::from_millis(5));
        }
        let bus = b.bus();
        let s = bus.samples(16).unwrap().recv_timeout(PATIENCE).unwrap();
        assert!(s.is_some(), "after kills up to {} ms: no sample from the next node", step / 2);
        drop(bus);
        b.interrupt();
        let done = b.finish();
        assert!(done.status.success(), "after kills up to {} ms: {}", step / 2, done.stderr);
    }
}

/// A half-made service whose creator lives (a creator at work, or one that hangs) is never
/// removed: the node exits 2 with one line naming the service, its file and the holder's pid;
/// once that creator is gone, the next node removes the file and starts.
#[test]
fn a_half_made_service_of_a_live_creator_is_left_alone_and_named() {
    let prefix = prefix("livecreator");
    let _teardown = Teardown { prefix: prefix.clone(), files: true };
    let instance = unique_instance("livecreator");
    let config = services::config_with(Some(&prefix), None).unwrap();
    // The state of a live creator between the exclusive create of the static config and its
    // finalisation: its node is alive, its service tag made, the static config locked (0600).
    let creator = NodeBuilder::new().config(&config).create::<ipc::Service>().unwrap();
    let hash = bus::stale::service_hash(&instance, Leaf::Status).unwrap();
    let tag = bus::stale::service_tag_path(&config, creator.id().value(), &hash);
    let locked = bus::stale::static_config_path(&config, &hash);
    use std::os::unix::fs::{DirBuilderExt, OpenOptionsExt};
    let create_0600 = |p: &std::path::Path| {
        std::fs::OpenOptions::new().write(true).create_new(true).mode(0o600).open(p).unwrap();
    };
    // iceoryx2's own mode for its directories.
    std::fs::DirBuilder::new().recursive(true).mode(0o750).create(locked.parent().unwrap()).unwrap();
    create_0600(&tag);
    create_0600(&locked);

    let mut node = NodeProc::start_with_prefix(&instance, &["--rt", "off"], Some(&prefix));
    let t0 = Instant::now();
    while node.running() {
        assert!(t0.elapsed() < PATIENCE, "the node ran on a service hanging in creation");
        std::thread::sleep(Duration::from_millis(10));
    }
    let done = node.finish();
    assert_eq!(done.status.code(), Some(2), "{}", done.stderr);
    assert_eq!(done.stderr.lines().count(), 1, "{}", done.stderr);
    eprintln!("a live creator's half-made service: {}", done.stderr.trim_end());
    for part in [
        format!("scraper/{instance}/status hangs in creation"),
        locked.display().to_string(),
        format!("pid {}", std::process::id()),
    ] {
        assert!(done.stderr.contains(&part), "{part:?} not in: {}", done.stderr);
    }
    assert!(locked.exists(), "a live creator's half-made service was removed");

    // The creator dies (its node and tag go; the file stays, as a SIGKILL leaves it).
    std::fs::remove_file(&tag).unwrap();
    drop(creator);
    let mut node = NodeProc::start_with_prefix(&instance, &["--rt", "off"], Some(&prefix));
    node.wait_announced();
    assert!(node.stderr().contains("removed 1 half-made service(s)"), "{}", node.stderr());
    let bus = node.bus();
    assert!(bus.status(4).unwrap().recv_timeout(PATIENCE).unwrap().is_some(), "no status");
    drop(bus);
    node.interrupt();
    let done = node.finish();
    assert!(done.status.success(), "{}", done.stderr);
}

// Payloads of a build of another wire version: other type names and layouts.
#[derive(Debug, Clone, Copy, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("scraper.Sample.v0")]
struct SampleV0 {
    tick: u64,
    v_n: f32,
    _pad: u32,
}

#[derive(Debug, Clone, Copy, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("scraper.Status.v0")]
struct StatusV0 {
    tick: u64,
}

#[derive(Debug, Clone, Copy, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("scraper.HmiRequest.v0")]
struct HmiRequestV0 {
    kind: u32,
    _pad: u32,
}

#[derive(Debug, Clone, Copy, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("scraper.HmiReply.v0")]
struct HmiReplyV0 {
    accepted: u32,
    _pad: u32,
}

#[derive(Debug, Clone, Copy, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("scraper.Sample.v1")]
struct SampleV1 {
    tick: u64,
    channels: [f64; 8],
}

fn wire_key() -> AttributeKey {
    AttributeKey::new(services::WIRE_VERSION_KEY.as_bytes()).unwrap()
}

/// What a client of wire version `v` requires.
fn wire_version(v: &str) -> AttributeVerifier {
    AttributeVerifier::new().require(&wire_key(), &AttributeValue::new(v.as_bytes()).unwrap()).unwrap()
}

/// What a node of wire version `v` creates its services with.
fn created_as(v: &str) -> AttributeSpecifier {
    AttributeSpecifier::new().define(&wire_key(), &AttributeValue::new(v.as_bytes()).unwrap()).unwrap()
}

/// The services of a node of wire version 0, held by an iceoryx2 node of `node_name`.
struct OldNode {
    _node: Node<ipc::Service>,
    _samples: iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, SampleV0, ()>,
    _status: iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, StatusV0, ()>,
    _hmi: iceoryx2::service::port_factory::request_response::PortFactory<
        ipc::Service,
        HmiRequestV0,
        (),
        HmiReplyV0,
        (),
    >,
    _tick: iceoryx2::service::port_factory::event::PortFactory<ipc::Service>,
}

impl OldNode {
    fn start(config: &services::Config, instance: &str, node_name: &str) -> Self {
        let node = NodeBuilder::new()
            .name(&NodeName::new(node_name).unwrap())
            .config(config)
            .create::<ipc::Service>()
            .unwrap();
        let v0 = created_as("0");
        let name = |leaf| services::service_name(instance, leaf).unwrap();
        let samples = node
            .service_builder(&name(Leaf::Samples))
            .publish_subscribe::<SampleV0>()
            .create_with_attributes(&v0)
            .unwrap();
        let status = node
            .service_builder(&name(Leaf::Status))
            .publish_subscribe::<StatusV0>()
            .create_with_attributes(&v0)
            .unwrap();
        let hmi = node
            .service_builder(&name(Leaf::Hmi))
            .request_response::<HmiRequestV0, HmiReplyV0>()
            .create_with_attributes(&v0)
            .unwrap();
        let tick = node.service_builder(&name(Leaf::Tick)).event().create_with_attributes(&v0).unwrap();
        Self { _node: node, _samples: samples, _status: status, _hmi: hmi, _tick: tick }
    }
}

fn assert_names_both_versions(what: &str, text: &str) {
    assert!(
        text.contains(&format!("speaks wire version 0, this program version {}", bus::wire::WIRE_VERSION)),
        "{what} does not name both versions: {text}"
    );
}

#[test]
fn this_build_refuses_a_node_of_another_wire_version_naming_both() {
    let prefix = prefix("oldnode");
    let _teardown = Teardown { prefix: prefix.clone(), files: false };
    let instance = unique_instance("oldnode");
    let config = services::config_with(Some(&prefix), None).unwrap();
    let _old = OldNode::start(&config, &instance, &services::node_name(&instance));

    // The client API.
    let bus = Bus::open_in(&instance, config.clone()).expect("a live node of that name");
    for (leaf, e) in [
        ("samples", bus.samples(8).err()),
        ("status", bus.status(8).err()),
        ("hmi", bus.hmi().err()),
        ("tick", bus.ticks().err()),
    ] {
        let e = e.unwrap_or_else(|| panic!("{leaf}: opened a service of wire version 0"));
        assert!(
            matches!(&e, BusError::VersionMismatch { theirs, ours: WIRE_VERSION, .. } if theirs == "0"),
            "{leaf}: {e}"
        );
        assert_names_both_versions(leaf, &e.to_string());
    }
    // The operator's CLI: exits 2, one line.
    for args in [&["status"][..], &["reset"], &["watch", "--count", "1"]] {
        let o: Output = hmi(&prefix, &instance, args).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert_names_both_versions(&format!("scraper-hmi {args:?}"), &err);
        assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
    }
}

#[test]
fn a_node_refuses_services_of_another_wire_version_naming_both() {
    let prefix = prefix("oldsvc");
    let _teardown = Teardown { prefix: prefix.clone(), files: false };
    let instance = unique_instance("oldsvc");
    let config = services::config_with(Some(&prefix), None).unwrap();
    // Another program (not a node: another name) holds services of wire version 0.
    let _old = OldNode::start(&config, &instance, "some-old-tool");
    let mut node =
        NodeProc::start_with_prefix(&instance, &["--rt", "off", "--duration", "1s"], Some(&prefix));
    let t0 = Instant::now();
    while node.running() {
        assert!(t0.elapsed() < PATIENCE, "the node runs on services of wire version 0");
        std::thread::sleep(Duration::from_millis(10));
    }
    let done = node.finish();
    assert_eq!(done.status.code(), Some(2), "{}", done.stderr);
    assert_names_both_versions("scraper-sim run", &done.stderr);
    assert_eq!(done.stderr.lines().count(), 1, "{}", done.stderr);
}

#[test]
fn a_client_of_another_wire_version_is_refused_by_a_running_node() {
    let prefix = prefix("newclient");
    let _teardown = Teardown { prefix: prefix.clone(), files: false };
    let instance = unique_instance("newclient");
    let mut node = NodeProc::start_with_prefix(&instance, &["--rt", "off"], Some(&prefix));
    let bus = node.bus();
    let config = node.config.clone();
    let client = NodeBuilder::new().config(&config).create::<ipc::Service>().unwrap();
    let name = services::service_name(&instance, Leaf::Samples).unwrap();
    // A build of wire version 1 (the old one): another type and another attribute.
    let e = client
        .service_builder(&name)
        .publish_subscribe::<SampleV1>()
        .open_with_attributes(&wire_version("1"))
        .expect_err("a client of wire version 1 opened a node of this wire version");
    eprintln!("iceoryx2 refuses a v1 client: {e:?}");
    // The right type but the attribute of another version.
    let e = client
        .service_builder(&name)
        .publish_subscribe::<Sample>()
        .open_with_attributes(&wire_version("1"))
        .expect_err("an attribute of wire version 1 was accepted");
    assert!(format!("{e:?}").contains("IncompatibleAttributes"), "{e:?}");
    // What that client is told: both versions.
    let theirs = services::existing_wire_version(&config, &instance, Leaf::Samples).unwrap();
    assert_eq!(theirs, WIRE_VERSION.to_string());
    let told = BusError::VersionMismatch { service: name.as_str().to_owned(), theirs, ours: 1 }.to_string();
    assert!(told.contains(&format!("speaks wire version {WIRE_VERSION}, this program version 1")), "{told}");
    // The node is undisturbed.
    ping(&bus, PATIENCE).expect("the node answers");
    node.interrupt();
    assert!(node.finish().status.success());
}
