//! Transducers (docs/model.md §9): y = Q(clamp(x + σ_e·z)) at each sampling instant, held in between.
//!
//! Each channel draws from its own ChaCha8 stream keyed by (run seed, channel id) alone, one
//! normal draw per sampling instant, so that healthy and faulty runs of one seed see the same z.
//! The normal draw is Box–Muller with the pure-Rust libm's log and cos (not rand_distr, whose
//! ziggurat tail uses the platform's ln/exp), so samples are bit-identical across machines; the
//! six channels' draws are formed together by a vectorised port of those two (src/box_muller.rs).

use crate::box_muller;
use crate::params::Params;
use crate::transducer_faults::{self, ChannelFault};
use rand::rngs::ChaCha8Rng;
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

/// The six measured channels, in wire and CSV order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Channel {
    Mgn = 0,
    Mgp = 1,
    Vn = 2,
    I0 = 3,
    I1 = 4,
    I2 = 5,
}

pub const CHANNELS: usize = 6;

/// Channel names as used on the command line (`--channels v_n,m_gn`).
pub const CHANNEL_NAMES: [&str; CHANNELS] = ["m_gn", "m_gp", "v_n", "i0", "i1", "i2"];

/// Reference (σ_s and normalisation divisor) and range of one channel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChannelSpec {
    pub reference: f64,
    pub min: f64,
    pub max: f64,
}

/// The channel specs of a parameter set (docs/model.md §9's table).
pub fn channel_specs(p: &Params) -> [ChannelSpec; CHANNELS] {
    let m_n = p.motor.rated_torque_nm;
    let tq = p.gearbox.ratio * p.gearbox.efficiency * m_n;
    let v_ref = p.reference_speed_m_s();
    let i_n = p.motor.rated_current_a;
    let sym = |r: f64| ChannelSpec { reference: r, min: -2.0 * r, max: 2.0 * r };
    let cur = ChannelSpec { reference: i_n, min: 0.0, max: 8.0 * i_n };
    [sym(2.0 * tq), sym(tq), sym(v_ref), cur, cur, cur]
}

/// Where a channel's stream stands, enough to restore it bit for bit (snapshots).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct StreamPosition {
    pub word_pos: u128,
}

/// All transducers of the plant with their noise streams and held outputs.
#[derive(Debug)]
pub struct Transducers {
    specs: [ChannelSpec; CHANNELS],
    rngs: [ChaCha8Rng; CHANNELS],
    enabled: bool,
    noise_ratio: f64,
    steps: [f64; CHANNELS],
    held: [f64; CHANNELS],
    seed: u64,
}

impl Transducers {
    pub fn new(p: &Params, seed: u64) -> Self {
        let specs = channel_specs(p);
        let levels = libm::exp2(f64::from(p.transducers.resolution_bits));
        Self {
            specs,
            rngs: std::array::from_fn(|c| Self::stream(seed, c)),
            enabled: p.transducers.noise_enabled,
            noise_ratio: libm::pow(10.0, -p.transducers.snr_db / 20.0),
            steps: std::array::from_fn(|c| (specs[c].max - specs[c].min) / levels),
            held: [0.0; CHANNELS],
            seed,
        }
    }

    fn stream(seed: u64, channel: usize) -> ChaCha8Rng {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(channel as u64 + 1);
        rng
    }

    /// Samples every channel from the true values `x`; `sigma_multiplier` is U4–U6's effect.
    pub fn sample(&mut self, x: &[f64; CHANNELS], sigma_multiplier: &[f64; CHANNELS]) {
        self.sample_faulty(x, sigma_multiplier, &[ChannelFault::default(); CHANNELS], 0);
    }

    /// [`Self::sample`] at sim time `t_ns` with the transducer faults TS–TP of each channel
    /// (src/transducer_faults.rs); a neutral channel takes exactly the healthy path. Inlined, so
    /// that the simulation's AVX2 build of its tick builds this too (the rounding to a step is
    /// then an instruction sequence, not a call).
    #[inline(always)]
    pub fn sample_faulty(
        &mut self,
        x: &[f64; CHANNELS],
        sigma_multiplier: &[f64; CHANNELS],
        faults: &[ChannelFault; CHANNELS],
        t_ns: u64,
    ) {
        // One draw per channel and instant, even with noise off: every stream's position stays
        // the same. The six normals are formed together (src/box_muller.rs), libm's bits.
        // The padding lanes' draws are dropped; theirs are values the port computes itself (a
        // cos(0) would go to libm's scalar call, twice a sample).
        let (mut u1, mut u2) = ([1.0; box_muller::WIDTH], [0.1; box_muller::WIDTH]);
        for c in 0..CHANNELS {
            (u1[c], u2[c]) = uniform_pair(&mut self.rngs[c]);
        }
        let normals = box_muller::normals(&u1, &u2);
        for c in 0..CHANNELS {
            let z = normals[c];
            let s = &self.specs[c];
            let y = if self.enabled {
                x[c] + s.reference * self.noise_ratio * sigma_multiplier[c] * z
            } else {
                x[c]
            };
            let y = if faults[c].is_neutral() {
                y
            } else {
                match faults[c].apply(y, s.reference, transducer_faults::spike_draw(self.seed, c, t_ns)) {
                    Some(y) => y,
                    None => continue,
                }
            };
            self.held[c] = if self.enabled {
                let y = y.clamp(s.min, s.max);
                // Rounding to an integer is exact, so std's (an instruction or two) gives libm's bits.
                (y / self.steps[c]).round() * self.steps[c]
            } else {
                y
            };
        }
    }

    /// The held (latest sampled) outputs.
    pub fn held(&self) -> &[f64; CHANNELS] {
        &self.held
    }

    pub fn specs(&self) -> &[ChannelSpec; CHANNELS] {
        &self.specs
    }

    /// Stream positions and held values, for snapshots.
    pub fn save(&self) -> ([StreamPosition; CHANNELS], [f64; CHANNELS]) {
        (std::array::from_fn(|c| StreamPosition { word_pos: self.rngs[c].get_word_pos() }), self.held)
    }

    /// Restores what [`Self::save`] returned.
    pub fn restore(&mut self, pos: &[StreamPosition; CHANNELS], held: &[f64; CHANNELS]) {
        for c in 0..CHANNELS {
            self.rngs[c] = Self::stream(self.seed, c);
            self.rngs[c].set_word_pos(pos[c].word_pos);
        }
        self.held = *held;
    }
}

impl Clone for Transducers {
    fn clone(&self) -> Self {
        let (pos, held) = self.save();
        let mut t = Self { rngs: std::array::from_fn(|c| Self::stream(self.seed, c)), ..*self };
        t.restore(&pos, &held);
        t
    }
}

/// Box–Muller's uniforms u1 ∈ (0, 1], u2 ∈ [0, 1), for z = √(−2 ln u1)·cos(2π u2).
#[inline(always)]
fn uniform_pair(rng: &mut ChaCha8Rng) -> (f64, f64) {
    const SCALE: f64 = 1.0 / (1u64 << 53) as f64;
    let u1 = ((rng.next_u64() >> 11) + 1) as f64 * SCALE;
    let u2 = (rng.next_u64() >> 11) as f64 * SCALE;
    (u1, u2)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn noise_has_the_snr_sigma_and_streams_are_independent_of_other_channels() {
        let p = Params::joy_bls();
        let mut t = Transducers::new(&p, 7);
        let mut sum = 0.0;
        let mut sq = 0.0;
        let n = 20_000;
        let x = [0.0, 0.0, 1.0, 100.0, 100.0, 100.0];
        for _ in 0..n {
            t.sample(&x, &[1.0; CHANNELS]);
            let e = t.held()[2] - 1.0;
            sum += e;
            sq += e * e;
        }
        let sd = (sq / n as f64 - (sum / n as f64).powi(2)).sqrt();
        let want = p.reference_speed_m_s() * 0.01;
        assert!((sd / want - 1.0).abs() < 0.05, "σ {sd} vs {want}");
        // U6 on v_n changes v_n only.
        let mut a = Transducers::new(&p, 3);
        let mut b = Transducers::new(&p, 3);
        a.sample(&x, &[1.0; CHANNELS]);
        b.sample(&x, &[1.0, 1.0, 50.0, 1.0, 1.0, 1.0]);
        for c in [0, 1, 3, 4, 5] {
            assert_eq!(a.held()[c].to_bits(), b.held()[c].to_bits());
        }
        assert_ne!(a.held()[2], b.held()[2]);
    }

    #[test]
    fn noise_off_is_exact_and_restore_continues_the_stream() {
        let mut p = Params::joy_bls();
        p.transducers.noise_enabled = false;
        let mut t = Transducers::new(&p, 1);
        let x = [1.234567, -2.0, 0.5, 3.0, 4.0, 5.0];
        t.sample(&x, &[1.0; CHANNELS]);
        assert_eq!(t.held(), &x);
        let p = Params::joy_bls();
        let mut a = Transducers::new(&p, 9);
        a.sample(&x, &[1.0; CHANNELS]);
        let (pos, held) = a.save();
        let mut b = Transducers::new(&p, 9);
        b.restore(&pos, &held);
        a.sample(&x, &[1.0; CHANNELS]);
        b.sample(&x, &[1.0; CHANNELS]);
        assert_eq!(a.held(), b.held());
    }
}
