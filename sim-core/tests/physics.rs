//! Physics acceptance (docs/model.md §11): the steady-state force balance of the whole plant, and
//! fourth-order convergence of the fixed-step RK4.

// Channels and drives are indexed in parallel arrays, as in the model.
#![allow(clippy::needless_range_loop)]

mod common;

use common::*;
use sim_core::params::StartOrder;
use sim_core::rms::SlidingRms;
use sim_core::{Command, Inputs, Params, SimState, Simulation};

/// Means over the last second of a `seconds`-long scenario run: Σ_d M_e,d, Σ_j W_j, M_gn, v_n and
/// the speed of motor 0.
struct Steady {
    sum_me_nm: f64,
    resistance_n: f64,
    m_gn_nm: f64,
    v_n_m_s: f64,
    motor_speed_rad_s: f64,
}

fn steady(scenario: &str, seconds: u64) -> Steady {
    let mut pl = Player::scenario(scenario, 1);
    let total = seconds * TICKS_PER_S;
    let from = total - TICKS_PER_S;
    let (mut me, mut w, mut mgn, mut v, mut wm) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for k in 0..total {
        let o = pl.step();
        assert!(o.trips.iter().all(Option::is_none), "{scenario}: trip at tick {k}");
        if k >= from {
            me += o.motor_torque_nm.iter().sum::<f64>();
            mgn += o.m_gn_nm;
            v += o.v_n_m_s;
            wm += o.motor_speed_rad_s[0];
            w += pl.sim.total_resistance_n();
        }
    }
    let n = TICKS_PER_S as f64;
    Steady {
        sum_me_nm: me / n,
        resistance_n: w / n,
        m_gn_nm: mgn / n,
        v_n_m_s: v / n,
        motor_speed_rad_s: wm / n,
    }
}

/// Σ M_e = R_tot·r/(i·η_p) to 1 %, and R_tot is the hand value g·a·Σ m_f (every node well above
/// v_ε, so the smoothed sign is exactly 1).
fn check_force_balance(scenario: &str, k_z: f64) -> f64 {
    let p = Params::joy_bls();
    let s = steady(scenario, 30);
    let g = &p.gearbox;
    let want = s.resistance_n * g.sprocket_radius_m / (g.ratio * g.efficiency);
    let err = s.sum_me_nm / want - 1.0;
    // m_c = 2·22.7 + 35/1.008 kg/m over both tendons (500 m), material k_z·m_u over 250 m.
    let m_c = 2.0 * 22.7 + 35.0 / 1.008;
    let hand_w = 9.81 * 0.3 * (m_c * 500.0 + k_z * 461.54 * 250.0);
    println!(
        "{scenario} (k_z = {k_z}): Σ M_e = {:.2} N·m, R_tot·r/(i·η_p) = {want:.2} N·m, error {:+.3} %; \
         R_tot = {:.0} N (hand {hand_w:.0} N)",
        s.sum_me_nm,
        100.0 * err,
        s.resistance_n
    );
    assert!(err.abs() < 0.01, "{scenario}: force balance off by {:.3} %", 100.0 * err);
    assert!(
        (s.resistance_n / hand_w - 1.0).abs() < 1e-6,
        "{scenario}: R_tot {} vs hand {hand_w}",
        s.resistance_n
    );
    err
}

#[test]
fn force_balance_idle() {
    check_force_balance("S1", 0.0);
}

#[test]
fn force_balance_full_load() {
    check_force_balance("S5", 1.0);
}

/// Typical magnitude of each state, so that one max-norm weighs fluxes, speeds, twists, chain
/// speeds and spring forces alike: the drives' [6 fluxes, ω_m, ω_t, φ, f], interleaved (state k of
/// drive d at 3k + d), then 2N speeds, 2N forces.
fn state_scale(i: usize, nodes: usize) -> f64 {
    let chain = 30;
    if i < chain {
        match i / 3 {
            0..=5 => 1.3, // U_m/ω_supply ≈ 408 V / 314 s⁻¹
            6 | 7 => 157.0,
            _ => 1.0,
        }
    } else if i < chain + nodes {
        1.2
    } else {
        2.0e5
    }
}

fn scaled_error(x: &[f64], reference: &[f64]) -> f64 {
    // 30 drive states, N speeds, N forces, then the two sprocket angles, which nothing reads
    // here (no polygon effect, no gear wear): left out.
    let nodes = (x.len() - 32) / 2;
    x.iter()
        .zip(reference)
        .take(30 + 2 * nodes)
        .enumerate()
        .map(|(i, (a, b))| (a - b).abs() / state_scale(i, nodes))
        .fold(0.0, f64::max)
}

fn params_with_substep(h_us: u32) -> Params {
    let mut p = Params::joy_bls();
    p.numerics.substep_us = h_us;
    p.validate("test").expect("substep divides the tick and the supply cycle");
    p
}

/// Case A: from rest, all three drives switched on at tick 0 (the switch-on is a step boundary in
/// every run), state after `ticks`.
fn from_rest(h_us: u32, ticks: u64) -> Vec<f64> {
    let mut sim = Simulation::new(params_with_substep(h_us), 1);
    sim.step(&Inputs { commands: &[Command::Start { order: Some(StartOrder::AllAtOnce) }] });
    for _ in 1..ticks {
        sim.step(&Inputs::default());
    }
    assert!(sim.outputs().trips.iter().all(Option::is_none) && !sim.outputs().numerical_fault);
    sim.plant_state().to_vec()
}

/// Case B: from a running snapshot (taken at h = 0.5 ms), with a load ramp starting at once;
/// the RMS windows are rebuilt for the new h (they do not feed the plant).
fn from_snapshot(state: &SimState, h_us: u32, ticks: u64) -> Vec<f64> {
    let mut st = state.clone();
    st.rms = (0..9).map(|_| SlidingRms::new((20_000 / h_us) as usize)).collect();
    let mut sim = Simulation::from_state(params_with_substep(h_us), 1, st);
    sim.step(&Inputs { commands: &[Command::SetLoad { target: 1.0, ramp_ns: 100_000_000 }] });
    for _ in 1..ticks {
        sim.step(&Inputs::default());
    }
    assert!(sim.outputs().trips.iter().all(Option::is_none) && !sim.outputs().numerical_fault);
    sim.plant_state().to_vec()
}

/// err(h) at h = 500, 250, 125 µs against a 25 µs reference; returns the two halving ratios.
fn convergence(name: &str, run: impl Fn(u32) -> Vec<f64>) -> [f64; 2] {
    let reference = run(25);
    let errs: Vec<f64> = [500, 250, 125].iter().map(|&h| scaled_error(&run(h), &reference)).collect();
    let ratios = [errs[0] / errs[1], errs[1] / errs[2]];
    println!(
        "{name}: err(500 µs) = {:.3e}, err(250 µs) = {:.3e}, err(125 µs) = {:.3e}; ratios {:.2}, {:.2}",
        errs[0], errs[1], errs[2], ratios[0], ratios[1]
    );
    // Asymptotic regime, not a blown-up or spuriously settled run (docs/model.md §11).
    assert!(errs[0] < 1e-3 && errs[2] > 0.0, "{name}: errors {errs:?}");
    for r in ratios {
        assert!((10.0..=22.0).contains(&r), "{name}: err(h)/err(h/2) = {r:.2}, want ≈ 16");
    }
    ratios
}

#[test]
fn rk4_converges_at_fourth_order_through_switch_on() {
    convergence("switch-on from rest, 0.2 s", |h| from_rest(h, 200));
}

#[test]
fn rk4_converges_at_fourth_order_running_with_load_ramp() {
    let mut pl = Player::scenario("S1", 1);
    pl.run(3 * TICKS_PER_S, |_| {});
    let snapshot = pl.sim.state().clone();
    convergence("running at 3 s, load ramp 0→1 over 0.1 s, 0.2 s", |h| from_snapshot(&snapshot, h, 200));
}

#[test]
fn higher_torque_goes_with_lower_speed() {
    let idle = steady("S1", 30);
    let full = steady("S5", 30);
    println!(
        "steady k_z = 0: M_gn {:.0} N·m, v_n {:.4} m/s, ω_m {:.3} rad/s; k_z = 1: M_gn {:.0} N·m, v_n {:.4} m/s, ω_m {:.3} rad/s",
        idle.m_gn_nm,
        idle.v_n_m_s,
        idle.motor_speed_rad_s,
        full.m_gn_nm,
        full.v_n_m_s,
        full.motor_speed_rad_s
    );
    assert!(full.m_gn_nm > 3.0 * idle.m_gn_nm);
    assert!(full.v_n_m_s < idle.v_n_m_s - 0.01);
    assert!(full.motor_speed_rad_s < idle.motor_speed_rad_s);
    // Both below synchronous speed (motoring), the loaded one near the rated speed.
    assert!(idle.motor_speed_rad_s < 157.08 && (full.motor_speed_rad_s / 155.43 - 1.0).abs() < 0.01);
}
