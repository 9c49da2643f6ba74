//! `scraper-sim run`: the real-time node on the iceoryx2 bus (docs/architecture.md "Bus contract", "Time",
//! "Recording and replay"). Prints how the real-time requests went on start (stderr) and the
//! loop health on exit (stdout, or JSON with `--json`).
//!
//! `--from-snapshot FILE` continues a snapshot's run: its params, seed and control mode (the
//! config, `--set`, `--tick-us` and a different `--seed` are refused: they would not fit the
//! state), from its tick; `--duration` counts from there; `--scenario` plays on absolute ticks
//! (the commands before the snapshot's tick are in it already); `--fault` injects at the
//! snapshot's tick (an onset `U2@25s` is absolute sim time).

use crate::common::CommonArgs;
use anyhow::{Context, Result, bail};
use bus::health::Stats;
use bus::node::{self, NodeOptions, NodeReport, Ready, StopReason, TimeMode};
use bus::recorder::{RecordOptions, TapSlot};
use bus::rt::{Grant, RtRequest};
use clap::{Args, ValueEnum};
use sim_core::command::{Command, ControlMode};
use sim_core::scenario::TimedCommand;
use sim_core::snapshot::Snapshot;
use sim_core::{Scenario, fault, grammar};
use std::path::PathBuf;

#[derive(Debug, Args)]
pub struct RunArgs {
    /// Instance name: the services are `scraper/<instance>/…`.
    #[arg(long, default_value = bus::services::DEFAULT_INSTANCE)]
    pub instance: String,
    /// Time mode: `paused` steps only on `scraper-hmi time step N` (`resume` goes to realtime
    /// at `--speed`); `lockstep` steps tick k once the controller's command for k has arrived.
    #[arg(long, value_enum, default_value = "realtime")]
    pub time: TimeArg,
    /// Speed factor of `realtime` (sim seconds per wall second).
    #[arg(long, default_value_t = 1.0)]
    pub speed: f64,
    /// Lockstep: how long to wait for the controller's command for a tick before stepping
    /// without it (in remote control this trips the drives, like the watchdog).
    #[arg(long, default_value = "1s")]
    pub lockstep_timeout: String,
    /// Control authority: the built-in sequencer (`local`) or an external controller
    /// (`remote`). Default: local, or the snapshot's with `--from-snapshot`.
    #[arg(long, value_enum)]
    pub control: Option<ControlArg>,
    /// Play a scenario's timeline (S1 … S8) from tick 0.
    #[arg(long)]
    pub scenario: Option<String>,
    /// Inject a fault: `U2`, `U2@12.5s` (onset), `U2+U6` (repeatable).
    #[arg(long = "fault", value_name = "FAULT")]
    pub faults: Vec<String>,
    /// Stop after this much sim time (`60s`, `2m`); default: until Ctrl-C or SIGTERM.
    #[arg(long)]
    pub duration: Option<String>,
    /// Seed of the transducer noise (default 1; a snapshot carries its own).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Control tick in µs (overrides the config's `numerics.tick_us`).
    #[arg(long, value_name = "US")]
    pub tick_us: Option<u32>,
    /// Real-time requests: `auto` tries SCHED_FIFO, mlockall and a pinned core (not with `--time
    /// afap`, where FIFO would starve a core); `off` asks none.
    #[arg(long, value_enum, default_value = "auto")]
    pub rt: RtArg,
    /// SCHED_FIFO priority with `--rt auto`.
    #[arg(long, default_value_t = 80, value_parser = clap::value_parser!(i32).range(1..=99))]
    pub priority: i32,
    /// CPU to pin the loop to with `--rt auto` (default: the last one).
    #[arg(long)]
    pub cpu: Option<usize>,
    /// Remote controller watchdog (wall time), e.g. `100ms`.
    #[arg(long, default_value = "100ms")]
    pub watchdog: String,
    /// Wait for this many `samples` subscribers before tick 0 (recorders that must see it).
    #[arg(long, default_value_t = 0)]
    pub wait_subscribers: usize,
    /// Record every input (and with `--record-samples` every sample) into FILE, for
    /// `scraper-sim replay`.
    #[arg(long, value_name = "FILE")]
    pub record: Option<PathBuf>,
    /// With `--record`: record the published samples too (what `replay --verify` checks).
    #[arg(long, requires = "record")]
    pub record_samples: bool,
    /// Write the session live as MCAP into FILE (samples, truth, status, events, alarms), from
    /// the node's writer thread; with `--record`, the recording gets the samples too.
    #[arg(long, value_name = "FILE")]
    pub record_mcap: Option<PathBuf>,
    /// Continue from a snapshot (`scraper-hmi snapshot save FILE`): its state, params, seed
    /// and tick.
    #[arg(long, value_name = "FILE")]
    pub from_snapshot: Option<PathBuf>,
    /// Print the exit report as JSON.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum TimeArg {
    Realtime,
    Afap,
    Lockstep,
    Paused,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ControlArg {
    Local,
    Remote,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum RtArg {
    Auto,
    Off,
}

pub fn run(common: &CommonArgs, args: &RunArgs) -> Result<()> {
    let snapshot = match &args.from_snapshot {
        Some(path) => {
            if !common.overrides.is_empty() || args.tick_us.is_some() {
                bail!(
                    "--from-snapshot continues with the snapshot's params: --set and --tick-us cannot change them"
                );
            }
            let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
            let snap = Snapshot::from_bytes(&bytes).with_context(|| path.display().to_string())?;
            Some((snap, bytes))
        }
        None => None,
    };
    let params = match &snapshot {
        Some((snap, _)) => snap.params.clone(),
        None => {
            let mut common = common.clone();
            if let Some(us) = args.tick_us {
                common.overrides.push(format!("numerics.tick_us={us}"));
            }
            common.params()?
        }
    };
    let opts = options(args, params.tick_ns(), snapshot)?;
    let json = args.json;
    let report = node::run(params, &opts, |ready| announce(&opts, ready))?;
    if json {
        println!("{}", serde_json::to_string_pretty(&report_json(&report))?);
    } else {
        print_report(&report);
    }
    Ok(())
}

/// The node's options from the command line (and the snapshot it continues, if any).
fn options(args: &RunArgs, tick_ns: u64, snapshot: Option<(Snapshot, Vec<u8>)>) -> Result<NodeOptions> {
    let mut o = NodeOptions::new(&args.instance);
    o.time = match args.time {
        TimeArg::Realtime => TimeMode::Realtime { speed: args.speed },
        TimeArg::Afap => TimeMode::Afap,
        TimeArg::Lockstep => TimeMode::Lockstep,
        TimeArg::Paused => TimeMode::Paused { speed: args.speed },
    };
    let start_tick = snapshot.as_ref().map_or(0, |(s, _)| s.state.tick);
    o.control = match (args.control, &snapshot) {
        (Some(ControlArg::Local), _) | (None, None) => ControlMode::Local,
        (Some(ControlArg::Remote), _) => ControlMode::Remote,
        (None, Some((s, _))) => s.state.control_mode,
    };
    o.seed = match (args.seed, &snapshot) {
        (Some(seed), Some((s, _))) if seed != s.seed => {
            bail!("--seed {seed}: the snapshot carries seed {} (its noise streams continue)", s.seed)
        }
        (_, Some((s, _))) => s.seed,
        (seed, None) => seed.unwrap_or(1),
    };
    if let Some(d) = &args.duration {
        let ns = grammar::parse_duration_ns(d).map_err(anyhow::Error::msg).context("--duration")?;
        o.ticks = Some(ns.div_ceil(tick_ns));
    }
    if let Some(s) = &args.scenario {
        let s: Scenario = s.parse().map_err(anyhow::Error::msg).context("--scenario")?;
        o.timeline = s.timeline(tick_ns);
    }
    let mut fault_specs = Vec::new();
    for f in &args.faults {
        for spec in fault::parse_fault_arg(f).map_err(anyhow::Error::msg).context("--fault")? {
            spec.validate().map_err(anyhow::Error::msg).context("--fault")?;
            o.timeline.push(TimedCommand { tick: start_tick, command: Command::InjectFault(spec) });
            fault_specs.push(spec);
        }
    }
    o.lockstep_timeout_ns = grammar::parse_duration_ns(&args.lockstep_timeout)
        .map_err(anyhow::Error::msg)
        .context("--lockstep-timeout")?;
    o.record = record_options(args, fault_specs);
    o.from_snapshot = snapshot.map(|(_, bytes)| bytes);
    o.rt = match args.rt {
        RtArg::Off => RtRequest::NONE,
        // FIFO only pays off where the loop sleeps; as fast as possible it would starve a core.
        RtArg::Auto if args.time == TimeArg::Afap => RtRequest::NONE,
        RtArg::Auto => RtRequest {
            fifo_priority: Some(args.priority),
            lock_memory: true,
            cpu: Some(args.cpu.unwrap_or(usize::MAX)),
        },
    };
    o.watchdog_ns =
        grammar::parse_duration_ns(&args.watchdog).map_err(anyhow::Error::msg).context("--watchdog")?;
    o.wait_subscribers = args.wait_subscribers;
    o.quiet = args.json;
    Ok(o)
}

/// `--record` and `--record-mcap`: one stream of records, to the file, the MCAP tap or both (the
/// tap needs the samples, to check that its copy of the run stays on the node's).
fn record_options(args: &RunArgs, faults: Vec<fault::FaultSpec>) -> Option<RecordOptions> {
    let path = args.record.as_ref().or(args.record_mcap.as_ref())?;
    let mut r = RecordOptions::new(path, args.record_samples || args.record_mcap.is_some());
    r.file = args.record.is_some();
    r.tap = args.record_mcap.as_ref().map(|p| {
        let scenario = args.scenario.clone().unwrap_or_else(|| "none".into());
        TapSlot::new(Box::new(crate::mcap_export::live::LiveMcap::new(p, scenario, faults)))
    });
    Some(r)
}

/// One line on stderr when the loop starts; one clear warning when a real-time request was refused.
fn announce(opts: &NodeOptions, ready: &Ready) {
    let time = match opts.time {
        TimeMode::Realtime { speed: 1.0 } => "realtime".to_owned(),
        TimeMode::Realtime { speed } => format!("realtime ×{speed}"),
        TimeMode::Afap => "afap".to_owned(),
        TimeMode::Lockstep => format!("lockstep (timeout {} ms)", opts.lockstep_timeout_ns / 1_000_000),
        TimeMode::Paused { .. } => "paused".to_owned(),
    };
    let mut extra = String::new();
    if let Some(r) = opts.record.as_ref().filter(|r| r.file) {
        extra.push_str(&format!(
            ", recording {}{}",
            r.path.display(),
            if r.samples { " with samples" } else { "" }
        ));
    }
    if opts.record.as_ref().is_some_and(|r| r.tap.is_some()) {
        extra.push_str(", MCAP live");
    }
    if opts.from_snapshot.is_some() {
        extra.push_str(", from a snapshot");
    }
    let control = match opts.control {
        ControlMode::Local => "local",
        ControlMode::Remote => "remote",
    };
    eprintln!(
        "node `{}`: {time}, tick {} µs, {control} control, seed {}{extra}{}{}{}",
        opts.instance,
        ready.tick_ns / 1000,
        opts.seed,
        if ready.dead_nodes_cleaned > 0 {
            format!(", cleaned the stale resources of {} dead node(s)", ready.dead_nodes_cleaned)
        } else {
            String::new()
        },
        if ready.half_made_removed > 0 {
            format!(", removed {} half-made service(s) of killed creators", ready.half_made_removed)
        } else {
            String::new()
        },
        if ready.empty_segments_removed > 0 {
            format!(
                ", removed {} empty shared-memory segment(s) of killed creators",
                ready.empty_segments_removed
            )
        } else {
            String::new()
        }
    );
    if ready.rt.any_refused() {
        eprintln!(
            "warning: real-time requests refused, running on without them: {} (grant CAP_SYS_NICE and CAP_IPC_LOCK, or run as root; --rt off silences this)",
            ready.rt
        );
    } else if opts.rt.fifo_priority.is_some() {
        eprintln!("real-time: {}", ready.rt);
    }
}

fn us(ns: u64) -> f64 {
    ns as f64 / 1000.0
}

fn print_report(r: &NodeReport) {
    let c = &r.counters;
    let stop = match r.stop {
        StopReason::Duration => "duration reached",
        StopReason::Signal => "stopped by signal",
    };
    println!(
        "node `{}`: {} ticks ({:.3} s sim time in {:.3} s wall), {stop}",
        r.instance,
        c.ticks,
        r.sim_time_ns as f64 / 1e9,
        r.wall_ns as f64 / 1e9
    );
    let line = |name: &str, s: &Stats| {
        println!(
            "  {name:<9} p50 {:>9.1} µs  p99 {:>9.1} µs  p99.9 {:>9.1} µs  max {:>9.1} µs",
            us(s.p50),
            us(s.p99),
            us(s.p999),
            us(s.max)
        );
    };
    line("lateness", &r.health.lateness);
    line("compute", &r.health.compute);
    line("cycle", &r.health.cycle);
    let pct =
        if c.ticks + c.misses > 0 { 100.0 * c.misses as f64 / (c.ticks + c.misses) as f64 } else { 0.0 };
    println!(
        "  misses {} ({pct:.3} %), longest run {}, overruns {}, dropped health records {}",
        c.misses, c.longest_miss_run, c.overruns, r.dropped_records
    );
    println!(
        "  CPU {:.1} % of one core, rejected controller commands {}, publish failures {}",
        cpu_percent(r),
        c.rejected_commands,
        c.publish_failures
    );
    if c.lockstep_timeouts > 0 {
        println!("  lockstep timeouts {}", c.lockstep_timeouts);
    }
    if c.snapshots > 0 {
        println!("  snapshots written {}", c.snapshots);
    }
    if let Some(tap) = r.recording.as_ref().and_then(|rec| rec.tap.as_ref()) {
        match tap {
            Ok(line) => println!("  mcap {line}"),
            Err(why) => {
                println!("  mcap {why}");
                eprintln!("warning: the MCAP export stopped early: {why}");
            }
        }
    }
    if let Some(rec) = r.recording.as_ref().filter(|rec| rec.bytes > 0) {
        println!(
            "  recording {}: {} records in {} frames, {} bytes, {}{}{}",
            rec.path.display(),
            rec.records,
            rec.frames,
            rec.bytes,
            if rec.complete { "complete" } else { "incomplete" },
            if rec.dropped > 0 {
                format!(", {} records dropped (the file says where)", rec.dropped)
            } else {
                String::new()
            },
            rec.error.as_ref().map_or(String::new(), |e| format!(", write error: {e}"))
        );
    }
    println!("  {}", r.rt);
}

fn cpu_percent(r: &NodeReport) -> f64 {
    if r.wall_ns == 0 { 0.0 } else { 100.0 * r.cpu_ns as f64 / r.wall_ns as f64 }
}

fn stats_json(s: &Stats) -> serde_json::Value {
    serde_json::json!({ "p50_ns": s.p50, "p99_ns": s.p99, "p999_ns": s.p999, "max_ns": s.max, "mean_ns": s.mean, "count": s.count })
}

fn grant_json(g: Grant) -> serde_json::Value {
    match g {
        Grant::NotAsked => "not_asked".into(),
        Grant::Granted => "granted".into(),
        Grant::Refused(e) => format!("refused: {}", std::io::Error::from_raw_os_error(e)).into(),
    }
}

fn report_json(r: &NodeReport) -> serde_json::Value {
    serde_json::json!({
        "instance": r.instance,
        "ticks": r.counters.ticks,
        "tick_ns": r.tick_ns,
        "sim_time_ns": r.sim_time_ns,
        "wall_ns": r.wall_ns,
        "cpu_ns": r.cpu_ns,
        "cpu_percent": cpu_percent(r),
        "stop": match r.stop { StopReason::Duration => "duration", StopReason::Signal => "signal" },
        "start_tick": r.start_tick,
        "lockstep_timeouts": r.counters.lockstep_timeouts,
        "snapshots": r.counters.snapshots,
        "recording": r.recording.as_ref().map(|rec| serde_json::json!({
            "path": rec.path, "records": rec.records, "frames": rec.frames, "bytes": rec.bytes,
            "dropped": rec.dropped, "complete": rec.complete, "error": rec.error,
        })),
        "mcap": r.recording.as_ref().and_then(|rec| rec.tap.as_ref()).map(|t| match t {
            Ok(line) => serde_json::json!({"ok": true, "summary": line}),
            Err(why) => serde_json::json!({"ok": false, "summary": why}),
        }),
        "lateness": stats_json(&r.health.lateness),
        "compute": stats_json(&r.health.compute),
        "cycle": stats_json(&r.health.cycle),
        "misses": r.counters.misses,
        "longest_miss_run": r.counters.longest_miss_run,
        "overruns": r.counters.overruns,
        "dropped_records": r.dropped_records,
        "rejected_commands": r.counters.rejected_commands,
        "publish_failures": r.counters.publish_failures,
        "events": r.counters.events,
        "hmi_requests": r.counters.hmi_requests,
        "hmi_routed_requests": r.counters.hmi_routed_requests,
        "dead_nodes_cleaned": r.dead_nodes_cleaned,
        "rt": {
            "fifo": grant_json(r.rt.fifo),
            "fifo_priority": r.rt.fifo_priority,
            "mlock": grant_json(r.rt.mlock),
            "affinity": grant_json(r.rt.affinity),
            "cpu": r.rt.cpu,
            "timer_slack": grant_json(r.rt.slack),
        },
    })
}
