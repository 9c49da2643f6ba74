//! `scraper-sim soak`: the node, a controller and a fault injector as separate processes,
//! supervised for a long run, then a report with plots and a verdict against thresholds.
//!
//! The supervisor runs on tokio: it waits on its children (an unexpected exit fails the soak at
//! once), samples their RSS and open files every second, has the watcher snapshot loop health
//! beside a bare loop run in the same window on the other core ([`bare`]) every second (every
//! 10 s from an hour on), injects faults at random (a Poisson process from `--seed`) through `scraper-hmi`
//! processes, recovers the conveyor after trips, checks the e-stop and watchdog reaction times,
//! and shows its progress ([`progress`]). Ctrl-C ends it early with the report of the part that
//! ran; `--attach` soaks a rig that runs already ([`attach`]).

mod attach;
mod bare;
pub(crate) mod baseline;
mod checks;
mod detector;
mod faults;
mod markdown;
mod plots;
mod procs;
mod progress;
mod report;
mod resources;
mod rig;
mod stalls;
mod steal;
mod timing;
mod watch;
mod window;

use crate::common::CommonArgs;
use anyhow::{Context, Result, bail};
use checks::{estop_check, recover, watchdog_check};
use clap::{Args, ValueEnum};
use rand::SeedableRng;
use report::{Report, ResourcePoint};
use rig::Rig;
use std::path::PathBuf;
use std::time::{Duration, Instant};

#[derive(Debug, Args)]
pub struct SoakArgs {
    /// Wall time of the soak (`60s`, `30m`, `2h`).
    #[arg(long, default_value = "30m")]
    pub duration: String,
    /// The controller in the loop; `none` runs the node in local control; `modbus` runs the
    /// Modbus gateway and the example PLC program (examples/plc/scan_loop.py) through it.
    #[arg(long, value_enum, default_value = "rust")]
    pub controller: ControllerArg,
    /// Mean rate of random faults: `1/min`, `6/h`, `0.5/s`; `0` for none.
    #[arg(long, default_value = "1/min")]
    pub fault_rate: String,
    /// Seed of the noise and of the fault injector.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Directory for report.json, report.md, the plots and the processes' logs.
    #[arg(long)]
    pub report: PathBuf,
    /// Instance name (default: a fresh one).
    #[arg(long)]
    pub instance: Option<String>,
    /// The node's controller watchdog.
    #[arg(long, default_value = "100ms")]
    pub watchdog: String,
    /// Print the report as JSON too (stdout), and off a terminal the progress lines as JSON
    /// lines (stderr).
    #[arg(long)]
    pub json: bool,
    /// Soak the node and controller already running on this instance (a PLC through the Modbus
    /// gateway, say) instead of starting them.
    #[arg(long, value_name = "INSTANCE", conflicts_with_all = ["instance", "controller", "watchdog"])]
    pub attach: Option<String>,
    /// Off a terminal, a progress line on stderr this often (`10s`, `5min`).
    #[arg(long, default_value = "60s")]
    pub progress_every: String,
    /// A fault detector to run (`sh -c CMD`, `{instance}` replaced), scored live against
    /// `truth`; the node records the session to session.rec in the report directory.
    #[arg(long, value_name = "CMD")]
    pub detector: Option<String>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ControllerArg {
    Rust,
    Python,
    Modbus,
    None,
}

/// The SCHED_FIFO priority of the node's loop (`scraper-sim run --priority`'s default), and so
/// of the bare loop beside it.
const NODE_FIFO_PRIORITY: i32 = 80;

/// Health snapshots every second for runs under an hour, every 10 s from an hour on.
pub(crate) fn health_every(duration_ns: u64) -> Duration {
    if duration_ns < 3_600_000_000_000 { Duration::from_secs(1) } else { Duration::from_secs(10) }
}

pub fn run(common: &CommonArgs, args: &SoakArgs) -> Result<()> {
    let duration_ns = sim_core::grammar::parse_duration_ns(&args.duration)
        .map_err(|e| anyhow::anyhow!("--duration: {e}"))?;
    if duration_ns < 20_000_000_000 {
        bail!(
            "--duration {}: a soak needs at least 20s (warm-up, e-stop and watchdog checks)",
            args.duration
        );
    }
    let watchdog_ns = sim_core::grammar::parse_duration_ns(&args.watchdog)
        .map_err(|e| anyhow::anyhow!("--watchdog: {e}"))?;
    let every_ns = sim_core::grammar::parse_duration_ns(&args.progress_every)
        .map_err(|e| anyhow::anyhow!("--progress-every: {e}"))?;
    anyhow::ensure!(every_ns >= 1_000_000_000, "--progress-every {}: at least 1s", args.progress_every);
    let rate = faults::parse_rate(&args.fault_rate)?;
    let params = common.params()?;
    std::fs::create_dir_all(&args.report)
        .with_context(|| format!("cannot create {}", args.report.display()))?;
    let rt = tokio::runtime::Builder::new_current_thread().enable_all().build()?;
    let every = Duration::from_nanos(every_ns);
    let report = rt.block_on(supervise(common, args, &params, duration_ns, watchdog_ns, rate, every))?;
    report.write(&args.report)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report.json())?);
    }
    println!("{}", report.summary());
    if let Some(d) = &report.detector {
        println!("{}", detector::summary(d));
    }
    if !report.passed() {
        bail!("soak failed: {}", report.failures().join("; "));
    }
    if let Some(t) = report.cut_short_at_s {
        return Err(crate::common::Interrupted(format!(
            "soak cut short after {t:.1} s: the part that ran passed (report in {})",
            args.report.display()
        ))
        .into());
    }
    Ok(())
}

#[allow(clippy::too_many_arguments)]
async fn supervise(
    common: &CommonArgs,
    args: &SoakArgs,
    params: &sim_core::Params,
    duration_ns: u64,
    watchdog_ns: u64,
    rate: f64,
    every: Duration,
) -> Result<Report> {
    // Ctrl-C and SIGTERM end the soak early, from now on (the children have groups of their own).
    let mut interrupt = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::interrupt())?;
    let mut terminate = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate())?;
    let (mut rig, tick_ns) = match &args.attach {
        Some(instance) => attach::attach(instance, &args.report).await?,
        None => {
            let instance = args.instance.clone().unwrap_or_else(|| format!("soak-{}", std::process::id()));
            (Rig::start(common, args, &instance).await?, params.tick_ns())
        }
    };
    let instance = rig.plan.instance.clone();
    let mut report = Report::new(args, &instance, duration_ns, watchdog_ns, tick_ns);
    let mut watcher = watch::Watcher::start(&instance, tick_ns)?;
    rig.spawn_controller()?;
    let mut live = match &args.detector {
        Some(cmd) => Some(detector::start(&instance, cmd, &args.report)?),
        None => None,
    };
    let mut hmi = rig.bus.hmi()?;
    let status = || watcher.seen.lock().expect("watch lock").status;
    // In remote control the watchdog trips the drives until the controller first speaks: wait
    // for it, then reset and start like an operator would (an attached rig only if it stands).
    let t_wait = Instant::now();
    while rig.plan.controller != ControllerArg::None && status().is_none_or(|s| s.controller_alive != 1) {
        anyhow::ensure!(t_wait.elapsed() < Duration::from_secs(60), "the controller never came alive");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    let running = sim_core::switchgear::RunState::Running.code();
    if !rig.plan.attached || status().is_none_or(|s| s.run_state != running) {
        recover(&mut hmi, &watcher).await;
    }
    // The bare loop beside the node for the whole soak, at its priority (known from its status).
    while status().is_none() {
        anyhow::ensure!(t_wait.elapsed() < Duration::from_secs(70), "the node published no status");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    let fifo = status().is_some_and(|s| s.health.fifo_granted == 1);
    let node_cpu = steal::node_cpu();
    let bare_cpu = bare::other_cpu(node_cpu);
    let bare = bare::BareLoop::start(tick_ns, bare_cpu, fifo.then_some(NODE_FIFO_PRIORITY));

    let t0 = Instant::now();
    let t0_ns = bus::rt::monotonic_ns();
    let cpus = node_cpu.map(|n| [n, bare_cpu.unwrap_or(n)]).unwrap_or_default();
    watcher.snapshot_every(t0, health_every(duration_ns), bare.probe(), cpus);
    let total = Duration::from_nanos(duration_ns);
    let mut progress = progress::Progress::new(total, every, args.json);
    let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(args.seed ^ 0x5eed_f417);
    let mut next_fault = faults::next_after(&mut rng, rate, Duration::ZERO);
    let (estop_at, watchdog_at) = (total.mul_f64(0.4), total.mul_f64(0.7));
    let (mut estop_done, mut watchdog_done) = (false, rig.plan.controller == ControllerArg::None);
    let mut second = tokio::time::interval(Duration::from_secs(1));
    let mut tripped_since: Option<Instant> = None;
    loop {
        tokio::select! {
            m = rig.exited() => bail!("{m}"),
            _ = interrupt.recv() => report.cut_short(t0.elapsed(), "Ctrl-C (SIGINT)"),
            _ = terminate.recv() => report.cut_short(t0.elapsed(), "SIGTERM"),
            _ = second.tick() => {}
        }
        let elapsed = t0.elapsed();
        let t_s = elapsed.as_secs_f64();
        for (name, pid) in rig.pids() {
            if let Some((rss_kib, fds)) = pid.and_then(procs::resources) {
                report.resources.push(ResourcePoint { t_s, process: name, rss_kib, fds });
            }
        }
        let status = watcher.seen.lock().expect("watch lock").status;
        let end = elapsed >= total || report.cut_short_at_s.is_some();
        progress.update(&progress::Figures::of("running", elapsed, total, &watcher, &report));
        if end {
            break;
        }
        if !estop_done && elapsed >= estop_at {
            estop_done = true;
            report.checks.push(estop_check(&mut hmi, &watcher, tick_ns).await?);
            recover(&mut hmi, &watcher).await;
            continue;
        }
        if !watchdog_done && elapsed >= watchdog_at {
            watchdog_done = true;
            // The first trip on a drive stands, so a drive a fault has tripped cannot trip on the
            // watchdog: with every drive tripped, the check would see no watchdog trip at all
            // (it happened once, under load). Reset them first.
            if watcher
                .seen
                .lock()
                .expect("watch lock")
                .status
                .is_some_and(|s| s.drives.iter().any(|d| d.trip_code != 0))
            {
                recover(&mut hmi, &watcher).await;
            }
            if let Some(mut c) = rig.controller.take() {
                report.checks.push(watchdog_check(&mut c, &watcher, tick_ns, watchdog_ns).await);
            }
            rig.spawn_controller()?;
            let t_wait = Instant::now();
            while watcher.seen.lock().expect("watch lock").status.is_none_or(|s| s.controller_alive != 1)
                && t_wait.elapsed() < Duration::from_secs(30)
            {
                tokio::time::sleep(Duration::from_millis(50)).await;
            }
            recover(&mut hmi, &watcher).await;
            continue;
        }
        if elapsed >= next_fault {
            report.injections.push(faults::inject(&rig.plan, &mut rng, t_s).await);
            next_fault = faults::next_after(&mut rng, rate, elapsed);
        }
        // Trips from injected faults: clear the latches once their causes are gone, and restart.
        let tripped = status.is_some_and(|s| s.run_state == sim_core::switchgear::RunState::Tripped.code());
        match (tripped, tripped_since) {
            (true, None) => tripped_since = Some(Instant::now()),
            (true, Some(since)) if since.elapsed() > Duration::from_secs(2) => {
                recover(&mut hmi, &watcher).await;
                tripped_since = None;
            }
            (false, _) => tripped_since = None,
            _ => {}
        }
    }
    if report.cut_short_at_s.is_some() {
        for (done, what) in
            [(estop_done, "e-stop check (due at 40 %)"), (watchdog_done, "watchdog check (due at 70 %)")]
        {
            if !done {
                report.skipped.push(format!("{what} not reached: the soak was cut short"));
            }
        }
    }
    let state = if report.cut_short_at_s.is_some() { "cut short" } else { "done" };
    progress.finish(&progress::Figures::of(state, t0.elapsed().min(total), total, &watcher, &report));
    watcher.seen.lock().expect("watch lock").snapshot();
    watcher.stop();
    let bare = bare.stop();
    let node_stdout = rig.stop().await;
    if let Some(mut l) = live.take() {
        if let Some(d) = l.detector.as_mut() {
            d.stop(Duration::from_secs(5)).await;
        }
        report.detector = Some(l.finish(args.detector.as_deref().unwrap_or(""), tick_ns)?);
    }
    let seen = watcher.seen.lock().expect("watch lock");
    report.finish(&seen, node_stdout, Some(bare), t0_ns);
    Ok(report)
}
