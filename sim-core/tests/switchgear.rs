//! Switchgear and protections (docs/model.md §10): no nuisance trips in the paper's runs, the overload
//! (definite-time and thermal), asymmetry on a lost phase, the e-stop, reset and the trip record.

// Channels and drives are indexed in parallel arrays, as in the model.
#![allow(clippy::needless_range_loop)]

mod common;

use common::*;
use sim_core::params::{OverloadModel, StartOrder};
use sim_core::plant::{W_M, drive_state};
use sim_core::switchgear::{RunState, TripKind};
use sim_core::{Command, FaultKind, FaultSpec, Inputs, Params, Refusal, Simulation, Verdict};

/// Short-circuit setting I_zn (A).
const I_ZN: f64 = 2400.0;

struct MatrixRun {
    id: String,
    peak_a: f64,
    peak_t_s: f64,
    thermal_max: f64,
}

fn matrix_run(s: usize, u: usize) -> MatrixRun {
    let id = format!("S{s}+U{u}");
    let mut pl = Player::new(Params::joy_bls(), 1, Some(&format!("S{s}")), &paper_fault(u));
    let mut r = MatrixRun { id: id.clone(), peak_a: 0.0, peak_t_s: 0.0, thermal_max: 0.0 };
    pl.run(40 * TICKS_PER_S, |o| {
        assert!(o.trips.iter().all(Option::is_none), "{id}: trip {:?}", o.trips);
        assert!(
            !o.numerical_fault && o.breaker_closed && o.run_state != RunState::Tripped,
            "{id} at {}",
            o.t_ns
        );
        for d in 0..3 {
            if o.current_a[d] > r.peak_a {
                r.peak_a = o.current_a[d];
                r.peak_t_s = o.t_ns as f64 * 1e-9;
            }
            r.thermal_max = r.thermal_max.max(o.thermal_fraction[d]);
        }
    });
    r
}

#[test]
fn no_trip_in_any_paper_run() {
    let cases: Vec<(usize, usize)> = (1..=8).flat_map(|s| (0..=6).map(move |u| (s, u))).collect();
    let runs: Vec<MatrixRun> = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..2)
            .map(|w| {
                let mine: Vec<(usize, usize)> = cases.iter().copied().skip(w).step_by(2).collect();
                scope.spawn(move || mine.into_iter().map(|(s, u)| matrix_run(s, u)).collect::<Vec<_>>())
            })
            .collect();
        workers.into_iter().flat_map(|w| w.join().expect("a run panicked")).collect()
    });
    assert_eq!(runs.len(), 56);
    let worst = runs.iter().max_by(|a, b| a.peak_a.total_cmp(&b.peak_a)).unwrap();
    let hottest = runs.iter().max_by(|a, b| a.thermal_max.total_cmp(&b.thermal_max)).unwrap();
    println!(
        "56 runs × 40 s, no trip; largest one-cycle RMS current {:.1} A in {} at {:.3} s (I_zn = {I_ZN} A); \
         hottest thermal image {:.3} of trip in {}",
        worst.peak_a, worst.id, worst.peak_t_s, hottest.thermal_max, hottest.id
    );
    for r in &runs {
        assert!(r.peak_a < I_ZN, "{}: peak {} A", r.id, r.peak_a);
        // The peak is the direct-on-line start (switch-on at 1 s), near docs/model.md's ≈ 1960 A.
        assert!(
            (1.0..1.2).contains(&r.peak_t_s) && r.peak_a > 1800.0,
            "{}: peak {} A at {} s",
            r.id,
            r.peak_a,
            r.peak_t_s
        );
        assert!(r.thermal_max < 1.0);
    }
}

/// Per-phase one-cycle RMS rebuilt from the plant state, independently of the relay.
struct PhaseRms {
    window: usize,
    samples: Vec<[f64; 3]>,
}

impl PhaseRms {
    fn push(&mut self, i_alpha: f64, i_beta: f64) -> [f64; 3] {
        let ia = i_alpha;
        let ib = -0.5 * i_alpha + 0.75f64.sqrt() * i_beta;
        self.samples.push([ia, ib, -ia - ib]);
        let tail = &self.samples[self.samples.len().saturating_sub(self.window)..];
        std::array::from_fn(|p| (tail.iter().map(|s| s[p] * s[p]).sum::<f64>() / self.window as f64).sqrt())
    }
}

#[test]
fn definite_time_overload_trips_s5_with_u2_after_8_s() {
    // A tick of one substep, so that every substep's state (and phase currents) can be seen.
    let mut p = Params::joy_bls();
    p.protection.overload_model = OverloadModel::DefiniteTime;
    p.numerics.tick_us = p.numerics.substep_us;
    let h_s = f64::from(p.numerics.substep_us) * 1e-6;
    let window = (0.02 / h_s).round() as usize;
    let mut pl = Player::new(p, 1, Some("S5"), &paper_fault(2));
    let mut rms: Vec<PhaseRms> = (0..3).map(|_| PhaseRms { window, samples: vec![] }).collect();
    // Per drive: start of the current stretch with every phase ≥ I_pn (s, end of substep).
    let mut above_since: [Option<f64>; 3] = [None; 3];
    let mut scratch = [0.0; 6];
    let mut tripped = None;
    for _ in 0..20_000_000 / p_substep_us() {
        let o = pl.step().clone();
        let t = o.t_ns as f64 * 1e-9;
        let x = pl.sim.plant_state().to_vec();
        let motor = &pl.sim.plant().motor;
        let mut phases = [[0.0; 3]; 3];
        for d in 0..3 {
            let psi: [f64; 6] = std::array::from_fn(|k| x[drive_state(d, k)]);
            // i_s = Γ·ψ depends on the fluxes only; before switch-on ψ = 0 gives 0.
            let c = motor.derivatives(&psi, x[drive_state(d, W_M)], [0.0; 2], [true; 2], &mut scratch);
            phases[d] = rms[d].push(c.stator_alpha_a, c.stator_beta_a);
            if o.trips[d].is_none() {
                let max = phases[d].iter().copied().fold(0.0, f64::max);
                assert!(
                    (max - o.current_a[d]).abs() <= 1e-6 * max.max(1.0),
                    "rebuilt RMS {max} vs {} at {t}",
                    o.current_a[d]
                );
            }
        }
        if let Some(d) = (0..3).find(|&d| o.trips[d].is_some()) {
            tripped = Some((o.clone(), d, phases[d], above_since[d]));
            break;
        }
        for d in 0..3 {
            let min = phases[d].iter().copied().fold(f64::INFINITY, f64::min);
            above_since[d] = if min >= I_PN { above_since[d].or(Some(t)) } else { None };
        }
    }
    let (o, d, phases, since) = tripped.expect("S5 + U2 trips on definite-time overload within 20 s");
    let trip = o.trips[d].unwrap();
    let t_trip = o.t_ns as f64 * 1e-9;
    let since = since.expect("all phases above I_pn before the trip");
    let lasted = t_trip - since;
    println!(
        "S5+U2, definite time: drive {d} trips {:?} at {t_trip:.4} s, value {:.2} A; all phases ≥ {I_PN} A since {since:.4} s: {lasted:.4} s",
        trip.kind, trip.value
    );
    assert_eq!(trip.kind, TripKind::Overload);
    assert_eq!(usize::from(trip.drive), d);
    assert_eq!(trip.tick, o.tick);
    assert!((lasted - 8.0).abs() <= 0.2, "tripped after {lasted} s of overcurrent");
    let min = phases.iter().copied().fold(f64::INFINITY, f64::min);
    assert!(
        trip.value >= I_PN && (trip.value - min).abs() < 1e-6 * min,
        "value {} vs smallest phase {min}",
        trip.value
    );
    assert!(!o.contactor_closed[d] && o.run_state == RunState::Tripped);
}

fn p_substep_us() -> u64 {
    u64::from(Params::joy_bls().numerics.substep_us)
}

#[test]
fn definite_time_trip_does_not_depend_on_the_tick() {
    // The same run at the default 1 ms tick trips on the same substep's tick (to within 1 ms).
    let mut p = Params::joy_bls();
    p.protection.overload_model = OverloadModel::DefiniteTime;
    let mut fine = p.clone();
    fine.numerics.tick_us = fine.numerics.substep_us;
    let first_trip = |p: Params| {
        let mut pl = Player::new(p, 1, Some("S5"), &paper_fault(2));
        let ticks = 20_000_000 / u64::from(pl.sim.params().numerics.tick_us);
        (0..ticks).find_map(|_| {
            let o = pl.step();
            o.trips.iter().flatten().next().map(|t| (o.t_ns, t.kind, t.drive))
        })
    };
    let (a, b) = (first_trip(p).expect("trips"), first_trip(fine).expect("trips"));
    println!("definite-time trip at 1 ms tick: {a:?}; at 0.5 ms tick: {b:?}");
    assert_eq!((a.1, a.2), (b.1, b.2));
    assert!(a.0 >= b.0 && a.0 - b.0 < 1_000_000);
}

#[test]
fn thermal_overload_does_not_trip_s5_with_u2_in_40_s() {
    let mut pl = Player::new(Params::joy_bls(), 1, Some("S5"), &paper_fault(2));
    let mut overcurrent_s = 0.0;
    pl.run(40 * TICKS_PER_S, |o| {
        assert!(o.trips.iter().all(Option::is_none), "trip at {}: {:?}", o.t_ns, o.trips);
        if o.t_ns > 3_000_000_000 && o.current_a[0] >= I_PN {
            overcurrent_s += 1e-3;
        }
    });
    let th = pl.sim.outputs().thermal_fraction;
    println!(
        "S5+U2, thermal: no trip in 40 s; drive 0 above I_pn for {overcurrent_s:.1} s after 3 s; thermal image {th:.3?} of trip"
    );
    // The run really is overloaded: it would trip the definite-time relay.
    assert!(overcurrent_s > 20.0);
    assert!(th.iter().all(|&f| f > 0.05 && f < 0.5));
}

#[test]
fn locked_rotor_trips_on_thermal_overload_after_the_i2t_time() {
    // A stalled conveyor is no locked rotor here: the fluid coupling lets the motor run up against
    // its stall torque. Lock the rotors instead: the largest allowed J_1 and ω_m held at 0 at
    // every tick, so the rotor never turns more than a few mrad/s.
    let mut p = Params::joy_bls();
    p.motor.rotor_inertia_kg_m2 = 1000.0;
    p.validate("test").unwrap();
    let mut sim = Simulation::new(p.clone(), 1);
    sim.step(&Inputs { commands: &[Command::Start { order: Some(StartOrder::AllAtOnce) }] });
    let (mut sum_i2, mut n, mut w_max) = (0.0, 0u64, 0.0f64);
    let mut trip = None;
    for _ in 0..20 * TICKS_PER_S {
        let mut st = sim.state().clone();
        for d in 0..3 {
            w_max = w_max.max(st.x[drive_state(d, W_M)].abs());
            st.x[drive_state(d, W_M)] = 0.0;
        }
        sim = Simulation::from_state(p.clone(), 1, st);
        let o = sim.step(&Inputs::default());
        if o.trips[0].is_none() {
            sum_i2 += o.current_a[0] * o.current_a[0];
            n += 1;
        } else {
            trip = Some((o.trips[0].unwrap(), o.tick, o.t_ns));
            break;
        }
    }
    let (t, tick, t_ns) = trip.expect("a locked rotor trips within 20 s");
    // The contactor closed at t = 0; the image integrates I² from there.
    let i_eff = (sum_i2 / n as f64).sqrt();
    let tau = p.protection.thermal_time_constant_s;
    let want_s = -tau * (1.0 - (I_PN / i_eff).powi(2)).ln();
    let got_s = t_ns as f64 * 1e-9;
    let lr = sim_core::equivalent_circuit::operating_point(&p.motor, &p.supply, 1.0);
    println!(
        "locked rotor: I = {i_eff:.1} A (equivalent circuit {:.1} A), trip {:?} after {got_s:.3} s, \
         −τ·ln(1 − I_pn²/I²) = {want_s:.3} s ({:+.2} %); largest rotor speed {w_max:.4} rad/s",
        lr.current_a,
        t.kind,
        100.0 * (got_s / want_s - 1.0)
    );
    assert!(w_max < 0.01, "the rotor turned: {w_max} rad/s");
    assert!((i_eff / lr.current_a - 1.0).abs() < 0.02, "locked-rotor current {i_eff} vs {}", lr.current_a);
    assert_eq!((t.kind, t.drive, t.tick), (TripKind::Overload, 0, tick));
    assert!(t.value >= I_PN * I_PN, "thermal value {} A²", t.value);
    assert!((got_s / want_s - 1.0).abs() < 0.05, "trip after {got_s} s, want {want_s} s");
    assert!((9.0..14.0).contains(&got_s));
}

fn phase_loss_on_drive_0(onset_ns: u64) -> FaultSpec {
    let mut f = FaultSpec::new(FaultKind::PhaseLoss, onset_ns);
    f.drive_mask = 0b001;
    f
}

#[test]
fn lost_phase_trips_asymmetry_on_its_drive_only_and_blocks_reset_until_cleared() {
    let mut pl = Player::scenario("S1", 1);
    pl.run(5 * TICKS_PER_S, |_| {});
    assert_eq!(pl.sim.outputs().run_state, RunState::Running);
    let onset_ns = pl.sim.now_ns();
    let o = pl.step_with(&[Command::InjectFault(phase_loss_on_drive_0(onset_ns))]);
    assert_eq!(o.verdicts(), &[Verdict::Accepted]);
    let mut first = None;
    for _ in 0..3 * TICKS_PER_S {
        let o = pl.step().clone();
        if first.is_none() && o.trips[0].is_some() {
            first = Some(o.clone());
        }
        if first.is_some() {
            assert!(o.trips[1].is_none() && o.trips[2].is_none(), "healthy drive tripped: {:?}", o.trips);
            assert!(o.contactor_closed[1] && o.contactor_closed[2] && !o.contactor_closed[0]);
        }
    }
    let o = first.expect("asymmetry trip within 3 s");
    let t = o.trips[0].unwrap();
    let after_s = (o.t_ns - onset_ns) as f64 * 1e-9;
    println!(
        "phase loss on drive 0 at {:.3} s: {:?} on drive {} after {after_s:.3} s, value {:.3}, tick {}",
        onset_ns as f64 * 1e-9,
        t.kind,
        t.drive,
        t.value,
        t.tick
    );
    assert_eq!((t.kind, t.drive, t.tick), (TripKind::Asymmetry, 0, o.tick));
    assert!((1.0..=1.1).contains(&after_s), "tripped {after_s} s after onset");
    assert!(t.value >= 0.3 && t.value <= 1.0);
    assert_eq!(o.run_state, RunState::Tripped);

    // Reset is refused while the fault is on, the trip stays latched.
    let o = pl.step_with(&[Command::Reset]).clone();
    assert_eq!(o.verdicts(), &[Verdict::Rejected(Refusal::PhaseFaultStillOn { drive: 0 })]);
    assert!(o.trips[0].is_some());
    let reason = Refusal::PhaseFaultStillOn { drive: 0 }.to_string();
    assert!(reason.contains("clear"), "{reason}");
    // Cleared, reset is accepted and clears the latch; a start runs up again.
    let o = pl.step_with(&[Command::ClearFault(Some(FaultKind::PhaseLoss)), Command::Reset]).clone();
    assert_eq!(o.verdicts(), &[Verdict::Accepted, Verdict::Accepted]);
    assert!(o.trips.iter().all(Option::is_none) && o.run_state != RunState::Tripped);
    // The reset opened the healthy drives too: the restart lockout runs from there.
    let o = pl.step_with(&[Command::Start { order: Some(StartOrder::AllAtOnce) }]).clone();
    assert!(
        matches!(o.verdicts(), [Verdict::Rejected(Refusal::RestartLockout { .. })]),
        "{:?}",
        o.verdicts()
    );
    pl.run(TICKS_PER_S, |_| {});
    let o = pl.step_with(&[Command::Start { order: Some(StartOrder::AllAtOnce) }]).clone();
    assert_eq!(o.verdicts(), &[Verdict::Accepted]);
    let mut running = false;
    pl.run(3 * TICKS_PER_S, |o| {
        running |= o.run_state == RunState::Running && o.contactor_closed == [true; 3]
    });
    assert!(running && pl.sim.outputs().trips.iter().all(Option::is_none));
}

#[test]
fn estop_opens_everything_on_its_tick_and_latches_until_reset() {
    let mut pl = Player::scenario("S1", 1);
    pl.run(5 * TICKS_PER_S, |_| {});
    let before = pl.sim.outputs().clone();
    assert!(before.contactor_closed == [true; 3] && before.run_state == RunState::Running);
    let o = pl.step_with(&[Command::EStop]).clone();
    println!(
        "e-stop at tick {}: contactors {:?}, run state {:?}, M_e {:?}, trips {:?}",
        o.tick,
        o.contactor_closed,
        o.run_state,
        o.motor_torque_nm,
        o.trips.map(|t| t.map(|t| (t.kind, t.tick)))
    );
    assert_eq!(o.verdicts(), &[Verdict::Accepted]);
    assert_eq!(o.contactor_closed, [false; 3]);
    assert_eq!(o.control_voltage_on, [false; 3]);
    assert_eq!(o.run_state, RunState::EStop);
    assert!(o.estop_latched && !o.breaker_closed);
    assert_eq!(o.motor_torque_nm, [0.0; 3], "no torque once the stator current is interrupted");
    for (d, t) in o.trips.iter().enumerate() {
        let t = t.expect("every drive latched");
        assert_eq!((t.kind, usize::from(t.drive), t.tick), (TripKind::EStop, d, o.tick));
    }

    // Start without reset: refused, the reason says to reset, nothing closes. The chain coasts
    // to a stop meanwhile.
    pl.run(5 * TICKS_PER_S, |o| assert!(o.run_state == RunState::EStop && o.contactor_closed == [false; 3]));
    assert!(pl.sim.outputs().v_n_m_s.abs() < 0.01, "still coasting at {} m/s", pl.sim.outputs().v_n_m_s);
    let o = pl.step_with(&[Command::Start { order: None }]).clone();
    assert_eq!(o.verdicts(), &[Verdict::Rejected(Refusal::EStopLatched)]);
    let reason = Refusal::EStopLatched.to_string();
    println!("start after e-stop refused: \"{reason}\"");
    assert!(reason.contains("reset"), "{reason}");
    assert!(o.contactor_closed == [false; 3] && o.run_state == RunState::EStop);

    // Reset never starts; a start after it runs up (configured order: auxiliary first).
    let o = pl.step_with(&[Command::Reset]).clone();
    assert_eq!(o.verdicts(), &[Verdict::Accepted]);
    assert!(!o.estop_latched && o.breaker_closed && o.trips.iter().all(Option::is_none));
    assert!(o.contactor_closed == [false; 3] && o.run_state == RunState::Stopped);
    let start_ns = pl.sim.now_ns();
    let o = pl.step_with(&[Command::Start { order: None }]).clone();
    assert_eq!(o.verdicts(), &[Verdict::Accepted]);
    assert_eq!(o.contactor_closed, [false, false, true], "auxiliary drive first");
    assert_eq!(o.run_state, RunState::Starting);
    // Rows are the state at the end of their tick: the time a row first shows a state.
    let (mut main_closed_ns, mut running_ns) = (None, None);
    pl.run(5 * TICKS_PER_S, |o| {
        if main_closed_ns.is_none() && o.contactor_closed[0] && o.contactor_closed[1] {
            main_closed_ns = Some(o.t_ns - start_ns);
        }
        if running_ns.is_none() && o.run_state == RunState::Running {
            running_ns = Some(o.t_ns - start_ns);
        }
    });
    let main = main_closed_ns.expect("main drives close") as f64 * 1e-9;
    let running = running_ns.expect("runs up again") as f64 * 1e-9;
    println!(
        "restart from rest: main drives closed {main:.3} s after start, Running {running:.3} s after start"
    );
    assert_eq!(main_closed_ns, Some(500_000_000), "main_delay_s = 0.5");
    assert!(running > 0.2 && running < 3.0);
    assert_eq!(pl.sim.outputs().contactor_closed, [true; 3]);
}

#[test]
fn short_circuit_record_names_drive_kind_current_and_tick() {
    // A short-circuit setting below the start current makes the direct-on-line start trip at once.
    let mut p = Params::joy_bls();
    p.protection.short_circuit_a = 1500.0;
    let mut pl = Player::new(p, 1, None, &[]);
    let o = pl.step_with(&[Command::Start { order: Some(StartOrder::AllAtOnce) }]).clone();
    assert!(o.trips.iter().all(Option::is_none));
    let o = (0..200)
        .map(|_| pl.step().clone())
        .find(|o| o.trips.iter().any(Option::is_some))
        .expect("trips in 0.2 s");
    println!("short circuit at 1500 A: {:?} at t = {:.3} s", o.trips, o.t_ns as f64 * 1e-9);
    for (d, t) in o.trips.iter().enumerate() {
        let t = t.expect("identical drives trip together");
        assert_eq!((t.kind, usize::from(t.drive), t.tick), (TripKind::ShortCircuit, d, o.tick));
        assert!(t.value >= 1500.0 && t.value < 1500.0 + 200.0, "value {} A", t.value);
        assert_eq!(t.kind.name(), "short_circuit");
    }
    assert!(o.contactor_closed == [false; 3] && o.run_state == RunState::Tripped);
    let o = pl.step_with(&[Command::Start { order: None }]).clone();
    assert_eq!(o.verdicts(), &[Verdict::Rejected(Refusal::TripLatched { drive: 0 })]);
    assert!(Refusal::TripLatched { drive: 0 }.to_string().contains("reset"));
}

/// A local start, `ticks` of running (asserted Running), then a stop on the next tick.
fn started_then_stopped(p: Params, ticks: u64) -> Simulation {
    let mut sim = Simulation::new(p, 1);
    sim.step(&Inputs { commands: &[Command::Start { order: None }] });
    for _ in 0..ticks {
        sim.step(&Inputs::default());
    }
    assert_eq!(sim.outputs().run_state, RunState::Running);
    sim.step(&Inputs { commands: &[Command::Stop] });
    sim
}

/// Regression: with the auxiliary drive first, a restart of a still-moving chain is not Running
/// until the main drives have closed too. (Reclosing onto spinning motors with residual flux
/// draws more than the 2400 A short-circuit setting, as it would on a real face, so this test
/// lifts the restart lockout and raises the setting to look at the run state alone.)
#[test]
fn running_waits_for_the_whole_start_sequence() {
    let mut p = Params::joy_bls();
    p.protection.short_circuit_a = 6000.0;
    p.sequencer.restart_lockout_s = 0.0;
    let mut sim = started_then_stopped(p, 3000);
    for _ in 0..20 {
        sim.step(&Inputs::default());
    }
    assert!(sim.outputs().v_n_m_s > 0.9 * 1.1956, "still at speed");
    let o = sim.step(&Inputs { commands: &[Command::Start { order: None }] });
    assert_eq!(o.run_state, RunState::Starting);
    for k in 0..499 {
        let o = sim.step(&Inputs::default());
        assert_eq!(o.run_state, RunState::Starting, "tick {k} after start: {:?}", o.trips);
    }
    for _ in 0..1000 {
        sim.step(&Inputs::default());
    }
    assert_eq!(sim.outputs().run_state, RunState::Running);
}

/// The local sequencer refuses to reclose onto running-down motors until
/// `sequencer.restart_lockout_s` after the drives last conducted, saying how long is left; at the
/// end of the lockout the restart runs up without tripping short-circuit. Without the lockout,
/// the same early restart trips. A remote controller is not locked out.
#[test]
fn a_local_restart_waits_out_the_lockout_and_then_does_not_trip() {
    use sim_core::ControlMode;
    let start = [Command::Start { order: None }];
    let p = Params::joy_bls();
    assert_eq!(p.sequencer.restart_lockout_s, 1.0);

    // 0.3 s after the stop: refused, with the time left.
    let mut sim = started_then_stopped(p.clone(), 4000);
    for _ in 0..300 {
        sim.step(&Inputs::default());
    }
    let before = sim.outputs().run_state;
    let o = sim.step(&Inputs { commands: &start }).clone();
    let Verdict::Rejected(r @ Refusal::RestartLockout { remaining_s }) = o.verdicts()[0] else {
        panic!("a start 0.3 s after a stop was not refused: {:?}", o.verdicts());
    };
    println!("start 0.3 s after a stop: \"{r}\"");
    assert!((remaining_s - 0.7).abs() < 0.0011, "{remaining_s} s left");
    assert!(r.to_string().contains("restart_lockout_s") && r.to_string().contains("0.70 s"));
    assert!(r.to_string().len() <= 96, "longer than the wire's reason: {r}");
    assert_eq!(o.contactor_closed, [false; 3]);
    assert_eq!(o.run_state, before, "a refused start changes nothing");

    // At the end of the lockout: accepted, and the run-up stays below the short-circuit setting.
    while sim.step(&Inputs::default()).tick < o.tick + 699 {}
    let o = sim.step(&Inputs { commands: &start }).clone();
    assert_eq!(o.verdicts(), &[Verdict::Accepted], "1.0 s after the stop");
    let mut peak = 0.0f64;
    for _ in 0..3000 {
        let o = sim.step(&Inputs::default());
        assert!(o.trips.iter().all(Option::is_none), "trips {:?}", o.trips);
        peak = o.current_a.iter().fold(peak, |m, &i| m.max(i));
    }
    println!("restart 1.0 s after a stop: peak {peak:.0} A RMS (short-circuit setting 2400 A)");
    assert_eq!(sim.outputs().run_state, RunState::Running);

    // Without the lockout, the same restart 0.3 s after the stop trips short-circuit.
    let mut q = p.clone();
    q.sequencer.restart_lockout_s = 0.0;
    let mut sim = started_then_stopped(q, 4000);
    for _ in 0..300 {
        sim.step(&Inputs::default());
    }
    assert_eq!(sim.step(&Inputs { commands: &start }).verdicts(), &[Verdict::Accepted]);
    let tripped = (0..1000).any(|_| {
        sim.step(&Inputs::default()).trips.iter().flatten().any(|t| t.kind == TripKind::ShortCircuit)
    });
    assert!(tripped, "reclosing 0.3 s after a stop did not trip: the lockout guards nothing");

    // In remote control the operator's start goes to the controller, lockout or not.
    let mut sim = started_then_stopped(p, 4000);
    sim.step(&Inputs { commands: &[Command::SetControlMode(ControlMode::Remote)] });
    let o = sim.step(&Inputs { commands: &start });
    assert_eq!(o.verdicts(), &[Verdict::Accepted]);
}
