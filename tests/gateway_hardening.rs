//! Every bad input of the Modbus gateway gets its exception or is dropped and counted, while the
//! gateway goes on serving and the node notices nothing: illegal functions (01), bad addresses
//! and counts (02), bad values (03), a second writer (06), garbage bytes, bad MBAP lengths,
//! half-sent frames (slowloris), silent connections (half-open) and more clients than
//! `--max-clients`.

use crate::gateway_support;
use crate::node_support;

use gateway_support::*;
use node_support::*;
use std::io::Write;
use std::time::Duration;

const ILLEGAL_FUNCTION: u8 = 1;
const ILLEGAL_ADDRESS: u8 = 2;
const ILLEGAL_VALUE: u8 = 3;
const BUSY: u8 = 6;

#[test]
fn bad_requests_get_their_exceptions_and_bad_connections_are_dropped_and_counted() {
    let mut node = NodeProc::start(&unique_instance("gw-bad"), &["--rt", "off"]);
    let bus = node.bus();
    let status = bus.status(8).unwrap();
    let gw = GatewayProc::start(
        &node.instance,
        &["--max-clients", "4", "--idle-timeout", "500ms", "--frame-timeout", "300ms"],
    );
    let mut a = Raw::connect(gw.addr);
    let ir_end = addr("k_z_f32") + 2;

    // 01: functions the gateway does not serve.
    assert_eq!(a.call(&[0x07]), Err(ILLEGAL_FUNCTION), "read exception status");
    assert_eq!(a.call(&[0x08, 0, 0, 0x12, 0x34]), Err(ILLEGAL_FUNCTION), "diagnostics");
    assert_eq!(a.call(&[0x41, 1, 2, 3]), Err(ILLEGAL_FUNCTION), "a user-defined code");
    // 02: out of the map, a zero or too large count.
    assert_eq!(a.read_input(1000, 1), Err(ILLEGAL_ADDRESS));
    assert_eq!(a.read_input(ir_end - 1, 2), Err(ILLEGAL_ADDRESS), "past the table's end");
    assert_eq!(a.read_input(0, 0), Err(ILLEGAL_ADDRESS));
    assert_eq!(a.read_input(0, 126), Err(ILLEGAL_ADDRESS));
    assert_eq!(a.write_register(500, 1), Err(ILLEGAL_ADDRESS));
    assert_eq!(a.write_coil(addr("estop") + 100, true), Err(ILLEGAL_ADDRESS));
    assert_eq!(a.call(&[0x01, 0, 0, 0x07, 0xD1]), Err(ILLEGAL_ADDRESS), "2001 coils");
    // 03: a coil value other than 0x0000/0xFF00, k_z out of range, faults without --allow-faults.
    assert_eq!(a.write_coil_raw(addr("contactor0"), 0x1234), Err(ILLEGAL_VALUE));
    assert_eq!(a.write_register(addr("k_z_setpoint"), 2001), Err(ILLEGAL_VALUE));
    assert_eq!(a.write_register(addr("fault_id"), 1), Err(ILLEGAL_VALUE));
    assert_eq!(a.write_register(addr("fault_command"), 1), Err(ILLEGAL_VALUE));
    // Still serving on the same connection, and a good write is taken.
    assert_eq!(a.read_input(0, 32).unwrap().len(), 32);
    assert_eq!(a.write_register(addr("k_z_setpoint"), 500), Ok(()));
    assert_eq!(a.read_holding(addr("k_z_setpoint"), 1), Ok(vec![500]));

    // 06: the first writer owns the outputs; a second one is refused, e-stop aside.
    let mut b = Raw::connect(gw.addr);
    assert_eq!(b.write_register(addr("heartbeat"), 7), Err(BUSY));
    assert_eq!(b.write_coil(addr("contactor0"), true), Err(BUSY));
    assert!(b.read_input(0, 10).is_ok(), "anyone reads");
    drop(a); // the owner disconnects: the outputs are free
    let t0 = std::time::Instant::now();
    while b.write_register(addr("heartbeat"), 8) == Err(BUSY) {
        assert!(t0.elapsed() < PATIENCE, "ownership never released");
        std::thread::sleep(Duration::from_millis(10));
    }

    // Garbage, bad MBAP lengths, slowloris and half-open connections are dropped.
    let mut g = Raw::connect(gw.addr);
    g.s.write_all(b"GET / HTTP/1.1\r\nHost: x\r\n\r\n").unwrap();
    assert!(g.closed_within(Duration::from_secs(5)), "garbage");
    for len in [0u16, 1, 300] {
        let mut m = Raw::connect(gw.addr);
        let mut f = vec![0, 1, 0, 0];
        f.extend(len.to_be_bytes());
        f.extend([1, 4, 0, 0, 0, 1]);
        m.s.write_all(&f).unwrap();
        assert!(m.closed_within(Duration::from_secs(5)), "MBAP length {len}");
    }
    let mut slow = Raw::connect(gw.addr);
    slow.s.write_all(&[0, 1, 0, 0, 0, 6, 1, 4]).unwrap(); // half a frame, then nothing
    assert!(slow.closed_within(Duration::from_secs(5)), "slowloris");
    let mut idle = Raw::connect(gw.addr);
    assert!(idle.closed_within(Duration::from_secs(5)), "a silent connection");

    // More than --max-clients (4): four are served, the fifth is refused. (b has been dropped
    // as idle meanwhile; wait until the gateway has counted it out.)
    assert!(b.closed_within(Duration::from_secs(5)), "b idle");
    std::thread::sleep(Duration::from_millis(100));
    let mut others: Vec<Raw> = (0..4).map(|_| Raw::connect(gw.addr)).collect();
    for o in &mut others {
        assert!(o.read_input(0, 2).is_ok());
    }
    let mut fifth = Raw::connect(gw.addr);
    assert!(fifth.closed_within(Duration::from_secs(5)), "the fifth client");
    assert!(others[0].read_input(0, 2).is_ok(), "the gateway still serves");
    drop(others);

    // The counters on the bus, and a node that noticed nothing.
    std::thread::sleep(Duration::from_millis(300));
    let st = hmi_status(&node.instance);
    let g = &st["gateway"];
    assert!(g["exceptions"].as_u64().unwrap() >= 16, "{g}");
    assert!(g["dropped"].as_u64().unwrap() >= 7, "{g}");
    assert_eq!(g["max_clients"], 4, "{g}");
    assert!(g["requests"].as_u64().unwrap() >= 25, "{g}");
    let s = status.latest().unwrap().expect("a status");
    assert_eq!(s.rejected_commands, 0);
    assert_eq!(s.run_state, 0, "stopped, untouched");
    assert!(node.running());
    node.interrupt();
    assert!(node.finish().status.success());
}

#[test]
fn fault_injection_needs_allow_faults_and_a_known_fault() {
    let mut node = NodeProc::start(&unique_instance("gw-faults"), &["--rt", "off"]);
    let bus = node.bus();
    let status = bus.status(8).unwrap();
    let gw = GatewayProc::start(&node.instance, &["--allow-faults"]);
    let mut c = Raw::connect(gw.addr);
    let past = bus::catalog::FAULT_KINDS as u16 + 1;
    assert_eq!(c.write_register(addr("fault_id"), past), Err(ILLEGAL_VALUE), "no fault {past}");
    assert_eq!(c.write_register(addr("fault_command"), 3), Err(ILLEGAL_VALUE));
    // U3 (id 3) at its default magnitude (NaN), then cleared.
    assert_eq!(c.write_register(addr("fault_id"), 3), Ok(()));
    assert_eq!(c.write_register(addr("fault_command"), 1), Ok(()));
    let t0 = std::time::Instant::now();
    while status.latest().unwrap().is_none_or(|s| s.fault_mask & (1 << 2) == 0) {
        assert!(t0.elapsed() < PATIENCE, "U3 never active");
        std::thread::sleep(Duration::from_millis(5));
    }
    // A magnitude the node refuses (U3 allows 0–2000 kg/m) is exception 03.
    let m = 5000.0f32.to_bits();
    let mut p = vec![0x10];
    p.extend(addr("fault_magnitude").to_be_bytes());
    p.extend([0, 2, 4]);
    p.extend(((m >> 16) as u16).to_be_bytes());
    p.extend((m as u16).to_be_bytes());
    assert!(c.call(&p).is_ok(), "the magnitude is stored");
    assert_eq!(c.write_register(addr("fault_command"), 1), Err(ILLEGAL_VALUE), "refused by the node");
    assert_eq!(c.write_register(addr("fault_command"), 2), Ok(()));
    // SIGTERM ends the gateway cleanly, with a client still connected.
    let mut gw = gw;
    gw.process.signal("-TERM");
    assert!(gw.process.wait_exit().success(), "{}", gw.process.stderr());
    node.interrupt();
    assert!(node.finish().status.success());
}
