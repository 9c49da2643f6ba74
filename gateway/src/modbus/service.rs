//! One Modbus connection's service: decodes a request against the map, applies the authority's
//! rules, and hands the effects to the bus thread. The lock on the gateway's state is never held
//! across an await.

use super::map::Table;
use super::registers::{self, Core, Effect, View};
use crate::authority::PeerId;
use crate::link::{Request as BusRequest, Shared};
use crossbeam_channel::Sender;
use std::future::Future;
use std::pin::Pin;
use std::sync::atomic::Ordering::Relaxed;
use std::sync::{Arc, Mutex, MutexGuard};
use tokio_modbus::{ExceptionCode, Request, Response, SlaveRequest};

/// What every connection of one server shares.
pub struct Ctx {
    pub shared: Arc<Shared>,
    pub core: Mutex<Core>,
    pub tx: Sender<BusRequest>,
    pub unit_id: u8,
    /// The node's watchdog time, for `watchdog_left_ms`, ns.
    pub watchdog_ns: u64,
}

impl Ctx {
    pub fn core(&self) -> MutexGuard<'_, Core> {
        self.core.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Publishes the owner and whether the watchdog is being fed into the counters.
    pub fn refresh_owner(&self) {
        let now = self.shared.now_ns();
        let mut core = self.core();
        let owner = core.authority.owner(now).unwrap_or(0);
        let feeding = core.authority.feeding(now, self.watchdog_ns);
        drop(core);
        self.shared.counters.owner.store(owner, Relaxed);
        self.shared.counters.feeding.store(feeding, Relaxed);
    }

    fn watchdog_left_ms(&self) -> u16 {
        let last = self.shared.last_command_ns.load(Relaxed);
        if last == 0 {
            return 0;
        }
        let since = self.shared.now_ns().saturating_sub(last);
        (self.watchdog_ns.saturating_sub(since) / 1_000_000).min(0xFFFF) as u16
    }
}

/// The service of one connection; dropping it (the connection ended) releases its ownership.
pub struct Session {
    pub ctx: Arc<Ctx>,
    pub peer: PeerId,
}

impl Drop for Session {
    fn drop(&mut self) {
        self.ctx.core().authority.disconnect(self.peer);
        self.ctx.shared.counters.clients.fetch_sub(1, Relaxed);
        self.ctx.refresh_owner();
    }
}

type Answer = Result<Response, ExceptionCode>;

enum Step {
    Done(Answer),
    /// Operator requests to await, then this answer.
    Await(Vec<bus::wire::HmiRequest>, Response),
}

impl Session {
    fn decide(&self, req: Request<'static>) -> Step {
        let ctx = &self.ctx;
        let now = ctx.shared.now_ns();
        let image = ctx.shared.image();
        let mut core = ctx.core();
        let view = View { image: &image, watchdog_left_ms: ctx.watchdog_left_ms() };
        let (effects, response) = match req {
            Request::ReadCoils(a, n) => {
                return Step::Done(
                    registers::read_bits(Table::Coil, a, n, &core, &image).map(Response::ReadCoils),
                );
            }
            Request::ReadDiscreteInputs(a, n) => {
                return Step::Done(
                    registers::read_bits(Table::DiscreteInput, a, n, &core, &image)
                        .map(Response::ReadDiscreteInputs),
                );
            }
            Request::ReadInputRegisters(a, n) => {
                return Step::Done(
                    registers::read_words(Table::InputRegister, a, n, &core, &view)
                        .map(Response::ReadInputRegisters),
                );
            }
            Request::ReadHoldingRegisters(a, n) => {
                return Step::Done(
                    registers::read_words(Table::HoldingRegister, a, n, &core, &view)
                        .map(Response::ReadHoldingRegisters),
                );
            }
            Request::WriteSingleCoil(a, v) => {
                match registers::write_coils(&mut core, self.peer, a, &[v], now) {
                    Ok(e) => (e, Response::WriteSingleCoil(a, v)),
                    Err(x) => return Step::Done(Err(x)),
                }
            }
            Request::WriteMultipleCoils(a, ref vs) => {
                match registers::write_coils(&mut core, self.peer, a, vs, now) {
                    Ok(e) => (e, Response::WriteMultipleCoils(a, vs.len() as u16)),
                    Err(x) => return Step::Done(Err(x)),
                }
            }
            Request::WriteSingleRegister(a, v) => {
                match registers::write_registers(&mut core, self.peer, a, &[v], now) {
                    Ok(e) => (e, Response::WriteSingleRegister(a, v)),
                    Err(x) => return Step::Done(Err(x)),
                }
            }
            Request::WriteMultipleRegisters(a, ref vs) => {
                match registers::write_registers(&mut core, self.peer, a, vs, now) {
                    Ok(e) => (e, Response::WriteMultipleRegisters(a, vs.len() as u16)),
                    Err(x) => return Step::Done(Err(x)),
                }
            }
            Request::Custom(super::guard::BAD_COIL_FC, _) => {
                return Step::Done(Err(ExceptionCode::IllegalDataValue));
            }
            _ => return Step::Done(Err(ExceptionCode::IllegalFunction)),
        };
        drop(core);
        let mut operator = Vec::new();
        for e in effects {
            match e {
                // A full queue means a stuck bus thread: the command is dropped, never waited for.
                Effect::Control(o) => {
                    let _ = ctx.tx.try_send(BusRequest::Control(o));
                }
                Effect::Operator(r) => operator.push(*r),
            }
        }
        ctx.refresh_owner();
        if operator.is_empty() { Step::Done(Ok(response)) } else { Step::Await(operator, response) }
    }
}

async fn await_operator(ctx: Arc<Ctx>, reqs: Vec<bus::wire::HmiRequest>, response: Response) -> Answer {
    for r in reqs {
        let (tx, rx) = tokio::sync::oneshot::channel();
        ctx.tx
            .try_send(BusRequest::Operator(Box::new(r), tx))
            .map_err(|_| ExceptionCode::ServerDeviceFailure)?;
        match rx.await {
            Ok(Ok(reply)) if reply.accepted == 1 => {}
            Ok(Ok(_)) => return Err(ExceptionCode::IllegalDataValue),
            _ => return Err(ExceptionCode::ServerDeviceFailure),
        }
    }
    Ok(response)
}

impl tokio_modbus::server::Service for Session {
    type Request = SlaveRequest<'static>;
    type Response = Response;
    type Exception = ExceptionCode;
    type Future = Pin<Box<dyn Future<Output = Answer> + Send>>;

    fn call(&self, req: Self::Request) -> Self::Future {
        let counters = &self.ctx.shared.counters;
        counters.requests.fetch_add(1, Relaxed);
        let unit_ok = req.slave == self.ctx.unit_id || req.slave == 0 || req.slave == 0xFF;
        let step = if unit_ok {
            self.decide(req.request)
        } else {
            Step::Done(Err(ExceptionCode::GatewayTargetDevice))
        };
        let ctx = Arc::clone(&self.ctx);
        Box::pin(async move {
            let answer = match step {
                Step::Done(a) => a,
                Step::Await(reqs, response) => await_operator(Arc::clone(&ctx), reqs, response).await,
            };
            if answer.is_err() {
                ctx.shared.counters.exceptions.fetch_add(1, Relaxed);
            }
            answer
        })
    }
}
