//! The live view: `scraper-sim gateway foxglove --instance NAME`. The `foxglove` crate's
//! WebSocket server (the Foxglove WebSocket protocol, subprotocol `foxglove.sdk.v1`, that
//! Foxglove and Lichtblick open) streams the node's samples, truth, status, events and alarms as JSON, on the topics and with
//! the JSON Schemas of [`bus::channels`] (the same as the MCAP export). Read-only: nothing a
//! client sends reaches the node. See docs/gateways.md.
//!
//! - [`feed`]: the bus thread: every payload of the node, decimated, logged to the channels;
//! - [`stall`]: a client that stops reading is dropped by the kernel after `--stall-timeout`.

pub mod feed;
pub mod stall;

use crate::error::GatewayError;
use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering::Relaxed};
use std::time::Duration;

/// The default listen address (Foxglove's own default port).
pub const DEFAULT_LISTEN: &str = "127.0.0.1:8765";

/// Parses `HOST:PORT` or `ws://HOST:PORT` (host an IP address or `localhost`; port 0 picks a
/// free one).
pub fn parse_listen(text: &str) -> Result<SocketAddr, GatewayError> {
    let bad = |why: &str| GatewayError::Usage(format!("--listen {text}: {why} (e.g. {DEFAULT_LISTEN})"));
    let rest = text.strip_prefix("ws://").unwrap_or(text);
    let rest = rest.strip_suffix('/').unwrap_or(rest);
    let (host, port) = rest.rsplit_once(':').ok_or_else(|| bad("needs a port"))?;
    let port: u16 = port.parse().map_err(|_| bad("the port is not a number from 0 to 65535"))?;
    let host = host.trim_start_matches('[').trim_end_matches(']');
    let ip = if host == "localhost" {
        std::net::Ipv4Addr::LOCALHOST.into()
    } else {
        host.parse().map_err(|_| bad("the host must be an IP address or localhost"))?
    };
    Ok(SocketAddr::new(ip, port))
}

/// How the gateway runs.
#[derive(Debug, Clone)]
pub struct Options {
    pub instance: String,
    pub listen: SocketAddr,
    /// Serve on an address other than loopback (anyone who reaches it may watch).
    pub allow_remote: bool,
    /// Forward one tick in `decimate` of samples, truth and status (1 = every tick); events and
    /// alarms are never decimated.
    pub decimate: u64,
    /// Messages queued per client before the oldest are dropped (and, for the protocol's
    /// control messages, before the client is dropped).
    pub backlog: usize,
    /// A client that has read nothing for this long, with data waiting for it, is dropped.
    pub stall_timeout: Duration,
}

impl Options {
    pub fn new(instance: &str) -> Self {
        Self {
            instance: instance.to_owned(),
            listen: DEFAULT_LISTEN.parse().expect("a valid address"),
            allow_remote: false,
            decimate: 1,
            backlog: 1024,
            stall_timeout: Duration::from_secs(5),
        }
    }

    /// Refuses what cannot run: a zero decimation or backlog, a non-loopback address without
    /// `allow_remote`, a stall timeout the kernel cannot hold (ms in a u32).
    pub fn check(&self) -> Result<(), GatewayError> {
        let usage = |s: String| Err(GatewayError::Usage(s));
        if self.decimate == 0 {
            return usage("--decimate must be at least 1".into());
        }
        if self.backlog == 0 {
            return usage("--backlog must be at least 1".into());
        }
        let ms = self.stall_timeout.as_millis();
        if ms == 0 || ms > u128::from(u32::MAX) {
            return usage("--stall-timeout must be from 1 ms to 49 days".into());
        }
        if !self.listen.ip().is_loopback() && !self.allow_remote {
            return usage(format!(
                "--listen {} is not loopback: add --allow-remote to let other hosts watch",
                self.listen
            ));
        }
        Ok(())
    }
}

/// The host as the server's `host:port` wants it (IPv6 in brackets).
fn host_of(at: SocketAddr) -> String {
    match at {
        SocketAddr::V4(a) => a.ip().to_string(),
        SocketAddr::V6(a) => format!("[{}]", a.ip()),
    }
}

/// Runs until SIGINT/SIGTERM. `on_listening` is called with the bound address (port 0 picks a
/// free one) once clients can connect.
pub fn run(opts: &Options, on_listening: impl FnOnce(SocketAddr)) -> Result<(), GatewayError> {
    opts.check()?;
    let _ = iceoryx2_bb_posix::signal::SignalHandler::termination_requested();
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .enable_all()
        .build()
        .map_err(|e| GatewayError::Io { what: "cannot start the tokio runtime".into(), source: e })?;
    // A context of our own: the channels go to this server only.
    let ctx = foxglove::Context::new();
    let channels = feed::Channels::new(&ctx)?;
    let stop = Arc::new(AtomicBool::new(false));
    // The bus first: no node, no server (exit 3 before anything listens).
    let (bus_thread, server_slot) = feed::start(&opts.instance, opts.decimate, channels, Arc::clone(&stop))?;
    let server = ctx
        .websocket_server()
        .name(format!("scraper-sim {}", opts.instance))
        .bind(host_of(opts.listen), opts.listen.port())
        .capabilities([foxglove::websocket::Capability::Time])
        .server_info(feed::server_info(&opts.instance, opts.decimate))
        .message_backlog_size(opts.backlog)
        .tokio_runtime(rt.handle());
    let handle = rt.block_on(server.start()).map_err(|e| GatewayError::Io {
        what: format!("cannot listen on {}", opts.listen),
        source: std::io::Error::other(e),
    })?;
    let addr = SocketAddr::new(opts.listen.ip(), handle.port());
    stall::drop_stalled_after(addr.port(), opts.stall_timeout)
        .map_err(|e| GatewayError::Io { what: "cannot set the stall timeout".into(), source: e })?;
    let handle = Arc::new(handle);
    let _ = server_slot.send(Arc::clone(&handle));
    on_listening(addr);
    while !stop.load(Relaxed) && !iceoryx2_bb_posix::signal::SignalHandler::termination_requested() {
        std::thread::sleep(Duration::from_millis(20));
    }
    stop.store(true, Relaxed);
    let _ = bus_thread.join();
    if let Ok(handle) = Arc::try_unwrap(handle) {
        let shutdown = handle.stop();
        let _ = rt.block_on(tokio::time::timeout(Duration::from_secs(1), shutdown.wait()));
    }
    rt.shutdown_timeout(Duration::from_secs(1));
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn listen_addresses_parse_or_name_the_problem() {
        assert_eq!(parse_listen("127.0.0.1:8765").unwrap(), DEFAULT_LISTEN.parse().unwrap());
        assert_eq!(parse_listen("ws://localhost:0/").unwrap(), "127.0.0.1:0".parse().unwrap());
        assert_eq!(parse_listen("[::1]:9").unwrap(), "[::1]:9".parse().unwrap());
        for (bad, why) in
            [("127.0.0.1", "needs a port"), ("h.example:1", "IP address"), ("1.2.3.4:x", "port")]
        {
            let e = parse_listen(bad).unwrap_err().to_string();
            assert!(e.contains(why) && e.contains(bad), "{bad}: {e}");
        }
    }

    #[test]
    fn options_that_cannot_run_are_refused() {
        let ok = Options::new("t");
        ok.check().unwrap();
        let mut o = ok.clone();
        o.listen = "0.0.0.0:0".parse().unwrap();
        assert!(o.check().unwrap_err().to_string().contains("--allow-remote"));
        o.allow_remote = true;
        o.check().unwrap();
        for (o, flag) in [
            (Options { decimate: 0, ..ok.clone() }, "--decimate"),
            (Options { backlog: 0, ..ok.clone() }, "--backlog"),
            (Options { stall_timeout: Duration::ZERO, ..ok.clone() }, "--stall-timeout"),
        ] {
            assert!(o.check().unwrap_err().to_string().contains(flag), "{flag}");
        }
    }
}
