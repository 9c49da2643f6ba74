//! Unit tests of the operator request decoder and its expiry check.

use super::*;

#[test]
fn hmi_requests_reject_bad_values() {
    assert!(matches!(
        hmi_action(&HmiRequest::start(), 0),
        Ok(HmiAction::Command(Command::Start { order: None }))
    ));
    assert!(matches!(hmi_action(&HmiRequest::ping(), 0), Ok(HmiAction::Ping)));
    let mut play = HmiRequest { kind: HMI_PLAY_SCENARIO, ..Default::default() };
    play.u64_args[0] = 4;
    assert_eq!(hmi_action(&play, 0), Ok(HmiAction::PlayScenario(3)));
    play.u64_args[0] = 9;
    assert!(matches!(hmi_action(&play, 0), Err(WireError::UnknownScenario { code: 9 })));
    for bad in [f64::NAN, f64::INFINITY, -0.5, MAX_LOAD + 0.5] {
        let e = hmi_action(&HmiRequest::set_load(bad, 0), 0).unwrap_err();
        assert_eq!(e.code(), REASON_INVALID, "{bad}");
    }
    let mut r = HmiRequest::inject_fault(FaultKind::LowerGutterDust, Some(f64::NAN), 0, 0);
    assert!(matches!(hmi_action(&r, 0), Err(WireError::NonFinite { .. })));
    r.u64_args[0] = 99;
    assert!(matches!(hmi_action(&r, 0), Err(WireError::UnknownFault { code: 99 })));
    let r = HmiRequest { kind: 77, ..Default::default() };
    assert!(matches!(hmi_action(&r, 0), Err(WireError::UnknownRequest { kind: 77 })));
    let r = HmiRequest { kind: HMI_STEP, ..Default::default() };
    assert_eq!(hmi_action(&r, 0).unwrap_err().code(), REASON_INVALID);
}

#[test]
fn time_step_and_snapshot_requests() {
    let mut r = HmiRequest { kind: HMI_SET_TIME_MODE, ..Default::default() };
    assert_eq!(hmi_action(&r, 0), Ok(HmiAction::SetTime(TimeRequest::Realtime { speed: 1.0 })));
    r.f64_args[0] = 2.5;
    assert_eq!(hmi_action(&r, 0), Ok(HmiAction::SetTime(TimeRequest::Realtime { speed: 2.5 })));
    for bad in [-1.0, MAX_SPEED + 1.0, f64::NAN] {
        r.f64_args[0] = bad;
        assert_eq!(hmi_action(&r, 0).unwrap_err().code(), REASON_INVALID, "{bad}");
    }
    for (code, want) in [
        (TIME_AFAP, TimeRequest::Afap),
        (TIME_PAUSED, TimeRequest::Pause),
        (TIME_LOCKSTEP, TimeRequest::Lockstep),
        (TIME_RESUME, TimeRequest::Resume),
    ] {
        r.u64_args[0] = code.into();
        assert_eq!(hmi_action(&r, 0), Ok(HmiAction::SetTime(want)));
    }
    r.u64_args[0] = 5;
    assert!(hmi_action(&r, 0).unwrap_err().to_string().contains("unknown time mode 5"));
    let mut step = HmiRequest { kind: HMI_STEP, ..Default::default() };
    step.u64_args[0] = 7;
    assert_eq!(hmi_action(&step, 0), Ok(HmiAction::Step(7)));
    let mut snap = HmiRequest { kind: HMI_SNAPSHOT, ..Default::default() };
    assert!(hmi_action(&snap, 0).unwrap_err().to_string().contains("path is empty"));
    snap.text = fixed_text("/tmp/x.snap");
    assert_eq!(hmi_action(&snap, 0), Ok(HmiAction::Snapshot));
    assert_eq!(HmiRequest::try_snapshot("/tmp/x.snap").unwrap().text, snap.text);
    assert!(HmiRequest::try_snapshot(&"x".repeat(HMI_TEXT_LEN + 1)).is_err());
    assert!(HmiRequest::try_snapshot("").is_err());
    snap.text[0] = 0xff;
    assert!(hmi_action(&snap, 0).unwrap_err().to_string().contains("not UTF-8"));
}

#[test]
fn fault_injection_is_relative_to_the_tick_of_effect() {
    let r = HmiRequest::inject_fault(FaultKind::VnTransducer, None, 500, 1000);
    let Ok(HmiAction::Command(Command::InjectFault(s))) = hmi_action(&r, 2_000) else { panic!() };
    assert_eq!((s.activation.onset_ns, s.activation.end_ns), (2_500, 3_500));
    let mut abs = r;
    abs.flags |= HMI_FLAG_ABSOLUTE_ONSET;
    let Ok(HmiAction::Command(Command::InjectFault(s))) = hmi_action(&abs, 2_000) else { panic!() };
    assert_eq!((s.activation.onset_ns, s.activation.end_ns), (500, 1_500));
    assert_eq!(s.magnitude, FaultKind::VnTransducer.info().default_magnitude);
    assert!(s.validate().is_ok());
}

#[test]
fn expired_requests_and_requests_without_expiry_are_refused() {
    let mut r = HmiRequest::start();
    let e = received_action(&r, 0, 5).unwrap_err();
    assert_eq!((e, e.code()), (WireError::NoExpiry, REASON_INVALID));
    r.expires_unix_ns = 3_000_000_000;
    let e = received_action(&r, 0, 5_000_000_000).unwrap_err();
    assert_eq!((e, e.code()), (WireError::Expired { late_ns: 2_000_000_000 }, REASON_EXPIRED));
    assert!(e.to_string().contains("expired 2000 ms ago"), "{e}");
    assert_eq!(received_action(&r, 0, 3_000_000_000), hmi_action(&r, 0));
    // Expiry is judged before anything else.
    r.kind = 77;
    assert_eq!(received_action(&r, 0, u64::MAX).unwrap_err().code(), REASON_EXPIRED);
}
