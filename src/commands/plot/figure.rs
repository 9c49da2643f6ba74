//! Drawing the figure: title, a legend strip, and three stacked panels (M_gp, M_gn, v_n over t).

use super::data::{Table, decimate};
use super::{Format, SIZE};
use anyhow::{Result, anyhow};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;
use std::sync::Once;

/// The bundled font (DejaVu Sans), so figures need no system fonts.
static FONT: &[u8] = include_bytes!(concat!(env!("CARGO_MANIFEST_DIR"), "/assets/fonts/DejaVuSans.ttf"));
const FAMILY: &str = "sans-serif";

/// One overlaid run.
pub struct Run {
    pub label: String,
    pub healthy: bool,
    pub table: Table,
}

pub struct Figure {
    pub title: String,
    pub axis_labels: [&'static str; 3],
    /// Thicker lines (smooth true values); measured signals are noisy and drawn thin.
    pub thick: bool,
    pub runs: Vec<Run>,
}

const HEALTHY: RGBColor = RGBColor(31, 119, 180);
const FAULTY: [RGBColor; 7] = [
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];

/// Time bins for min/max decimation (about two per horizontal pixel of a panel).
const BUCKETS: usize = 2000;

pub(crate) fn register_font() -> Result<()> {
    static ONCE: Once = Once::new();
    let mut ok = true;
    ONCE.call_once(|| ok = plotters::style::register_font(FAMILY, FontStyle::Normal, FONT).is_ok());
    if ok { Ok(()) } else { Err(anyhow!("the bundled font DejaVuSans.ttf is invalid")) }
}

/// Draws `fig` into `out` as PNG or SVG.
pub fn render(fig: &Figure, out: &Path, format: Format) -> Result<()> {
    register_font()?;
    let werr = |e: String| anyhow!("cannot draw {}: {e}", out.display());
    match format {
        Format::Png => {
            let root = BitMapBackend::new(out, SIZE).into_drawing_area();
            draw(fig, &root).map_err(werr)?;
            root.present().map_err(|e| werr(e.to_string()))?;
        }
        Format::Svg => {
            let root = SVGBackend::new(out, SIZE).into_drawing_area();
            draw(fig, &root).map_err(werr)?;
            root.present().map_err(|e| werr(e.to_string()))?;
        }
    }
    Ok(())
}

fn colour(fig: &Figure, i: usize) -> RGBColor {
    let faulty_before = fig.runs[..i].iter().filter(|r| !r.healthy).count();
    if fig.runs[i].healthy { HEALTHY } else { FAULTY[faulty_before % FAULTY.len()] }
}

/// Finite min/max of `v`, padded by 5 %; a flat or empty signal gets a unit-sized range.
fn y_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let span = hi - lo;
    if span <= 1e-12 * lo.abs().max(1.0) {
        let pad = (lo.abs() * 0.1).max(1.0);
        return (lo - pad, hi + pad);
    }
    (lo - 0.05 * span, hi + 0.05 * span)
}

fn draw<DB: DrawingBackend>(fig: &Figure, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let root = root.titled(&fig.title, (FAMILY, 24)).map_err(e)?;

    // Legend strip: entries flow left to right, wrapping to a new row when full.
    let legend_style = TextStyle::from((FAMILY, 17).into_font()).pos(Pos::new(HPos::Left, VPos::Center));
    let (width, _) = root.dim_in_pixel();
    let (x_start, swatch, gap, row_h) = (100i32, 34i32, 30i32, 26i32);
    let mut places = Vec::with_capacity(fig.runs.len());
    let (mut x, mut row) = (x_start, 0i32);
    for run in &fig.runs {
        let (w, _) = root.estimate_text_size(&run.label, &legend_style).map_err(e)?;
        let entry = swatch + 8 + w as i32;
        if x > x_start && x + entry > width as i32 - 20 {
            x = x_start;
            row += 1;
        }
        places.push((x, row));
        x += entry + gap;
    }
    let legend_h = ((row + 1) * row_h + 8) as u32;
    let (legend, panels) = root.split_vertically(legend_h);
    for (i, (run, &(x, row))) in fig.runs.iter().zip(&places).enumerate() {
        let y = 4 + row * row_h + row_h / 2;
        let c = colour(fig, i);
        legend.draw(&PathElement::new(vec![(x, y), (x + swatch, y)], c.stroke_width(3))).map_err(e)?;
        legend.draw(&Text::new(run.label.clone(), (x + swatch + 8, y), legend_style.clone())).map_err(e)?;
    }

    let (t0, t1) = fig
        .runs
        .iter()
        .flat_map(|r| [r.table.t[0], r.table.t[r.table.t.len() - 1]])
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    let (t0, t1) = time_range(t0, t1);
    let stroke = if fig.thick { 2 } else { 1 };

    let areas = panels.split_evenly((3, 1));
    for (p, area) in areas.iter().enumerate() {
        let last = p == areas.len() - 1;
        let (y0, y1) = y_range(fig.runs.iter().flat_map(|r| r.table.y[p].iter().copied()));
        let mut chart = ChartBuilder::on(area)
            .margin_left(12)
            .margin_right(28)
            .margin_top(6)
            .margin_bottom(if last { 6 } else { 2 })
            .x_label_area_size(if last { 48 } else { 26 })
            .y_label_area_size(88)
            .build_cartesian_2d(t0..t1, y0..y1)
            .map_err(e)?;
        let mut mesh = chart.configure_mesh();
        mesh.y_desc(fig.axis_labels[p])
            .label_style((FAMILY, 14))
            .axis_desc_style((FAMILY, 17))
            .bold_line_style(RGBColor(215, 215, 215))
            .light_line_style(RGBColor(242, 242, 242))
            .max_light_lines(1)
            .y_labels(6)
            .x_labels(11)
            .x_label_formatter(&|v: &f64| format_tick(*v))
            .y_label_formatter(&|v: &f64| format_tick(*v));
        if last {
            mesh.x_desc("t [s]");
        }
        mesh.draw().map_err(e)?;
        for (i, run) in fig.runs.iter().enumerate() {
            // Noisy overlays: later runs slightly translucent so the ones below still show.
            let alpha = if fig.thick || i == 0 { 1.0 } else { 0.75 };
            let style = colour(fig, i).mix(alpha).stroke_width(stroke);
            for seg in decimate(&run.table.t, &run.table.y[p], t0, t1, BUCKETS) {
                if stroke > 1 {
                    // The bitmap backend joins a wide polyline's segments with unlimited miters:
                    // a signal faster than the pixels (a mesh ripple) zig-zags between its bins'
                    // minima and maxima and would spike far past its data. Lone segments have no joins.
                    let pieces = seg.windows(2).map(|w| PathElement::new(vec![w[0], w[1]], style));
                    chart.draw_series(pieces).map_err(e)?;
                } else {
                    chart.draw_series(LineSeries::new(seg, style)).map_err(e)?;
                }
            }
        }
    }
    Ok(())
}

/// The data's time span, widened to whole seconds when that adds little (39.999 s → 40 s).
fn time_range(t0: f64, t1: f64) -> (f64, f64) {
    if t1.partial_cmp(&t0) != Some(std::cmp::Ordering::Greater) {
        return (t0, t0 + 1.0);
    }
    let (a, b) = (t0.floor(), t1.ceil());
    if (t0 - a) + (b - t1) <= 0.02 * (t1 - t0) { (a, b) } else { (t0, t1) }
}

/// Tick labels without float noise: integers as integers, otherwise up to 3 significant decimals.
fn format_tick(v: f64) -> String {
    if v.abs() < 1e-12 {
        return "0".to_string();
    }
    let a = v.abs();
    if !(1e-3..1e5).contains(&a) {
        return format!("{v:.1e}");
    }
    if (v - v.round()).abs() < 1e-9 * a.max(1.0) {
        return format!("{}", v.round() as i64);
    }
    let decimals = (3 - a.log10().floor() as i32 - 1).clamp(0, 6) as usize;
    let s = format!("{v:.decimals$}");
    if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks() {
        assert_eq!(format_tick(0.0), "0");
        assert_eq!(format_tick(15000.0), "15000");
        assert_eq!(format_tick(0.25), "0.25");
        assert_eq!(format_tick(1.5), "1.5");
        assert_eq!(format_tick(-0.2), "-0.2");
        assert_eq!(format_tick(5.0), "5");
        assert_eq!(format_tick(0.30000000000000004), "0.3");
        assert_eq!(time_range(0.0, 39.999), (0.0, 40.0));
        assert_eq!(time_range(0.0, 0.19), (0.0, 0.19));
    }

    #[test]
    fn ranges() {
        assert_eq!(y_range([1.0, 1.0].into_iter()), (0.0, 2.0));
        assert_eq!(y_range([f64::NAN].into_iter()), (-1.0, 1.0));
        let (lo, hi) = y_range([0.0, 10.0].into_iter());
        assert!((lo + 0.5).abs() < 1e-12 && (hi - 10.5).abs() < 1e-12);
    }
}
