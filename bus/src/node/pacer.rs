//! The [`Pacer`]: the time mode as a state machine (realtime ×speed, afap, lockstep, and a
//! pause over any of them with `HMI_STEP` ticks to go) and the realtime deadlines. Deadlines
//! are absolute (t0 + slot · period), restarted from "now" on every change of mode; deadlines
//! already past when the loop wakes are skipped and counted, never stepped in a burst. Time is
//! read, and slept on, only through a [`Clock`].

use super::TimeMode;
use super::clock::Clock;
use super::counters::LoopCounters;
use crate::convert::TimeRequest;
use crate::health::TickRecord;
use crate::wire::{REASON_CONFLICT, TIME_AFAP, TIME_LOCKSTEP, TIME_PAUSED, TIME_REALTIME};

/// Why remote control and afap do not mix (the reply's reason text).
pub const CONFLICT: &str = "remote control with afap is refused (nothing paces the controller): use lockstep";

/// The pace of the loop when it is not paused.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Running {
    Realtime { speed: f64 },
    Afap,
    Lockstep,
}

/// What the loop does next.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Pace {
    /// Paused with no step to go: serve the HMI and nap.
    Idle,
    /// Wait for the controller's command for the next tick (or the lockstep timeout), then
    /// [`Pacer::released`].
    Lockstep,
    /// Step the next tick now.
    Go(Wake),
}

/// A wake-up for one tick, ns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Wake {
    pub wake_ns: u64,
    /// After the deadline (0 without deadlines).
    pub lateness_ns: u64,
    /// Deadlines skipped right before this one (to note).
    pub skipped: u64,
}

/// Which watchdog applies under the current pace.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WatchdogPace {
    /// The heartbeat's age against the watchdog time.
    Realtime,
    /// The lockstep wait's timeout.
    Lockstep,
    /// Suspended (paused, stepping, afap).
    Off,
}

/// The time mode and the deadline clock.
#[derive(Debug)]
pub struct Pacer {
    running: Running,
    paused: bool,
    /// Ticks still to step while paused, the one in progress included.
    steps: u64,
    /// The deadline clock restarts from now before the next tick (set on every change).
    reanchor: bool,
    tick_ns: u64,
    period_ns: u64,
    t0_ns: u64,
    slot: u64,
    /// The previous tick's wake-up (0 = none: the first tick, or after idling).
    prev_wake_ns: u64,
    miss_run: u64,
}

impl Pacer {
    pub fn new(mode: TimeMode, tick_ns: u64) -> Self {
        let (running, paused) = match mode {
            TimeMode::Realtime { speed } => (Running::Realtime { speed }, false),
            TimeMode::Afap => (Running::Afap, false),
            TimeMode::Lockstep => (Running::Lockstep, false),
            TimeMode::Paused { speed } => (Running::Realtime { speed }, true),
        };
        Self {
            running,
            paused,
            steps: 0,
            reanchor: true,
            tick_ns,
            period_ns: 0,
            t0_ns: 0,
            slot: 0,
            prev_wake_ns: 0,
            miss_run: 0,
        }
    }

    /// Paused with no step to go.
    #[inline]
    pub fn idle(&self) -> bool {
        self.paused && self.steps == 0
    }

    /// Waiting for controllers: lockstep, not paused.
    #[inline]
    pub fn lockstep(&self) -> bool {
        !self.paused && self.running == Running::Lockstep
    }

    /// The running pace is afap (paused or not): remote control is refused.
    #[inline]
    pub fn afap(&self) -> bool {
        self.running == Running::Afap
    }

    #[inline]
    pub fn watchdog_pace(&self) -> WatchdogPace {
        match (self.paused, self.running) {
            (false, Running::Realtime { .. }) => WatchdogPace::Realtime,
            (false, Running::Lockstep) => WatchdogPace::Lockstep,
            _ => WatchdogPace::Off,
        }
    }

    /// The `TIME_*` code of the mode.
    #[inline]
    pub fn code(&self) -> u8 {
        if self.paused {
            return TIME_PAUSED;
        }
        match self.running {
            Running::Realtime { .. } => TIME_REALTIME,
            Running::Afap => TIME_AFAP,
            Running::Lockstep => TIME_LOCKSTEP,
        }
    }

    /// The realtime speed factor (0 when not pacing in realtime).
    #[inline]
    pub fn speed(&self) -> f64 {
        match (self.paused, self.running) {
            (false, Running::Realtime { speed }) => speed,
            _ => 0.0,
        }
    }

    /// The realtime period, ns (0 = no deadlines).
    fn current_period_ns(&self) -> u64 {
        match (self.paused, self.running) {
            (false, Running::Realtime { speed }) => ((self.tick_ns as f64 / speed).round() as u64).max(1),
            _ => 0,
        }
    }

    /// An operator's change of mode; `remote`: the plant is (or starts) in remote control.
    /// Restarts the deadlines and cancels steps to go.
    pub fn set_time(&mut self, t: TimeRequest, remote: bool) -> Result<(), (u32, &'static str)> {
        match t {
            TimeRequest::Realtime { speed } => {
                self.running = Running::Realtime { speed };
                self.paused = false;
            }
            TimeRequest::Afap | TimeRequest::Resume
                if remote && (t == TimeRequest::Afap || (self.paused && self.running == Running::Afap)) =>
            {
                return Err((REASON_CONFLICT, CONFLICT));
            }
            TimeRequest::Afap => {
                self.running = Running::Afap;
                self.paused = false;
            }
            TimeRequest::Lockstep => {
                self.running = Running::Lockstep;
                self.paused = false;
            }
            TimeRequest::Pause => self.paused = true,
            TimeRequest::Resume => self.paused = false,
        }
        self.steps = 0;
        self.reanchor = true;
        Ok(())
    }

    /// `HMI_STEP n` while paused: returns how many steps were still to go (the first new
    /// step is that many ticks on); `None` when not paused.
    pub fn add_steps(&mut self, n: u64) -> Option<u64> {
        if !self.paused {
            return None;
        }
        let before = self.steps;
        self.steps += n;
        Some(before)
    }

    /// Decides the next tick: sleeps to its deadline in realtime (skipping and counting those
    /// already past), at once otherwise.
    pub fn next(&mut self, clock: &impl Clock, counters: &mut LoopCounters) -> Pace {
        if self.idle() {
            self.prev_wake_ns = 0;
            return Pace::Idle;
        }
        if self.reanchor {
            // A new pace starts from now: the deadlines missed while paused, waiting or at
            // another speed are not counted, let alone stepped.
            self.reanchor = false;
            self.period_ns = self.current_period_ns();
            self.t0_ns = clock.now_ns() + self.period_ns;
            self.slot = 0;
        }
        if self.period_ns == 0 {
            return if self.lockstep() { Pace::Lockstep } else { Pace::Go(self.released(clock)) };
        }
        let deadline = self.t0_ns + self.slot * self.period_ns;
        clock.sleep_until(deadline);
        let wake_ns = clock.now_ns();
        let lateness_ns = wake_ns.saturating_sub(deadline);
        // Skip and count: deadlines already past are not stepped (never a burst).
        let skipped = lateness_ns / self.period_ns;
        if skipped > 0 {
            counters.misses += skipped;
            self.miss_run += skipped;
            counters.longest_miss_run = counters.longest_miss_run.max(self.miss_run);
            self.slot += skipped;
        } else {
            self.miss_run = 0;
        }
        Pace::Go(Wake { wake_ns, lateness_ns, skipped })
    }

    /// A tick with no deadline starts now (after a lockstep wait that released it).
    pub fn released(&self, clock: &impl Clock) -> Wake {
        Wake { wake_ns: clock.now_ns(), lateness_ns: 0, skipped: 0 }
    }

    /// A lockstep wait was cut short (stop, or a change of mode): the next tick has no cycle.
    pub fn interrupted(&mut self) {
        self.prev_wake_ns = 0;
    }

    /// After a tick that woke at `wake` and finished at `done_ns`: counts it (and an overrun),
    /// moves on a slot and a step, and returns its timing for the helper.
    pub fn finish_tick(&mut self, wake: &Wake, done_ns: u64, counters: &mut LoopCounters) -> TickRecord {
        let compute_ns = done_ns - wake.wake_ns;
        if self.period_ns > 0 && compute_ns > self.period_ns {
            counters.overruns += 1;
        }
        let cycle_ns = if self.prev_wake_ns == 0 { 0 } else { wake.wake_ns - self.prev_wake_ns };
        self.prev_wake_ns = wake.wake_ns;
        self.slot += 1;
        counters.ticks += 1;
        if self.paused && self.steps > 0 {
            self.steps -= 1;
            if self.steps == 0 {
                // The deadline clock restarts when the pause ends.
                self.reanchor = true;
            }
        }
        TickRecord { lateness_ns: wake.lateness_ns, compute_ns, cycle_ns }
    }
}

#[cfg(test)]
#[path = "pacer_tests.rs"]
mod tests;
