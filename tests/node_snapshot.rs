//! End-to-end tests of snapshots: one taken at tick T from a running node (`HMI_SNAPSHOT`),
//! continued with `run --from-snapshot` and with `batch --from-snapshot`, gives exactly the
//! samples (and dataset rows) of the run that never stopped; snapshots while paused, unwritable
//! paths and options that do not fit a snapshot.

use crate::node_support;

use bus::wire::*;
use node_support::*;
use sim_core::snapshot::Snapshot;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

const TICK_NS: u64 = 1_000_000;
const ANSWER: Duration = Duration::from_secs(30);

fn temp(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("scraper-node-snapshot-{name}-{}", std::process::id()))
}

/// `scraper-sim run <args> --wait-subscribers 1`: every sample, and the exit report.
fn run_all(tag: &str, args: &[&str]) -> (Vec<Sample>, String) {
    let instance = unique_instance(tag);
    let mut all = vec!["--rt", "off", "--wait-subscribers", "1"];
    all.extend_from_slice(args);
    let mut node = NodeProc::start(&instance, &all);
    let (bus, sub) = subscribe_when_up(&mut node, 8192);
    let ticks = bus.ticks().unwrap();
    let got = node.samples_until_exit(std::slice::from_ref(&sub), &ticks).remove(0);
    let done = node.finish();
    assert!(done.status.success(), "{args:?}: {}", done.stderr);
    (got, done.stdout)
}

fn bits(s: &Sample) -> [u64; 6] {
    s.channels().map(f64::to_bits)
}

fn assert_same(a: &[Sample], b: &[Sample]) {
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(b) {
        assert_eq!(x.tick, y.tick);
        assert_eq!(bits(x), bits(y), "tick {} differs", x.tick);
    }
}

fn csv_rows(dir: &Path, name: &str) -> Vec<String> {
    let text = std::fs::read_to_string(dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
    text.lines().skip(1).map(str::to_owned).collect()
}

#[test]
fn a_snapshot_of_a_running_node_continues_bit_identically() {
    let snap = temp("live.snap");
    let rec = temp("continued.rec");
    let common = ["--duration", "3s", "--scenario", "S7", "--fault", "U6@1.5s", "--seed", "7"];

    // A: realtime; an operator takes a snapshot about a second in.
    let instance = unique_instance("snap-live");
    let mut args = vec!["--rt", "off", "--wait-subscribers", "1"];
    args.extend_from_slice(&common);
    let mut node = NodeProc::start(&instance, &args);
    let (bus, sub) = subscribe_when_up(&mut node, 8192);
    let ticks = bus.ticks().unwrap();
    let mut hmi = bus.hmi().unwrap();
    let status = bus.status(16).unwrap();
    let t0 = Instant::now();
    while status.latest().unwrap().is_none_or(|s| s.health.ticks < 1000) {
        assert!(t0.elapsed() < PATIENCE);
        std::thread::sleep(Duration::from_millis(5));
    }
    let reply = hmi.request(HmiRequest::try_snapshot(snap.to_str().unwrap()).unwrap(), ANSWER).unwrap();
    assert_eq!(reply.accepted, 1, "{}", reply.reason_text());
    let t = reply.tick;
    assert!((1000..2900).contains(&t), "snapshot at tick {t}");
    // The reply comes once the file is written.
    let s = Snapshot::from_bytes(&std::fs::read(&snap).unwrap()).unwrap();
    assert_eq!((s.state.tick, s.seed), (t, 7));
    let a = node.samples_until_exit(std::slice::from_ref(&sub), &ticks).remove(0);
    let done = node.finish();
    assert!(done.status.success(), "{}", done.stderr);
    assert!(done.stdout.contains("snapshots written 1"), "{}", done.stdout);
    assert_eq!(a.len(), 3000);
    assert_every_tick(&a, 0, TICK_NS);

    // B: continued from the snapshot, as fast as possible, recorded.
    let rest = format!("{}ms", 3000 - t);
    let (b, report) = run_all(
        "snap-continued",
        &[
            "--from-snapshot",
            snap.to_str().unwrap(),
            "--time",
            "afap",
            "--duration",
            &rest,
            "--scenario",
            "S7",
            "--record",
            rec.to_str().unwrap(),
            "--record-samples",
        ],
    );
    assert!(report.contains(&format!("{} ticks", 3000 - t)), "{report}");
    assert_every_tick(&b, t, TICK_NS);
    assert_same(&b, &a[t as usize..]);

    // C: the uninterrupted afap run of the same commands.
    let mut args = vec!["--time", "afap"];
    args.extend_from_slice(&common);
    let (c, _) = run_all("snap-whole", &args);
    assert_same(&b, &c[t as usize..]);
    assert!(c.last().unwrap().v_n_m_s > 0.1, "the conveyor ran: {:?}", c.last());

    // The continued run's recording embeds the snapshot and replays bit-identically.
    let o = bin().arg("replay").arg(&rec).arg("--verify").output().unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(0), "{out}{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.contains(&format!("{} recorded samples compared", 3000 - t)), "{out}");

    // batch --from-snapshot continues the dataset: its rows are the uninterrupted batch's from T.
    let whole = temp("batch-whole");
    let cont = temp("batch-cont");
    let batch = |args: &[&str]| {
        let o = bin().arg("batch").args(args).output().unwrap();
        assert!(o.status.success(), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
    };
    batch(&[
        "--scenarios",
        "S7",
        "--faults",
        "U6@1.5s",
        "--seeds",
        "7",
        "--duration",
        "3s",
        "--out",
        whole.to_str().unwrap(),
    ]);
    batch(&[
        "--from-snapshot",
        snap.to_str().unwrap(),
        "--scenarios",
        "S7",
        "--faults",
        "U0",
        "--duration",
        &rest,
        "--out",
        cont.to_str().unwrap(),
    ]);
    let w = csv_rows(&whole, "S7_U6_seed7.csv");
    let k = csv_rows(&cont, "S7_U0_seed7.csv");
    assert_eq!(w.len(), 3000);
    assert_eq!(k.len() as u64, 3000 - t);
    assert_eq!(k[..], w[t as usize..], "batch rows from the snapshot on");

    // What does not fit a snapshot is refused.
    let refused = |args: &[&str], why: &str| {
        let o = bin().args(args).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(why), "{args:?}: {err}");
    };
    let p = snap.to_str().unwrap();
    let inst = unique_instance("snap-refused");
    refused(
        &["run", "--instance", &inst, "--from-snapshot", p, "--seed", "8"],
        "the snapshot carries seed 7",
    );
    refused(&["run", "--instance", &inst, "--from-snapshot", p, "--tick-us", "500"], "snapshot's params");
    refused(&["batch", "--from-snapshot", p, "--seeds", "1..2", "--out", cont.to_str().unwrap()], "seed 1");
    for d in [&whole, &cont] {
        let _ = std::fs::remove_dir_all(d);
    }
    let _ = std::fs::remove_file(&snap);
    let _ = std::fs::remove_file(&rec);
}

#[test]
fn snapshots_while_paused_and_unwritable_paths() {
    let snap = temp("paused.snap");
    let instance = unique_instance("snap-paused");
    let mut node =
        NodeProc::start(&instance, &["--time", "paused", "--rt", "off", "--scenario", "S1", "--seed", "4"]);
    let bus = node.bus();
    let mut hmi = bus.hmi().unwrap();
    let events = bus.events(64).unwrap();
    let r = hmi.request(HmiRequest::step(700), ANSWER).unwrap();
    assert_eq!(r.accepted, 1);
    let status = bus.status(16).unwrap();
    let t0 = Instant::now();
    while status.latest().unwrap().is_none_or(|s| s.health.ticks < 700) {
        assert!(t0.elapsed() < PATIENCE);
        std::thread::sleep(Duration::from_millis(5));
    }
    // Idle: the boundary is the next tick, 700.
    let reply = hmi.request(HmiRequest::try_snapshot(snap.to_str().unwrap()).unwrap(), ANSWER).unwrap();
    assert_eq!((reply.accepted, reply.tick), (1, 700), "{}", reply.reason_text());
    let bad = hmi.request(HmiRequest::try_snapshot("/nonexistent-dir/sub/x.snap").unwrap(), ANSWER).unwrap();
    assert_eq!((bad.accepted, bad.reason_code), (0, REASON_IO));
    assert!(
        bad.reason_text().contains("cannot write the snapshot /nonexistent-dir/sub/x.snap"),
        "{}",
        bad.reason_text()
    );
    let empty = hmi.request(HmiRequest::snapshot(""), ANSWER).unwrap();
    assert_eq!((empty.accepted, empty.reason_code), (0, REASON_INVALID));
    let mut ev = Vec::new();
    events.drain_into(&mut ev).unwrap();
    let snaps: Vec<(u64, u8)> =
        ev.iter().filter(|e| e.kind == EVENT_SNAPSHOT).map(|e| (e.tick, e.accepted)).collect();
    assert_eq!(snaps, vec![(700, 1), (700, 0)]);
    node.interrupt();
    assert!(node.finish().status.success());

    // Continued for 300 ms: the samples of an uninterrupted 1 s run from tick 700 on.
    let (cont, _) = run_all(
        "snap-paused-cont",
        &[
            "--from-snapshot",
            snap.to_str().unwrap(),
            "--time",
            "afap",
            "--duration",
            "300ms",
            "--scenario",
            "S1",
        ],
    );
    let (whole, _) = run_all(
        "snap-paused-whole",
        &["--time", "afap", "--duration", "1s", "--scenario", "S1", "--seed", "4"],
    );
    assert_every_tick(&cont, 700, TICK_NS);
    assert_same(&cont, &whole[700..]);
    let _ = std::fs::remove_file(&snap);
}
