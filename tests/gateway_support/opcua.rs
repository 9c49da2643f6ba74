//! Shared by the OPC UA gateway tests: `scraper-sim gateway opcua` on a free loopback port, and
//! the asyncua client `tests/opcua_client.py` run to completion or kept running.

use crate::controller_support::{CtlProc, repo, venv_python};
use crate::node_support::{ChildProc, PATIENCE, bin};
use std::process::Command;
use std::time::{Duration, Instant};

/// A running OPC UA gateway; SIGKILLed and reaped on drop if still running.
pub struct UaGateway {
    pub process: ChildProc,
    /// `opc.tcp://127.0.0.1:<port>`.
    pub url: String,
    pub instance: String,
}

impl UaGateway {
    /// `scraper-sim gateway opcua --instance <instance> --listen opc.tcp://127.0.0.1:0 <extra>`,
    /// once it prints its bound address.
    pub fn start(instance: &str, extra: &[&str]) -> Self {
        let mut cmd = bin();
        cmd.args(["gateway", "opcua", "--instance", instance, "--listen", "opc.tcp://127.0.0.1:0"])
            .args(extra);
        let mut process = ChildProc::spawn(&mut cmd, &format!("scraper-ua-{instance}-{}", extra.len()));
        let t0 = Instant::now();
        loop {
            let out = process.stdout();
            if let Some(url) = out.split_whitespace().find(|w| w.starts_with("opc.tcp://")) {
                return Self { process, url: url.to_owned(), instance: instance.to_owned() };
            }
            assert!(process.running(), "the gateway exited: {}", process.stderr());
            assert!(t0.elapsed() < PATIENCE, "the gateway did not come up: {}", process.stderr());
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    pub fn port(&self) -> u16 {
        self.url.rsplit(':').next().and_then(|p| p.parse().ok()).expect("a port in the url")
    }

    /// The client command for `mode` against this gateway.
    pub fn client_cmd(&self, mode: &str, extra: &[&str]) -> Command {
        let mut c = Command::new(venv_python());
        c.arg(repo().join("tests/opcua_client.py"))
            .arg(mode)
            .args(["--url", &self.url, "--instance", &self.instance])
            .args(extra);
        c
    }

    /// Runs the client in `mode` to completion: its last JSON line (panics if it failed).
    pub fn client(&self, mode: &str, extra: &[&str]) -> serde_json::Value {
        let o = self.client_cmd(mode, extra).output().expect("run opcua_client.py");
        assert!(
            o.status.success(),
            "opcua_client.py {mode} {extra:?}: {}\n{}",
            String::from_utf8_lossy(&o.stderr),
            String::from_utf8_lossy(&o.stdout)
        );
        let text = String::from_utf8_lossy(&o.stdout);
        let line =
            text.lines().rev().find(|l| l.starts_with('{')).unwrap_or_else(|| panic!("no JSON: {text}"));
        serde_json::from_str(line).unwrap_or_else(|e| panic!("{e}: {line}"))
    }

    /// Calls a method of ScraperConveyor: (status name, outputs, diagnostic text).
    pub fn call(&self, method: &str, args: &[&str]) -> (String, Vec<serde_json::Value>, String) {
        let mut a = vec![method];
        a.extend_from_slice(args);
        let v = self.client("call", &a);
        (
            v["status"].as_str().unwrap().to_owned(),
            v["outputs"].as_array().cloned().unwrap_or_default(),
            v["diagnostic"].as_str().unwrap_or("").to_owned(),
        )
    }

    /// Calls a method that must be accepted: its tick of effect.
    pub fn call_ok(&self, method: &str, args: &[&str]) -> u64 {
        let (status, outputs, why) = self.call(method, args);
        assert_eq!(status, "Good", "{method} {args:?}: {why}");
        outputs[0].as_u64().expect("the tick of effect")
    }

    /// The client in `mode`, left running (a remote controller to kill).
    pub fn spawn_client(&self, mode: &str, extra: &[&str], tag: &str) -> CtlProc {
        CtlProc::spawn(self.client_cmd(mode, extra), tag)
    }
}
