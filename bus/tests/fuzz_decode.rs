//! Fuzzing (proptest) of what arrives from the bus: `HmiRequest` and `ControlCommand` built field
//! by field from arbitrary bytes — every bit pattern, NaN and ±inf floats, random codes — go
//! through the node's validation (`convert::hmi_action`, `convert::control_frame`).
//!
//! Properties: validation never panics; every rejection has a reason (and the reply the node
//! would send carries it); every accepted command, applied to a running `Simulation` for a few
//! ticks, leaves every output — and what the node would publish from it — finite, with no
//! numerical fault in the plant.
//!
//! `PROPTEST_CASES=N` runs N cases per property instead of the default.

use bus::convert::{self, HmiAction};
use bus::wire::*;
use proptest::prelude::*;
use proptest::strategy::ValueTree;
use sim_core::command::{Command, ControlMode};
use sim_core::{Inputs, Outputs, Params, Simulation};
use std::sync::OnceLock;

fn cases(default: u32) -> ProptestConfig {
    let cases = std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(default);
    ProptestConfig { cases, failure_persistence: None, ..ProptestConfig::default() }
}

/// Reads the fields of a `#[repr(C)]` payload in order from raw bytes (as they would lie in
/// shared memory; native endianness).
struct Bytes<'a>(&'a [u8]);

impl Bytes<'_> {
    fn take<const N: usize>(&mut self) -> [u8; N] {
        let (head, tail) = self.0.split_at(N);
        self.0 = tail;
        head.try_into().unwrap()
    }
    fn u64(&mut self) -> u64 {
        u64::from_ne_bytes(self.take())
    }
    fn u32(&mut self) -> u32 {
        u32::from_ne_bytes(self.take())
    }
    fn f64(&mut self) -> f64 {
        f64::from_ne_bytes(self.take())
    }
}

fn hmi_from_bytes(b: &[u8]) -> HmiRequest {
    let mut r = Bytes(b);
    HmiRequest {
        request_id: r.u64(),
        expires_unix_ns: r.u64(),
        kind: r.u32(),
        flags: r.u32(),
        f64_args: [r.f64(), r.f64(), r.f64(), r.f64()],
        u64_args: [r.u64(), r.u64(), r.u64(), r.u64()],
        text: r.take(),
    }
}

fn control_from_bytes(b: &[u8]) -> ControlCommand {
    let mut r = Bytes(b);
    ControlCommand {
        for_tick: r.u64(),
        heartbeat: r.u64(),
        control_voltage: r.take(),
        contactor: r.take(),
        _pad: r.take(),
        operator_request: r.u32(),
        _pad2: r.u32(),
    }
}

/// Any bit pattern of the payload.
fn raw_hmi() -> impl Strategy<Value = HmiRequest> {
    prop::collection::vec(any::<u8>(), size_of::<HmiRequest>()).prop_map(|b| hmi_from_bytes(&b))
}

fn raw_control() -> impl Strategy<Value = ControlCommand> {
    prop::collection::vec(any::<u8>(), size_of::<ControlCommand>()).prop_map(|b| control_from_bytes(&b))
}

/// Floats around the edges of every range the node checks, and every class of f64.
fn edgy_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        3 => prop::sample::select(vec![
            0.0, -0.0, 1.0, -1.0, 0.5, 1.5, 2.0, 2.0000000000000004, 5.0, 500.0, 1000.0, 1000.0000000000001,
            2000.0, 1e-300, 5e-324, -5e-324, f64::MIN_POSITIVE, f64::MAX, f64::MIN, f64::EPSILON,
            f64::NAN, -f64::NAN, f64::INFINITY, f64::NEG_INFINITY,
        ]),
        2 => -10.0f64..2100.0,
        1 => any::<f64>(),
        1 => any::<u64>().prop_map(f64::from_bits),
    ]
}

/// Integers around the edges of every range the node checks.
fn edgy_u64() -> impl Strategy<Value = u64> {
    prop_oneof![
        3 => 0u64..=10,
        2 => prop::sample::select(vec![
            MAX_FAULT_TIME_NS - 1, MAX_FAULT_TIME_NS, MAX_FAULT_TIME_NS + 1,
            sim_core::simulation::MAX_RAMP_NS, sim_core::simulation::MAX_RAMP_NS + 1,
            u64::MAX, u64::MAX - 1, u64::from(u32::MAX), 1 << 63, 1_000_000, 500_000_000,
        ]),
        2 => 0u64..5_000_000_000,
        1 => any::<u64>(),
    ]
}

/// Requests whose codes and arguments are near the valid ones (random bytes rarely are).
fn shaped_hmi() -> impl Strategy<Value = HmiRequest> {
    prop_oneof![3 => near_valid_hmi(), 1 => fault_hmi(), 1 => load_hmi()]
}

/// Fault injections with a kind, magnitude, onset, duration and ramp mostly in range.
fn fault_hmi() -> impl Strategy<Value = HmiRequest> {
    let time = prop_oneof![3 => 0u64..200_000_000, 1 => edgy_u64()];
    (
        0u64..=9,
        (0u32..4, 0u32..9).prop_map(|(f, m)| f | (m << 8)),
        prop_oneof![1 => edgy_f64(), 2 => 0.0f64..1000.0],
        time.clone(),
        time.clone(),
        time,
    )
        .prop_map(|(kind, flags, magnitude, onset, duration, ramp)| {
            let mut r = HmiRequest { kind: HMI_INJECT_FAULT, flags, ..Default::default() };
            r.f64_args[0] = magnitude;
            r.u64_args = [kind, onset, duration, ramp];
            r
        })
}

/// Load ramps with a target and ramp time mostly in range.
fn load_hmi() -> impl Strategy<Value = HmiRequest> {
    (prop_oneof![1 => edgy_f64(), 2 => 0.0f64..=2.0], prop_oneof![2 => 0u64..100_000_000, 1 => edgy_u64()])
        .prop_map(|(target, ramp)| HmiRequest::set_load(target, ramp))
}

fn near_valid_hmi() -> impl Strategy<Value = HmiRequest> {
    let kind = prop_oneof![4 => 0u32..=16, 1 => any::<u32>()];
    let flags = prop_oneof![
        3 => (0u32..4, 0u32..16).prop_map(|(f, m)| f | (m << 8)),
        1 => any::<u32>(),
    ];
    let text = prop_oneof![
        Just([0u8; HMI_TEXT_LEN]),
        "/tmp/[a-z]{1,12}\\.snap".prop_map(|s| fixed_text(&s)),
        prop::collection::vec(any::<u8>(), HMI_TEXT_LEN).prop_map(|v| v.try_into().unwrap()),
    ];
    (any::<u64>(), kind, flags, prop::array::uniform4(edgy_f64()), prop::array::uniform4(edgy_u64()), text)
        .prop_map(|(request_id, kind, flags, f64_args, u64_args, text)| HmiRequest {
            request_id,
            expires_unix_ns: request_id,
            kind,
            flags,
            f64_args,
            u64_args,
            text,
        })
}

fn hmi_request() -> impl Strategy<Value = HmiRequest> {
    prop_oneof![1 => raw_hmi(), 3 => shaped_hmi()]
}

fn shaped_control() -> impl Strategy<Value = ControlCommand> {
    let switch = prop_oneof![6 => 0u8..=1, 1 => any::<u8>()];
    (
        prop_oneof![Just(FOR_NEXT_TICK), any::<u64>(), 0u64..5000],
        any::<u64>(),
        prop::array::uniform3(switch.clone()),
        prop::array::uniform3(switch),
        any::<[u8; 2]>(),
        prop_oneof![0u32..4, any::<u32>()],
        any::<u32>(),
    )
        .prop_map(|(for_tick, heartbeat, control_voltage, contactor, _pad, operator_request, _pad2)| {
            ControlCommand { for_tick, heartbeat, control_voltage, contactor, _pad, operator_request, _pad2 }
        })
}

fn control_command() -> impl Strategy<Value = ControlCommand> {
    prop_oneof![1 => raw_control(), 3 => shaped_control()]
}

/// Steps `sim` `n` ticks with `first` on the first.
fn run(sim: &mut Simulation, first: &[Command], n: usize) {
    sim.step(&Inputs { commands: first });
    for _ in 1..n {
        sim.step(&Inputs::default());
    }
}

/// The conveyor running loaded in local control, 1.5 s after its start (built once).
fn running_local() -> &'static Simulation {
    static SIM: OnceLock<Simulation> = OnceLock::new();
    SIM.get_or_init(|| {
        let mut sim = Simulation::new(Params::joy_bls(), 3);
        run(&mut sim, &[Command::Start { order: None }], 1000);
        run(&mut sim, &[Command::SetLoad { target: 1.0, ramp_ns: 100_000_000 }], 500);
        sim
    })
}

/// The conveyor running under a remote controller that closed every drive (built once).
fn running_remote() -> &'static Simulation {
    static SIM: OnceLock<Simulation> = OnceLock::new();
    SIM.get_or_init(|| {
        let mut sim = Simulation::new(Params::joy_bls(), 4);
        run(&mut sim, &[Command::SetControlMode(ControlMode::Remote)], 1);
        let all_on = convert::control_frame(&ControlCommand::all(FOR_NEXT_TICK, 1, true)).unwrap();
        run(&mut sim, &[Command::Control(all_on)], 1500);
        sim
    })
}

/// Every float the model produced, and every float the node would publish from it, is finite;
/// the plant met no numerical fault.
fn check_outputs(sim: &Simulation) -> Result<(), TestCaseError> {
    let o: &Outputs = sim.outputs();
    let mut floats = vec![
        ("k_z", o.k_z),
        ("v_n_m_s", o.v_n_m_s),
        ("m_gn_nm", o.m_gn_nm),
        ("m_gp_nm", o.m_gp_nm),
        ("spring_force_max_n", o.spring_force_max_n),
        ("spring_force_min_n", o.spring_force_min_n),
    ];
    for d in 0..DRIVES {
        floats.extend([
            ("motor_torque_nm", o.motor_torque_nm[d]),
            ("current_a", o.current_a[d]),
            ("motor_speed_rad_s", o.motor_speed_rad_s[d]),
            ("thermal_fraction", o.thermal_fraction[d]),
        ]);
    }
    floats.extend(o.measured.iter().map(|v| ("measured", *v)));
    floats.extend(o.truth.iter().map(|v| ("truth", *v)));
    let truth = convert::truth(o, sim.faults(), sim.tick_ns());
    for f in &truth.faults {
        floats.extend([("fault magnitude", f.magnitude), ("fault effect", f.effect)]);
    }
    let sample = convert::sample(o, 0);
    floats.extend(sample.channels().iter().map(|v| ("sample", *v)));
    let mut status = Status::default();
    convert::fill_status(&mut status, o);
    floats.push(("status k_z", status.k_z));
    for d in &status.drives {
        floats.extend([
            ("status trip value", d.trip_value),
            ("status thermal", d.thermal_fraction),
            ("status current", d.current_a),
            ("status speed", d.motor_speed_rad_s),
        ]);
    }
    if let Some((name, v)) = floats.iter().find(|(_, v)| !v.is_finite()) {
        return Err(TestCaseError::fail(format!("tick {}: {name} = {v}", o.tick)));
    }
    prop_assert!(!o.numerical_fault, "tick {}: numerical fault in the plant", o.tick);
    Ok(())
}

/// A rejection has a reason in words, a code, and the reply the node sends carries both.
fn check_rejection(e: &convert::WireError, request_id: u64) -> Result<(), TestCaseError> {
    let why = e.to_string();
    prop_assert!(!why.trim().is_empty(), "empty reason for {e:?}");
    prop_assert!(!why.contains(['\n', '\r']), "reason not one line: {why:?}");
    prop_assert!(e.code() != 0, "{e:?} has code 0 (= accepted)");
    let reply = convert::reply(request_id, 42, Err((e.code(), 0.0, e)));
    prop_assert_eq!(reply.accepted, 0);
    prop_assert_eq!(reply.reason_code, e.code());
    prop_assert_eq!(reply.request_id, request_id);
    let text = reply.reason_text();
    prop_assert!(!text.is_empty(), "the reply lost the reason of {e:?}");
    Ok(())
}

/// The reply's reason, cut to [`REASON_LEN`] bytes, is the start of the full reason.
fn check_reply_is_a_prefix(e: &convert::WireError) -> Result<(), TestCaseError> {
    let why = e.to_string();
    let text = convert::reply(0, 0, Err((e.code(), 0.0, e))).reason_text();
    prop_assert!(why.starts_with(&text), "the reply's reason {text:?} is not a prefix of {why:?}");
    Ok(())
}

/// Validates `req` at the simulation's time; an accepted command goes into `cmds`.
fn validate(req: &HmiRequest, now_ns: u64, cmds: &mut Vec<Command>) -> Result<(), TestCaseError> {
    match convert::hmi_action(req, now_ns) {
        Err(e) => check_rejection(&e, req.request_id)?,
        Ok(HmiAction::Command(c)) => {
            if let Command::InjectFault(spec) = c {
                // What the node accepts, the model's own check accepts too.
                prop_assert!(spec.validate().is_ok(), "{spec:?}: {:?}", spec.validate());
            }
            prop_assert_ne!(convert::command_event_kind(&c), 0);
            cmds.push(c);
        }
        Ok(_) => {}
    }
    Ok(())
}

proptest! {
    #![proptest_config(cases(512))]

    /// Any request, at any plausible sim time (up to 2^62 ns, 146 years): never a panic, every
    /// rejection with a reason.
    #[test]
    fn any_hmi_request_is_validated_without_panic(req in hmi_request(), now_ns in 0u64..(1 << 62)) {
        let mut cmds = Vec::new();
        validate(&req, now_ns, &mut cmds)?;
    }

    /// Any control command: never a panic; a rejection names the field and what is allowed.
    #[test]
    fn any_control_command_is_validated_without_panic(cmd in control_command()) {
        match convert::control_frame(&cmd) {
            Err(e) => {
                check_rejection(&e, 0)?;
                prop_assert!(e.to_string().contains("allowed 0 or 1"), "{e}");
            }
            Ok(f) => {
                for d in 0..DRIVES {
                    prop_assert_eq!(u8::from(f.drives[d].control_voltage_on), cmd.control_voltage[d]);
                    prop_assert_eq!(u8::from(f.drives[d].contactor_closed), cmd.contactor[d]);
                }
                prop_assert_eq!(f.operator_request, cmd.operator_request);
            }
        }
    }

    /// Accepted operator requests, one per tick on the running conveyor, then 40 ticks: the
    /// plant stays finite.
    #[test]
    fn accepted_hmi_requests_leave_the_plant_finite(reqs in prop::collection::vec(shaped_hmi(), 1..6)) {
        let mut sim = running_local().clone();
        for req in &reqs {
            let mut cmds = Vec::new();
            validate(req, sim.now_ns(), &mut cmds)?;
            sim.step(&Inputs { commands: &cmds });
            check_outputs(&sim)?;
        }
        for _ in 0..40 {
            sim.step(&Inputs::default());
            check_outputs(&sim)?;
        }
    }

    /// Accepted controller frames, one per tick on the conveyor under remote control, then 40
    /// ticks: the plant stays finite.
    #[test]
    fn accepted_control_frames_leave_the_plant_finite(cmds in prop::collection::vec(control_command(), 1..6)) {
        let mut sim = running_remote().clone();
        for c in &cmds {
            let batch: Vec<Command> = convert::control_frame(c).map(Command::Control).into_iter().collect();
            sim.step(&Inputs { commands: &batch });
            check_outputs(&sim)?;
        }
        for _ in 0..40 {
            sim.step(&Inputs::default());
            check_outputs(&sim)?;
        }
    }
}

proptest! {
    #![proptest_config(cases(512))]

    /// A long reason is cut at a character boundary, never garbled.
    #[test]
    fn a_cut_reason_is_a_prefix_of_the_full_one(req in hmi_request(), now_ns in 0u64..(1 << 62)) {
        if let Err(e) = convert::hmi_action(&req, now_ns) {
            check_reply_is_a_prefix(&e)?;
        }
    }
}

/// The example the fuzzer found: `… allowed 0 ≤ x ≤ 2` arrives as `… allowed 0 ≤ x 2`.
#[test]
fn a_huge_load_target_is_refused_with_an_intact_reason() {
    let e = convert::hmi_action(&HmiRequest::set_load(-6.626705961424969e47, 0), 0).unwrap_err();
    let text = convert::reply(1, 1, Err((e.code(), 0.0, &e))).reason_text();
    assert!(e.to_string().starts_with(&text), "{text:?} vs {e}");
    // And the operator still learns what is allowed (the value is printed in full, 48 digits).
    assert!(text.contains("allowed 0 ≤ x ≤ 2"), "{text:?}");
}

#[test]
fn field_by_field_decoding_matches_the_layout() {
    // The readers consume exactly the payload: a change of layout fails here first.
    let b: Vec<u8> = (0..size_of::<HmiRequest>()).map(|i| i as u8).collect();
    let r = hmi_from_bytes(&b);
    assert_eq!(r.request_id, u64::from_ne_bytes([0, 1, 2, 3, 4, 5, 6, 7]));
    assert_eq!(r.text[HMI_TEXT_LEN - 1], (size_of::<HmiRequest>() - 1) as u8);
    let b: Vec<u8> = (0..size_of::<ControlCommand>()).map(|i| i as u8).collect();
    let c = control_from_bytes(&b);
    assert_eq!((c.control_voltage, c.contactor, c._pad), ([16, 17, 18], [19, 20, 21], [22, 23]));
    assert_eq!(c._pad2, u32::from_ne_bytes([28, 29, 30, 31]));
    // The shaped strategies reach the accepting paths often (random bytes almost never do).
    let mut runner = proptest::test_runner::TestRunner::deterministic();
    let (mut commands, mut faults, mut frames) = (0, 0, 0);
    for _ in 0..2000 {
        let req = shaped_hmi().new_tree(&mut runner).unwrap().current();
        if let Ok(HmiAction::Command(c)) = convert::hmi_action(&req, 0) {
            commands += 1;
            faults += usize::from(matches!(c, Command::InjectFault(_)));
        }
        let cmd = shaped_control().new_tree(&mut runner).unwrap().current();
        frames += usize::from(convert::control_frame(&cmd).is_ok());
    }
    assert!(
        commands > 200 && faults > 20 && frames > 200,
        "{commands} commands, {faults} faults, {frames} frames"
    );
    // The warm simulations do run.
    assert!(running_local().outputs().v_n_m_s > 0.5, "{:?}", running_local().outputs().run_state);
    assert!(running_remote().outputs().v_n_m_s > 0.5, "{:?}", running_remote().outputs().run_state);
}
