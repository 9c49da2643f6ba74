//! Printing verdicts and errors, and the exit codes: 0 accepted, 2 bad usage or rejected,
//! 3 no simulator on that instance.

use crate::cli::Cli;
use bus::BusError;
use std::process::ExitCode;

/// The node refused a command; the reason is the node's own words.
#[derive(Debug, thiserror::Error)]
#[error("{command} refused: {reason}")]
pub struct Rejected {
    pub command: String,
    pub reason: String,
    pub code: u32,
    pub tick: u64,
}

/// Prints an accepted verdict.
pub fn accepted(cli: &Cli, command: &str, tick: u64, detail: Option<&str>) {
    if cli.json {
        println!(
            "{}",
            serde_json::json!({"command": command, "accepted": true, "tick": tick, "detail": detail})
        );
    } else {
        match detail {
            Some(d) => println!("{command} accepted: takes effect at tick {tick} ({d})"),
            None => println!("{command} accepted: takes effect at tick {tick}"),
        }
    }
}

/// Reports an error on one line and picks the exit code.
pub fn fail(cli: &Cli, e: &anyhow::Error) -> ExitCode {
    let no_node = e.downcast_ref::<BusError>().is_some_and(BusError::is_no_node);
    if cli.json {
        let mut v = serde_json::json!({"accepted": false, "error": one_line(e)});
        if let Some(r) = e.downcast_ref::<Rejected>() {
            v = serde_json::json!({"command": r.command, "accepted": false, "reason": r.reason, "code": r.code, "tick": r.tick});
        }
        if no_node {
            v["no_simulator"] = true.into();
            v["instance"] = cli.instance.clone().into();
        }
        println!("{v}");
    }
    eprintln!("error: {}", one_line(e));
    ExitCode::from(if no_node { 3 } else { 2 })
}

fn one_line(e: &anyhow::Error) -> String {
    let mut s = e.to_string();
    for c in e.chain().skip(1) {
        let c = c.to_string();
        if !s.contains(&c) {
            s = format!("{s}: {c}");
        }
    }
    s.replace('\n', " ")
}
