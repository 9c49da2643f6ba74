//! An operator request being answered, from either path: the `hmi` request-response server (a
//! client on this host), or `hmi_request` publish-subscribe (a client on this host or, through
//! a link tunnel, on another), whose reply goes to `hmi_reply` with the client's id. Both are
//! taken by [`take`] and answered through [`HmiActive::send_copy`], so that operator intake has
//! one path: the same limits, expiry checks, verdicts and events.

use super::ports::NodePorts;
use crate::wire::*;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::prelude::ipc;

/// The node's publisher of `hmi_reply`.
pub type ReplyPublisher = Publisher<ipc::Service, RoutedHmiReply, ()>;

/// An operator request waiting for its reply; `'p`: the ports it came from. Held by value
/// (boxing the large variant would allocate on the loop thread; the queues are preallocated).
#[allow(clippy::large_enum_variant)]
pub enum HmiActive<'p> {
    /// From the `hmi` server: the reply goes back on the request's own channel.
    Served(iceoryx2::active_request::ActiveRequest<ipc::Service, HmiRequest, (), HmiReply, ()>),
    /// From `hmi_request`: the reply is published on `hmi_reply` with `client_id`.
    Routed { client_id: u64, request: HmiRequest, replies: &'p ReplyPublisher },
}

/// The reply could not be sent (the client is gone, or the buffer was full); nothing else to do.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NotSent;

impl HmiActive<'_> {
    /// The request.
    pub fn payload(&self) -> &HmiRequest {
        match self {
            Self::Served(r) => r.payload(),
            Self::Routed { request, .. } => request,
        }
    }

    /// Sends `reply` to the client that asked.
    pub fn send_copy(&self, reply: HmiReply) -> Result<(), NotSent> {
        match self {
            Self::Served(r) => r.send_copy(reply).map_err(|_| NotSent),
            Self::Routed { client_id, replies, .. } => replies
                .send_copy(RoutedHmiReply { client_id: *client_id, reply })
                .map(|_| ())
                .map_err(|_| NotSent),
        }
    }
}

/// The next operator request waiting, the `hmi` server's first, then `hmi_request`'s; `None`
/// when neither has one (a receive error counts as none).
pub fn take(ports: &NodePorts) -> Option<HmiActive<'_>> {
    if let Ok(Some(r)) = ports.hmi.receive() {
        return Some(HmiActive::Served(r));
    }
    match ports.hmi_request.receive() {
        Ok(Some(s)) => {
            let m = *s.payload();
            Some(HmiActive::Routed { client_id: m.client_id, request: m.request, replies: &ports.hmi_reply })
        }
        Ok(None) | Err(_) => None,
    }
}

/// Refuses an operator request at `tick` with reason `code` and the text `why`.
pub fn reply_refused(req: &HmiActive, tick: u64, code: u32, why: &dyn core::fmt::Display) {
    let _ = req.send_copy(crate::convert::reply(req.payload().request_id, tick, Err((code, 0.0, why))));
}
