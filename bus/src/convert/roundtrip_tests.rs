//! Round trips of every encoder through its decoder, as property tests: the HMI request
//! builders through [`hmi_action`], a command through its event and back, a control frame
//! through its [`ControlCommand`] and back.

use super::*;
use proptest::prelude::*;
use sim_core::command::{Command, ControlMode, Verdict};
use sim_core::fault::{FAULT_KINDS, FaultSpec, Target, TargetKind, Tendon};
use sim_core::params::StartOrder;
use sim_core::scenario::SCENARIOS;

fn fault_kind_any() -> impl Strategy<Value = FaultKind> {
    (0..FAULT_KINDS).prop_map(|i| FaultKind::from_index(i).unwrap())
}

fn start_order() -> impl Strategy<Value = Option<StartOrder>> {
    prop_oneof![Just(None), Just(Some(StartOrder::AuxiliaryFirst)), Just(Some(StartOrder::AllAtOnce))]
}

fn control_mode() -> impl Strategy<Value = ControlMode> {
    prop_oneof![Just(ControlMode::Local), Just(ControlMode::Remote)]
}

fn frame() -> impl Strategy<Value = ControlFrame> {
    (any::<[bool; DRIVES]>(), any::<[bool; DRIVES]>(), any::<u32>()).prop_map(|(cv, k, op)| {
        let mut f = ControlFrame { operator_request: op, ..Default::default() };
        for d in 0..DRIVES {
            f.drives[d] = DriveRequest { control_voltage_on: cv[d], contactor_closed: k[d] };
        }
        f
    })
}

/// Every model command an event can carry whole (an injected fault with the defaults its event
/// leaves to the truth label: until cleared, abrupt, every drive).
fn command() -> impl Strategy<Value = Command> {
    prop_oneof![
        start_order().prop_map(|order| Command::Start { order }),
        Just(Command::Stop),
        Just(Command::EStop),
        Just(Command::Reset),
        (0.0..=MAX_LOAD, 0..=MAX_RAMP_NS).prop_map(|(target, ramp_ns)| Command::SetLoad { target, ramp_ns }),
        (fault_kind_any(), any::<u64>(), any::<f64>().prop_filter("finite", |m| m.is_finite())).prop_map(
            |(kind, onset, magnitude)| {
                let mut f = FaultSpec::new(kind, onset);
                f.magnitude = magnitude;
                Command::InjectFault(f)
            }
        ),
        proptest::option::of(fault_kind_any()).prop_map(Command::ClearFault),
        control_mode().prop_map(Command::SetControlMode),
        frame().prop_map(Command::Control),
        Just(Command::WatchdogExpired),
        Just(Command::ControllerAlive),
    ]
}

/// A target of the kind `kind` takes, chosen by `pick`.
fn target_for(kind: FaultKind, pick: u8, position_m: f64) -> Target {
    match kind.info().target {
        TargetKind::Channel => Target::Channel(pick % CHANNELS as u8),
        TargetKind::ChainPosition => {
            let tendon = [Tendon::Upper, Tendon::Lower, Tendon::Both][usize::from(pick % 3)];
            Target::Chain { tendon, position_m }
        }
        TargetKind::None | TargetKind::Drives => Target::None,
    }
}

fn command_of(r: &HmiRequest, now_ns: u64) -> Command {
    match hmi_action(r, now_ns) {
        Ok(HmiAction::Command(c)) => c,
        other => panic!("{r:?} gave {other:?}"),
    }
}

proptest! {
    #[test]
    fn a_command_comes_back_from_its_event(c in command(), tick in any::<u64>(), source in 0u8..5,
                                            heartbeat in any::<u64>()) {
        let e = command_event(&c, &Verdict::Accepted, tick, source, heartbeat);
        prop_assert_eq!((e.tick, e.source, e.accepted), (tick, source, 1));
        prop_assert_eq!(event_command(&e), Ok(c));
    }

    #[test]
    fn a_control_frame_comes_back_from_its_command(f in frame(), for_tick in any::<u64>(),
                                                    heartbeat in any::<u64>()) {
        let c = ControlCommand::from_frame(&f, for_tick, heartbeat);
        prop_assert_eq!((c.for_tick, c.heartbeat), (for_tick, heartbeat));
        prop_assert_eq!(control_frame(&c), Ok(f));
        prop_assert_eq!(ControlCommand::from_frame(&control_frame(&c).unwrap(), for_tick, heartbeat), c);
    }

    #[test]
    fn load_start_mode_and_clear_requests_decode_to_their_command(
        target in 0.0..=MAX_LOAD, ramp_ns in 0..=MAX_RAMP_NS, order in start_order(),
        mode in control_mode(), kind in proptest::option::of(fault_kind_any()), now_ns in any::<u64>(),
    ) {
        prop_assert_eq!(command_of(&HmiRequest::set_load(target, ramp_ns), now_ns),
                        Command::SetLoad { target, ramp_ns });
        let start = order.map_or_else(HmiRequest::start, HmiRequest::start_with);
        prop_assert_eq!(command_of(&start, now_ns), Command::Start { order });
        prop_assert_eq!(command_of(&HmiRequest::set_control_mode(mode), now_ns), Command::SetControlMode(mode));
        prop_assert_eq!(command_of(&HmiRequest::clear_fault(kind), now_ns), Command::ClearFault(kind));
        prop_assert_eq!(command_of(&HmiRequest::stop(), now_ns), Command::Stop);
        prop_assert_eq!(command_of(&HmiRequest::estop(), now_ns), Command::EStop);
        prop_assert_eq!(command_of(&HmiRequest::reset(), now_ns), Command::Reset);
    }

    #[test]
    fn a_fault_request_decodes_to_its_spec(
        kind in fault_kind_any(), unit in 0.0..=1.0f64, default in any::<bool>(),
        delay_ns in 0..=MAX_FAULT_TIME_NS, duration_ns in 0..=MAX_FAULT_TIME_NS, now_ns in 0..(1u64 << 62),
        pick in any::<u8>(), position_m in 0.0..=1000.0f64,
    ) {
        let (lo, hi) = kind.info().magnitude_range;
        let magnitude = (!default).then_some(lo + unit * (hi - lo)).map(|m| m.clamp(lo, hi));
        let target = target_for(kind, pick, position_m);
        let r = HmiRequest::inject_fault(kind, magnitude, delay_ns, duration_ns).at_target(&target);
        let Command::InjectFault(s) = command_of(&r, now_ns) else { panic!("not a fault") };
        let mut want = FaultSpec::new(kind, now_ns + delay_ns).at(target);
        want.magnitude = magnitude.unwrap_or(kind.info().default_magnitude);
        want.activation.end_ns = if duration_ns == 0 { u64::MAX } else { now_ns + delay_ns + duration_ns };
        prop_assert_eq!(s, want);
    }

    #[test]
    fn node_requests_decode_to_their_action(
        ticks in 1..=MAX_STEP_TICKS, scenario in 0..SCENARIOS.len(), speed in 0.001..=MAX_SPEED,
        path in "/[a-z0-9/._-]{1,200}",
    ) {
        prop_assert_eq!(hmi_action(&HmiRequest::step(ticks), 0), Ok(HmiAction::Step(ticks)));
        prop_assert_eq!(hmi_action(&HmiRequest::play_scenario(scenario), 0), Ok(HmiAction::PlayScenario(scenario)));
        prop_assert_eq!(hmi_action(&HmiRequest::set_time_mode(TIME_REALTIME, speed), 0),
                        Ok(HmiAction::SetTime(TimeRequest::Realtime { speed })));
        let snap = HmiRequest::try_snapshot(&path).unwrap();
        prop_assert_eq!(hmi_action(&snap, 0), Ok(HmiAction::Snapshot));
        prop_assert_eq!(request_path(&snap.text), Ok(path.as_str()));
        prop_assert_eq!(hmi_action(&HmiRequest::ping(), 0), Ok(HmiAction::Ping));
    }
}
