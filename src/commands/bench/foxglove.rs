//! `scraper-sim bench --foxglove`: the node's lateness p99 beside the live view, in one run of
//! three node runs of the same length: the gateway with no client, with a client subscribed to
//! the samples at 1 kHz that reads everything, and with one that subscribes and then never reads
//! again (dropped after the gateway's stall timeout, 2 s here).

use anyhow::{Context, Result, bail};
use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

/// What the one client does once subscribed.
#[derive(Clone, Copy, PartialEq)]
enum Client {
    None,
    Reading,
    Stalled,
}

struct Procs {
    node: Option<Child>,
    gateway: Child,
}

impl Drop for Procs {
    fn drop(&mut self) {
        for c in std::iter::once(&mut self.gateway).chain(self.node.as_mut()) {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

fn start(config: &std::path::Path, tag: &str, seconds: u64) -> Result<(Procs, SocketAddr)> {
    let instance = format!("bench-fox-{tag}-{}", std::process::id());
    let node = super::node::spawn_node(config, &instance, seconds, &[])?;
    let mut gateway = Command::new(std::env::current_exe()?)
        .args(["gateway", "foxglove", "--instance", &instance, "--listen", "127.0.0.1:0"])
        .args(["--stall-timeout", "2s"])
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .context("cannot start the gateway")?;
    let mut out = gateway.stdout.take().context("gateway stdout")?;
    let procs = Procs { node: Some(node), gateway };
    let mut line = Vec::new();
    let mut b = [0u8; 1];
    while line.last() != Some(&b'\n') && out.read(&mut b)? == 1 {
        line.push(b[0]);
    }
    let line = String::from_utf8_lossy(&line);
    let addr = line.split_whitespace().find_map(|w| w.strip_prefix("ws://")?.parse().ok());
    let Some(addr) = addr else { bail!("the gateway did not say where it listens: {line}") };
    Ok((procs, addr))
}

/// One server frame (unmasked): opcode and payload.
fn read_frame(s: &mut TcpStream) -> Result<(u8, Vec<u8>)> {
    let mut h = [0u8; 2];
    s.read_exact(&mut h)?;
    let mut n = u64::from(h[1] & 0x7F);
    if n == 126 {
        let mut l = [0u8; 2];
        s.read_exact(&mut l)?;
        n = u64::from(u16::from_be_bytes(l));
    } else if n == 127 {
        let mut l = [0u8; 8];
        s.read_exact(&mut l)?;
        n = u64::from_be_bytes(l);
    }
    let mut payload = vec![0u8; usize::try_from(n)?];
    s.read_exact(&mut payload)?;
    Ok((h[0] & 0x0F, payload))
}

/// Handshake with `foxglove.sdk.v1`, wait for the samples' advertisement, subscribe.
fn subscribe(addr: SocketAddr) -> Result<TcpStream> {
    let mut s = TcpStream::connect(addr)?;
    s.set_read_timeout(Some(Duration::from_secs(30)))?;
    write!(
        s,
        "GET / HTTP/1.1\r\nHost: {addr}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n\
         Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\
         Sec-WebSocket-Protocol: foxglove.sdk.v1\r\n\r\n"
    )?;
    let mut head = Vec::new();
    let mut b = [0u8; 1];
    while !head.ends_with(b"\r\n\r\n") {
        s.read_exact(&mut b)?;
        head.push(b[0]);
    }
    anyhow::ensure!(head.starts_with(b"HTTP/1.1 101"), "handshake refused");
    let channel = loop {
        let (op, payload) = read_frame(&mut s)?;
        if op != 1 {
            continue;
        }
        let m: serde_json::Value = serde_json::from_slice(&payload)?;
        let found = m["channels"].as_array().and_then(|cs| {
            cs.iter().find(|c| c["topic"] == "/scraper/samples").and_then(|c| c["id"].as_u64())
        });
        if let Some(id) = found {
            break id;
        }
    };
    let sub = format!(r#"{{"op":"subscribe","subscriptions":[{{"id":1,"channelId":{channel}}}]}}"#);
    // A masked text frame with a zero mask (RFC 6455 allows any mask; the payload stays as is).
    let mut f = vec![0x81, 0x80 | 126];
    f.extend(u16::try_from(sub.len())?.to_be_bytes());
    f.extend([0, 0, 0, 0]);
    f.extend(sub.as_bytes());
    s.write_all(&f)?;
    Ok(s)
}

/// The node's lateness p99 (µs) over a run with `client`.
fn lateness_with(config: &std::path::Path, seconds: u64, client: Client) -> Result<f64> {
    let tag = match client {
        Client::None => "none",
        Client::Reading => "reading",
        Client::Stalled => "stalled",
    };
    let (mut p, addr) = start(config, tag, seconds)?;
    let stream = if client == Client::None { None } else { Some(subscribe(addr)?) };
    let mut stalled = None;
    let reader = match (client, stream) {
        (Client::Reading, Some(mut s)) => Some(std::thread::spawn(move || {
            let mut buf = vec![0u8; 1 << 16];
            let mut total = 0u64;
            while let Ok(n) = s.read(&mut buf) {
                if n == 0 {
                    break;
                }
                total += n as u64;
            }
            total
        })),
        (_, s) => {
            // Kept open, never read, until the node ends.
            stalled = s;
            None
        }
    };
    let out = p.node.take().context("the node")?.wait_with_output()?;
    drop(p);
    drop(stalled);
    if let Some(r) = reader {
        let bytes = r.join().map_err(|_| anyhow::anyhow!("the reading client panicked"))?;
        anyhow::ensure!(bytes > seconds * 100_000, "the reading client got only {bytes} bytes");
    }
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap_or_default();
    Ok(v["lateness"]["p99_ns"].as_f64().unwrap_or(f64::NAN) / 1e3)
}

pub fn compare(config: &std::path::Path, seconds: u64) -> Result<serde_json::Value> {
    let none = lateness_with(config, seconds, Client::None)?;
    let reading = lateness_with(config, seconds, Client::Reading)?;
    let stalled = lateness_with(config, seconds, Client::Stalled)?;
    Ok(serde_json::json!({
        "node_lateness_p99_us": {
            "no_client": none, "reading_client_1khz": reading, "stalled_client": stalled,
            "reading_ratio": reading / none, "stalled_ratio": stalled / none,
        },
        "seconds": seconds,
    }))
}
