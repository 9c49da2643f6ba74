//! The node manager of the `urn:scraper-sim:<instance>` namespace: values come from the process
//! image at the moment they are read or sampled (monitored items down to 10 ms), writes go
//! through [`super::writes::Control`], and method calls wait for the node's verdict. Locks are
//! never held across an await.

use super::ctx::{Ctx, bad_value};
use super::methods::{self, Method};
use super::nodes::{Var, vars};
use super::space;
use crate::link::Request as BusRequest;
use opcua::server::CreateMonitoredItem;
use opcua::server::address_space::AddressSpace;
use opcua::server::diagnostics::NamespaceMetadata;
use opcua::server::node_manager::memory::{InMemoryNodeManagerImpl, InMemoryNodeManagerImplBuilder};
use opcua::server::node_manager::{
    MethodCall, MonitoredItemRef, MonitoredItemUpdateRef, ParsedReadValueId, RequestContext, ServerContext,
    SyncSampler, WriteNode,
};
use opcua::sync::RwLock;
use opcua::types::{
    AttributeId, DataValue, DiagnosticInfo, MonitoringMode, NodeId, NumericRange, StatusCode,
    TimestampsToReturn, UAString, Variant,
};
use std::any::Any;
use std::collections::HashMap;
use std::sync::Arc;
use std::sync::atomic::Ordering::Relaxed;
use std::time::Duration;

/// How often the sampler looks at its monitored items: well below the 10 ms fastest interval.
pub const SAMPLER_PERIOD: Duration = Duration::from_millis(2);

/// Builds [`Conveyor`] in the server: registers the namespace and the nodes.
pub struct Builder {
    pub ctx: Arc<Ctx>,
    pub namespace_uri: String,
    pub allow_faults: bool,
}

impl InMemoryNodeManagerImplBuilder for Builder {
    type Impl = Conveyor;

    fn build(self, context: ServerContext, address_space: &mut AddressSpace) -> Conveyor {
        let ns = context.type_tree.write().namespaces_mut().add_namespace(&self.namespace_uri);
        address_space.add_namespace(&self.namespace_uri, ns);
        space::build(address_space, ns, self.allow_faults);
        let reads = vars().iter().map(|v| (space::var_id(ns, v), v)).collect();
        let methods = Method::ALL.into_iter().map(|m| (space::method_id(ns, m), m)).collect();
        Conveyor {
            ctx: self.ctx,
            namespace: NamespaceMetadata {
                namespace_uri: self.namespace_uri,
                namespace_index: ns,
                ..Default::default()
            },
            vars: reads,
            methods,
            samplers: SyncSampler::new(),
        }
    }
}

/// The node manager.
pub struct Conveyor {
    ctx: Arc<Ctx>,
    namespace: NamespaceMetadata,
    vars: HashMap<NodeId, &'static Var>,
    methods: HashMap<NodeId, Method>,
    samplers: SyncSampler,
}

fn diagnostic(text: String) -> DiagnosticInfo {
    DiagnosticInfo { additional_info: Some(UAString::from(text)), ..Default::default() }
}

impl Conveyor {
    fn count(&self, status: StatusCode) {
        let c = &self.ctx.shared.counters;
        c.requests.fetch_add(1, Relaxed);
        if status.is_bad() {
            c.exceptions.fetch_add(1, Relaxed);
        }
    }

    async fn call_one(&self, m: Method, args: &[Variant]) -> Result<u64, (StatusCode, String)> {
        let req = m.request(args)?;
        let (tx, rx) = tokio::sync::oneshot::channel();
        self.ctx.tx.try_send(BusRequest::Operator(Box::new(req), tx)).map_err(|_| {
            (StatusCode::BadResourceUnavailable, "the gateway's bus queue is full".to_owned())
        })?;
        match rx.await {
            Ok(Ok(reply)) => methods::verdict(&reply),
            Ok(Err(e)) => Err((StatusCode::BadTimeout, format!("no verdict from the node: {e}"))),
            Err(_) => Err((StatusCode::BadShutdown, "the gateway is stopping".to_owned())),
        }
    }
}

#[async_trait::async_trait]
impl InMemoryNodeManagerImpl for Conveyor {
    async fn init(&self, _address_space: &mut AddressSpace, context: ServerContext) {
        self.samplers.run(SAMPLER_PERIOD, context.subscriptions.clone());
    }

    fn name(&self) -> &str {
        "scraper-sim"
    }

    fn namespaces(&self) -> Vec<NamespaceMetadata> {
        vec![self.namespace.clone()]
    }

    async fn read_values(
        &self,
        context: &RequestContext,
        address_space: &RwLock<AddressSpace>,
        nodes: &[&ParsedReadValueId],
        max_age: f64,
        timestamps_to_return: TimestampsToReturn,
    ) -> Vec<DataValue> {
        self.ctx.shared.counters.requests.fetch_add(nodes.len() as u64, Relaxed);
        let space = address_space.read();
        nodes
            .iter()
            .map(|n| match self.vars.get(&n.node_id) {
                Some(_) if n.index_range != NumericRange::None => bad_value(StatusCode::BadIndexRangeNoData),
                Some(v) => self.ctx.data_value(v.read),
                None => space.read(context, n, max_age, timestamps_to_return),
            })
            .collect()
    }

    async fn create_value_monitored_items(
        &self,
        context: &RequestContext,
        address_space: &RwLock<AddressSpace>,
        items: &mut [&mut &mut CreateMonitoredItem],
    ) {
        let to_read: Vec<_> = items.iter().map(|r| r.item_to_monitor()).collect();
        let values = self.read_values(context, address_space, &to_read, 0.0, TimestampsToReturn::Both).await;
        for (value, item) in values.into_iter().zip(items.iter_mut()) {
            if value.status() != StatusCode::BadAttributeIdInvalid {
                item.set_initial_value(value);
            }
            item.set_status(StatusCode::Good);
            let id = &item.item_to_monitor().node_id;
            if let Some(v) = self.vars.get(id) {
                let (ctx, read) = (Arc::clone(&self.ctx), v.read);
                self.samplers.add_sampler(
                    id.clone(),
                    AttributeId::Value,
                    move || Some(ctx.data_value(read)),
                    item.monitoring_mode(),
                    item.handle(),
                    Duration::from_secs_f64(item.sampling_interval().max(space::MIN_SAMPLING_MS) / 1000.0),
                );
            }
        }
    }

    async fn modify_monitored_items(&self, _context: &RequestContext, items: &[&MonitoredItemUpdateRef]) {
        for it in items {
            let ms = it.update().revised_sampling_interval.max(space::MIN_SAMPLING_MS);
            self.samplers.update_sampler(
                it.node_id(),
                it.attribute(),
                it.handle(),
                Duration::from_secs_f64(ms / 1000.0),
            );
        }
    }

    async fn set_monitoring_mode(
        &self,
        _context: &RequestContext,
        mode: MonitoringMode,
        items: &[&MonitoredItemRef],
    ) {
        for it in items {
            self.samplers.set_sampler_mode(it.node_id(), it.attribute(), it.handle(), mode);
        }
    }

    async fn delete_monitored_items(&self, _context: &RequestContext, items: &[&MonitoredItemRef]) {
        for it in items {
            self.samplers.remove_sampler(it.node_id(), it.attribute(), it.handle());
        }
    }

    async fn write(
        &self,
        context: &RequestContext,
        _address_space: &RwLock<AddressSpace>,
        nodes_to_write: &mut [&mut WriteNode],
    ) -> Result<(), StatusCode> {
        let peer = u64::from(context.session_id);
        let now = self.ctx.shared.now_ns();
        let mut send = Vec::new();
        {
            let mut control = self.ctx.control();
            for w in nodes_to_write.iter_mut() {
                let target = self.vars.get(&w.value().node_id).and_then(|v| v.write);
                let status = match target {
                    Some(t)
                        if w.value().attribute_id == AttributeId::Value
                            && !w.value().index_range.has_range() =>
                    {
                        let value = w.value().value.value.clone().unwrap_or(Variant::Empty);
                        match control.write(peer, t, &value, now) {
                            Ok(outputs) => {
                                send.extend(outputs);
                                StatusCode::Good
                            }
                            Err(e) => e,
                        }
                    }
                    _ => StatusCode::BadNotWritable,
                };
                w.set_status(status);
                self.count(status);
            }
            if control.authority.owner(now) == Some(peer) {
                let session: Arc<dyn Any + Send + Sync> = context.session.clone();
                *self.ctx.owner_session.lock().unwrap_or_else(|e| e.into_inner()) =
                    Some((peer, Arc::downgrade(&session)));
            }
        }
        for o in send {
            // A full queue means a stuck bus thread: the command is dropped, never waited for.
            let _ = self.ctx.tx.try_send(BusRequest::Control(o));
        }
        self.ctx.refresh_owner();
        Ok(())
    }

    async fn call(
        &self,
        _context: &RequestContext,
        _address_space: &RwLock<AddressSpace>,
        methods_to_call: &mut [&mut &mut MethodCall],
    ) -> Result<(), StatusCode> {
        for call in methods_to_call.iter_mut() {
            let Some(m) = self.methods.get(call.method_id()).copied() else {
                call.set_status(StatusCode::BadMethodInvalid);
                continue;
            };
            let args = call.arguments().to_vec();
            match self.call_one(m, &args).await {
                Ok(tick) => {
                    call.set_outputs(vec![Variant::UInt64(tick)]);
                    call.set_status(StatusCode::Good);
                }
                Err((code, why)) => {
                    call.set_status(code);
                    call.set_diagnostic_info(diagnostic(why));
                }
            }
            self.count(call.status());
        }
        Ok(())
    }
}
