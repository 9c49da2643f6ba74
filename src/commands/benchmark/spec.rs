//! What benchmark v1 is: its scenario, faults, seeds, run length, row period and onsets, as a
//! function of `--scale`. Everything here is fixed by the version; changing it makes another
//! benchmark (and another hash).

use anyhow::{Result, bail};
use sim_core::fault::FaultKind;
use sim_core::{FaultSpec, Scenario};

/// Scenario S7 (run-up with loading to rated load by 9 s, then steady): one operating point
/// after the run-up, as a continuously running face.
pub const SCENARIO: &str = "S7";
/// The classes: healthy, then each fault at its default magnitude.
pub const CLASSES: [&str; 9] = ["U0", "U1", "U2", "U3", "U4", "U5", "U6", "PS", "PL"];
/// Every 10th 1 ms tick is kept: 100 rows per second.
pub const EVERY: u64 = 10;
/// Training seeds are 1..=K, test seeds 1001..=1000 + K.
pub const TEST_SEED_BASE: u64 = 1000;

/// The sizes at one `--scale`.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct Sizes {
    pub scale: f64,
    /// Seeds per class and split.
    pub seeds_per_split: u64,
    pub duration_s: f64,
    /// Onsets are drawn uniformly from [lo, hi) s, on the row grid.
    pub onset_window_s: [f64; 2],
}

impl Sizes {
    pub fn of(scale: f64) -> Result<Self> {
        if !scale.is_finite() || scale <= 0.0 || scale > 100.0 {
            bail!("--scale {scale}: must be in (0, 100]");
        }
        let seeds_per_split = ((4.0 * scale).round() as u64).max(1);
        // On the 10 ms row grid, at least 2 s.
        let duration_s = ((40.0 * scale * 100.0).round() / 100.0).max(2.0);
        Ok(Self {
            scale,
            seeds_per_split,
            duration_s,
            onset_window_s: [duration_s * 0.25, duration_s * 0.75],
        })
    }
}

/// One run of the benchmark.
#[derive(Debug, Clone)]
pub struct BenchRun {
    pub split: &'static str,
    pub class: &'static str,
    pub seed: u64,
    /// The onset tick (a row's tick: `onset_tick + 1` is a multiple of [`EVERY`]); `None` for U0.
    pub onset_tick: Option<u64>,
}

/// splitmix64: a fixed, documented mixer (docs/benchmark.md), so onsets never depend on a
/// library's random-number algorithm.
pub fn splitmix64(mut x: u64) -> u64 {
    x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    x ^ (x >> 31)
}

/// The onset tick of class index `class` (1-based for faults) at `seed`: a row of the window
/// [lo, hi), u = splitmix64(seed · 16 + class) / 2⁶⁴.
pub fn onset_tick(sizes: &Sizes, class: usize, seed: u64, tick_ns: u64) -> u64 {
    let rows_per_s = 1.0e9 / (tick_ns as f64 * EVERY as f64);
    let lo = (sizes.onset_window_s[0] * rows_per_s).round() as u64;
    let hi = (sizes.onset_window_s[1] * rows_per_s).round() as u64;
    let u = splitmix64(seed.wrapping_mul(16).wrapping_add(class as u64));
    let row = lo + u % (hi - lo).max(1);
    // Row r (from 1) holds tick r·EVERY − 1.
    row * EVERY - 1
}

/// The runs in a fixed order: split (train, test), class, seed.
pub fn plan(sizes: &Sizes, tick_ns: u64) -> Vec<BenchRun> {
    let mut out = Vec::new();
    for (split, base) in [("train", 0), ("test", TEST_SEED_BASE)] {
        for (c, class) in CLASSES.iter().enumerate() {
            for s in 1..=sizes.seeds_per_split {
                let seed = base + s;
                let onset_tick = (c > 0).then(|| onset_tick(sizes, c, seed, tick_ns));
                out.push(BenchRun { split, class, seed, onset_tick });
            }
        }
    }
    out
}

impl BenchRun {
    /// The file stem, as `batch` names it: `S7_U2_seed1001`.
    pub fn stem(&self) -> String {
        format!("{SCENARIO}_{}_seed{}", self.class, self.seed)
    }

    /// The run's fault, injected at tick 0 with its onset as activation time.
    pub fn faults(&self, tick_ns: u64) -> Result<Vec<FaultSpec>> {
        let Some(k) = self.onset_tick else { return Ok(vec![]) };
        let kind: FaultKind = self.class.parse().map_err(anyhow::Error::msg)?;
        // The fault acts from the start of tick k: its row (the state after tick k) is faulty.
        Ok(vec![FaultSpec::new(kind, k * tick_ns)])
    }

    pub fn scenario(&self) -> Scenario {
        SCENARIO.parse().expect("S7 exists")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn onsets_lie_on_the_row_grid_inside_the_window() {
        let s = Sizes::of(1.0).unwrap();
        assert_eq!(s.seeds_per_split, 4);
        assert_eq!(s.duration_s, 40.0);
        for r in plan(&s, 1_000_000) {
            if let Some(k) = r.onset_tick {
                assert_eq!((k + 1) % EVERY, 0);
                let t = (k + 1) as f64 * 1e-3;
                assert!((10.0..30.0).contains(&t), "{t}");
            }
        }
        assert_eq!(plan(&s, 1_000_000).len(), 2 * 9 * 4);
        assert!(Sizes::of(0.0).is_err() && Sizes::of(f64::NAN).is_err());
        assert_eq!(Sizes::of(0.05).unwrap().duration_s, 2.0);
    }
}
