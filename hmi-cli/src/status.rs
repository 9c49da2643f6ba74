//! `scraper-hmi status`: one look at the node's latest `Status` and `Sample`.

use crate::cli::Cli;
use anyhow::Result;
use bus::BusError;
use bus::catalog::CATALOGUE;
use bus::catalog::{RunState, TripKind};
use bus::client::Bus;
use bus::wire::*;
use std::time::Duration;

pub fn run_state_name(code: u8) -> &'static str {
    RunState::from_code(code).map_or("unknown", RunState::name)
}

pub fn trip_name(code: u8) -> &'static str {
    if code == 0 { "none" } else { TripKind::from_code(code).map_or("unknown", TripKind::name) }
}

pub fn time_mode_name(code: u8) -> &'static str {
    match code {
        TIME_REALTIME => "realtime",
        TIME_AFAP => "afap",
        TIME_PAUSED => "paused",
        TIME_LOCKSTEP => "lockstep",
        _ => "unknown",
    }
}

pub fn control_mode_name(code: u8) -> &'static str {
    if code == CONTROL_REMOTE { "remote" } else { "local" }
}

pub fn operator_command_name(code: u32) -> &'static str {
    match code {
        OPERATOR_START => "start",
        OPERATOR_STOP => "stop",
        _ => "none",
    }
}

/// Fault ids of a mask (bit = `FaultKind::index`).
pub fn fault_ids(mask: u32) -> Vec<&'static str> {
    CATALOGUE.iter().filter(|f| mask & (1 << f.kind.index()) != 0).map(|f| f.id).collect()
}

/// The status as JSON (also used by the dashboard's tests).
pub fn status_json(instance: &str, s: &Status, sample: Option<&Sample>) -> serde_json::Value {
    let drives: Vec<_> = s
        .drives
        .iter()
        .enumerate()
        .map(|(d, x)| {
            serde_json::json!({"drive": d, "control_voltage": x.control_voltage == 1, "contactor": x.contactor == 1,
                "trip": trip_name(x.trip_code), "trip_value": x.trip_value, "trip_tick": x.trip_tick,
                "current_a": x.current_a, "motor_speed_rad_s": x.motor_speed_rad_s, "thermal_fraction": x.thermal_fraction})
        })
        .collect();
    let h = &s.health;
    let pct =
        |v: &[u64; 4]| serde_json::json!({"p50": v[P50], "p99": v[P99], "p99_9": v[P999], "max": v[MAX]});
    serde_json::json!({
        "instance": instance, "tick": s.tick, "sim_time_s": s.sim_time_ns as f64 / 1e9, "seed": s.seed,
        "run_state": run_state_name(s.run_state), "control_mode": control_mode_name(s.control_mode),
        "time_mode": time_mode_name(s.time_mode), "speed": s.speed, "k_z": s.k_z,
        "estop": s.estop == 1, "breaker_closed": s.breaker_closed == 1, "drives": drives,
        "active_faults": fault_ids(s.fault_mask), "operator_command": operator_command_name(s.operator_command),
        "controller_request": s.controller_request, "controller_alive": s.controller_alive == 1,
        "rejected_commands": s.rejected_commands,
        "signals": sample.map(|x| serde_json::json!({"v_n_m_s": x.v_n_m_s, "m_gn_nm": x.m_gn_nm, "m_gp_nm": x.m_gp_nm,
            "i0_a": x.i0_a, "i1_a": x.i1_a, "i2_a": x.i2_a})),
        "loop_health": {"lateness_ns": pct(&h.lateness_ns), "compute_ns": pct(&h.compute_ns), "cycle_ns": pct(&h.cycle_ns),
            "ticks": h.ticks, "misses": h.misses, "longest_miss_run": h.longest_miss_run, "overruns": h.overruns,
            "fifo": h.fifo_granted == 1, "mlock": h.mlock_granted == 1, "affinity": h.affinity_granted == 1},
    })
}

/// The latest status and sample of an instance, waiting at most `timeout`.
pub fn fetch(instance: &str, timeout: Duration) -> Result<(Status, Option<Sample>)> {
    let bus = Bus::open_within(instance, timeout)?;
    let status = bus.status(4)?;
    let samples = bus.samples(4)?;
    // A live node publishes a status at least every status period (paused and waiting ones
    // too): none within the timeout is a node out of reach (a cut link, a hung node), exit 3.
    let s =
        status.recv_timeout(timeout)?.ok_or_else(|| BusError::NoNode { instance: instance.to_owned() })?;
    let s = status.latest()?.unwrap_or(s);
    let sample = samples.recv_timeout(Duration::from_millis(50).min(timeout))?;
    Ok((s, samples.latest()?.or(sample)))
}

/// The counters of the instance's protocol gateway, when one runs.
pub fn fetch_gateway(instance: &str) -> Result<Option<GatewayStatus>> {
    let bus = Bus::open_unchecked(instance)?;
    let Some(sub) = bus.gateway_status()? else { return Ok(None) };
    Ok(sub.recv_timeout(Duration::from_millis(300))?)
}

/// The protocol a gateway speaks, by its wire code.
fn protocol_name(code: u8) -> &'static str {
    match code {
        GATEWAY_MODBUS => "modbus",
        GATEWAY_OPCUA => "opcua",
        _ => "unknown",
    }
}

pub fn gateway_json(g: &GatewayStatus) -> serde_json::Value {
    serde_json::json!({"protocol": protocol_name(g.protocol),
        "port": g.port, "clients": g.clients, "max_clients": g.max_clients, "connections": g.connections,
        "requests": g.requests, "exceptions": g.exceptions, "dropped": g.dropped, "commands": g.commands,
        "owner": g.owner, "feeding": g.feeding == 1, "tick": g.tick})
}

pub fn run(cli: &Cli, timeout: Duration) -> Result<()> {
    let (s, sample) = fetch(&cli.instance, timeout)?;
    let gateway = fetch_gateway(&cli.instance)?;
    if cli.json {
        let mut v = status_json(&cli.instance, &s, sample.as_ref());
        v["gateway"] = gateway.as_ref().map_or(serde_json::Value::Null, gateway_json);
        println!("{v}");
        return Ok(());
    }
    println!(
        "instance {}  tick {}  t = {:.3} s  {}  control {}  time {}{}",
        cli.instance,
        s.tick,
        s.sim_time_ns as f64 / 1e9,
        run_state_name(s.run_state),
        control_mode_name(s.control_mode),
        time_mode_name(s.time_mode),
        if s.time_mode == TIME_REALTIME { format!(" ×{}", s.speed) } else { String::new() }
    );
    println!(
        "e-stop {}  breaker {}  k_z {:.3}",
        if s.estop == 1 { "LATCHED" } else { "clear" },
        if s.breaker_closed == 1 { "closed" } else { "OPEN" },
        s.k_z
    );
    println!("drive  U_s  contactor  trip            current    speed         thermal");
    for (d, x) in s.drives.iter().enumerate() {
        let trip = if x.trip_code == 0 {
            "none".to_string()
        } else {
            format!("{} ({:.4} @ tick {})", trip_name(x.trip_code), x.trip_value, x.trip_tick)
        };
        println!(
            "{d} {:<4} {:<4} {:<10} {:<15} {:>7.1} A  {:>7.2} rad/s  {:>3.0} %",
            if d + 1 == DRIVES { "aux" } else { "main" },
            if x.control_voltage == 1 { "on" } else { "off" },
            if x.contactor == 1 { "closed" } else { "open" },
            trip,
            x.current_a,
            x.motor_speed_rad_s,
            100.0 * x.thermal_fraction
        );
    }
    let faults = fault_ids(s.fault_mask);
    println!("active faults: {}", if faults.is_empty() { "none".into() } else { faults.join(", ") });
    println!(
        "operator command for the controller: {}  controller request: {}  rejected controller commands: {}",
        operator_command_name(s.operator_command),
        s.controller_request,
        s.rejected_commands
    );
    if let Some(x) = sample {
        println!(
            "v_n {:.4} m/s  M_gn {:.0} N·m  M_gp {:.0} N·m  I {:.1} / {:.1} / {:.1} A",
            x.v_n_m_s, x.m_gn_nm, x.m_gp_nm, x.i0_a, x.i1_a, x.i2_a
        );
    }
    let h = &s.health;
    let us = |v: u64| v as f64 / 1e3;
    println!(
        "loop: lateness p50 {:.1} p99 {:.1} p99.9 {:.1} max {:.1} µs; compute p99 {:.1} µs; misses {} (longest run {}); FIFO {} mlock {} affinity {}",
        us(h.lateness_ns[P50]),
        us(h.lateness_ns[P99]),
        us(h.lateness_ns[P999]),
        us(h.lateness_ns[MAX]),
        us(h.compute_ns[P99]),
        h.misses,
        h.longest_miss_run,
        yes(h.fifo_granted),
        yes(h.mlock_granted),
        yes(h.affinity_granted)
    );
    if let Some(g) = gateway {
        println!(
            "gateway: {} on port {}  clients {}/{}  requests {}  exceptions {}  dropped {}  owner {}  watchdog {}",
            protocol_name(g.protocol),
            g.port,
            g.clients,
            g.max_clients,
            g.requests,
            g.exceptions,
            g.dropped,
            if g.owner == 0 { "none".to_owned() } else { format!("connection {}", g.owner) },
            if g.feeding == 1 { "fed" } else { "not fed" }
        );
    }
    Ok(())
}

fn yes(b: u8) -> &'static str {
    if b == 1 { "yes" } else { "no" }
}
