//! `scraper-hmi`: the operator's CLI for a running node (its commands arrive in a later step).

use clap::Parser;

/// Operator HMI for a running scraper-sim node.
#[derive(Debug, Parser)]
#[command(name = "scraper-hmi", version)]
struct Cli {
    /// Instance name of the node.
    #[arg(long, default_value = "default")]
    instance: String,
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    eprintln!("error: scraper-hmi has no commands yet (instance `{}`)", cli.instance);
    std::process::ExitCode::from(2)
}
