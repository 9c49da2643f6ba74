//! End-to-end tests of the live view with real processes and an independent client: a real node,
//! the real `scraper-sim gateway foxglove`, and `tests/foxglove_client.py` (the `websockets`
//! package, or a raw socket) speaking the Foxglove WebSocket protocol (`foxglove.sdk.v1`). The
//! client gets the five channels' advertisements with their JSON Schemas and every tick of the samples, or one in N with
//! `--decimate N`; a client that stops reading is dropped while the node publishes every tick
//! and the gateway goes on serving others; bad options exit 2 in one line, no node exits 3.

use crate::controller_support;
use crate::node_support;

use controller_support::{repo, venv_python};
use node_support::*;
use std::process::Command;
use std::time::{Duration, Instant};

/// A running `scraper-sim gateway foxglove` on a free loopback port.
struct FoxGateway {
    process: ChildProc,
    url: String,
}

impl FoxGateway {
    fn start(instance: &str, extra: &[&str]) -> Self {
        let mut cmd = bin();
        cmd.args(["gateway", "foxglove", "--instance", instance, "--listen", "127.0.0.1:0"]).args(extra);
        let mut process = ChildProc::spawn(&mut cmd, &format!("scraper-fox-{instance}"));
        let t0 = Instant::now();
        loop {
            if let Some(url) = process.stdout().split_whitespace().find(|w| w.starts_with("ws://")) {
                return Self { url: url.to_owned(), process };
            }
            assert!(process.running(), "the gateway exited: {}", process.stderr());
            assert!(t0.elapsed() < PATIENCE, "the gateway did not come up: {}", process.stderr());
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    fn client_cmd(&self, mode: &str, extra: &[&str]) -> Command {
        let mut c = Command::new(venv_python());
        c.arg(repo().join("tests/foxglove_client.py")).arg(mode).args(["--url", &self.url]).args(extra);
        c
    }

    /// Runs the client to completion: its JSON line (panics if it failed).
    fn client(&self, mode: &str, extra: &[&str]) -> serde_json::Value {
        let o = self.client_cmd(mode, extra).output().expect("run foxglove_client.py");
        let out = String::from_utf8_lossy(&o.stdout);
        assert!(
            o.status.success(),
            "foxglove_client.py {mode}: {}\n{out}\ngateway: {}",
            String::from_utf8_lossy(&o.stderr),
            self.process.stderr()
        );
        let line = out.lines().rev().find(|l| l.starts_with('{')).unwrap_or_else(|| panic!("no JSON: {out}"));
        serde_json::from_str(line).unwrap_or_else(|e| panic!("{e}: {line}"))
    }
}

fn ticks_of(v: &serde_json::Value) -> Vec<u64> {
    v["ticks"].as_array().unwrap().iter().map(|t| t.as_u64().unwrap()).collect()
}

const TOPICS: [&str; 5] =
    ["/scraper/alarms", "/scraper/events", "/scraper/samples", "/scraper/status", "/scraper/truth"];

#[test]
fn a_client_gets_the_advertisements_and_every_tick_at_1_khz() {
    let mut node = NodeProc::start(&unique_instance("fox-all"), &["--rt", "off"]);
    let _bus = node.bus();
    // A deep backlog: a client the loaded machine does not schedule for a while loses nothing.
    let gw = FoxGateway::start(&node.instance, &["--backlog", "8192"]);
    let v = gw.client("watch", &["--seconds", "2"]);
    assert_eq!(v["subprotocol"], "foxglove.sdk.v1");
    let topics: Vec<&str> = v["topics"].as_array().unwrap().iter().map(|t| t.as_str().unwrap()).collect();
    assert_eq!(topics, TOPICS);
    assert_eq!(v["server_info"]["decimate"], "1");
    assert_eq!(v["server_info"]["instance"], node.instance.as_str());
    let sample_fields = v["fields"]["/scraper/samples"].as_array().unwrap();
    for f in ["tick", "v_n_m_s", "m_gn_nm", "m_gp_nm", "i0_a"] {
        assert!(sample_fields.iter().any(|x| x == f), "{f} in the samples schema: {sample_fields:?}");
    }
    let ticks = ticks_of(&v);
    // Two seconds at 1 kHz, and not one tick missing between the first and the last.
    assert!(ticks.len() >= 1000, "{} samples in 2 s", ticks.len());
    for (i, t) in ticks.iter().enumerate() {
        assert_eq!(*t, ticks[0] + i as u64, "sample {i}: a tick missing");
    }
    assert_eq!(v["log_time_is_sim_time"], true);
    assert!(v["time_messages"].as_u64().unwrap() > 0, "the server broadcasts the sim time");
}

#[test]
fn decimate_forwards_one_tick_in_n() {
    let mut node = NodeProc::start(&unique_instance("fox-dec"), &["--rt", "off"]);
    let _bus = node.bus();
    let gw = FoxGateway::start(&node.instance, &["--decimate", "10"]);
    let v = gw.client("watch", &["--seconds", "2"]);
    assert_eq!(v["server_info"]["decimate"], "10");
    let ticks = ticks_of(&v);
    assert!(ticks.len() >= 100, "{} samples in 2 s at 100 Hz", ticks.len());
    for (i, t) in ticks.iter().enumerate() {
        assert_eq!(*t, ticks[0] + 10 * i as u64, "sample {i}: not every tenth tick");
        assert_eq!(t % 10, 0);
    }
    // Status is decimated alike.
    let s = gw.client("watch", &["--seconds", "1", "--topic", "/scraper/status"]);
    assert!(ticks_of(&s).windows(2).all(|w| w[1] == w[0] + 10), "status one in ten");
}

#[test]
fn a_client_that_stops_reading_is_dropped_and_the_node_publishes_every_tick() {
    let mut node = NodeProc::start(&unique_instance("fox-slow"), &["--rt", "off"]);
    let (bus, samples) = subscribe_when_up(&mut node, 8192);
    let gw = FoxGateway::start(&node.instance, &["--stall-timeout", "2s"]);
    let ticks = bus.ticks().unwrap();
    let stalled = gw.client_cmd("stall", &[]).stdout(std::process::Stdio::piped()).spawn().unwrap();
    // Every sample the node publishes while the client stalls, read beside it on the bus.
    let mut seen = Vec::new();
    let mut stalled = Some(stalled);
    let t0 = Instant::now();
    let out = loop {
        let _ = ticks.wait(Duration::from_millis(50));
        samples.drain_into(&mut seen).unwrap();
        if let Some(status) = stalled.as_mut().unwrap().try_wait().unwrap() {
            let o = stalled.take().unwrap().wait_with_output().unwrap();
            assert!(status.success(), "the stalled client failed: {}", gw.process.stderr());
            break String::from_utf8_lossy(&o.stdout).into_owned();
        }
        assert!(t0.elapsed() < PATIENCE, "the stalled client was never dropped");
    };
    let v: serde_json::Value = serde_json::from_str(out.lines().last().unwrap()).unwrap();
    assert_eq!(v["dropped"], true, "{v}");
    // The node published every tick all along (no gap in what its own subscriber got).
    assert!(seen.len() > 1000, "{} samples while the client stalled", seen.len());
    assert_every_tick(&seen, seen[0].tick, 1_000_000);
    // The gateway goes on serving.
    let after = gw.client("watch", &["--seconds", "0.5"]);
    assert!(!ticks_of(&after).is_empty());
}

fn gateway_bin(args: &[&str]) -> std::process::Output {
    bin().args(["gateway", "foxglove"]).args(args).output().unwrap()
}

fn one_line_error(o: &std::process::Output) -> String {
    let e = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(e.trim_end().lines().count(), 1, "one line: {e}");
    e
}

#[test]
fn bad_options_exit_2_in_one_line_and_no_node_exits_3() {
    let instance = unique_instance("fox-none");
    for (args, says) in [
        (&["--listen", "0.0.0.0:0"][..], "--allow-remote"),
        (&["--listen", "127.0.0.1"], "needs a port"),
        (&["--listen", "host.example:1"], "IP address"),
        (&["--decimate", "0"], "--decimate"),
        (&["--backlog", "0"], "--backlog"),
        (&["--stall-timeout", "soon"], "--stall-timeout"),
        (&["--stall-timeout", "0s"], "--stall-timeout"),
    ] {
        let mut a = vec!["--instance", instance.as_str()];
        a.extend_from_slice(args);
        let o = gateway_bin(&a);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
        assert!(one_line_error(&o).contains(says), "{args:?}");
    }
    // Valid options, no node: exit 3, and nothing left listening.
    let o = gateway_bin(&["--instance", &instance, "--listen", "127.0.0.1:0"]);
    assert_eq!(o.status.code(), Some(3), "{}", String::from_utf8_lossy(&o.stderr));
    one_line_error(&o);
}
