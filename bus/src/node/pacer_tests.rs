//! Unit tests of the [`super::Pacer`] on a fake clock: skip-and-count, no burst after a jump
//! or a pause, paused steps, afap and lockstep.

use super::*;
use crate::node::clock::FakeClock;

const TICK_NS: u64 = 1_000_000;

/// Steps `n` ticks that each take `compute_ns`; returns their wake-ups.
fn run(p: &mut Pacer, clock: &FakeClock, c: &mut LoopCounters, n: usize, compute_ns: u64) -> Vec<u64> {
    let mut wakes = Vec::new();
    for _ in 0..n {
        let Pace::Go(w) = p.next(clock, c) else { panic!("expected a tick") };
        clock.advance(compute_ns);
        p.finish_tick(&w, clock.now_ns(), c);
        wakes.push(w.wake_ns);
    }
    wakes
}

fn spaced_by(wakes: &[u64], period_ns: u64) -> bool {
    wakes.windows(2).all(|w| w[1] - w[0] == period_ns)
}

#[test]
fn realtime_wakes_on_every_deadline() {
    let clock = FakeClock::at(1_000_000_000);
    let mut p = Pacer::new(TimeMode::Realtime { speed: 1.0 }, TICK_NS);
    let mut c = LoopCounters::default();
    let wakes = run(&mut p, &clock, &mut c, 10, 100_000);
    assert_eq!(wakes[0], 1_000_000_000 + TICK_NS, "the first deadline is one period from now");
    assert!(spaced_by(&wakes, TICK_NS));
    assert_eq!((c.ticks, c.misses, c.overruns), (10, 0, 0));
}

#[test]
fn speed_scales_the_period() {
    let clock = FakeClock::at(0);
    let mut p = Pacer::new(TimeMode::Realtime { speed: 4.0 }, TICK_NS);
    let mut c = LoopCounters::default();
    assert!(spaced_by(&run(&mut p, &clock, &mut c, 5, 0), TICK_NS / 4));
    assert_eq!(p.speed(), 4.0);
}

#[test]
fn a_clock_jump_of_five_periods_is_five_counted_misses_and_no_burst() {
    let clock = FakeClock::at(0);
    let mut p = Pacer::new(TimeMode::Realtime { speed: 1.0 }, TICK_NS);
    let mut c = LoopCounters::default();
    let before = run(&mut p, &clock, &mut c, 3, 10_000);
    let next_deadline = before[2] + TICK_NS;
    // The loop was held up (e.g. the machine stalled): it looks at the clock 5 periods after
    // its next deadline.
    clock.sleep_until(next_deadline + 5 * TICK_NS);
    let Pace::Go(w) = p.next(&clock, &mut c) else { panic!("expected a tick") };
    assert_eq!(w.skipped, 5);
    assert_eq!(w.lateness_ns, 5 * TICK_NS);
    assert_eq!((c.misses, c.longest_miss_run), (5, 5));
    p.finish_tick(&w, clock.now_ns(), &mut c);
    // No burst: the ticks after it keep one period apart, and nothing more is missed.
    let after = run(&mut p, &clock, &mut c, 5, 10_000);
    assert_eq!(after[0] - w.wake_ns, TICK_NS);
    assert!(spaced_by(&after, TICK_NS));
    assert_eq!(c.misses, 5);
    assert_eq!(c.ticks, 9);
}

#[test]
fn the_longest_miss_run_spans_consecutive_skips_only() {
    let clock = FakeClock::at(0);
    let mut p = Pacer::new(TimeMode::Realtime { speed: 1.0 }, TICK_NS);
    let mut c = LoopCounters::default();
    let mut last = run(&mut p, &clock, &mut c, 1, 0)[0];
    for late in [2, 3, 0, 1] {
        clock.sleep_until(last + TICK_NS + late * TICK_NS);
        last = run(&mut p, &clock, &mut c, 1, 0)[0];
    }
    assert_eq!(c.misses, 6);
    assert_eq!(c.longest_miss_run, 5);
}

#[test]
fn work_longer_than_a_period_is_an_overrun() {
    let clock = FakeClock::at(0);
    let mut p = Pacer::new(TimeMode::Realtime { speed: 1.0 }, TICK_NS);
    let mut c = LoopCounters::default();
    run(&mut p, &clock, &mut c, 1, TICK_NS + 1);
    run(&mut p, &clock, &mut c, 1, TICK_NS);
    assert_eq!(c.overruns, 1);
}

#[test]
fn a_pause_then_resume_does_not_burst() {
    let clock = FakeClock::at(0);
    let mut p = Pacer::new(TimeMode::Realtime { speed: 1.0 }, TICK_NS);
    let mut c = LoopCounters::default();
    let before = run(&mut p, &clock, &mut c, 5, 1_000);
    p.set_time(TimeRequest::Pause, false).unwrap();
    assert_eq!(p.code(), TIME_PAUSED);
    // Paused for a second: the loop idles (napping on the clock), nothing is stepped.
    for _ in 0..1000 {
        assert_eq!(p.next(&clock, &mut c), Pace::Idle);
        clock.sleep_until(clock.now_ns() + 1_000_000);
    }
    p.set_time(TimeRequest::Resume, false).unwrap();
    let resumed_at = clock.now_ns();
    let after = run(&mut p, &clock, &mut c, 5, 1_000);
    assert_eq!(after[0], resumed_at + TICK_NS, "the deadlines restart from the resume");
    assert!(spaced_by(&after, TICK_NS));
    assert!(after[0] > before[4] + 900 * TICK_NS);
    assert_eq!((c.misses, c.ticks), (0, 10));
}

#[test]
fn paused_steps_run_as_fast_as_possible_then_idle_again() {
    let clock = FakeClock::at(0);
    let mut p = Pacer::new(TimeMode::Paused { speed: 1.0 }, TICK_NS);
    let mut c = LoopCounters::default();
    assert_eq!(p.next(&clock, &mut c), Pace::Idle);
    assert_eq!(p.add_steps(3), Some(0));
    assert_eq!(p.add_steps(2), Some(3), "more steps queue after those to go");
    let wakes = run(&mut p, &clock, &mut c, 5, 0);
    assert!(wakes.iter().all(|w| *w == 0), "no sleeping while stepping");
    assert_eq!(p.next(&clock, &mut c), Pace::Idle);
    assert_eq!(p.watchdog_pace(), WatchdogPace::Off);
    p.set_time(TimeRequest::Resume, false).unwrap();
    assert_eq!(p.code(), TIME_REALTIME);
    assert_eq!(p.add_steps(1), None, "stepping works only while paused");
}

#[test]
fn afap_never_sleeps_and_is_refused_with_remote_control() {
    let clock = FakeClock::at(7);
    let mut p = Pacer::new(TimeMode::Realtime { speed: 1.0 }, TICK_NS);
    let mut c = LoopCounters::default();
    assert_eq!(p.set_time(TimeRequest::Afap, true), Err((REASON_CONFLICT, CONFLICT)));
    p.set_time(TimeRequest::Afap, false).unwrap();
    assert!(run(&mut p, &clock, &mut c, 3, 0).iter().all(|w| *w == 7));
    p.set_time(TimeRequest::Pause, false).unwrap();
    assert_eq!(p.set_time(TimeRequest::Resume, true), Err((REASON_CONFLICT, CONFLICT)));
    assert!(p.afap() && p.code() == TIME_PAUSED);
}

#[test]
fn lockstep_waits_for_the_controller() {
    let clock = FakeClock::at(0);
    let mut p = Pacer::new(TimeMode::Lockstep, TICK_NS);
    let mut c = LoopCounters::default();
    assert_eq!(p.next(&clock, &mut c), Pace::Lockstep);
    assert_eq!(p.watchdog_pace(), WatchdogPace::Lockstep);
    clock.advance(5_000);
    let w = p.released(&clock);
    assert_eq!(w, Wake { wake_ns: 5_000, lateness_ns: 0, skipped: 0 });
    p.finish_tick(&w, 6_000, &mut c);
    p.interrupted();
    let r = p.finish_tick(&p.released(&clock), 6_000, &mut c);
    assert_eq!(r.cycle_ns, 0, "no cycle across an interrupted wait");
}
