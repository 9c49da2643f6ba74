use super::*;
use crate::wire::{CONTROL_LOCAL, Status};

const MS: u64 = 1_000_000;

fn status(run_state: u8, operator_command: u32) -> Status {
    Status { tick_ns: MS, control_mode: CONTROL_REMOTE, run_state, operator_command, ..Default::default() }
}

/// A logic that has seen one idle remote status, and its log.
fn idle(settings: Settings) -> (Logic, Vec<Action>) {
    let mut l = Logic::new(settings);
    let mut log = Vec::new();
    l.on_status(&status(0, 0), &mut |a| log.push(a));
    assert_eq!(log, vec![Action::TookOver { phase: Phase::Idle }]);
    log.clear();
    (l, log)
}

/// Feeds one sample per ms over `[from_ms, to_ms)` with `currents(t_ms)`.
fn run(l: &mut Logic, log: &mut Vec<Action>, from_ms: u64, to_ms: u64, currents: impl Fn(u64) -> [f64; 3]) {
    for t in from_ms..to_ms {
        l.on_sample(t * MS, currents(t), &mut |a| log.push(a));
    }
}

/// The sim time (ms) of the first action matching `pred`.
fn when(
    l: &mut Logic,
    from_ms: u64,
    to_ms: u64,
    currents: impl Fn(u64) -> [f64; 3],
    pred: impl Fn(&Action) -> bool,
) -> Option<u64> {
    for t in from_ms..to_ms {
        let mut hit = false;
        l.on_sample(t * MS, currents(t), &mut |a| hit |= pred(&a));
        if hit {
            return Some(t);
        }
    }
    None
}

#[test]
fn the_main_drives_follow_the_auxiliary_drive_whichever_is_later() {
    // The auxiliary current falls below 2·I_n at 0.8 s: later than 0.5 s, so that decides.
    let (mut l, mut log) = idle(Settings::default());
    l.on_status(&status(0, 1), &mut |a| log.push(a));
    run(&mut l, &mut log, 1000, 1001, |_| [0.0; 3]);
    assert_eq!(log, vec![Action::CloseAux]);
    assert_eq!(l.closed(), [false, false, true]);
    let aux = |t: u64| [0.0, 0.0, if t < 1800 { 1500.0 } else { 400.0 }];
    let t = when(&mut l, 1001, 5000, aux, |a| matches!(a, Action::CloseMains { .. }));
    assert_eq!(t, Some(1800));
    assert_eq!(l.closed(), [true; 3]);

    // It falls at 0.2 s: the 0.5 s delay decides.
    let (mut l, mut log) = idle(Settings::default());
    l.on_operator(Operator::Start);
    run(&mut l, &mut log, 1000, 1001, |_| [0.0; 3]);
    let aux = |t: u64| [0.0, 0.0, if t < 1200 { 1500.0 } else { 400.0 }];
    assert_eq!(when(&mut l, 1001, 5000, aux, |a| matches!(a, Action::CloseMains { .. })), Some(1500));
}

#[test]
fn a_start_whose_auxiliary_drive_never_releases_is_abandoned() {
    let (mut l, mut log) = idle(Settings::default());
    l.on_operator(Operator::Start);
    run(&mut l, &mut log, 0, 1, |_| [0.0; 3]);
    let stuck = |_| [0.0, 0.0, 1200.0];
    let t = when(&mut l, 1, 20_000, stuck, |a| *a == Action::OpenAll { cause: StopCause::StartTimeout });
    assert_eq!(t, Some(10_000));
    assert_eq!((l.phase(), l.request()), (Phase::Idle, REQUEST_START_FAILED));
}

#[test]
fn the_operator_stop_opens_everything() {
    let (mut l, mut log) = idle(Settings::default());
    l.on_operator(Operator::Start);
    run(&mut l, &mut log, 0, 2000, |_| [100.0; 3]);
    assert_eq!(l.phase(), Phase::AllOn);
    l.on_operator(Operator::Stop);
    log.clear();
    run(&mut l, &mut log, 2000, 2001, |_| [100.0; 3]);
    assert_eq!(log, vec![Action::OpenAll { cause: StopCause::Operator }]);
    assert_eq!(l.closed(), [false; 3]);
}

#[test]
fn above_i_pn_for_more_than_2_s_asks_to_cut_the_load() {
    let (mut l, mut log) = idle(Settings::default());
    l.on_operator(Operator::Start);
    run(&mut l, &mut log, 0, 1000, |_| [100.0; 3]);
    l.on_status(&status(RUN_RUNNING, 0), &mut |a| log.push(a));
    let load = |t: u64| [if (2000..6000).contains(&t) { 330.0 } else { 300.0 }, 300.0, 300.0];
    let raised = when(&mut l, 1000, 10_000, load, |a| *a == Action::Request { code: REQUEST_CUT_LOAD });
    assert_eq!(raised, Some(4001), "more than 2 s after 2.000 s");
    let cleared = when(&mut l, 4002, 12_000, load, |a| *a == Action::Request { code: REQUEST_NONE });
    assert_eq!(cleared, Some(8001), "below again for more than 2 s");
    assert_eq!(l.phase(), Phase::AllOn, "a request, not a stop");
}

#[test]
fn the_thermal_image_stops_before_the_relay_would_trip() {
    let s = Settings { thermal_tau_s: 10.0, ..Settings::default() };
    let (mut l, mut log) = idle(s);
    l.on_operator(Operator::Start);
    run(&mut l, &mut log, 0, 1, |_| [0.0; 3]);
    l.on_status(&status(RUN_RUNNING, 0), &mut |a| log.push(a));
    let t = when(&mut l, 1, 60_000, |_| [500.0, 300.0, 300.0], |a| matches!(a, Action::OpenAll { .. }));
    // θ = I²(1 − e^(−t/τ)) reaches 0.9·I_pn² at t = −τ·ln(1 − 0.9·I_pn²/I²) ≈ 4.66 s.
    let expect = -10.0 * (1.0 - 0.9 * 321.6f64.powi(2) / 500.0f64.powi(2)).ln();
    let t = t.expect("stopped") as f64 / 1000.0;
    assert!((t - expect).abs() < 0.01, "stopped at {t} s, expected {expect} s");
    assert!((0.9..0.901).contains(&l.thermal_fraction(0)), "{}", l.thermal_fraction(0));
    assert_eq!(l.request(), REQUEST_THERMAL_STOP);

    // A start is refused until the image has cooled below 80 %, which also clears the request.
    l.on_operator(Operator::Start);
    log.clear();
    run(&mut l, &mut log, 5000, 5001, |_| [0.0; 3]);
    assert!(matches!(log[..], [Action::StartRefused { .. }]), "{log:?}");
    let cooled = when(&mut l, 5001, 60_000, |_| [0.0; 3], |a| *a == Action::Request { code: REQUEST_NONE });
    assert!(cooled.is_some());
    assert!(l.thermal_fraction(0) < 0.8);
    l.on_operator(Operator::Start);
    log.clear();
    run(&mut l, &mut log, 60_000, 60_001, |_| [0.0; 3]);
    assert_eq!(log, vec![Action::CloseAux]);
}

#[test]
fn a_trip_opens_everything_and_waits_for_the_next_start() {
    let (mut l, mut log) = idle(Settings::default());
    l.on_operator(Operator::Start);
    run(&mut l, &mut log, 0, 2000, |_| [100.0; 3]);
    let mut tripped = status(RUN_TRIPPED, 0);
    tripped.drives[1].trip_code = 6;
    log.clear();
    l.on_status(&tripped, &mut |a| log.push(a));
    assert_eq!(log, vec![Action::OpenAll { cause: StopCause::Latched }]);
    // Reset (Stopped again): nothing happens until a start.
    l.on_status(&status(0, 0), &mut |a| log.push(a));
    run(&mut l, &mut log, 2000, 3000, |_| [0.0; 3]);
    assert_eq!(l.phase(), Phase::Idle);
    l.on_status(&status(0, 1), &mut |a| log.push(a));
    log.clear();
    run(&mut l, &mut log, 3000, 3001, |_| [0.0; 3]);
    assert_eq!(log, vec![Action::CloseAux]);
}

#[test]
fn the_first_remote_status_takes_over_bumplessly() {
    let mut l = Logic::new(Settings::default());
    let mut s = status(RUN_RUNNING, 0);
    for d in &mut s.drives {
        d.contactor = 1;
        d.control_voltage = 1;
        d.thermal_fraction = 0.5;
    }
    let mut log = Vec::new();
    l.on_status(&s, &mut |a| log.push(a));
    assert_eq!(log, vec![Action::TookOver { phase: Phase::AllOn }]);
    assert!((l.thermal_fraction(2) - 0.5).abs() < 1e-12, "seeded from the relay");

    // Leaving remote control drops everything; coming back takes over again.
    s.control_mode = CONTROL_LOCAL;
    log.clear();
    l.on_status(&s, &mut |a| log.push(a));
    assert_eq!(log, vec![Action::OpenAll { cause: StopCause::Local }]);
    assert!(!l.remote());
}
