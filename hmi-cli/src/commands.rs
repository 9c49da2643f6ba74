//! The operator commands: each builds one `HmiRequest`, sends it and reports the node's verdict.

use crate::cli::{Cli, Cmd, ControlArg, FaultCmd, InjectArgs, ScenarioCmd, SnapshotCmd, TimeCmd};
use crate::output::{self, Rejected};
use anyhow::{Context, Result, anyhow, bail};
use bus::catalog::{
    CATALOGUE, ControlMode, FaultKind, ParsedTarget, SCENARIOS, Scenario, TargetKind, parse_duration_ns,
    parse_fault_target,
};
use bus::client::Bus;
use bus::wire::*;
use std::time::Duration;

/// The `--timeout` as a duration.
pub fn timeout(cli: &Cli) -> Result<Duration> {
    let ns = parse_duration_ns(&cli.timeout).map_err(|e| anyhow!("--timeout: {e}"))?;
    Ok(Duration::from_nanos(ns.max(1_000_000)))
}

fn duration(flag: &str, s: &str) -> Result<u64> {
    parse_duration_ns(s).map_err(|e| anyhow!("{flag}: {e}"))
}

pub fn run(cli: &Cli) -> Result<()> {
    let timeout = timeout(cli)?;
    match &cli.command {
        Cmd::Status => crate::status::run(cli, timeout),
        Cmd::Watch(a) => crate::watch::run(cli, a, timeout),
        Cmd::Probe { samples } => crate::probe::run(cli, *samples, timeout),
        Cmd::Monitor if cli.json => {
            bail!("monitor is an interactive screen with no JSON form: use `--json watch` or `--json status`")
        }
        Cmd::Monitor => crate::monitor::run(cli, timeout),
        Cmd::Fault { action: FaultCmd::List } => {
            list_faults(cli);
            Ok(())
        }
        Cmd::Scenario { action: ScenarioCmd::List } => {
            list_scenarios(cli);
            Ok(())
        }
        Cmd::Record { file, duration: d } => {
            crate::record::run(cli, file, Duration::from_nanos(duration("--duration", d)?), timeout)
        }
        Cmd::Snapshot { action: SnapshotCmd::Save { file } } => {
            // The node writes the file, relative to its own directory: send an absolute path.
            let path =
                std::path::absolute(file).with_context(|| format!("snapshot path {}", file.display()))?;
            let text =
                path.to_str().ok_or_else(|| anyhow!("snapshot path {} is not UTF-8", path.display()))?;
            let req = HmiRequest::try_snapshot(text).map_err(|e| anyhow!("snapshot path {text}: {e}"))?;
            // Writing takes longer than a command: allow at least 10 s.
            let detail = format!("written to {}", path.display());
            send(cli, "snapshot save", req, timeout.max(Duration::from_secs(10)), Some(&detail))
        }
        cmd => {
            let (name, req, detail) = request_for(cmd)?;
            send(cli, &name, req, timeout, detail.as_deref())
        }
    }
}

/// The request for a command, with its name and a detail for the verdict line.
fn request_for(cmd: &Cmd) -> Result<(String, HmiRequest, Option<String>)> {
    Ok(match cmd {
        Cmd::Start => ("start".into(), HmiRequest::start(), None),
        Cmd::Stop => ("stop".into(), HmiRequest::stop(), None),
        Cmd::Estop => ("estop".into(), HmiRequest::estop(), None),
        Cmd::Reset => ("reset".into(), HmiRequest::reset(), None),
        Cmd::Control { mode } => {
            let m = if *mode == ControlArg::Remote { ControlMode::Remote } else { ControlMode::Local };
            (
                format!("control {}", if m == ControlMode::Remote { "remote" } else { "local" }),
                HmiRequest::set_control_mode(m),
                None,
            )
        }
        Cmd::Load { target, ramp } => {
            if !target.is_finite() || !(0.0..=MAX_LOAD).contains(target) {
                bail!("load {target}: k_z must be finite and 0 ≤ k_z ≤ {MAX_LOAD}");
            }
            let ramp_ns = duration("--ramp", ramp)?;
            (format!("load {target}"), HmiRequest::set_load(*target, ramp_ns), None)
        }
        Cmd::Fault { action: FaultCmd::Inject(a) } => inject(a)?,
        Cmd::Fault { action: FaultCmd::Clear { fault } } => {
            let kind = if fault.eq_ignore_ascii_case("all") { None } else { Some(parse_kind(fault)?) };
            (format!("fault clear {fault}"), HmiRequest::clear_fault(kind), None)
        }
        Cmd::Time { mode } => time(mode)?,
        Cmd::Scenario { action: ScenarioCmd::Run { scenario } } => {
            let s: Scenario = scenario.parse().map_err(anyhow::Error::msg)?;
            let index = SCENARIOS.iter().position(|x| x.id == s.id).expect("from the table");
            (format!("scenario run {}", s.id), HmiRequest::play_scenario(index), Some(s.name.to_string()))
        }
        Cmd::Status
        | Cmd::Watch(_)
        | Cmd::Probe { .. }
        | Cmd::Monitor
        | Cmd::Fault { action: FaultCmd::List } => {
            unreachable!("handled without a request")
        }
        Cmd::Scenario { action: ScenarioCmd::List } | Cmd::Snapshot { .. } | Cmd::Record { .. } => {
            unreachable!("handled without a request")
        }
    })
}

fn parse_kind(s: &str) -> Result<FaultKind> {
    s.parse::<FaultKind>().map_err(anyhow::Error::msg)
}

fn inject(a: &InjectArgs) -> Result<(String, HmiRequest, Option<String>)> {
    // `TS:v_n`, `CB:both:120m`, `KW:d1`: the id, then the target of the fault-spec grammar.
    let (id, target) = match a.fault.split_once(':') {
        Some((id, t)) => (id, Some(t)),
        None => (a.fault.as_str(), None),
    };
    let kind = parse_kind(id)?;
    let info = kind.info();
    let target = target
        .map(|t| parse_fault_target(info.id, info.target, t))
        .transpose()
        .map_err(anyhow::Error::msg)?;
    if target.is_none() && matches!(info.target, TargetKind::Channel | TargetKind::ChainPosition) {
        bail!(
            "{} needs a target: {} (e.g. `{}:{}`)",
            info.id,
            info.target.syntax(),
            info.id,
            example_target(info.target)
        );
    }
    if let Some(m) = a.magnitude {
        let (lo, hi) = info.magnitude_range;
        if !m.is_finite() || m < lo || m > hi {
            bail!("--magnitude {m}: {} allows {lo} ≤ x ≤ {hi} ({})", info.id, info.magnitude_unit);
        }
    }
    let duration_ns = a.for_.as_deref().map(|s| duration("--for", s)).transpose()?.unwrap_or(0);
    let mut r = HmiRequest::inject_fault(kind, a.magnitude, 0, duration_ns);
    match (&a.at, &a.in_) {
        (Some(at), _) => {
            r.u64_args[1] = duration("--at", at)?;
            r.flags |= HMI_FLAG_ABSOLUTE_ONSET;
        }
        (None, Some(delay)) => r.u64_args[1] = duration("--in", delay)?,
        (None, None) => {}
    }
    if let Some(ramp) = &a.ramp {
        r.u64_args[3] = duration("--ramp", ramp)?;
    }
    if let Some(drives) = &a.drives {
        let mut mask = 0u32;
        for d in drives.split(',') {
            let d: u32 = d
                .trim()
                .parse()
                .ok()
                .filter(|d| (*d as usize) < DRIVES)
                .ok_or_else(|| anyhow!("--drives {drives}: drives are 0, 1 (main) and 2 (auxiliary)"))?;
            mask |= 1 << d;
        }
        r.flags |= mask << HMI_DRIVE_MASK_SHIFT;
    }
    match target {
        Some(ParsedTarget::Drives(mask)) if a.drives.is_none() => r = r.on_drives(mask),
        Some(ParsedTarget::Drives(_)) => bail!("{}: give the drives once, as `:d…` or --drives", a.fault),
        Some(ParsedTarget::Other(t)) => r = r.at_target(&t),
        None => {}
    }
    let suffix = a.fault.find(':').map_or("", |i| a.fault[i..].trim());
    Ok((format!("fault inject {}{suffix}", info.id), r, Some(info.name.to_string())))
}

fn example_target(kind: TargetKind) -> &'static str {
    match kind {
        TargetKind::Channel => "v_n",
        TargetKind::ChainPosition => "upper:120m",
        TargetKind::Drives => "d0",
        TargetKind::None => "",
    }
}

fn time(mode: &TimeCmd) -> Result<(String, HmiRequest, Option<String>)> {
    Ok(match mode {
        TimeCmd::Realtime { speed } => {
            if !speed.is_finite() || *speed <= 0.0 || *speed > MAX_SPEED {
                bail!("--speed {speed}: allowed 0 < k ≤ {MAX_SPEED}");
            }
            (format!("time realtime ×{speed}"), HmiRequest::set_time_mode(TIME_REALTIME, *speed), None)
        }
        TimeCmd::Afap => ("time afap".into(), HmiRequest::set_time_mode(TIME_AFAP, 0.0), None),
        TimeCmd::Lockstep => ("time lockstep".into(), HmiRequest::set_time_mode(TIME_LOCKSTEP, 0.0), None),
        TimeCmd::Pause => ("time pause".into(), HmiRequest::set_time_mode(TIME_PAUSED, 0.0), None),
        TimeCmd::Resume => ("time resume".into(), HmiRequest::set_time_mode(TIME_RESUME, 0.0), None),
        TimeCmd::Step { ticks } => (format!("time step {ticks}"), HmiRequest::step(*ticks), None),
    })
}

/// Sends a request and reports the verdict: Ok when accepted, [`Rejected`] when not.
pub fn send(cli: &Cli, name: &str, req: HmiRequest, timeout: Duration, detail: Option<&str>) -> Result<()> {
    let bus = Bus::open_within(&cli.instance, timeout)?;
    let mut hmi = bus.hmi()?;
    let reply = hmi.request(req, timeout).with_context(|| name.to_string())?;
    if reply.accepted == 1 {
        output::accepted(cli, name, reply.tick, detail);
        Ok(())
    } else {
        Err(Rejected {
            command: name.into(),
            reason: reply.reason_text(),
            code: reply.reason_code,
            tick: reply.tick,
        }
        .into())
    }
}

fn list_faults(cli: &Cli) {
    if cli.json {
        let v: Vec<_> = CATALOGUE
            .iter()
            .map(|f| {
                serde_json::json!({"id": f.id, "name": f.name, "target": f.target.name(),
                "unit": f.magnitude_unit, "default_magnitude": f.default_magnitude,
                "range": [f.magnitude_range.0, f.magnitude_range.1]})
            })
            .collect();
        println!("{}", serde_json::Value::Array(v));
        return;
    }
    println!("{:<4} {:<50} {:<14} {:>9}  unit (allowed)", "id", "fault", "target", "default");
    for f in &CATALOGUE {
        println!(
            "{:<4} {:<50} {:<14} {:>9}  {} ({} … {})",
            f.id,
            f.name,
            f.target.name(),
            f.default_magnitude,
            f.magnitude_unit,
            f.magnitude_range.0,
            f.magnitude_range.1
        );
    }
}

fn list_scenarios(cli: &Cli) {
    if cli.json {
        let v: Vec<_> = SCENARIOS.iter().map(|s| serde_json::json!({"id": s.id, "name": s.name})).collect();
        println!("{}", serde_json::Value::Array(v));
        return;
    }
    for s in &SCENARIOS {
        println!("{}  {}", s.id, s.name);
    }
}
