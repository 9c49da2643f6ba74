//! `scraper-sim`: the simulator binary (batch datasets, figures, the motor data sheet, benchmarks).
//!
//! Exit codes: 0 success, 2 bad input or refused, 3 no simulator on that instance.

mod commands;
mod common;
mod mcap_export;
// Dataset files live in their own crate, shared with the Python wheel.
use scraper_dataset as dataset;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Debug, Parser)]
#[command(name = "scraper-sim", version, about = "Real-time simulator of a longwall scraper conveyor")]
struct Cli {
    #[command(flatten)]
    common: common::CommonArgs,
    #[command(subcommand)]
    command: Cmd,
}

#[derive(Debug, Subcommand)]
enum Cmd {
    /// Run the scenario × fault matrix offline, in parallel, into CSV files and a manifest.
    Batch(commands::batch::BatchArgs),
    /// Draw the paper's figures (M_gp, M_gn, v_n over time, healthy and faulty overlaid).
    Plot(commands::plot::PlotArgs),
    /// List the fault catalogue: ids, targets, magnitude units, ranges and defaults.
    Faults(commands::faults::FaultsArgs),
    /// Print the motor's steady-state data sheet from its equivalent circuit beside Table 3.
    Motor(commands::motor::MotorArgs),
    /// Run the real-time node on the iceoryx2 bus.
    Run(commands::run::RunArgs),
    /// Re-run a recording offline and verify it bit for bit.
    Replay(commands::replay::ReplayArgs),
    /// Soak test: node, controller and fault injector for hours, then a report and a verdict.
    Soak(commands::soak::SoakArgs),
    /// Protocol gateways in front of a node: `gateway modbus` (Modbus TCP).
    Gateway(commands::gateway::GatewayArgs),
    /// Carry one instance's services to other hosts over Zenoh (run one on every host).
    Tunnel(commands::tunnel::TunnelArgs),
    /// Measure model step cost, real-time factor and batch throughput.
    Bench(commands::bench::BenchArgs),
    /// The fault-detection benchmark: `benchmark make --version 1 --out DIR`, baselines.
    Benchmark(commands::benchmark::BenchmarkArgs),
    /// Score a detector's alarms against a dataset's per-row truth (docs/benchmark.md).
    Score(commands::score::ScoreArgs),
}

impl Cmd {
    /// Whether the command holds connections to peers: sockets (the gateways, the tunnel, the
    /// benches of both) or pipes to its children (the soak). A peer that goes away makes the
    /// next write fail with EPIPE, which the command handles; with SIGPIPE's default action the
    /// kernel would end the whole process instead, without a word. A tunnel died so when a TLS
    /// peer it had refused had already closed its end.
    fn holds_peers(&self) -> bool {
        match self {
            Cmd::Gateway(_) | Cmd::Tunnel(_) | Cmd::Soak(_) => true,
            // The model and node benches write a report and hold no socket: `| head` as usual.
            Cmd::Bench(b) => b.gateway || b.foxglove || b.tunnel || b.zenoh_bare.is_some(),
            _ => false,
        }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    if !cli.command.holds_peers() {
        // `… | head` closes the pipe: end quietly like other Unix tools instead of panicking.
        // The others keep Rust's default, SIGPIPE ignored (see `Cmd::holds_peers`).
        // SAFETY: restoring the default action of one signal before any thread starts.
        unsafe { libc::signal(libc::SIGPIPE, libc::SIG_DFL) };
    }
    init_logging();
    let result = match &cli.command {
        Cmd::Batch(a) => commands::batch::run(&cli.common, a),
        Cmd::Plot(a) => commands::plot::run(&cli.common, a),
        Cmd::Motor(a) => commands::motor::run(&cli.common, a),
        Cmd::Faults(a) => commands::faults::run(a),
        Cmd::Run(a) => commands::run::run(&cli.common, a),
        Cmd::Replay(a) => commands::replay::run(&cli.common, a),
        Cmd::Soak(a) => commands::soak::run(&cli.common, a),
        Cmd::Bench(a) => commands::bench::run(&cli.common, a),
        Cmd::Gateway(a) => commands::gateway::run(a),
        Cmd::Tunnel(a) => commands::tunnel::run(a),
        Cmd::Benchmark(a) => commands::benchmark::run(&cli.common, a),
        Cmd::Score(a) => commands::score::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", common::one_line(&e));
            ExitCode::from(common::exit_code(&e))
        }
    }
}

/// The libraries' log events (iceoryx2, Zenoh, the gateways) on stderr when `RUST_LOG` asks for
/// them, e.g. `RUST_LOG=warn` or `RUST_LOG=zenoh=debug`; none otherwise, so that an error stays
/// one line.
fn init_logging() {
    if let Ok(filter) = tracing_subscriber::EnvFilter::try_from_default_env() {
        tracing_subscriber::fmt().with_env_filter(filter).with_writer(std::io::stderr).init();
    }
}
