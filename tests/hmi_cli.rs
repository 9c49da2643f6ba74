//! End-to-end tests of `scraper-hmi` against the real node over the real bus: each command's
//! effect shows in `status`, runtime faults change the physics, e-stop opens every drive on its
//! tick, refusals exit 2 with the node's reason, and a missing node exits 3.

use crate::node_support;

use bus::wire::{Sample, Truth};
use node_support::{NodeProc, PATIENCE, unique_instance};
use std::path::PathBuf;
use std::process::{Command, Output};
use std::time::{Duration, Instant};

fn hmi_bin() -> PathBuf {
    node_support::workspace_bin("scraper-hmi")
}

fn hmi(instance: &str, args: &[&str]) -> Output {
    Command::new(hmi_bin()).args(["--instance", instance]).args(args).output().expect("run scraper-hmi")
}

fn ok_json(instance: &str, args: &[&str]) -> serde_json::Value {
    let mut a = vec!["--json"];
    a.extend_from_slice(args);
    let o = hmi(instance, &a);
    assert!(o.status.success(), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout)
        .unwrap_or_else(|e| panic!("{args:?}: {e}: {}", String::from_utf8_lossy(&o.stdout)))
}

fn status(instance: &str) -> serde_json::Value {
    ok_json(instance, &["status"])
}

/// Polls `status` until `pred` holds.
fn wait_status(instance: &str, what: &str, pred: impl Fn(&serde_json::Value) -> bool) -> serde_json::Value {
    let t0 = Instant::now();
    loop {
        let s = status(instance);
        if pred(&s) {
            return s;
        }
        assert!(t0.elapsed() < PATIENCE, "never reached {what}: {s}");
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// Pairs of (measured, truth) for `n` consecutive ticks.
fn collect(bus: &bus::client::Bus, n: usize) -> Vec<(Sample, Truth)> {
    let samples = bus.samples(4096).unwrap();
    let truth = bus.truth(4096).unwrap();
    let (mut s, mut t) = (Vec::new(), Vec::new());
    let t0 = Instant::now();
    while s.len() < n + 50 || t.len() < n + 50 {
        samples.drain_into(&mut s).unwrap();
        truth.drain_into(&mut t).unwrap();
        assert!(t0.elapsed() < PATIENCE);
        std::thread::sleep(Duration::from_millis(5));
    }
    let mut pairs = Vec::new();
    for x in &s {
        if let Some(y) = t.iter().find(|y| y.tick == x.tick) {
            pairs.push((*x, *y));
        }
    }
    pairs.truncate(n);
    assert_eq!(pairs.len(), n);
    pairs
}

fn noise_sd(pairs: &[(Sample, Truth)], f: impl Fn(&Sample, &Truth) -> f64) -> f64 {
    let e: Vec<f64> = pairs.iter().map(|(s, t)| f(s, t)).collect();
    let m = e.iter().sum::<f64>() / e.len() as f64;
    (e.iter().map(|x| (x - m).powi(2)).sum::<f64>() / e.len() as f64).sqrt()
}

#[test]
fn commands_take_effect_and_faults_change_the_physics() {
    let inst = unique_instance("hmi");
    let mut node = NodeProc::start(&inst, &["--time", "realtime", "--speed", "2", "--rt", "off"]);
    let bus = node.bus();
    let s = status(&inst);
    assert_eq!(s["run_state"], "Stopped");
    assert_eq!(s["control_mode"], "local");

    let start = ok_json(&inst, &["start"]);
    assert_eq!(start["accepted"], true);
    wait_status(&inst, "Running", |s| s["run_state"] == "Running");
    ok_json(&inst, &["load", "1", "--ramp", "0s"]);
    wait_status(&inst, "k_z = 1", |s| s["k_z"] == 1.0);
    std::thread::sleep(Duration::from_millis(2500)); // let the load step settle

    // U3 raises M_gn under load (true values: the physics, not the noise).
    let before = collect(&bus, 400);
    ok_json(&inst, &["fault", "inject", "U3"]);
    wait_status(&inst, "U3 active", |s| s["active_faults"].as_array().unwrap().iter().any(|f| f == "U3"));
    std::thread::sleep(Duration::from_millis(2500));
    let after = collect(&bus, 400);
    let mean = |p: &[(Sample, Truth)]| p.iter().map(|(_, t)| t.m_gn_nm).sum::<f64>() / p.len() as f64;
    assert!(mean(&after) > mean(&before) * 1.08, "U3: M_gn {} → {}", mean(&before), mean(&after));

    // U6 raises the noise of v_n only.
    let vn = |s: &Sample, t: &Truth| s.v_n_m_s - t.v_n_m_s;
    let mgn = |s: &Sample, t: &Truth| s.m_gn_nm - t.m_gn_nm;
    let quiet = collect(&bus, 500);
    ok_json(&inst, &["fault", "inject", "U6"]);
    wait_status(&inst, "U6 active", |s| s["active_faults"].as_array().unwrap().iter().any(|f| f == "U6"));
    let noisy = collect(&bus, 500);
    let (q, n) = (noise_sd(&quiet, vn), noise_sd(&noisy, vn));
    assert!(n > 20.0 * q, "U6: σ(v_n) {q} → {n}");
    let (q, n) = (noise_sd(&quiet, mgn), noise_sd(&noisy, mgn));
    assert!((n / q - 1.0).abs() < 0.3, "U6 must not change M_gn's noise: {q} → {n}");
    ok_json(&inst, &["fault", "clear", "all"]);
    wait_status(&inst, "faults cleared", |s| s["active_faults"].as_array().unwrap().is_empty());

    // E-stop opens every drive on its tick of effect.
    let e = ok_json(&inst, &["estop"]);
    let tick = e["tick"].as_u64().unwrap();
    let s = wait_status(&inst, "EStop", |s| s["run_state"] == "EStop");
    for d in s["drives"].as_array().unwrap() {
        assert_eq!(d["contactor"], false);
        assert_eq!(d["trip"], "estop");
        assert_eq!(d["trip_tick"].as_u64().unwrap(), tick, "opened on the tick of effect");
    }

    // A refused command: exit 2 and the node's reason.
    let o = hmi(&inst, &["start"]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("start refused") && err.contains("e-stop latched, send reset first"), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");

    ok_json(&inst, &["reset"]);
    wait_status(&inst, "Stopped after reset", |s| s["run_state"] == "Stopped" && s["estop"] == false);
    // The drives opened at the e-stop: a start is refused until the restart lockout (1 s of sim
    // time) has run out, with the reason; then accepted.
    let t0 = Instant::now();
    loop {
        let o = hmi(&inst, &["start"]);
        if o.status.success() {
            break;
        }
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(err.contains("restart lockout") && err.contains("start again in"), "{err}");
        assert!(t0.elapsed() < PATIENCE, "the lockout never ran out: {err}");
        std::thread::sleep(Duration::from_millis(100));
    }
    wait_status(&inst, "Running again", |s| s["run_state"] == "Running");

    // Remote control: start/stop become operator commands for the controller.
    ok_json(&inst, &["control", "remote"]);
    ok_json(&inst, &["stop"]);
    wait_status(&inst, "operator stop shown", |s| {
        s["control_mode"] == "remote" && s["operator_command"] == "stop"
    });
    drop(bus);
    node.kill();
}

#[test]
fn bad_usage_exits_2_and_no_node_exits_3() {
    let inst = unique_instance("hmi-none");
    let t0 = Instant::now();
    let o = hmi(&inst, &["--timeout", "1s", "start"]);
    assert_eq!(o.status.code(), Some(3));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("no simulator") && err.contains(&inst), "{err}");
    assert!(t0.elapsed() < PATIENCE, "never a hang");
    let o = hmi(&inst, &["--json", "status"]);
    assert_eq!(o.status.code(), Some(3));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["no_simulator"], true);

    for (args, needle) in [
        (vec!["load", "7"], "k_z"),
        (vec!["fault", "inject", "U9"], "unknown fault"),
        (vec!["fault", "inject", "U2", "--magnitude", "nan"], "--magnitude"),
        (vec!["fault", "inject", "PL", "--drives", "5"], "--drives"),
        (vec!["time", "realtime", "--speed=-1"], "--speed"),
        (vec!["--timeout", "soon", "status"], "--timeout"),
        (vec!["scenario", "run", "S0"], "unknown scenario"),
        (vec!["watch", "--channels", "x"], "--channels"),
        (vec!["--json", "monitor"], "no JSON form"),
    ] {
        let o = hmi(&inst, &args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
    }
    let o = hmi(&inst, &["fault", "list", "--json"]);
    assert!(o.status.success());
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    // One row per catalogue entry, in the catalogue's order.
    let ids: Vec<&str> = v.as_array().unwrap().iter().map(|f| f["id"].as_str().unwrap_or("")).collect();
    let catalogue: Vec<&str> = sim_core::fault::CATALOGUE.iter().map(|f| f.id).collect();
    assert_eq!(ids, catalogue);
}
