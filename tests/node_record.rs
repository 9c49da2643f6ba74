//! End-to-end tests of `scraper-sim run --record`: a live realtime run driven by operator
//! requests (start, load, faults, e-stop, reset) replays bit-identically with `replay
//! --verify`; a SIGKILL mid-recording leaves a readable prefix that replays, and the instance
//! restarts without cleanup; the loop thread allocates nothing for the recording.

use crate::loop_alloc;
use crate::node_support;

use bus::node::{self, NodeOptions, TimeMode};
use bus::recorder::RecordOptions;
use bus::rt::RtRequest;
use bus::wire::*;
use loop_alloc::{edge, loop_allocations, open_when_up};
use node_support::*;
use sim_core::command::{Command, ControlMode};
use sim_core::recording::{self, Record};
use sim_core::{FaultKind, Params};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

const ANSWER: Duration = Duration::from_secs(30);

fn temp(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("scraper-node-record-{name}-{}.rec", std::process::id()))
}

fn replay(path: &Path, extra: &[&str]) -> (Option<i32>, String, String) {
    let o = bin().arg("replay").arg(path).args(extra).output().unwrap();
    (o.status.code(), String::from_utf8_lossy(&o.stdout).into(), String::from_utf8_lossy(&o.stderr).into())
}

fn wait_ticks(status: &bus::client::Subscription<Status>, ticks: u64) {
    let t0 = Instant::now();
    loop {
        if status.latest().unwrap().is_some_and(|s| s.health.ticks >= ticks) {
            return;
        }
        assert!(t0.elapsed() < PATIENCE, "no status at tick {ticks}");
        std::thread::sleep(Duration::from_millis(5));
    }
}

#[test]
fn a_live_run_with_operator_faults_replays_bit_identically() {
    let path = temp("live");
    let instance = unique_instance("record");
    let mut node = NodeProc::start(
        &instance,
        &[
            "--rt",
            "off",
            "--duration",
            "4s",
            "--seed",
            "5",
            "--record",
            path.to_str().unwrap(),
            "--record-samples",
        ],
    );
    let bus = node.bus();
    let status = bus.status(16).unwrap();
    let mut hmi = bus.hmi().unwrap();
    let mut ask = |r: HmiRequest| hmi.request(r, ANSWER).unwrap();
    wait_ticks(&status, 50);
    let start = ask(HmiRequest::start());
    assert_eq!(start.accepted, 1, "{}", start.reason_text());
    wait_ticks(&status, start.tick + 600);
    assert_eq!(ask(HmiRequest::set_load(0.8, 300_000_000)).accepted, 1);
    let dust = ask(HmiRequest::inject_fault(FaultKind::LowerGutterDust, None, 100_000_000, 0));
    assert_eq!(dust.accepted, 1, "{}", dust.reason_text());
    let vn = ask(HmiRequest::inject_fault(FaultKind::VnTransducer, None, 0, 400_000_000));
    assert_eq!(vn.accepted, 1, "{}", vn.reason_text());
    wait_ticks(&status, vn.tick + 500);
    assert_eq!(ask(HmiRequest::clear_fault(Some(FaultKind::LowerGutterDust))).accepted, 1);
    let estop = ask(HmiRequest::estop());
    assert_eq!(estop.accepted, 1);
    wait_ticks(&status, estop.tick + 200);
    // Refused or not, every request that reached the model is an input of the recording.
    let _ = ask(HmiRequest::reset());
    let _ = ask(HmiRequest::start());
    let done = node.finish();
    assert!(done.status.success(), "{}", done.stderr);
    assert!(done.stdout.contains("complete"), "{}", done.stdout);

    let (code, out, err) = replay(&path, &["--verify"]);
    assert_eq!(code, Some(0), "{out}{err}");
    assert!(out.contains("4000 recorded samples compared") && out.contains("bit-identical"), "{out}");
    assert!(err.is_empty(), "{err}");

    let rec = recording::decode(&std::fs::read(&path).unwrap()).unwrap();
    assert!(rec.is_complete());
    let h = &rec.header;
    assert_eq!((h.seed, h.start_tick, h.time_mode.as_str(), h.with_samples), (5, 0, "realtime", true));
    assert_eq!(h.control_mode, ControlMode::Local);
    let input_at = |tick: u64, want: fn(&Command) -> bool| {
        rec.records
            .iter()
            .any(|r| matches!(r, Record::Input { tick: t, command } if *t == tick && want(command)))
    };
    assert!(input_at(start.tick, |c| matches!(c, Command::Start { .. })));
    assert!(input_at(
        dust.tick,
        |c| matches!(c, Command::InjectFault(f) if f.kind == FaultKind::LowerGutterDust)
    ));
    assert!(input_at(estop.tick, |c| matches!(c, Command::EStop)));
    let samples = rec.records.iter().filter(|r| matches!(r, Record::Sample { .. })).count();
    assert_eq!(samples, 4000);
    assert_eq!(
        rec.records.last(),
        Some(&Record::End { last_tick: 3999, state_checksum: end_checksum(&rec) })
    );
    let _ = std::fs::remove_file(&path);
}

/// The state checksum an offline re-run of the recording reaches (what the node wrote in `End`).
fn end_checksum(rec: &recording::Recording) -> u64 {
    let mut sim = sim_core::Simulation::new(rec.header.params.clone(), rec.header.seed);
    let last = rec.last_tick().unwrap();
    let mut cmds = Vec::new();
    let mut i = 0;
    for k in 0..=last {
        cmds.clear();
        while i < rec.records.len() {
            match &rec.records[i] {
                Record::Input { tick, command } if *tick == k => cmds.push(*command),
                Record::Input { tick, .. } if *tick > k => break,
                Record::Sample { tick, .. } if *tick > k => break,
                _ => {}
            }
            i += 1;
        }
        sim.step(&sim_core::Inputs { commands: &cmds });
    }
    sim.state().checksum()
}

#[test]
fn sigkill_mid_recording_keeps_a_readable_prefix_and_the_instance_restarts() {
    let path = temp("killed");
    let instance = unique_instance("record-kill");
    let prefix = "scraper_test_recordkill_".to_owned();
    let args = ["--rt", "off", "--scenario", "S1", "--record", path.to_str().unwrap(), "--record-samples"];
    let mut a = NodeProc::start_with_prefix(&instance, &args, Some(&prefix));
    let bus = a.bus();
    let status = bus.status(16).unwrap();
    wait_ticks(&status, 1500);
    a.kill();
    drop(status);
    drop(bus);

    let rec = recording::decode(&std::fs::read(&path).unwrap()).expect("the header survives");
    assert!(!rec.is_complete(), "no End after a SIGKILL");
    assert!(rec.frames > 0);
    let (code, out, err) = replay(&path, &["--verify"]);
    assert_eq!(code, Some(0), "{out}{err}");
    if let Some(d) = &rec.damage {
        assert!(err.contains("warning") && err.contains(&d.to_string()), "{err}");
    }
    let compared: u64 = out.split(';').nth(1).unwrap().split_whitespace().next().unwrap().parse().unwrap();
    // At most the last frame (100 ms) and the writer's channel are lost.
    assert!(compared >= 1000, "only {compared} samples survived 1.5 s: {out}");
    assert!(out.contains("bit-identical"), "{out}");

    // A new node on the same instance starts without cleanup, recording to the same file.
    let mut b = NodeProc::start_with_prefix(
        &instance,
        &["--rt", "off", "--duration", "300ms", "--record", path.to_str().unwrap()],
        Some(&prefix),
    );
    b.wait_announced();
    let done = b.finish();
    assert!(done.status.success(), "{}", done.stderr);
    let rec = recording::decode(&std::fs::read(&path).unwrap()).unwrap();
    assert!(rec.is_complete() && !rec.header.with_samples);
    let _ = std::fs::remove_file(&path);
}

// --- The loop thread allocates nothing for the recording (a counting allocator watches it) ---

/// A lockstep controller in a thread: answers every sample with the next tick's command and
/// sends operator requests now and then, and publishes a detector's verdict on every sample
/// (which the node records). Returns the samples it saw.
fn lockstep_peer(instance: String, done: Arc<AtomicBool>) -> usize {
    let (bus, samples) = open_when_up(&instance);
    let ctl = bus.controller().unwrap();
    // The node creates `alarms` as it starts recording: opening it at the same moment may fail
    // once (the service is being created); try again.
    let detector = loop {
        match bus.alarm_publisher() {
            Ok(p) => break p,
            Err(_) => std::thread::sleep(Duration::from_millis(5)),
        }
    };
    let mut hmi = bus.hmi().unwrap();
    let _ = ctl.send(ControlCommand::all(FOR_NEXT_TICK, 1, true));
    let mut n = 0;
    while !done.load(Ordering::Relaxed) {
        match samples.try_recv().unwrap() {
            Some(s) => {
                n += 1;
                let verdict = bus::wire::Alarm {
                    tick: s.tick,
                    alarm: u8::from(s.tick % 3 == 0),
                    fault_code: 2,
                    score: s.tick as f64,
                    ..Default::default()
                };
                detector.send(verdict).unwrap();
                let _ = ctl.send(ControlCommand::all(s.tick + 1, s.tick + 2, s.tick >= 100));
                if s.tick % 500 == 0 {
                    let _ = hmi.request(HmiRequest::set_load(0.5, 1_000_000), Duration::from_millis(200));
                }
            }
            None => std::thread::sleep(Duration::from_micros(20)),
        }
    }
    n
}

#[test]
fn recording_in_lockstep_allocates_nothing_on_the_loop_thread() {
    let path = temp("alloc");
    let instance = format!("t-rec-alloc-{}", std::process::id());
    let mut opts = NodeOptions::new(&instance);
    opts.time = TimeMode::Lockstep;
    opts.control = ControlMode::Remote;
    opts.lockstep_timeout_ns = 30_000_000_000;
    opts.ticks = Some(3000);
    opts.rt = RtRequest::NONE;
    opts.quiet = true;
    opts.wait_subscribers = 1;
    opts.on_loop_edge = Some(edge);
    opts.record = Some(RecordOptions::new(&path, true));

    let done = Arc::new(AtomicBool::new(false));
    let peer = {
        let (instance, done) = (instance.clone(), done.clone());
        std::thread::spawn(move || lockstep_peer(instance, done))
    };
    let report = node::run(Params::joy_bls(), &opts, |_| {}).unwrap();
    done.store(true, Ordering::Relaxed);
    let received = peer.join().unwrap();

    let n = loop_allocations();
    // iceoryx2's own, as in bus/tests/loop_allocations.rs: a reference count per loan (sample,
    // truth, status, each event, each reply), about four per request, a few when ports
    // connect; statuses republished while waiting count like the per-tick ones.
    let iceoryx2 =
        4 * report.counters.ticks + report.counters.events + 4 * report.counters.hmi_requests + 256;
    eprintln!(
        "loop thread: {n} allocations in {} ticks ({} events, {} requests; bound {iceoryx2}); the peer saw {received} samples",
        report.counters.ticks, report.counters.events, report.counters.hmi_requests
    );
    assert_eq!(report.counters.ticks, 3000);
    assert_eq!(report.counters.lockstep_timeouts, 0);
    assert!(n <= iceoryx2, "{n} allocations on the loop thread, more than iceoryx2's {iceoryx2}");
    let summary = report.recording.expect("a recording");
    assert!(summary.complete && summary.dropped == 0 && summary.error.is_none(), "{summary:?}");
    let (code, out, err) = replay(&path, &["--verify"]);
    assert_eq!(code, Some(0), "{out}{err}");
    assert!(out.contains("3000 recorded samples compared"), "{out}");
    assert!(out.contains("3000 detector verdicts recorded (1000 alarms)"), "{out}");
    let rec = recording::decode(&std::fs::read(&path).unwrap()).unwrap();
    let judged: Vec<u64> = rec
        .records
        .iter()
        .filter_map(|r| if let Record::Alarm { tick, .. } = r { Some(*tick) } else { None })
        .collect();
    assert_eq!(judged, (0..3000).collect::<Vec<u64>>(), "every tick's verdict, in order");
    assert!(matches!(rec.records.last(), Some(Record::End { .. })));
    let _ = std::fs::remove_file(&path);
}
