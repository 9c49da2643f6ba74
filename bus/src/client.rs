//! The typed client API for controllers, the HMI, recorders and tests: open an instance by name,
//! receive samples, truth, status and events (polling, or waiting on the `tick` event), send
//! controller commands, and send an operator request and wait for its reply.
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
use iceoryx2::port::client::Client;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;
use std::fmt::Debug;
use std::time::{Duration, Instant};

#[path = "client/gateway.rs"]
mod gateway;
pub use gateway::GatewaySender;

/// A connection to one instance's services.
pub struct Bus {
    node: Node<ipc::Service>,
    instance: String,
    config: Config,
}

impl Bus {
    /// Opens `instance`; [`BusError::NoNode`] when no live node serves it.
    pub fn open(instance: &str) -> Result<Self, BusError> {
        let bus = Self::open_unchecked(instance)?;
        bus.require_node()?;
        Ok(bus)
    }

    /// Opens `instance` without checking for a live node (its services may not exist yet).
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
        Ok(Self { node, instance: instance.to_owned(), config })
    }

    pub fn instance(&self) -> &str {
        &self.instance
    }

    /// Whether a live node serves the instance (the process exists; a hung one counts as alive).
    pub fn node_alive(&self) -> bool {
        node_alive(&self.config, &self.instance)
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

    /// A client of the node's operator requests.
    pub fn hmi(&self) -> Result<HmiClient, BusError> {
        let name = services::service_name(&self.instance, Leaf::Hmi)?;
        let service = self
            .node
            .service_builder(&name)
            .request_response::<HmiRequest, HmiReply>()
            .open_with_attributes(&services::wire_attributes())
            .map_err(|e| match e {
                iceoryx2::service::builder::request_response::RequestResponseOpenError::DoesNotExist => {
                    BusError::NoNode { instance: self.instance.clone() }
                }
                e => services::open_failure(&self.config, &self.instance, Leaf::Hmi, format!("{e:?}")),
            })?;
        let client = service.client_builder().create().map_err(|e| {
            BusError::iceoryx(format!("cannot create a client of scraper/{}/hmi", self.instance), e)
        })?;
        let seed = u64::from(std::process::id()) << 32;
        Ok(HmiClient {
            client,
            next_id: seed + 1,
            instance: self.instance.clone(),
            config: self.config.clone(),
        })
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

/// Sends operator requests and waits for their replies.
pub struct HmiClient {
    client: Client<ipc::Service, HmiRequest, (), HmiReply, ()>,
    next_id: u64,
    instance: String,
    config: Config,
}

impl HmiClient {
    /// Sends `req` (its `request_id` is assigned here, and its `expires_unix_ns` = now +
    /// `timeout`: the node never applies it once this call has given up) and waits up to
    /// `timeout` for the reply. [`BusError::NoNode`] when no node serves the instance, [`BusError::Timeout`] when one does
    /// but did not answer in time.
    pub fn request(&mut self, mut req: HmiRequest, timeout: Duration) -> Result<HmiReply, BusError> {
        req.request_id = self.next_id;
        self.next_id += 1;
        let timeout_ns = u64::try_from(timeout.as_nanos()).unwrap_or(u64::MAX);
        req.expires_unix_ns = crate::rt::realtime_ns().saturating_add(timeout_ns).max(1);
        let pending =
            self.client.send_copy(req).map_err(|e| BusError::iceoryx("cannot send the request", e))?;
        let deadline = Instant::now() + timeout;
        let mut checked_node = false;
        loop {
            match pending.receive() {
                Ok(Some(r)) if r.payload().request_id == req.request_id => return Ok(*r.payload()),
                Ok(Some(_)) => continue,
                Ok(None) => {}
                Err(e) => return Err(BusError::iceoryx("receiving the reply failed", e)),
            }
            if pending.number_of_server_connections() == 0 && !checked_node {
                checked_node = true;
                if !node_alive(&self.config, &self.instance) {
                    return Err(BusError::NoNode { instance: self.instance.clone() });
                }
            }
            if Instant::now() >= deadline {
                return Err(if node_alive(&self.config, &self.instance) {
                    BusError::Timeout {
                        instance: self.instance.clone(),
                        timeout_ms: timeout.as_millis() as u64,
                    }
                } else {
                    BusError::NoNode { instance: self.instance.clone() }
                });
            }
            std::thread::sleep(Duration::from_micros(200));
        }
    }
}
