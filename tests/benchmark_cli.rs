//! `scraper-sim benchmark make` and `score` end to end: the hash does not depend on the jobs,
//! hand-made alarm files give exactly the expected figures, bad alarm files exit 2 naming the row
//! and the column, and Parquet files read in pyarrow/pandas give exactly the CSV's values.

use crate::cli_support;
use crate::controller_support;

use cli_support::{TempDir, bin};
use serde_json::Value;
use std::fmt::Write as _;
use std::path::Path;
use std::process::{Command, Output};

fn ok(o: Output) -> String {
    assert!(o.status.success(), "stderr: {}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8(o.stdout).unwrap()
}

fn make(out: &Path, extra: &[&str]) -> Value {
    let o = bin()
        .args(["benchmark", "make", "--version", "1", "--scale", "0.05", "--json", "--out"])
        .arg(out)
        .args(extra)
        .output()
        .unwrap();
    serde_json::from_str(ok(o).trim()).unwrap()
}

fn manifest(dir: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("manifest.json")).unwrap()).unwrap()
}

/// (run, tick, label) of every row of every run of the manifest.
fn rows(dir: &Path) -> Vec<(String, Vec<(u64, String)>)> {
    let m = manifest(dir);
    m["runs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            let text = std::fs::read_to_string(dir.join(r["file"].as_str().unwrap())).unwrap();
            let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
            let fi = header.iter().position(|h| *h == "fault").unwrap();
            let rows = text
                .lines()
                .skip(1)
                .map(|l| {
                    let f: Vec<&str> = l.split(',').collect();
                    (f[0].parse().unwrap(), f[fi].to_string())
                })
                .collect();
            (r["run"].as_str().unwrap().to_string(), rows)
        })
        .collect()
}

/// The name benchmark v1 was published with (docs/benchmark.md): the same data, byte for byte,
/// keeps it, whatever parameters the model gained since (their effects off).
const V1_NAME: &str = "scraper-bench-v1:1b95e9928a609c4462ab8d06180a333fd1f1198409146812a4b8f1f5ce9c07a9";

#[test]
fn benchmark_v1_keeps_its_published_name_and_a_variant_gets_another() {
    let dir = TempDir::new("bench-v1");
    let o =
        bin().args(["benchmark", "make", "--version", "1", "--json", "--out"]).arg(&dir.0).output().unwrap();
    let v: Value = serde_json::from_str(ok(o).trim()).unwrap();
    assert_eq!(v["hash"], V1_NAME, "{v}");
    assert_eq!((v["runs"].as_u64(), v["rows"].as_u64()), (Some(72), Some(254_724)), "{v}");
    let m = manifest(&dir.0);
    assert!(
        m["params"].get("sprocket").is_none() && m["params"]["chain"].get("slack").is_none(),
        "{}",
        m["params"]
    );
    // A later parameter set away from its neutral value is a variant: it is hashed.
    let slack = TempDir::new("bench-v1-slack");
    let v = make(&slack.0, &["--set", "chain.slack=true"]);
    let plain = TempDir::new("bench-v1-plain");
    assert_ne!(v["hash"], make(&plain.0, &[])["hash"]);
    assert_eq!(manifest(&slack.0)["params"]["chain"]["slack"], true);
}

fn score(data: &Path, alarms: &Path, extra: &[&str]) -> Output {
    bin()
        .args(["score", "--json", "--data"])
        .arg(data)
        .arg("--alarms")
        .arg(alarms)
        .args(extra)
        .output()
        .unwrap()
}

#[test]
fn the_hash_is_the_same_on_1_and_2_jobs_and_names_the_files() {
    let (a, b) = (TempDir::new("bench1"), TempDir::new("bench2"));
    let ha = make(&a.0, &["--jobs", "1"])["hash"].as_str().unwrap().to_string();
    let hb = make(&b.0, &["--jobs", "2"])["hash"].as_str().unwrap().to_string();
    assert_eq!(ha, hb);
    assert!(ha.starts_with("scraper-bench-v1:") && ha.len() == 17 + 64, "{ha}");
    let m = manifest(&a.0);
    assert_eq!(m["hash"], Value::from(ha.clone()));
    let runs = m["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 2 * 9, "train and test, healthy + 8 faults, 1 seed each at scale 0.05");
    for r in runs {
        let healthy = r["fault"] == "U0";
        assert_eq!(r["onset_tick"].is_null(), healthy, "{r}");
        assert!(r["ended"] == "completed" || (r["ended"] == "trip" && r["end_reason"].is_string()), "{r}");
    }
    // Parquet is as reproducible, and another benchmark.
    let (pa, pb) = (TempDir::new("benchpq1"), TempDir::new("benchpq2"));
    let hpa = make(&pa.0, &["--jobs", "1", "--format", "parquet"])["hash"].as_str().unwrap().to_string();
    let hpb = make(&pb.0, &["--jobs", "2", "--format", "parquet"])["hash"].as_str().unwrap().to_string();
    assert_eq!(hpa, hpb);
    assert_ne!(hpa, ha);
    assert!(pa.0.join("S7_U0_seed1.parquet").exists());
    // Any change to a data file changes the name.
    let c = TempDir::new("bench3");
    let hc = make(&c.0, &["--set", "material.mass_kg_per_m=400"])["hash"].as_str().unwrap().to_string();
    assert_ne!(hc, ha);
}

fn write_alarms(
    dir: &TempDir,
    name: &str,
    runs: &[(String, Vec<(u64, String)>)],
    f: impl Fn(u64, &[(u64, String)]) -> Option<u8>,
) -> std::path::PathBuf {
    let mut s = String::from("run,tick,alarm\n");
    for (run, rows) in runs {
        for &(tick, _) in rows {
            if let Some(a) = f(tick, rows) {
                writeln!(s, "{run},{tick},{a}").unwrap();
            }
        }
    }
    dir.file(name, s.as_bytes())
}

#[test]
fn hand_made_alarm_files_give_exactly_the_expected_figures() {
    let d = TempDir::new("score");
    make(&d.0, &[]);
    let runs = rows(&d.0);
    let faulty: u64 = runs.iter().map(|(_, r)| r.iter().filter(|(_, l)| l != "U0").count() as u64).sum();
    let healthy: u64 = runs.iter().map(|(_, r)| r.iter().filter(|(_, l)| l == "U0").count() as u64).sum();
    let faulty_runs = runs.iter().filter(|(_, r)| r.iter().any(|(_, l)| l != "U0")).count() as u64;
    assert_eq!(faulty_runs, 16);
    let json = |o: Output| -> Value { serde_json::from_str(&ok(o)).unwrap() };

    let ones = write_alarms(&d, "ones.csv", &runs, |_, _| Some(1));
    let s = json(score(&d.0, &ones, &[]));
    let o = &s["overall"];
    assert_eq!((o["faulty_samples"].as_u64(), o["healthy_samples"].as_u64()), (Some(faulty), Some(healthy)));
    assert_eq!(o["detection_rate"], 1.0);
    assert_eq!(o["false_alarm_rate"], 1.0);
    assert_eq!((o["delay_mean_s"].as_f64(), o["delay_max_s"].as_f64()), (Some(0.0), Some(0.0)));
    assert_eq!((o["undetected_runs"].as_u64(), o["missed_detection_rate"].as_f64()), (Some(0), Some(0.0)));

    let zeros = write_alarms(&d, "zeros.csv", &runs, |_, _| Some(0));
    let s = json(score(&d.0, &zeros, &[]));
    let o = &s["overall"];
    assert_eq!((o["detection_rate"].as_f64(), o["false_alarm_rate"].as_f64()), (Some(0.0), Some(0.0)));
    assert!(o["delay_mean_s"].is_null() && o["delay_median_s"].is_null() && o["delay_max_s"].is_null());
    assert_eq!(
        (o["undetected_runs"].as_u64(), o["missed_detection_rate"].as_f64()),
        (Some(faulty_runs), Some(1.0))
    );
    assert_eq!(s["faults"]["U2"]["undetected_runs"], 2);

    // The truth shifted by 100 ticks (10 rows of 10 ms), alarm rows only: every faulty run is
    // found 0.1 s late, and its first 10 faulty rows are missed.
    let label_at =
        |tick: u64, rows: &[(u64, String)]| rows.iter().find(|(k, _)| *k == tick).map(|(_, l)| l.clone());
    let shifted = write_alarms(&d, "shifted.csv", &runs, |tick, rows| {
        let faulty = tick >= 100 && label_at(tick - 100, rows).is_some_and(|l| l != "U0");
        faulty.then_some(1)
    });
    let s = json(score(&d.0, &shifted, &[]));
    let o = &s["overall"];
    let hits = faulty - 10 * faulty_runs;
    // serde_json parses floats round-trip exact (its `float_roundtrip` feature): the same ratio.
    assert_eq!(o["detection_rate"].as_f64(), Some(hits as f64 / faulty as f64), "{o}");
    assert_eq!(o["false_alarm_rate"].as_f64(), Some(0.0));
    // Delays are differences of t_s values (5.101 − 5.001 is not 0.1 in binary): within rounding.
    for k in ["delay_mean_s", "delay_median_s", "delay_max_s"] {
        assert!((o[k].as_f64().unwrap() - 0.1).abs() < 1e-9, "{k}: {o}");
    }
    assert_eq!(o["undetected_runs"], 0);
    // Two consecutive: one row later.
    let s = json(score(&d.0, &shifted, &["--consecutive", "2"]));
    assert!((s["overall"]["delay_max_s"].as_f64().unwrap() - 0.11).abs() < 1e-9);
    // The markdown table and a plot.
    let plot = d.0.join("score.svg");
    let o = bin()
        .args(["score", "--data"])
        .arg(&d.0)
        .arg("--alarms")
        .arg(&shifted)
        .arg("--plot")
        .arg(&plot)
        .output()
        .unwrap();
    let table = ok(o);
    assert!(table.contains("| all | 18 | "), "{table}");
    assert!(std::fs::read_to_string(&plot).unwrap().contains("<svg"));
}

#[test]
fn bad_alarm_files_exit_2_naming_the_row_and_the_column() {
    let d = TempDir::new("scorebad");
    make(&d.0, &[]);
    let runs = rows(&d.0);
    let (run, first) = (&runs[0].0, runs[0].1[0].0);
    let cases: Vec<(&str, String, &str)> = vec![
        ("unknown-run", "run,tick,alarm\nS9_U0_seed1,9,1\n".into(), "row 1, column `run`"),
        (
            "off-grid",
            format!("run,tick,alarm\n{run},{first},1\n{run},{},0\n", first + 1),
            "row 2, column `tick`",
        ),
        ("past-end", format!("run,tick,alarm\n{run},99999999,1\n"), "row 1, column `tick`"),
        ("nan", format!("run,tick,alarm\n{run},{first},NaN\n"), "row 1, column `alarm`"),
        ("two", format!("run,tick,alarm\n{run},{first},2\n"), "row 1, column `alarm`"),
        ("duplicate", format!("run,tick,alarm\n{run},{first},1\n{run},{first},1\n"), "row 2, column `tick`"),
        ("wrong-column", format!("run,tick,alarms\n{run},{first},1\n"), "column `alarm`"),
        ("empty", String::new(), "empty"),
        ("header-only", "run,tick,alarm\n".into(), "empty"),
    ];
    for (name, text, needle) in cases {
        let p = d.file(&format!("{name}.csv"), text.as_bytes());
        let o = score(&d.0, &p, &[]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{name}: {err}");
        assert!(err.contains(needle), "{name}: `{err}` lacks `{needle}`");
        assert_eq!(err.lines().count(), 1, "{name}: {err}");
        assert!(o.stdout.is_empty(), "{name}");
    }
}

#[test]
fn parquet_files_read_in_pandas_and_pyarrow_give_exactly_the_csv_values() {
    let d = TempDir::new("parquet");
    let (csv, pq) = (d.0.join("csv"), d.0.join("pq"));
    for (out, format) in [(&csv, "csv"), (&pq, "parquet")] {
        let o = bin()
            .args([
                "batch",
                "--scenarios",
                "S7",
                "--faults",
                "U0,PL@0.5s",
                "--duration",
                "1.5s",
                "--format",
                format,
                "--out",
            ])
            .arg(out)
            .output()
            .unwrap();
        ok(o);
    }
    let m = manifest(&pq);
    assert!(m["runs"][1]["file"].as_str().unwrap().ends_with(".parquet"));
    let script = r#"
import sys, math
import pandas as pd, pyarrow.parquet as pq
csv_dir, pq_dir = sys.argv[1], sys.argv[2]
for stem in ["S7_U0_seed1", "S7_PL_seed1"]:
    a = pd.read_csv(f"{csv_dir}/{stem}.csv")
    b = pd.read_parquet(f"{pq_dir}/{stem}.parquet")
    t = pq.read_table(f"{pq_dir}/{stem}.parquet")
    assert list(a.columns) == list(b.columns) == t.column_names, (list(a.columns), list(b.columns))
    assert len(a) == len(b) == t.num_rows == 1500, len(b)
    for c in a.columns:
        x, y = a[c].tolist(), b[c].tolist()
        if a[c].dtype.kind == "f":
            # pandas' default CSV float parser may round the last bit: compare with the
            # round-trip parser's values instead.
            x = [float(v) for v in pd.read_csv(f"{csv_dir}/{stem}.csv", dtype={c: str})[c]]
            assert all(math.copysign(1, p) == math.copysign(1, q) and p == q for p, q in zip(x, y)), c
        else:
            assert x == y, (c, x[:3], y[:3])
    assert b["fault"].iloc[-1] == ("PL" if "PL" in stem else "U0")
print("ok")
"#;
    let py = controller_support::venv_python();
    let o = Command::new(py).arg("-c").arg(script).arg(&csv).arg(&pq).output().unwrap();
    assert_eq!(ok(o).trim(), "ok");
    // `score` reads a Parquet dataset and a Parquet alarms file as it reads CSV.
    let alarms = d.0.join("alarms.parquet");
    let script = r#"
import sys, pyarrow as pa, pyarrow.parquet as pq
ticks = list(range(499, 1500))
pq.write_table(pa.table({"run": ["S7_PL_seed1"] * len(ticks), "tick": ticks, "alarm": [1] * len(ticks)}), sys.argv[1])
"#;
    ok(Command::new(controller_support::venv_python()).arg("-c").arg(script).arg(&alarms).output().unwrap());
    let s: Value = serde_json::from_str(&ok(score(&pq, &alarms, &[]))).unwrap();
    assert_eq!(s["faults"]["PL"]["delay_max_s"].as_f64(), Some(0.0), "{s}");
    assert_eq!(s["faults"]["PL"]["detection_rate"].as_f64(), Some(1.0), "{s}");
}

/// The fenced block after `<!-- example:NAME -->` in docs/benchmark.md.
fn doc_block(doc: &str, name: &str) -> String {
    let marker = format!("<!-- example:{name} -->");
    let at = doc.find(&marker).unwrap_or_else(|| panic!("docs/benchmark.md lacks {marker}"));
    let rest = &doc[at + marker.len()..];
    let start = rest.find("```").unwrap();
    let body = &rest[start..];
    let body = &body[body.find('\n').unwrap() + 1..];
    body[..body.find("```").unwrap()].to_string()
}

#[test]
fn the_worked_example_of_docs_benchmark_md() {
    let doc =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/benchmark.md")).unwrap();
    let d = TempDir::new("worked");
    for name in ["manifest.json", "X_U2_seed1.csv", "X_U2_seed2.csv", "X_U0_seed1.csv", "alarms.csv"] {
        d.file(name, doc_block(&doc, name).as_bytes());
    }
    let alarms = d.0.join("alarms.csv");
    let s: Value = serde_json::from_str(&ok(score(&d.0, &alarms, &[]))).unwrap();
    let o = &s["overall"];
    // Delays are differences of t_s values: within rounding; ratios are exact.
    let close = |v: &Value, x: f64| (v.as_f64().unwrap() - x).abs() < 1e-12;
    let exact = |v: &Value, x: f64| v.as_f64() == Some(x);
    // Hand-computed, as the document explains them.
    assert!(exact(&o["detection_rate"], 3.0 / 9.0), "{o}");
    assert!(exact(&o["false_alarm_rate"], 2.0 / 16.0), "{o}");
    for k in ["delay_mean_s", "delay_median_s", "delay_max_s"] {
        assert!(close(&o[k], 0.02), "{k}: {o}");
    }
    assert_eq!((o["undetected_runs"].as_u64(), o["faulty_runs"].as_u64()), (Some(1), Some(2)));
    assert!(exact(&o["missed_detection_rate"], 0.5));
    assert!(exact(&o["isolation_accuracy"], 2.0 / 3.0));
    assert!(exact(&s["faults"]["U2"]["false_alarm_rate"], 1.0 / 6.0));
    assert!(exact(&s["faults"]["U0"]["false_alarm_rate"], 0.1));
    let c = &s["confusion"];
    assert_eq!((c["U0"]["U1"].as_u64(), c["U0"]["U5"].as_u64()), (Some(1), Some(1)));
    assert_eq!((c["U2"]["U2"].as_u64(), c["U2"]["U3"].as_u64()), (Some(2), Some(1)));
    // The document's own expected block says the same.
    let expected: Value = serde_json::from_str(&doc_block(&doc, "expected")).unwrap();
    for (k, v) in expected.as_object().unwrap() {
        let got = if k == "consecutive" { &s[k] } else { &o[k] };
        assert!((got.as_f64().unwrap() - v.as_f64().unwrap()).abs() < 1e-12, "{k}: doc {v}, score {got}");
    }
    let s: Value = serde_json::from_str(&ok(score(&d.0, &alarms, &["--consecutive", "2"]))).unwrap();
    let o = &s["overall"];
    assert!(close(&o["detection_rate"], 1.0 / 9.0) && close(&o["false_alarm_rate"], 0.0), "{o}");
    assert!(close(&o["delay_max_s"], 0.03) && o["undetected_runs"] == 1, "{o}");
}
