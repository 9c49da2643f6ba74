//! The JSON Schema of each channel, derived from what its encoder writes for an example
//! payload: a field added to an encoder appears in its schema without a second list to keep.

use super::encode::*;
use super::*;
use crate::wire::*;
use serde_json::{Map, Value, json};

/// The schema of a value: objects with every property required, arrays by their first item,
/// floats as `number`, unsigned integers as `integer` with a minimum of 0.
fn of(v: &Value) -> Value {
    match v {
        Value::Object(m) => {
            let props: Map<String, Value> = m.iter().map(|(k, v)| (k.clone(), of(v))).collect();
            let required: Vec<&String> = m.keys().collect();
            json!({"type": "object", "properties": props, "required": required})
        }
        Value::Array(a) => json!({"type": "array", "items": a.first().map_or(json!({}), of)}),
        Value::Number(n) if n.is_f64() => json!({"type": "number"}),
        Value::Number(_) => json!({"type": "integer", "minimum": 0}),
        Value::String(_) => json!({"type": "string"}),
        Value::Bool(_) => json!({"type": "boolean"}),
        Value::Null => json!({}),
    }
}

/// An example of each payload, with one fault slot in use (arrays need an item to describe).
fn example(topic: &str) -> Option<Value> {
    Some(match topic {
        SAMPLES => sample_json(&Sample::default()),
        TRUTH => {
            let mut t = Truth::default();
            t.faults[0].kind = 1;
            truth_json(&t)
        }
        STATUS => status_json(&Status::default()),
        EVENTS => event_json(&Event::default()),
        ALARMS => alarm_json(&Alarm::default()),
        _ => return None,
    })
}

/// The JSON Schema of the channel `topic` (`None` for a topic not in [`ALL`]), as bytes
/// for an MCAP schema record or a Foxglove advertisement.
pub fn schema(topic: &str) -> Option<Vec<u8>> {
    let info = channel(topic)?;
    let mut s = of(&example(topic)?);
    let m = s.as_object_mut()?;
    m.insert("$schema".into(), json!("http://json-schema.org/draft-07/schema#"));
    m.insert("title".into(), json!(info.schema_name));
    Some(to_bytes(&s))
}
