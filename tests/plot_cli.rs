//! `scraper-sim plot` end to end: synthetic dataset files in, PNG and SVG figures out.

use crate::cli_support;

use cli_support::*;
use std::fmt::Write as _;
use std::path::Path;
use std::process::{Command, Output};

const HEADER: &str = "tick,t_s,k_z,v_n_m_s,m_gn_nm,m_gp_nm,me0_nm,me1_nm,me2_nm,i0_a,i1_a,i2_a,\
w0_rad_s,w1_rad_s,w2_rad_s,f_max_n,f_min_n,v_n_meas_m_s,m_gn_meas_nm,m_gp_meas_nm,i0_meas_a,\
i1_meas_a,i2_meas_a,v_n_norm,m_gn_norm,m_gp_norm,fault,run_state,contactor0,contactor1,\
contactor2,trip0,trip1,trip2";

/// A small S8-like run: run-up at 1 s, load ramp, and a fault that scales speed and torque.
fn write_dataset(dir: &Path, fault: &str, scale: f64) {
    let mut s = String::from(HEADER);
    s.push('\n');
    for i in 0..200 {
        let t = i as f64 * 0.2;
        let on = (1.0..34.0).contains(&t);
        let k_z = ((t - 1.0) / 8.0).clamp(0.0, 1.0);
        let v = if on { 1.1 * scale * (1.0 - (-(t - 1.0) / 0.8).exp()) } else { 0.0 };
        let m_gn = if on { (8000.0 + 12000.0 * k_z) / scale } else { 0.0 };
        let m_gp = if on { (4000.0 + 9000.0 * k_z) / scale } else { 0.0 };
        let noise = ((i * 7919) % 13) as f64 / 13.0 - 0.5;
        let (vm, gm, pm) = (v + 0.02 * noise, m_gn + 500.0 * noise, m_gp + 300.0 * noise);
        writeln!(
            s,
            "{i},{t},{k_z},{v},{m_gn},{m_gp},0,0,0,0,0,0,0,0,0,0,0,{vm},{gm},{pm},0,0,0,{},{},{},{fault},{},1,1,1,0,0,0",
            vm / 1.1,
            gm / 31430.0,
            pm / 15715.0,
            if on { "running" } else { "stopped" }
        )
        .unwrap();
    }
    std::fs::write(dir.join(format!("S8_{fault}_seed1.csv")), s).unwrap();
}

fn plot(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_scraper-sim")).arg("plot").args(args).output().expect("run scraper-sim")
}

fn assert_ok(out: &Output) {
    assert!(
        out.status.success(),
        "exit {:?}, stderr: {}",
        out.status.code(),
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn png_and_svg_figures() {
    let tmp = TempDir::new("ok");
    let dir = tmp.0.to_str().unwrap();
    write_dataset(&tmp.0, "U0", 1.0);
    write_dataset(&tmp.0, "U1", 0.93);

    let png = tmp.0.join("fig.png");
    let out = plot(&[dir, "--scenario", "S8", "--faults", "U0,U1", "--out", png.to_str().unwrap()]);
    assert_ok(&out);
    let bytes = std::fs::read(&png).unwrap();
    assert!(bytes.starts_with(b"\x89PNG\r\n\x1a\n"), "not a PNG");
    assert_eq!(&bytes[12..16], b"IHDR");
    let width = u32::from_be_bytes(bytes[16..20].try_into().unwrap());
    let height = u32::from_be_bytes(bytes[20..24].try_into().unwrap());
    assert_eq!((width, height), (1200, 900));
    let said = String::from_utf8_lossy(&out.stdout);
    assert!(said.starts_with("wrote ") && said.contains("fig.png") && said.contains("U0,U1"), "{said}");

    let svg = tmp.0.join("fig.svg");
    let out =
        plot(&[dir, "--scenario", "S8", "--faults", "U0,U1", "--measured", "--out", svg.to_str().unwrap()]);
    assert_ok(&out);
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.contains("<svg"), "not an SVG");
    assert!(text.contains("S8 U0 (healthy)"), "no healthy legend label");
    assert!(text.contains("S8 U1"), "no faulty legend label");
    assert!(text.contains("M_gp [N·m]") && text.contains("v_n [m/s]") && text.contains("t [s]"));
    assert!(text.contains("measured"), "title does not name the signal kind");

    let svg = tmp.0.join("norm.svg");
    let out =
        plot(&[dir, "--scenario", "S8", "--faults", "U0,U1", "--normalised", "--out", svg.to_str().unwrap()]);
    assert_ok(&out);
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.contains("M_gp [-]") && text.contains("normalised"));

    let out = plot(&[dir, "--scenario", "S8", "--faults", "U1", "--json", "--out", svg.to_str().unwrap()]);
    assert_ok(&out);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    assert_eq!(v["out"], svg.to_str().unwrap());
    assert_eq!(v["scenario"], "S8");
    assert_eq!(v["faults"], serde_json::json!(["U1"]));
}

#[test]
fn bad_input_exits_2_with_one_line() {
    let tmp = TempDir::new("bad");
    let dir = tmp.0.to_str().unwrap();
    write_dataset(&tmp.0, "U0", 1.0);
    let png = tmp.0.join("fig.png");
    let png = png.to_str().unwrap();

    let one_line_error = |out: &Output, needle: &str| {
        assert_eq!(out.status.code(), Some(2), "stderr: {}", String::from_utf8_lossy(&out.stderr));
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(err.trim_end().lines().count(), 1, "not one line: {err}");
        assert!(err.contains(needle), "`{needle}` not in: {err}");
    };

    // Missing dataset file: named, with the batch command to write it.
    let out = plot(&[dir, "--scenario", "S8", "--faults", "U0,U1", "--out", png]);
    one_line_error(&out, "S8_U1_seed1.csv");
    assert!(String::from_utf8_lossy(&out.stderr).contains("scraper-sim batch"));
    assert!(!Path::new(png).exists());

    // Unknown output extension.
    let out = plot(&[dir, "--scenario", "S8", "--faults", "U0", "--out", "fig.jpg"]);
    one_line_error(&out, ".jpg");

    // Missing column.
    std::fs::write(tmp.0.join("S8_U2_seed1.csv"), "t_s,v_n_m_s,m_gn_nm\n0,0,0\n").unwrap();
    let out = plot(&[dir, "--scenario", "S8", "--faults", "U2", "--out", png]);
    one_line_error(&out, "m_gp_nm");

    // Unparsable value: file, line and column.
    std::fs::write(tmp.0.join("S8_U3_seed1.csv"), "t_s,v_n_m_s,m_gn_nm,m_gp_nm\n0,0,0,0\n0.1,0,zz,0\n")
        .unwrap();
    let out = plot(&[dir, "--scenario", "S8", "--faults", "U3", "--out", png]);
    one_line_error(&out, "S8_U3_seed1.csv: line 3, column `m_gn_nm`");
}
