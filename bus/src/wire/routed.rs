//! The operator's requests on publish-subscribe (`scraper/<instance>/hmi_request` and
//! `hmi_reply`), the form that crosses hosts: a link tunnel mirrors publish-subscribe services
//! but not request-response. Each payload is an [`HmiRequest`] or [`HmiReply`] as on `hmi`,
//! with the id of the client that sent it: every client sees every reply and keeps its own.

use super::{HmiReply, HmiRequest};
use iceoryx2::prelude::ZeroCopySend;

/// An operator request addressed by its client (HMI, gateway → node).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("scraper.RoutedHmiRequest.v2")]
pub struct RoutedHmiRequest {
    /// Chosen at random by the client, unique across hosts (never 0); echoed in the reply.
    pub client_id: u64,
    pub request: HmiRequest,
}

/// The node's answer to one [`RoutedHmiRequest`] (node → every client; each keeps its own).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("scraper.RoutedHmiReply.v2")]
pub struct RoutedHmiReply {
    /// The [`RoutedHmiRequest::client_id`] of the request answered.
    pub client_id: u64,
    pub reply: HmiReply,
}
