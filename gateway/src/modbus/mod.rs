//! The Modbus TCP gateway: `scraper-sim gateway modbus --instance NAME`. A tokio-modbus server
//! (one [`service::Session`] per connection, behind a [`guard::Guard`]) in front of the bus
//! thread of [`crate::link`]; the register map is [`map`].

pub mod bare;
pub mod fault_target;
pub mod guard;
pub mod map;
mod map_table;
pub mod print;
pub mod registers;
pub mod service;

use crate::authority::{Authority, RELEASE_AFTER_NS};
use crate::error::GatewayError;
use crate::link::{self, Identity, Shared};
use guard::{Guard, Limits};
use registers::Core;
use service::{Ctx, Session};
use std::net::SocketAddr;
use std::sync::atomic::Ordering::Relaxed;
use std::sync::{Arc, Mutex};
use std::time::Duration;
use tokio::net::TcpListener;

/// How the gateway runs.
#[derive(Debug, Clone)]
pub struct Options {
    pub instance: String,
    pub listen: SocketAddr,
    pub unit_id: u8,
    pub allow_faults: bool,
    pub max_clients: u32,
    /// The node's watchdog time (for `watchdog_left_ms`), ns.
    pub watchdog_ns: u64,
    pub limits: Limits,
}

impl Options {
    pub fn new(instance: &str) -> Self {
        Self {
            instance: instance.to_owned(),
            listen: SocketAddr::from(([127, 0, 0, 1], 5020)),
            unit_id: 1,
            allow_faults: false,
            max_clients: 32,
            watchdog_ns: 100_000_000,
            limits: Limits { idle_timeout: Duration::from_secs(60), frame_timeout: Duration::from_secs(2) },
        }
    }
}

/// Runs until SIGINT/SIGTERM. `on_listening` is called with the bound address (port 0 picks
/// a free one) before the first connection is accepted.
pub fn run(opts: &Options, on_listening: impl FnOnce(SocketAddr)) -> Result<(), GatewayError> {
    if opts.max_clients == 0 {
        return Err(GatewayError::Usage("--max-clients must be at least 1".into()));
    }
    let _ = iceoryx2_bb_posix::signal::SignalHandler::termination_requested();
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .map_err(|e| GatewayError::Io { what: "cannot start the tokio runtime".into(), source: e })?;
    let (std_listener, addr) = crate::listen(opts.listen)?;

    let shared = Arc::new(Shared::new());
    let (tx, rx) = link::channel();
    let id =
        Identity { protocol: bus::wire::GATEWAY_MODBUS, port: addr.port(), max_clients: opts.max_clients };
    let bus_thread = link::start(&opts.instance, Arc::clone(&shared), rx, id)?;
    let ctx = Arc::new(Ctx {
        shared: Arc::clone(&shared),
        core: Mutex::new(Core::new(Authority::new(RELEASE_AFTER_NS), opts.allow_faults)),
        tx,
        unit_id: opts.unit_id,
        watchdog_ns: opts.watchdog_ns,
    });
    on_listening(addr);
    let result = rt.block_on(serve(std_listener, Arc::clone(&ctx), opts.max_clients, opts.limits));
    shared.stop.store(true, Relaxed);
    drop(ctx);
    let _ = bus_thread.join();
    result
}

async fn serve(
    listener: std::net::TcpListener,
    ctx: Arc<Ctx>,
    max_clients: u32,
    limits: Limits,
) -> Result<(), GatewayError> {
    let listener = TcpListener::from_std(listener)
        .map_err(|e| GatewayError::Io { what: "listener".into(), source: e })?;
    let server = tokio_modbus::server::tcp::Server::new(listener);
    let next_peer = std::sync::atomic::AtomicU64::new(1);
    let on_connected = |stream: tokio::net::TcpStream, _addr: SocketAddr| {
        let ctx = Arc::clone(&ctx);
        let peer = next_peer.fetch_add(1, Relaxed);
        async move {
            let c = &ctx.shared.counters;
            if c.clients.load(Relaxed) >= max_clients {
                c.dropped.fetch_add(1, Relaxed);
                return Ok(None);
            }
            let _ = stream.set_nodelay(true);
            c.clients.fetch_add(1, Relaxed);
            c.connections.fetch_add(1, Relaxed);
            let shared = Arc::clone(&ctx.shared);
            let guard = Guard::new(stream, limits, move |_why| {
                shared.counters.dropped.fetch_add(1, Relaxed);
            });
            Ok(Some((Session { ctx, peer }, guard)))
        }
    };
    let stop_ctx = Arc::clone(&ctx);
    let stop = async move {
        loop {
            tokio::time::sleep(Duration::from_millis(20)).await;
            stop_ctx.refresh_owner();
            if stop_ctx.shared.stop.load(Relaxed)
                || iceoryx2_bb_posix::signal::SignalHandler::termination_requested()
            {
                return;
            }
        }
    };
    server
        .serve_until(&on_connected, |_e| {}, stop)
        .await
        .map(|_| ())
        .map_err(|e| GatewayError::Io { what: "the Modbus server stopped".into(), source: e })
}
