//! `scraper-ctl`: the Rust reference controller for a node in remote control.
//!
//! ```sh
//! scraper-sim run --instance rig --control remote &
//! scraper-ctl --instance rig            # then: scraper-hmi --instance rig start
//! ```
//!
//! It answers every sample k with the command for tick k + 1 (k + lead across hosts, where the
//! round trip takes longer than a tick: learnt from the node's rejections): a start sequencer (auxiliary drive
//! first, the main drives once its current has fallen below 2·I_n and 0.5 s have passed), stop,
//! and a load supervisor (asks the operator to cut the load after 2 s above I_pn, opens everything
//! before the thermal relay would trip). See `bus::controller` for each part; this file is only
//! the command line, the output and the exit codes.
//!
//! Exit codes: 0 after SIGINT/SIGTERM (everything opened first), 2 bad usage, 3 no simulator on
//! that instance (at start, or when its node goes away), 1 anything else.

use anyhow::{Context, Result};
use bus::client::Bus;
use bus::controller::logic::{Action, Phase, Settings, StopCause, request_name};
use bus::controller::{Controller, Note, Options, Stop};
use bus::services::DEFAULT_INSTANCE;
use bus::wire::{CONTROL_REMOTE, TIME_AFAP, TIME_LOCKSTEP, TIME_PAUSED, TIME_REALTIME};
use clap::Parser;
use iceoryx2_bb_posix::signal::SignalHandler;
use std::process::ExitCode;
use std::time::{Duration, Instant};

/// The Rust reference controller: closes the loop with a scraper-sim node in remote control.
#[derive(Debug, Parser)]
#[command(name = "scraper-ctl", version)]
struct Cli {
    /// Instance name of the node (`scraper/<instance>/…`).
    #[arg(long, default_value = DEFAULT_INSTANCE)]
    instance: String,
    /// One JSON object per line instead of text.
    #[arg(long)]
    json: bool,
    /// In realtime: resend the current frame (with a new heartbeat) after this long without a
    /// sample, so that a late node never sees this controller silent. Keep it well below the
    /// node's `--watchdog` (100 ms by default).
    #[arg(long, default_value = "20ms", value_parser = duration)]
    watchdog_margin: Duration,
    /// Wait this long for the node to come up (default: exit 3 at once when there is none).
    #[arg(long, default_value = "0s", value_parser = duration)]
    wait_node: Duration,
    /// I_n of the motors, A.
    #[arg(long, default_value_t = Settings::default().rated_current_a)]
    rated_current_a: f64,
    /// I_pn, the relay's overload pickup, A.
    #[arg(long, default_value_t = Settings::default().overload_pickup_a)]
    overload_pickup_a: f64,
    /// τ of the relay's thermal image (the node's `protection.thermal_time_constant_s`).
    #[arg(long, default_value = "284s", value_parser = duration)]
    thermal_tau: Duration,
}

fn duration(s: &str) -> Result<Duration, sim_core::Error> {
    sim_core::grammar::parse_duration_ns(s).map(Duration::from_nanos)
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(&cli) {
        Ok(code) => code,
        Err(e) => {
            let no_node = e.downcast_ref::<bus::BusError>().is_some_and(bus::BusError::is_no_node);
            if cli.json {
                println!("{{\"error\":{},\"no_simulator\":{no_node}}}", json_str(&format!("{e:#}")));
            }
            eprintln!("error: {e:#}");
            ExitCode::from(if no_node { 3 } else { 1 })
        }
    }
}

fn settings(cli: &Cli) -> Result<Settings> {
    let s = Settings {
        rated_current_a: cli.rated_current_a,
        overload_pickup_a: cli.overload_pickup_a,
        thermal_tau_s: cli.thermal_tau.as_secs_f64(),
        ..Settings::default()
    };
    for (name, v) in [
        ("--rated-current-a", s.rated_current_a),
        ("--overload-pickup-a", s.overload_pickup_a),
        ("--thermal-tau", s.thermal_tau_s),
    ] {
        anyhow::ensure!(v.is_finite() && v > 0.0, "{name} = {v}: must be above 0");
    }
    Ok(s)
}

/// Opens the instance, waiting up to `--wait-node` for its node and services.
fn connect(cli: &Cli, opts: Options) -> Result<Controller, bus::BusError> {
    let t0 = Instant::now();
    loop {
        let r = Bus::open(&cli.instance).and_then(|bus| Controller::connect(bus, opts));
        match r {
            Err(e) if e.is_no_node() && t0.elapsed() < cli.wait_node => {
                if SignalHandler::termination_requested() {
                    return Err(e);
                }
                std::thread::sleep(Duration::from_millis(50));
            }
            r => return r,
        }
    }
}

fn run(cli: &Cli) -> Result<ExitCode> {
    let opts = Options {
        settings: settings(cli)?,
        watchdog_margin: cli.watchdog_margin.max(Duration::from_millis(1)),
    };
    // Installs iceoryx2's SIGINT/SIGTERM handlers, which only record the request.
    let _ = SignalHandler::termination_requested();
    let mut ctl = connect(cli, opts)?;
    let json = cli.json;
    let gone = loop {
        if SignalHandler::termination_requested() {
            break false;
        }
        match ctl.poll(|n| print_note(json, &n)).context("controller loop")? {
            Some(Stop::NodeGone) => break true,
            None => {}
        }
    };
    if !gone {
        ctl.shutdown().context("opening the drives before exit")?;
    }
    let c = ctl.counters();
    let exit = if gone { "node_gone" } else { "signal" };
    if json {
        println!(
            "{{\"exit\":\"{exit}\",\"samples\":{},\"commands\":{},\"keepalives\":{},\"last_tick\":{},\"node_rejected\":{},\"lead_ticks\":{}}}",
            c.samples,
            c.commands,
            c.keepalives,
            c.last_tick.map_or("null".to_owned(), |t| t.to_string()),
            c.node_rejected,
            c.lead_ticks
        );
    } else {
        println!(
            "scraper-ctl `{}`: {} samples, {} commands, {} keep-alives, rejected by the node so far {}; {}",
            cli.instance,
            c.samples,
            c.commands,
            c.keepalives,
            c.node_rejected,
            if gone { "the node is gone" } else { "stopped by signal, drives opened" }
        );
    }
    if gone {
        eprintln!("error: no simulator on instance `{}` any more", cli.instance);
        return Ok(ExitCode::from(3));
    }
    Ok(ExitCode::SUCCESS)
}

fn time_mode_name(m: u8) -> &'static str {
    match m {
        TIME_REALTIME => "realtime",
        TIME_AFAP => "afap",
        TIME_PAUSED => "paused",
        TIME_LOCKSTEP => "lockstep",
        _ => "unknown",
    }
}

fn phase_name(p: Phase) -> &'static str {
    match p {
        Phase::Idle => "idle",
        Phase::AuxOnly { .. } => "aux_only",
        Phase::AllOn => "all_on",
    }
}

fn cause_name(c: StopCause) -> &'static str {
    match c {
        StopCause::Operator => "operator",
        StopCause::Thermal { .. } => "thermal",
        StopCause::StartTimeout => "start_timeout",
        StopCause::Latched => "latched",
        StopCause::Local => "local",
    }
}

fn json_str(s: &str) -> String {
    let mut o = String::with_capacity(s.len() + 2);
    o.push('"');
    for c in s.chars() {
        match c {
            '"' => o.push_str("\\\""),
            '\\' => o.push_str("\\\\"),
            c if (c as u32) < 0x20 => o.push_str(&format!("\\u{:04x}", c as u32)),
            c => o.push(c),
        }
    }
    o.push('"');
    o
}

fn print_note(json: bool, n: &Note) {
    match *n {
        Note::Connected { tick, control_mode, time_mode } => {
            let control = if control_mode == CONTROL_REMOTE { "remote" } else { "local" };
            if json {
                println!(
                    "{{\"connected\":true,\"tick\":{tick},\"control_mode\":\"{control}\",\"time_mode\":\"{}\"}}",
                    time_mode_name(time_mode)
                );
            } else {
                println!(
                    "connected at tick {tick}: {control} control, {}{}",
                    time_mode_name(time_mode),
                    if control_mode == CONTROL_REMOTE { "" } else { " (waiting for remote control)" }
                );
            }
        }
        Note::Lead { tick, lead_ticks } => {
            if json {
                println!("{{\"tick\":{tick},\"lead_ticks\":{lead_ticks}}}");
            } else {
                println!(
                    "tick {tick}: commands reached the node too late; answering sample k for tick k + {lead_ticks}"
                );
            }
        }
        Note::Action { tick, sim_time_ns, action } => {
            let t = sim_time_ns as f64 / 1e9;
            if json {
                let detail = match action {
                    Action::TookOver { phase } => {
                        format!("\"took_over\",\"phase\":\"{}\"", phase_name(phase))
                    }
                    Action::CloseAux => "\"close_aux\"".to_owned(),
                    Action::CloseMains { aux_current_a } => {
                        format!("\"close_mains\",\"aux_current_a\":{aux_current_a}")
                    }
                    Action::OpenAll { cause: c @ StopCause::Thermal { drive, fraction } } => format!(
                        "\"open_all\",\"cause\":\"{}\",\"drive\":{drive},\"thermal_fraction\":{fraction}",
                        cause_name(c)
                    ),
                    Action::OpenAll { cause } => format!("\"open_all\",\"cause\":\"{}\"", cause_name(cause)),
                    Action::StartRefused { reason } => {
                        format!("\"start_refused\",\"reason\":{}", json_str(reason))
                    }
                    Action::Request { code } => {
                        format!("\"request\",\"code\":{code},\"meaning\":{}", json_str(request_name(code)))
                    }
                };
                println!("{{\"tick\":{tick},\"sim_time_s\":{t},\"action\":{detail}}}");
            } else {
                let what = match action {
                    Action::TookOver { phase } => format!("took over the drives ({})", phase_name(phase)),
                    Action::CloseAux => "start: closing the auxiliary drive".to_owned(),
                    Action::CloseMains { aux_current_a } => {
                        format!("closing the main drives (auxiliary drive at {aux_current_a:.0} A)")
                    }
                    Action::OpenAll { cause: StopCause::Thermal { drive, fraction } } => format!(
                        "opening every drive: thermal image of drive {drive} at {:.1} % of trip",
                        100.0 * fraction
                    ),
                    Action::OpenAll { cause } => format!("opening every drive ({})", cause_name(cause)),
                    Action::StartRefused { reason } => format!("start refused: {reason}"),
                    Action::Request { code } => format!("operator request {code}: {}", request_name(code)),
                };
                println!("tick {tick} ({t:.3} s): {what}");
            }
        }
    }
}
