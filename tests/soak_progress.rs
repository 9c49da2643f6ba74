//! `scraper-sim soak` off a terminal: a 20 s soak prints its progress lines (JSON lines with
//! `--json`) and passes; a soak ended by SIGINT (Ctrl-C) still writes its report, with the
//! verdict for the part that ran and "cut short".

use crate::node_support;
use crate::soak_support;

use node_support::PATIENCE;
use soak_support::Scratch;
use std::time::{Duration, Instant};

#[test]
fn a_soak_off_a_terminal_prints_its_progress_lines() {
    let s = Scratch::new("progress");
    let mut soak =
        s.soak(&["--duration", "20s", "--fault-rate", "4/min", "--progress-every", "2s", "--json"]);
    let status = soak.wait_exit();
    let err = soak.stderr();
    assert!(status.success(), "soak failed: {status}\n{err}\n{}", soak.stdout());
    let lines: Vec<serde_json::Value> =
        err.lines().filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok()).collect();
    let running: Vec<&serde_json::Value> = lines.iter().filter(|l| l["state"] == "running").collect();
    // A line every 2 s of the 20 s (some may fall together when a check holds the supervisor).
    assert!(running.len() >= 5, "{} progress lines:\n{err}", running.len());
    for l in &running {
        for key in ["elapsed_s", "left_s", "samples_received", "samples_lost", "faults_injected", "trips"] {
            assert!(l[key].is_number(), "{key} missing in {l}");
        }
    }
    let elapsed: Vec<f64> = running.iter().map(|l| l["elapsed_s"].as_f64().unwrap()).collect();
    assert!(elapsed.windows(2).all(|w| w[0] < w[1]), "{elapsed:?}");
    assert!(running.last().unwrap()["samples_received"].as_u64().unwrap() > 0);
    let last = lines.last().expect("a last line");
    assert_eq!(last["state"], "done", "{err}");
    let r = s.report_json();
    assert_eq!(r["verdict"], "PASS");
    // The bare loop ran beside the node, snapshot by snapshot.
    assert!(r["baseline"]["ticks"].as_u64().unwrap() > 0, "{}", r["baseline"]);
    let health = r["health"].as_array().unwrap();
    assert!(health.len() >= 15, "{} snapshots", health.len());
    // From its first wake-up on (the snapshot at 0 s may come before it).
    let after_start = health.iter().filter(|h| h["t_s"].as_f64().unwrap() >= 1.0);
    assert!(after_start.clone().count() > 0 && after_start.clone().all(|h| h["bare"]["ticks"].is_number()));
    assert_eq!(r["health_every_s"], 1.0);
}

#[test]
fn a_soak_cut_short_by_ctrl_c_writes_its_report() {
    let s = Scratch::new("ctrlc");
    let mut soak = s.soak(&["--duration", "60s", "--fault-rate", "0", "--progress-every", "1s"]);
    // Once the soak is under way (its first progress line), Ctrl-C to the soak process only.
    let t0 = Instant::now();
    while !soak.stderr().contains("soak running:") {
        assert!(soak.running(), "soak exited early: {}", soak.stderr());
        assert!(t0.elapsed() < PATIENCE, "no progress line: {}", soak.stderr());
        std::thread::sleep(Duration::from_millis(50));
    }
    soak.signal("-INT");
    let status = soak.wait_exit();
    let err = soak.stderr();
    assert!(err.contains("soak cut short:"), "{err}");
    let r = s.report_json();
    let verdict = r["verdict"].as_str().unwrap();
    // A part of a second or two is too short for the loop-timing checks to judge: they are
    // reported, and the rest passes (exit 130, as a shell reports SIGINT).
    assert!(verdict.starts_with("PASS (cut short at "), "{verdict}\n{err}");
    assert_eq!(status.code(), Some(130), "{err}\n{}", soak.stdout());
    assert!(r["cut_short_at_s"].as_f64().unwrap() < 60.0);
    assert!(r["samples_received"].as_u64().unwrap() > 0);
    assert_eq!(r["samples_received"], r["samples_expected"]);
    let md = s.report_md();
    assert!(md.contains("Cut short by Ctrl-C (SIGINT)"), "{md}");
    assert!(md.contains("e-stop check (due at 40 %) not reached"), "{md}");
    assert!(soak.stdout().contains("cut short"), "{}", soak.stdout());
}
