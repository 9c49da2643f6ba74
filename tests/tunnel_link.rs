//! Faults of the link between two hosts running `scraper-sim tunnel`: cutting the veth
//! (`ip link set … down`) trips the drives on the node's host by the watchdog, within the
//! watchdog time + 1 tick of the last heartbeat that crossed; bringing it back up recovers the
//! link with nothing restarted: samples flow again and a new controller takes over.

use crate::node_support;
use crate::tunnel_support;

use bus::client::Bus;
use bus::wire::Sample;
use node_support::{ChildProc, unique_instance};
use std::time::Duration;
use tunnel_support::*;

const DT_NS: u64 = 1_000_000;
const WATCHDOG_NS: u64 = 100_000_000;

#[test]
fn a_cut_link_trips_by_the_watchdog_and_recovers_when_it_returns() {
    let Some(pair) = NetPair::create("link") else { return };
    let instance = unique_instance("tun-link");
    let (mut ta, mut tb) = pair.tunnels(&instance);
    let heartbeat = Heartbeat::start(&pair.b, &instance, Duration::from_millis(5));
    wait_control_crosses(&pair, &instance);
    let (_bus_a, mut log_a) = StatusLog::on(&pair.a, &instance);
    let bus_b = Bus::open_unchecked_in(&instance, pair.b.config()).unwrap();
    let samples_b = bus_b.samples(8192).unwrap();
    let mut node = ChildProc::spawn(
        &mut pair.a.sim(&[
            "run",
            "--instance",
            &instance,
            "--control",
            "remote",
            "--rt",
            "off",
            "--watchdog",
            "100ms",
        ]),
        &format!("tun-node-{instance}"),
    );
    let pids = (node.pid(), ta.pid(), tb.pid());
    let mut alive = || {
        for (name, p) in [("node", &mut node), ("tunnel A", &mut ta), ("tunnel B", &mut tb)] {
            if !p.running() {
                return Some(format!("{name} exited: {}", p.stderr()));
            }
        }
        None
    };
    let fed = log_a.until("the controller on B alive at the node", &mut alive, |s| s.controller_alive == 1);
    let mut got: Vec<Sample> = Vec::new();
    wait_for("samples on B", &mut alive, || {
        samples_b.drain_into(&mut got).unwrap();
        got.len() > 200
    });
    assert!(!tripped(&fed), "{fed:?}");

    // Cut: the heartbeats from B stop crossing and the watchdog trips every drive on A.
    pair.cut();
    let trip = log_a.until("the watchdog trip after the cut", &mut alive, tripped);
    let (last, at) = assert_watchdog_trip(&log_a, &trip, WATCHDOG_NS, DT_NS);
    eprintln!("link cut: last heartbeat at tick {last}, trip at {at}");
    heartbeat.stop();

    // Back up: samples reach B again, and a new controller on B is seen alive, with every
    // process the one started before the cut.
    pair.restore();
    got.clear();
    wait_for("samples on B after the trip", &mut alive, || {
        samples_b.drain_into(&mut got).unwrap();
        got.iter().any(|s| s.tick > at)
    });
    let _again = Heartbeat::start(&pair.b, &instance, Duration::from_millis(5));
    let back =
        log_a.until("a new controller on B alive", &mut alive, |s| s.tick > at && s.controller_alive == 1);
    assert!(tripped(&back), "still tripped until the operator resets: {back:?}");
    assert!(alive().is_none(), "every process the one started before the cut");
    assert_eq!((node.pid(), ta.pid(), tb.pid()), pids);
}
