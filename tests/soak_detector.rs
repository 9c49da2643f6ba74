//! `scraper-sim soak --detector CMD` with the example detector (examples/python/detector.py on
//! the official iceoryx2 binding): the live figures against `truth` equal those `score` gives
//! offline on the same session's recording (`replay --out` writes its data and the recorded
//! verdicts as alarms.csv), field for field.

use crate::node_support;
use crate::soak_support;

use node_support::bin;
use soak_support::Scratch;
use std::path::Path;

#[test]
fn live_detector_figures_agree_with_score_on_the_recording() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let py = root.join(".venv/bin/python");
    assert!(py.exists(), "{} missing: run scripts/setup-python.sh", py.display());
    let detector = format!(
        "{} {} --instance {{instance}}",
        py.display(),
        root.join("examples/python/detector.py").display()
    );
    let s = Scratch::new("detector");
    let mut soak =
        s.soak(&["--duration", "20s", "--fault-rate", "6/min", "--seed", "3", "--detector", &detector]);
    let status = soak.wait_exit();
    let out = soak.stdout();
    assert!(status.success(), "soak failed: {status}\n{}\n{out}", soak.stderr());
    assert!(out.contains("detector: "), "{out}");
    let r = s.report_json();
    let live = &r["detector"];
    assert!(live["verdicts"].as_u64().unwrap() > 10_000, "{live}");
    assert_eq!(live["missing_truth"], 0, "{live}");

    let data = s.report.join("offline");
    let replay =
        bin().arg("replay").arg(s.report.join("session.rec")).arg("--out").arg(&data).output().unwrap();
    let text = String::from_utf8_lossy(&replay.stdout);
    assert!(replay.status.success(), "{text}{}", String::from_utf8_lossy(&replay.stderr));
    assert!(text.contains(&format!("{} detector verdicts recorded", live["verdicts"])), "{text}\n{live}");
    let score = bin()
        .args(["score", "--json", "--data"])
        .arg(&data)
        .arg("--alarms")
        .arg(data.join("alarms.csv"))
        .output()
        .unwrap();
    assert!(score.status.success(), "{}", String::from_utf8_lossy(&score.stderr));
    let offline: serde_json::Value = serde_json::from_slice(&score.stdout).expect("score --json");
    // Same rows, same alarms, same metrics code: the same figures, exactly.
    for key in ["overall", "faults", "confusion"] {
        assert_eq!(
            live["score"][key], offline[key],
            "{key}: live {} offline {}",
            live["score"][key], offline[key]
        );
    }
    let o = &offline["overall"];
    assert_eq!(
        o["faulty_samples"].as_u64().unwrap() + o["healthy_samples"].as_u64().unwrap(),
        live["last_tick"].as_u64().unwrap() + 1,
        "every tick of the session scored"
    );
}
