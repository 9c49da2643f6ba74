//! The typed client API for controllers, the HMI, recorders and tests: open an instance by name,
//! receive samples, truth, status and events (polling, or waiting on the `tick` event), send
//! controller commands, and send an operator request and wait for its reply (over `hmi`, or
//! on a host without the node over `hmi_request` / `hmi_reply`: [`HmiTransport`]). Whether a
//! node is there: [`Bus::node_alive`], by the local node list on the node's host, by its status
//! elsewhere ([`presence`]).
//!
//! ```no_run
//! use bus::client::Bus;
//! use bus::wire::HmiRequest;
//! use std::time::Duration;
//!
//! let bus = Bus::open("default")?;
//! let samples = bus.samples(1024)?;
//! let mut hmi = bus.hmi()?;
//! let reply = hmi.request(HmiRequest::start(), Duration::from_secs(1))?;
//! println!("start takes effect at tick {}", reply.tick);
//! while let Some(s) = samples.try_recv()? {
//!     println!("tick {}: v_n = {} m/s", s.tick, s.v_n_m_s);
//! }
//! # Ok::<(), bus::BusError>(())
//! ```

use crate::error::BusError;
use crate::services::{self, Leaf, capacity, scan_nodes};
use crate::wire::*;
use iceoryx2::config::Config;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;
use std::cell::RefCell;
use std::fmt::Debug;
use std::time::{Duration, Instant};

#[path = "client/gateway.rs"]
mod gateway;
pub use gateway::GatewaySender;
#[path = "client/hmi.rs"]
mod hmi;
pub use hmi::{HMI_TRANSPORT_ENV, HmiClient, HmiTransport};
#[path = "client/alarms.rs"]
mod alarms;
#[path = "client/presence.rs"]
pub mod presence;
pub use alarms::AlarmSender;

/// A connection to one instance's services.
pub struct Bus {
    node: Node<ipc::Service>,
    instance: String,
    config: Config,
    /// How [`Bus::hmi`] reaches the node, and how [`Bus::node_alive`] tells it is there.
    transport: HmiTransport,
    /// The node's status, watched from the first presence check that needs it (a host
    /// without the node).
    presence: RefCell<Option<presence::Presence>>,
    /// How long that first check may wait for the node's statuses (at least
    /// [`presence::FIRST_WINDOW`]).
    patience: Duration,
}

impl Bus {
    /// Opens `instance`; [`BusError::NoNode`] when no live node serves it.
    pub fn open(instance: &str) -> Result<Self, BusError> {
        let bus = Self::open_unchecked(instance)?;
        bus.require_node()?;
        Ok(bus)
    }

    /// [`Bus::open`], where a node on another host (seen by its statuses) may take up to
    /// `patience` to show it is there: what a client that waits that long for an answer anyway
    /// (`scraper-hmi --timeout`) allows a loaded link. On the node's host it changes nothing.
    pub fn open_within(instance: &str, patience: Duration) -> Result<Self, BusError> {
        let mut bus = Self::open_unchecked(instance)?;
        bus.patience = patience;
        bus.require_node()?;
        Ok(bus)
    }

    /// Opens `instance` without checking for a live node (its services may not exist yet).
    /// The transport of [`Bus::hmi`] comes from [`HMI_TRANSPORT_ENV`] (an invalid value is
    /// [`BusError::InvalidSetting`]).
    pub fn open_unchecked(instance: &str) -> Result<Self, BusError> {
        Self::open_unchecked_in(instance, services::config()?)
    }

    /// [`Bus::open`] under an explicit iceoryx2 configuration (see [`services::config_with`]).
    pub fn open_in(instance: &str, config: Config) -> Result<Self, BusError> {
        let bus = Self::open_unchecked_in(instance, config)?;
        bus.require_node()?;
        Ok(bus)
    }

    /// [`Bus::open_unchecked`] under an explicit iceoryx2 configuration.
    pub fn open_unchecked_in(instance: &str, config: Config) -> Result<Self, BusError> {
        services::validate_instance(instance)?;
        // An abandoned empty segment would hang the node's creation (docs/reliability.md).
        crate::stale_shm::remove_abandoned(&config);
        let node = NodeBuilder::new()
            .name(&NodeName::new("scraper-client").expect("a valid node name"))
            .config(&config)
            .create::<ipc::Service>()
            .map_err(|e| BusError::iceoryx("cannot create the iceoryx2 node", e))?;
        let transport = HmiTransport::from_env()?;
        Ok(Self {
            node,
            instance: instance.to_owned(),
            config,
            transport,
            presence: RefCell::new(None),
            patience: presence::FIRST_WINDOW,
        })
    }

    /// The same bus with another transport for [`Bus::hmi`] and its presence rule.
    pub fn with_hmi_transport(mut self, transport: HmiTransport) -> Self {
        self.transport = transport;
        self
    }

    pub fn hmi_transport(&self) -> HmiTransport {
        self.transport
    }

    pub fn instance(&self) -> &str {
        &self.instance
    }

    /// Whether a live node serves the instance. On its host: the process exists (a hung one
    /// counts as alive). On a host without it (no local node, no `hmi` service, but
    /// `hmi_request` mirrored by a link tunnel), or with [`HmiTransport::PubSub`] forced: a new
    /// status has arrived within the presence window ([`presence`]); this waits at most one
    /// window, the first time or once the node has fallen silent.
    pub fn node_alive(&self) -> bool {
        match self.transport {
            HmiTransport::RequestResponse => node_alive(&self.config, &self.instance),
            HmiTransport::PubSub => self.seen_alive(),
            HmiTransport::Auto => {
                node_alive(&self.config, &self.instance)
                    || (!self.exists(Leaf::Hmi) && self.exists(Leaf::HmiRequest) && self.seen_alive())
            }
        }
    }

    fn exists(&self, leaf: Leaf) -> bool {
        services::service_name(&self.instance, leaf)
            .ok()
            .and_then(|name| ipc::Service::does_exist(&name, &self.config, leaf.pattern()).ok())
            .unwrap_or(false)
    }

    /// The node's presence by its status (see [`presence`]).
    fn seen_alive(&self) -> bool {
        let mut slot = self.presence.borrow_mut();
        if slot.is_none() {
            match presence::Presence::watch(self, self.patience) {
                Ok(p) => *slot = Some(p),
                Err(_) => return false,
            }
        }
        slot.as_mut().is_some_and(presence::Presence::wait)
    }

    /// [`BusError::NoNode`] unless a live node serves the instance.
    pub fn require_node(&self) -> Result<(), BusError> {
        if self.node_alive() { Ok(()) } else { Err(BusError::NoNode { instance: self.instance.clone() }) }
    }

    fn pubsub<T: Debug + ZeroCopySend>(
        &self,
        leaf: Leaf,
    ) -> Result<PubSubFactory<ipc::Service, T, ()>, BusError> {
        let name = services::service_name(&self.instance, leaf)?;
        self.node
            .service_builder(&name)
            .publish_subscribe::<T>()
            .open_with_attributes(&services::wire_attributes())
            .map_err(|e| match e {
                iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenError::DoesNotExist => {
                    BusError::NoNode { instance: self.instance.clone() }
                }
                e => services::open_failure(&self.config, &self.instance, leaf, format!("{e:?}")),
            })
    }

    fn subscribe<T: Debug + ZeroCopySend + Copy>(
        &self,
        leaf: Leaf,
        buffer: usize,
        max: usize,
    ) -> Result<Subscription<T>, BusError> {
        let service = self.pubsub::<T>(leaf)?;
        let sub = service.subscriber_builder().buffer_size(buffer.clamp(1, max)).create().map_err(|e| {
            BusError::iceoryx(format!("cannot subscribe to scraper/{}/{}", self.instance, leaf.name()), e)
        })?;
        Ok(Subscription { sub, _service: service })
    }

    /// Samples, one per tick. A subscriber that must see every tick asks for a deep buffer
    /// (hundreds or thousands); the oldest are overwritten when it falls behind.
    pub fn samples(&self, buffer: usize) -> Result<Subscription<Sample>, BusError> {
        self.subscribe(Leaf::Samples, buffer, capacity::SAMPLE_MAX_BUFFER)
    }

    pub fn truth(&self, buffer: usize) -> Result<Subscription<Truth>, BusError> {
        self.subscribe(Leaf::Truth, buffer, capacity::TRUTH_MAX_BUFFER)
    }

    pub fn status(&self, buffer: usize) -> Result<Subscription<Status>, BusError> {
        self.subscribe(Leaf::Status, buffer, capacity::STATUS_MAX_BUFFER)
    }

    pub fn events(&self, buffer: usize) -> Result<Subscription<Event>, BusError> {
        self.subscribe(Leaf::Events, buffer, capacity::EVENT_MAX_BUFFER)
    }

    /// A publisher of controller commands.
    pub fn controller(&self) -> Result<ControlSender, BusError> {
        let service = self.pubsub::<ControlCommand>(Leaf::Control)?;
        let publisher = service.publisher_builder().max_loaned_samples(2).create().map_err(|e| {
            BusError::iceoryx(format!("cannot publish on scraper/{}/control", self.instance), e)
        })?;
        Ok(ControlSender { publisher, _service: service })
    }

    /// A listener of the `tick` event (one notification per published tick).
    pub fn ticks(&self) -> Result<TickListener, BusError> {
        let name = services::service_name(&self.instance, Leaf::Tick)?;
        let service = self
            .node
            .service_builder(&name)
            .event()
            .open_with_attributes(&services::wire_attributes())
            .map_err(|e| match e {
                iceoryx2::service::builder::event::EventOpenError::DoesNotExist => {
                    BusError::NoNode { instance: self.instance.clone() }
                }
                e => services::open_failure(&self.config, &self.instance, Leaf::Tick, format!("{e:?}")),
            })?;
        let listener = service
            .listener_builder()
            .create()
            .map_err(|e| BusError::iceoryx(format!("cannot listen to scraper/{}/tick", self.instance), e))?;
        Ok(TickListener { listener })
    }
}

/// Whether a live node serves `instance` under `config`.
pub fn node_alive(config: &Config, instance: &str) -> bool {
    matches!(scan_nodes(config, instance), Ok((Some(_), _)))
}

/// A subscription to one publish-subscribe service.
pub struct Subscription<T: Debug + ZeroCopySend + Copy + 'static> {
    sub: Subscriber<ipc::Service, T, ()>,
    _service: PubSubFactory<ipc::Service, T, ()>,
}

impl<T: Debug + ZeroCopySend + Copy + 'static> Subscription<T> {
    /// The oldest payload not yet taken, if any.
    pub fn try_recv(&self) -> Result<Option<T>, BusError> {
        match self.sub.receive() {
            Ok(Some(s)) => Ok(Some(*s.payload())),
            Ok(None) => Ok(None),
            Err(e) => Err(BusError::iceoryx("receive failed", e)),
        }
    }

    /// Appends everything waiting to `out`; returns how many.
    pub fn drain_into(&self, out: &mut Vec<T>) -> Result<usize, BusError> {
        let mut n = 0;
        while let Some(v) = self.try_recv()? {
            out.push(v);
            n += 1;
        }
        Ok(n)
    }

    /// The newest payload waiting (older ones are dropped), if any.
    pub fn latest(&self) -> Result<Option<T>, BusError> {
        let mut last = None;
        while let Some(v) = self.try_recv()? {
            last = Some(v);
        }
        Ok(last)
    }

    /// Waits up to `timeout` for a payload, polling every 200 µs.
    pub fn recv_timeout(&self, timeout: Duration) -> Result<Option<T>, BusError> {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(v) = self.try_recv()? {
                return Ok(Some(v));
            }
            if Instant::now() >= deadline {
                return Ok(None);
            }
            std::thread::sleep(Duration::from_micros(200));
        }
    }

    /// The buffer this subscriber got.
    pub fn buffer_size(&self) -> usize {
        self.sub.buffer_size()
    }
}

/// Publishes [`ControlCommand`]s.
pub struct ControlSender {
    publisher: Publisher<ipc::Service, ControlCommand, ()>,
    _service: PubSubFactory<ipc::Service, ControlCommand, ()>,
}

impl ControlSender {
    pub fn send(&self, c: ControlCommand) -> Result<(), BusError> {
        self.publisher
            .send_copy(c)
            .map(|_| ())
            .map_err(|e| BusError::iceoryx("cannot send a control command", e))
    }
}

/// Waits for the node's per-tick notification.
pub struct TickListener {
    listener: Listener<ipc::Service>,
}

impl TickListener {
    /// Waits up to `timeout` for at least one tick; returns how many notifications arrived.
    pub fn wait(&self, timeout: Duration) -> Result<u64, BusError> {
        self.listener
            .timed_wait(|_| {}, timeout)
            .map_err(|e| BusError::iceoryx("waiting for a tick failed", e))
    }

    /// The underlying listener, to attach to a `WaitSet`.
    pub fn listener(&self) -> &Listener<ipc::Service> {
        &self.listener
    }
}
