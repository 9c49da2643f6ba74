//! `scraper-sim tunnel` between two hosts (network namespaces joined by a veth pair, each with
//! its own iceoryx2 root): a node's samples reach the other host without a gap, its services
//! there carry the wire version, a controller on the other host keeps the node's watchdog fed,
//! and when it stops the watchdog trips every drive within the watchdog time + 1 tick; a
//! tunnel of another wire version is refused.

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
fn samples_cross_without_a_gap_and_a_remote_controller_feeds_the_watchdog() {
    let Some(pair) = NetPair::create("pubsub") else { return };
    let instance = unique_instance("tun-pubsub");
    let (mut ta, mut tb) = pair.tunnels(&instance);
    // The controller on B speaks before the node starts: no trip at start-up.
    let heartbeat = Heartbeat::start(&pair.b, &instance, Duration::from_millis(5));
    wait_control_crosses(&pair, &instance);
    let (_bus_a, mut log_a) = StatusLog::on(&pair.a, &instance);
    let bus_b = Bus::open_unchecked_in(&instance, pair.b.config()).unwrap();
    let samples_b = bus_b.samples(8192).unwrap();
    let (_, mut log_b) = StatusLog::on(&pair.b, &instance);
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
    let mut alive = || {
        for (name, p) in [("node", &mut node), ("tunnel A", &mut ta), ("tunnel B", &mut tb)] {
            if !p.running() {
                return Some(format!("{name} exited: {}", p.stderr()));
            }
        }
        None
    };

    // On B: the node's status, with the controller seen alive on A.
    let fed = log_b.until("the controller on B alive at the node", &mut alive, |s| s.controller_alive == 1);
    let mut got: Vec<Sample> = Vec::new();
    wait_for("2000 samples on B", &mut alive, || {
        samples_b.drain_into(&mut got).unwrap();
        got.len() >= 2000
    });
    let first = got[0].tick;
    for (i, s) in got.iter().enumerate() {
        assert_eq!(s.tick, first + i as u64, "a gap in the samples on B at {i}");
    }
    assert!(!tripped(&fed), "no trip while the controller on B speaks: {fed:?}");
    // Every service the node publishes opens on B with this build's wire version.
    assert!(bus_b.truth(8).is_ok() && bus_b.events(8).is_ok() && bus_b.ticks().is_ok());
    assert_eq!(
        bus::services::existing_wire_version(&pair.b.config(), &instance, bus::services::Leaf::Samples),
        Some(bus::wire::WIRE_VERSION.to_string())
    );

    // The controller on B stops: the drives on A trip by the watchdog.
    log_a.pump();
    heartbeat.stop();
    let trip = log_a.until("the watchdog trip on A", &mut alive, tripped);
    let (last, at) = assert_watchdog_trip(&log_a, &trip, WATCHDOG_NS, DT_NS);
    eprintln!("tunnel: last heartbeat from B at tick {last}, trip at {at} ({} ms)", at - last);
    let on_b = log_b.until("the trip seen on B", &mut alive, tripped);
    assert_eq!(on_b.drives, trip.drives);
}

#[test]
fn a_tunnel_of_another_wire_version_is_refused_by_both_sides() {
    let Some(pair) = NetPair::create("version") else { return };
    let instance = unique_instance("tun-version");
    let ta = tunnel(&pair.a, &instance, &["--listen", &pair.a.endpoint()], "a");
    let mut tb = ChildProc::spawn(
        &mut pair.b.sim(&[
            "tunnel",
            "--instance",
            &instance,
            "--connect",
            &pair.a.endpoint(),
            "--announce-wire-version",
            "99",
        ]),
        &format!("tunnel-{instance}-b"),
    );
    let mut ta = ta;
    let (ea, eb) = (ta.wait_exit(), tb.wait_exit());
    assert_eq!((ea.code(), eb.code()), (Some(2), Some(2)), "A: {}\nB: {}", ta.stderr(), tb.stderr());
    let line = ta.stderr();
    assert_eq!(line.lines().count(), 1, "one line: {line}");
    assert!(
        line.contains(&format!(
            "of scraper/{instance} speaks wire version 99, this program version {}",
            bus::wire::WIRE_VERSION
        )),
        "{line}"
    );
    let told = format!("speaks wire version {}, this program version 99", bus::wire::WIRE_VERSION);
    assert!(tb.stderr().contains(&told), "{}", tb.stderr());
}
