//! End-to-end tests of the Python controller (`examples/python/controller.py`, on the official
//! iceoryx2 package in `.venv`, made by `scripts/setup-python.sh`): its ctypes mirrors match the
//! Rust layouts; it starts the conveyor in remote control and holds it at speed; killing it
//! trips every drive by the watchdog within the watchdog time + 1 tick; in lockstep it is
//! deterministic and decides exactly as the Rust reference controller does.

use crate::controller_support;
use crate::node_support;

use bus::wire::Sample;
use controller_support::*;
use node_support::*;
use std::path::PathBuf;
use std::process::Command;
use std::time::SystemTime;

const WATCHDOG_NS: u64 = 100_000_000;

fn target_dir() -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR").map(PathBuf::from).unwrap_or_else(|| repo().join("target"))
}

fn mtime(p: &std::path::Path) -> Option<SystemTime> {
    std::fs::metadata(p).and_then(|m| m.modified()).ok()
}

/// `target/wire-layout.json`, written by the bus crate's layout test; rewritten here (by that
/// test, through cargo) when missing or older than the wire types.
fn wire_layout_json() -> PathBuf {
    let json = target_dir().join("wire-layout.json");
    let sources = ["bus/src/wire.rs", "bus/src/wire/layout_tests.rs"].map(|s| mtime(&repo().join(s)));
    let fresh = mtime(&json).is_some_and(|j| sources.iter().all(|s| s.is_none_or(|s| s <= j)));
    if !fresh {
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        let o = Command::new(cargo)
            .current_dir(repo())
            .args([
                "test",
                "--release",
                "-p",
                "bus",
                "--lib",
                "--",
                "wire::layout_tests::writes_wire_layout_json",
            ])
            .output()
            .expect("run cargo");
        assert!(o.status.success(), "the layout test failed: {}", String::from_utf8_lossy(&o.stderr));
    }
    assert!(json.exists(), "{} was not written", json.display());
    json
}

#[test]
fn the_ctypes_mirrors_match_the_rust_layouts() {
    let py = venv_python();
    let json = wire_layout_json();
    let o =
        Command::new(&py).arg(repo().join("examples/python/check_layout.py")).arg(&json).output().unwrap();
    let (out, err) = (String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    assert!(o.status.success(), "check_layout.py: {out}{err}");
    assert!(out.contains("13 types and"), "{out}");

    // And it does notice a mismatch: a copy with Status one field off.
    let text = std::fs::read_to_string(&json).unwrap();
    let bad = text.replacen(
        "\"name\": \"rejected_commands\", \"type\": \"u64\", \"offset\": 88",
        "\"name\": \"rejected_commands\", \"type\": \"u64\", \"offset\": 96",
        1,
    );
    assert_ne!(bad, text, "the layout file changed its form: adapt this test");
    let path = std::env::temp_dir().join(format!("wire-layout-bad-{}.json", std::process::id()));
    std::fs::write(&path, bad).unwrap();
    let o =
        Command::new(&py).arg(repo().join("examples/python/check_layout.py")).arg(&path).output().unwrap();
    let _ = std::fs::remove_file(&path);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("Status.rejected_commands"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
fn the_python_controller_starts_holds_at_speed_and_a_kill_trips_by_the_watchdog() {
    venv_python();
    let instance = unique_instance("py-hold");
    let mut node = NodeProc::start(&instance, &["--control", "remote", "--rt", "off", "--watchdog", "100ms"]);
    let bus = node.bus();
    let mut watch = Watch::new(&bus);
    let mut ctl = CtlProc::python(&instance, &[]);
    let held = start_and_hold(&mut node, &mut ctl, &mut watch, 3.0);
    let actions = ctl.actions();
    let tick_of = |name: &str| {
        actions
            .iter()
            .find(|a| a["action"] == name)
            .and_then(|a| a["tick"].as_u64())
            .unwrap_or_else(|| panic!("no {name}: {actions:?}"))
    };
    let (aux, mains) = (tick_of("close_aux"), tick_of("close_mains"));
    assert!(mains >= aux + 500, "main drives {} ticks after the auxiliary one", mains - aux);
    let rejected = watch.last().rejected_commands;

    let k = kill_and_trip(&mut node, &mut ctl, &mut watch, WATCHDOG_NS);
    eprintln!(
        "controller.py: time to Running {:.3} s (start at tick {}, main drives at {mains}, Running at {}), v_n {:.3} m/s, \
         {rejected} late commands rejected; after SIGKILL: last heartbeat tick {}, trip tick {} ({} ms sim, watchdog 100ms), {:.1} ms wall",
        (held.running_tick - held.start_tick) as f64 * 1e-3,
        held.start_tick,
        held.running_tick,
        held.v_n_m_s,
        k.last_heartbeat_tick,
        k.trip_tick,
        k.trip_tick - k.last_heartbeat_tick,
        k.wall_to_trip_ns as f64 / 1e6
    );
    node.interrupt();
    assert!(node.finish().status.success());
}

#[test]
fn the_python_controller_exits_3_without_a_node() {
    let py = venv_python();
    let instance = unique_instance("py-none");
    let o = Command::new(py)
        .arg(repo().join("examples/python/controller.py"))
        .args(["--instance", &instance])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(3), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no simulator"));
}

/// A lockstep run on S1 with the given controller: every sample and its actions.
fn lockstep_run(python: bool) -> (Vec<Sample>, Vec<serde_json::Value>) {
    lockstep_s1("py-lockstep", "7", "4s", |instance| {
        if python { CtlProc::python(instance, &[]) } else { CtlProc::rust(instance, &[]) }
    })
}

#[test]
fn python_lockstep_runs_are_bit_identical_and_decide_as_the_rust_controller() {
    venv_python();
    let (a, acts_a) = lockstep_run(true);
    let (b, acts_b) = lockstep_run(true);
    let (r, acts_r) = lockstep_run(false);
    for s in [&a, &b, &r] {
        assert_eq!(s.len(), 4000);
        assert_every_tick(s, 0, DT_NS);
    }
    let bits = |s: &Sample| (s.tick, s.channels().map(f64::to_bits));
    for ((x, y), z) in a.iter().zip(&b).zip(&r) {
        assert_eq!(bits(x), bits(y), "Python run to Python run: tick {} differs", x.tick);
        assert_eq!(bits(x), bits(z), "Python to Rust: tick {} differs", x.tick);
    }
    assert_eq!(acts_a, acts_b);
    let sequence = |acts: &[serde_json::Value]| -> Vec<(u64, String)> {
        acts.iter().map(|v| (v["tick"].as_u64().unwrap(), v["action"].as_str().unwrap().to_owned())).collect()
    };
    assert_eq!(sequence(&acts_a), sequence(&acts_r), "the Python and the Rust controller acted differently");
}
