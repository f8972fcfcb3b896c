//! JSON Schemas of every message type, by schema name, derived from the Rust types
//! ([`schemars`]), so a schema cannot drift from what is written.
//!
//! Our own types are named `deligrasp.<Type>`; Foxglove's well-known schemas keep their
//! exact names and field lists (`foxglove.Log`, `foxglove.PointCloud`,
//! `foxglove.FrameTransform`) so Foxglove draws them. Each schema is self-contained (no
//! `$ref`). In our own schemas every number may also be a string, as non-finite floats
//! are written (`"NaN"`, `"Infinity"`; see [`crate::json`]).
//!
//! ```
//! let schema = deligrasp_log::schema::schema_json(deligrasp_log::schema::SAMPLE).unwrap();
//! assert!(schema.contains("contact_force_n"));
//! ```

use schemars::generate::SchemaSettings;
use schemars::JsonSchema;
use serde_json::Value;

use crate::messages::{
    ArmMessage, BusCountersMessage, CommandMessage, FrameTransform, Log, OutcomeMessage,
    PlanMessage, PointCloud, SampleMessage, ServoErrorMessage,
};
use deligrasp_core::controller::StepRecord;

/// Schema name of [`PlanMessage`](crate::messages::PlanMessage).
pub const PLAN: &str = "deligrasp.Plan";
/// Schema name of [`CommandMessage`](crate::messages::CommandMessage).
pub const COMMAND: &str = "deligrasp.GripperCommand";
/// Schema name of [`SampleMessage`](crate::messages::SampleMessage).
pub const SAMPLE: &str = "deligrasp.SensorSample";
/// Schema name of `deligrasp_core::controller::StepRecord`.
pub const STEP: &str = "deligrasp.ControllerStep";
/// Schema name of [`OutcomeMessage`](crate::messages::OutcomeMessage).
pub const OUTCOME: &str = "deligrasp.Outcome";
/// Schema name of [`BusCountersMessage`](crate::messages::BusCountersMessage).
pub const BUS_COUNTERS: &str = "deligrasp.BusCounters";
/// Schema name of [`ServoErrorMessage`](crate::messages::ServoErrorMessage).
pub const SERVO_ERROR: &str = "deligrasp.ServoError";
/// Schema name of [`ArmMessage`](crate::messages::ArmMessage).
pub const ARM: &str = "deligrasp.ArmState";
/// Foxglove's text log schema.
pub const LOG: &str = "foxglove.Log";
/// Foxglove's point cloud schema.
pub const POINT_CLOUD: &str = "foxglove.PointCloud";
/// Foxglove's transform schema.
pub const FRAME_TRANSFORM: &str = "foxglove.FrameTransform";

/// Every schema name this crate writes.
pub const ALL: [&str; 11] = [
    PLAN,
    COMMAND,
    SAMPLE,
    STEP,
    OUTCOME,
    BUS_COUNTERS,
    SERVO_ERROR,
    ARM,
    LOG,
    POINT_CLOUD,
    FRAME_TRANSFORM,
];

/// The JSON Schema of `name`, or `None` for a name this crate does not write.
pub fn schema(name: &str) -> Option<Value> {
    let derive = match name {
        PLAN => derived::<PlanMessage>,
        COMMAND => derived::<CommandMessage>,
        SAMPLE => derived::<SampleMessage>,
        STEP => derived::<StepRecord>,
        OUTCOME => derived::<OutcomeMessage>,
        BUS_COUNTERS => derived::<BusCountersMessage>,
        SERVO_ERROR => derived::<ServoErrorMessage>,
        ARM => derived::<ArmMessage>,
        LOG => derived::<Log>,
        POINT_CLOUD => derived::<PointCloud>,
        FRAME_TRANSFORM => derived::<FrameTransform>,
        _ => return None,
    };
    let mut schema = derive();
    // Foxglove's own types hold finite numbers only (times, poses, points), and keep
    // the plain `number` type Foxglove expects of them.
    if !name.starts_with("foxglove.") {
        admit_non_finite(&mut schema);
    }
    schema["title"] = Value::String(name.to_string());
    Some(schema)
}

/// `T`'s schema: draft 2020-12, every subschema inlined (Foxglove does not follow
/// `$ref`).
fn derived<T: JsonSchema>() -> Value {
    let generator = SchemaSettings::draft2020_12()
        .with(|s| s.inline_subschemas = true)
        .into_generator();
    generator.into_root_schema_for::<T>().to_value()
}

/// The strings [`crate::json`] writes a non-finite float as (a `pattern` constrains
/// strings only, so numbers pass it untouched).
const NON_FINITE_PATTERN: &str = "^(NaN|Infinity|-Infinity)$";

/// Lets every `number` in the schema, wherever it is nested, also be one of the strings
/// a non-finite float is written as.
fn admit_non_finite(v: &mut Value) {
    match v {
        Value::Object(m) => {
            let widened = match m.get_mut("type") {
                Some(t @ Value::String(_)) if t == "number" => {
                    *t = serde_json::json!(["number", "string"]);
                    true
                }
                Some(Value::Array(types)) if types.iter().any(|t| t == "number") => {
                    types.push(Value::String("string".into()));
                    true
                }
                _ => false,
            };
            if widened {
                m.insert("pattern".into(), NON_FINITE_PATTERN.into());
            }
            m.values_mut().for_each(admit_non_finite);
        }
        Value::Array(items) => items.iter_mut().for_each(admit_non_finite),
        _ => {}
    }
}

/// [`schema`] as compact JSON text, as stored in the MCAP schema record.
pub fn schema_json(name: &str) -> Option<String> {
    schema(name).map(|v| v.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_schema_is_an_object_with_properties() {
        for name in ALL {
            let s = schema(name).unwrap();
            assert_eq!(s["type"], "object", "{name}");
            assert_eq!(s["title"], name);
            assert!(s["properties"].is_object(), "{name}");
        }
        assert!(schema("deligrasp.Nope").is_none());
    }

    #[test]
    fn our_numbers_admit_non_finite_strings_and_foxglove_keeps_its_types() {
        let sample = schema(SAMPLE).unwrap();
        let force = &sample["properties"]["contact_force_n"];
        assert_eq!(force["type"], serde_json::json!(["number", "string"]));
        assert_eq!(force["pattern"], NON_FINITE_PATTERN);
        // Nested and optional numbers too: the report's final aperture, the override.
        let plan = schema(PLAN).unwrap();
        let target = &plan["properties"]["estimates"]["properties"]["target_force_override_n"];
        assert_eq!(
            target["type"],
            serde_json::json!(["number", "null", "string"])
        );
        let tf = schema(FRAME_TRANSFORM).unwrap();
        assert_eq!(
            tf["properties"]["translation"]["properties"]["x"]["type"],
            "number"
        );
        let points = schema(POINT_CLOUD).unwrap();
        assert_eq!(points["properties"]["data"]["contentEncoding"], "base64");
        // Self-contained: Foxglove does not follow references.
        for name in ALL {
            let text = schema_json(name).unwrap();
            assert!(!text.contains("$ref") && !text.contains("$defs"), "{name}");
        }
    }
}
