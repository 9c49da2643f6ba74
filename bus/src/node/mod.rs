//! The real-time node: one process per instance that owns the simulation and its services.
//!
//! Start-up (allowed to allocate and block): refuse when a live node serves the instance, clean
//! the stale resources of dead nodes, create the services and ports with every capacity fixed,
//! start the helper thread, ask for SCHED_FIFO, mlockall and a pinned core. Then the loop of
//! [`tick`]: latch → step → publish → notify, on absolute CLOCK_MONOTONIC deadlines.

mod ports;
mod tick;

use crate::error::BusError;
use crate::health::{self, HealthStats};
use crate::rt::{self, RtGrant, RtRequest};
use crate::services::{self, node_name};
use iceoryx2::node::NodeView;
use iceoryx2::prelude::*;
use sim_core::command::ControlMode;
use sim_core::scenario::TimedCommand;
use sim_core::{Command, Params};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

/// How the node paces its ticks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TimeMode {
    /// On wall-clock deadlines, `speed` sim seconds per wall second.
    Realtime { speed: f64 },
    /// As fast as possible.
    Afap,
}

/// Highest `realtime` speed factor.
pub const MAX_SPEED: f64 = 1000.0;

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
    /// watchdog, 1000 ticks ahead.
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
            quiet: false,
            on_loop_edge: None,
        }
    }

    fn validate(&self) -> Result<(), BusError> {
        services::validate_instance(&self.instance)?;
        if let TimeMode::Realtime { speed } = self.time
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
        Ok(())
    }
}

/// Why the loop ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopReason {
    /// The requested number of ticks was stepped.
    Duration,
    /// SIGINT or SIGTERM.
    Signal,
}

/// What a run did, for the exit report.
#[derive(Debug, Clone)]
pub struct NodeReport {
    pub instance: String,
    pub ticks: u64,
    pub tick_ns: u64,
    pub sim_time_ns: u64,
    /// Wall time of the loop, ns.
    pub wall_ns: u64,
    /// Process CPU time during the loop, ns.
    pub cpu_ns: u64,
    pub misses: u64,
    pub longest_miss_run: u64,
    pub overruns: u64,
    pub dropped_records: u64,
    pub rejected_commands: u64,
    pub publish_failures: u64,
    /// Events published (every latched command, rejection and trip).
    pub events: u64,
    /// Operator requests answered.
    pub hmi_requests: u64,
    pub dead_nodes_cleaned: u64,
    pub health: HealthStats,
    pub rt: RtGrant,
    pub stop: StopReason,
}

/// What start-up found and made, handed to `on_ready` before tick 0.
#[derive(Debug, Clone, Copy)]
pub struct Ready {
    pub rt: RtGrant,
    pub dead_nodes_cleaned: u64,
    pub tick_ns: u64,
}

/// Looks for a live node serving `instance`; cleans the stale resources of dead nodes.
/// Returns the pid of a live one, and how many dead ones were cleaned.
pub fn scan_nodes(config: &iceoryx2::config::Config, instance: &str) -> Result<(Option<u32>, u64), BusError> {
    let name = node_name(instance);
    let mut alive = None;
    let mut cleaned = 0;
    Node::<ipc::Service>::list(config, |state| {
        match state {
            NodeState::Alive(view) => {
                if let Some(d) = view.details()
                    && d.name().as_str() == name
                {
                    alive = Some(d.process_id().value() as u32);
                }
            }
            NodeState::Dead(view) => {
                if view.try_remove_stale_resources().is_ok() {
                    cleaned += 1;
                }
            }
            NodeState::Inaccessible(_) | NodeState::Undefined(_) => {}
        }
        CallbackProgression::Continue
    })
    .map_err(|e| BusError::iceoryx("cannot list the iceoryx2 nodes", e))?;
    Ok((alive, cleaned))
}

/// Runs the node until the duration is stepped or SIGINT/SIGTERM. `on_ready` runs once the
/// services exist and the real-time requests were tried, just before tick 0.
pub fn run(
    params: Params,
    opts: &NodeOptions,
    on_ready: impl FnOnce(&Ready),
) -> Result<NodeReport, BusError> {
    opts.validate()?;
    let config = services::config()?;
    let (alive, dead_nodes_cleaned) = scan_nodes(&config, &opts.instance)?;
    if let Some(pid) = alive {
        return Err(BusError::AlreadyRunning { instance: opts.instance.clone(), pid: Some(pid) });
    }
    let name = NodeName::new(&node_name(&opts.instance))
        .map_err(|e| BusError::iceoryx(format!("node name for `{}`", opts.instance), e))?;
    let node = NodeBuilder::new()
        .name(&name)
        .config(&config)
        .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
        .create::<ipc::Service>()
        .map_err(|e| BusError::iceoryx("cannot create the iceoryx2 node", e))?;
    let ports = ports::NodePorts::create(&node, &opts.instance)?;

    let stop = Arc::new(AtomicBool::new(false));
    let (helper, sender) = health::start(stop.clone(), opts.quiet)
        .map_err(|e| BusError::Io { what: "cannot start the helper thread".into(), source: e })?;

    let mut sim = sim_core::Simulation::new(params, opts.seed);
    let mut timeline = opts.timeline.clone();
    if opts.control == ControlMode::Remote {
        timeline.push(TimedCommand { tick: 0, command: Command::SetControlMode(ControlMode::Remote) });
    }
    timeline.sort_by_key(|c| c.tick);
    let grant = rt::apply(&opts.rt);
    let ready = Ready { rt: grant, dead_nodes_cleaned, tick_ns: sim.tick_ns() };
    on_ready(&ready);

    ports.wait_for_subscribers(opts.wait_subscribers, &stop);
    let mut lp = tick::Loop::new(&mut sim, &ports, &sender, &stop, opts, &timeline, &grant);
    if let Some(f) = opts.on_loop_edge {
        f(LoopEdge::Start);
    }
    let outcome = lp.run();
    if let Some(f) = opts.on_loop_edge {
        f(LoopEdge::End);
    }
    drop(lp);
    let health = helper.finish();
    if opts.rt.lock_memory {
        rt::unlock_memory();
    }
    Ok(NodeReport {
        instance: opts.instance.clone(),
        ticks: outcome.ticks,
        tick_ns: sim.tick_ns(),
        sim_time_ns: sim.now_ns(),
        wall_ns: outcome.wall_ns,
        cpu_ns: outcome.cpu_ns,
        misses: outcome.misses,
        longest_miss_run: outcome.longest_miss_run,
        overruns: outcome.overruns,
        dropped_records: sender.shared().dropped(),
        rejected_commands: outcome.rejected_commands,
        publish_failures: outcome.publish_failures,
        events: outcome.events,
        hmi_requests: outcome.hmi_requests,
        dead_nodes_cleaned,
        health,
        rt: grant,
        stop: outcome.stop,
    })
}
