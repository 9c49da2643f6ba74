//! Reading the columns a figure needs from a dataset CSV, and min/max decimation for drawing.

use anyhow::{Context, Result, bail};
use std::path::Path;

/// The time column and the requested signal columns of one run.
#[derive(Debug, Clone)]
pub struct Table {
    pub t: Vec<f64>,
    /// One vector per requested column, in request order; NaN where a field is empty.
    pub y: Vec<Vec<f64>>,
}

/// The time column's name.
pub const TIME: &str = "t_s";

/// Reads `t_s` and `names` (looked up by header name) from the CSV at `path`.
///
/// Empty fields and `NaN` read as NaN (a gap in the line); anything else unparsable is an error
/// naming the file, line and column.
pub fn read_columns(path: &Path, names: &[&str]) -> Result<Table> {
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(true)
        .from_path(path)
        .with_context(|| format!("cannot read {}", path.display()))?;
    let headers = rdr.byte_headers().with_context(|| path.display().to_string())?.clone();
    let find = |name: &str| -> Result<usize> {
        match headers.iter().position(|h| trim_bytes(h) == name.as_bytes()) {
            Some(i) => Ok(i),
            None => bail!("{}: missing column `{name}` in the header", path.display()),
        }
    };
    let mut wanted = vec![(TIME, find(TIME)?)];
    for name in names {
        wanted.push((name, find(name)?));
    }
    let mut cols: Vec<Vec<f64>> = vec![Vec::new(); wanted.len()];
    let mut rec = csv::ByteRecord::new();
    loop {
        let more = rdr.read_byte_record(&mut rec).with_context(|| path.display().to_string())?;
        if !more {
            break;
        }
        let line = rec.position().map(|p| p.line()).unwrap_or(0);
        for (k, (name, idx)) in wanted.iter().enumerate() {
            let field = rec.get(*idx).unwrap_or(b"");
            let v = parse_field(field).ok_or_else(|| {
                anyhow::anyhow!(
                    "{}: line {line}, column `{name}`: cannot parse `{}` as a number",
                    path.display(),
                    String::from_utf8_lossy(field)
                )
            })?;
            if k == 0 && !v.is_finite() {
                bail!("{}: line {line}, column `{TIME}`: time must be a finite number", path.display());
            }
            cols[k].push(v);
        }
    }
    if cols[0].is_empty() {
        bail!("{}: no data rows", path.display());
    }
    let t = cols.remove(0);
    Ok(Table { t, y: cols })
}

fn trim_bytes(b: &[u8]) -> &[u8] {
    let s = b.iter().position(|c| !c.is_ascii_whitespace()).unwrap_or(b.len());
    let e = b.iter().rposition(|c| !c.is_ascii_whitespace()).map_or(s, |e| e + 1);
    &b[s..e]
}

fn parse_field(field: &[u8]) -> Option<f64> {
    let s = std::str::from_utf8(trim_bytes(field)).ok()?;
    if s.is_empty() {
        return Some(f64::NAN);
    }
    s.parse::<f64>().ok()
}

/// A decimation bin: its index, (row, y) of its lowest point, (row, y) of its highest.
type Bin = (usize, (usize, f64), (usize, f64));

/// Min/max decimation over `buckets` equal time bins of `[t0, t1]`: each bin keeps its lowest and
/// highest point in time order, so the drawn envelope (noise, spikes) is that of the full data.
/// Non-finite values break the line; the result is one point list per unbroken segment.
pub fn decimate(t: &[f64], y: &[f64], t0: f64, t1: f64, buckets: usize) -> Vec<Vec<(f64, f64)>> {
    let span = if t1 > t0 { t1 - t0 } else { 1.0 };
    let buckets = buckets.max(1);
    let mut segments = Vec::new();
    let mut seg: Vec<(f64, f64)> = Vec::new();
    let mut bin: Option<Bin> = None;
    let flush = |bin: &mut Option<Bin>, seg: &mut Vec<(f64, f64)>| {
        if let Some((_, (imin, ymin), (imax, ymax))) = bin.take() {
            if imin == imax {
                seg.push((t[imin], ymin));
            } else if imin < imax {
                seg.push((t[imin], ymin));
                seg.push((t[imax], ymax));
            } else {
                seg.push((t[imax], ymax));
                seg.push((t[imin], ymin));
            }
        }
    };
    for (i, (&ti, &yi)) in t.iter().zip(y).enumerate() {
        if !yi.is_finite() {
            flush(&mut bin, &mut seg);
            if !seg.is_empty() {
                segments.push(std::mem::take(&mut seg));
            }
            continue;
        }
        let b = (((ti - t0) / span) * buckets as f64).floor().clamp(0.0, (buckets - 1) as f64) as usize;
        match &mut bin {
            Some((cur, lo, hi)) if *cur == b => {
                if yi < lo.1 {
                    *lo = (i, yi);
                }
                if yi > hi.1 {
                    *hi = (i, yi);
                }
            }
            _ => {
                flush(&mut bin, &mut seg);
                bin = Some((b, (i, yi), (i, yi)));
            }
        }
    }
    flush(&mut bin, &mut seg);
    if !seg.is_empty() {
        segments.push(seg);
    }
    segments
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(name: &str, text: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("scraper-sim-plot-data-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("x.csv");
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn reads_by_name_and_reports_errors() {
        let ok = tmp("ok", "a,t_s,b\n1,0.0,2\n3,0.5, \n");
        let p = &ok;
        let t = read_columns(p, &["b", "a"]).unwrap();
        assert_eq!(t.t, vec![0.0, 0.5]);
        assert_eq!(t.y[0][0], 2.0);
        assert!(t.y[0][1].is_nan());
        assert_eq!(t.y[1], vec![1.0, 3.0]);

        let e = read_columns(p, &["c"]).unwrap_err().to_string();
        assert!(e.contains("missing column `c`"), "{e}");

        let bad = tmp("bad", "t_s,b\n0,1\n0.1,x1\n");
        let e = read_columns(&bad, &["b"]).unwrap_err().to_string();
        assert!(e.contains("line 3") && e.contains("`b`") && e.contains("x1"), "{e}");
        for p in [&ok, &bad] {
            let _ = std::fs::remove_dir_all(p.parent().unwrap());
        }
    }

    #[test]
    fn decimation_keeps_extremes_and_gaps() {
        let t: Vec<f64> = (0..1000).map(|i| i as f64 * 0.01).collect();
        let mut y: Vec<f64> = t.iter().map(|x| x.sin()).collect();
        y[500] = 7.0;
        y[600] = f64::NAN;
        let segs = decimate(&t, &y, 0.0, 10.0, 50);
        assert_eq!(segs.len(), 2);
        let n: usize = segs.iter().map(Vec::len).sum();
        assert!(n <= 2 * 51 + 2, "{n}");
        assert!(segs[0].iter().any(|&(_, v)| v == 7.0));
        // Few points: nothing lost.
        let segs = decimate(&t[..10], &y[..10], 0.0, 10.0, 2000);
        assert_eq!(segs[0].len(), 10);
    }
}
