//! Chain faults (docs/model.md §13): with both tendons parted the head and the tail move
//! independently; a jam stalls the conveyor and the overload protection trips it within the
//! time of the thermal formula.

mod common;

use common::*;
use sim_core::fault::{Target, Tendon};
use sim_core::plant::Plant;
use sim_core::switchgear::TripKind;
use sim_core::{Command, ControlFrame, ControlMode, DriveRequest, FaultKind, FaultSpec, Params, Simulation};

const ON: DriveRequest = DriveRequest { control_voltage_on: true, contactor_closed: true };
const OFF: DriveRequest = DriveRequest { control_voltage_on: false, contactor_closed: false };

fn frame(drives: [DriveRequest; 3]) -> Command {
    Command::Control(ControlFrame { drives, operator_request: 0 })
}

/// Head and tail sprocket speeds (m/s).
fn head_tail(sim: &Simulation) -> (f64, f64) {
    let x = sim.plant_state();
    (x[Plant::chain_offset() + sim.plant().chain.head_node()], x[Plant::chain_offset()])
}

/// Runs 10 s on all drives, then the auxiliary (tail) drive off; the mean head and tail
/// speeds over 18–20 s (the undamped chain rings, so single instants differ by a few %).
fn tail_drive_off(faults: &[FaultSpec]) -> (f64, f64) {
    let mut p = Player::new(Params::joy_bls(), 1, None, faults);
    p.step_with(&[Command::SetControlMode(ControlMode::Remote), frame([ON; 3])]);
    p.run(10 * TICKS_PER_S, |_| {});
    p.step_with(&[frame([ON, ON, OFF])]);
    let (mut head, mut tail) = (0.0, 0.0);
    for k in 0..10 * TICKS_PER_S {
        let o = p.step();
        assert!(o.trips.iter().all(Option::is_none) && !o.numerical_fault, "{:?}", o.trips);
        if k >= 8 * TICKS_PER_S {
            let (h, t) = head_tail(&p.sim);
            head += h / (2 * TICKS_PER_S) as f64;
            tail += t / (2 * TICKS_PER_S) as f64;
        }
    }
    (head, tail)
}

#[test]
fn with_both_tendons_parted_head_and_tail_decouple() {
    let v_ref = v_ref(&Params::joy_bls());
    // Intact: the tail sprocket is carried along by the chain when its own drive stops.
    let (head, tail) = tail_drive_off(&[]);
    assert!(head > 0.9 * v_ref && (head - tail).abs() < 0.01 * v_ref, "intact: head {head}, tail {tail}");
    // Parted on both tendons at 8 s: the tail half stops with its drive, the head half runs on.
    let mut cb = FaultSpec::new(FaultKind::ChainBreak, 8_000_000_000);
    cb.target = Target::Chain { tendon: Tendon::Both, position_m: 125.0 };
    let (head, tail) = tail_drive_off(&[cb]);
    assert!(head > 0.9 * v_ref, "parted: the head half keeps its speed, {head}");
    assert!(tail.abs() < 0.02 * v_ref, "parted: the tail half stops, {tail}");
}

#[test]
fn a_jam_stalls_the_conveyor_and_the_thermal_overload_trips_in_the_formula_time() {
    let p = Params::joy_bls();
    let pickup = p.protection.overload_pickup_a;
    let tau = p.protection.thermal_time_constant_s;
    // A 1 MN obstruction rising over 2 s from 10 s at mid-length of the upper tendon.
    let mut cj = FaultSpec::new(FaultKind::ChainJam, 10_000_000_000);
    cj.target = Target::Chain { tendon: Tendon::Upper, position_m: 125.0 };
    cj.activation.ramp_ns = 2_000_000_000;
    let mut pl = Player::new(p.clone(), 1, Some("S1"), &[cj]);
    pl.run(14 * TICKS_PER_S, |_| {});
    // The undamped chain rings against the obstruction, but the head advances no more.
    let mut advance_m = 0.0;
    pl.run(TICKS_PER_S, |o| advance_m += o.v_n_m_s * 1e-3);
    let o = pl.step().clone();
    assert!(advance_m.abs() < 0.01, "stalled: the head moved {advance_m} m in 1 s");
    // The thermal image θ' = (I² − θ)/τ from θ0 reaches I_pn² after τ·ln((I² − θ0)/(I² − I_pn²)).
    let theta0 = o.thermal_fraction[0] * pickup * pickup;
    let i_stall = o.current_a[0];
    assert!(i_stall > pickup, "a stall overloads the motor: {i_stall} A");
    let want_s = tau * ((i_stall * i_stall - theta0) / (i_stall * i_stall - pickup * pickup)).ln();
    let (t0, mut currents) = (pl.t_s(), Vec::new());
    let mut tripped = None;
    while tripped.is_none() && pl.t_s() < t0 + 2.0 * want_s {
        let o = pl.step();
        currents.push(o.current_a[0]);
        tripped = o.trips[0].map(|t| (t.kind, pl.t_s()));
    }
    let (kind, t_trip) = tripped.expect("the stall trips");
    assert_eq!(kind, TripKind::Overload);
    // The stall current is steady; the formula at its range brackets the trip time.
    let (lo, hi) = currents.iter().fold((f64::MAX, 0.0f64), |(a, b), &i| (a.min(i), b.max(i)));
    let at = |i: f64| tau * ((i * i - theta0) / (i * i - pickup * pickup)).ln();
    let took = t_trip - t0;
    assert!(took >= 0.98 * at(hi) && took <= 1.02 * at(lo), "tripped after {took} s, formula {want_s} s");
}
