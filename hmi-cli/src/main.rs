//! `scraper-hmi`: the operator's CLI for a running scraper-sim node.
//!
//! Every command answers with the node's verdict: accepted (with the tick of effect) or rejected
//! with a reason. Exit codes: 0 accepted, 2 bad usage or rejected, 3 no simulator on that
//! instance (after at most `--timeout`, never a hang).

mod cli;
mod commands;
mod monitor;
mod output;
mod probe;
mod record;
mod status;
mod watch;

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    // `… | head` closes the pipe: end quietly like other Unix tools instead of panicking.
    // SAFETY: restoring the default action of one signal before any thread starts.
    unsafe { libc::signal(libc::SIGPIPE, libc::SIG_DFL) };
    let cli = cli::Cli::parse();
    match commands::run(&cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => output::fail(&cli, &e),
    }
}
