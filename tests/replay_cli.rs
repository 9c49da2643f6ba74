//! `scraper-sim replay` on recordings made in-process with sim-core: verify passes on an honest
//! recording (exit 0), names the first difference on a doctored one (exit 1), and reports damage
//! precisely (exit 2 under `--verify`, after verifying the intact prefix).

use sim_core::recording::{self, Header, Record};
use sim_core::{Command, ControlMode, FaultKind, FaultSpec, Inputs, Params, Simulation};
use std::path::PathBuf;
use std::process::Command as Process;

fn temp(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("scraper-replay-{name}-{}.rec", std::process::id()))
}

/// A 1.5 s run with a start, a load ramp and a fault, recorded with its samples.
fn recording(tamper_tick: Option<u64>) -> Vec<u8> {
    recording_with(tamper_tick, 0)
}

/// As [`recording`], with the end record's state checksum XORed with `checksum_xor`.
fn recording_with(tamper_tick: Option<u64>, checksum_xor: u64) -> Vec<u8> {
    let params = Params::joy_bls();
    let mut sim = Simulation::new(params.clone(), 7);
    let header = Header {
        tool_version: "test".into(),
        params,
        seed: 7,
        start_tick: 0,
        tick_ns: sim.tick_ns(),
        time_mode: "realtime".into(),
        control_mode: ControlMode::Local,
        snapshot: None,
        with_samples: true,
    };
    let mut file = recording::encode_start(&header);
    let mut block = Vec::new();
    for k in 0..1500u64 {
        let cmds: Vec<Command> = match k {
            10 => vec![Command::Start { order: None }],
            300 => vec![Command::SetLoad { target: 0.5, ramp_ns: 500_000_000 }],
            800 => vec![Command::InjectFault(FaultSpec::new(FaultKind::VnTransducer, 800_000_000))],
            _ => vec![],
        };
        for c in &cmds {
            block.push(Record::Input { tick: k, command: *c });
        }
        let o = sim.step(&Inputs { commands: &cmds });
        let mut measured = o.measured;
        if tamper_tick == Some(k) {
            measured[2] = f64::from_bits(measured[2].to_bits() ^ 1);
        }
        block.push(Record::Sample { tick: k, measured });
        if block.len() >= 200 {
            file.extend_from_slice(&recording::encode_block(&block));
            block.clear();
        }
    }
    block.push(Record::End { last_tick: 1499, state_checksum: sim.state().checksum() ^ checksum_xor });
    file.extend_from_slice(&recording::encode_block(&block));
    file
}

fn replay(path: &PathBuf, extra: &[&str]) -> (Option<i32>, String, String) {
    let o =
        Process::new(env!("CARGO_BIN_EXE_scraper-sim")).arg("replay").arg(path).args(extra).output().unwrap();
    (o.status.code(), String::from_utf8_lossy(&o.stdout).into(), String::from_utf8_lossy(&o.stderr).into())
}

#[test]
fn honest_recording_verifies_bit_identically_and_becomes_a_dataset() {
    let path = temp("honest");
    std::fs::write(&path, recording(None)).unwrap();
    let (code, out, err) = replay(&path, &["--verify"]);
    assert_eq!(code, Some(0), "{err}");
    assert!(out.contains("1500 recorded samples compared") && out.contains("bit-identical"), "{out}");
    let dir = std::env::temp_dir().join(format!("scraper-replay-out-{}", std::process::id()));
    let (code, _, err) = replay(&path, &["--out", dir.to_str().unwrap()]);
    assert_eq!(code, Some(0), "{err}");
    let name = format!("{}_seed7.csv", path.file_stem().unwrap().to_string_lossy());
    let csv = std::fs::read_to_string(dir.join(&name)).unwrap();
    assert_eq!(csv.lines().count(), 1501);
    assert!(csv.lines().last().unwrap().contains(",U6,"), "the fault label is in the dataset");
    assert!(dir.join("manifest.json").exists());
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_file(&path);
}

#[test]
fn a_doctored_sample_is_named_with_tick_channel_and_both_values() {
    let path = temp("doctored");
    std::fs::write(&path, recording(Some(1234))).unwrap();
    let (code, _, err) = replay(&path, &["--verify"]);
    assert_eq!(code, Some(1), "a mismatch exits 1: {err}");
    assert!(err.contains("tick 1234") && err.contains("channel v_n") && err.contains("recorded"), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    let (code, out, _) = replay(&path, &["--verify", "--json"]);
    assert_eq!(code, Some(1));
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["identical"], false, "{v}");
    assert_eq!(v["first_difference"]["tick"], 1234, "{v}");
    // Without --verify the replay itself succeeds.
    let (code, _, err) = replay(&path, &[]);
    assert_eq!(code, Some(0), "{err}");
    let _ = std::fs::remove_file(&path);
}

#[test]
fn another_final_state_checksum_is_a_mismatch() {
    let path = temp("checksum");
    std::fs::write(&path, recording_with(None, 1)).unwrap();
    let (code, out, err) = replay(&path, &["--verify"]);
    assert_eq!(code, Some(1), "{out}{err}");
    assert!(err.contains("another state checksum"), "{err}");
    let _ = std::fs::remove_file(&path);
}

#[test]
fn verify_of_a_damaged_file_checks_the_prefix_and_exits_2() {
    let good = recording(None);
    let path = temp("verify-damaged");
    // Truncated in the last frame: the prefix matches, the file is not whole.
    std::fs::write(&path, &good[..good.len() - 100]).unwrap();
    let (code, out, err) = replay(&path, &["--verify", "--json"]);
    assert_eq!(code, Some(2), "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}"));
    assert_eq!(v["identical"], true, "{v}");
    assert!(v["samples_compared"].as_u64().unwrap() >= 1000, "{v}");
    assert!(v["damage"].as_str().unwrap().contains("truncated"), "{v}");
    let last = err.lines().last().unwrap();
    assert!(last.starts_with("error: ") && last.contains("truncated") && last.contains("prefix"), "{err}");

    // A flipped byte in the middle of a frame: its checksum fails, the frames before it verify.
    let mut flipped = good.clone();
    flipped[good.len() / 2] ^= 0x40;
    std::fs::write(&path, &flipped).unwrap();
    let (code, out, err) = replay(&path, &["--verify"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(out.contains("recorded samples compared"), "{out}");
    assert!(err.contains("corrupted") && err.contains("checksum") && err.contains("prefix"), "{err}");
    assert!(!out.contains("bit-identical"), "a damaged file is not called identical: {out}");

    // Damaged and doctored before the damage: the mismatch wins (exit 1).
    let doctored = recording(Some(100));
    std::fs::write(&path, &doctored[..doctored.len() - 100]).unwrap();
    let (code, _, err) = replay(&path, &["--verify"]);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("tick 100,"), "{err}");
    let _ = std::fs::remove_file(&path);
}

#[test]
fn damage_is_reported_and_the_intact_prefix_replays() {
    let good = recording(None);
    let path = temp("damaged");
    std::fs::write(&path, &good[..good.len() - 100]).unwrap();
    let (code, out, err) = replay(&path, &["--verify"]);
    assert_eq!(code, Some(2), "a damaged file does not verify: {err}");
    assert!(err.contains("truncated") && err.contains("offset"), "{err}");
    let compared: u64 = out.split(';').nth(1).unwrap().split_whitespace().next().unwrap().parse().unwrap();
    assert!((1000..1500).contains(&compared), "only the last block is lost: {out}");

    let mut flipped = good.clone();
    flipped[good.len() / 2] ^= 0x40;
    std::fs::write(&path, &flipped).unwrap();
    let (code, _, err) = replay(&path, &[]);
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains("corrupted") && err.contains("checksum"), "{err}");

    let mut version = good.clone();
    version[8] = 99;
    std::fs::write(&path, &version).unwrap();
    let (code, _, err) = replay(&path, &["--verify"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("format version 99") && err.lines().count() == 1, "{err}");
    assert!(!err.contains("panicked"));
    let _ = std::fs::remove_file(&path);
}
