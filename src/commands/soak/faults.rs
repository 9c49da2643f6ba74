//! The random faults of a soak: their rate (`--fault-rate`), a Poisson process of injection times
//! from the seed, and one injection through a `scraper-hmi` process (a peer like any operator's).

use super::rig::Plan;
use anyhow::Result;
use rand::RngExt;
use std::time::Duration;

/// `N/min` → faults per second.
pub fn parse_rate(s: &str) -> Result<f64> {
    let bad = || anyhow::anyhow!("--fault-rate `{s}`: expected N/s, N/min or N/h (e.g. 1/min), or 0");
    if s.trim() == "0" {
        return Ok(0.0);
    }
    let (n, unit) = s.split_once('/').ok_or_else(bad)?;
    let n: f64 = n.trim().parse().map_err(|_| bad())?;
    let per = match unit.trim() {
        "s" => 1.0,
        "min" | "m" => 60.0,
        "h" => 3600.0,
        _ => return Err(bad()),
    };
    if !n.is_finite() || !(0.0..=10.0 * per).contains(&n) {
        return Err(bad());
    }
    Ok(n / per)
}

pub fn next_after(rng: &mut rand::rngs::ChaCha8Rng, rate: f64, now: Duration) -> Duration {
    if rate <= 0.0 {
        return Duration::MAX;
    }
    let u: f64 = rng.random::<f64>().max(1e-12);
    now + Duration::from_secs_f64(-libm::log(u) / rate)
}

/// One random fault through a `scraper-hmi` process (a peer like any operator's).
pub async fn inject(plan: &Plan, rng: &mut rand::rngs::ChaCha8Rng, t_s: f64) -> super::report::Injection {
    const FAULTS: [&str; 7] = ["U1", "U2", "U3", "U4", "U5", "U6", "PL"];
    let id = FAULTS[rng.random_range(0..FAULTS.len())];
    let for_s = rng.random_range(2.0..8.0f64);
    let out = tokio::process::Command::new(&plan.hmi)
        .args([
            "--instance",
            &plan.instance,
            "--json",
            "fault",
            "inject",
            id,
            "--for",
            &format!("{for_s:.1}s"),
        ])
        .output()
        .await;
    let (accepted, tick, detail) = match out {
        Ok(o) => {
            let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap_or_default();
            (
                v["accepted"] == true,
                v["tick"].as_u64(),
                v["reason"].as_str().or(v["error"].as_str()).map(str::to_string),
            )
        }
        Err(e) => (false, None, Some(e.to_string())),
    };
    super::report::Injection { t_s, id, for_s, accepted, tick, detail }
}

#[cfg(test)]
mod tests {
    use super::parse_rate;

    #[test]
    fn fault_rates() {
        assert_eq!(parse_rate("1/min").unwrap(), 1.0 / 60.0);
        assert_eq!(parse_rate("6/h").unwrap(), 6.0 / 3600.0);
        assert_eq!(parse_rate("0").unwrap(), 0.0);
        assert!(parse_rate("fast").is_err());
        assert!(parse_rate("1/week").is_err());
        assert!(parse_rate("nan/s").is_err());
    }
}
