//! The bus side of the live view, on its own std thread (iceoryx2 is not async): it takes every
//! payload the node publishes, keeps one tick in `decimate` of the per-tick channels, encodes
//! them as JSON and logs them to the foxglove channels, and tells the clients the sim time.
//!
//! Nothing here can hold up the node: the subscriptions overflow (the oldest payload is
//! overwritten) if this thread falls behind, and logging to a channel only queues the message
//! for each subscribed client (dropping that client's oldest when its queue is full).

use crate::error::GatewayError;
use bus::channels as ch;
use bus::client::{Bus, Subscription, TickListener};
use bus::wire::{Alarm, Event, Sample, Status, Truth};
use foxglove::{Context, PartialMetadata, RawChannel, Schema, WebSocketServerHandle};
use std::collections::HashMap;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering::Relaxed};
use std::time::Duration;

/// Unread payloads a subscription holds: a second of ticks, for a thread that was not scheduled.
const BUFFER: usize = 1024;
/// Longest wait for a tick before the stop flag is looked at again.
const TICK_WAIT: Duration = Duration::from_millis(20);
/// Sim time per tick until the first status says it (the node's default period), ns.
const DEFAULT_TICK_NS: u64 = 1_000_000;

/// The five channels, in the vocabulary shared with the MCAP export ([`bus::channels`]).
pub struct Channels {
    samples: Arc<RawChannel>,
    truth: Arc<RawChannel>,
    status: Arc<RawChannel>,
    events: Arc<RawChannel>,
    alarms: Arc<RawChannel>,
}

impl Channels {
    pub fn new(ctx: &Arc<Context>) -> Result<Self, GatewayError> {
        let make = |topic: &str| {
            let info = ch::channel(topic).expect("one of bus::channels::ALL");
            let schema = ch::schema(topic).expect("every channel has a schema");
            ctx.channel_builder(topic)
                .message_encoding(ch::MESSAGE_ENCODING)
                .schema(Schema::new(info.schema_name, ch::SCHEMA_ENCODING, schema))
                .build_raw()
                .map_err(|e| GatewayError::Usage(format!("channel {topic}: {e}")))
        };
        Ok(Self {
            samples: make(ch::SAMPLES)?,
            truth: make(ch::TRUTH)?,
            status: make(ch::STATUS)?,
            events: make(ch::EVENTS)?,
            alarms: make(ch::ALARMS)?,
        })
    }
}

/// The subscriptions and what the thread needs to run.
struct Feed {
    /// Kept open for as long as the ports.
    _bus: Bus,
    ticks: TickListener,
    samples: Subscription<Sample>,
    truth: Subscription<Truth>,
    status: Subscription<Status>,
    events: Subscription<Event>,
    alarms: Subscription<Alarm>,
    channels: Channels,
    decimate: u64,
    tick_ns: u64,
}

impl Feed {
    /// Opens `instance` ([`bus::BusError::NoNode`] when no node serves it) and subscribes.
    fn open(instance: &str, decimate: u64, channels: Channels) -> Result<Self, GatewayError> {
        let bus = Bus::open(instance)?;
        Ok(Self {
            ticks: bus.ticks()?,
            samples: bus.samples(BUFFER)?,
            truth: bus.truth(BUFFER)?,
            status: bus.status(BUFFER)?,
            events: bus.events(BUFFER)?,
            alarms: bus.alarms(BUFFER)?,
            _bus: bus,
            channels,
            decimate,
            tick_ns: DEFAULT_TICK_NS,
        })
    }

    /// Runs the feed until `stop` is set or iceoryx2 sees SIGINT/SIGTERM (then it sets
    /// `stop`): logs every tick to the channels and the sim time to `server`.
    fn run(&mut self, server: &WebSocketServerHandle, stop: &AtomicBool) {
        while !stop.load(Relaxed) && !iceoryx2_bb_posix::signal::SignalHandler::termination_requested() {
            let pumped =
                self.ticks.wait(TICK_WAIT).map_err(GatewayError::from).and_then(|_| self.pump(server));
            if let Err(e) = pumped {
                tracing::error!("the live view's bus thread stops: {e}");
                break;
            }
        }
        stop.store(true, Relaxed);
    }

    /// Logs everything waiting, and broadcasts the newest sim time seen.
    fn pump(&mut self, server: &WebSocketServerHandle) -> Result<(), GatewayError> {
        let mut newest_ns = None;
        while let Some(s) = self.samples.try_recv()? {
            newest_ns = Some(s.sim_time_ns);
            if s.tick % self.decimate == 0 {
                log(&self.channels.samples, s.sim_time_ns, || ch::sample_json(&s));
            }
        }
        while let Some(t) = self.truth.try_recv()? {
            if t.tick % self.decimate == 0 {
                log(&self.channels.truth, t.sim_time_ns, || ch::truth_json(&t));
            }
        }
        while let Some(s) = self.status.try_recv()? {
            if s.tick_ns > 0 {
                self.tick_ns = s.tick_ns;
            }
            if s.tick % self.decimate == 0 {
                log(&self.channels.status, s.sim_time_ns, || ch::status_json(&s));
            }
        }
        while let Some(e) = self.events.try_recv()? {
            let at = ch::log_time_ns(e.tick, self.tick_ns);
            log(&self.channels.events, at, || ch::event_json(&e));
        }
        while let Some(a) = self.alarms.try_recv()? {
            let at = ch::log_time_ns(a.tick, self.tick_ns);
            log(&self.channels.alarms, at, || ch::alarm_json(&a));
        }
        if let Some(ns) = newest_ns {
            // A control message: a client that stops reading fills its control queue with these
            // and is dropped by the server (besides the kernel's stall timeout).
            server.broadcast_time(ns);
        }
        Ok(())
    }
}

/// What the server tells each client on connection (`serverInfo.metadata`).
pub fn server_info(instance: &str, decimate: u64) -> HashMap<String, String> {
    HashMap::from([
        ("instance".to_owned(), instance.to_owned()),
        ("decimate".to_owned(), decimate.to_string()),
        ("version".to_owned(), env!("CARGO_PKG_VERSION").to_owned()),
    ])
}

/// Where the started feed waits for the server (iceoryx2's ports stay on their thread).
pub type ServerSlot = crossbeam_channel::Sender<Arc<WebSocketServerHandle>>;

/// Opens `instance` on a new thread and subscribes; returns once the bus is open (or with the
/// error that kept it from opening: no node is exit 3, before anything listens). The feed then
/// waits for the server on the returned slot and runs until `stop`; dropping the slot ends it.
pub fn start(
    instance: &str,
    decimate: u64,
    channels: Channels,
    stop: Arc<AtomicBool>,
) -> Result<(std::thread::JoinHandle<()>, ServerSlot), GatewayError> {
    let (ready_tx, ready_rx) = crossbeam_channel::bounded::<Result<(), GatewayError>>(1);
    let (server_tx, server_rx) = crossbeam_channel::bounded::<Arc<WebSocketServerHandle>>(1);
    let instance = instance.to_owned();
    let handle = std::thread::Builder::new()
        .name("foxglove-bus".into())
        .spawn(move || match Feed::open(&instance, decimate, channels) {
            Ok(mut feed) => {
                let _ = ready_tx.send(Ok(()));
                if let Ok(server) = server_rx.recv() {
                    feed.run(&server, &stop);
                }
            }
            Err(e) => {
                let _ = ready_tx.send(Err(e));
            }
        })
        .map_err(|e| GatewayError::Io { what: "cannot start the bus thread".into(), source: e })?;
    match ready_rx.recv() {
        Ok(Ok(())) => Ok((handle, server_tx)),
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

/// Encodes with `json` and logs at sim time `at_ns`, only when some client subscribed.
fn log(channel: &RawChannel, at_ns: u64, json: impl FnOnce() -> serde_json::Value) {
    if channel.has_sinks() {
        channel.log_with_meta(&ch::to_bytes(&json()), PartialMetadata { log_time: Some(at_ns) });
    }
}
