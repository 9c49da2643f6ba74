//! Hardening of the parameter files through the command line: every bad file — unknown, missing,
//! wrong-typed, non-finite, negative and out-of-range fields, empty, binary, deeply nested, huge —
//! makes `motor`, `batch` and `run` exit 2 with one line naming the file, the field and what is
//! allowed, before anything runs (no node is started, no dataset is written).

use crate::cli_support;

use cli_support::*;
use std::path::Path;
use std::process::{Command, Output};
use std::time::{Duration, Instant};

const BASE: &str = include_str!("../configs/joy-bls.toml");

/// The base file with `from` replaced by `to` (which must occur).
fn edit(from: &str, to: &str) -> Vec<u8> {
    assert!(BASE.contains(from), "{from}");
    BASE.replacen(from, to, 1).into_bytes()
}

/// The base file without the section `[name]` and its fields.
fn without_section(name: &str) -> String {
    let mut out = String::new();
    let mut skip = false;
    for line in BASE.lines() {
        if line.starts_with('[') {
            skip = line == format!("[{name}]");
        }
        if !skip {
            out.push_str(line);
            out.push('\n');
        }
    }
    assert!(out.len() < BASE.len(), "{name}");
    out
}

/// The three commands that read `--config`, each with arguments that would otherwise succeed
/// quickly.
fn commands(config: &Path, out: &Path) -> Vec<(&'static str, Command)> {
    let mut motor = bin();
    motor.args(["motor", "--config"]).arg(config);
    let mut batch = bin();
    batch
        .args(["batch", "--config"])
        .arg(config)
        .args(["--duration", "0.01s", "--scenarios", "S1", "--faults", "U0", "--out"])
        .arg(out);
    let mut run = bin();
    run.args(["run", "--config"]).arg(config).args([
        "--instance",
        &format!("t-cfg-{}", std::process::id()),
        "--duration",
        "0.01s",
        "--rt",
        "off",
        "--time",
        "afap",
    ]);
    vec![("motor", motor), ("batch", batch), ("run", run)]
}

/// Runs every command on `config`; each must exit 2 within `limit` with one line on stderr
/// holding every needle and the file's path.
fn assert_refused(dir: &TempDir, name: &str, config: &Path, needles: &[&str], limit: Duration) {
    let out = dir.0.join(format!("out-{name}"));
    for (cmd, mut c) in commands(config, &out) {
        let t0 = Instant::now();
        let o: Output = c.output().unwrap();
        let took = t0.elapsed();
        let err = String::from_utf8_lossy(&o.stderr);
        let what = format!("{name} via {cmd}: {err:?}");
        assert_eq!(o.status.code(), Some(2), "{what}");
        assert!(!err.contains("panicked"), "{what}");
        assert_eq!(err.lines().count(), 1, "one line: {what}");
        assert!(err.starts_with("error: "), "{what}");
        assert!(err.contains(&config.display().to_string()), "names the file: {what}");
        for n in needles {
            assert!(err.contains(n), "lacks `{n}`: {what}");
        }
        assert!(took < limit, "{what}: took {took:?}");
        assert!(o.stdout.is_empty(), "{what}: printed {}", String::from_utf8_lossy(&o.stdout));
        assert!(!out.join("manifest.json").exists(), "{what}: wrote a dataset");
    }
}

const QUICK: Duration = Duration::from_secs(30);

#[test]
fn bad_fields_exit_2_naming_file_field_and_range() {
    let d = TempDir::new("fields");
    let cases: Vec<(&str, Vec<u8>, Vec<&str>)> = vec![
        (
            "unknown-field",
            edit("ratio = 13.0", "ratio = 13.0\nbogus_x = 1.0"),
            vec!["gearbox", "unknown field `bogus_x`", "expected one of", "`ratio`"],
        ),
        (
            "unknown-section",
            format!("{BASE}\n[extra]\nx = 1\n").into_bytes(),
            vec!["extra: unknown section", "supply, motor"],
        ),
        (
            "sub-table",
            format!("{BASE}\n[supply.inner]\nx = 1\n").into_bytes(),
            vec!["supply", "unknown field `inner`", "`line_voltage_v`"],
        ),
        (
            "missing-field",
            edit("stiffness_nm_per_rad = 2100.0\n", ""),
            vec!["shaft", "missing field `stiffness_nm_per_rad`"],
        ),
        ("missing-section", without_section("breaker").into_bytes(), vec!["breaker: missing section"]),
        (
            "section-not-a-table",
            format!("breaker = 1\n{}", without_section("breaker")).into_bytes(),
            vec!["breaker: expected a [section] table"],
        ),
        ("nan", edit("ratio = 13.0", "ratio = nan"), vec!["gearbox.ratio = NaN", "allowed 1 ≤ x ≤ 200"]),
        ("inf", edit("ratio = 13.0", "ratio = inf"), vec!["gearbox.ratio = inf", "allowed 1 ≤ x ≤ 200"]),
        ("minus-inf", edit("ratio = 13.0", "ratio = -inf"), vec!["gearbox.ratio = -inf", "allowed"]),
        (
            "negative",
            edit("length_m = 250.0", "length_m = -250.0"),
            vec!["chain.length_m = -250", "allowed 1 ≤ x ≤ 1000"],
        ),
        (
            "negative-positive-only",
            edit("stiffness_nm_per_rad = 2100.0", "stiffness_nm_per_rad = -1.0"),
            vec!["shaft.stiffness_nm_per_rad = -1", "allowed 1 ≤ x ≤ 1000000000"],
        ),
        (
            "zero-positive-only",
            edit("rated_current_a = 268.0", "rated_current_a = 0.0"),
            vec!["motor.rated_current_a = 0", "allowed 1 ≤ x ≤ 100000"],
        ),
        (
            "too-large",
            edit("ratio = 13.0", "ratio = 1e9"),
            vec!["gearbox.ratio = 1000000000", "allowed 1 ≤ x ≤ 200"],
        ),
        (
            "f64-max",
            edit("ratio = 13.0", "ratio = 1.7976931348623157e308"),
            vec!["gearbox.ratio", "allowed 1 ≤ x ≤ 200"],
        ),
        (
            "integer-out-of-range",
            edit("nodes_per_tendon = 25", "nodes_per_tendon = 1"),
            vec!["chain.nodes_per_tendon = 1", "an integer 2 ≤ x ≤ 200"],
        ),
        (
            "rule",
            edit("substep_us = 500", "substep_us = 300"),
            vec!["numerics.tick_us", "whole number of substeps"],
        ),
        (
            "duplicate-key",
            edit("ratio = 13.0", "ratio = 13.0\nratio = 14.0"),
            vec!["line 44", "duplicate key"],
        ),
        ("syntax", edit("[supply]", "[supply"), vec!["line 5", "column"]),
    ];
    for (name, bytes, needles) in &cases {
        let f = d.file(&format!("{name}.toml"), bytes);
        assert_refused(&d, name, &f, needles, QUICK);
    }
}

#[test]
fn empty_binary_and_odd_files_exit_2_with_one_line() {
    let d = TempDir::new("files");
    let mut random = Vec::with_capacity(4096);
    let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
    for _ in 0..4096 {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        random.push((x >> 24) as u8);
    }
    // The first 64 KiB of this very program.
    let exe: Vec<u8> =
        std::fs::read(env!("CARGO_BIN_EXE_scraper-sim")).unwrap().into_iter().take(65536).collect();
    // Valid UTF-8 that is no TOML: NULs and control characters.
    let controls: Vec<u8> = (0u8..32).cycle().take(300).collect();
    let huge: String = (0..300_000).map(|i| format!("k{i} = {i}\n")).collect();
    let deep = format!("x = {}{}\n", "[".repeat(100_000), "]".repeat(100_000));
    let deep_tables = format!("x = {}1{}\n", "{a = ".repeat(5000), "}".repeat(5000));
    let cases: Vec<(&str, Vec<u8>, Vec<&str>)> = vec![
        ("empty", vec![], vec!["empty file", "[supply]"]),
        ("comments-only", b"# nothing but a comment\n\n".to_vec(), vec!["empty file"]),
        ("whitespace-only", b"  \n\t\n\r\n".to_vec(), vec!["empty file"]),
        ("binary", random, vec!["not UTF-8 text", "offset"]),
        ("executable", exe, vec!["not UTF-8 text", "offset"]),
        ("control-characters", controls, vec!["line 1, column 1"]),
        ("utf16", "[supply]\n".encode_utf16().flat_map(u16::to_le_bytes).collect(), vec!["line 1"]),
        ("huge", huge.into_bytes(), vec!["k0: unknown section"]),
        ("deep-arrays", deep.into_bytes(), vec!["max recursion depth"]),
        ("deep-inline-tables", deep_tables.into_bytes(), vec!["max recursion depth"]),
    ];
    for (name, bytes, needles) in &cases {
        let f = d.file(&format!("{name}.toml"), bytes);
        assert_refused(&d, name, &f, needles, QUICK);
    }
    // Not a file at all.
    assert_refused(&d, "directory", &d.0, &["cannot read", "Is a directory"], QUICK);
    assert_refused(&d, "missing", &d.0.join("nope.toml"), &["cannot read", "No such file"], QUICK);
}

/// Wrong-typed values are refused, but the message names only the section (`gearbox: invalid
/// type: string "thirteen", expected f64`), not the field nor its allowed range.
#[test]
fn wrong_typed_fields_name_the_field_and_what_is_allowed() {
    let d = TempDir::new("types");
    let cases: Vec<(&str, Vec<u8>, Vec<&str>)> = vec![
        (
            "string-for-float",
            edit("ratio = 13.0", "ratio = \"thirteen\""),
            vec!["gearbox.ratio", "1 ≤ x ≤ 200"],
        ),
        ("bool-for-float", edit("ratio = 13.0", "ratio = true"), vec!["gearbox.ratio", "1 ≤ x ≤ 200"]),
        ("array-for-float", edit("ratio = 13.0", "ratio = [13.0]"), vec!["gearbox.ratio", "1 ≤ x ≤ 200"]),
        (
            "float-for-integer",
            edit("nodes_per_tendon = 25", "nodes_per_tendon = 2.5"),
            vec!["chain.nodes_per_tendon", "2 ≤ x ≤ 200"],
        ),
        (
            "negative-integer",
            edit("nodes_per_tendon = 25", "nodes_per_tendon = -25"),
            vec!["chain.nodes_per_tendon", "2 ≤ x ≤ 200"],
        ),
        (
            "integer-beyond-u32",
            edit("nodes_per_tendon = 25", "nodes_per_tendon = 99999999999"),
            vec!["chain.nodes_per_tendon", "2 ≤ x ≤ 200"],
        ),
        (
            "integer-for-bool",
            edit("noise_enabled = true", "noise_enabled = 1"),
            vec!["transducers.noise_enabled", "true or false"],
        ),
        (
            "unknown-variant",
            edit("overload_model = \"thermal\"", "overload_model = \"magic\""),
            vec!["protection.overload_model", "`thermal` or `definite-time`"],
        ),
    ];
    for (name, bytes, needles) in &cases {
        let f = d.file(&format!("{name}.toml"), bytes);
        assert_refused(&d, name, &f, needles, QUICK);
    }
}

/// A positive field accepts any x > 0, subnormals included, and the plant divides by it: the
/// run goes on with NaN in its outputs (see sim-core/tests/config_props.rs for the list).
#[test]
fn a_subnormal_rated_current_is_refused() {
    let d = TempDir::new("subnormal");
    let f = d.file("tiny.toml", &edit("rated_current_a = 268.0", "rated_current_a = 5e-324"));
    assert_refused(&d, "tiny", &f, &["motor.rated_current_a", "allowed"], QUICK);
}

/// Names are echoed as written: a quoted key may hold a carriage return or an escape sequence,
/// which reaches the terminal (the line break alone is replaced by `common::one_line`).
#[test]
fn control_characters_in_names_do_not_reach_the_terminal() {
    let d = TempDir::new("controls");
    for (name, key) in
        [("cr", "bo\\rgus"), ("esc", "bo\\u001b[2Jgus"), ("nul", "bo\\u0000gus"), ("lf", "bo\\ngus")]
    {
        let f = d.file(&format!("{name}.toml"), &edit("[shaft]\n", &format!("[shaft]\n\"{key}\" = 1.0\n")));
        for (cmd, mut c) in commands(&f, &d.0.join("out")) {
            let o = c.output().unwrap();
            let err = String::from_utf8_lossy(&o.stderr);
            assert_eq!(o.status.code(), Some(2), "{name} via {cmd}: {err:?}");
            let body = err.strip_suffix('\n').unwrap_or(&err);
            assert!(!body.contains(|c: char| c.is_control()), "{name} via {cmd}: {err:?}");
        }
    }
}

/// The same checks hold for `--set` overrides, which are parsed as TOML values.
#[test]
fn bad_overrides_exit_2_naming_the_field() {
    let d = TempDir::new("set");
    for (set, needles) in [
        ("gearbox.ratio=nan", vec!["gearbox.ratio = NaN", "allowed 1 ≤ x ≤ 200"]),
        ("gearbox.ratio=-inf", vec!["gearbox.ratio = -inf", "allowed"]),
        ("chain.length_m=-1", vec!["chain.length_m = -1", "allowed 1 ≤ x ≤ 1000"]),
        ("gearbox.ratio=", vec!["--set gearbox.ratio=", "not a TOML value"]),
        ("gearbox.bogus=1", vec!["unknown field `bogus`"]),
        ("bogus.ratio=1", vec!["unknown section `bogus`"]),
        ("ratio", vec!["expected section.key=value"]),
        ("sprocket.teeth=2", vec!["sprocket.teeth = 2", "allowed an integer 3 ≤ x ≤ 60"]),
        ("chain.slack=3", vec!["chain.slack", "expected true or false"]),
        ("sprocket.polygon=maybe", vec!["--set sprocket.polygon=maybe", "not a TOML value"]),
    ] {
        let o = bin().args(["motor", "--set", set]).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{set}: {err}");
        assert_eq!(err.lines().count(), 1, "{set}: {err}");
        for n in needles {
            assert!(err.contains(n), "{set}: `{err}` lacks `{n}`");
        }
    }
    drop(d);
}
