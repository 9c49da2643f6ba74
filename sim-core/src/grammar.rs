//! The command-line grammar shared by every tool (DESIGN.md): durations `40s`, `250ms`, `30m`,
//! `1h` (a bare number is seconds), seed lists `1..3` (inclusive) or `1,5,9`.

use crate::Error;

/// Parses a duration into integer nanoseconds.
pub fn parse_duration_ns(s: &str) -> Result<u64, Error> {
    let t = s.trim();
    let (num, scale) = if let Some(n) = t.strip_suffix("ms") {
        (n, 1.0e6)
    } else if let Some(n) = t.strip_suffix("us") {
        (n, 1.0e3)
    } else if let Some(n) = t.strip_suffix('s') {
        (n, 1.0e9)
    } else if let Some(n) = t.strip_suffix('m') {
        (n, 60.0e9)
    } else if let Some(n) = t.strip_suffix('h') {
        (n, 3600.0e9)
    } else {
        (t, 1.0e9)
    };
    let v: f64 = num.trim().parse().map_err(|_| Error::NotADuration { text: s.to_string() })?;
    let ns = v * scale;
    if !(0.0..=1.0e18).contains(&ns) {
        return Err(Error::DurationOutOfRange { text: s.to_string() });
    }
    Ok(ns.round() as u64)
}

/// Parses `1..3` (inclusive) or `1,5,9` into seeds.
pub fn parse_seeds(s: &str) -> Result<Vec<u64>, Error> {
    let bad = || Error::NotASeedList { text: s.to_string() };
    if let Some((a, b)) = s.split_once("..") {
        let a: u64 = a.trim().parse().map_err(|_| bad())?;
        let b: u64 = b.trim().parse().map_err(|_| bad())?;
        if b < a || b - a >= 100_000 {
            return Err(Error::SeedRange { text: s.to_string() });
        }
        return Ok((a..=b).collect());
    }
    let seeds: Result<Vec<u64>, _> = s.split(',').map(|x| x.trim().parse::<u64>()).collect();
    let seeds = seeds.map_err(|_| bad())?;
    if seeds.is_empty() { Err(bad()) } else { Ok(seeds) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn durations() {
        assert_eq!(parse_duration_ns("40s"), Ok(40_000_000_000));
        assert_eq!(parse_duration_ns("250ms"), Ok(250_000_000));
        assert_eq!(parse_duration_ns("30m"), Ok(1_800_000_000_000));
        assert_eq!(parse_duration_ns("1h"), Ok(3_600_000_000_000));
        assert_eq!(parse_duration_ns("12.5"), Ok(12_500_000_000));
        assert_eq!(parse_duration_ns("-1s"), Err(Error::DurationOutOfRange { text: "-1s".into() }));
        assert_eq!(
            parse_duration_ns("abc").unwrap_err().to_string(),
            "`abc` is not a duration (e.g. 40s, 250ms, 30m, 1h)"
        );
        assert!(parse_duration_ns("nan").is_err());
    }

    #[test]
    fn seeds() {
        assert_eq!(parse_seeds("1..3"), Ok(vec![1, 2, 3]));
        assert_eq!(parse_seeds("1,5,9"), Ok(vec![1, 5, 9]));
        assert_eq!(
            parse_seeds("3..1").unwrap_err().to_string(),
            "seed range `3..1` must run upwards and hold at most 100000 seeds"
        );
        assert!(parse_seeds("x").is_err());
    }
}
