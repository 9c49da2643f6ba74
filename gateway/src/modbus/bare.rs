//! A bare tokio-modbus server that answers every read with constant registers: the yardstick of
//! `scraper-sim bench --gateway` (what tokio-modbus costs by itself, without the map, the guard
//! or the bus).

use std::future::{Ready, ready};
use std::net::SocketAddr;
use tokio_modbus::{ExceptionCode, Request, Response};

struct Constant;

impl tokio_modbus::server::Service for Constant {
    type Request = Request<'static>;
    type Response = Response;
    type Exception = ExceptionCode;
    type Future = Ready<Result<Response, ExceptionCode>>;

    fn call(&self, req: Self::Request) -> Self::Future {
        ready(match req {
            Request::ReadInputRegisters(a, n) | Request::ReadHoldingRegisters(a, n) => {
                Ok(Response::ReadInputRegisters((0..n).map(|i| a.wrapping_add(i)).collect()))
            }
            _ => Err(ExceptionCode::IllegalFunction),
        })
    }
}

/// Serves on `127.0.0.1:0` on a thread of its own; returns the bound address. The thread lives
/// as long as the process.
pub fn spawn() -> std::io::Result<SocketAddr> {
    let std_listener = std::net::TcpListener::bind("127.0.0.1:0")?;
    std_listener.set_nonblocking(true)?;
    let addr = std_listener.local_addr()?;
    std::thread::Builder::new().name("bare-modbus".into()).spawn(move || {
        let rt = tokio::runtime::Builder::new_current_thread().enable_all().build().expect("a runtime");
        rt.block_on(async move {
            let listener = tokio::net::TcpListener::from_std(std_listener).expect("a listener");
            let server = tokio_modbus::server::tcp::Server::new(listener);
            let on_connected = |stream: tokio::net::TcpStream, _a: SocketAddr| async move {
                let _ = stream.set_nodelay(true);
                Ok(Some((Constant, stream)))
            };
            let _ = server.serve(&on_connected, |_e| {}).await;
        });
    })?;
    Ok(addr)
}
