//! Transducer faults beyond noise (docs/model.md §13, "Transducer faults"): stuck-at (TS), bias
//! (TB), drift (TD), dropout (TF, the sample-and-hold freezes) and spikes (TP), each on one
//! channel. They act on the sampled value x + σ·z before the converter's clamp and quantiser,
//! and only on their own channel: every channel still draws its one normal number per instant,
//! so the noise streams stay aligned with a healthy run of the same seed.

use crate::fault::{FaultKind, FaultTable};
use crate::transducers::CHANNELS;

/// Fraction of sampling instants that carry a spike under TP.
pub const SPIKE_PROBABILITY: f64 = 0.005;

/// What the faults do to one channel at one sampling instant (all neutral by default).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ChannelFault {
    /// TS: (activation r, stuck value in per unit): y ← (1 − r)·y + r·value·reference.
    pub stuck: Option<(f64, f64)>,
    /// TB + TD: offset in per unit of the reference.
    pub offset: Option<f64>,
    /// TF: keep the held value.
    pub frozen: bool,
    /// TP: spike height in per unit (the instant's draw decides whether one occurs).
    pub spike: Option<f64>,
}

impl ChannelFault {
    /// The faulty value of `y` (a channel of reference `reference`); `None` = hold the last one.
    /// `draw` is the instant's uniform number in [0, 1) for spikes.
    pub fn apply(&self, y: f64, reference: f64, draw: f64) -> Option<f64> {
        if self.frozen {
            return None;
        }
        let mut y = y;
        if let Some((r, value)) = self.stuck {
            y = (1.0 - r) * y + r * value * reference;
        }
        if let Some(o) = self.offset {
            y += o * reference;
        }
        if let Some(h) = self.spike
            && draw < SPIKE_PROBABILITY
        {
            // Half the spikes up, half down: the draw's position inside the spike band.
            let sign = if draw < 0.5 * SPIKE_PROBABILITY { 1.0 } else { -1.0 };
            y += sign * h * reference;
        }
        Some(y)
    }

    pub fn is_neutral(&self) -> bool {
        *self == Self::default()
    }
}

/// The channel faults of `table` at time `t_ns`, per channel.
pub fn at(table: &FaultTable, t_ns: u64) -> [ChannelFault; CHANNELS] {
    let mut out = [ChannelFault::default(); CHANNELS];
    for kind in [
        FaultKind::SensorStuck,
        FaultKind::SensorBias,
        FaultKind::SensorDrift,
        FaultKind::SensorDropout,
        FaultKind::SensorSpikes,
    ] {
        let Some(f) = table.get(kind) else { continue };
        let Some(c) = f.target.channel().filter(|&c| c < CHANNELS) else { continue };
        if !f.activation.is_active(t_ns) {
            continue;
        }
        let r = f.activation.value(t_ns);
        let cf = &mut out[c];
        match kind {
            FaultKind::SensorStuck => cf.stuck = Some((r, f.magnitude)),
            FaultKind::SensorBias => *cf.offset.get_or_insert(0.0) += r * f.magnitude,
            FaultKind::SensorDrift => {
                let elapsed_s = (t_ns - f.activation.onset_ns) as f64 * 1.0e-9;
                *cf.offset.get_or_insert(0.0) += r * f.magnitude * elapsed_s;
            }
            FaultKind::SensorDropout => cf.frozen = true,
            FaultKind::SensorSpikes => cf.spike = Some(r * f.magnitude),
            _ => unreachable!("only the transducer kinds are listed"),
        }
    }
    out
}

/// A uniform number in [0, 1) for (seed, channel, instant), counter-based (SplitMix64) so that
/// spikes need no stream of their own to save in snapshots and never move the noise streams.
pub fn spike_draw(seed: u64, channel: usize, t_ns: u64) -> f64 {
    let mut z = seed
        ^ (channel as u64).wrapping_mul(0xA24B_AED4_963E_E407)
        ^ t_ns.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fault::{FaultSpec, Target};

    #[test]
    fn each_fault_acts_on_its_own_channel_only() {
        let mut table = FaultTable::default();
        table.insert(FaultSpec::new(FaultKind::SensorBias, 0).at(Target::Channel(2)));
        table.insert(FaultSpec::new(FaultKind::SensorDropout, 0).at(Target::Channel(4)));
        let f = at(&table, 1_000);
        for c in [0, 1, 3, 5] {
            assert!(f[c].is_neutral(), "channel {c}: {:?}", f[c]);
        }
        assert_eq!(f[2].apply(1.0, 2.0, 0.9), Some(1.2));
        assert_eq!(f[4].apply(1.0, 2.0, 0.9), None);
    }

    #[test]
    fn drift_grows_linearly_and_spikes_have_their_rate() {
        let mut table = FaultTable::default();
        let mut d = FaultSpec::new(FaultKind::SensorDrift, 1_000_000_000).at(Target::Channel(0));
        d.magnitude = 0.02;
        table.insert(d);
        let f = at(&table, 11_000_000_000);
        assert!((f[0].offset.unwrap() - 0.2).abs() < 1e-12);
        let n = 200_000;
        let hits = (0..n).filter(|&k| spike_draw(7, 2, k * 1_000_000) < SPIKE_PROBABILITY).count();
        let rate = hits as f64 / n as f64;
        assert!((rate / SPIKE_PROBABILITY - 1.0).abs() < 0.1, "{rate}");
    }
}
