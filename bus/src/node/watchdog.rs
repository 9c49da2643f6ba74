//! The controller watchdog (remote control only). `realtime`: the heartbeat unchanged for
//! longer than the watchdog time (wall time, read through the loop's clock) trips every drive
//! (`WatchdogExpired`), once; `lockstep`: the wait for a tick timed out. When the controller is
//! back (a fresh heartbeat in time; in lockstep a command that released a tick) the node says so
//! (`ControllerAlive`). Suspended while paused (and stepping) and in afap.

use super::pacer::WatchdogPace;
use crate::health::Note;
use sim_core::command::{Command, ControlMode};

/// What the watchdog decided at a tick: the command to latch and the note for the log.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WatchdogEdge {
    pub command: Command,
    pub note: Note,
}

/// The watchdog's state, ns of the loop's clock.
#[derive(Debug)]
pub struct Watchdog {
    watchdog_ns: u64,
    lockstep_timeout_ns: u64,
    /// The last heartbeat taken (a repeated one is stale).
    heartbeat: Option<u64>,
    heartbeat_wall_ns: u64,
    /// Since when the plant is in remote control (`None` = local).
    remote_since_ns: Option<u64>,
    tripped: bool,
}

impl Watchdog {
    pub fn new(watchdog_ns: u64, lockstep_timeout_ns: u64) -> Self {
        Self {
            watchdog_ns,
            lockstep_timeout_ns,
            heartbeat: None,
            heartbeat_wall_ns: 0,
            remote_since_ns: None,
            tripped: false,
        }
    }

    /// The last heartbeat taken.
    #[inline]
    pub fn heartbeat(&self) -> Option<u64> {
        self.heartbeat
    }

    /// A command with heartbeat `hb` was taken at `wake_ns`.
    #[inline]
    pub fn feed(&mut self, hb: u64, wake_ns: u64) {
        self.heartbeat = Some(hb);
        self.heartbeat_wall_ns = wake_ns;
    }

    /// After a tick's step: the plant's control mode (remote control starts the watch).
    #[inline]
    pub fn observe(&mut self, mode: ControlMode, wake_ns: u64) {
        match mode {
            ControlMode::Remote if self.remote_since_ns.is_none() => self.remote_since_ns = Some(wake_ns),
            ControlMode::Local => self.remote_since_ns = None,
            _ => {}
        }
    }

    /// Whether `Status` shows the controller alive.
    #[inline]
    pub fn controller_alive(&self) -> bool {
        self.remote_since_ns.is_some() && !self.tripped && self.heartbeat.is_some()
    }

    /// After a change of pace the controller gets a fresh watchdog period (it may have stopped
    /// sending while nothing was stepped); a tripped watchdog stays tripped.
    pub fn grace(&mut self, now_ns: u64) {
        if self.tripped {
            return;
        }
        self.heartbeat_wall_ns = now_ns;
        if self.remote_since_ns.is_some() {
            self.remote_since_ns = Some(now_ns);
        }
    }

    /// The check before tick `k`, woken at `wake_ns`; `expired`: the lockstep wait for k timed
    /// out.
    pub fn check(&mut self, pace: WatchdogPace, k: u64, wake_ns: u64, expired: bool) -> Option<WatchdogEdge> {
        let since = self.remote_since_ns?;
        let (missing, back, silent_ns) = match pace {
            WatchdogPace::Realtime => {
                let last = if self.heartbeat.is_some() { self.heartbeat_wall_ns.max(since) } else { since };
                let silent = wake_ns.saturating_sub(last);
                (silent > self.watchdog_ns, silent <= self.watchdog_ns, silent)
            }
            WatchdogPace::Lockstep => (expired, !expired, self.lockstep_timeout_ns),
            WatchdogPace::Off => return None,
        };
        if !self.tripped && missing {
            self.tripped = true;
            let note = Note::WatchdogExpired { tick: k, silent_ms: silent_ns / 1_000_000 };
            Some(WatchdogEdge { command: Command::WatchdogExpired, note })
        } else if self.tripped && back {
            self.tripped = false;
            Some(WatchdogEdge { command: Command::ControllerAlive, note: Note::ControllerAlive { tick: k } })
        } else {
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::node::clock::{Clock, FakeClock};

    const MS: u64 = 1_000_000;

    /// Remote control from `t0`, one heartbeat then; ticks of 1 ms until the first edge.
    fn first_trip_after(watchdog_ns: u64) -> (u64, WatchdogEdge) {
        let clock = FakeClock::at(50 * MS);
        let t0 = clock.now_ns();
        let mut w = Watchdog::new(watchdog_ns, 1000 * MS);
        w.feed(1, t0);
        w.observe(ControlMode::Remote, t0);
        for k in 1..10_000 {
            clock.sleep_until(t0 + k * MS);
            if let Some(e) = w.check(WatchdogPace::Realtime, k, clock.now_ns(), false) {
                return (clock.now_ns() - t0, e);
            }
        }
        panic!("never tripped");
    }

    #[test]
    fn trips_at_its_limit_and_not_one_tick_early() {
        let (silent, e) = first_trip_after(100 * MS);
        // Silent for 100 ms: no trip; 100 ms + one tick: trip.
        assert_eq!(silent, 101 * MS);
        assert_eq!(e.command, Command::WatchdogExpired);
        assert_eq!(e.note, Note::WatchdogExpired { tick: 101, silent_ms: 101 });
    }

    #[test]
    fn trips_once_and_says_when_the_controller_is_back() {
        let mut w = Watchdog::new(100 * MS, 1000 * MS);
        w.observe(ControlMode::Remote, 0);
        assert!(!w.controller_alive(), "no heartbeat yet");
        assert_eq!(w.check(WatchdogPace::Realtime, 0, 100 * MS, false), None);
        assert!(w.check(WatchdogPace::Realtime, 1, 101 * MS, false).is_some());
        assert_eq!(w.check(WatchdogPace::Realtime, 2, 500 * MS, false), None, "once");
        w.grace(600 * MS);
        w.feed(7, 600 * MS);
        let e = w.check(WatchdogPace::Realtime, 3, 601 * MS, false).unwrap();
        assert_eq!(e.command, Command::ControllerAlive);
        assert!(w.controller_alive());
    }

    #[test]
    fn a_change_of_pace_gives_a_fresh_period() {
        let mut w = Watchdog::new(100 * MS, 1000 * MS);
        w.feed(1, 0);
        w.observe(ControlMode::Remote, 0);
        w.grace(1000 * MS);
        assert_eq!(w.check(WatchdogPace::Realtime, 5, 1100 * MS, false), None);
        assert!(w.check(WatchdogPace::Realtime, 6, 1101 * MS, false).is_some());
    }

    #[test]
    fn lockstep_trips_on_a_timed_out_wait_and_local_control_never() {
        let mut w = Watchdog::new(100 * MS, 1000 * MS);
        assert_eq!(w.check(WatchdogPace::Lockstep, 0, 0, true), None, "local control");
        w.observe(ControlMode::Remote, 0);
        assert_eq!(w.check(WatchdogPace::Lockstep, 0, 5000 * MS, false), None);
        let e = w.check(WatchdogPace::Lockstep, 1, 5000 * MS, true).unwrap();
        assert_eq!(e.note, Note::WatchdogExpired { tick: 1, silent_ms: 1000 });
        assert_eq!(w.check(WatchdogPace::Off, 2, 9000 * MS, false), None, "suspended");
        assert_eq!(
            w.check(WatchdogPace::Lockstep, 2, 9000 * MS, false).unwrap().command,
            Command::ControllerAlive
        );
        w.observe(ControlMode::Local, 0);
        assert_eq!(w.check(WatchdogPace::Realtime, 3, u64::MAX, false), None);
    }
}
