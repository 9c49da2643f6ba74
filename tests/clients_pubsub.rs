//! The node's other clients on the publish-subscribe path, forced on one host with
//! `SCRAPER_HMI_TRANSPORT=pubsub` (as on a host without the node): `scraper-ctl` and the Python
//! controller run the conveyor in remote control and a kill trips the drives by the watchdog;
//! both tell a frozen node (seen by its status alone) and exit 3 within a bounded time; the
//! Modbus gateway's e-stop coil reaches the node over `hmi_request`.

use crate::controller_support;
use crate::gateway_support;
use crate::node_support;

use bus::client::HMI_TRANSPORT_ENV;
use controller_support::*;
use gateway_support::*;
use node_support::*;
use std::process::Command;
use std::time::Duration;

const WATCHDOG_NS: u64 = 100_000_000;

fn remote_node(tag: &str) -> NodeProc {
    NodeProc::start(&unique_instance(tag), &["--control", "remote", "--rt", "off", "--watchdog", "100ms"])
}

fn forced(mut c: Command) -> Command {
    c.env(HMI_TRANSPORT_ENV, "pubsub");
    c
}

fn rust_ctl(instance: &str) -> CtlProc {
    let mut c = forced(Command::new(node_support::workspace_bin("scraper-ctl")));
    c.args(["--instance", instance, "--json", "--wait-node", "60s"]);
    CtlProc::spawn(c, instance)
}

fn python_ctl(instance: &str) -> CtlProc {
    let mut c = forced(Command::new(venv_python()));
    c.arg(repo().join("examples/python/controller.py")).args([
        "--instance",
        instance,
        "--json",
        "--wait-node",
        "60s",
    ]);
    CtlProc::spawn(c, instance)
}

/// Holds the conveyor at speed with `ctl`, freezes the node until `ctl` gives up (exit 3), then
/// thaws it and has a second controller take over and be killed: the watchdog trips.
fn hold_freeze_and_kill(mut node: NodeProc, start: impl Fn(&str) -> CtlProc) {
    let bus = node.bus();
    let mut watch = Watch::new(&bus);
    let mut ctl = start(&node.instance);
    start_and_hold(&mut node, &mut ctl, &mut watch, 1.0);

    node.freeze();
    let code = ctl.wait_exit().code();
    node.thaw();
    assert_eq!(code, Some(3), "a frozen node is unreachable by its status: {}", ctl.describe());
    assert!(ctl.stderr().contains("no simulator"), "{}", ctl.describe());

    // The watchdog tripped the drives while the controller was gone.
    let mut check = || (!node.running()).then(|| node.stderr());
    watch.until("the watchdog trip", &mut check, |s| s.drives.iter().any(|d| d.trip_code == watchdog_code()));
    let mut ctl = start(&node.instance);
    start_and_hold(&mut node, &mut ctl, &mut watch, 1.0);
    kill_and_trip(&mut node, &mut ctl, &mut watch, WATCHDOG_NS);
    node.interrupt();
    assert!(node.finish().status.success());
}

#[test]
fn scraper_ctl_runs_the_conveyor_and_tells_a_frozen_node() {
    hold_freeze_and_kill(remote_node("ps-ctl"), rust_ctl);
}

#[test]
fn the_python_controller_runs_the_conveyor_and_tells_a_frozen_node() {
    hold_freeze_and_kill(remote_node("ps-py"), python_ctl);
}

#[test]
fn the_gateways_estop_coil_reaches_the_node_over_hmi_request() {
    let mut node = NodeProc::start(&unique_instance("ps-gw"), &["--rt", "off", "--json"]);
    let bus = node.bus();
    let mut watch = Watch::new(&bus);
    let gw = GatewayProc::start_with_env(&node.instance, &[], &[(HMI_TRANSPORT_ENV, "pubsub")]);
    let mut raw = Raw::connect(gw.addr);
    raw.write_coil(addr("estop"), true).expect("the e-stop coil written");
    let mut check = || (!node.running()).then(|| node.stderr());
    let s = watch.until("the e-stop", &mut check, |s| s.estop == 1);
    assert!(s.drives.iter().all(|d| d.contactor == 0), "{s:?}");
    drop((raw, gw));
    std::thread::sleep(Duration::from_millis(100));
    node.interrupt();
    let f = node.finish();
    let r: serde_json::Value =
        serde_json::from_str(&f.stdout).unwrap_or_else(|e| panic!("{e}: {}", f.stdout));
    let routed = r["hmi_routed_requests"].as_u64().unwrap();
    assert!(routed >= 1 && routed == r["hmi_requests"].as_u64().unwrap(), "{r}");
}
