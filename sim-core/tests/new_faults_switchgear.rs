//! Contactor faults (docs/model.md §13): a welded contactor keeps the current flowing after the
//! command to open and the run state shows it; one failed open never closes and the feedback
//! a PLC reads says so. Only the faulty drive is affected.

mod common;

use common::*;
use sim_core::switchgear::RunState;
use sim_core::{Command, FaultKind, FaultSpec, Outputs, Params};

fn on_drive(kind: FaultKind, mask: u8) -> FaultSpec {
    let mut f = FaultSpec::new(kind, 0);
    f.drive_mask = mask;
    f
}

fn at(outs: &[Outputs], t_s: f64) -> &Outputs {
    outs.iter().find(|o| o.t_ns as f64 * 1e-9 >= t_s).expect("run long enough")
}

#[test]
fn a_welded_contactor_keeps_its_motor_on_after_the_stop() {
    // S2: run-up at 1 s, stop at 20 s. Drive 0's contactor is welded from the start.
    let healthy = Player::scenario("S2", 1).collect(30 * TICKS_PER_S);
    let welded =
        Player::new(Params::joy_bls(), 1, Some("S2"), &[on_drive(FaultKind::ContactorWelded, 0b001)])
            .collect(30 * TICKS_PER_S);
    // Before the stop the weld changes nothing: the runs are the same bit for bit.
    let before = at(&welded, 19.9);
    assert!(differing_floats(at(&healthy, 19.9), before).is_empty());
    let h = at(&healthy, 29.0);
    let w = at(&welded, 29.0);
    assert_eq!(h.run_state, RunState::Stopped, "healthy: stopped 9 s after the stop");
    assert_eq!(h.contactor_closed, [false; 3]);
    assert_eq!(w.contactor_closed, [true, false, false], "the welded contactor is still closed");
    assert_eq!(w.control_voltage_on, [false; 3], "although every coil is told to open");
    assert!(w.current_a[0] > 0.3 * 268.0 && w.current_a[1] < 1.0, "currents {:?}", w.current_a);
    assert_eq!(w.run_state, RunState::Stopping, "the run state never reaches Stopped");
    assert!(w.v_n_m_s > 0.5 * v_ref(&Params::joy_bls()), "one drive keeps the chain going: {}", w.v_n_m_s);
}

#[test]
fn the_breaker_still_cuts_a_welded_contactor() {
    let mut p = Player::new(Params::joy_bls(), 1, Some("S1"), &[on_drive(FaultKind::ContactorWelded, 0b111)]);
    p.run(10 * TICKS_PER_S, |_| {});
    p.step_with(&[Command::EStop]);
    // The RMS window is one supply cycle: give it two to empty.
    let o = p.collect(40).pop().unwrap();
    assert_eq!(o.contactor_closed, [false; 3]);
    assert!(o.current_a.iter().all(|&i| i < 1.0), "{:?}", o.current_a);
    assert_eq!(o.run_state, RunState::EStop);
}

#[test]
fn a_contactor_failed_open_never_closes_and_its_feedback_says_so() {
    let healthy = Player::scenario("S1", 1).collect(20 * TICKS_PER_S);
    let open =
        Player::new(Params::joy_bls(), 1, Some("S1"), &[on_drive(FaultKind::ContactorFailedOpen, 0b100)])
            .collect(20 * TICKS_PER_S);
    assert_eq!(at(&healthy, 19.0).run_state, RunState::Running);
    for o in open.iter().filter(|o| o.t_ns >= 1_100_000_000) {
        assert!(o.control_voltage_on[2], "the sequencer commands the auxiliary drive");
        assert_eq!(o.contactor_closed, [true, true, false], "t {}", o.t_ns);
        assert!(o.current_a[2] < 1.0, "no current through an open contactor: {}", o.current_a[2]);
    }
    let o = at(&open, 19.0);
    assert_eq!(o.run_state, RunState::Starting, "a commanded drive does not conduct: never Running");
    assert!(o.v_n_m_s > 0.8 * v_ref(&Params::joy_bls()), "the main drives still run the chain");
}
