//! The operator's requests: [`HmiClient`] on one of two transports. On the node's host the
//! `hmi` request-response service (a client of its own, replies on the request's channel); on
//! a host that has only the node's publish-subscribe services, mirrored by a link tunnel,
//! `hmi_request` / `hmi_reply` (every request carries this client's random id, every client
//! sees every reply and keeps its own). [`HmiTransport::Auto`] picks request-response when
//! `hmi` exists here, else publish-subscribe; [`HMI_TRANSPORT_ENV`] forces one (tests, or a
//! host that should behave as a remote one).

use super::Bus;
use super::presence::{Presence, Seen};
use crate::error::BusError;
use crate::services::{self, Leaf};
use crate::wire::*;
use iceoryx2::port::client::Client;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::builder::request_response::RequestResponseOpenError;
use std::hash::{BuildHasher, Hasher};
use std::time::{Duration, Instant};

/// Environment variable: `auto` (default), `pubsub` or `request-response`.
pub const HMI_TRANSPORT_ENV: &str = "SCRAPER_HMI_TRANSPORT";

/// How a client reaches the node's operator requests, and how it tells the node is there.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum HmiTransport {
    /// Request-response when `hmi` exists on this host, else publish-subscribe.
    #[default]
    Auto,
    /// `hmi_request` / `hmi_reply`, and the node's presence judged by its status alone, as on
    /// a host without the node (a hung node counts as unreachable).
    PubSub,
    /// `hmi`, and the node's presence by the local node list (a hung node counts as alive).
    RequestResponse,
}

impl HmiTransport {
    /// `auto`, `pubsub` or `request-response`.
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "auto" => Some(Self::Auto),
            "pubsub" => Some(Self::PubSub),
            "request-response" => Some(Self::RequestResponse),
            _ => None,
        }
    }

    /// From [`HMI_TRANSPORT_ENV`] (unset or empty: `auto`).
    pub fn from_env() -> Result<Self, BusError> {
        match std::env::var(HMI_TRANSPORT_ENV) {
            Ok(v) if !v.is_empty() => Self::parse(&v).ok_or_else(|| {
                BusError::InvalidSetting(format!(
                    "{HMI_TRANSPORT_ENV}={v}: expected auto, pubsub or request-response"
                ))
            }),
            _ => Ok(Self::Auto),
        }
    }
}

type RrClient = Client<ipc::Service, HmiRequest, (), HmiReply, ()>;

enum Transport {
    RequestResponse(RrClient),
    PubSub {
        requests: Publisher<ipc::Service, RoutedHmiRequest, ()>,
        replies: Subscriber<ipc::Service, RoutedHmiReply, ()>,
        client_id: u64,
        presence: Presence,
    },
}

/// Sends operator requests and waits for their replies.
pub struct HmiClient {
    transport: Transport,
    next_id: u64,
    instance: String,
    config: iceoryx2::config::Config,
}

impl Bus {
    /// A client of the node's operator requests, on the transport [`Bus::hmi_transport`] picks.
    pub fn hmi(&self) -> Result<HmiClient, BusError> {
        let transport = match self.transport {
            HmiTransport::RequestResponse => self.hmi_request_response()?,
            HmiTransport::PubSub => self.hmi_pubsub()?,
            HmiTransport::Auto => match self.hmi_request_response() {
                Err(BusError::NoNode { .. }) => self.hmi_pubsub()?,
                other => other?,
            },
        };
        let seed = u64::from(std::process::id()) << 32;
        Ok(HmiClient {
            transport,
            next_id: seed + 1,
            instance: self.instance.clone(),
            config: self.config.clone(),
        })
    }

    fn hmi_request_response(&self) -> Result<Transport, BusError> {
        let name = services::service_name(&self.instance, Leaf::Hmi)?;
        let service = self
            .node
            .service_builder(&name)
            .request_response::<HmiRequest, HmiReply>()
            .open_with_attributes(&services::wire_attributes())
            .map_err(|e| match e {
                RequestResponseOpenError::DoesNotExist => {
                    BusError::NoNode { instance: self.instance.clone() }
                }
                e => services::open_failure(&self.config, &self.instance, Leaf::Hmi, format!("{e:?}")),
            })?;
        let client = service.client_builder().create().map_err(|e| {
            BusError::iceoryx(format!("cannot create a client of scraper/{}/hmi", self.instance), e)
        })?;
        Ok(Transport::RequestResponse(client))
    }

    fn hmi_pubsub(&self) -> Result<Transport, BusError> {
        let what = |leaf: Leaf| format!("scraper/{}/{}", self.instance, leaf.name());
        let replies = self
            .pubsub::<RoutedHmiReply>(Leaf::HmiReply)?
            .subscriber_builder()
            .buffer_size(crate::services::capacity::HMI_REPLY_BUFFER)
            .create()
            .map_err(|e| BusError::iceoryx(format!("cannot subscribe to {}", what(Leaf::HmiReply)), e))?;
        let requests = self
            .pubsub::<RoutedHmiRequest>(Leaf::HmiRequest)?
            .publisher_builder()
            .max_loaned_samples(2)
            .create()
            .map_err(|e| BusError::iceoryx(format!("cannot publish on {}", what(Leaf::HmiRequest)), e))?;
        let presence = Presence::watch(self, self.patience)?;
        Ok(Transport::PubSub { requests, replies, client_id: random_client_id(), presence })
    }
}

/// A client id that is unique across hosts with overwhelming probability: std's per-process
/// random hash keys over the pid and the calendar time; never 0.
fn random_client_id() -> u64 {
    let mut h = std::collections::hash_map::RandomState::new().build_hasher();
    h.write_u32(std::process::id());
    h.write_u64(crate::rt::realtime_ns());
    h.write_u64(crate::rt::monotonic_ns());
    h.finish().max(1)
}

impl HmiClient {
    /// Sends `req` (its `request_id` is assigned here, and its `expires_unix_ns` = now +
    /// `timeout`: the node never applies it once this call has given up) and waits up to
    /// `timeout` for the reply. [`BusError::NoNode`] when no node serves the instance (or, on
    /// publish-subscribe, it is unreachable), [`BusError::Timeout`] when one does but did not
    /// answer in time.
    pub fn request(&mut self, mut req: HmiRequest, timeout: Duration) -> Result<HmiReply, BusError> {
        req.request_id = self.next_id;
        self.next_id += 1;
        let timeout_ns = u64::try_from(timeout.as_nanos()).unwrap_or(u64::MAX);
        req.expires_unix_ns = crate::rt::realtime_ns().saturating_add(timeout_ns).max(1);
        match &mut self.transport {
            Transport::RequestResponse(client) => {
                request_response(client, req, timeout, &self.config, &self.instance)
            }
            Transport::PubSub { requests, replies, client_id, presence } => {
                let r = RoutedHmiRequest { client_id: *client_id, request: req };
                requests.send_copy(r).map_err(|e| BusError::iceoryx("cannot send the request", e))?;
                routed(replies, *client_id, req.request_id, presence, timeout, &self.instance)
            }
        }
    }

    /// Whether this client goes over publish-subscribe (`hmi_request` / `hmi_reply`).
    pub fn is_pubsub(&self) -> bool {
        matches!(self.transport, Transport::PubSub { .. })
    }
}

/// The wave-1 path: the reply on the request's own channel; the local node list says whether
/// the node is there.
fn request_response(
    client: &RrClient,
    req: HmiRequest,
    timeout: Duration,
    config: &iceoryx2::config::Config,
    instance: &str,
) -> Result<HmiReply, BusError> {
    let pending = client.send_copy(req).map_err(|e| BusError::iceoryx("cannot send the request", e))?;
    let deadline = Instant::now() + timeout;
    let mut checked_node = false;
    let alive = || super::node_alive(config, instance);
    loop {
        match pending.receive() {
            Ok(Some(r)) if r.payload().request_id == req.request_id => return Ok(*r.payload()),
            Ok(Some(_)) => continue,
            Ok(None) => {}
            Err(e) => return Err(BusError::iceoryx("receiving the reply failed", e)),
        }
        if pending.number_of_server_connections() == 0 && !checked_node {
            checked_node = true;
            if !alive() {
                return Err(BusError::NoNode { instance: instance.to_owned() });
            }
        }
        if Instant::now() >= deadline {
            return Err(if alive() {
                BusError::Timeout { instance: instance.to_owned(), timeout_ms: timeout.as_millis() as u64 }
            } else {
                BusError::NoNode { instance: instance.to_owned() }
            });
        }
        std::thread::sleep(Duration::from_micros(200));
    }
}

/// The publish-subscribe path: this client's reply among everyone's on `hmi_reply`; the
/// node's status says whether it is there. Ends by the later of the deadline and the presence
/// verdict (at most one presence window past the start).
fn routed(
    replies: &Subscriber<ipc::Service, RoutedHmiReply, ()>,
    client_id: u64,
    request_id: u64,
    presence: &mut Presence,
    timeout: Duration,
    instance: &str,
) -> Result<HmiReply, BusError> {
    let deadline = Instant::now() + timeout;
    loop {
        loop {
            match replies.receive() {
                Ok(Some(r)) => {
                    let r = *r.payload();
                    if r.client_id == client_id && r.reply.request_id == request_id {
                        return Ok(r.reply);
                    }
                }
                Ok(None) => break,
                Err(e) => return Err(BusError::iceoryx("receiving the reply failed", e)),
            }
        }
        match presence.poll() {
            Seen::Unreachable => return Err(BusError::NoNode { instance: instance.to_owned() }),
            Seen::Alive if Instant::now() >= deadline => {
                return Err(BusError::Timeout {
                    instance: instance.to_owned(),
                    timeout_ms: timeout.as_millis() as u64,
                });
            }
            Seen::Alive | Seen::Unknown => {}
        }
        std::thread::sleep(Duration::from_micros(200));
    }
}
