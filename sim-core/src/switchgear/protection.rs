//! The protection relay of one drive: short-circuit, overload (thermal I²t or definite-time,
//! paper eq. 36) and asymmetry. A trip latches with its cause until reset.

use crate::params::{OverloadModel, Params};
use serde::{Deserialize, Serialize};

/// What tripped a drive.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum TripKind {
    ShortCircuit,
    Overload,
    Asymmetry,
    EStop,
    Undervoltage,
    Watchdog,
}

impl TripKind {
    /// The name used in datasets and on the wire.
    pub fn name(self) -> &'static str {
        match self {
            Self::ShortCircuit => "short_circuit",
            Self::Overload => "overload",
            Self::Asymmetry => "asymmetry",
            Self::EStop => "estop",
            Self::Undervoltage => "undervoltage",
            Self::Watchdog => "watchdog",
        }
    }

    /// Wire code: 0 = none, then in declaration order.
    pub fn code(self) -> u8 {
        self as u8 + 1
    }

    pub fn from_code(code: u8) -> Option<Self> {
        [Self::ShortCircuit, Self::Overload, Self::Asymmetry, Self::EStop, Self::Undervoltage, Self::Watchdog]
            .get(usize::from(code).checked_sub(1)?)
            .copied()
    }
}

/// A latched trip: which drive, which protection, the measured value and the tick.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Trip {
    pub drive: u8,
    pub kind: TripKind,
    /// The measured value that tripped it: A for currents, A² for the thermal image, the
    /// asymmetry ratio, V for undervoltage, 0 for e-stop and watchdog.
    pub value: f64,
    pub tick: u64,
}

/// State and settings of one drive's relay.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProtectionRelay {
    pub short_circuit_a: f64,
    pub instantaneous_a: Option<f64>,
    pub model: OverloadModel,
    pub pickup_a: f64,
    /// Thermal image θ (A²).
    pub thermal_a2: f64,
    pub thermal_tau_s: f64,
    /// Time all phases have been above the pickup (definite-time overload), s.
    pub overcurrent_s: f64,
    pub definite_time_s: f64,
    pub asymmetry_ratio: f64,
    pub asymmetry_delay_s: f64,
    pub asymmetry_min_a: f64,
    /// Time the asymmetry condition has held, s.
    pub asymmetric_s: f64,
}

impl ProtectionRelay {
    pub fn new(p: &Params) -> Self {
        let pr = &p.protection;
        Self {
            short_circuit_a: pr.short_circuit_a,
            instantaneous_a: pr.instantaneous_enabled.then_some(pr.instantaneous_a),
            model: pr.overload_model,
            pickup_a: pr.overload_pickup_a,
            thermal_a2: 0.0,
            thermal_tau_s: pr.thermal_time_constant_s,
            overcurrent_s: 0.0,
            definite_time_s: pr.definite_time_s,
            asymmetry_ratio: pr.asymmetry_ratio,
            asymmetry_delay_s: pr.asymmetry_delay_s,
            asymmetry_min_a: pr.asymmetry_min_current_ratio * p.motor.rated_current_a,
            asymmetric_s: 0.0,
        }
    }

    /// One substep of `h_s`: the phase RMS values, the raw phase currents, whether the drive
    /// conducts. Returns the protection that trips, with its measured value.
    pub fn update(
        &mut self,
        h_s: f64,
        rms: [f64; 3],
        raw: [f64; 3],
        conducts: bool,
    ) -> Option<(TripKind, f64)> {
        let i_max = rms[0].max(rms[1]).max(rms[2]);
        let i_min = rms[0].min(rms[1]).min(rms[2]);
        // The thermal image runs (and cools) whether or not the drive conducts.
        self.thermal_a2 += h_s * (i_max * i_max - self.thermal_a2) / self.thermal_tau_s;
        if !conducts {
            self.overcurrent_s = 0.0;
            self.asymmetric_s = 0.0;
            return None;
        }
        if i_max >= self.short_circuit_a {
            return Some((TripKind::ShortCircuit, i_max));
        }
        if let Some(limit) = self.instantaneous_a {
            let peak = raw.iter().fold(0.0f64, |m, i| m.max(i.abs()));
            if peak >= limit {
                return Some((TripKind::ShortCircuit, peak));
            }
        }
        match self.model {
            OverloadModel::Thermal => {
                if self.thermal_a2 >= self.pickup_a * self.pickup_a {
                    return Some((TripKind::Overload, self.thermal_a2));
                }
            }
            OverloadModel::DefiniteTime => {
                self.overcurrent_s = if i_min >= self.pickup_a { self.overcurrent_s + h_s } else { 0.0 };
                if self.overcurrent_s >= self.definite_time_s - 0.5 * h_s {
                    return Some((TripKind::Overload, i_min));
                }
            }
        }
        let mean = (rms[0] + rms[1] + rms[2]) / 3.0;
        let ratio = if i_max > 0.0 { (i_max - i_min) / i_max } else { 0.0 };
        self.asymmetric_s = if mean > self.asymmetry_min_a && ratio >= self.asymmetry_ratio {
            self.asymmetric_s + h_s
        } else {
            0.0
        };
        if self.asymmetric_s >= self.asymmetry_delay_s - 0.5 * h_s {
            return Some((TripKind::Asymmetry, ratio));
        }
        None
    }

    /// The thermal image as a fraction of its trip level.
    pub fn thermal_fraction(&self) -> f64 {
        self.thermal_a2 / (self.pickup_a * self.pickup_a)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thermal_trip_time_matches_closed_form() {
        let p = Params::joy_bls();
        let mut r = ProtectionRelay::new(&p);
        let i = 7.2 * 268.0;
        let h = 0.5e-3;
        let mut t = 0.0;
        while r.update(h, [i; 3], [0.0; 3], true).is_none() {
            t += h;
            assert!(t < 100.0);
        }
        let want = -284.0 * (1.0 - (321.6f64 / i).powi(2)).ln();
        assert!((t / want - 1.0).abs() < 0.01, "{t} vs {want}");
    }

    #[test]
    fn trip_codes_round_trip() {
        for k in [TripKind::ShortCircuit, TripKind::Watchdog, TripKind::EStop] {
            assert_eq!(TripKind::from_code(k.code()), Some(k));
        }
        assert_eq!(TripKind::from_code(0), None);
        assert_eq!(TripKind::from_code(99), None);
    }
}
