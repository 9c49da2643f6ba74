//! The tension-only chain (`chain.slack`, docs/model.md §6): its segment forces are never below
//! zero where the linear chain's go into compression (a loaded start), and with a pretension high
//! enough never to go slack it is the linear chain to the bit.

mod common;

use common::*;
use sim_core::{Outputs, Params};

fn params(slack: bool) -> Params {
    let mut p = Params::joy_bls();
    p.chain.slack = slack;
    p
}

fn run(p: Params, scenario: &str, seconds: u64) -> Vec<Outputs> {
    Player::new(p, 1, Some(scenario), &[]).collect(seconds * TICKS_PER_S)
}

fn min_force(outs: &[Outputs]) -> f64 {
    outs.iter().map(|o| o.spring_force_min_n).fold(f64::INFINITY, f64::min)
}

#[test]
fn the_linear_chain_pushes_at_a_loaded_start_the_slack_chain_never() {
    for scenario in ["S5", "S8"] {
        let linear = run(params(false), scenario, 40);
        let slack = run(params(true), scenario, 40);
        let (lin_min, slack_min) = (min_force(&linear), min_force(&slack));
        println!("{scenario}: smallest segment force linear {lin_min:.0} N, slack {slack_min:.0} N");
        assert!(slack_min >= 0.0, "{scenario}: a slack segment pushed with {slack_min} N");
        assert!(slack.iter().all(|o| !o.numerical_fault && o.spring_force_max_n.is_finite()));
        if scenario == "S5" {
            // The case the slack model exists for: the linear chain's smallest force goes below
            // zero at the loaded start, and the slack chain then has segments at exactly zero.
            assert!(lin_min < 0.0, "S5 linear chain never compressed: {lin_min} N");
            assert!(slack.iter().any(|o| o.spring_force_min_n == 0.0), "S5: no segment went slack");
        }
    }
}

#[test]
fn damped_slack_segments_never_push_either() {
    let mut p = params(true);
    p.chain.damping_ratio = 0.2;
    let outs = run(p, "S5", 20);
    assert!(min_force(&outs) >= 0.0, "{}", min_force(&outs));
    assert!(outs.iter().any(|o| o.spring_force_min_n == 0.0), "no segment went slack");
}

#[test]
fn taut_throughout_the_slack_chain_is_the_linear_chain_to_the_bit() {
    for scenario in ["S5", "S8"] {
        let mut linear = params(false);
        linear.chain.pretension_n = 1.5e6;
        let mut slack = linear.clone();
        slack.chain.slack = true;
        let a = run(linear, scenario, 40);
        let b = run(slack, scenario, 40);
        assert!(min_force(&a) > 0.0, "{scenario}: the pretension is not high enough: {}", min_force(&a));
        for (k, (x, y)) in a.iter().zip(&b).enumerate() {
            let diff = differing_floats(x, y);
            assert!(diff.is_empty(), "{scenario} tick {k}: {diff:?}");
            assert_eq!(discrete(x, false), discrete(y, false), "{scenario} tick {k}");
        }
    }
}

#[test]
fn the_slack_chain_at_half_the_step_agrees() {
    // A tension-only segment is a kink, not a stiffer spring: the step of the linear chain
    // serves. Halving it moves the head speed and the smallest force by little.
    let at = |h_us: u32| {
        let mut p = params(true);
        p.numerics.substep_us = h_us;
        run(p, "S5", 12)
    };
    let (a, b) = (at(500), at(250));
    let v_ref = v_ref(&Params::joy_bls());
    let worst_v = a.iter().zip(&b).map(|(x, y)| (x.v_n_m_s - y.v_n_m_s).abs()).fold(0.0, f64::max);
    let worst_f = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (x.spring_force_max_n - y.spring_force_max_n).abs())
        .fold(0.0, f64::max);
    println!("h 0.5 vs 0.25 ms: worst v_n difference {worst_v:.2e} m/s, worst F_max {worst_f:.0} N");
    assert!(worst_v < 0.01 * v_ref, "{worst_v}");
    assert!(worst_f < 0.02 * a.iter().map(|o| o.spring_force_max_n).fold(0.0, f64::max), "{worst_f}");
}
