//! The MCAP export, read back by an independent reader (the Python `mcap` package in `.venv`,
//! tests/mcap_read.py): every channel has its JSON Schema, the message counts are the
//! recording's ticks and events, the values are the CSV of the same run bit for bit, and the
//! metadata names the parameter set, seed, scenario, faults and the source recording's
//! checksum. A live export (`run --record-mcap`) holds exactly what `replay --mcap` of the
//! run's recording holds; a damaged recording is refused (exit 2, one line) unless `--partial`.

use crate::controller_support;
use crate::node_support;

use controller_support::{repo, venv_python};
use node_support::{NodeProc, bin, unique_instance};
use serde_json::Value;
use sha2::{Digest, Sha256};
use sim_core::recording::{self, Header, Record};
use sim_core::{Command, ControlMode, FaultKind, FaultSpec, Inputs, Params, Simulation};
use std::path::{Path, PathBuf};
use std::process::Output;

const TOPICS: [&str; 5] =
    ["/scraper/samples", "/scraper/truth", "/scraper/status", "/scraper/events", "/scraper/alarms"];

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("scraper-mcap-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn sim(args: &[&str]) -> Output {
    bin().args(args).output().unwrap()
}

fn ok(o: &Output) -> String {
    assert!(o.status.success(), "{:?}: {}", o.status, String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// What tests/mcap_read.py says about `mcap` (compared with `csv` when given).
fn read(mcap: &Path, csv: Option<&Path>) -> Value {
    let mut cmd = std::process::Command::new(venv_python());
    cmd.arg(repo().join("tests/mcap_read.py")).arg(mcap);
    if let Some(c) = csv {
        cmd.arg("--csv").arg(c);
    }
    let o = cmd.output().unwrap();
    assert!(o.status.success(), "mcap_read.py: {}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

fn sha256(path: &Path) -> String {
    Sha256::digest(std::fs::read(path).unwrap()).iter().map(|b| format!("{b:02x}")).collect()
}

/// Every channel is there with a JSON Schema, JSON messages, fields its schema names.
fn assert_channels(r: &Value) {
    for t in TOPICS {
        let c = &r["channels"][t];
        assert_eq!(c["schema_encoding"], "jsonschema", "{t}: {c}");
        assert_eq!(c["message_encoding"], "json", "{t}");
        assert_eq!(c["json_schema"], true, "{t}");
        assert_eq!(c["fields_in_schema"], true, "{t}");
    }
    assert_eq!(r["chunk_compression"], serde_json::json!(["zstd"]), "{r}");
    assert_eq!(r["log_time_is_sample_time"], true);
}

fn count(r: &Value, topic: &str) -> u64 {
    r["channels"][topic]["count"].as_u64().unwrap()
}

fn assert_same_as_csv(r: &Value, ticks: u64) {
    assert_eq!(r["mismatch_count"], 0, "{}", r["mismatches"]);
    assert_eq!(r["ticks_not_in_csv"], 0);
    // 6 sample channels + 10 truth columns + t_s + run_state + 4 per drive × 3.
    assert_eq!(r["compared"].as_u64().unwrap(), ticks * 30);
}

#[test]
fn a_batch_run_as_mcap_holds_the_values_of_its_csv_bit_for_bit() {
    let dir = temp("batch");
    let (csv, mcap) = (dir.join("csv"), dir.join("mcap"));
    let common =
        ["batch", "--scenarios", "S4", "--faults", "U2@1s", "--duration", "3s", "--jobs", "1", "--out"];
    ok(&sim(&[&common[..], &[csv.to_str().unwrap()]].concat()));
    ok(&sim(&[&common[..], &[mcap.to_str().unwrap(), "--format", "mcap"]].concat()));
    let file = mcap.join("S4_U2_seed1.mcap");
    let r = read(&file, Some(&csv.join("S4_U2_seed1.csv")));
    assert_channels(&r);
    assert_eq!(count(&r, TOPICS[0]), 3000);
    assert_eq!((count(&r, TOPICS[1]), count(&r, TOPICS[2]), count(&r, TOPICS[4])), (3000, 3000, 0));
    assert_same_as_csv(&r, 3000);
    assert_eq!(r["event_kinds"]["inject_fault"], 1, "{}", r["event_kinds"]);
    assert!(r["event_kinds"]["start"].as_u64().unwrap() >= 1, "{}", r["event_kinds"]);
    let manifest: Value =
        serde_json::from_slice(&std::fs::read(mcap.join("manifest.json")).unwrap()).unwrap();
    let m = &r["metadata"]["scraper-sim"];
    assert_eq!(
        (m["source"].as_str(), m["seed"].as_str(), m["scenario"].as_str()),
        (Some("batch"), Some("1"), Some("S4"))
    );
    assert_eq!(m["params_sha256"], manifest["params_sha256"]);
    assert_eq!(m["tool_version"], env!("CARGO_PKG_VERSION"));
    let faults: Value = serde_json::from_str(m["faults"].as_str().unwrap()).unwrap();
    assert_eq!((faults[0]["id"].as_str(), faults[0]["onset_s"].as_f64()), (Some("U2"), Some(1.0)));
    let p = &r["metadata"]["params"];
    let hash: String =
        Sha256::digest(p["params_json"].as_str().unwrap()).iter().map(|b| format!("{b:02x}")).collect();
    assert_eq!(p["params_sha256"].as_str(), Some(hash.as_str()), "the params are the ones hashed");
    assert_eq!(manifest["runs"][0]["sha256"].as_str(), Some(sha256(&file).as_str()));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_live_export_holds_what_replay_exports_from_the_runs_recording() {
    let dir = temp("live");
    let (rec, live, replayed, csv) =
        (dir.join("run.rec"), dir.join("live.mcap"), dir.join("replay.mcap"), dir.join("csv"));
    let instance = unique_instance("mcap");
    let node = NodeProc::start(
        &instance,
        &[
            "--rt",
            "off",
            "--time",
            "afap",
            "--duration",
            "3s",
            "--seed",
            "4",
            "--scenario",
            "S4",
            "--fault",
            "U2@1s",
            "--record",
            rec.to_str().unwrap(),
            "--record-mcap",
            live.to_str().unwrap(),
        ],
    );
    let done = node.finish();
    assert!(done.status.success(), "{}", done.stderr);
    assert!(
        done.stdout.contains("mcap ") && !done.stderr.contains("stopped early"),
        "{}\n{}",
        done.stdout,
        done.stderr
    );
    ok(&sim(&["replay", rec.to_str().unwrap(), "--mcap", replayed.to_str().unwrap()]));
    ok(&sim(&["replay", rec.to_str().unwrap(), "--out", csv.to_str().unwrap()]));

    // The counts the recording itself gives: its ticks, and one event per input (plus trips).
    let r = recording::decode(&std::fs::read(&rec).unwrap()).unwrap();
    assert!(r.is_complete());
    let ticks = r.last_tick().unwrap() - r.header.start_tick + 1;
    let inputs = r.records.iter().filter(|x| matches!(x, Record::Input { .. })).count() as u64;
    let (a, b) = (read(&live, None), read(&replayed, Some(&csv.join("run_seed4.csv"))));
    for x in [&a, &b] {
        assert_channels(x);
        for t in &TOPICS[..3] {
            assert_eq!(count(x, t), ticks, "{t}");
        }
        let trips = x["event_kinds"]["trip"].as_u64().unwrap_or(0);
        assert_eq!(count(x, TOPICS[3]), inputs + trips, "{}", x["event_kinds"]);
    }
    assert_same_as_csv(&b, ticks);
    for t in TOPICS {
        assert_eq!(a["channels"][t]["sha256"], b["channels"][t]["sha256"], "{t}: live and replayed differ");
    }
    let sha = sha256(&rec);
    assert_eq!(b["metadata"]["scraper-sim"]["recording_sha256"].as_str(), Some(sha.as_str()));
    assert_eq!(a["metadata"]["recording"]["recording_sha256"].as_str(), Some(sha.as_str()));
    let m = &a["metadata"]["scraper-sim"];
    assert_eq!(
        (m["source"].as_str(), m["scenario"].as_str(), m["seed"].as_str()),
        (Some("run"), Some("S4"), Some("4"))
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A 1.2 s recording made in-process: a start, a load ramp, a fault, a detector's verdicts.
fn recording_bytes() -> (Vec<u8>, usize) {
    let params = Params::joy_bls();
    let mut s = Simulation::new(params.clone(), 7);
    let header = Header {
        tool_version: "test".into(),
        params,
        seed: 7,
        start_tick: 0,
        tick_ns: s.tick_ns(),
        time_mode: "realtime".into(),
        control_mode: ControlMode::Local,
        snapshot: None,
        with_samples: true,
    };
    let mut file = recording::encode_start(&header);
    let mut block = Vec::new();
    let mut inputs = 0;
    for k in 0..1200u64 {
        let cmds: Vec<Command> = match k {
            10 => vec![Command::Start { order: None }],
            300 => vec![Command::SetLoad { target: 0.5, ramp_ns: 500_000_000 }],
            800 => vec![Command::InjectFault(FaultSpec::new(FaultKind::VnTransducer, 800_000_000))],
            _ => vec![],
        };
        inputs += cmds.len();
        block.extend(cmds.iter().map(|c| Record::Input { tick: k, command: *c }));
        let o = s.step(&Inputs { commands: &cmds });
        block.push(Record::Sample { tick: k, measured: o.measured });
        if k % 100 == 0 {
            block.push(Record::Alarm { tick: k, alarm: u8::from(k > 800), fault_code: 0, score: f64::NAN });
        }
        if block.len() >= 200 {
            file.extend_from_slice(&recording::encode_block(&block));
            block.clear();
        }
    }
    block.push(Record::End { last_tick: 1199, state_checksum: s.state().checksum() });
    file.extend_from_slice(&recording::encode_block(&block));
    (file, inputs)
}

fn one_line(o: &Output) -> String {
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    assert!(!err.contains("panicked"), "{err}");
    err
}

#[test]
fn a_damaged_recording_exits_2_and_with_partial_its_intact_prefix_is_exported() {
    let dir = temp("damaged");
    let (bytes, inputs) = recording_bytes();
    let whole = dir.join("whole.rec");
    std::fs::write(&whole, &bytes).unwrap();
    let out = dir.join("whole.mcap");
    ok(&sim(&["replay", whole.to_str().unwrap(), "--mcap", out.to_str().unwrap()]));
    let r = read(&out, None);
    assert_channels(&r);
    assert_eq!((count(&r, TOPICS[0]), count(&r, TOPICS[3]), count(&r, TOPICS[4])), (1200, inputs as u64, 12));
    assert_eq!(r["metadata"]["scraper-sim"]["recording_sha256"].as_str(), Some(sha256(&whole).as_str()));
    assert_eq!(r["metadata"]["scraper-sim"]["complete"], "true");

    let truncated = dir.join("truncated.rec");
    std::fs::write(&truncated, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let mut flipped = bytes.clone();
    let at = bytes.len() / 2;
    flipped[at] ^= 0x40;
    let corrupted = dir.join("corrupted.rec");
    std::fs::write(&corrupted, &flipped).unwrap();
    for (path, word) in [(&truncated, "truncated"), (&corrupted, "corrupted")] {
        let out = dir.join("damaged.mcap");
        let o = sim(&["replay", path.to_str().unwrap(), "--mcap", out.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2));
        let err = one_line(&o);
        assert!(err.contains(word) && err.contains("--partial"), "{err}");
        let o = sim(&["replay", path.to_str().unwrap(), "--mcap", out.to_str().unwrap(), "--partial"]);
        ok(&o);
        let prefix = recording::decode(&std::fs::read(path).unwrap()).unwrap();
        assert!(prefix.damage.is_some());
        let r = read(&out, None);
        assert_channels(&r);
        let ticks = prefix.last_tick().unwrap() + 1;
        assert!(ticks > 0 && ticks < 1200, "{ticks}");
        assert_eq!(count(&r, TOPICS[0]), ticks, "{word}: the intact prefix");
        assert!(r["metadata"]["scraper-sim"]["damage"].as_str().unwrap().contains(word));
    }

    let garbage = dir.join("garbage.rec");
    std::fs::write(&garbage, b"not a recording at all").unwrap();
    let o = sim(&[
        "replay",
        garbage.to_str().unwrap(),
        "--mcap",
        dir.join("g.mcap").to_str().unwrap(),
        "--partial",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(one_line(&o).contains("not a scraper-sim recording"));
    let o = sim(&["replay", whole.to_str().unwrap(), "--mcap", "/nonexistent-dir/x.mcap"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(one_line(&o).contains("/nonexistent-dir/x.mcap"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_unwritable_live_export_refuses_the_start() {
    let o = sim(&[
        "run",
        "--instance",
        &unique_instance("mcap-bad"),
        "--rt",
        "off",
        "--time",
        "afap",
        "--duration",
        "1s",
        "--record-mcap",
        "/nonexistent-dir/live.mcap",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(one_line(&o).contains("/nonexistent-dir/live.mcap"));
}
