use super::*;
use crate::wire::*;
use serde_json::Value;

/// Every key of `v`, recursively, is a property of `schema`, of the type the schema says.
fn conforms(v: &Value, schema: &Value, path: &str) {
    let ty = schema["type"].as_str();
    match v {
        Value::Object(m) => {
            assert_eq!(ty, Some("object"), "{path}");
            for (k, x) in m {
                let p = &schema["properties"][k];
                assert!(p.is_object(), "{path}.{k} is not in the schema");
                conforms(x, p, &format!("{path}.{k}"));
            }
            let required = schema["required"].as_array().unwrap();
            assert_eq!(required.len(), m.len(), "{path}");
        }
        Value::Array(a) => {
            assert_eq!(ty, Some("array"), "{path}");
            for x in a {
                conforms(x, &schema["items"], &format!("{path}[]"));
            }
        }
        Value::Number(n) if n.is_f64() => assert_eq!(ty, Some("number"), "{path}"),
        Value::Number(_) => assert!(matches!(ty, Some("integer" | "number")), "{path}"),
        Value::String(_) => assert_eq!(ty, Some("string"), "{path}"),
        Value::Bool(_) => assert_eq!(ty, Some("boolean"), "{path}"),
        Value::Null => {}
    }
}

fn parsed_schema(topic: &str) -> Value {
    serde_json::from_slice(&schema(topic).unwrap()).unwrap()
}

/// Floats that a naive printer or parser would round: tiny, huge, negative zero, subnormal.
const AWKWARD: [f64; 8] = [0.1 + 0.2, -0.0, 1e-310, f64::MAX, f64::MIN_POSITIVE, -2.5e-5, 1.0 / 3.0, 5e-324];

#[test]
fn floats_come_back_bit_for_bit() {
    for v in AWKWARD {
        let s = Sample { m_gn_nm: v, i2_a: -v, ..Default::default() };
        let back: Value = serde_json::from_slice(&to_bytes(&sample_json(&s))).unwrap();
        assert_eq!(back["m_gn_nm"].as_f64().unwrap().to_bits(), v.to_bits(), "{v:e}");
        assert_eq!(back["i2_a"].as_f64().unwrap().to_bits(), (-v).to_bits(), "{v:e}");
    }
}

#[test]
fn a_non_finite_float_is_null_not_an_error() {
    let a = Alarm { tick: 3, score: f64::NAN, alarm: 1, fault_code: 2, ..Default::default() };
    let v = alarm_json(&a);
    assert!(v["score"].is_null());
    assert_eq!((v["fault"].as_str(), v["alarm"].as_u64()), (Some("U2"), Some(1)));
    assert!(!to_bytes(&v).is_empty());
}

#[test]
fn every_message_conforms_to_its_channels_schema() {
    let mut t = Truth { tick: 9, fault_mask: 0b101, fault_count: 2, ..Default::default() };
    t.faults[0] = FaultLabel { kind: 1, active: 1, magnitude: 0.3, ..Default::default() };
    t.faults[2] = FaultLabel { kind: 3, end_ns: NO_END, ..Default::default() };
    let mut s = Status { run_state: 2, control_mode: CONTROL_REMOTE, ..Default::default() };
    s.drives[1].trip_code = 2;
    let e = Event { kind: EVENT_TRIP, source: SOURCE_PLANT, arg1: 2, value: 812.5, ..Default::default() };
    let cases = [
        (SAMPLES, sample_json(&Sample { v_n_m_s: 1.2, ..Default::default() })),
        (TRUTH, truth_json(&t)),
        (STATUS, status_json(&s)),
        (EVENTS, event_json(&e)),
        (ALARMS, alarm_json(&Alarm::default())),
    ];
    for (topic, v) in &cases {
        let schema = parsed_schema(topic);
        assert_eq!(schema["title"].as_str(), Some(channel(topic).unwrap().schema_name));
        conforms(v, &schema, topic);
    }
    assert_eq!(cases[1].1["faults"].as_array().unwrap().len(), 2, "only slots in use");
    assert_eq!(cases[1].1["fault"], "U1+U3");
    assert_eq!(cases[2].1["run_state"], "Running");
    assert_eq!(cases[2].1["drives"][1]["trip"], "overload");
    assert_eq!((cases[3].1["kind"].as_str(), cases[3].1["trip"].as_str()), (Some("trip"), Some("overload")));
    assert_eq!(ALL.len(), cases.len());
    assert!(schema("/scraper/nothing").is_none());
}

#[test]
fn names_of_codes() {
    assert_eq!(event_kind_name(EVENT_INJECT_FAULT), "inject_fault");
    assert_eq!(event_kind_name(999), "unknown");
    assert_eq!(source_name(SOURCE_RECORDING), "recording");
    assert_eq!((fault_name(0), fault_name(8), fault_name(99)), ("none", "PL", "unknown"));
    assert_eq!((trip_name(0), trip_name(1)), ("none", "short_circuit"));
    assert_eq!(log_time_ns(0, 1_000_000), 1_000_000);
    assert_eq!(log_time_ns(u64::MAX, 2), u64::MAX);
}
