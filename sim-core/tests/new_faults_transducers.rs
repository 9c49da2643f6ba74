//! Transducer faults beyond noise (docs/model.md §13): stuck-at, bias, drift, dropout and spikes
//! each change their own channel only (every other output bit-identical to the healthy run),
//! and each by its closed form.

mod common;

use common::*;
use sim_core::fault::Target;
use sim_core::transducers::{CHANNEL_NAMES, CHANNELS, channel_specs};
use sim_core::{FaultKind, FaultSpec, Outputs, Params};

const ONSET_NS: u64 = 5_000_000_000;
const TICKS: u64 = 8 * TICKS_PER_S;

fn run(faults: &[FaultSpec]) -> Vec<Outputs> {
    Player::new(Params::joy_bls(), 3, Some("S7"), faults).collect(TICKS)
}

fn fault(kind: FaultKind, channel: usize, magnitude: Option<f64>) -> FaultSpec {
    let mut f = FaultSpec::new(kind, ONSET_NS).at(Target::Channel(channel as u8));
    if let Some(m) = magnitude {
        f.magnitude = m;
    }
    f
}

/// Asserts that only channel `c`'s measurement differs from the healthy run, and returns its
/// (healthy, faulty) measured pairs from the onset on.
fn only_channel(healthy: &[Outputs], faulty: &[Outputs], c: usize, what: &str) -> Vec<(f64, f64)> {
    let mut pairs = Vec::new();
    for (h, f) in healthy.iter().zip(faulty) {
        assert!(differing_floats(h, f).iter().all(|n| *n == format!("measured[{c}]")), "{what} t {}", h.t_ns);
        assert_eq!(discrete(h, true), discrete(f, true), "{what}");
        if f.t_ns > ONSET_NS {
            pairs.push((h.measured[c], f.measured[c]));
        }
    }
    assert!(pairs.iter().any(|(h, f)| h != f), "{what} changed nothing");
    pairs
}

#[test]
fn each_transducer_fault_changes_only_its_channel_by_its_closed_form() {
    let p = Params::joy_bls();
    let specs = channel_specs(&p);
    let step = |c: usize| (specs[c].max - specs[c].min) / 2f64.powi(p.transducers.resolution_bits as i32);
    let healthy = run(&[]);
    for c in 0..CHANNELS {
        let (r, q, name) = (specs[c].reference, step(c), CHANNEL_NAMES[c]);
        // Bias: every sample shifted by b·ref, up to one quantisation step.
        let b = 0.05;
        for (h, f) in only_channel(&healthy, &run(&[fault(FaultKind::SensorBias, c, Some(b))]), c, name) {
            let clamped = (h + b * r).clamp(specs[c].min, specs[c].max);
            assert!((f - clamped).abs() <= q * 1.0001, "TB {name}: {h} → {f}, want {}", h + b * r);
        }
        // Stuck-at: one constant value from the onset on, whatever the signal does.
        let stuck = run(&[fault(FaultKind::SensorStuck, c, Some(0.25))]);
        let values: Vec<(f64, f64)> = only_channel(&healthy, &stuck, c, name);
        assert!(values.iter().all(|(_, f)| (f - 0.25 * r).abs() <= q), "TS {name}");
        // Drift: the offset grows as d·ref·(t − onset).
        let d = 0.02;
        let drift = run(&[fault(FaultKind::SensorDrift, c, Some(d))]);
        only_channel(&healthy, &drift, c, name);
        for (h, f) in healthy.iter().zip(&drift).filter(|(h, _)| h.t_ns > ONSET_NS) {
            let want =
                (h.measured[c] + d * r * (h.t_ns - ONSET_NS) as f64 * 1e-9).clamp(specs[c].min, specs[c].max);
            // The sample a row shows was taken up to one sampling period before its tick end.
            assert!((f.measured[c] - want).abs() <= q + d * r * 1e-3, "TD {name} t {}", h.t_ns);
        }
        // Dropout: the sample-and-hold freezes at the last sample before the onset.
        let frozen = run(&[fault(FaultKind::SensorDropout, c, None)]);
        let last = healthy.iter().rev().find(|o| o.t_ns < ONSET_NS).unwrap().measured[c];
        let held = only_channel(&healthy, &frozen, c, name);
        assert!(held.iter().all(|(_, f)| f.to_bits() == last.to_bits()), "TF {name}");
    }
}

#[test]
fn spikes_come_at_their_rate_and_height_on_their_channel() {
    let p = Params::joy_bls();
    let r = channel_specs(&p)[2].reference;
    let healthy = run(&[]);
    let spiky = run(&[fault(FaultKind::SensorSpikes, 2, Some(1.0))]);
    let pairs = only_channel(&healthy, &spiky, 2, "TP v_n");
    let spikes = pairs.iter().filter(|(h, f)| (f - h).abs() > 0.5 * r).count();
    let rate = spikes as f64 / pairs.len() as f64;
    let want = sim_core::transducer_faults::SPIKE_PROBABILITY;
    // 3000 samples at 0.5 %: 15 expected, Poisson σ ≈ 3.9.
    assert!((rate - want).abs() < 4.0 * (want / pairs.len() as f64).sqrt(), "{spikes} of {}", pairs.len());
    assert!(pairs.iter().all(|(h, f)| (f - h).abs() < 1e-9 || ((f - h).abs() - r).abs() < 0.01 * r));
}

#[test]
fn the_same_faults_give_the_same_bits() {
    let f = [fault(FaultKind::SensorSpikes, 0, None), fault(FaultKind::SensorDrift, 4, None)];
    let (a, b) = (run(&f), run(&f));
    for (x, y) in a.iter().zip(&b) {
        assert!(differing_floats(x, y).is_empty(), "t {}", x.t_ns);
    }
}
