//! The OPC UA gateway: `scraper-sim gateway opcua --instance NAME`. An async-opcua server whose
//! one node manager ([`manager::Conveyor`]) serves `Objects/ScraperConveyor` in namespace
//! `urn:scraper-sim:<instance>`, in front of the bus thread of [`crate::link`]; remote control
//! shares [`crate::authority`] with the Modbus gateway. See docs/gateways.md.
//!
//! - [`nodes`]: the variables (browse names, units, ranges, readers);
//! - [`space`]: the address space built from them, and the methods;
//! - [`manager`]: reads, monitored items, writes and method calls, on the state of [`ctx`];
//! - [`methods`], [`writes`]: what a method call or a write asks of the node;
//! - [`config`], [`users`]: listen address, security rules, endpoints and the users file.

pub mod config;
pub mod ctx;
pub mod manager;
pub mod methods;
pub mod nodes;
mod nodes_table;
pub mod space;
pub mod users;
pub mod writes;

use crate::authority::{Authority, RELEASE_AFTER_NS};
use crate::error::GatewayError;
use crate::link::{self, Identity, Shared};
use config::Security;
use ctx::Ctx;
use manager::Builder;
use opcua::server::ServerBuilder;
use opcua::server::node_manager::memory::InMemoryNodeManagerBuilder;
use std::net::SocketAddr;
use std::sync::atomic::Ordering::Relaxed;
use std::sync::{Arc, Mutex};
use std::time::Duration;
use writes::Control;

/// Browse name (and node id) of the conveyor object under Objects.
pub const ROOT: &str = "ScraperConveyor";

/// How the gateway runs.
#[derive(Debug, Clone)]
pub struct Options {
    pub instance: String,
    pub listen: SocketAddr,
    pub security: Security,
    pub allow_faults: bool,
    pub max_sessions: usize,
    /// Subscriptions one session may hold.
    pub max_subscriptions: usize,
    /// The node's watchdog time (for the `feeding` counter), ns.
    pub watchdog_ns: u64,
}

impl Options {
    pub fn new(instance: &str) -> Self {
        Self {
            instance: instance.to_owned(),
            listen: SocketAddr::from(([127, 0, 0, 1], 4840)),
            security: Security {
                users: None,
                certificate: None,
                pki_dir: std::env::temp_dir().join("scraper-sim-opcua-pki"),
            },
            allow_faults: false,
            max_sessions: 16,
            max_subscriptions: 10,
            watchdog_ns: 100_000_000,
        }
    }

    /// The namespace of the instance's nodes.
    pub fn namespace_uri(&self) -> String {
        format!("urn:scraper-sim:{}", self.instance)
    }
}

/// A connection that has not said a valid hello by then is closed (garbage, half-open), s.
const HELLO_TIMEOUT_S: u32 = 2;
/// How often subscriptions are looked at for a publish: below the 10 ms fastest interval.
const SUBSCRIPTION_POLL_MS: u64 = 2;

fn server_builder(opts: &Options, port: u16, ctx: Arc<Ctx>) -> ServerBuilder {
    let mut b = ServerBuilder::new()
        .application_name(format!("scraper-sim {}", opts.instance))
        .application_uri(format!("urn:scraper-sim:gateway:{}", opts.instance))
        .product_uri("urn:scraper-sim")
        .host(config::advertised_host(opts.listen))
        .port(port)
        .discovery_urls(vec!["/".to_owned()])
        .hello_timeout(HELLO_TIMEOUT_S)
        .max_sessions(opts.max_sessions)
        .subscription_poll_interval_ms(SUBSCRIPTION_POLL_MS)
        .diagnostics_enabled(true)
        .with_node_manager(InMemoryNodeManagerBuilder::new(Builder {
            ctx,
            namespace_uri: opts.namespace_uri(),
            allow_faults: opts.allow_faults,
        }));
    let limits = b.limits_mut();
    limits.subscriptions.max_subscriptions_per_session = opts.max_subscriptions;
    limits.subscriptions.min_sampling_interval_ms = space::MIN_SAMPLING_MS;
    limits.subscriptions.min_publishing_interval_ms = space::MIN_SAMPLING_MS;
    opts.security.apply(b, opts.listen)
}

/// Copies the server's session counts into the gateway's published counters: sessions now
/// (`clients`), since start (`connections`) and refused (`dropped`).
fn count_sessions(handle: &opcua::server::ServerHandle, shared: &Shared) {
    use opcua::types::{VariableId as V, Variant};
    let get = |id| match handle.info().diagnostics.get(id).and_then(|v| v.value) {
        Some(Variant::UInt32(x)) => x,
        _ => 0,
    };
    let c = &shared.counters;
    c.clients.store(get(V::Server_ServerDiagnostics_ServerDiagnosticsSummary_CurrentSessionCount), Relaxed);
    c.connections.store(
        get(V::Server_ServerDiagnostics_ServerDiagnosticsSummary_CumulatedSessionCount).into(),
        Relaxed,
    );
    let refused = get(V::Server_ServerDiagnostics_ServerDiagnosticsSummary_RejectedSessionCount)
        + get(V::Server_ServerDiagnostics_ServerDiagnosticsSummary_SecurityRejectedSessionCount);
    c.dropped.store(refused.into(), Relaxed);
}

/// Runs until SIGINT/SIGTERM. `on_listening` is called with the bound address (port 0 picks a
/// free one) before the first connection is accepted.
pub fn run(opts: &Options, on_listening: impl FnOnce(SocketAddr)) -> Result<(), GatewayError> {
    if opts.max_sessions == 0 || opts.max_subscriptions == 0 {
        return Err(GatewayError::Usage("--max-sessions and --max-subscriptions must be at least 1".into()));
    }
    opts.security.check(opts.listen)?;
    let _ = iceoryx2_bb_posix::signal::SignalHandler::termination_requested();
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .map_err(|e| GatewayError::Io { what: "cannot start the tokio runtime".into(), source: e })?;
    let (std_listener, addr) = crate::listen(opts.listen)?;

    let shared = Arc::new(Shared::new());
    let (tx, rx) = link::channel();
    let id = Identity {
        protocol: bus::wire::GATEWAY_OPCUA,
        port: addr.port(),
        max_clients: u32::try_from(opts.max_sessions).unwrap_or(u32::MAX),
    };
    let bus_thread = link::start(&opts.instance, Arc::clone(&shared), rx, id)?;
    let ctx = Arc::new(Ctx {
        shared: Arc::clone(&shared),
        control: Mutex::new(Control::new(Authority::new(RELEASE_AFTER_NS))),
        tx,
        watchdog_ns: opts.watchdog_ns,
        owner_session: Mutex::new(None),
    });
    let result = rt.block_on(async {
        let (server, handle) = server_builder(opts, addr.port(), Arc::clone(&ctx))
            .build()
            .map_err(|e| GatewayError::Usage(format!("the OPC UA server: {e}")))?;
        let listener = tokio::net::TcpListener::from_std(std_listener)
            .map_err(|e| GatewayError::Io { what: "listener".into(), source: e })?;
        let house = Arc::clone(&ctx);
        let stop = handle.clone();
        tokio::spawn(async move {
            loop {
                tokio::time::sleep(Duration::from_millis(20)).await;
                house.refresh_owner();
                count_sessions(&stop, &house.shared);
                if house.shared.stop.load(Relaxed)
                    || iceoryx2_bb_posix::signal::SignalHandler::termination_requested()
                {
                    stop.cancel();
                    return;
                }
            }
        });
        on_listening(addr);
        server.run_with(listener).await.map_err(|e| GatewayError::Io {
            what: "the OPC UA server stopped".into(),
            source: std::io::Error::other(e),
        })
    });
    shared.stop.store(true, Relaxed);
    drop(ctx);
    rt.shutdown_timeout(Duration::from_secs(1));
    let _ = bus_thread.join();
    result
}
