//! Targeted faults through the gateways, with independent clients against a real node: `mbpoll`
//! injects TS on a channel and KW on one drive through the Modbus holding registers
//! (`fault_target`, `fault_position_m`), asyncua does the same through OPC UA's `InjectFault`
//! (`TS:v_n`, `KW:d1`), and the truth labels on the bus name each target. Bad targets get
//! exception 03 / BadInvalidArgument, from the gateway or as the node's verdict (a chain point
//! beyond the chain), and nothing is injected.

use crate::gateway_support;
use crate::node_support;

use bus::catalog::{CHANNEL_NAMES, FaultKind};
use bus::client::Subscription;
use bus::convert::{fault_code, fault_target};
use bus::wire::{FaultLabel, Truth};
use gateway_support::opcua::UaGateway;
use gateway_support::*;
use node_support::*;
use std::time::{Duration, Instant};

/// The wire's (and the registers') channel code of `name`: index + 1.
fn channel_code(name: &str) -> u16 {
    CHANNEL_NAMES.iter().position(|n| *n == name).expect("a catalogue channel") as u16 + 1
}

/// Waits for the truth label of `kind` to be active and satisfy `ok`.
fn label(truth: &Subscription<Truth>, kind: FaultKind, ok: impl Fn(&FaultLabel) -> bool) -> FaultLabel {
    let t0 = Instant::now();
    let mut last = None;
    loop {
        if let Some(t) = truth.latest().unwrap() {
            let l = t.faults[kind.index()];
            if l.kind == fault_code(kind)
                && l.active == 1
                && t.fault_mask & (1 << kind.index()) != 0
                && ok(&l)
            {
                return l;
            }
            last = Some(l);
        }
        assert!(t0.elapsed() < PATIENCE, "no active {kind} label as wanted; last {last:?}");
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// The kinds whose labels are set in the newest truth.
fn labelled(truth: &Subscription<Truth>) -> Vec<&'static str> {
    let t = truth.latest().unwrap().expect("a truth sample");
    t.faults
        .iter()
        .filter(|l| l.kind != 0)
        .map(|l| bus::catalog::CATALOGUE[usize::from(l.kind) - 1].id)
        .collect()
}

/// The 16-bit words of an f32, high word first, as mbpoll's values.
fn f32_words(x: f32) -> [String; 2] {
    [(x.to_bits() >> 16).to_string(), (x.to_bits() & 0xFFFF).to_string()]
}

#[test]
fn modbus_injects_a_channel_and_a_drive_fault_and_refuses_bad_targets() {
    let mut node = NodeProc::start(&unique_instance("gw-targets"), &["--rt", "off"]);
    let bus = node.bus();
    let truth = bus.truth(8).unwrap();
    let gw = GatewayProc::start(&node.instance, &["--allow-faults"]);
    let port = gw.port();
    let (id, target, command) = (addr("fault_id"), addr("fault_target"), addr("fault_command"));
    assert_eq!((addr("fault_magnitude"), addr("fault_position_m")), (id + 1, target + 1));
    assert_eq!(command + 1, target, "the block fault_id … fault_position_m is contiguous");
    let holding = |address: u16, values: &[&str]| {
        mbpoll(&port, &["-t", "4", "-r", &address.to_string()], values);
    };
    let refused = |address: u16, values: &[&str]| {
        let (ok, text) = mbpoll_try(&port, &["-t", "4", "-r", &address.to_string()], values);
        assert!(!ok && text.contains("Illegal data value"), "{values:?}: {text}");
    };

    // TS on v_n stuck at 0.5, in one block write: fault_id, magnitude, command, target,
    // position. The command acts after the target of the same write is stored.
    let [hi, lo] = f32_words(0.5);
    let ts = fault_code(FaultKind::SensorStuck).to_string();
    let v_n = channel_code("v_n").to_string();
    holding(id, &[&ts, &hi, &lo, "1", &v_n, "0", "0"]);
    let l = label(&truth, FaultKind::SensorStuck, |_| true);
    assert_eq!((u16::from(l.channel), l.magnitude), (channel_code("v_n"), 0.5), "{l:?}");
    assert_eq!(fault_target::text_of_label(&l), "v_n");

    // KW on drive 1 only (mask 2), at its default magnitude (NaN), register by register.
    let [nan_hi, nan_lo] = f32_words(f32::NAN);
    holding(id + 1, &[&nan_hi, &nan_lo]);
    holding(id, &[&fault_code(FaultKind::ContactorWelded).to_string()]);
    holding(target, &["2"]);
    holding(command, &["1"]);
    let l = label(&truth, FaultKind::ContactorWelded, |_| true);
    assert_eq!(l.drive_mask, 0b010, "{l:?}");
    assert_eq!(fault_target::text_of_label(&l), "d1");
    let read = mbpoll(&port, &["-t", "4", "-r", &target.to_string(), "-c", "1"], &[]);
    let stored = read.lines().find_map(|l| l.strip_prefix(&format!("[{target}]:"))).map(str::trim);
    assert_eq!(stored, Some("2"), "fault_target reads back: {read}");

    // Bad targets: a channel code past the catalogue's channels, a drive mask past the drives,
    // a chain fault without its tendon, a target on a fault that takes none; and a chain
    // point beyond the chain, which only the node can judge (its verdict, also exception 03).
    let before = labelled(&truth);
    let past_channels = (CHANNEL_NAMES.len() + 1).to_string();
    holding(id, &[&fault_code(FaultKind::SensorBias).to_string()]);
    holding(target, &[&past_channels]);
    refused(command, &["1"]);
    holding(id, &[&fault_code(FaultKind::ContactorFailedOpen).to_string()]);
    holding(target, &["8"]);
    refused(command, &["1"]);
    let [p_hi, p_lo] = f32_words(120.0);
    holding(id, &[&fault_code(FaultKind::ChainBreak).to_string(), &nan_hi, &nan_lo]);
    holding(target, &["0", &p_hi, &p_lo]);
    refused(command, &["1"]);
    holding(id, &[&fault_code(FaultKind::LowerGutterDust).to_string()]);
    holding(target, &["1"]);
    refused(command, &["1"]);
    let [far_hi, far_lo] = f32_words(99_999.0);
    holding(id, &[&fault_code(FaultKind::ChainJam).to_string()]);
    holding(target, &["1", &far_hi, &far_lo]);
    refused(command, &["1"]);
    std::thread::sleep(Duration::from_millis(50));
    assert_eq!(labelled(&truth), before, "nothing injected by a refused target");

    // CB on both tendons at 120 m is accepted and labelled with its point.
    holding(target, &["3", &p_hi, &p_lo]);
    holding(id, &[&fault_code(FaultKind::ChainBreak).to_string()]);
    holding(command, &["1"]);
    let l = label(&truth, FaultKind::ChainBreak, |_| true);
    assert_eq!(fault_target::text_of_label(&l), "both:120m");
    assert!(node.running());
    node.interrupt();
    assert!(node.finish().status.success());
}

#[test]
fn opcua_injects_targets_named_in_the_id_and_refuses_bad_ones() {
    let mut node = NodeProc::start(&unique_instance("ua-targets"), &["--rt", "off"]);
    let bus = node.bus();
    let truth = bus.truth(8).unwrap();
    let gw = UaGateway::start(&node.instance, &["--allow-faults"]);

    let t = gw.call_ok("InjectFault", &["TS:v_n", "0.5"]);
    let l = label(&truth, FaultKind::SensorStuck, |l| l.onset_tick >= t.saturating_sub(1));
    assert_eq!((u16::from(l.channel), l.magnitude), (channel_code("v_n"), 0.5), "{l:?}");
    gw.call_ok("InjectFault", &["KW:d1", "1.0"]);
    let l = label(&truth, FaultKind::ContactorWelded, |_| true);
    assert_eq!(l.drive_mask, 0b010, "{l:?}");
    let b = gw.client("browse", &[]);
    assert_eq!(b["values"]["Faults/Truth/TS/target"], "v_n", "{}", b["values"]);
    assert_eq!(b["values"]["Faults/Truth/KW/target"], "d1", "{}", b["values"]);

    // Refused by the gateway (the catalogue's grammar), then by the node (beyond the chain).
    let before = labelled(&truth);
    for (id, why) in [
        ("TB:speed", "TB target `speed` invalid"),
        ("TB", "TB needs a target"),
        ("KO:d3", "KO target `d3` invalid"),
        ("U2:d0", "U2 takes no target"),
        ("CB:middle:10m", "CB target `middle:10m` invalid"),
    ] {
        let (status, _, diag) = gw.call("InjectFault", &[id, "0.5"]);
        assert_eq!(status, "BadInvalidArgument", "{id}: {diag}");
        assert!(diag.starts_with(why), "{id}: {diag}");
    }
    let (status, _, diag) = gw.call("InjectFault", &["CJ:upper:99999m", "100"]);
    assert!(status.starts_with("Bad"), "{status}: {diag}");
    assert!(diag.starts_with("refused by the node") && diag.contains("invalid value"), "{diag}");
    std::thread::sleep(Duration::from_millis(50));
    assert_eq!(labelled(&truth), before, "nothing injected by a refused target");

    // ClearFault takes the id with or without its target.
    gw.call_ok("ClearFault", &["TS:v_n"]);
    gw.call_ok("ClearFault", &["KW"]);
    let t0 = Instant::now();
    while !labelled(&truth).is_empty() {
        assert!(t0.elapsed() < PATIENCE, "labels left: {:?}", labelled(&truth));
        std::thread::sleep(Duration::from_millis(5));
    }
    assert!(node.running());
    node.interrupt();
    assert!(node.finish().status.success());
}
