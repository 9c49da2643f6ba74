//! End-to-end tests of the Modbus TCP gateway with real processes and real clients: a real node
//! in remote control, the real `scraper-sim gateway modbus`, the example PLC program on pymodbus
//! (start, S8, stop; a kill trips the drives on the watchdog), `mbpoll` (reads v_n, writes the
//! e-stop coil, which opens every contactor on the tick it reaches the node; an out-of-map read
//! gets exception 02), and every bad input of the issue, refused or dropped and counted, with the
//! gateway still serving and the node undisturbed.

use crate::controller_support;
use crate::gateway_support;
use crate::node_support;

use bus::wire::*;
use controller_support::*;
use gateway_support::*;
use node_support::*;
use std::process::Command;
use std::time::Duration;

const WATCHDOG_NS: u64 = 100_000_000;

fn remote_node(tag: &str, extra: &[&str]) -> NodeProc {
    let mut args = vec!["--control", "remote", "--rt", "off", "--watchdog", "100ms"];
    args.extend_from_slice(extra);
    NodeProc::start(&unique_instance(tag), &args)
}

#[test]
fn the_map_is_in_range_and_the_plc_program_uses_its_addresses() {
    let m = map();
    assert!(m.len() > 60, "{} entries", m.len());
    for (name, (_, a)) in &m {
        assert!(*a < 1024, "{name} at {a}");
    }
    for name in
        ["v_n_m_s", "m_gn_nm", "m_gp_nm", "i0_a", "i2_a", "w0_rad_s", "k_z", "i0_meas_a", "v_n_m_s_f32"]
    {
        assert_eq!(m[name].0, "input_register", "{name}");
    }
    assert_eq!(m["estop"].0, "coil");
    assert_eq!(m["heartbeat"].0, "holding_register");
    let o = Command::new(venv_python())
        .arg(repo().join("examples/plc/scan_loop.py"))
        .arg("--print-addresses")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let used: serde_json::Map<String, serde_json::Value> = serde_json::from_slice(&o.stdout).unwrap();
    for (name, a) in used {
        assert_eq!(u64::from(addr(&name)), a.as_u64().unwrap(), "scan_loop.py's address of {name}");
    }
    let csv = bin().args(["gateway", "modbus", "--print-map", "--csv"]).output().unwrap();
    let csv = String::from_utf8(csv.stdout).unwrap();
    assert_eq!(csv.lines().next(), Some("name,table,address,reference,type,scale,unit,access,description"));
    assert_eq!(csv.lines().count(), m.len() + 1);
}

#[test]
fn the_plc_program_starts_runs_s8_and_stops_through_the_gateway() {
    let mut node = remote_node("gw-s8", &[]);
    let bus = node.bus();
    let mut watch = Watch::new(&bus);
    let gw = GatewayProc::start(&node.instance, &[]);
    let mut plc = plc(&gw.port(), "s8");
    let inst = node.instance.clone();
    let mut check = || (!node.running()).then(|| format!("node exited: {}", node.stderr()));
    watch.until("the PLC alive", &mut check, |s| s.controller_alive == 1);
    hmi(&inst, &["reset"]);
    watch.until("stopped without trips", &mut check, |s| {
        s.run_state == STOPPED && s.drives.iter().all(|d| d.trip_code == 0)
    });
    let t0 = hmi(&inst, &["scenario", "run", "S8"])["tick"].as_u64().unwrap();
    let running = watch.until("Running", &mut check, |s| s.run_state == RUNNING && s.tick > t0);
    // S8: off at 34 s, then the chain runs down.
    let stopped =
        watch.until("stopped after S8's off", &mut check, |s| s.tick > t0 + 34_000 && s.run_state == STOPPED);
    let seen: Vec<&Status> = watch.since(t0).take_while(|s| s.tick <= stopped.tick).collect();
    assert!(
        seen.iter().all(|s| s.drives.iter().all(|d| d.trip_code == 0)),
        "a trip during S8\n{}",
        plc.describe()
    );
    let max_kz = seen.iter().map(|s| s.k_z).fold(0.0, f64::max);
    assert!(max_kz > 0.9, "S8 loaded the conveyor to k_z {max_kz}");
    assert!(
        seen.iter().filter(|s| s.tick > running.tick && s.tick < t0 + 33_000).all(|s| s.run_state == RUNNING)
    );
    let actions = plc.actions();
    let at = |name: &str| {
        actions
            .iter()
            .find(|a| a["action"] == name)
            .unwrap_or_else(|| panic!("no {name}: {actions:?}"))
            .clone()
    };
    let aux = at("close_aux")["tick"].as_u64().unwrap();
    let mains = at("close_mains");
    assert!(mains["tick"].as_u64().unwrap() >= aux + 500, "{mains} after aux at {aux}");
    assert!(mains["aux_current_a"].as_f64().unwrap() < 2.0 * 268.0, "{mains}");
    assert_eq!(at("open_all")["cause"], "operator");
    plc.interrupt();
    assert!(plc.wait_exit().success(), "{}", plc.describe());
    let st = hmi_status(&inst);
    assert!(st["gateway"]["requests"].as_u64().unwrap() > 10_000, "{st}");
    assert_eq!(st["gateway"]["exceptions"], 0, "{st}");
    assert_eq!(st["rejected_commands"], 0, "{st}");
    node.interrupt();
    assert!(node.finish().status.success());
}

#[test]
fn a_killed_plc_trips_by_the_watchdog_and_mbpoll_reads_v_n_and_writes_the_estop_coil() {
    let mut node = remote_node("gw-kill", &[]);
    let bus = node.bus();
    let mut watch = Watch::new(&bus);
    let events = bus.events(1024).unwrap();
    let gw = GatewayProc::start(&node.instance, &[]);
    let mut plc = plc(&gw.port(), "kill");
    let held = start_and_hold(&mut node, &mut plc, &mut watch, 1.0);

    // mbpoll (1-based unless -0): v_n as int16 (mm/s) while running at about 1.2 m/s.
    let v = mbpoll(&gw.port(), &["-t", "3", "-r", &addr("v_n_m_s").to_string(), "-c", "1"], &[]);
    let mm_s: i64 = v
        .lines()
        .find_map(|l| l.strip_prefix(&format!("[{}]:", addr("v_n_m_s"))))
        .unwrap_or_else(|| panic!("{v}"))
        .trim()
        .parse()
        .unwrap();
    assert!((1100..1300).contains(&mm_s), "v_n {mm_s} mm/s: {v}");
    let (_, bad) = mbpoll_try(&gw.port(), &["-t", "3", "-r", "1000", "-c", "1"], &[]);
    assert!(bad.contains("Illegal data address"), "{bad}");

    // The e-stop coil from mbpoll (not the owner): every contactor open on its tick of effect.
    mbpoll(&gw.port(), &["-t", "0", "-r", &addr("estop").to_string()], &["1"]);
    let mut estop_tick = None;
    let mut check = || (!node.running()).then(|| node.stderr());
    watch.until("the e-stop", &mut check, |s| s.estop == 1);
    while let Some(e) = events.try_recv().unwrap() {
        if e.kind == EVENT_ESTOP && e.accepted == 1 {
            estop_tick = Some(e.tick);
        }
    }
    let t = estop_tick.expect("an accepted e-stop event");
    assert!(t > held.held_until);
    let at = watch.since(t).next().expect("the status of the e-stop's tick");
    assert_eq!(at.tick, t);
    assert!(at.drives.iter().all(|d| d.contactor == 0), "contactors at the e-stop's tick: {at:?}");
    assert!(
        watch.since(t - 1).next().unwrap().drives.iter().all(|d| d.contactor == 1),
        "closed the tick before"
    );

    // Reset, start again through the PLC, then SIGKILL it: the watchdog trips every drive.
    watch.until("the PLC opened everything", &mut check, |s| s.controller_alive == 1);
    std::thread::sleep(Duration::from_millis(1200)); // the restart lockout
    let _held = start_and_hold(&mut node, &mut plc, &mut watch, 1.0);
    let k = kill_and_trip(&mut node, &mut plc, &mut watch, WATCHDOG_NS);
    eprintln!(
        "PLC killed: last heartbeat tick {}, trip tick {}, {:.1} ms wall",
        k.last_heartbeat_tick,
        k.trip_tick,
        k.wall_to_trip_ns as f64 / 1e6
    );
    node.interrupt();
    assert!(node.finish().status.success());
}
