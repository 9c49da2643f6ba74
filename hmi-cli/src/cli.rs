//! The command line of `scraper-hmi`.

use clap::{Args, Parser, Subcommand, ValueEnum};

/// Operator HMI for a running scraper-sim node.
#[derive(Debug, Parser)]
#[command(name = "scraper-hmi", version, about = "Operator HMI for a running scraper-sim node")]
pub struct Cli {
    /// Instance name of the node.
    #[arg(long, global = true, default_value = "default")]
    pub instance: String,
    /// Machine-readable output (one JSON object, or JSON lines for `watch`).
    #[arg(long, global = true)]
    pub json: bool,
    /// How long to wait for the node's answer (`2s`, `500ms`).
    #[arg(long, global = true, default_value = "2s")]
    pub timeout: String,
    #[command(subcommand)]
    pub command: Cmd,
}

#[derive(Debug, Subcommand)]
pub enum Cmd {
    /// Run state, control and time mode, drives, faults, latest signals and loop health.
    Status,
    /// Start the conveyor (in remote control: a request to the controller).
    Start,
    /// Stop the conveyor for a run-down (in remote control: a request to the controller).
    Stop,
    /// Emergency stop: every contactor and the breaker open on the next tick, latched.
    Estop,
    /// Clear latched trips and e-stop, if no cause persists. Never starts the conveyor.
    Reset,
    /// Control authority: the node's sequencer (local) or an external controller (remote).
    Control {
        #[arg(value_enum)]
        mode: ControlArg,
    },
    /// Time mode of the node.
    Time {
        #[command(subcommand)]
        mode: TimeCmd,
    },
    /// Ramp the loading coefficient k_z (0 empty … 1 rated), as the shearer feeds the conveyor.
    Load {
        /// Target k_z (0 ≤ k_z ≤ 2).
        target: f64,
        /// Ramp time (`8s`); 0 = at once.
        #[arg(long, default_value = "0s")]
        ramp: String,
    },
    /// Faults: the catalogue, injection and clearing.
    Fault {
        #[command(subcommand)]
        action: FaultCmd,
    },
    /// Scenarios of the paper's Table 4, played on the live node.
    Scenario {
        #[command(subcommand)]
        action: ScenarioCmd,
    },
    /// Snapshots of the whole simulation, written by the node off its real-time thread.
    Snapshot {
        #[command(subcommand)]
        action: SnapshotCmd,
    },
    /// Record the live session (from a snapshot, the events and the samples) for `scraper-sim replay`.
    Record {
        file: std::path::PathBuf,
        /// How long to record (wall time).
        #[arg(long, default_value = "60s")]
        duration: String,
    },
    /// Print samples as JSON lines (`--json`) or a table.
    Watch(WatchArgs),
    /// Terminal dashboard: live charts, lamps, run state, faults, loop health and operator keys.
    Monitor,
    /// Sample latency, node publish → this process: p50/p99/p99.9/max.
    Probe {
        /// Samples to measure.
        #[arg(long, default_value_t = 10_000)]
        samples: u64,
    },
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ControlArg {
    Local,
    Remote,
}

#[derive(Debug, Subcommand)]
pub enum TimeCmd {
    /// Real time, or k times real time with `--speed`.
    Realtime {
        #[arg(long, default_value_t = 1.0)]
        speed: f64,
    },
    /// As fast as possible.
    Afap,
    /// Step only when the controller's command for the tick has arrived.
    Lockstep,
    /// Pause the loop (sim time stops).
    Pause,
    /// Resume the mode that was paused.
    Resume,
    /// Step N ticks while paused.
    Step { ticks: u64 },
}

#[derive(Debug, Subcommand)]
pub enum FaultCmd {
    /// The fault catalogue with default magnitudes.
    List,
    /// Inject a fault: `fault inject U2 --magnitude 0.8 --in 2s --for 5s --ramp 10s`.
    Inject(InjectArgs),
    /// Clear one fault (`U2`) or `all`.
    Clear { fault: String },
}

#[derive(Debug, Args)]
pub struct InjectArgs {
    /// Fault id, with its target where it takes one (`fault list`): `U2`, `KW:d1`, `TS:v_n`,
    /// `CB:both:120m`.
    pub fault: String,
    /// Magnitude in the fault's unit (default: the catalogue's).
    #[arg(long)]
    pub magnitude: Option<f64>,
    /// Onset at this sim time (`12.5s`).
    #[arg(long, conflicts_with = "in_")]
    pub at: Option<String>,
    /// Onset this long after the tick of effect (`2s`).
    #[arg(long = "in")]
    pub in_: Option<String>,
    /// End after this long (`5s`); default: until cleared.
    #[arg(long = "for")]
    pub for_: Option<String>,
    /// Incipient fault: rise linearly over this time (`10s`); default: abrupt.
    #[arg(long)]
    pub ramp: Option<String>,
    /// Drives a drive fault (PS, PL, KW, KO, GW) acts on, e.g. `0` or `0,2` (default: all).
    #[arg(long)]
    pub drives: Option<String>,
}

#[derive(Debug, Subcommand)]
pub enum ScenarioCmd {
    /// Play a scenario's timeline from the tick the command takes effect.
    Run { scenario: String },
    /// The scenarios of Table 4.
    List,
}

#[derive(Debug, Subcommand)]
pub enum SnapshotCmd {
    /// The node writes a snapshot to FILE at the next tick boundary; continue it with
    /// `scraper-sim run --from-snapshot FILE` or `scraper-sim batch --from-snapshot FILE`.
    Save { file: std::path::PathBuf },
}

#[derive(Debug, Args)]
pub struct WatchArgs {
    /// Channels: v_n, m_gn, m_gp, i0, i1, i2 (default: all).
    #[arg(long, value_delimiter = ',')]
    pub channels: Vec<String>,
    /// Print every Nth sample.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..))]
    pub every: u64,
    /// Stop after this many printed samples (default: until interrupted).
    #[arg(long)]
    pub count: Option<u64>,
}
