//! `scraper-sim bench --gateway`: the Modbus TCP gateway against its yardsticks, in one run:
//! the read round trip over loopback beside a bare tokio-modbus server that answers constant
//! registers; coil write → the node's switchgear feedback on the bus, in ticks; and the node's
//! lateness p99 with 32 clients polling every 10 ms beside the same node with none.

use super::node::quantiles_us;
use anyhow::{Context, Result, bail};
use bus::client::Bus;
use hdrhistogram::Histogram;
use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// A minimal synchronous Modbus TCP client (the same for both servers).
struct Client {
    s: TcpStream,
    txid: u16,
}

impl Client {
    fn connect(addr: SocketAddr) -> Result<Self> {
        let s = TcpStream::connect(addr)?;
        s.set_nodelay(true)?;
        s.set_read_timeout(Some(Duration::from_secs(5)))?;
        Ok(Self { s, txid: 0 })
    }

    fn call(&mut self, pdu: &[u8]) -> Result<Vec<u8>> {
        self.txid = self.txid.wrapping_add(1);
        let mut f = Vec::with_capacity(7 + pdu.len());
        f.extend(self.txid.to_be_bytes());
        f.extend([0, 0]);
        f.extend((pdu.len() as u16 + 1).to_be_bytes());
        f.push(1);
        f.extend(pdu);
        self.s.write_all(&f)?;
        let mut h = [0u8; 7];
        self.s.read_exact(&mut h)?;
        let mut body = vec![0u8; usize::from(u16::from_be_bytes([h[4], h[5]])).saturating_sub(1)];
        self.s.read_exact(&mut body)?;
        anyhow::ensure!(body.first().is_some_and(|fc| fc & 0x80 == 0), "exception {body:?}");
        Ok(body)
    }

    fn read_input(&mut self, address: u16, count: u16) -> Result<Vec<u8>> {
        let mut p = vec![0x04];
        p.extend(address.to_be_bytes());
        p.extend(count.to_be_bytes());
        self.call(&p)
    }

    fn write(&mut self, fc: u8, address: u16, value: u16) -> Result<()> {
        let mut p = vec![fc];
        p.extend(address.to_be_bytes());
        p.extend(value.to_be_bytes());
        self.call(&p).map(|_| ())
    }
}

fn addr_of(name: &str) -> Result<u16> {
    gateway::modbus::map::by_name(name).map(|e| e.address).with_context(|| format!("{name} not in the map"))
}

struct Procs {
    /// Taken by a measurement that waits for the node's report.
    node: Option<Child>,
    gateway: Child,
    addr: SocketAddr,
    instance: String,
}

impl Drop for Procs {
    fn drop(&mut self) {
        for c in std::iter::once(&mut self.gateway).chain(self.node.as_mut()) {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

fn start(config: &std::path::Path, tag: &str, seconds: u64, node_args: &[&str]) -> Result<Procs> {
    let instance = format!("bench-gw-{tag}-{}", std::process::id());
    let node = super::node::spawn_node(config, &instance, seconds, node_args)?;
    let mut gateway = Command::new(std::env::current_exe()?)
        .args(["gateway", "modbus", "--instance", &instance, "--listen", "127.0.0.1:0"])
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .context("cannot start the gateway")?;
    let mut line = String::new();
    let mut out = gateway.stdout.take().context("gateway stdout")?;
    let mut b = [0u8; 1];
    while !line.ends_with('\n') && out.read(&mut b)? == 1 {
        line.push(b[0] as char);
    }
    let Some(addr) = line.split_whitespace().find_map(|w| w.parse().ok()) else {
        bail!("the gateway did not say where it listens: {line}");
    };
    Ok(Procs { node: Some(node), gateway, addr, instance })
}

fn round_trips(addr: SocketAddr, n: usize) -> Result<Histogram<u64>> {
    let mut c = Client::connect(addr)?;
    let mut h = Histogram::<u64>::new_with_bounds(1, 10_000_000_000, 3).expect("bounds");
    for _ in 0..n / 10 {
        c.read_input(0, 32)?;
    }
    for _ in 0..n {
        let t = Instant::now();
        c.read_input(0, 32)?;
        h.record(t.elapsed().as_nanos().max(1) as u64).expect("in bounds");
    }
    Ok(h)
}

/// Coil write → the first status whose feedback shows it, in ticks (the node ticks every 1 ms).
fn coil_to_feedback(p: &Procs, n: usize) -> Result<Histogram<u64>> {
    let bus = Bus::open(&p.instance)?;
    let status = bus.status(64)?;
    let mut c = Client::connect(p.addr)?;
    let (hb, cv) = (addr_of("heartbeat")?, addr_of("control_voltage2")?);
    let mut h = Histogram::<u64>::new_with_bounds(1, 1_000_000, 3).expect("bounds");
    let mut beat = 0u16;
    for i in 0..n {
        let on = i % 2 == 0;
        beat = beat.wrapping_add(1);
        c.write(0x06, hb, beat)?;
        let before = status.latest()?.map_or(0, |s| s.tick);
        c.write(0x05, cv, if on { 0xFF00 } else { 0 })?;
        let t0 = Instant::now();
        loop {
            if let Some(s) = status.try_recv()?
                && s.drives[2].control_voltage == u8::from(on)
            {
                h.record(s.tick.saturating_sub(before).max(1)).expect("in bounds");
                break;
            }
            anyhow::ensure!(
                t0.elapsed() < Duration::from_secs(2),
                "the control voltage never followed the coil"
            );
            std::thread::sleep(Duration::from_micros(50));
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    Ok(h)
}

/// The node's lateness p99 (µs) over a run with `clients` polling every 10 ms.
fn lateness_with_clients(config: &std::path::Path, seconds: u64, clients: usize) -> Result<f64> {
    let p = start(config, &format!("poll{clients}"), seconds, &[])?;
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let threads: Vec<_> = (0..clients)
        .map(|_| {
            let (addr, stop) = (p.addr, stop.clone());
            std::thread::spawn(move || -> Result<u64> {
                let mut c = Client::connect(addr)?;
                let mut n = 0;
                while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                    c.read_input(0, 96)?;
                    n += 1;
                    std::thread::sleep(Duration::from_millis(10));
                }
                Ok(n)
            })
        })
        .collect();
    let mut p = p;
    let out = p.node.take().context("the node")?.wait_with_output()?;
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    // Every client must have polled through the run, or the figure is not of `clients` clients.
    let least = seconds * 100 / 2;
    for t in threads {
        let polls = t.join().map_err(|_| anyhow::anyhow!("a polling client panicked"))??;
        anyhow::ensure!(
            polls >= least,
            "a polling client read only {polls} times (at least {least} expected)"
        );
    }
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap_or_default();
    Ok(v["lateness"]["p99_ns"].as_f64().unwrap_or(f64::NAN) / 1e3)
}

pub fn compare(config: &std::path::Path, seconds: u64) -> Result<serde_json::Value> {
    let n = 5000;
    let bare = round_trips(gateway::modbus::bare::spawn()?, n)?;
    let p = start(config, "rt", 600, &["--control", "remote"])?;
    let ours = round_trips(p.addr, n)?;
    let coil = coil_to_feedback(&p, 200)?;
    drop(p);
    let quiet = lateness_with_clients(config, seconds, 0)?;
    let busy = lateness_with_clients(config, seconds, 32)?;
    let r = |a: &Histogram<u64>, b: &Histogram<u64>, q: f64| {
        a.value_at_quantile(q) as f64 / b.value_at_quantile(q) as f64
    };
    Ok(serde_json::json!({
        "read_round_trip_us": {"gateway": quantiles_us(&ours), "bare_tokio_modbus": quantiles_us(&bare),
            "p50_ratio": r(&ours, &bare, 0.5), "p99_ratio": r(&ours, &bare, 0.99), "registers": 32},
        "coil_to_feedback_ticks": {"p50": coil.value_at_quantile(0.5), "p99": coil.value_at_quantile(0.99),
            "max": coil.max(), "samples": coil.len()},
        "node_lateness_p99_us": {"no_clients": quiet, "clients_32_every_10ms": busy, "ratio": busy / quiet},
    }))
}
