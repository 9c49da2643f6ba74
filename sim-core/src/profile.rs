//! Piecewise-linear time profiles: the loading coefficient k_z and fault activation r(t).
//! Both are evaluated at each RK4 stage time, in integer nanoseconds.

use serde::{Deserialize, Serialize};

/// A linear ramp from `from` at `start_ns` to `to` at `end_ns`, constant outside.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Ramp {
    pub from: f64,
    pub to: f64,
    pub start_ns: u64,
    pub end_ns: u64,
}

impl Ramp {
    /// A constant value.
    pub const fn constant(v: f64) -> Self {
        Self { from: v, to: v, start_ns: 0, end_ns: 0 }
    }

    pub fn value(&self, t_ns: u64) -> f64 {
        if t_ns >= self.end_ns {
            self.to
        } else if t_ns <= self.start_ns {
            self.from
        } else {
            let x = (t_ns - self.start_ns) as f64 / (self.end_ns - self.start_ns) as f64;
            self.from + (self.to - self.from) * x
        }
    }

    /// A new ramp from the current value at `now_ns` to `target` over `duration_ns`.
    pub fn retarget(&self, now_ns: u64, target: f64, duration_ns: u64) -> Self {
        Self { from: self.value(now_ns), to: target, start_ns: now_ns, end_ns: now_ns + duration_ns }
    }
}

/// Activation r(t) ∈ [0, 1] of a fault: 0 before onset and from the end on, rising linearly over
/// the ramp (incipient) or at once (abrupt).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Activation {
    pub onset_ns: u64,
    /// `u64::MAX` = no end.
    pub end_ns: u64,
    /// 0 = abrupt.
    pub ramp_ns: u64,
}

impl Activation {
    pub const NEVER: Self = Self { onset_ns: u64::MAX, end_ns: u64::MAX, ramp_ns: 0 };

    pub fn is_active(&self, t_ns: u64) -> bool {
        t_ns >= self.onset_ns && t_ns < self.end_ns
    }

    pub fn value(&self, t_ns: u64) -> f64 {
        if !self.is_active(t_ns) {
            0.0
        } else if self.ramp_ns == 0 {
            1.0
        } else {
            ((t_ns - self.onset_ns) as f64 / self.ramp_ns as f64).min(1.0)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ramp_is_linear_and_clamped() {
        let r = Ramp { from: 0.0, to: 1.0, start_ns: 8, end_ns: 16 };
        assert_eq!(r.value(0), 0.0);
        assert_eq!(r.value(12), 0.5);
        assert_eq!(r.value(99), 1.0);
        let back = r.retarget(12, 0.0, 4);
        assert_eq!(back.value(14), 0.25);
    }

    #[test]
    fn activation_abrupt_and_incipient() {
        let a = Activation { onset_ns: 10, end_ns: 30, ramp_ns: 0 };
        assert_eq!((a.value(9), a.value(10), a.value(29), a.value(30)), (0.0, 1.0, 1.0, 0.0));
        let b = Activation { onset_ns: 10, end_ns: u64::MAX, ramp_ns: 10 };
        assert_eq!((b.value(15), b.value(25)), (0.5, 1.0));
    }
}
