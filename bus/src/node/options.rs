//! What `scraper-sim run` decides before the node's loop starts: [`NodeOptions`] (checked by
//! `validate`), the starting [`TimeMode`], and the [`LoopEdge`] hook for tests.

use crate::error::BusError;
use crate::recorder::RecordOptions;
use crate::rt::RtRequest;
use crate::services;
use crate::wire::MAX_SPEED;
use sim_core::command::ControlMode;
use sim_core::scenario::TimedCommand;

/// How the node paces its ticks (at the start; HMI requests change it at run time).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TimeMode {
    /// On wall-clock deadlines, `speed` sim seconds per wall second.
    Realtime { speed: f64 },
    /// As fast as possible.
    Afap,
    /// Tick k only once the controller's command for k has arrived (or the lockstep timeout
    /// expired): see the module docs of [`crate::node`].
    Lockstep,
    /// Nothing stepped until `HMI_STEP`; `resume` continues in realtime at `speed`.
    Paused { speed: f64 },
}

impl TimeMode {
    /// `realtime`, `afap`, `lockstep` or `paused` (as in recordings' headers).
    pub fn name(&self) -> &'static str {
        match self {
            Self::Realtime { .. } => "realtime",
            Self::Afap => "afap",
            Self::Lockstep => "lockstep",
            Self::Paused { .. } => "paused",
        }
    }
}

/// Everything `scraper-sim run` decides before the loop starts.
#[derive(Debug, Clone)]
pub struct NodeOptions {
    pub instance: String,
    pub time: TimeMode,
    /// Control authority from tick 0.
    pub control: ControlMode,
    pub seed: u64,
    /// Stop after this many ticks (`None` = until SIGINT/SIGTERM).
    pub ticks: Option<u64>,
    /// Commands at fixed ticks (scenario, `--fault`), played from tick 0.
    pub timeline: Vec<TimedCommand>,
    pub rt: RtRequest,
    /// A remote controller's heartbeat may be missing this long (wall time) before every drive
    /// trips.
    pub watchdog_ns: u64,
    /// A controller command may be this many ticks ahead at most.
    pub max_ahead_ticks: u64,
    /// Wait for this many `samples` subscribers before tick 0 (recorders that must see it).
    pub wait_subscribers: usize,
    /// Lockstep: how long (wall time) the node waits for the controller's command for a tick
    /// before it steps without it (and, in remote control, trips the watchdog).
    pub lockstep_timeout_ns: u64,
    /// Record the run into a file.
    pub record: Option<RecordOptions>,
    /// Continue from this snapshot (the bytes of a snapshot file): its params and seed replace
    /// the `params` argument and `seed`; the run starts at its tick, the timeline's ticks are
    /// absolute and those before it are skipped.
    pub from_snapshot: Option<Vec<u8>>,
    /// No notes on stderr.
    pub quiet: bool,
    /// Called on the loop thread right before the first tick and right after the last (for
    /// tests that watch the loop thread, e.g. for allocations).
    pub on_loop_edge: Option<fn(LoopEdge)>,
}

/// Where [`NodeOptions::on_loop_edge`] is called.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LoopEdge {
    Start,
    End,
}

impl NodeOptions {
    /// Defaults: realtime ×1, local control, seed 1, forever, full real-time request, 100 ms
    /// watchdog, 1 s lockstep timeout, 1000 ticks ahead, no recording, a fresh start.
    pub fn new(instance: &str) -> Self {
        Self {
            instance: instance.to_owned(),
            time: TimeMode::Realtime { speed: 1.0 },
            control: ControlMode::Local,
            seed: 1,
            ticks: None,
            timeline: Vec::new(),
            rt: RtRequest::FULL,
            watchdog_ns: 100_000_000,
            max_ahead_ticks: 1000,
            wait_subscribers: 0,
            lockstep_timeout_ns: 1_000_000_000,
            record: None,
            from_snapshot: None,
            quiet: false,
            on_loop_edge: None,
        }
    }

    pub(super) fn validate(&self) -> Result<(), BusError> {
        services::validate_instance(&self.instance)?;
        if let TimeMode::Realtime { speed } | TimeMode::Paused { speed } = self.time
            && !(speed.is_finite() && speed > 0.0 && speed <= MAX_SPEED)
        {
            return Err(BusError::InvalidSetting(format!(
                "speed {speed} out of range: allowed 0 < x ≤ {MAX_SPEED}"
            )));
        }
        if self.time == TimeMode::Afap && self.control == ControlMode::Remote {
            return Err(BusError::InvalidSetting(
                "remote control with --time afap is refused (nothing paces the controller): use --time lockstep".into(),
            ));
        }
        if self.watchdog_ns == 0 {
            return Err(BusError::InvalidSetting("the watchdog time must be above 0".into()));
        }
        if self.lockstep_timeout_ns == 0 {
            return Err(BusError::InvalidSetting("the lockstep timeout must be above 0".into()));
        }
        Ok(())
    }
}
