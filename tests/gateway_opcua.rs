//! End-to-end tests of the OPC UA gateway with real processes and an independent client: a real
//! node, the real `scraper-sim gateway opcua`, and asyncua (`tests/opcua_client.py`). The
//! client browses by browse name and reads units and ranges, subscribes at 50 ms while the
//! conveyor runs, calls Start, EStop (every contactor open on the tick of effect), Reset,
//! InjectFault (the truth labels show it) and ClearFault; runs the conveyor in remote control
//! through the writable variables and, killed, trips the watchdog; and gets the status code of
//! every bad input while the gateway goes on serving and the node notices nothing.

use crate::controller_support;
use crate::gateway_support;
use crate::node_support;

use bus::wire::*;
use controller_support::*;
use gateway_support::opcua::UaGateway;
use node_support::*;
use std::io::{Read, Write};
use std::net::TcpStream;
use std::process::Command;
use std::time::Duration;

const WATCHDOG_NS: u64 = 100_000_000;

fn gateway_bin(args: &[&str]) -> std::process::Output {
    bin().args(["gateway", "opcua"]).args(args).output().unwrap()
}

fn one_line_error(o: &std::process::Output) -> String {
    let e = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(e.trim_end().lines().count(), 1, "one line: {e}");
    e
}

#[test]
fn a_client_browses_reads_units_subscribes_and_calls_the_methods() {
    let mut node = NodeProc::start(&unique_instance("ua-tour"), &["--rt", "off"]);
    let bus = node.bus();
    let mut watch = Watch::new(&bus);
    let gw = UaGateway::start(&node.instance, &["--allow-faults"]);

    let b = gw.client("browse", &[]);
    let paths: Vec<&str> = b["paths"].as_array().unwrap().iter().map(|p| p.as_str().unwrap()).collect();
    for c in ["v_n_m_s", "m_gn_nm", "m_gp_nm", "f_max_n", "f_min_n", "k_z", "v_n_meas_m_s", "m_gn_meas_nm"] {
        assert!(paths.contains(&format!("Chain/{c}").as_str()), "Chain/{c} in {paths:?}");
    }
    for d in 0..3 {
        for v in
            ["current_a", "speed_rad_s", "me_nm", "contactor", "control_voltage", "trip", "thermal_fraction"]
        {
            assert!(paths.contains(&format!("Drives/Drive{d}/{v}").as_str()), "Drive{d}/{v}");
        }
    }
    for p in [
        "Plc/run_state",
        "Plc/control_mode",
        "Plc/estop_latched",
        "Plc/breaker_closed",
        "Plc/controller_alive",
        "Plc/tick",
        "Plc/Heartbeat",
        "Faults/active",
        "Faults/Truth/U2/active",
        "Health/lateness_p99_us",
        "Health/misses",
        "Start",
        "EStop",
        "InjectFault",
    ] {
        assert!(paths.contains(&p), "{p} in {paths:?}");
    }
    let unit =
        |p: &str| b["units"][p]["symbol"].as_str().unwrap_or_else(|| panic!("no unit on {p}")).to_owned();
    assert_eq!(unit("Chain/v_n_m_s"), "m/s");
    assert_eq!(unit("Chain/m_gn_nm"), "N·m");
    assert_eq!(unit("Chain/f_max_n"), "N");
    assert_eq!(unit("Drives/Drive1/current_a"), "A");
    assert_eq!(unit("Drives/Drive2/speed_rad_s"), "rad/s");
    assert_eq!(unit("Health/lateness_p99_us"), "µs");
    // UNECE "MTS" packed into UnitId, in the UNECE namespace.
    assert_eq!(b["units"]["Chain/v_n_m_s"]["unit_id"], 0x4D5453);
    assert_eq!(b["units"]["Chain/v_n_m_s"]["namespace"], "http://www.opcfoundation.org/UA/units/un/cefact");
    assert_eq!(b["analog_type"], "i=2368", "AnalogItemType");
    let r = b["ranges"]["Chain/k_z"].as_array().unwrap();
    assert!(r[0].as_f64().unwrap() <= 0.0 && r[1].as_f64().unwrap() >= 1.0, "{r:?}");
    let mut writable: Vec<&str> =
        b["writable"].as_array().unwrap().iter().map(|p| p.as_str().unwrap()).collect();
    writable.sort();
    assert_eq!(writable.len(), 7, "{writable:?}");
    assert!(
        writable
            .iter()
            .all(|w| w.ends_with("/contactor") || w.ends_with("/control_voltage") || *w == "Plc/Heartbeat")
    );
    assert_eq!(b["values"]["Plc/run_state"], "Stopped");
    assert_eq!(b["values"]["Plc/control_mode"], "local");

    // Start: accepted with its tick of effect; Running follows; data changes while it runs.
    let start = gw.call_ok("Start", &[]);
    let mut check = || (!node.running()).then(|| format!("node exited: {}", node.stderr()));
    watch.until("Running", &mut check, |s| s.run_state == RUNNING && s.tick > start);
    let s = gw.client("subscribe", &["--ms", "50", "--seconds", "1.5"]);
    assert!(s["speed_changes"].as_u64().unwrap() >= 5, "{s}");
    assert!(s["tick_changes"].as_u64().unwrap() >= 10, "{s}");
    assert!(s["speed_values"].as_u64().unwrap() >= 5, "{s}");

    // EStop: every contactor open on the tick of effect, closed the tick before.
    let t = gw.call_ok("EStop", &[]);
    watch.until("the e-stop", &mut check, |s| s.estop == 1 && s.tick >= t);
    let at = watch.since(t).next().expect("the status of the e-stop's tick");
    assert_eq!(at.tick, t);
    assert!(at.drives.iter().all(|d| d.contactor == 0), "contactors at the e-stop's tick: {at:?}");
    assert!(
        watch.since(t - 1).next().unwrap().drives.iter().all(|d| d.contactor == 1),
        "closed the tick before"
    );
    // Start while the e-stop is latched: the node's refusal, with its reason.
    let (status, _, why) = gw.call("Start", &[]);
    assert!(status.starts_with("Bad"), "{status}");
    assert!(!why.is_empty(), "a reason in the diagnostic info");
    let reset = gw.call_ok("Reset", &[]);
    watch.until("reset", &mut check, |s| s.estop == 0 && s.tick >= reset);

    // InjectFault: the truth labels show it, over OPC UA too; ClearFault removes it.
    let inj = gw.call_ok("InjectFault", &["U2", "0.5"]);
    let truth = bus.truth(64).unwrap();
    let t0 = std::time::Instant::now();
    loop {
        if let Some(tr) = truth.latest().unwrap()
            && tr.tick >= inj
            && tr.faults[1].active == 1
        {
            assert_eq!(tr.faults[1].magnitude, 0.5);
            break;
        }
        assert!(t0.elapsed() < PATIENCE, "the U2 label never showed");
        std::thread::sleep(Duration::from_millis(5));
    }
    let b = gw.client("browse", &[]);
    assert_eq!(b["values"]["Faults/Truth/U2/active"], true, "{}", b["values"]);
    assert_eq!(b["values"]["Faults/Truth/U2/magnitude"], 0.5);
    assert!(
        b["values"]["Faults/active"].as_str().unwrap().contains("U2"),
        "{}",
        b["values"]["Faults/active"]
    );
    gw.call_ok("ClearFault", &["U2"]);
    assert!(node.running());
    node.interrupt();
    assert!(node.finish().status.success());
}

#[test]
fn remote_control_through_the_writable_variables_and_a_killed_client_trips_the_watchdog() {
    let mut node = NodeProc::start(
        &unique_instance("ua-remote"),
        &["--control", "remote", "--rt", "off", "--watchdog", "100ms"],
    );
    let bus = node.bus();
    let mut watch = Watch::new(&bus);
    let gw = UaGateway::start(&node.instance, &[]);
    let mut ctl = gw.spawn_client("remote", &[], "ua-remote");
    let mut check = || (!node.running()).then(|| format!("node exited: {}", node.stderr()));
    watch.until("the client alive", &mut check, |s| s.controller_alive == 1);
    // The node tripped on its watchdog before a controller spoke: reset, over OPC UA.
    let reset = gw.call_ok("Reset", &[]);
    watch.until("reset", &mut check, |s| s.tick >= reset && s.drives.iter().all(|d| d.trip_code == 0));
    let running = watch.until("Running in remote control", &mut check, |s| {
        s.run_state == RUNNING && s.drives.iter().all(|d| d.contactor == 1 && d.trip_code == 0)
    });
    assert_eq!(running.control_mode, CONTROL_REMOTE);
    // Held for a while: the heartbeat keeps the watchdog fed.
    watch.until("half a second of running", &mut check, |s| s.tick > running.tick + 500);
    assert!(
        watch.since(running.tick).all(|s| s.drives.iter().all(|d| d.trip_code == 0)),
        "{}",
        ctl.describe()
    );
    let k = kill_and_trip(&mut node, &mut ctl, &mut watch, WATCHDOG_NS);
    eprintln!("client killed: last heartbeat tick {}, trip tick {}", k.last_heartbeat_tick, k.trip_tick);
    node.interrupt();
    assert!(node.finish().status.success());
}

/// Sends each of `garbage` on its own connection, all at once: whether the server closed each
/// (EOF or reset) within 10 s.
fn closes_on(port: u16, garbage: &[&[u8]]) -> Vec<bool> {
    let conns: Vec<TcpStream> = garbage
        .iter()
        .map(|bytes| {
            let mut s = TcpStream::connect(("127.0.0.1", port)).unwrap();
            s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
            let _ = s.write_all(bytes);
            s
        })
        .collect();
    conns
        .into_iter()
        .map(|mut s| {
            let mut buf = [0u8; 256];
            loop {
                match s.read(&mut buf) {
                    Ok(0) => return true,
                    Ok(_) => {} // an ERR message first is fine
                    Err(e)
                        if matches!(
                            e.kind(),
                            std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                        ) =>
                    {
                        return false;
                    }
                    Err(_) => return true,
                }
            }
        })
        .collect()
}

#[test]
fn every_bad_input_gets_its_status_code_and_neither_the_server_nor_the_node_notices() {
    let mut node = NodeProc::start(&unique_instance("ua-bad"), &["--rt", "off"]);
    let bus = node.bus();
    let status = bus.status(8).unwrap();
    let gw = UaGateway::start(
        &node.instance,
        &["--allow-faults", "--max-sessions", "3", "--max-subscriptions", "2"],
    );

    let r = gw.client("bad", &[]);
    assert_eq!(r["write_read_only"], "BadNotWritable", "{r}");
    assert_eq!(r["write_unit_property"], "BadNotWritable", "{r}");
    assert_eq!(r["write_wrong_type"], "BadTypeMismatch", "{r}");
    assert_eq!(r["heartbeat_as_double"], "BadTypeMismatch", "{r}");
    assert_eq!(r["inject_unknown_id"][0], "BadInvalidArgument", "{r}");
    assert!(r["inject_unknown_id"][1].as_str().unwrap().contains("unknown fault id"), "{r}");
    assert_eq!(r["inject_out_of_range"][0], "BadInvalidArgument", "{r}");
    assert!(r["inject_out_of_range"][1].as_str().unwrap().contains("outside"), "{r}");
    assert_eq!(r["inject_wrong_type"], "BadTypeMismatch", "{r}");
    assert_eq!(r["set_load_out_of_range"], "BadInvalidArgument", "{r}");
    assert_eq!(r["too_many_subscriptions"], "BadTooManySubscriptions", "{r}");
    assert_eq!(r["subscriptions_granted"], 2, "{r}");
    assert_eq!(r["owner_writes"], "Good", "{r}");
    assert_eq!(r["second_writer"], "BadUserAccessDenied", "{r}");
    assert_eq!(r["after_the_owner_left"], "Good", "the owner's closed session released the outputs: {r}");
    let s = gw.client("sessions", &["10"]);
    assert_eq!(s["granted"], 3, "{s}");
    assert_eq!(s["refused"], "BadTooManySessions", "{s}");
    // The gateway's counters on the bus, as scraper-hmi shows them.
    // (published every 100 ms: wait for the sessions just opened to show)
    let t0 = std::time::Instant::now();
    let g = loop {
        let g = gateway_support::hmi_status(&node.instance)["gateway"].clone();
        if g["connections"].as_u64().unwrap_or(0) >= 5 || t0.elapsed() > Duration::from_secs(10) {
            break g;
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    assert_eq!(g["protocol"], "opcua", "{g}");
    assert!(g["exceptions"].as_u64().unwrap() >= 9, "{g}");
    assert!(g["connections"].as_u64().unwrap() >= 5, "sessions since start: {g}");
    assert_eq!(g["max_clients"], 3, "{g}");

    // Garbage on the socket: dropped (the connection closes), and the server goes on.
    let mut huge_hello = b"HELF".to_vec();
    huge_hello.extend(u32::MAX.to_le_bytes());
    let mut half_hello = b"HELF".to_vec();
    half_hello.extend(32u32.to_le_bytes());
    half_hello.extend([0u8; 8]); // cut short: closed at the hello timeout
    let http: &[u8] = b"GET / HTTP/1.1\r\nHost: x\r\n\r\n";
    let closed = closes_on(gw.port(), &[http, &[0xFF; 4096], &huge_hello, &half_hello]);
    assert_eq!(closed, [true; 4], "an HTTP request, random bytes, a 4 GiB hello, half a hello");
    let b = gw.client("browse", &[]);
    assert_eq!(b["values"]["Plc/run_state"], "Stopped", "still serving");

    // Without --allow-faults the fault methods are not executable.
    let plain = UaGateway::start(&node.instance, &[]);
    let (st, _, _) = plain.call("InjectFault", &["U2", "0.5"]);
    assert_eq!(st, "BadUserAccessDenied");

    // The node noticed nothing: still stepping, no trips, no rejected commands.
    let before = status.latest().unwrap().expect("a status");
    std::thread::sleep(Duration::from_millis(200));
    let after = status.latest().unwrap().expect("a status");
    assert!(after.tick > before.tick + 50, "the node kept stepping");
    assert!(after.drives.iter().all(|d| d.trip_code == 0), "{after:?}");
    assert_eq!(after.rejected_commands, 0);
    assert!(node.running());
    node.interrupt();
    assert!(node.finish().status.success());
}

#[test]
fn bad_options_users_and_the_loopback_rule() {
    // Not loopback, no users, no certificate: refused in one line, exit 2.
    let o = gateway_bin(&["--instance", "ua-none", "--listen", "opc.tcp://0.0.0.0:0"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(one_line_error(&o).contains("not loopback"));
    for bad in ["127.0.0.1:4840", "opc.tcp://127.0.0.1", "opc.tcp://host.example:4840"] {
        let o = gateway_bin(&["--instance", "ua-none", "--listen", bad]);
        assert_eq!(o.status.code(), Some(2), "{bad}");
        assert!(one_line_error(&o).contains("--listen"), "{bad}");
    }
    let dir = std::env::temp_dir().join(format!("scraper-ua-users-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad_users = dir.join("bad.toml");
    std::fs::write(&bad_users, "[[user]]\nname = \"op\"\npassword_hash = \"plain\"\n").unwrap();
    let o = gateway_bin(&["--instance", "ua-none", "--users", bad_users.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(one_line_error(&o).contains("password_hash of op"));
    let o =
        gateway_bin(&["--instance", "ua-none", "--cert", "/nonexistent.der", "--key", "/nonexistent.pem"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(one_line_error(&o).contains("--cert"));

    // --hash-password, then a users file: a wildcard address passes the rule (no node: exit 3).
    let mut h = bin()
        .args(["gateway", "opcua", "--hash-password"])
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    h.stdin.take().unwrap().write_all(b"s3cret\n").unwrap();
    let hash = String::from_utf8(h.wait_with_output().unwrap().stdout).unwrap();
    assert!(hash.starts_with("pbkdf2-sha256$"), "{hash}");
    let users = dir.join("users.toml");
    std::fs::write(&users, format!("[[user]]\nname = \"op\"\npassword_hash = \"{}\"\n", hash.trim()))
        .unwrap();
    let users = users.to_str().unwrap();
    let o = gateway_bin(&[
        "--instance",
        &unique_instance("ua-nonode"),
        "--listen",
        "opc.tcp://0.0.0.0:0",
        "--users",
        users,
    ]);
    assert_eq!(o.status.code(), Some(3), "{}", String::from_utf8_lossy(&o.stderr));
    one_line_error(&o);

    // With users, sessions log in; anonymous ones and wrong passwords are refused.
    let mut node = NodeProc::start(&unique_instance("ua-users"), &["--rt", "off"]);
    let _bus = node.bus();
    let gw = UaGateway::start(&node.instance, &["--users", users]);
    let b = gw.client("browse", &["--user", "op", "--password", "s3cret"]);
    assert_eq!(b["values"]["Plc/run_state"], "Stopped");
    for extra in [&[][..], &["--user", "op", "--password", "wrong"][..]] {
        let o = gw.client_cmd("browse", extra).output().unwrap();
        assert_eq!(o.status.code(), Some(1), "{extra:?}: {}", String::from_utf8_lossy(&o.stdout));
    }
    drop(gw);

    // A certificate on a wildcard address: only signed and encrypted endpoints, no policy None.
    let (cert, key) = (dir.join("cert.der"), dir.join("key.pem"));
    let o = Command::new("openssl")
        .args(["req", "-x509", "-newkey", "rsa:2048", "-nodes", "-days", "2", "-subj", "/CN=scraper-sim"])
        .args(["-outform", "DER", "-keyout", key.to_str().unwrap(), "-out", cert.to_str().unwrap()])
        .output()
        .expect("openssl (scripts/test.sh installs it)");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let pki = dir.join("pki");
    let mut cmd = bin();
    cmd.args(["gateway", "opcua", "--instance", &node.instance, "--listen", "opc.tcp://0.0.0.0:0"]).args([
        "--cert",
        cert.to_str().unwrap(),
        "--key",
        key.to_str().unwrap(),
        "--pki-dir",
        pki.to_str().unwrap(),
    ]);
    let mut secure = ChildProc::spawn(&mut cmd, &format!("scraper-ua-cert-{}", std::process::id()));
    let t0 = std::time::Instant::now();
    let port = loop {
        if let Some(p) = secure.stdout().split_whitespace().find_map(|w| w.strip_prefix("opc.tcp://0.0.0.0:"))
        {
            break p.to_owned();
        }
        assert!(
            secure.running() && t0.elapsed() < PATIENCE,
            "the gateway did not come up: {}",
            secure.stderr()
        );
        std::thread::sleep(Duration::from_millis(10));
    };
    let o = Command::new(venv_python())
        .arg(repo().join("tests/opcua_client.py"))
        .args(["endpoints", "--url", &format!("opc.tcp://127.0.0.1:{port}"), "--instance", &node.instance])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let eps: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let eps = eps["endpoints"].as_array().unwrap();
    assert_eq!(eps.len(), 6, "{eps:?}");
    assert!(eps.iter().all(|e| e["policy"] != "None" && e["mode"] != "None_"), "{eps:?}");
    assert!(eps.iter().any(|e| e["policy"] == "Basic256Sha256" && e["mode"] == "SignAndEncrypt"), "{eps:?}");
    secure.kill();
    let _ = std::fs::remove_dir_all(&dir);
    node.interrupt();
    assert!(node.finish().status.success());
}
