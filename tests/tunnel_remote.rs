//! Clients on host B against a node on host A through `scraper-sim tunnel` (two network
//! namespaces, each with its own iceoryx2 root): the HMI starts, e-stops, resets and injects a
//! fault, watches, records and takes a snapshot, and a Modbus gateway there reads the node;
//! with the link cut the far HMI says "unreachable" (exit 3) without hanging; two
//! lockstep runs of `scraper-ctl` across the hosts give bit-identical samples, the same as a
//! local lockstep run; `scraper-ctl` on B runs the conveyor in realtime and, killed, trips the
//! drives on A by the watchdog.

use crate::node_support;
use crate::tunnel_support;

#[allow(unused_imports)]
use bus::client as _;
use bus::client::Bus;
use bus::wire::*;
use node_support::{ChildProc, PATIENCE, unique_instance};
use std::process::Output;
use std::time::{Duration, Instant};
use tunnel_support::*;

const DT_NS: u64 = 1_000_000;
/// The node's watchdog in the realtime test: longer than the default 100 ms, as the link on a
/// loaded machine (the test runs beside builds) stalls for tens of ms at times, and for up to
/// about 0.6 s while a client starting on B (the HMI's `start`) sets up its bridges
/// (docs/performance.md): a 500 ms watchdog tripped there before the start came.
const WATCHDOG_NS: u64 = 2_000_000_000;
/// Real time at full speed: `scraper-ctl`'s answers cross back in a few ticks, so it learns
/// a lead from the node's "past tick" rejections and answers sample k for tick k + lead
/// (docs/hosts.md). The watchdog counts wall time.
const SPEED: &str = "1";
const WALL_TICK_NS: u64 = 1_000_000;

/// `scraper-hmi --instance <instance> --json --timeout <timeout> <args>` on `host`.
fn hmi(host: &Host, instance: &str, timeout: &str, args: &[&str]) -> Output {
    host.tool("scraper-hmi", &[&["--instance", instance, "--json", "--timeout", timeout][..], args].concat())
        .output()
        .expect("run scraper-hmi")
}

/// The same, which must be accepted: its JSON answer.
fn hmi_ok(host: &Host, instance: &str, args: &[&str]) -> serde_json::Value {
    let o = hmi(host, instance, "10s", args);
    assert!(o.status.success(), "scraper-hmi {args:?} on B: {}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout)
        .unwrap_or_else(|e| panic!("{args:?}: {e}: {}", String::from_utf8_lossy(&o.stdout)))
}

fn node_on(host: &Host, instance: &str, args: &[&str]) -> ChildProc {
    ChildProc::spawn(
        &mut host.sim(&[&["run", "--instance", instance][..], args].concat()),
        &format!("tun-node-{instance}"),
    )
}

#[test]
fn from_host_b_the_hmi_starts_estops_resets_injects_a_fault_and_says_unreachable_when_cut() {
    let Some(pair) = NetPair::create("hmi") else { return };
    let instance = unique_instance("tun-hmi");
    let (mut ta, mut tb) = pair.tunnels(&instance);
    let (_bus_a, mut log_a) = StatusLog::on(&pair.a, &instance);
    let mut node = node_on(&pair.a, &instance, &["--rt", "off"]);
    let mut alive = || {
        for (name, p) in [("node", &mut node), ("tunnel A", &mut ta), ("tunnel B", &mut tb)] {
            if !p.running() {
                return Some(format!("{name} exited: {}", p.stderr()));
            }
        }
        None
    };
    log_a.until("the node ticking", &mut alive, |s| s.tick > 10);
    wait_for("the node seen from B", &mut alive, || {
        hmi(&pair.b, &instance, "2s", &["status"]).status.success()
    });
    let status = hmi_ok(&pair.b, &instance, &["status"]);
    assert_eq!(status["control_mode"], "local", "{status}");
    let start = hmi_ok(&pair.b, &instance, &["start"])["tick"].as_u64().expect("the start's tick");
    log_a.until("Running, started from B", &mut alive, |s| s.run_state == 2 && s.tick >= start);

    hmi_ok(&pair.b, &instance, &["fault", "inject", "U3"]);
    log_a.until("U3 active", &mut alive, |s| s.fault_mask != 0);
    hmi_ok(&pair.b, &instance, &["fault", "clear", "all"]);
    log_a.until("the faults cleared", &mut alive, |s| s.fault_mask == 0);

    hmi_ok(&pair.b, &instance, &["estop"]);
    log_a.until("the e-stop", &mut alive, |s| s.estop == 1 && s.run_state != 2);
    hmi_ok(&pair.b, &instance, &["reset"]);
    log_a.until("reset", &mut alive, |s| s.estop == 0 && !tripped(s));

    // `watch`, `snapshot` and `record` from B. The node writes snapshots on its own host: the
    // two namespaces share this file system, real hosts need a path both see (docs/hosts.md).
    let o = hmi(&pair.b, &instance, "10s", &["watch", "--count", "20"]);
    assert!(o.status.success(), "watch on B: {}", String::from_utf8_lossy(&o.stderr));
    let ticks: Vec<u64> = String::from_utf8_lossy(&o.stdout)
        .lines()
        .map(|l| {
            serde_json::from_str::<serde_json::Value>(l).expect("a JSON line")["tick"].as_u64().expect("tick")
        })
        .collect();
    assert_eq!(ticks.len(), 20, "{ticks:?}");
    assert!(ticks.windows(2).all(|w| w[1] > w[0]), "watch on B: {ticks:?}");
    let dir = std::env::temp_dir().join(format!("tun-hmi-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let snap = dir.join("b.snapshot");
    hmi_ok(&pair.b, &instance, &["snapshot", "save", snap.to_str().unwrap()]);
    assert!(std::fs::metadata(&snap).map(|m| m.len() > 0).unwrap_or(false), "no snapshot at {snap:?}");
    let rec = dir.join("b.rec");
    let o = hmi(&pair.b, &instance, "10s", &["record", rec.to_str().unwrap(), "--duration", "1s"]);
    assert!(o.status.success(), "record on B: {}", String::from_utf8_lossy(&o.stderr));
    assert!(std::fs::metadata(&rec).map(|m| m.len() > 0).unwrap_or(false), "no recording at {rec:?}");
    let _ = std::fs::remove_dir_all(&dir);

    // The Modbus gateway on B (netns B's own loopback) reads the node on A; its counters show
    // in `scraper-hmi status` on B and, carried by the tunnel, on A.
    let mut gw = ChildProc::spawn(
        &mut pair.b.sim(&["gateway", "modbus", "--instance", &instance, "--listen", "127.0.0.1:1502"]),
        &format!("tun-gw-{instance}"),
    );
    let mbpoll = || {
        pair.b
            .command(std::path::Path::new("mbpoll"))
            .args([
                "-0",
                "-1",
                "-m",
                "tcp",
                "-p",
                "1502",
                "-o",
                "2",
                "-t",
                "3",
                "-r",
                "0",
                "-c",
                "1",
                "127.0.0.1",
            ])
            .output()
            .expect("mbpoll is installed (scripts/test.sh installs it)")
    };
    wait_for("mbpoll on B read an input register", &mut alive, || {
        assert!(gw.running(), "the gateway on B exited: {}", gw.stderr());
        mbpoll().status.success()
    });
    for (host, name) in [(&pair.b, "B"), (&pair.a, "A, carried by the tunnel")] {
        wait_for(&format!("the gateway's counters in status on {name}"), &mut alive, || {
            hmi_ok(host, &instance, &["status"])["gateway"]["requests"].as_u64().is_some_and(|n| n > 0)
        });
    }
    gw.kill();

    // The link cut: the far HMI says the node is unreachable (exit 3) and does not hang.
    pair.cut();
    let o = hmi(&pair.b, &instance, "2s", &["start"]);
    assert_eq!(o.status.code(), Some(3), "{}", String::from_utf8_lossy(&o.stderr));
    // `status` too: no status within its timeout, so unreachable.
    let o = hmi(&pair.b, &instance, "2s", &["status"]);
    assert_eq!(o.status.code(), Some(3), "{}", String::from_utf8_lossy(&o.stderr));
    pair.restore();
    let t0 = Instant::now();
    while !hmi(&pair.b, &instance, "2s", &["status"]).status.success() {
        if let Some(why) = alive() {
            panic!("waiting for the HMI on B to be answered again: {why}");
        }
        if t0.elapsed() > PATIENCE {
            panic!(
                "never saw the HMI on B answered again\ntunnel A: {}\ntunnel B: {}",
                ta.stderr(),
                tb.stderr()
            );
        }
    }
    // Healed by a fresh session on a side that lost its only peer (docs/hosts.md), not by luck.
    let reopened = "the link to every peer was lost; opening a fresh zenoh session";
    assert!(
        ta.stdout().contains(reopened) || tb.stdout().contains(reopened),
        "neither tunnel opened a fresh session after the cut\nA: {}\nB: {}",
        ta.stdout(),
        tb.stdout()
    );
}

#[test]
fn scraper_ctl_on_b_runs_the_conveyor_and_killed_trips_it_by_the_watchdog() {
    let Some(pair) = NetPair::create("ctl") else { return };
    let instance = unique_instance("tun-ctl");
    let ctl = pair.b.tool("scraper-ctl", &["--instance", &instance, "--json", "--wait-node", "60s"]);
    remote_control_from_b(&pair, &instance, ctl, "scraper-ctl");
}

#[test]
fn the_python_controller_on_b_runs_the_conveyor_and_killed_trips_it_by_the_watchdog() {
    let Some(pair) = NetPair::create("py") else { return };
    let instance = unique_instance("tun-py");
    let repo = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut py = pair.b.command(&repo.join(".venv/bin/python"));
    py.arg(repo.join("examples/python/controller.py")).args([
        "--instance",
        &instance,
        "--json",
        "--wait-node",
        "60s",
    ]);
    remote_control_from_b(&pair, &instance, py, "the Python controller");
}

/// A node on A in remote control at full speed, `ctl` on B: the controller keeps it alive,
/// the conveyor is started from B and held at speed, then `ctl` is killed and the drives trip
/// on the watchdog.
fn remote_control_from_b(pair: &NetPair, instance: &str, mut ctl: std::process::Command, who: &str) {
    let instance = instance.to_string();
    let (mut ta, mut tb) = pair.tunnels(&instance);
    let (_bus_a, mut log_a) = StatusLog::on(&pair.a, &instance);
    let mut node = node_on(
        &pair.a,
        &instance,
        &["--control", "remote", "--rt", "off", "--watchdog", "2s", "--speed", SPEED],
    );
    let mut ctl = ChildProc::spawn(&mut ctl, &format!("tun-ctl-{instance}"));
    let mut alive = || {
        for (name, p) in [("node", &mut node), ("tunnel A", &mut ta), ("tunnel B", &mut tb), (who, &mut ctl)]
        {
            if !p.running() {
                return Some(format!("{name} exited: {}{}", p.stdout(), p.stderr()));
            }
        }
        None
    };
    let first =
        log_a.until(&format!("{who} on B alive at the node"), &mut alive, |s| s.controller_alive == 1);
    if tripped(&first) {
        hmi_ok(&pair.b, &instance, &["reset"]);
        log_a.until("the trips cleared", &mut alive, |s| !tripped(s) && s.run_state == 0);
    }
    let start = hmi_ok(&pair.b, &instance, &["start"])["tick"].as_u64().expect("the start's tick");
    let running = log_a.until("Running, driven from B", &mut alive, |s| s.run_state == 2 && s.tick >= start);
    log_a.until("held at speed", &mut alive, |s| s.tick >= running.tick + 500);
    log_a.pump();
    ctl.kill();
    let mut alive = || (!node.running()).then(|| format!("node exited: {}", node.stderr()));
    let trip = log_a.until("the watchdog trip", &mut alive, tripped);
    let (last, at) = assert_watchdog_trip(&log_a, &trip, WATCHDOG_NS, WALL_TICK_NS);
    eprintln!("{who} on B killed: last heartbeat at tick {last}, trip at {at}");
}

/// A lockstep run of S1 (seed 7, 3 s) with `scraper-ctl` on `ctl_host` and the node on A,
/// recorded on `ctl_host`: every sample.
fn lockstep_run(pair: &NetPair, ctl_host: &Host) -> Vec<Sample> {
    let instance = unique_instance("tun-lockstep");
    let tunnels = (ctl_host.netns != pair.a.netns).then(|| pair.tunnels(&instance));
    let bus = Bus::open_unchecked_in(&instance, ctl_host.config()).unwrap();
    // The services exist before the node (its first sample must find the subscriber).
    let keeper = iceoryx2::prelude::NodeBuilder::new()
        .config(&ctl_host.config())
        .create::<iceoryx2::prelude::ipc::Service>()
        .unwrap();
    let _held = bus::service_set::ServiceSet::hold(&keeper, &instance).unwrap();
    let sub = bus.samples(8192).unwrap();
    let mut ctl = ChildProc::spawn(
        &mut ctl_host.tool("scraper-ctl", &["--instance", &instance, "--json", "--wait-node", "60s"]),
        &format!("tun-ctl-{instance}"),
    );
    let mut node = node_on(
        &pair.a,
        &instance,
        &[
            "--time",
            "lockstep",
            "--control",
            "remote",
            "--rt",
            "off",
            "--scenario",
            "S1",
            "--seed",
            "7",
            "--duration",
            "3s",
            "--lockstep-timeout",
            "30s",
            "--wait-subscribers",
            "1",
        ],
    );
    let mut got = Vec::new();
    let t0 = Instant::now();
    while got.len() < 3000 {
        sub.drain_into(&mut got).unwrap();
        assert!(t0.elapsed() < PATIENCE, "only {} samples: {}{}", got.len(), node.stderr(), ctl.stderr());
        std::thread::sleep(Duration::from_millis(5));
    }
    let done = node.wait_exit();
    assert!(done.success(), "{}", node.stderr());
    assert!(!node.stderr().contains("no controller command within"), "a lockstep timeout: {}", node.stderr());
    assert_eq!(ctl.wait_exit().code(), Some(3), "{}", ctl.stderr());
    drop(tunnels);
    got
}

#[test]
fn lockstep_runs_across_hosts_are_bit_identical_to_each_other_and_to_a_local_one() {
    let Some(pair) = NetPair::create("lockstep") else { return };
    let a = lockstep_run(&pair, &pair.b);
    let b = lockstep_run(&pair, &pair.b);
    let local = lockstep_run(&pair, &pair.a);
    let bits = |s: &Sample| (s.tick, s.sim_time_ns, s.channels().map(f64::to_bits));
    for run in [&a, &b, &local] {
        assert_eq!(run.len(), 3000);
        node_support::assert_every_tick(run, 0, DT_NS);
    }
    for ((x, y), z) in a.iter().zip(&b).zip(&local) {
        assert_eq!(bits(x), bits(y), "tick {}: the two runs across hosts differ", x.tick);
        assert_eq!(bits(x), bits(z), "tick {}: across hosts and local differ", x.tick);
    }
    let end = &a[a.len() - 200..];
    let v = end.iter().map(|s| s.v_n_m_s).sum::<f64>() / end.len() as f64;
    assert!(v > 0.5, "the conveyor ran: v_n {v} at the end");
}
