//! `scraper-sim soak --attach INSTANCE` against a node and a `scraper-ctl` started by the test:
//! the soak samples the bus, checks the e-stop through the HMI, starts and kills nothing, and
//! says which checks it skipped; the rig runs on after it. With no node there, exit 3.

use crate::node_support;
use crate::soak_support;

use bus::client::Bus;
use node_support::{ChildProc, NodeProc, PATIENCE, unique_instance, workspace_bin};
use soak_support::Scratch;
use std::process::Command;
use std::time::{Duration, Instant};

#[test]
fn a_soak_attaches_to_a_running_node_and_controller() {
    let s = Scratch::new("attach");
    let instance = unique_instance("soak-attach");
    let mut node = NodeProc::start_with_prefix(&instance, &["--control", "remote"], Some(&s.prefix));
    let bus = node.bus();
    let mut ctl_cmd = Command::new(workspace_bin("scraper-ctl"));
    ctl_cmd.env(bus::services::PREFIX_ENV, &s.prefix).args(["--instance", &instance, "--wait-node", "60s"]);
    let mut ctl = ChildProc::spawn(&mut ctl_cmd, &format!("{}ctl", s.prefix));
    wait_controller_alive(&bus, &mut ctl);

    let mut soak = s.soak(&["--attach", &instance, "--duration", "20s", "--fault-rate", "6/min"]);
    let status = soak.wait_exit();
    assert!(status.success(), "soak failed: {status}\n{}\n{}", soak.stderr(), soak.stdout());
    // The rig is not the soak's: it runs on.
    assert!(node.running() && ctl.running(), "the attached rig was stopped: {}", node.stderr());

    let r = s.report_json();
    assert_eq!(r["attached"], true);
    assert_eq!(r["instance"], instance.as_str());
    assert!(r["samples_received"].as_u64().unwrap() > 10_000, "{}", r["samples_received"]);
    let checks: Vec<&str> =
        r["checks"].as_array().unwrap().iter().map(|c| c["name"].as_str().unwrap()).collect();
    assert!(checks.contains(&"e-stop effective"), "{checks:?}");
    assert!(
        !checks.iter().any(|c| c.contains("RSS") || c.contains("open-file") || c.starts_with("watchdog")),
        "{checks:?}"
    );
    // Nothing of the rig was sampled from /proc: only the soak itself.
    assert!(r["resources"].as_array().unwrap().iter().all(|p| p["process"] == "soak"));
    let md = s.report_md();
    assert!(md.contains("Not checked: RSS and open-file checks skipped"), "{md}");
    assert!(md.contains("attached"), "{md}");
    // The node's figures come from its status (it has no exit report for the soak).
    assert!(r["node_report"]["ticks"].as_u64().unwrap() > 0, "{}", r["node_report"]);

    ctl.kill();
    node.interrupt();
    assert!(node.finish().status.success());
}

#[test]
fn attaching_to_no_node_is_exit_3() {
    let s = Scratch::new("attach-none");
    let instance = unique_instance("soak-nobody");
    let mut soak = s.soak(&["--attach", &instance, "--duration", "20s"]);
    let status = soak.wait_exit();
    assert_eq!(status.code(), Some(3), "{}", soak.stderr());
    let err = soak.stderr();
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains(&instance), "{err}");
}

fn wait_controller_alive(bus: &Bus, ctl: &mut ChildProc) {
    let status = bus.status(64).unwrap();
    let t0 = Instant::now();
    loop {
        while let Some(st) = status.try_recv().unwrap() {
            if st.controller_alive == 1 {
                return;
            }
        }
        assert!(ctl.running(), "scraper-ctl exited: {}", ctl.stderr());
        assert!(t0.elapsed() < PATIENCE, "the controller never came alive: {}", ctl.stderr());
        std::thread::sleep(Duration::from_millis(20));
    }
}
