//! The soak's PNG plots: samples per second, loop health of the node beside the same-window bare
//! loop, their deadline misses, and resources over the run. Every point drawn was measured: no
//! origin is made up (the time axis starts at the first measurement), and a second of sim time
//! the subscriber saw only part of (the first and the last) is left out rather than drawn as a
//! drop.

use super::report::{HealthPoint, Report};
use anyhow::Result;
use bus::wire::{P50, P99};
use plotters::prelude::*;
use std::path::Path;

/// Samples per second of sim time, for the seconds the subscriber saw from start to end.
pub fn samples(r: &Report, path: &Path) -> Result<()> {
    let per_s = (1_000_000_000 / r.tick_ns) as f64;
    let pts = complete_seconds(r);
    line_chart(
        path,
        "samples per second of sim time: received vs expected",
        "sim time [s]",
        "samples",
        // Expected first, so that the received line is drawn on top of it where they agree.
        &[("expected", pts.iter().map(|(t, _)| (*t, per_s)).collect(), RED), ("received", pts, BLUE)],
    )
}

/// (second, samples received) for every second of sim time wholly inside the ticks seen.
fn complete_seconds(r: &Report) -> Vec<(f64, f64)> {
    let Some(first) = r.first_sample_tick else { return vec![] };
    let per_s = (1_000_000_000 / r.tick_ns).max(1);
    let from = first.div_ceil(per_s) as usize;
    let to = ((r.last_sample_tick + 1) / per_s) as usize;
    (from..to.min(r.per_second_received.len())).map(|i| (i as f64, r.per_second_received[i] as f64)).collect()
}

/// Cumulative loop-health percentiles at each snapshot (µs), the node's beside the bare loop's.
pub fn health(r: &Report, path: &Path) -> Result<()> {
    let us = |f: &dyn Fn(&HealthPoint) -> u64| -> Vec<(f64, f64)> {
        r.health.iter().map(|h| (h.t_s, f(h) as f64 / 1e3)).collect()
    };
    let bare = |q: usize| -> Vec<(f64, f64)> {
        r.health.iter().filter_map(|h| h.bare.map(|b| (h.t_s, b.lateness_ns[q] as f64 / 1e3))).collect()
    };
    // The maximum (VM spikes of milliseconds) is in the report; it would flatten the rest here.
    line_chart(
        path,
        &format!(
            "loop health (cumulative percentiles), node and bare loop, snapshots every {}",
            super::markdown::figure(r.health_every_s, "s")
        ),
        "wall time [s]",
        "µs",
        &[
            ("node lateness p50", us(&|h| h.lateness_ns[P50]), BLUE),
            ("node lateness p99", us(&|h| h.lateness_ns[P99]), RED),
            ("bare loop lateness p50", bare(P50), CYAN),
            ("bare loop lateness p99", bare(P99), RGBColor(255, 140, 0)),
            ("node compute p99", us(&|h| h.compute_ns[P99]), GREEN),
            ("node cycle p99 − tick", us(&|h| h.cycle_ns[P99].saturating_sub(r.tick_ns)), MAGENTA),
        ],
    )
}

/// Deadlines missed between two snapshots, by the node and by the bare loop.
pub fn misses(r: &Report, path: &Path) -> Result<()> {
    let per = |f: &dyn Fn(&HealthPoint) -> Option<u64>| -> Vec<(f64, f64)> {
        r.health
            .windows(2)
            .filter_map(|w| Some((w[1].t_s, f(&w[1])?.saturating_sub(f(&w[0])?) as f64)))
            .collect()
    };
    line_chart(
        path,
        "deadlines missed since the snapshot before: node and bare loop",
        "wall time [s]",
        "misses",
        &[("node", per(&|h| Some(h.misses)), RED), ("bare loop", per(&|h| h.bare.map(|b| b.misses)), BLUE)],
    )
}

/// RSS (MiB) and open files of the node, the controller and the soak itself.
pub fn resources(r: &Report, path: &Path) -> Result<()> {
    let mut series = Vec::new();
    for (p, colour) in [("node", BLUE), ("controller", RED), ("soak", GREEN)] {
        series.push((
            format!("{p} RSS [MiB]"),
            r.resources
                .iter()
                .filter(|x| x.process == p)
                .map(|x| (x.t_s, x.rss_kib as f64 / 1024.0))
                .collect::<Vec<_>>(),
            colour,
        ));
        let light = RGBColor(colour.0 / 2 + 127, colour.1 / 2 + 127, colour.2 / 2 + 127);
        series.push((
            format!("{p} open files"),
            r.resources.iter().filter(|x| x.process == p).map(|x| (x.t_s, x.fds as f64)).collect(),
            light,
        ));
    }
    let named: Vec<Series<'_>> = series.iter().map(|(n, p, c)| (n.as_str(), p.clone(), *c)).collect();
    line_chart(path, "RSS and open files per process", "wall time [s]", "MiB / count", &named)
}

/// One named, coloured line of points.
type Series<'a> = (&'a str, Vec<(f64, f64)>, RGBColor);

/// A line chart with a dot at every measured point (so that a single snapshot shows); the axes
/// span the points (x from 0, y from 0 or the lowest value); an empty list still draws them.
fn line_chart(path: &Path, title: &str, x_label: &str, y_label: &str, series: &[Series<'_>]) -> Result<()> {
    crate::commands::plot::ensure_font()?;
    let root = BitMapBackend::new(path, (1000, 600)).into_drawing_area();
    root.fill(&WHITE)?;
    let all = series.iter().flat_map(|s| s.1.iter());
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64, 1.0f64);
    for (x, y) in all {
        if x.is_finite() && y.is_finite() {
            x0 = x0.min(*x);
            x1 = x1.max(*x);
            y0 = y0.min(*y);
            y1 = y1.max(*y);
        }
    }
    if !x0.is_finite() {
        (x0, x1) = (0.0, 1.0);
    }
    // A single point (or none) still gets a second of axis.
    x1 = x1.max(x0 + 1.0);
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1 + (x1 - x0) * 0.02, y0..(y1 * 1.1 + 1e-9))?;
    chart.configure_mesh().x_desc(x_label).y_desc(y_label).draw()?;
    for (name, pts, colour) in series {
        let c = *colour;
        chart
            .draw_series(LineSeries::new(pts.iter().copied(), c.stroke_width(2)))?
            .label(*name)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2)));
        chart.draw_series(pts.iter().map(|&p| Circle::new(p, 3, c.filled())))?;
    }
    chart.configure_series_labels().border_style(BLACK).background_style(WHITE.mix(0.8)).draw()?;
    root.present()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_whole_seconds_of_sim_time_are_plotted() {
        let mut r = super::super::report::tests_support::report(1_000_000);
        // Seen from tick 500 to tick 3199: seconds 1 and 2 are whole, 0 and 3 are partial.
        r.first_sample_tick = Some(500);
        r.last_sample_tick = 3199;
        r.per_second_received = vec![500, 1000, 1000, 200];
        assert_eq!(complete_seconds(&r), vec![(1.0, 1000.0), (2.0, 1000.0)]);
        r.first_sample_tick = None;
        assert!(complete_seconds(&r).is_empty());
    }
}
