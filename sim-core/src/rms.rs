//! One-cycle sliding RMS of a phase current (docs/model.md §10): the mean of i² over the last supply
//! cycle of substep samples, from t = 0 on (zeros before). The running sum is recomputed exactly
//! each time the window wraps, so rounding never accumulates over hours.

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SlidingRms {
    squares: Vec<f64>,
    next: usize,
    sum: f64,
}

impl SlidingRms {
    /// A window of `len` samples, all zero.
    pub fn new(len: usize) -> Self {
        Self { squares: vec![0.0; len], next: 0, sum: 0.0 }
    }

    pub fn push(&mut self, i: f64) {
        let sq = i * i;
        self.sum += sq - self.squares[self.next];
        self.squares[self.next] = sq;
        self.next += 1;
        if self.next == self.squares.len() {
            self.next = 0;
            self.sum = self.squares.iter().sum();
        }
    }

    pub fn rms(&self) -> f64 {
        libm::sqrt((self.sum / self.squares.len() as f64).max(0.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sine_rms_is_peak_over_root_two() {
        let mut r = SlidingRms::new(40);
        for k in 0..400 {
            r.push(100.0 * libm::sin(2.0 * std::f64::consts::PI * k as f64 / 40.0));
        }
        assert!((r.rms() - 100.0 / 2f64.sqrt()).abs() < 1e-9);
    }
}
