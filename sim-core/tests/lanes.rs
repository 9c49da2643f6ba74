//! The two builds (baseline SSE2 and AVX2, docs/performance.md) of the RK4 substep and of the
//! transducers' normal draws give the same bits: every output of every tick (the measured,
//! noisy channels among them) and the final plant state, healthy and faulty, linear and slack.

mod common;

use common::*;
use sim_core::integrator::Lanes;
use sim_core::{FaultKind, Params};

fn run(
    p: &Params,
    scenario: &str,
    faults: &[sim_core::FaultSpec],
    lanes: Lanes,
) -> (Vec<sim_core::Outputs>, Vec<f64>) {
    let mut pl = Player::new(p.clone(), 7, Some(scenario), faults);
    pl.sim.set_lanes(lanes);
    let outs = pl.collect(40 * TICKS_PER_S);
    (outs, pl.sim.plant_state().to_vec())
}

#[test]
fn portable_and_avx2_substeps_agree_to_the_bit() {
    let widest = Lanes::detect();
    println!("this CPU's widest build: {widest:?}");
    let mut slack = Params::joy_bls();
    slack.chain.slack = true;
    let mut damped = Params::joy_bls();
    damped.chain.damping_ratio = 0.1;
    damped.resistance.friction_b_s_per_m = 0.05;
    let cases = [
        (Params::joy_bls(), "S8", vec![]),
        (Params::joy_bls(), "S4", vec![fault(FaultKind::LowerGutterDust), fault(FaultKind::VnTransducer)]),
        (slack, "S5", vec![]),
        (damped, "S6", vec![fault(FaultKind::SupplyDrop)]),
    ];
    for (p, scenario, faults) in cases {
        let (a, xa) = run(&p, scenario, &faults, Lanes::Portable);
        let (b, xb) = run(&p, scenario, &faults, widest);
        for (k, (x, y)) in a.iter().zip(&b).enumerate() {
            let diff = differing_floats(x, y);
            assert!(diff.is_empty(), "{scenario} tick {k}: {diff:?}");
        }
        let bits = |x: &[f64]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&xa), bits(&xb), "{scenario}: final state");
    }
}
