//! `scraper-hmi record` of a live real-time session with operator commands and faults replays
//! bit for bit with `scraper-sim replay --verify`.

use crate::node_support;

use node_support::{NodeProc, unique_instance};
use std::path::PathBuf;
use std::process::{Command, Output};
use std::time::Duration;

fn hmi_bin() -> PathBuf {
    node_support::workspace_bin("scraper-hmi")
}

fn hmi(instance: &str, args: &[&str]) -> Output {
    Command::new(hmi_bin()).args(["--instance", instance]).args(args).output().unwrap()
}

#[test]
fn a_recorded_live_session_replays_bit_identically() {
    let inst = unique_instance("hmirec");
    let mut node = NodeProc::start(&inst, &["--time", "realtime", "--rt", "off"]);
    let _bus = node.bus();
    let file = std::env::temp_dir().join(format!("{inst}.rec"));
    let recorder = Command::new(hmi_bin())
        .args(["--instance", &inst, "record"])
        .arg(&file)
        .args(["--duration", "6s"])
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(500));
    let ok = |args: &[&str]| {
        let o = hmi(&inst, args);
        assert!(o.status.success(), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
    };
    ok(&["start"]);
    std::thread::sleep(Duration::from_millis(800));
    ok(&["load", "0.8", "--ramp", "1s"]);
    ok(&["fault", "inject", "U2", "--for", "1.5s", "--ramp", "0.5s"]);
    ok(&["fault", "inject", "U6", "--in", "300ms"]);
    std::thread::sleep(Duration::from_millis(800));
    ok(&["fault", "inject", "PL", "--drives", "0"]);
    std::thread::sleep(Duration::from_millis(1300)); // the asymmetry relay trips drive 0
    ok(&["estop"]);
    ok(&["fault", "clear", "all"]);
    ok(&["reset"]);
    let out = recorder.wait_with_output().unwrap();
    assert!(out.status.success());
    let o = Command::new(env!("CARGO_BIN_EXE_scraper-sim"))
        .arg("replay")
        .arg(&file)
        .args(["--verify", "--json"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["identical"], true);
    assert!(v["samples_compared"].as_u64().unwrap() > 4000, "{v}");
    let _ = std::fs::remove_file(&file);
    node.kill();
}
