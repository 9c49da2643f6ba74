//! `score`'s outputs: the markdown table and the per-fault bar plot.

use super::metrics::{Figures, Score};
use crate::commands::plot::{Format, figure::register_font, output_format};
use anyhow::{Result, anyhow};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::fmt::Write as _;
use std::path::Path;

fn pct(v: Option<f64>) -> String {
    v.map_or("–".into(), |v| format!("{:.2} %", 100.0 * v))
}

fn secs(v: Option<f64>) -> String {
    v.map_or("–".into(), |v| format!("{v:.3}"))
}

fn line(out: &mut String, name: &str, f: &Figures) {
    let _ = writeln!(
        out,
        "| {name} | {} | {} | {} | {} | {} | {} | {}/{} | {} | {} |",
        f.runs,
        pct(f.detection_rate),
        pct(f.false_alarm_rate),
        secs(f.delay_mean_s),
        secs(f.delay_median_s),
        secs(f.delay_max_s),
        f.undetected_runs,
        f.faulty_runs,
        pct(f.missed_detection_rate),
        pct(f.isolation_accuracy),
    );
}

/// The table: one line per fault and one for all runs; then the confusion matrix if any.
pub fn markdown(s: &Score) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "consecutive = {}\n", s.consecutive);
    out.push_str("| fault | runs | detection | false alarms | delay mean s | median s | max s | undetected | missed | isolation |\n");
    out.push_str("|---|---|---|---|---|---|---|---|---|---|\n");
    for (k, f) in &s.faults {
        line(&mut out, k, f);
    }
    line(&mut out, "all", &s.overall);
    if let Some(c) = &s.confusion {
        let mut cols: Vec<&String> = c.values().flat_map(|m| m.keys()).collect();
        cols.sort();
        cols.dedup();
        let _ = writeln!(out, "\nconfusion (alarmed samples; rows true, columns diagnosed)\n");
        let _ = writeln!(
            out,
            "| true \\ diagnosed | {} |",
            cols.iter().map(|s| s.as_str()).collect::<Vec<_>>().join(" | ")
        );
        let _ = writeln!(out, "|---|{}", "---|".repeat(cols.len()));
        for (t, m) in c {
            let cells: Vec<String> =
                cols.iter().map(|d| m.get(*d).copied().unwrap_or(0).to_string()).collect();
            let _ = writeln!(out, "| {t} | {} |", cells.join(" | "));
        }
    }
    out
}

/// Detection rate and false-alarm rate per fault as grouped bars, 0–100 %.
pub fn plot(s: &Score, out: &Path) -> Result<()> {
    let format = output_format(out)?;
    register_font()?;
    let werr = |e: String| anyhow!("cannot draw {}: {e}", out.display());
    let size = (1000, 500);
    match format {
        Format::Png => {
            let root = BitMapBackend::new(out, size).into_drawing_area();
            bars(s, &root).map_err(werr)?;
            root.present().map_err(|e| werr(e.to_string()))?;
        }
        Format::Svg => {
            let root = SVGBackend::new(out, size).into_drawing_area();
            bars(s, &root).map_err(werr)?;
            root.present().map_err(|e| werr(e.to_string()))?;
        }
    }
    Ok(())
}

fn bars<DB: DrawingBackend>(s: &Score, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let names: Vec<&String> = s.faults.keys().collect();
    let n = names.len().max(1);
    let mut chart = ChartBuilder::on(root)
        .caption("detection (blue) and false alarms (red) per fault", ("sans-serif", 20))
        .margin(15)
        .x_label_area_size(30)
        .y_label_area_size(50)
        .build_cartesian_2d(0.0..n as f64, 0.0..100.0)
        .map_err(e)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(n)
        .x_label_formatter(&|x| names.get(x.floor() as usize).map_or(String::new(), |s| s.to_string()))
        .y_desc("%")
        .draw()
        .map_err(e)?;
    for (i, f) in s.faults.values().enumerate() {
        let x = i as f64;
        let d = 100.0 * f.detection_rate.unwrap_or(0.0);
        let fa = 100.0 * f.false_alarm_rate.unwrap_or(0.0);
        chart.draw_series([Rectangle::new([(x + 0.15, 0.0), (x + 0.5, d)], BLUE.filled())]).map_err(e)?;
        chart.draw_series([Rectangle::new([(x + 0.5, 0.0), (x + 0.85, fa)], RED.filled())]).map_err(e)?;
    }
    Ok(())
}
