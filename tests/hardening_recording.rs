//! The node killed with SIGKILL mid-recording: the recording stays readable up to its last
//! complete frame and `replay` says what was lost; a new node on the same instance starts with
//! no manual cleanup, and its own recording is whole.

use crate::node_support;

use node_support::*;
use std::path::{Path, PathBuf};
use std::process::Output;
use std::time::{Duration, Instant};

/// Each test its own iceoryx2 prefix: the next node counts the dead nodes it cleans.
const PREFIX: &str = "hrec_kill_";
const PREFIX_NOEND: &str = "hrec_noend_";

fn temp(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("scraper-hardening-{name}-{}.rec", std::process::id()))
}

fn replay(path: &Path, extra: &[&str]) -> Output {
    bin().arg("replay").arg(path).args(extra).output().unwrap()
}

/// Waits until the node has stepped `ticks` ticks (by its statuses).
fn wait_ticks(bus: &bus::client::Bus, ticks: u64) {
    let status = bus.status(16).unwrap();
    let t0 = Instant::now();
    loop {
        if let Some(s) = status.latest().unwrap()
            && s.tick >= ticks
        {
            return;
        }
        assert!(t0.elapsed() < PATIENCE, "the node did not reach tick {ticks}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Starts a node recording S4 with its samples, lets it step 2000 ticks and SIGKILLs it. The
/// client `Bus` it returns stays open; nothing lists the nodes meanwhile (a client that did would
/// clean the dead node's resources itself).
fn record_and_kill(prefix: &str, instance: &str, file: &Path) -> bus::client::Bus {
    let _ = std::fs::remove_file(file);
    // S4 gives the recording inputs (a start, a load ramp) besides the samples.
    let mut node = NodeProc::start_with_prefix(
        instance,
        &["--rt", "off", "--scenario", "S4", "--record", file.to_str().unwrap(), "--record-samples"],
        Some(prefix),
    );
    let bus = node.bus();
    wait_ticks(&bus, 2000);
    let size_before = std::fs::metadata(file).map(|m| m.len()).unwrap_or(0);
    node.kill();
    let size = std::fs::metadata(file).expect("the recording exists").len();
    assert!(size > 0 && size >= size_before, "{size} bytes (had {size_before} before the kill)");
    bus
}

#[test]
fn a_node_killed_mid_recording_leaves_a_readable_recording() {
    let instance = unique_instance("reckill");
    let killed = temp("killed");
    let after = temp("after");
    let bus = record_and_kill(PREFIX, &instance, &killed);
    let size = std::fs::metadata(&killed).unwrap().len();

    // Readable: replay verifies the intact prefix and names any damage with its offset; it exits
    // 0 only when no frame was lost, 2 when one was.
    let o = replay(&killed, &["--verify", "--json"]);
    let (out, err) = (String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    assert!(!err.contains("panicked"), "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}"));
    eprintln!("after SIGKILL at tick ≥ 2000: {size} bytes; replay: {v}; {err}");
    assert_eq!(v["identical"], true, "{v}");
    let compared = v["samples_compared"].as_u64().unwrap();
    // Up to the last complete frame: the writer flushes a frame at least every few hundred ms.
    assert!(compared >= 1000, "only {compared} samples survived: {v}");
    let want = if v["damage"].is_null() { 0 } else { 2 };
    assert_eq!(o.status.code(), Some(want), "{err}");
    match v["damage"].as_str() {
        Some(d) => {
            assert!(d.contains("truncated") && d.contains("offset"), "{d}");
            assert!(err.contains("truncated") && err.contains("offset"), "{err}");
        }
        // The kill fell between two frames: nothing is damaged, only the end is missing.
        None => assert!(err.is_empty() || !err.contains("corrupted"), "{err}"),
    }
    // The plain replay (no JSON) says the same on stderr.
    let o = replay(&killed, &[]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));

    // A new node on the same instance, same prefix: no manual cleanup.
    let _ = std::fs::remove_file(&after);
    let mut next = NodeProc::start_with_prefix(
        &instance,
        &["--rt", "off", "--record", after.to_str().unwrap(), "--record-samples"],
        Some(PREFIX),
    );
    next.wait_announced();
    assert!(next.stderr().contains("cleaned the stale resources of 1 dead node(s)"), "{}", next.stderr());
    drop(bus);
    let bus = next.bus();
    wait_ticks(&bus, 500);
    drop(bus);
    next.interrupt();
    let done = next.finish();
    assert!(done.status.success(), "{}", done.stderr);
    let o = replay(&after, &["--verify", "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(v["damage"].is_null(), "a clean stop leaves a whole recording: {v}");
    assert_eq!(v["identical"], true, "{v}");
    let _ = std::fs::remove_file(&killed);
    let _ = std::fs::remove_file(&after);
}

/// Whole frames but no end record: the run did not end cleanly, and replay should say so (it
/// says nothing when the kill fell between two frames, which is the usual case).
#[test]
fn a_recording_cut_between_frames_says_it_is_incomplete() {
    let instance = unique_instance("recend");
    let killed = temp("noend");
    // Dropped at the end, its node cleans the dead one.
    let _bus = record_and_kill(PREFIX_NOEND, &instance, &killed);
    let o = replay(&killed, &[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(!err.trim().is_empty(), "replay does not say that the recording is incomplete");
    let _ = std::fs::remove_file(&killed);
}
