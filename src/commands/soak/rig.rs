//! The rig under soak: the node, the controller and (with `--controller modbus`) the gateway as
//! the soak's own child processes, started, watched and stopped by it; or, with `--attach`
//! ([`super::attach`]), a rig that runs already and has none of them.

use super::procs::{self, Proc};
use super::{ControllerArg, SoakArgs};
use crate::common::CommonArgs;
use anyhow::{Context, Result, bail};
use bus::client::Bus;
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// Everything the supervisor needs to start and restart its children.
pub struct Plan {
    pub instance: String,
    pub dir: PathBuf,
    pub controller: ControllerArg,
    pub hmi: PathBuf,
    /// The gateway's port with `--controller modbus`.
    pub modbus_port: Option<u16>,
    /// Attached to a rig the soak did not start (`--attach`).
    pub attached: bool,
}

/// The processes of the rig that the soak started (none when attached) and its bus.
pub struct Rig {
    pub plan: Plan,
    pub node: Option<Proc>,
    pub controller: Option<Proc>,
    pub gateway: Option<Proc>,
    pub bus: Bus,
}

impl Plan {
    pub fn spawn_controller(&self) -> Result<Option<Proc>> {
        let args = vec!["--instance".to_string(), self.instance.clone()];
        Ok(match self.controller {
            ControllerArg::None => None,
            ControllerArg::Rust => {
                Some(Proc::spawn("controller", &procs::sibling("scraper-ctl")?, &args, &self.dir)?)
            }
            ControllerArg::Python => {
                let py = PathBuf::from(".venv/bin/python");
                anyhow::ensure!(py.exists(), ".venv/bin/python not found: run scripts/setup-python.sh first");
                let mut a = vec!["examples/python/controller.py".to_string()];
                a.extend(args);
                Some(Proc::spawn("controller", &py, &a, &self.dir)?)
            }
            ControllerArg::Modbus => {
                let py = PathBuf::from(".venv/bin/python");
                anyhow::ensure!(py.exists(), ".venv/bin/python not found: run scripts/setup-python.sh first");
                let port = self.modbus_port.context("the gateway's port")?;
                let a = vec!["examples/plc/scan_loop.py".to_string(), "--port".into(), port.to_string()];
                Some(Proc::spawn("controller", &py, &a, &self.dir)?)
            }
        })
    }

    /// With `--controller modbus`: `scraper-sim gateway modbus` on a free loopback port, once
    /// it prints the address it listens on.
    async fn spawn_gateway(&mut self, watchdog: &str) -> Result<Option<Proc>> {
        if self.controller != ControllerArg::Modbus {
            return Ok(None);
        }
        let args: Vec<String> = [
            "gateway",
            "modbus",
            "--instance",
            &self.instance,
            "--listen",
            "127.0.0.1:0",
            "--watchdog",
            watchdog,
        ]
        .map(String::from)
        .to_vec();
        let mut gw = Proc::spawn("gateway", &std::env::current_exe()?, &args, &self.dir)?;
        let t0 = Instant::now();
        loop {
            let out = std::fs::read_to_string(&gw.stdout).unwrap_or_default();
            if let Some(a) = out.split_whitespace().find_map(|w| w.parse::<std::net::SocketAddr>().ok()) {
                self.modbus_port = Some(a.port());
                return Ok(Some(gw));
            }
            if let Ok(Some(s)) = gw.child.try_wait() {
                bail!("the gateway exited at start ({s}): {}", gw.stderr_text().trim());
            }
            anyhow::ensure!(t0.elapsed() < Duration::from_secs(30), "the gateway did not come up in 30 s");
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    }
}

impl Rig {
    /// Starts the node on `instance`, then (once its services are up) the gateway; the
    /// controller is started by [`Rig::spawn_controller`] once the watcher listens.
    pub async fn start(common: &CommonArgs, args: &SoakArgs, instance: &str) -> Result<Self> {
        let mut plan = Plan {
            instance: instance.to_string(),
            dir: args.report.clone(),
            controller: args.controller,
            hmi: procs::sibling("scraper-hmi")?,
            modbus_port: None,
            attached: false,
        };
        let mut node_args = vec![
            "run".to_string(),
            "--instance".into(),
            instance.to_string(),
            "--seed".into(),
            args.seed.to_string(),
            "--watchdog".into(),
            args.watchdog.clone(),
            "--json".into(),
            "--config".into(),
            common.config.display().to_string(),
        ];
        for o in &common.overrides {
            node_args.extend(["--set".to_string(), o.clone()]);
        }
        if args.controller != ControllerArg::None {
            node_args.extend(["--control".to_string(), "remote".into()]);
        }
        node_args.extend(super::detector::node_args(args));
        let mut node = Proc::spawn("node", &std::env::current_exe()?, &node_args, &args.report)?;
        let bus = wait_for_node(instance, &mut node).await?;
        let gateway = plan.spawn_gateway(&args.watchdog).await?;
        Ok(Self { plan, node: Some(node), controller: None, gateway, bus })
    }

    /// Starts (or restarts) the controller of the plan.
    pub fn spawn_controller(&mut self) -> Result<()> {
        if !self.plan.attached {
            self.controller = self.plan.spawn_controller()?;
        }
        Ok(())
    }

    /// Resolves when a child exits: what to fail the soak with (never, when attached).
    pub async fn exited(&mut self) -> String {
        let last = |p: &Option<Proc>| p.as_ref().map(|c| c.stderr_text()).unwrap_or_default();
        tokio::select! {
            r = wait(&mut self.node) => format!("the node exited during the soak ({:?}): {}", r.ok(), last(&self.node).lines().last().unwrap_or("")),
            r = wait(&mut self.controller) => format!("the controller exited during the soak ({:?}): {}", r.ok(), last(&self.controller).lines().last().unwrap_or("")),
            r = wait(&mut self.gateway) => format!("the gateway exited during the soak ({:?}): {}", r.ok(), last(&self.gateway).lines().last().unwrap_or("")),
        }
    }

    /// The processes the soak started, by the names of its report, and itself.
    pub fn pids(&self) -> [(&'static str, Option<u32>); 4] {
        [
            ("node", self.node.as_ref().map(|p| p.pid)),
            ("controller", self.controller.as_ref().map(|p| p.pid)),
            ("gateway", self.gateway.as_ref().map(|p| p.pid)),
            ("soak", Some(std::process::id())),
        ]
    }

    /// Stops the children (controller, gateway, node), each by its PID; the node's stdout (its
    /// JSON exit report), empty when attached.
    pub async fn stop(&mut self) -> String {
        for p in [self.controller.as_mut(), self.gateway.as_mut()].into_iter().flatten() {
            p.stop(Duration::from_secs(5)).await;
        }
        match self.node.as_mut() {
            Some(n) => {
                n.stop(Duration::from_secs(10)).await;
                std::fs::read_to_string(&n.stdout).unwrap_or_default()
            }
            None => String::new(),
        }
    }
}

async fn wait(p: &mut Option<Proc>) -> std::io::Result<std::process::ExitStatus> {
    match p.as_mut() {
        Some(c) => c.child.wait().await,
        None => std::future::pending().await,
    }
}

async fn wait_for_node(instance: &str, node: &mut Proc) -> Result<Bus> {
    let t0 = Instant::now();
    loop {
        if let Ok(bus) = Bus::open(instance)
            && bus.ticks().is_ok()
            && bus.hmi().is_ok()
        {
            return Ok(bus);
        }
        if let Ok(Some(s)) = node.child.try_wait() {
            bail!("the node exited at start ({s}): {}", node.stderr_text().trim());
        }
        anyhow::ensure!(t0.elapsed() < Duration::from_secs(60), "the node did not come up in 60 s");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}
