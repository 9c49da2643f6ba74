//! The OPC UA part of `scraper-sim bench --gateway`: subscription latency from the node's
//! publication of a sample to an asyncua client's data-change notification, p50/p99 at 1 and
//! 20 subscribed sessions (10 ms sampling and publishing), and the gateway's CPU meanwhile.
//!
//! The clients are `tests/opcua_client.py latency` (asyncua in `.venv`, made by
//! `scripts/setup-python.sh`), all sessions in one Python process: each subscribes to
//! `Plc/sample_wall_time_ns`, and a notification's CLOCK_MONOTONIC arrival minus that value is
//! one sample. The figure includes the Python client's own handling of the notification.

use anyhow::{Context, Result, bail};
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Instant;

/// Seconds each latency measurement lasts.
const SECONDS: u64 = 5;

struct Procs {
    node: Child,
    gateway: Child,
    url: String,
    instance: String,
}

impl Drop for Procs {
    fn drop(&mut self) {
        for c in [&mut self.gateway, &mut self.node] {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn start(config: &Path) -> Result<Procs> {
    let instance = format!("bench-ua-{}", std::process::id());
    let node = super::node::spawn_node(config, &instance, 600, &[])?;
    let mut gateway = Command::new(std::env::current_exe()?)
        .args(["gateway", "opcua", "--instance", &instance, "--listen", "opc.tcp://127.0.0.1:0"])
        .args(["--max-sessions", "32"])
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .context("cannot start the OPC UA gateway")?;
    let mut line = String::new();
    let mut out = gateway.stdout.take().context("gateway stdout")?;
    let mut b = [0u8; 1];
    while !line.ends_with('\n') && out.read(&mut b)? == 1 {
        line.push(b[0] as char);
    }
    let Some(url) = line.split_whitespace().find(|w| w.starts_with("opc.tcp://")) else {
        bail!("the OPC UA gateway did not say where it listens: {line}");
    };
    Ok(Procs { node, url: url.to_owned(), gateway, instance })
}

/// CPU time (user + system) of `pid` so far, s.
fn cpu_s(pid: u32) -> Result<f64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat"))?;
    let after = stat.rsplit_once(')').context("/proc stat")?.1;
    let f: Vec<&str> = after.split_whitespace().collect();
    let ticks: f64 = f[11].parse::<f64>()? + f[12].parse::<f64>()?;
    // SAFETY: sysconf has no preconditions.
    let hz = unsafe { libc::sysconf(libc::_SC_CLK_TCK) } as f64;
    Ok(ticks / hz)
}

/// One latency run with `clients` sessions: the client's report and the gateway's CPU (% of one
/// core) over it.
fn latency(p: &Procs, python: &Path, clients: usize) -> Result<serde_json::Value> {
    let (cpu0, t0) = (cpu_s(p.gateway.id())?, Instant::now());
    let o = Command::new(python)
        .arg(repo().join("tests/opcua_client.py"))
        .args(["latency", "--url", &p.url, "--instance", &p.instance])
        .args(["--clients", &clients.to_string(), "--seconds", &SECONDS.to_string()])
        .stdin(Stdio::null())
        .output()
        .context("cannot run tests/opcua_client.py")?;
    let cpu = (cpu_s(p.gateway.id())? - cpu0) / t0.elapsed().as_secs_f64() * 100.0;
    anyhow::ensure!(
        o.status.success(),
        "opcua_client.py latency: {}",
        String::from_utf8_lossy(&o.stderr).trim()
    );
    let mut v: serde_json::Value = serde_json::from_slice(&o.stdout).context("the client's report")?;
    v["gateway_cpu_percent"] = serde_json::json!(cpu);
    Ok(v)
}

/// Measures with 1 and 20 subscribed sessions.
pub fn measure(config: &Path) -> Result<serde_json::Value> {
    let python = repo().join(".venv/bin/python");
    anyhow::ensure!(python.exists(), "{} missing: run scripts/setup-python.sh", python.display());
    let p = start(config)?;
    let (cpu0, t0) = (cpu_s(p.gateway.id())?, Instant::now());
    std::thread::sleep(std::time::Duration::from_secs(2));
    let idle = (cpu_s(p.gateway.id())? - cpu0) / t0.elapsed().as_secs_f64() * 100.0;
    let one = latency(&p, &python, 1)?;
    let twenty = latency(&p, &python, 20)?;
    Ok(serde_json::json!({
        "client": "asyncua (Python), all sessions in one process",
        "sampling_and_publishing_ms": 10,
        "clients_1": one,
        "clients_20": twenty,
        "gateway_cpu_percent_idle": idle,
    }))
}
