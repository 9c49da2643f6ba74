//! `scraper-sim`: the simulator binary (batch datasets, figures, the motor data sheet, benchmarks).
//!
//! Exit codes: 0 success, 2 bad input or refused, 3 no simulator on that instance.

mod commands;
mod common;
mod dataset;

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
    /// Measure model step cost, real-time factor and batch throughput.
    Bench(commands::bench::BenchArgs),
}

fn main() -> ExitCode {
    // `… | head` closes the pipe: end quietly like other Unix tools instead of panicking.
    // SAFETY: restoring the default action of one signal before any thread starts.
    unsafe { libc::signal(libc::SIGPIPE, libc::SIG_DFL) };
    let cli = Cli::parse();
    let result = match &cli.command {
        Cmd::Batch(a) => commands::batch::run(&cli.common, a),
        Cmd::Plot(a) => commands::plot::run(&cli.common, a),
        Cmd::Motor(a) => commands::motor::run(&cli.common, a),
        Cmd::Run(a) => commands::run::run(&cli.common, a),
        Cmd::Replay(a) => commands::replay::run(&cli.common, a),
        Cmd::Soak(a) => commands::soak::run(&cli.common, a),
        Cmd::Bench(a) => commands::bench::run(&cli.common, a),
        Cmd::Gateway(a) => commands::gateway::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", common::one_line(&e));
            ExitCode::from(common::exit_code(&e))
        }
    }
}
