//! Shared by the `controller_*` tests: a controller process (the Rust `scraper-ctl` or the Python
//! `examples/python/controller.py`), the operator's `scraper-hmi`, a recorder of every status and
//! sample, and the two end-to-end sequences both controllers must pass: start and hold the
//! conveyor in remote control, and trip by the watchdog when the controller is killed.

#![allow(dead_code)]

use crate::node_support::{ChildProc, NodeProc, PATIENCE};
use bus::client::{Bus, Subscription};
use bus::wire::*;
use sim_core::switchgear::TripKind;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus, Output};
use std::time::{Duration, Instant};

/// The control tick of `configs/joy-bls.toml`.
pub const DT_NS: u64 = 1_000_000;
/// `Status::run_state` codes.
pub const STOPPED: u8 = 0;
pub const RUNNING: u8 = 2;

pub fn watchdog_code() -> u8 {
    TripKind::Watchdog.code()
}

pub use crate::node_support::workspace_bin as target_bin;

pub fn repo() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// `scraper-hmi --instance <instance> --json <args>`: its JSON answer (panics unless accepted).
pub fn hmi(instance: &str, args: &[&str]) -> serde_json::Value {
    let o: Output = Command::new(target_bin("scraper-hmi"))
        .args(["--instance", instance, "--json", "--timeout", "10s"])
        .args(args)
        .output()
        .expect("run scraper-hmi");
    assert!(o.status.success(), "scraper-hmi {args:?}: {}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout)
        .unwrap_or_else(|e| panic!("{args:?}: {e}: {}", String::from_utf8_lossy(&o.stdout)))
}

/// A controller process; SIGKILLed (by its PID) and reaped on drop if still running.
pub struct CtlProc {
    process: ChildProc,
}

impl CtlProc {
    pub fn spawn(mut cmd: Command, tag: &str) -> Self {
        cmd.current_dir(repo());
        Self { process: ChildProc::spawn(&mut cmd, &format!("scraper-ctl-{tag}-{}", std::process::id())) }
    }

    /// `scraper-ctl --instance <instance> --json --wait-node 60s <extra>`.
    pub fn rust(instance: &str, extra: &[&str]) -> Self {
        let mut c = Command::new(target_bin("scraper-ctl"));
        c.args(["--instance", instance, "--json", "--wait-node", "60s"]).args(extra);
        Self::spawn(c, instance)
    }

    /// `.venv/bin/python examples/python/controller.py --instance <instance> --json …`.
    pub fn python(instance: &str, extra: &[&str]) -> Self {
        let mut c = Command::new(venv_python());
        c.arg(repo().join("examples/python/controller.py"))
            .args(["--instance", instance, "--json", "--wait-node", "60s"])
            .args(extra);
        Self::spawn(c, instance)
    }

    pub fn pid(&self) -> u32 {
        self.process.pid()
    }

    pub fn running(&mut self) -> bool {
        self.process.running()
    }

    /// SIGKILL to this process only, and reap it.
    pub fn kill9(&mut self) {
        self.process.kill();
    }

    /// SIGINT to this process only.
    pub fn interrupt(&self) {
        self.process.signal("-INT");
    }

    /// Waits for the exit (SIGKILL after [`PATIENCE`]).
    pub fn wait_exit(&mut self) -> ExitStatus {
        self.process.wait_exit()
    }

    pub fn stdout(&self) -> String {
        self.process.stdout()
    }

    pub fn stderr(&self) -> String {
        self.process.stderr()
    }

    /// Its JSON lines.
    pub fn json_lines(&self) -> Vec<serde_json::Value> {
        self.stdout().lines().filter_map(|l| serde_json::from_str(l).ok()).collect()
    }

    /// Its JSON lines that report an action: tick, sim time and what was done (nothing from the
    /// wall clock, so two lockstep runs print the same).
    pub fn actions(&self) -> Vec<serde_json::Value> {
        self.json_lines().into_iter().filter(|v| v.get("action").is_some()).collect()
    }

    pub fn describe(&self) -> String {
        format!("controller stdout:\n{}\ncontroller stderr:\n{}", self.stdout(), self.stderr())
    }
}

/// `.venv/bin/python`, after `scripts/setup-python.sh` (idempotent: no network once set up).
pub fn venv_python() -> PathBuf {
    let py = repo().join(".venv/bin/python");
    static SETUP: std::sync::Once = std::sync::Once::new();
    SETUP.call_once(|| {
        let o = Command::new("bash")
            .arg(repo().join("scripts/setup-python.sh"))
            .output()
            .expect("run setup-python.sh");
        assert!(o.status.success(), "scripts/setup-python.sh failed: {}", String::from_utf8_lossy(&o.stderr));
    });
    assert!(py.exists(), "{} missing after scripts/setup-python.sh", py.display());
    py
}

/// Every status and sample of a node, in order.
pub struct Watch {
    status: Subscription<Status>,
    samples: Subscription<Sample>,
    pub statuses: Vec<Status>,
    pub sampled: Vec<Sample>,
}

impl Watch {
    pub fn new(bus: &Bus) -> Self {
        Self {
            status: bus.status(2048).unwrap(),
            samples: bus.samples(4096).unwrap(),
            statuses: Vec::new(),
            sampled: Vec::new(),
        }
    }

    pub fn pump(&mut self) {
        self.status.drain_into(&mut self.statuses).unwrap();
        self.samples.drain_into(&mut self.sampled).unwrap();
    }

    pub fn last(&self) -> Status {
        *self.statuses.last().expect("a status")
    }

    /// Pumps until a status satisfies `pred`; returns it. Panics (with `context`) after
    /// [`PATIENCE`] or when `alive` says a process has gone.
    pub fn until(
        &mut self,
        what: &str,
        mut alive: impl FnMut() -> Option<String>,
        pred: impl Fn(&Status) -> bool,
    ) -> Status {
        let t0 = Instant::now();
        let mut seen = self.statuses.len();
        loop {
            self.pump();
            if let Some(s) = self.statuses[seen..].iter().find(|s| pred(s)) {
                return *s;
            }
            seen = self.statuses.len();
            if let Some(why) = alive() {
                panic!("waiting for {what}: {why}; last status {:?}", self.statuses.last());
            }
            assert!(t0.elapsed() < PATIENCE, "never saw {what}; last status {:?}", self.statuses.last());
            std::thread::sleep(Duration::from_millis(2));
        }
    }

    /// Statuses from tick `from` on.
    pub fn since(&self, from: u64) -> impl Iterator<Item = &Status> {
        self.statuses.iter().filter(move |s| s.tick >= from)
    }
}

fn tripped(s: &Status) -> bool {
    s.drives.iter().any(|d| d.trip_code != 0)
}

/// What [`start_and_hold`] measured.
#[derive(Debug, Clone, Copy)]
pub struct Held {
    /// The tick of effect of the operator's start.
    pub start_tick: u64,
    /// The first Running status.
    pub running_tick: u64,
    /// The last tick held.
    pub held_until: u64,
    /// Mean measured v_n over the last second held, m/s.
    pub v_n_m_s: f64,
}

/// With the controller connected: reset the early watchdog trip (the node trips every drive
/// when no controller speaks within the watchdog time of its start), start from the HMI, wait
/// for Running and hold it for `hold_s` seconds of sim time at about 1.2 m/s.
pub fn start_and_hold(node: &mut NodeProc, ctl: &mut CtlProc, watch: &mut Watch, hold_s: f64) -> Held {
    let inst = node.instance.clone();
    let check = |node: &mut NodeProc, ctl: &mut CtlProc| -> Option<String> {
        if !node.running() {
            return Some(format!("the node exited: {}", node.stderr()));
        }
        if !ctl.running() {
            return Some(format!("the controller exited: {}", ctl.describe()));
        }
        None
    };
    let alive = watch.until(
        "the controller alive in remote control",
        || check(node, ctl),
        |s| s.control_mode == CONTROL_REMOTE && s.controller_alive == 1,
    );
    if tripped(&alive) {
        hmi(&inst, &["reset"]);
        watch.until("the trips cleared", || check(node, ctl), |s| !tripped(s) && s.run_state == STOPPED);
    }
    let reply = hmi(&inst, &["start"]);
    let start_tick = reply["tick"].as_u64().expect("the start's tick");
    let running =
        watch.until("Running", || check(node, ctl), |s| s.run_state == RUNNING && s.tick >= start_tick);
    let hold_ticks = (hold_s * 1e9) as u64 / DT_NS;
    let end =
        watch.until("the end of the hold", || check(node, ctl), |s| s.tick >= running.tick + hold_ticks);
    for s in watch.since(running.tick).take_while(|s| s.tick <= end.tick) {
        assert_eq!(s.run_state, RUNNING, "left Running at tick {}: {s:?}\n{}", s.tick, ctl.describe());
        assert!(!tripped(s), "a trip while holding: {s:?}\n{}", ctl.describe());
        assert!(s.drives.iter().all(|d| d.contactor == 1), "a drive open while holding: {s:?}");
    }
    let last_second: Vec<f64> = watch
        .sampled
        .iter()
        .filter(|x| x.tick + 1000 > end.tick && x.tick <= end.tick)
        .map(|x| x.v_n_m_s)
        .collect();
    assert!(last_second.len() > 500, "only {} samples in the last second held", last_second.len());
    let v_n = last_second.iter().sum::<f64>() / last_second.len() as f64;
    assert!((1.1..1.3).contains(&v_n), "v_n {v_n} m/s while holding");
    Held { start_tick, running_tick: running.tick, held_until: end.tick, v_n_m_s: v_n }
}

/// What [`kill_and_trip`] measured.
#[derive(Debug, Clone, Copy)]
pub struct Killed {
    /// The last tick at which the node saw a new heartbeat.
    pub last_heartbeat_tick: u64,
    pub trip_tick: u64,
    /// Wall time from the SIGKILL to the status that shows the trip, ns.
    pub wall_to_trip_ns: u64,
}

/// SIGKILLs the controller and waits for the watchdog trip: every drive with cause watchdog,
/// within the watchdog time + 1 tick of the last heartbeat the node saw.
pub fn kill_and_trip(node: &mut NodeProc, ctl: &mut CtlProc, watch: &mut Watch, watchdog_ns: u64) -> Killed {
    watch.pump();
    let before = watch.statuses.len();
    let killed_at = bus::rt::monotonic_ns();
    ctl.kill9();
    let mut check = || (!node.running()).then(|| format!("the node exited: {}", node.stderr()));
    let trip = watch.until("the watchdog trip", &mut check, |s| s.drives.iter().any(|d| d.trip_code != 0));
    let code = watchdog_code();
    for (d, ds) in trip.drives.iter().enumerate() {
        assert_eq!(
            ds.trip_code, code,
            "drive {d} tripped with cause {} (watchdog is {code}): {trip:?}",
            ds.trip_code
        );
        assert_eq!(ds.trip_tick, trip.drives[0].trip_tick, "every drive on the same tick");
        assert_eq!((ds.contactor, ds.control_voltage), (0, 0), "drive {d} not in the safe state");
    }
    assert_eq!(trip.controller_alive, 0);
    let trip_tick = trip.drives[0].trip_tick;
    // The node stamps a heartbeat with the tick that drained it: find the last change.
    let window: Vec<&Status> =
        watch.statuses[before.saturating_sub(2000)..].iter().filter(|s| s.tick <= trip_tick).collect();
    for w in window.windows(2) {
        assert_eq!(w[1].tick, w[0].tick + 1, "a status was lost around the kill");
    }
    let heartbeat = window
        .windows(2)
        .rev()
        .find(|w| w[1].controller_heartbeat != w[0].controller_heartbeat)
        .map(|w| w[1])
        .expect("a heartbeat before the kill");
    let last_heartbeat_tick = heartbeat.tick;
    let ticks = trip_tick - last_heartbeat_tick;
    assert!(
        ticks * DT_NS <= watchdog_ns + DT_NS,
        "tripped {ticks} ticks after the last heartbeat (tick {last_heartbeat_tick} → {trip_tick}): more than the watchdog + 1 tick"
    );
    // Not too early either. The watchdog runs on wall time, and on a loaded host the node skips
    // deadlines already past, so 100 ms may hold fewer ticks: this is judged on wall times.
    let wall_ns = trip.wall_time_ns.saturating_sub(heartbeat.wall_time_ns);
    assert!(
        wall_ns >= watchdog_ns / 2,
        "tripped only {:.1} ms ({ticks} ticks) after the last heartbeat",
        wall_ns as f64 / 1e6
    );
    Killed { last_heartbeat_tick, trip_tick, wall_to_trip_ns: trip.wall_time_ns.saturating_sub(killed_at) }
}

/// A lockstep run of S1 in remote control for `duration` with `seed`, the controller started
/// by `start_ctl` (given the instance) once the test's subscriber is up: every sample, and the
/// controller's actions. The node must end cleanly without a lockstep timeout, and the
/// controller must notice that it is gone (exit 3).
pub fn lockstep_s1(
    tag: &str,
    seed: &str,
    duration: &str,
    start_ctl: impl FnOnce(&str) -> CtlProc,
) -> (Vec<Sample>, Vec<serde_json::Value>) {
    let instance = crate::node_support::unique_instance(tag);
    let mut node = NodeProc::start(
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
            seed,
            "--duration",
            duration,
            "--wait-subscribers",
            "2",
        ],
    );
    let (bus, sub) = crate::node_support::subscribe_when_up(&mut node, 8192);
    let ticks = bus.ticks().unwrap();
    let mut ctl = start_ctl(&instance);
    let got = node.samples_until_exit(std::slice::from_ref(&sub), &ticks).remove(0);
    let done = node.finish();
    assert!(done.status.success(), "{}", done.stderr);
    assert!(!done.stderr.contains("no controller command within"), "a lockstep timeout: {}", done.stderr);
    assert_eq!(ctl.wait_exit().code(), Some(3), "{}", ctl.describe());
    (got, ctl.actions())
}
