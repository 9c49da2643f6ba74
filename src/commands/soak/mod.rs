//! `scraper-sim soak`: the node, a controller and a fault injector as separate processes,
//! supervised for a long run, then a report with plots and a verdict against thresholds.
//!
//! The supervisor runs on tokio: it waits on its children (an unexpected exit fails the soak at
//! once), samples their RSS and open files every second, snapshots loop health every 10 s,
//! injects faults at random (a Poisson process from `--seed`) through `scraper-hmi` processes,
//! recovers the conveyor after trips, and checks the e-stop and watchdog reaction times.

pub(crate) mod baseline;
mod plots;
mod procs;
mod report;
mod watch;

use crate::common::CommonArgs;
use anyhow::{Context, Result, bail};
use bus::client::Bus;
use bus::wire::HmiRequest;
use clap::{Args, ValueEnum};
use procs::Proc;
use rand::{RngExt, SeedableRng};
use report::{Check, HealthPoint, Injection, Report, ResourcePoint};
use std::path::PathBuf;
use std::time::{Duration, Instant};

#[derive(Debug, Args)]
pub struct SoakArgs {
    /// Wall time of the soak (`60s`, `30m`, `2h`).
    #[arg(long, default_value = "30m")]
    pub duration: String,
    /// The controller in the loop; `none` runs the node in local control.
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
    /// Print the report as JSON too.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ControllerArg {
    Rust,
    Python,
    None,
}

/// `N/min` → faults per second.
fn parse_rate(s: &str) -> Result<f64> {
    let bad = || anyhow::anyhow!("--fault-rate `{s}`: expected N/s, N/min or N/h (e.g. 1/min), or 0");
    if s.trim() == "0" {
        return Ok(0.0);
    }
    let (n, unit) = s.split_once('/').ok_or_else(bad)?;
    let n: f64 = n.trim().parse().map_err(|_| bad())?;
    let per = match unit.trim() {
        "s" => 1.0,
        "min" | "m" => 60.0,
        "h" => 3600.0,
        _ => return Err(bad()),
    };
    if !n.is_finite() || !(0.0..=10.0 * per).contains(&n) {
        return Err(bad());
    }
    Ok(n / per)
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
    let rate = parse_rate(&args.fault_rate)?;
    let params = common.params()?;
    std::fs::create_dir_all(&args.report)
        .with_context(|| format!("cannot create {}", args.report.display()))?;
    let rt = tokio::runtime::Builder::new_current_thread().enable_all().build()?;
    let report = rt.block_on(supervise(common, args, &params, duration_ns, watchdog_ns, rate))?;
    report.write(&args.report)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report.json())?);
    }
    println!("{}", report.summary());
    if !report.passed() {
        bail!("soak failed: {}", report.failures().join("; "));
    }
    Ok(())
}

/// Everything the supervisor needs to start and restart its children.
struct Plan {
    instance: String,
    dir: PathBuf,
    controller: ControllerArg,
    hmi: PathBuf,
}

impl Plan {
    fn spawn_controller(&self) -> Result<Option<Proc>> {
        let args = vec!["--instance".to_string(), self.instance.clone()];
        Ok(match self.controller {
            ControllerArg::None => None,
            ControllerArg::Rust => {
                Some(Proc::spawn("controller", &procs::sibling("scraper-ctl")?, &args, &self.dir)?)
            }
            ControllerArg::Python => {
                let py = PathBuf::from(".venv/bin/python");
                anyhow::ensure!(py.exists(), ".venv/bin/python not found: run scripts/setup-python.sh first");
                let mut a = vec!["examples/python/controller.py".to_string()];
                a.extend(args);
                Some(Proc::spawn("controller", &py, &a, &self.dir)?)
            }
        })
    }
}

async fn supervise(
    common: &CommonArgs,
    args: &SoakArgs,
    params: &sim_core::Params,
    duration_ns: u64,
    watchdog_ns: u64,
    rate: f64,
) -> Result<Report> {
    let tick_ns = params.tick_ns();
    let instance = args.instance.clone().unwrap_or_else(|| format!("soak-{}", std::process::id()));
    let plan = Plan {
        instance: instance.clone(),
        dir: args.report.clone(),
        controller: args.controller,
        hmi: procs::sibling("scraper-hmi")?,
    };
    let mut report = Report::new(args, &instance, duration_ns, watchdog_ns, tick_ns);

    // The bare loop first, on a quiet machine, as the yardstick of the node's loop.
    report.baseline = Some(tokio::task::spawn_blocking(move || baseline::measure(5_000, tick_ns)).await?);

    let mut node_args = vec![
        "run".to_string(),
        "--instance".into(),
        instance.clone(),
        "--seed".into(),
        args.seed.to_string(),
        "--watchdog".into(),
        args.watchdog.clone(),
        "--json".into(),
        "--config".into(),
        common.config.display().to_string(),
    ];
    for o in &common.overrides {
        node_args.extend(["--set".to_string(), o.clone()]);
    }
    if args.controller != ControllerArg::None {
        node_args.extend(["--control".to_string(), "remote".into()]);
    }
    let mut node = Proc::spawn("node", &std::env::current_exe()?, &node_args, &args.report)?;
    let bus = wait_for_node(&instance, &mut node).await?;
    let mut watcher = watch::Watcher::start(&instance, tick_ns)?;
    let mut controller = plan.spawn_controller()?;
    let mut hmi = bus.hmi()?;
    // In remote control the watchdog trips the drives until the controller first speaks: wait
    // for it, then reset and start like an operator would.
    let t_wait = Instant::now();
    while args.controller != ControllerArg::None
        && watcher.seen.lock().expect("watch lock").status.is_none_or(|s| s.controller_alive != 1)
    {
        anyhow::ensure!(t_wait.elapsed() < Duration::from_secs(60), "the controller never came alive");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    recover(&mut hmi, &watcher).await;

    let t0 = Instant::now();
    let total = Duration::from_nanos(duration_ns);
    let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(args.seed ^ 0x5eed_f417);
    let mut next_fault = next_after(&mut rng, rate, Duration::ZERO);
    let (estop_at, watchdog_at) = (total.mul_f64(0.4), total.mul_f64(0.7));
    let (mut estop_done, mut watchdog_done) = (false, args.controller == ControllerArg::None);
    let mut second = tokio::time::interval(Duration::from_secs(1));
    let mut tripped_since: Option<Instant> = None;
    let mut last_health = Duration::ZERO;
    loop {
        tokio::select! {
            r = node.child.wait() => bail!("the node exited during the soak ({:?}): {}", r.ok(), node.stderr_text().lines().last().unwrap_or("")),
            r = async { match controller.as_mut() { Some(c) => c.child.wait().await, None => std::future::pending().await } } => {
                bail!("the controller exited during the soak ({:?}): {}", r.ok(), controller.as_ref().map(|c| c.stderr_text()).unwrap_or_default().lines().last().unwrap_or(""))
            }
            _ = second.tick() => {}
        }
        let elapsed = t0.elapsed();
        let t_s = elapsed.as_secs_f64();
        for (name, pid) in [
            ("node", Some(node.pid)),
            ("controller", controller.as_ref().map(|c| c.pid)),
            ("soak", Some(std::process::id())),
        ] {
            if let Some((rss_kib, fds)) = pid.and_then(procs::resources) {
                report.resources.push(ResourcePoint { t_s, process: name, rss_kib, fds });
            }
        }
        let status = watcher.seen.lock().expect("watch lock").status;
        // Every 10 s and at the end, from the first status that has measured a tick on.
        let due = report.health.is_empty() || elapsed >= last_health + Duration::from_secs(10);
        if (due || elapsed >= total)
            && let Some(p) = status.and_then(|s| HealthPoint::of(t_s, &s))
        {
            report.health.push(p);
            last_health = elapsed;
        }
        if elapsed >= total {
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
            if let Some(mut c) = controller.take() {
                report.checks.push(watchdog_check(&mut c, &watcher, tick_ns, watchdog_ns).await);
            }
            controller = plan.spawn_controller()?;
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
            report.injections.push(inject(&plan, &mut rng, t_s).await);
            next_fault = next_after(&mut rng, rate, elapsed);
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
    watcher.stop();
    if let Some(c) = controller.as_mut() {
        c.stop(Duration::from_secs(5)).await;
    }
    node.stop(Duration::from_secs(10)).await;
    let seen = watcher.seen.lock().expect("watch lock");
    report.finish(&seen, std::fs::read_to_string(&node.stdout).unwrap_or_default());
    Ok(report)
}

fn next_after(rng: &mut rand::rngs::ChaCha8Rng, rate: f64, now: Duration) -> Duration {
    if rate <= 0.0 {
        return Duration::MAX;
    }
    let u: f64 = rng.random::<f64>().max(1e-12);
    now + Duration::from_secs_f64(-libm::log(u) / rate)
}

async fn wait_for_node(instance: &str, node: &mut Proc) -> Result<Bus> {
    let t0 = Instant::now();
    loop {
        if let Ok(bus) = Bus::open(instance)
            && bus.ticks().is_ok()
            && bus.hmi().is_ok()
        {
            return Ok(bus);
        }
        if let Ok(Some(s)) = node.child.try_wait() {
            bail!("the node exited at start ({s}): {}", node.stderr_text().trim());
        }
        anyhow::ensure!(t0.elapsed() < Duration::from_secs(60), "the node did not come up in 60 s");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

fn request(hmi: &mut bus::client::HmiClient, req: HmiRequest, what: &str) -> Result<u64> {
    let r = hmi.request(req, Duration::from_secs(2)).with_context(|| what.to_string())?;
    anyhow::ensure!(r.accepted == 1, "{what} refused: {}", r.reason_text());
    Ok(r.tick)
}

/// Reset (retried while a cause persists), wait for the chain to stand still (reclosing onto
/// spinning motors trips the short-circuit relay, as on a real face), and start again.
async fn recover(hmi: &mut bus::client::HmiClient, w: &watch::Watcher) {
    for _ in 0..40 {
        if request(hmi, HmiRequest::reset(), "reset").is_ok() {
            break;
        }
        tokio::time::sleep(Duration::from_millis(500)).await;
    }
    let stopped = sim_core::switchgear::RunState::Stopped.code();
    for _ in 0..400 {
        if w.seen.lock().expect("watch lock").status.is_some_and(|s| s.run_state == stopped) {
            break;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    let _ = request(hmi, HmiRequest::start(), "start");
}

/// E-stop: every drive must have opened on the tick of effect (limit: 1 tick).
async fn estop_check(hmi: &mut bus::client::HmiClient, w: &watch::Watcher, tick_ns: u64) -> Result<Check> {
    let tick = request(hmi, HmiRequest::estop(), "estop")?;
    let t0 = Instant::now();
    loop {
        if let Some(s) = w.seen.lock().expect("watch lock").status
            && s.tick >= tick
        {
            let opened = s.drives.iter().all(|d| d.contactor == 0);
            let trip = s.drives.iter().map(|d| d.trip_tick).max().unwrap_or(u64::MAX);
            let ticks = trip.saturating_sub(tick);
            return Ok(Check::new(
                "e-stop effective",
                ticks as f64,
                1.0,
                "ticks",
                opened && ticks <= 1,
                tick_ns,
            ));
        }
        if t0.elapsed() > Duration::from_secs(5) {
            return Ok(Check::new("e-stop effective", f64::INFINITY, 1.0, "ticks", false, tick_ns));
        }
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
}

/// Kills the controller; the drives must trip on the watchdog within its time + 1 tick of the
/// last command the node latched.
async fn watchdog_check(c: &mut Proc, w: &watch::Watcher, tick_ns: u64, watchdog_ns: u64) -> Check {
    let limit_ms = (watchdog_ns + tick_ns) as f64 / 1e6;
    // Only trips after the kill count (the start-up before the controller spoke may have one).
    let before = w.seen.lock().expect("watch lock").trips.len();
    c.kill().await;
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs(5) {
        {
            let seen = w.seen.lock().expect("watch lock");
            let trip = seen.trips[before.min(seen.trips.len())..].iter().find(|t| t.kind == "watchdog");
            if let (Some(trip), Some(hb)) = (trip, seen.heartbeat_tick) {
                let ms = trip.tick.saturating_sub(hb) as f64 * tick_ns as f64 / 1e6;
                return Check::new(
                    "watchdog trip after the last command",
                    ms,
                    limit_ms,
                    "ms",
                    ms <= limit_ms,
                    tick_ns,
                );
            }
        }
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    Check::new("watchdog trip after the last command", f64::INFINITY, limit_ms, "ms", false, tick_ns)
}

/// One random fault through a `scraper-hmi` process (a peer like any operator's).
async fn inject(plan: &Plan, rng: &mut rand::rngs::ChaCha8Rng, t_s: f64) -> Injection {
    const FAULTS: [&str; 7] = ["U1", "U2", "U3", "U4", "U5", "U6", "PL"];
    let id = FAULTS[rng.random_range(0..FAULTS.len())];
    let for_s = rng.random_range(2.0..8.0f64);
    let out = tokio::process::Command::new(&plan.hmi)
        .args([
            "--instance",
            &plan.instance,
            "--json",
            "fault",
            "inject",
            id,
            "--for",
            &format!("{for_s:.1}s"),
        ])
        .output()
        .await;
    let (accepted, tick, detail) = match out {
        Ok(o) => {
            let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap_or_default();
            (
                v["accepted"] == true,
                v["tick"].as_u64(),
                v["reason"].as_str().or(v["error"].as_str()).map(str::to_string),
            )
        }
        Err(e) => (false, None, Some(e.to_string())),
    };
    Injection { t_s, id, for_s, accepted, tick, detail }
}

#[cfg(test)]
mod tests {
    use super::parse_rate;

    #[test]
    fn fault_rates() {
        assert_eq!(parse_rate("1/min").unwrap(), 1.0 / 60.0);
        assert_eq!(parse_rate("6/h").unwrap(), 6.0 / 3600.0);
        assert_eq!(parse_rate("0").unwrap(), 0.0);
        assert!(parse_rate("fast").is_err());
        assert!(parse_rate("1/week").is_err());
        assert!(parse_rate("nan/s").is_err());
    }
}
