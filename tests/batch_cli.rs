//! End-to-end tests of `scraper-sim batch`: files, manifest, determinism and bad input.

use crate::cli_support;

use cli_support::*;
use std::path::Path;
use std::process::Output;

fn batch(out: &Path, extra: &[&str]) -> Output {
    let mut c = bin();
    c.args(["batch", "--out"]).arg(out).args(extra);
    c.output().unwrap()
}

fn assert_ok(o: &Output) {
    assert!(o.status.success(), "stderr: {}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn files_and_manifest_are_identical_whatever_the_jobs() {
    let a = TempDir::new("jobs1");
    let b = TempDir::new("jobs2");
    let args =
        ["--scenarios", "S2,S4", "--faults", "U0,U2", "--seeds", "1..2", "--duration", "3s", "--every", "5"];
    let mut one = args.to_vec();
    one.extend(["--jobs", "1"]);
    let mut two = args.to_vec();
    two.extend(["--jobs", "2"]);
    assert_ok(&batch(&a.0, &one));
    assert_ok(&batch(&b.0, &two));
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(a.0.join("manifest.json")).unwrap()).unwrap();
    let runs = manifest["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 8);
    for r in runs {
        let name = r["file"].as_str().unwrap();
        let fa = std::fs::read(a.0.join(name)).unwrap();
        let fb = std::fs::read(b.0.join(name)).unwrap();
        assert!(fa == fb, "{name} differs between --jobs 1 and 2");
        assert_eq!(r["rows"].as_u64().unwrap(), 600);
        let lines = String::from_utf8(fa).unwrap().lines().count() as u64;
        assert_eq!(lines, 601, "header + rows");
        use sha2::Digest;
        let sha: String = sha2::Sha256::digest(std::fs::read(a.0.join(name)).unwrap())
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect();
        assert_eq!(r["sha256"].as_str().unwrap(), sha);
    }
    assert!(a.0.join("S4_U2_seed2.csv").exists());
    assert_eq!(manifest["params_sha256"].as_str().unwrap().len(), 64);
    let first = std::fs::read_to_string(a.0.join("S4_U2_seed1.csv")).unwrap();
    let header = first.lines().next().unwrap();
    assert!(header.starts_with("tick,t_s,k_z,v_n_m_s,m_gn_nm,m_gp_nm,me0_nm"));
    assert!(header.ends_with("fault,run_state,contactor0,contactor1,contactor2,trip0,trip1,trip2"));
    let row5 = first.lines().nth(1).unwrap();
    assert!(row5.starts_with("4,0.005,"), "{row5}");
}

#[test]
fn another_seed_changes_only_the_measured_columns() {
    let a = TempDir::new("seed");
    assert_ok(&batch(&a.0, &["--scenarios", "S8", "--faults", "U0", "--seeds", "1,2", "--duration", "2s"]));
    let read = |n: &str| std::fs::read_to_string(a.0.join(n)).unwrap();
    let (s1, s2) = (read("S8_U0_seed1.csv"), read("S8_U0_seed2.csv"));
    let header: Vec<&str> = s1.lines().next().unwrap().split(',').collect();
    let mut measured_differs = false;
    for (l1, l2) in s1.lines().zip(s2.lines()).skip(1) {
        for ((c1, c2), name) in l1.split(',').zip(l2.split(',')).zip(&header) {
            let measured = name.contains("_meas") || name.ends_with("_norm");
            if measured {
                measured_differs |= c1 != c2;
            } else {
                assert_eq!(c1, c2, "column {name} must not depend on the seed");
            }
        }
    }
    assert!(measured_differs);
}

#[test]
fn bad_flags_and_configs_exit_2_with_one_line() {
    let d = TempDir::new("bad");
    let bad_config = d.0.join("bad.toml");
    let default =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/joy-bls.toml")).unwrap();
    std::fs::write(&bad_config, default.replace("ratio = 13.0", "ratio = -13.0")).unwrap();
    let binary = d.0.join("binary.toml");
    std::fs::write(&binary, [0u8, 159, 146, 150, 255, 0, 1]).unwrap();
    let cases: Vec<(Vec<String>, &str)> = vec![
        (vec!["--seeds".into(), "x".into()], "--seeds"),
        (vec!["--seeds".into(), "3..1".into()], "--seeds"),
        (vec!["--duration".into(), "soon".into()], "--duration"),
        (vec!["--every".into(), "0".into()], "--every"),
        (vec!["--set".into(), "gearbox.ratio=abc".into()], "gearbox.ratio"),
        (vec!["--set".into(), "chain.nodes_per_tendon=1".into()], "chain.nodes_per_tendon = 1"),
        (vec!["--set".into(), "nosuch.key=1".into()], "unknown section"),
        (vec!["--config".into(), bad_config.display().to_string()], "gearbox.ratio = -13"),
        (vec!["--config".into(), binary.display().to_string()], "not UTF-8"),
        (vec!["--config".into(), "/nonexistent/x.toml".into()], "cannot read"),
    ];
    for (args, needle) in cases {
        let mut c = bin();
        c.args(["batch", "--scenarios", "S1", "--faults", "U0", "--out"]).arg(&d.0);
        if !args.contains(&"--duration".to_string()) {
            c.args(["--duration", "0.01s"]);
        }
        c.args(&args);
        let o = c.output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: `{err}` lacks `{needle}`");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        let lines = err.lines().filter(|l| !l.trim().is_empty()).count();
        // clap's own usage errors add a usage hint; ours are exactly one line.
        assert!(lines <= 4, "{args:?}: {err}");
    }
}

#[test]
fn unknown_scenario_and_fault_exit_2() {
    let d = TempDir::new("ids");
    for (flag, value, needle) in
        [("--scenarios", "S9", "unknown scenario"), ("--faults", "U7", "unknown fault")]
    {
        let o = batch(&d.0, &[flag, value, "--duration", "0.01s"]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(err.contains(needle) && err.lines().count() == 1, "{err}");
    }
}

/// An offline command whose reader has gone (`scraper-sim faults | head -0`) ends quietly, by
/// SIGPIPE like other Unix tools: no panic, no "broken pipe" message.
#[test]
fn an_offline_command_whose_reader_has_gone_ends_quietly() {
    use std::os::unix::process::ExitStatusExt;
    use std::process::Stdio;
    let mut child = bin().arg("faults").stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
    drop(child.stdout.take()); // the reader goes before the first line is written
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.signal(), Some(libc::SIGPIPE), "{:?}: {err}", o.status);
    assert!(err.is_empty(), "{err}");
}
