//! Shared by the gateway tests: `scraper-sim gateway modbus` on a free loopback port, the map
//! by name from `--print-map --json`, the example PLC program as a controller process, and a
//! raw Modbus TCP client that can also send what no library would; [`opcua`] for the OPC UA
//! gateway.

#![allow(dead_code)]

pub mod opcua;

use crate::controller_support::{CtlProc, repo, venv_python};
use crate::node_support::{ChildProc, PATIENCE, bin};
use std::collections::HashMap;
use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::process::Command;
use std::time::{Duration, Instant};

/// A running gateway; SIGKILLed and reaped on drop if still running.
pub struct GatewayProc {
    pub process: ChildProc,
    pub addr: SocketAddr,
}

impl GatewayProc {
    /// `scraper-sim gateway modbus --instance <instance> --listen 127.0.0.1:0 <extra>`, once it
    /// prints its bound address.
    pub fn start(instance: &str, extra: &[&str]) -> Self {
        Self::start_with_env(instance, extra, &[])
    }

    /// [`GatewayProc::start`] with extra environment variables (e.g. `SCRAPER_HMI_TRANSPORT`).
    pub fn start_with_env(instance: &str, extra: &[&str], env: &[(&str, &str)]) -> Self {
        let mut cmd = bin();
        cmd.envs(env.iter().copied());
        cmd.args(["gateway", "modbus", "--instance", instance, "--listen", "127.0.0.1:0"]).args(extra);
        let mut process = ChildProc::spawn(&mut cmd, &format!("scraper-gw-{instance}-{}", extra.len()));
        let t0 = Instant::now();
        loop {
            let out = process.stdout();
            if let Some(a) = out.split_whitespace().find_map(|w| w.parse::<SocketAddr>().ok()) {
                return Self { process, addr: a };
            }
            assert!(process.running(), "the gateway exited: {}", process.stderr());
            assert!(t0.elapsed() < PATIENCE, "the gateway did not come up: {}", process.stderr());
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    pub fn port(&self) -> String {
        self.addr.port().to_string()
    }
}

/// Entry of the map: (table, address).
pub fn map() -> HashMap<String, (String, u16)> {
    let o = bin().args(["gateway", "modbus", "--print-map", "--json"]).output().unwrap();
    assert!(o.status.success());
    String::from_utf8(o.stdout)
        .unwrap()
        .lines()
        .map(|l| {
            let v: serde_json::Value = serde_json::from_str(l).unwrap();
            let name = v["name"].as_str().unwrap().to_owned();
            (name, (v["table"].as_str().unwrap().to_owned(), v["address"].as_u64().unwrap() as u16))
        })
        .collect()
}

/// The address of `name` in the map.
pub fn addr(name: &str) -> u16 {
    map().get(name).unwrap_or_else(|| panic!("{name} is not in the map")).1
}

/// `examples/plc/scan_loop.py --port <port> --json`.
pub fn plc(port: &str, tag: &str) -> CtlProc {
    let mut c = Command::new(venv_python());
    c.arg(repo().join("examples/plc/scan_loop.py")).args(["--port", port, "--json"]);
    CtlProc::spawn(c, tag)
}

/// A raw Modbus TCP client.
pub struct Raw {
    pub s: TcpStream,
    txid: u16,
}

impl Raw {
    pub fn connect(addr: SocketAddr) -> Self {
        let s = TcpStream::connect(addr).unwrap();
        s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
        s.set_nodelay(true).unwrap();
        Self { s, txid: 0 }
    }

    /// Sends one request PDU to unit 1; the response PDU, or `Err(exception code)`.
    pub fn call(&mut self, pdu: &[u8]) -> Result<Vec<u8>, u8> {
        self.txid = self.txid.wrapping_add(1);
        let mut f = Vec::new();
        f.extend(self.txid.to_be_bytes());
        f.extend([0, 0]);
        f.extend((pdu.len() as u16 + 1).to_be_bytes());
        f.push(1);
        f.extend(pdu);
        self.s.write_all(&f).unwrap();
        let mut h = [0u8; 7];
        self.s.read_exact(&mut h).expect("a response header");
        assert_eq!(u16::from_be_bytes([h[0], h[1]]), self.txid, "transaction id");
        let len = u16::from_be_bytes([h[4], h[5]]) as usize;
        let mut body = vec![0u8; len - 1];
        self.s.read_exact(&mut body).unwrap();
        if body[0] & 0x80 != 0 {
            assert_eq!(body[0], pdu[0] | 0x80, "exception function code");
            return Err(body[1]);
        }
        Ok(body)
    }

    pub fn read_input(&mut self, address: u16, count: u16) -> Result<Vec<u16>, u8> {
        self.read_words(0x04, address, count)
    }

    pub fn read_holding(&mut self, address: u16, count: u16) -> Result<Vec<u16>, u8> {
        self.read_words(0x03, address, count)
    }

    fn read_words(&mut self, fc: u8, address: u16, count: u16) -> Result<Vec<u16>, u8> {
        let mut p = vec![fc];
        p.extend(address.to_be_bytes());
        p.extend(count.to_be_bytes());
        let r = self.call(&p)?;
        Ok(r[2..].chunks(2).map(|c| u16::from_be_bytes([c[0], c[1]])).collect())
    }

    pub fn write_coil(&mut self, address: u16, on: bool) -> Result<(), u8> {
        self.write_coil_raw(address, if on { 0xFF00 } else { 0 })
    }

    pub fn write_coil_raw(&mut self, address: u16, value: u16) -> Result<(), u8> {
        let mut p = vec![0x05];
        p.extend(address.to_be_bytes());
        p.extend(value.to_be_bytes());
        self.call(&p).map(|_| ())
    }

    pub fn write_register(&mut self, address: u16, value: u16) -> Result<(), u8> {
        let mut p = vec![0x06];
        p.extend(address.to_be_bytes());
        p.extend(value.to_be_bytes());
        self.call(&p).map(|_| ())
    }

    /// Whether the server closed the connection (read returns EOF or a reset) within `within`.
    pub fn closed_within(&mut self, within: Duration) -> bool {
        self.s.set_read_timeout(Some(within)).unwrap();
        let mut b = [0u8; 64];
        !matches!(self.s.read(&mut b), Err(ref e) if e.kind() == std::io::ErrorKind::WouldBlock || e.kind() == std::io::ErrorKind::TimedOut)
    }
}

/// `scraper-hmi --instance <instance> status --json`.
pub fn hmi_status(instance: &str) -> serde_json::Value {
    crate::controller_support::hmi(instance, &["status"])
}

/// `mbpoll -0 -1 -m tcp -p PORT <opts> 127.0.0.1 <values>`: whether it succeeded, and its output.
pub fn mbpoll_try(port: &str, opts: &[&str], values: &[&str]) -> (bool, String) {
    let o = Command::new("mbpoll")
        .args(["-0", "-1", "-m", "tcp", "-p", port, "-o", "2"])
        .args(opts)
        .arg("127.0.0.1")
        .args(values)
        .output()
        .expect("mbpoll is installed (scripts/test.sh installs it)");
    (
        o.status.success(),
        format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr)),
    )
}

pub fn mbpoll(port: &str, opts: &[&str], values: &[&str]) -> String {
    let (ok, text) = mbpoll_try(port, opts, values);
    assert!(ok, "mbpoll {opts:?} {values:?}: {text}");
    text
}
