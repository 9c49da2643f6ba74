//! End-to-end tests of `scraper-sim batch --shard I/N` and `batch merge`: the shards of any N
//! merge into exactly the files and manifest of one `batch`; overlapping, missing, mismatched,
//! unfinished and corrupt shards and bad `--shard` values are refused with one line.

use crate::cli_support;

use cli_support::*;
use sha2::Digest;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Output;

/// 9 runs (an onset, three scenarios) of 2 s: small enough for seconds, odd enough that no N
/// divides it evenly.
const MATRIX: [(&str, &str); 5] = [
    ("--scenarios", "S2,S4,S8"),
    ("--faults", "U0,U2@0.5s,U6"),
    ("--duration", "2s"),
    ("--every", "5"),
    ("--jobs", "1"),
];

/// `batch --out OUT` with [`MATRIX`]; `extra` holds flag-value pairs that add to or replace it.
fn batch_args(out: &Path, extra: &[&str]) -> std::process::Command {
    let mut c = bin();
    c.args(["batch", "--out"]).arg(out);
    for (flag, value) in MATRIX {
        if !extra.chunks(2).any(|p| p[0] == flag) {
            c.args([flag, value]);
        }
    }
    c.args(extra);
    c
}

fn batch(out: &Path, extra: &[&str]) -> Output {
    batch_args(out, extra).output().unwrap()
}

fn shard(out: &Path, i: u64, n: u64, extra: &[&str]) -> Output {
    let value = format!("{i}/{n}");
    let mut args = vec!["--shard", value.as_str()];
    args.extend_from_slice(extra);
    batch(out, &args)
}

fn merge(dirs: &[PathBuf], out: &Path, extra: &[&str]) -> Output {
    bin().args(["batch", "merge"]).args(dirs).arg("--out").arg(out).args(extra).output().unwrap()
}

fn assert_ok(o: &Output) {
    assert!(o.status.success(), "stderr: {}", String::from_utf8_lossy(&o.stderr));
}

/// Exit 2, one line, naming the problem (`needle`), no panic.
fn assert_refused(o: &Output, needle: &str) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "`{needle}` expected: {err}");
    assert!(err.contains(needle), "`{err}` lacks `{needle}`");
    assert_eq!(err.lines().count(), 1, "one line: {err}");
    assert!(!err.contains("panicked"), "{err}");
}

/// Every file of `dir` with its sha256.
fn digests(dir: &Path) -> BTreeMap<String, String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let p = e.unwrap().path();
            let sha: String =
                sha2::Sha256::digest(std::fs::read(&p).unwrap()).iter().map(|b| format!("{b:02x}")).collect();
            (p.file_name().unwrap().to_string_lossy().into_owned(), sha)
        })
        .collect()
}

/// Writes shards 0/n … n−1/n into `root/n-I`; their directories.
fn shards(root: &Path, n: u64, extra: &[&str]) -> Vec<PathBuf> {
    (0..n)
        .map(|i| {
            let d = root.join(format!("{n}-{i}"));
            assert_ok(&shard(&d, i, n, extra));
            d
        })
        .collect()
}

#[test]
fn shards_of_1_3_7_merge_into_the_files_and_manifest_of_one_batch() {
    let t = TempDir::new("shard-n");
    let single = t.0.join("single");
    assert_ok(&batch(&single, &[]));
    let expected = digests(&single);
    assert_eq!(expected.len(), 10, "9 runs and manifest.json: {expected:?}");
    for n in [1, 3, 7] {
        let mut dirs = shards(&t.0, n, &[]);
        for d in &dirs {
            assert!(d.join("shard.json").exists() && !d.join("manifest.json").exists(), "{}", d.display());
        }
        let held: usize = dirs.iter().map(|d| digests(d).len() - 1).sum();
        assert_eq!(held, 9, "N = {n}: every run in exactly one shard");
        dirs.reverse(); // the order given does not matter
        let out = t.0.join(format!("merged-{n}"));
        let o = merge(&dirs, &out, &["--json"]);
        assert_ok(&o);
        let summary: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!((summary["shards"].as_u64(), summary["runs"].as_u64()), (Some(n), Some(9)), "{summary}");
        assert_eq!(summary["rows"].as_u64(), Some(9 * 400));
        assert_eq!(digests(&out), expected, "N = {n}: merged files and manifest differ from one batch");
    }
}

#[test]
fn parquet_shards_and_empty_shards_merge_like_one_batch() {
    let t = TempDir::new("shard-parquet");
    let single = t.0.join("single");
    assert_ok(&batch(&single, &["--format", "parquet"]));
    // N = 12 > 9 runs: shards 9, 10 and 11 hold none and still count.
    let dirs = shards(&t.0, 12, &["--format", "parquet"]);
    assert_eq!(digests(&dirs[11]).len(), 1, "an empty shard has only its shard.json");
    let out = t.0.join("merged");
    assert_ok(&merge(&dirs, &out, &[]));
    let merged = digests(&out);
    assert!(merged.contains_key("S8_U6_seed1.parquet"), "{merged:?}");
    assert_eq!(merged, digests(&single));
}

#[test]
fn shards_of_mixed_spellings_and_mixed_n_that_cover_once_merge() {
    let t = TempDir::new("shard-spelling");
    let single = t.0.join("single");
    assert_ok(&batch(&single, &[]));
    let (a, b) = (t.0.join("a"), t.0.join("b"));
    assert_ok(&shard(&a, 0, 2, &["--seeds", "1..1"]));
    assert_ok(&shard(&b, 1, 2, &["--scenarios", "S2, S4, S8", "--seeds", "1"]));
    let out = t.0.join("merged");
    assert_ok(&merge(&[a, b], &out, &[]));
    let (merged, one) = (digests(&out), digests(&single));
    // The manifest records only resolved runs, not the spelling: identical too.
    assert_eq!(merged, one);
    // 0/2 (even positions) with 1/4 and 3/4 (the odd ones) is the whole matrix once.
    let (c, d) = (t.0.join("c"), t.0.join("d"));
    assert_ok(&shard(&c, 1, 4, &[]));
    assert_ok(&shard(&d, 3, 4, &[]));
    let out = t.0.join("mixed");
    assert_ok(&merge(&[c, t.0.join("a"), d], &out, &[]));
    assert_eq!(digests(&out), one);
}

#[test]
fn overlapping_shards_and_a_directory_given_twice_are_refused() {
    let t = TempDir::new("shard-overlap");
    let dirs = shards(&t.0, 3, &[]);
    let copy = t.0.join("copy-of-1");
    std::fs::create_dir(&copy).unwrap();
    for (name, _) in digests(&dirs[1]) {
        std::fs::copy(dirs[1].join(&name), copy.join(&name)).unwrap();
    }
    let out = t.0.join("merged");
    let mut with_copy = dirs.clone();
    with_copy.push(copy);
    assert_refused(&merge(&with_copy, &out, &[]), "overlapping shards");
    let mut twice = dirs.clone();
    twice.push(t.0.join("3-0/../3-0"));
    assert_refused(&merge(&twice, &out, &[]), "given twice");
    // Shards of different N overlap too: 0/1 holds everything 0/3 does.
    let whole = shards(&t.0, 1, &[]);
    assert_refused(&merge(&[dirs[0].clone(), whole[0].clone()], &out, &[]), "overlapping shards");
    assert!(!out.exists(), "a refused merge writes nothing");
}

#[test]
fn missing_and_unfinished_shards_are_refused() {
    let t = TempDir::new("shard-missing");
    let dirs = shards(&t.0, 3, &[]);
    let out = t.0.join("merged");
    let o = merge(&[dirs[0].clone(), dirs[2].clone()], &out, &[]);
    assert_refused(&o, "missing runs: 3 of the matrix's 9 runs");
    assert_refused(&o, "(shards 1/3 not given)");
    // Shard 1/3 again, longer: it removes its old shard.json first, so killed half-way it does
    // not look finished (the run files of the earlier run are still there).
    let mut child =
        batch_args(&dirs[1], &["--duration", "600s", "--every", "1000", "--shard", "1/3"]).spawn().unwrap();
    while dirs[1].join("shard.json").exists() {
        assert!(child.try_wait().unwrap().is_none(), "the rerun ended before it was killed");
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    assert_refused(&merge(&dirs, &out, &[]), "did not finish");
    assert!(!out.exists());
}

#[test]
fn shards_of_different_matrices_are_refused() {
    let t = TempDir::new("shard-matrix");
    let a = t.0.join("a");
    assert_ok(&shard(&a, 0, 2, &["--noise", "on"]));
    let out = t.0.join("merged");
    let cases: [(&[&str], &str); 5] = [
        (&["--noise", "on", "--seeds", "2"], "--seeds 2 --duration"),
        (&["--noise", "on", "--format", "parquet"], "formats csv and parquet"),
        (&["--noise", "off"], "have params "),
        (&["--noise", "on", "--every", "10"], "--every 5 and 10"),
        (&["--noise", "on", "--duration", "1s"], "--duration 2s"),
    ];
    for (i, (args, needle)) in cases.into_iter().enumerate() {
        let b = t.0.join(format!("b{i}"));
        assert_ok(&shard(&b, 1, 2, args));
        assert_refused(&merge(&[a.clone(), b], &out, &[]), needle);
    }
    assert!(!out.exists());
}

#[test]
fn bad_shard_values_exit_2_with_one_line_before_anything_runs() {
    let t = TempDir::new("shard-bad");
    let out = t.0.join("never");
    for bad in ["3/3", "1/0", "0/0", "-1/3", "x", "1/3/4", "", "a/b", "/3", "99999999999999999999/3"] {
        assert_refused(&shard_text(&out, bad), &format!("--shard {bad}:"));
        assert!(!out.exists(), "--shard {bad}: the output directory was created");
    }
}

fn shard_text(out: &Path, text: &str) -> Output {
    batch(out, &["--shard", text])
}

#[test]
fn corrupt_changed_or_foreign_directories_are_refused() {
    let t = TempDir::new("shard-corrupt");
    let dirs = shards(&t.0, 2, &[]);
    let out = t.0.join("merged");
    let manifest = dirs[0].join("shard.json");
    let good = std::fs::read_to_string(&manifest).unwrap();
    let edits: [(String, &str); 4] = [
        (good[..good.len() / 2].to_string(), "corrupt shard manifest"),
        (good.replacen("\"every\": 5", "\"every\": 4", 1), "does not match its matrix_sha256"),
        (good.replacen("\"ratio\": 13.0", "\"ratio\": 13.5", 1), "params do not match"),
        (good.replacen(env!("CARGO_PKG_VERSION"), "0.0.1", 1), "written by scraper-sim 0.0.1"),
    ];
    for (text, needle) in edits {
        assert_ne!(text, good, "{needle}: the edit must change something");
        std::fs::write(&manifest, text).unwrap();
        assert_refused(&merge(&dirs, &out, &[]), needle);
    }
    std::fs::write(&manifest, &good).unwrap();
    // A run file changed after its shard finished: refused while copying, and cleaned up.
    let run = dirs[1].join("S2_U2_seed1.csv");
    let bytes = std::fs::read(&run).unwrap();
    std::fs::write(&run, &bytes[..bytes.len() - 1]).unwrap();
    assert_refused(&merge(&dirs, &out, &[]), "S2_U2_seed1.csv: its sha256 differs");
    assert!(!out.exists(), "the partial merge was removed");
    std::fs::write(&run, &bytes).unwrap();
    // Not shards: a whole dataset, a directory that is not there.
    let single = t.0.join("single");
    assert_ok(&batch(&single, &[]));
    assert_refused(&merge(&[dirs[0].clone(), single.clone()], &out, &[]), "a whole dataset");
    assert_refused(&merge(&[t.0.join("nowhere")], &out, &[]), "no such shard directory");
    // Another shard's directory, and a non-empty output.
    assert_refused(&shard(&dirs[0], 1, 2, &[]), "already holds shard 0/2");
    assert_refused(&merge(&dirs, &single, &[]), "is not empty");
    assert_ok(&merge(&dirs, &out, &[]));
    assert_eq!(digests(&out), digests(&single));
}

#[test]
fn a_matrix_that_would_write_one_file_twice_is_refused() {
    // The merge (and one batch) name files by scenario, fault ids and seed: two runs with one name
    // would leave one file for two manifest entries.
    let t = TempDir::new("shard-names");
    let out = t.0.join("never");
    let o = batch(&out, &["--faults", "U2@0.5s,U2@1s"]);
    assert_refused(&o, "would both write S2_U2_seed1");
    assert_refused(&batch(&out, &["--seeds", "1,2,1", "--shard", "0/2"]), "would both write S2_U0_seed1");
    assert!(!out.exists());
}
