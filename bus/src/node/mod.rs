//! The real-time node: one process per instance that owns the simulation and its services.
//!
//! Start-up (allowed to allocate and block): remove what processes killed mid-creation left half
//! made ([`crate::stale_shm`], [`crate::stale`]; before the node scan, which would hang on some
//! of it), refuse when a live node serves the instance, clean the stale resources of dead nodes,
//! create the services and ports with every capacity fixed, start the helper thread and the
//! writer thread (recording header written here), ask for SCHED_FIFO, mlockall and a pinned
//! core. Then the loop of [`pipeline`]: named stages run in order each tick (timeline →
//! controller intake → operator intake → step → publish → recording → snapshot), paced by the
//! [`pacer`] on a [`clock`]; everything it counts is one [`LoopCounters`].
//!
//! # Tick semantics
//!
//! Tick k latches every input whose tick of effect is k, then steps the plant from k·dt to
//! (k + 1)·dt, then publishes `Sample { tick: k, sim_time_ns: (k + 1)·dt }`, `Truth`, `Status`
//! and one `tick` notification. `Status.health.ticks` is always the index of the next tick to
//! step (k + 1 after tick k; before the first tick, the start tick: 0, or a snapshot's tick).
//!
//! # Time modes
//!
//! - `realtime` (×speed): absolute CLOCK_MONOTONIC deadlines; missed ones are skipped and
//!   counted, never stepped in a burst.
//! - `afap`: no sleeping. Refused with remote control.
//! - `paused`: nothing is stepped; the loop serves the HMI and drains the controller every
//!   millisecond and republishes `Status` (time mode paused) every 100 ms. `HMI_STEP N` steps
//!   exactly N more ticks as fast as possible, then the node is paused again; `resume` returns
//!   to the mode before the pause (`--time paused` resumes to realtime at `--speed`). The
//!   wall-clock watchdog is suspended while paused.
//! - `lockstep`: see below.
//!
//! Every change (`HMI_SET_TIME_MODE`) is answered at once with the first tick the new mode
//! governs, published as an `EVENT_TIME_MODE` event, and restarts the deadline clock from now
//! (no burst, no counted misses for the time spent paused or waiting); a remote controller gets
//! a fresh watchdog period. An operator's *model* command (start, fault, load …) that arrives
//! while the loop is idle (paused, or waiting in lockstep) is held and latched at the next tick
//! that is stepped; its reply (the model's verdict with that tick) comes then — so while paused
//! it comes after the next `step`/`resume`, and a client must wait that long. The node's own
//! requests (time mode, step, snapshot, ping, play scenario) are answered at once in any mode.
//!
//! # Lockstep protocol (for controllers)
//!
//! 1. The node steps tick k only once a valid `ControlCommand` for k has arrived: `for_tick ==
//!    k`, or `for_tick == FOR_NEXT_TICK` (received while the node waits for k, it is for k).
//!    Commands for later ticks (up to `max_ahead_ticks`) may be sent early; they wait. The last
//!    command received for a tick wins. Invalid commands, or ones for a tick already stepped,
//!    are rejected (counted in `Status`, an `EVENT_CONTROL_REJECTED`) and release nothing.
//! 2. After stepping k the node publishes `Sample` k (and `Truth`, `Status`, the `tick`
//!    notification). A controller answers sample k with its command for tick k + 1.
//! 3. The first tick s (0, or a snapshot's tick) has no sample to answer: before waiting for
//!    it, the node publishes a "ready" `Status` (history 1, so a late subscriber gets it) with
//!    `time_mode == TIME_LOCKSTEP` and `health.ticks == s`. A controller starts by sending
//!    either `for_tick = FOR_NEXT_TICK` or `for_tick = status.health.ticks`. (A controller that
//!    (re)connects mid-run does the same, or answers the newest sample k with k + 1.)
//! 4. The heartbeat must change from command to command, as in realtime.
//! 5. Timeout (`--lockstep-timeout`, default 1 s of wall time; it takes the watchdog's part in
//!    lockstep): when no command for k arrives in time, the node steps k anyway, without a new
//!    frame (the one latched last stays in force). In remote control it latches
//!    `WatchdogExpired` at k (every drive trips, cause "controller watchdog"), once. It then
//!    waits for k + 1 the same way, so without a controller the node goes on stepping at one
//!    tick per timeout (publishing, serving the HMI, reaching `--duration` eventually). The
//!    first command that releases a tick again latches `ControllerAlive` at that tick; the
//!    drives stay tripped until the operator's reset (and, in remote control, the
//!    controller's new contactor requests).
//! 6. In local control lockstep paces the same way (a controller, or a test, releases each
//!    tick); the model ignores the frames and a timeout trips nothing.
//!
//! With the same params, seed and controller (a deterministic function of the samples), two
//! lockstep runs publish bit-identical samples, whatever the machine's load.
//!
//! # Recording and snapshots
//!
//! See [`crate::recorder`]. `NodeOptions::record`: every latched input in apply order
//! (`Record::Input`: timeline, HMI, controller frames, `WatchdogExpired`, `ControllerAlive`),
//! with `samples` every published sample, then `Record::End`. `HMI_SNAPSHOT`: the state at the
//! tick boundary T after the tick in progress (at once when idle), written off the loop thread;
//! the reply (tick T) comes once the file is written. `NodeOptions::from_snapshot` continues
//! from one: the timeline's ticks are absolute, those before T are skipped (they are in the
//! snapshot).

mod alarm_intake;
mod batch;
mod clock;
mod controller_intake;
mod counters;
mod events;
mod lockstep;
mod operator_intake;
mod options;
mod pacer;
mod pipeline;
mod ports;
mod publish;
mod recording;
mod requests;
mod snapshot;
mod timeline;
mod watchdog;

pub use counters::LoopCounters;
pub use options::{LoopEdge, NodeOptions, TimeMode};

use crate::error::BusError;
use crate::health::{self, HealthStats};
use crate::recorder::{self, RecordingSummary};
use crate::rt::{self, RtGrant};
use crate::services::{self, node_name, scan_nodes};
use crate::stale;
use iceoryx2::prelude::*;
use sim_core::recording::Header;
use sim_core::scenario::TimedCommand;
use sim_core::snapshot::Snapshot;
use sim_core::{Command, Params};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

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
    pub tick_ns: u64,
    pub sim_time_ns: u64,
    /// Wall time of the loop, ns.
    pub wall_ns: u64,
    /// Process CPU time during the loop, ns.
    pub cpu_ns: u64,
    /// The tick the run started at (0, or the snapshot's).
    pub start_tick: u64,
    /// What the loop counted (ticks stepped, misses, events, requests …): the same counters
    /// that `Status.health` showed.
    pub counters: LoopCounters,
    /// Health records the helper never saw.
    pub dropped_records: u64,
    /// What the recording holds (with `NodeOptions::record`).
    pub recording: Option<RecordingSummary>,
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
    /// Half-made services of creators killed mid-creation, removed ([`crate::stale`]).
    pub half_made_removed: u64,
    /// Empty shared-memory segments of processes killed while creating them, removed
    /// ([`crate::stale_shm`]).
    pub empty_segments_removed: u64,
    pub tick_ns: u64,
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
    // First: an abandoned empty segment would hang every iceoryx2 call below.
    let empty_segments_removed = crate::stale_shm::remove_abandoned(&config).len() as u64;
    // Before the node scan: iceoryx2's dead-node cleanup hangs on an unsized dynamic config.
    let half_made_removed = stale::remove_half_made(&config, &opts.instance)?.services_removed;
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
    let mut sim = match &opts.from_snapshot {
        Some(bytes) => Snapshot::from_bytes(bytes)
            .and_then(Snapshot::restore)
            .map_err(|e| BusError::InvalidSetting(format!("cannot continue from the snapshot: {e}")))?,
        None => sim_core::Simulation::new(params, opts.seed),
    };
    let start_tick = sim.tick();
    let header = opts.record.as_ref().map(|r| Header {
        tool_version: env!("CARGO_PKG_VERSION").to_owned(),
        params: sim.params().clone(),
        seed: sim.seed(),
        start_tick,
        tick_ns: sim.tick_ns(),
        time_mode: opts.time.name().to_owned(),
        control_mode: opts.control,
        snapshot: opts.from_snapshot.clone(),
        with_samples: r.samples,
    });
    let ports = stale::create_after_sweep(&config, &opts.instance, || {
        ports::NodePorts::create(&node, &opts.instance)
    })?;

    let stop = Arc::new(AtomicBool::new(false));
    let (helper, sender) = health::start(stop.clone(), opts.quiet)
        .map_err(|e| BusError::Io { what: "cannot start the helper thread".into(), source: e })?;
    let (writer, mut record_tx, snapshot_tx) =
        recorder::start(opts.record.as_ref().zip(header.as_ref()), opts.quiet).map_err(|e| BusError::Io {
            what: match &opts.record {
                Some(r) => format!("cannot create the recording {}", r.path.display()),
                None => "cannot start the writer thread".into(),
            },
            source: e,
        })?;

    // Absolute ticks; a run from a snapshot skips what the snapshot already holds.
    let mut timeline: Vec<TimedCommand> =
        opts.timeline.iter().filter(|c| c.tick >= start_tick).copied().collect();
    if opts.control != sim.outputs().control_mode {
        timeline.push(TimedCommand { tick: start_tick, command: Command::SetControlMode(opts.control) });
    }
    timeline.sort_by_key(|c| c.tick);
    let grant = rt::apply(&opts.rt);
    let ready = Ready {
        rt: grant,
        dead_nodes_cleaned,
        half_made_removed,
        empty_segments_removed,
        tick_ns: sim.tick_ns(),
    };
    on_ready(&ready);

    let mut alarms = match opts.record {
        Some(_) => Some(alarm_intake::AlarmIntake::create(&node, &opts.instance)?),
        None => None,
    };
    ports.wait_for_subscribers(opts.wait_subscribers, &stop);
    let env = pipeline::Env {
        ports: &ports,
        health: &sender,
        stop: &stop,
        opts,
        timeline: &timeline,
        grant: &grant,
        recorder: &mut record_tx,
        alarms: alarms.as_mut(),
        snapshots: &snapshot_tx,
    };
    let mut lp = pipeline::Loop::new(&mut sim, env, clock::Monotonic);
    if let Some(f) = opts.on_loop_edge {
        f(LoopEdge::Start);
    }
    let end = lp.run();
    if let Some(f) = opts.on_loop_edge {
        f(LoopEdge::End);
    }
    let counters = lp.finish();
    let last_tick = sim.tick().max(start_tick + 1) - 1;
    let checksum = sim.state().checksum();
    if let Some(a) = alarms.as_mut() {
        a.settle(last_tick, |r| {
            record_tx.send(last_tick, r);
        });
    }
    record_tx.finish(last_tick, checksum);
    drop(snapshot_tx);
    let recording = writer.finish();
    let health = helper.finish();
    if opts.rt.lock_memory {
        rt::unlock_memory();
    }
    Ok(NodeReport {
        instance: opts.instance.clone(),
        tick_ns: sim.tick_ns(),
        sim_time_ns: sim.now_ns(),
        wall_ns: end.wall_ns,
        cpu_ns: end.cpu_ns,
        start_tick,
        counters,
        dropped_records: sender.shared().dropped(),
        recording,
        dead_nodes_cleaned,
        health,
        rt: grant,
        stop: end.stop,
    })
}
