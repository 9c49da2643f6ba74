//! Unit tests of [`super::ControllerIntake`] without iceoryx2: commands come from closures,
//! events go into a `Vec`, time from a fake clock.

use super::*;
use crate::health::Note;
use crate::node::clock::{Clock, FakeClock};

const MS: u64 = 1_000_000;

fn intake() -> ControllerIntake {
    ControllerIntake::new(1000, Watchdog::new(100 * MS, 1000 * MS))
}

fn command(for_tick: u64, heartbeat: u64) -> ControlCommand {
    ControlCommand { for_tick, heartbeat, ..Default::default() }
}

/// A source of `n` commands for the next tick, each with a new heartbeat; counts what it gave.
fn flood(n: u64, given: &mut u64) -> impl FnMut() -> Option<ControlCommand> + '_ {
    move || {
        (*given < n).then(|| {
            *given += 1;
            command(FOR_NEXT_TICK, *given)
        })
    }
}

#[test]
fn at_most_256_commands_are_taken_per_tick() {
    let mut c = intake();
    let (mut events, mut counters, mut given) = (Vec::new(), LoopCounters::default(), 0);
    c.take(0, 0, flood(1000, &mut given), &mut events, &mut counters);
    assert_eq!(given, MAX_CONTROL_PER_TICK as u64);
    c.take(1, 0, flood(1000, &mut given), &mut events, &mut counters);
    assert_eq!(given, 2 * MAX_CONTROL_PER_TICK as u64, "the rest waits for the next tick");
    assert!(events.is_empty());
    assert_eq!(counters.rejected_commands, 0);
}

#[test]
fn at_most_8_rejections_a_tick_are_published_and_all_are_counted() {
    let mut c = intake();
    let (mut events, mut counters) = (Vec::new(), LoopCounters::default());
    // 20 commands for a past tick at tick 10.
    let mut n = 0;
    let mut past = || {
        n += 1;
        (n <= 20).then(|| command(3, n))
    };
    c.take(10, 0, &mut past, &mut events, &mut counters);
    assert_eq!(counters.rejected_commands, 20);
    assert_eq!(counters.last_reject_reason, REASON_PAST_TICK);
    assert_eq!(events.len(), MAX_REJECT_EVENTS_PER_TICK as usize);
    assert!(
        events
            .iter()
            .all(|e| e.kind == EVENT_CONTROL_REJECTED && e.tick == 10 && e.reason == REASON_PAST_TICK)
    );
    assert_eq!(
        events.iter().map(|e| e.arg1).collect::<Vec<_>>(),
        (1..=8).collect::<Vec<_>>(),
        "the first ones"
    );
    assert_eq!(counters.events, 8);
    // The next tick may publish 8 again.
    let mut m = 100;
    c.take(
        11,
        0,
        || {
            m += 1;
            (m <= 110).then(|| command(3, m))
        },
        &mut events,
        &mut counters,
    );
    assert_eq!(events.len(), 16);
    assert_eq!(counters.rejected_commands, 30);
}

#[test]
fn the_checks_reject_stale_heartbeats_and_ticks_out_of_reach() {
    let mut c = intake();
    let (mut events, mut counters) = (Vec::new(), LoopCounters::default());
    let mut script =
        [command(5, 1), command(6, 1), command(4, 2), command(5 + 1001, 3), command(5 + 1000, 4)].into_iter();
    c.take(5, 0, || script.next(), &mut events, &mut counters);
    let reasons: Vec<u32> = events.iter().map(|e| e.reason).collect();
    assert_eq!(reasons, [REASON_STALE_HEARTBEAT, REASON_PAST_TICK, REASON_TOO_FAR_AHEAD]);
    assert!(c.has_frame_for(5) && c.has_frame_for(1005) && !c.has_frame_for(6));
    assert_eq!(c.watchdog.heartbeat(), Some(4));
}

#[test]
fn the_last_command_for_a_tick_wins_and_latching_drops_the_past() {
    let mut c = intake();
    let (mut events, mut counters) = (Vec::new(), LoopCounters::default());
    let mut script = [command(2, 1), command(2, 2), command(3, 3)].into_iter();
    c.take(0, 0, || script.next(), &mut events, &mut counters);
    let mut batch = Batch::default();
    c.latch(1, &mut batch);
    assert!(batch.commands().is_empty(), "nothing for tick 1");
    c.latch(2, &mut batch);
    assert_eq!(batch.commands().len(), 1);
    assert_eq!(batch.source(0), (SOURCE_CONTROLLER, 2));
    assert!(!c.has_frame_for(2) && c.has_frame_for(3));
}

#[test]
fn held_commands_are_limited() {
    let mut c = intake();
    let (mut events, mut counters) = (Vec::new(), LoopCounters::default());
    let mut n = 0;
    let mut ahead = || {
        n += 1;
        (n <= PENDING_CAPACITY as u64 + 1).then(|| command(n, n))
    };
    c.take(0, 0, &mut ahead, &mut events, &mut counters);
    c.take(0, 0, &mut ahead, &mut events, &mut counters);
    assert_eq!(counters.rejected_commands, 1);
    assert_eq!(counters.last_reject_reason, REASON_TOO_MANY);
}

#[test]
fn a_silent_controller_trips_the_watchdog_at_its_limit_not_one_tick_early() {
    let clock = FakeClock::at(0);
    let mut c = intake();
    let (mut events, mut counters, mut batch) = (Vec::new(), LoopCounters::default(), Batch::default());
    // Tick 0: one command, then silence; remote control from tick 0's step.
    let mut once = Some(command(FOR_NEXT_TICK, 9));
    c.take(0, clock.now_ns(), || once.take(), &mut events, &mut counters);
    c.watchdog.observe(sim_core::command::ControlMode::Remote, clock.now_ns());
    let mut tripped_at = None;
    for k in 1..=200 {
        clock.sleep_until(k * MS);
        batch.clear();
        c.take(k, clock.now_ns(), || None, &mut events, &mut counters);
        if let Some(e) = c.watch(WatchdogPace::Realtime, k, clock.now_ns(), false, &mut batch) {
            assert_eq!(batch.commands(), [Command::WatchdogExpired]);
            assert_eq!(e.note, Note::WatchdogExpired { tick: k, silent_ms: k });
            tripped_at = Some(k);
            break;
        }
    }
    // Silent 100 ms (tick 100): no trip; 100 ms + one tick: trip.
    assert_eq!(tripped_at, Some(101));
}
