//! The bus side of a gateway, on its own std thread (iceoryx2 is not async): it subscribes to
//! samples, truth and status and keeps the latest [`Image`] in [`Shared`], publishes control
//! commands and operator requests that the protocol side queues on a channel, and publishes
//! the gateway's counters on `scraper/<instance>/gateway`. The protocol side never touches
//! iceoryx2, and nothing here waits on a socket.

use crate::error::GatewayError;
use crate::image::Image;
use bus::client::Bus;
use bus::rt::monotonic_ns;
use bus::wire::{ControlCommand, DRIVES, FOR_NEXT_TICK, GatewayStatus, HmiReply, HmiRequest};
use crossbeam_channel::{Receiver, RecvTimeoutError, Sender};
use std::sync::atomic::{AtomicBool, AtomicU32, AtomicU64, Ordering::Relaxed};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

/// How long the link waits for the node's reply to an operator request (it answers on its next
/// tick). Well below the node's 100 ms watchdog: the link's one thread sends the heartbeat
/// frames too, and a wait for a lost reply must not starve them.
pub const HMI_TIMEOUT: Duration = Duration::from_millis(50);
/// How often the counters are published.
const STATUS_PERIOD: Duration = Duration::from_millis(100);

/// The outputs of a remote controller, as sent in a [`ControlCommand`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Outputs {
    pub control_voltage: [bool; DRIVES],
    pub contactor: [bool; DRIVES],
}

/// The answer to an operator request: the node's reply, or why there is none.
pub type HmiOutcome = Result<HmiReply, String>;

/// What the protocol side asks of the bus.
#[derive(Debug)]
pub enum Request {
    /// Send these outputs for the next tick, with a new heartbeat.
    Control(Outputs),
    /// Send an operator request; the reply goes back on the oneshot.
    Operator(Box<HmiRequest>, tokio::sync::oneshot::Sender<HmiOutcome>),
}

/// Counters of the protocol side, published on the bus.
#[derive(Debug, Default)]
pub struct Counters {
    pub requests: AtomicU64,
    pub exceptions: AtomicU64,
    pub connections: AtomicU64,
    pub dropped: AtomicU64,
    pub commands: AtomicU64,
    pub owner: AtomicU64,
    pub clients: AtomicU32,
    pub feeding: AtomicBool,
}

/// What the bus thread and the protocol side share. The lock is held only to copy.
#[derive(Debug)]
pub struct Shared {
    image: Mutex<Image>,
    pub counters: Counters,
    /// Monotonic ns (since [`Shared::epoch`]) of the last control command sent.
    pub last_command_ns: AtomicU64,
    pub stop: AtomicBool,
    epoch: Instant,
}

impl Shared {
    pub fn new() -> Self {
        Self {
            image: Mutex::new(Image::default()),
            counters: Counters::default(),
            last_command_ns: AtomicU64::new(0),
            stop: AtomicBool::new(false),
            epoch: Instant::now(),
        }
    }

    /// A copy of the latest image.
    pub fn image(&self) -> Image {
        *lock(&self.image)
    }

    /// Monotonic ns since this was made.
    pub fn now_ns(&self) -> u64 {
        self.epoch.elapsed().as_nanos() as u64
    }
}

impl Default for Shared {
    fn default() -> Self {
        Self::new()
    }
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// Identity of the gateway in its published counters.
#[derive(Debug, Clone, Copy)]
pub struct Identity {
    pub protocol: u8,
    pub port: u16,
    pub max_clients: u32,
}

/// Opens `instance` on a new thread and runs the link until [`Shared::stop`] is set, iceoryx2
/// sees SIGINT/SIGTERM, or every sender of `rx` is gone. Returns once the bus is open (or with
/// the error that kept it from opening).
pub fn start(
    instance: &str,
    shared: Arc<Shared>,
    rx: Receiver<Request>,
    id: Identity,
) -> Result<std::thread::JoinHandle<()>, GatewayError> {
    let (ready_tx, ready_rx) = crossbeam_channel::bounded::<Result<(), GatewayError>>(1);
    let instance = instance.to_owned();
    let handle = std::thread::Builder::new()
        .name("gateway-bus".into())
        .spawn(move || match Ports::open(&instance) {
            Ok(mut ports) => {
                let _ = ready_tx.send(Ok(()));
                ports.run(&shared, &rx, id);
            }
            Err(e) => {
                let _ = ready_tx.send(Err(e));
            }
        })
        .map_err(|e| GatewayError::Io { what: "cannot start the bus thread".into(), source: e })?;
    match ready_rx.recv() {
        Ok(Ok(())) => Ok(handle),
        Ok(Err(e)) => {
            let _ = handle.join();
            Err(e)
        }
        Err(_) => Err(GatewayError::Io {
            what: "the bus thread ended at start".into(),
            source: std::io::Error::other("no report"),
        }),
    }
}

/// How long [`Ports::open`] waits for a node on another host to show it is there.
const NODE_PATIENCE: std::time::Duration = std::time::Duration::from_secs(5);

struct Ports {
    /// Kept open for as long as the ports.
    _bus: Bus,
    samples: bus::client::Subscription<bus::wire::Sample>,
    truth: bus::client::Subscription<bus::wire::Truth>,
    status: bus::client::Subscription<bus::wire::Status>,
    control: bus::client::ControlSender,
    hmi: bus::client::HmiClient,
    gateway: bus::client::GatewaySender,
    heartbeat: u64,
}

impl Ports {
    fn open(instance: &str) -> Result<Self, GatewayError> {
        // A node on another host shows itself by its statuses, which a busy link can hold up
        // for a second (a client starting on that host sets up its bridges): a gateway, which
        // runs for hours, waits a few seconds for them before it says there is no simulator.
        let bus = Bus::open_within(instance, NODE_PATIENCE)?;
        Ok(Self {
            samples: bus.samples(16)?,
            truth: bus.truth(16)?,
            status: bus.status(16)?,
            control: bus.controller()?,
            hmi: bus.hmi()?,
            gateway: bus.gateway_publisher()?,
            _bus: bus,
            heartbeat: 0,
        })
    }

    fn run(&mut self, shared: &Shared, rx: &Receiver<Request>, id: Identity) {
        let _ = iceoryx2_bb_posix::signal::SignalHandler::termination_requested();
        let mut last_status = Instant::now() - STATUS_PERIOD;
        let mut have = [false; 3];
        loop {
            if shared.stop.load(Relaxed) || iceoryx2_bb_posix::signal::SignalHandler::termination_requested()
            {
                shared.stop.store(true, Relaxed);
                break;
            }
            match rx.recv_timeout(Duration::from_micros(250)) {
                Ok(r) => {
                    self.handle(shared, r);
                    while let Ok(r) = rx.try_recv() {
                        self.handle(shared, r);
                    }
                }
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => break,
            }
            let (s, t, st) = (self.samples.latest(), self.truth.latest(), self.status.latest());
            let (s, t, st) = (s.ok().flatten(), t.ok().flatten(), st.ok().flatten());
            if s.is_some() || t.is_some() || st.is_some() {
                let mut im = lock(&shared.image);
                if let Some(s) = &s {
                    im.set_sample(s);
                    have[0] = true;
                }
                if let Some(t) = &t {
                    im.set_truth(t);
                    have[1] = true;
                }
                if let Some(st) = &st {
                    im.set_status(st);
                    have[2] = true;
                }
                im.complete = have.iter().all(|h| *h);
            }
            if last_status.elapsed() >= STATUS_PERIOD {
                last_status = Instant::now();
                let _ = self.gateway.send(self.counters(shared, id));
            }
        }
    }

    fn handle(&mut self, shared: &Shared, r: Request) {
        match r {
            Request::Control(o) => {
                self.heartbeat += 1;
                let c = ControlCommand {
                    for_tick: FOR_NEXT_TICK,
                    heartbeat: self.heartbeat,
                    control_voltage: o.control_voltage.map(u8::from),
                    contactor: o.contactor.map(u8::from),
                    ..Default::default()
                };
                if self.control.send(c).is_ok() {
                    shared.counters.commands.fetch_add(1, Relaxed);
                    shared.last_command_ns.store(shared.now_ns().max(1), Relaxed);
                }
            }
            Request::Operator(req, reply) => {
                let outcome = self.hmi.request(*req, HMI_TIMEOUT).map_err(|e| e.to_string());
                let _ = reply.send(outcome);
            }
        }
    }

    fn counters(&self, shared: &Shared, id: Identity) -> GatewayStatus {
        let c = &shared.counters;
        GatewayStatus {
            wall_time_ns: monotonic_ns(),
            tick: shared.image().tick,
            requests: c.requests.load(Relaxed),
            exceptions: c.exceptions.load(Relaxed),
            connections: c.connections.load(Relaxed),
            dropped: c.dropped.load(Relaxed),
            commands: c.commands.load(Relaxed),
            owner: c.owner.load(Relaxed),
            clients: c.clients.load(Relaxed),
            max_clients: id.max_clients,
            port: id.port,
            protocol: id.protocol,
            feeding: u8::from(c.feeding.load(Relaxed)),
            _pad: 0,
        }
    }
}

/// A sender that never blocks: a full queue means the bus thread is stuck, and the request is
/// dropped rather than the protocol side waiting.
pub fn channel() -> (Sender<Request>, Receiver<Request>) {
    crossbeam_channel::bounded(1024)
}
