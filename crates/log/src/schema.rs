//! JSON Schemas of every message type, by schema name, derived from the Rust types
//! ([`schemars`]), so a schema cannot drift from what is written.
//!
//! Our own types are named `deligrasp.<Type>`; Foxglove's well-known schemas keep their
//! exact names and field lists (`foxglove.Log`, `foxglove.PointCloud`,
//! `foxglove.FrameTransform`) so Foxglove draws them. Each schema is self-contained (no
//! `$ref`).
//!
//! Every schema is kept to the part of JSON Schema that Foxglove's parser turns into
//! message definitions (`parseJsonSchema` in Foxglove's `mcap-support` package, which
//! Lichtblick shares), since it refuses a whole schema, and leaves its panels empty, for
//! one field outside it: an object has `"type": "object"` and `properties`; each field
//! has a single `type` (`boolean`, `number`, `integer`, `string`, `object`, or `array` of
//! one of the others but `array`), or a `oneOf` whose alternatives are all number
//! `const`s; a string's `contentEncoding` is absent or `base64`. Other keywords it
//! ignores, so the derived schemas are narrowed to that:
//!
//! - an `Option` is its inner type, marked `"nullable": true` (an annotation; JSON Schema
//!   has no keyword Foxglove accepts for "or null"), and its value may be `null`;
//! - a string enum is `{"type": "string", "enum": [...]}`, its variants' docs in the
//!   field's `description`;
//! - a tagged enum is one object of every variant's fields (the tag an `enum`), the
//!   exact variants kept under `anyOf`, which Foxglove does not read;
//! - a number is `{"type": "number"}`. In our own schemas a number that is not finite is
//!   written as the string `"NaN"`, `"Infinity"` or `"-Infinity"` (see [`crate::json`];
//!   each `deligrasp.*` schema's `description` says so): Foxglove's Raw Message panel
//!   shows it as that text, and its Plot panel, which reads a string as a number, leaves
//!   a `"NaN"` out and reads an infinity as one (its y axis then stretches past use).
//!
//! So a `deligrasp.*` schema is exactly what is written but for those two documented
//! forms: `null` where a field is `nullable`, and the non-finite strings where a number
//! is declared. Foxglove's own types hold finite numbers only (times, poses, points).
//!
//! ```
//! let schema = deligrasp_log::schema::schema_json(deligrasp_log::schema::SAMPLE).unwrap();
//! assert!(schema.contains("contact_force_n"));
//! ```

use std::collections::BTreeMap;

use schemars::generate::SchemaSettings;
use schemars::JsonSchema;
use serde_json::{Map, Value};

use crate::messages::{
    ArmMessage, BusCountersMessage, CommandMessage, EmulatorMessage, FrameTransform, Log,
    OutcomeMessage, PlanMessage, PointCloud, SampleMessage, ServoErrorMessage,
};
use deligrasp_core::controller::StepRecord;

/// Schema name of [`PlanMessage`].
pub const PLAN: &str = "deligrasp.Plan";
/// Schema name of [`CommandMessage`].
pub const COMMAND: &str = "deligrasp.GripperCommand";
/// Schema name of [`SampleMessage`].
pub const SAMPLE: &str = "deligrasp.SensorSample";
/// Schema name of `deligrasp_core::controller::StepRecord`.
pub const STEP: &str = "deligrasp.ControllerStep";
/// Schema name of [`OutcomeMessage`].
pub const OUTCOME: &str = "deligrasp.Outcome";
/// Schema name of [`BusCountersMessage`].
pub const BUS_COUNTERS: &str = "deligrasp.BusCounters";
/// Schema name of [`ServoErrorMessage`].
pub const SERVO_ERROR: &str = "deligrasp.ServoError";
/// Schema name of [`ArmMessage`].
pub const ARM: &str = "deligrasp.ArmState";
/// Schema name of [`EmulatorMessage`] (`sim-bus --live` only).
pub const EMULATOR: &str = "deligrasp.EmulatorState";
/// Foxglove's text log schema.
pub const LOG: &str = "foxglove.Log";
/// Foxglove's point cloud schema.
pub const POINT_CLOUD: &str = "foxglove.PointCloud";
/// Foxglove's transform schema.
pub const FRAME_TRANSFORM: &str = "foxglove.FrameTransform";

/// Every schema name this crate writes (to a log, or to a live view).
pub const ALL: [&str; 12] = [
    PLAN,
    COMMAND,
    SAMPLE,
    STEP,
    OUTCOME,
    BUS_COUNTERS,
    SERVO_ERROR,
    ARM,
    EMULATOR,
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
        EMULATOR => derived::<EmulatorMessage>,
        LOG => derived::<Log>,
        POINT_CLOUD => derived::<PointCloud>,
        FRAME_TRANSFORM => derived::<FrameTransform>,
        _ => return None,
    };
    let mut schema = derive();
    foxglove_subset(&mut schema);
    if let (false, Value::Object(m)) = (name.starts_with("foxglove."), &mut schema) {
        append_description(m, NON_FINITE_NOTE);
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

/// What every `deligrasp.*` schema's `description` adds: the two forms its types do not
/// declare (see the module docs).
const NON_FINITE_NOTE: &str = "A number that is not finite is written as the string \
    \"NaN\", \"Infinity\" or \"-Infinity\"; a field marked \"nullable\" may be null.";

/// Narrows `schema` and every subschema in it to the subset Foxglove parses (see the
/// module docs), children first, so an alternative is already narrowed when it is merged.
fn foxglove_subset(schema: &mut Value) {
    let Value::Object(m) = schema else { return };
    for key in ["items", "additionalProperties"] {
        if let Some(sub) = m.get_mut(key) {
            foxglove_subset(sub);
        }
    }
    if let Some(Value::Object(properties)) = m.get_mut("properties") {
        properties.values_mut().for_each(foxglove_subset);
    }
    for key in ["oneOf", "anyOf", "allOf", "prefixItems"] {
        if let Some(Value::Array(subs)) = m.get_mut(key) {
            subs.iter_mut().for_each(foxglove_subset);
        }
    }

    let mut nullable = drop_null_type(m);
    let key = if m.contains_key("oneOf") {
        "oneOf"
    } else {
        "anyOf"
    };
    if let Some(Value::Array(mut alternatives)) = m.remove(key) {
        let before = alternatives.len();
        alternatives.retain(|a| a.get("type") != Some(&Value::from("null")));
        nullable |= alternatives.len() < before;
        match alternatives.as_slice() {
            // `Option` of a type without a single `type` (an enum): that type itself.
            [only] if nullable => merge_missing(m, only),
            _ if alternatives.iter().all(|a| string_const(a).is_some()) => {
                string_enum(m, &alternatives)
            }
            _ if alternatives.iter().all(is_object) => tagged_object(m, alternatives),
            _ => {
                m.insert(key.into(), Value::Array(alternatives));
            }
        }
    }
    if nullable {
        m.insert("nullable".into(), Value::Bool(true));
        append_description(m, "May be null.");
    }
}

/// Takes `"null"` out of a `type` list (a single type left is written alone); whether it
/// was there.
fn drop_null_type(m: &mut Map<String, Value>) -> bool {
    let Some(Value::Array(types)) = m.get_mut("type") else {
        return false;
    };
    let before = types.len();
    types.retain(|t| t != "null");
    let had_null = types.len() < before;
    if let [single] = types.as_slice() {
        let single = single.clone();
        m.insert("type".into(), single);
    }
    had_null
}

/// Copies every key of `from` that `into` does not have; a description of both is
/// `into`'s, then `from`'s (the field's, then its type's, with any variant docs).
fn merge_missing(into: &mut Map<String, Value>, from: &Value) {
    let Value::Object(from) = from else { return };
    for (k, v) in from {
        match (into.contains_key(k), v.as_str()) {
            (true, Some(text)) if k == "description" => append_description(into, text),
            (true, _) => {}
            (false, _) => {
                into.insert(k.clone(), v.clone());
            }
        }
    }
}

/// The string an alternative is the one constant of, if it is one.
fn string_const(alternative: &Value) -> Option<&str> {
    alternative.get("const")?.as_str()
}

/// The string constants of `alternatives`, as an `enum` lists them.
fn consts(alternatives: &[Value]) -> Value {
    alternatives
        .iter()
        .filter_map(string_const)
        .map(Value::from)
        .collect()
}

/// Whether a subschema is an object with fields.
fn is_object(schema: &Value) -> bool {
    schema.get("type") == Some(&Value::from("object")) && schema["properties"].is_object()
}

/// Makes `m` a string `enum` of the alternatives' constants, their docs in its
/// description (`enum` keeps no per-value text).
fn string_enum(m: &mut Map<String, Value>, alternatives: &[Value]) {
    let docs: Vec<String> = alternatives
        .iter()
        .filter_map(|a| {
            Some(format!(
                "`{}`: {}",
                string_const(a)?,
                a.get("description")?.as_str()?
            ))
        })
        .collect();
    m.insert("type".into(), "string".into());
    m.insert("enum".into(), consts(alternatives));
    if !docs.is_empty() {
        append_description(m, &docs.join("\n"));
    }
}

/// Makes `m` one object of every alternative's fields, a field the alternatives spell
/// alike once, a tag (a string constant in each) an `enum` of them; a field they spell
/// otherwise is left out, for Foxglove to show undeclared. The alternatives stay, exact,
/// under `anyOf`; what every one requires is required.
fn tagged_object(m: &mut Map<String, Value>, alternatives: Vec<Value>) {
    let mut fields: BTreeMap<String, Vec<Value>> = BTreeMap::new();
    for alternative in &alternatives {
        if let Some(Value::Object(properties)) = alternative.get("properties") {
            for (name, field) in properties {
                fields.entry(name.clone()).or_default().push(field.clone());
            }
        }
    }
    let mut properties = Map::new();
    for (name, spellings) in fields {
        let merged = if spellings.iter().all(|s| s == &spellings[0]) {
            Some(spellings[0].clone())
        } else if spellings.iter().all(|s| string_const(s).is_some()) {
            Some(serde_json::json!({"type": "string", "enum": consts(&spellings)}))
        } else {
            None
        };
        if let Some(field) = merged {
            properties.insert(name, field);
        }
    }
    let required: Vec<Value> = match alternatives.first().and_then(|a| a["required"].as_array()) {
        Some(first) => first
            .iter()
            .filter(|r| {
                alternatives
                    .iter()
                    .all(|a| a["required"].as_array().is_some_and(|q| q.contains(r)))
            })
            .cloned()
            .collect(),
        None => Vec::new(),
    };
    m.insert("type".into(), "object".into());
    m.insert("properties".into(), Value::Object(properties));
    m.insert("required".into(), Value::Array(required));
    m.insert("anyOf".into(), Value::Array(alternatives));
}

/// Appends a sentence or paragraph to a schema's `description` (sets it when there is
/// none).
fn append_description(m: &mut Map<String, Value>, text: &str) {
    let joined = match m.get("description").and_then(Value::as_str) {
        Some(d) if d.contains('\n') || text.contains('\n') => format!("{d}\n\n{text}"),
        Some(d) => format!("{d} {text}"),
        None => text.to_string(),
    };
    m.insert("description".into(), Value::String(joined));
}

/// [`schema`] as compact JSON text, as stored in the MCAP schema record, or `None` for
/// a name this crate does not write.
///
/// The texts are kept in `crates/log/schemas/`, one file per name, rather than derived
/// when a log starts: deriving them all took about half a millisecond, a quarter of
/// the writer thread's time for a simulated pick. A test checks that every file is what
/// [`schema`] derives from the types now (and rewrites them when
/// `DELIGRASP_BLESS_SCHEMAS=1` is set), so they cannot drift.
pub fn schema_json(name: &str) -> Option<&'static str> {
    STORED
        .iter()
        .find(|(stored, _)| *stored == name)
        .map(|(_, text)| text.trim_end())
}

/// Each schema's text, as [`schema_json`] gives it (the files end in a newline).
const STORED: [(&str, &str); 12] = [
    (PLAN, include_str!("../schemas/deligrasp.Plan.json")),
    (
        COMMAND,
        include_str!("../schemas/deligrasp.GripperCommand.json"),
    ),
    (
        SAMPLE,
        include_str!("../schemas/deligrasp.SensorSample.json"),
    ),
    (
        STEP,
        include_str!("../schemas/deligrasp.ControllerStep.json"),
    ),
    (OUTCOME, include_str!("../schemas/deligrasp.Outcome.json")),
    (
        BUS_COUNTERS,
        include_str!("../schemas/deligrasp.BusCounters.json"),
    ),
    (
        SERVO_ERROR,
        include_str!("../schemas/deligrasp.ServoError.json"),
    ),
    (ARM, include_str!("../schemas/deligrasp.ArmState.json")),
    (
        EMULATOR,
        include_str!("../schemas/deligrasp.EmulatorState.json"),
    ),
    (LOG, include_str!("../schemas/foxglove.Log.json")),
    (
        POINT_CLOUD,
        include_str!("../schemas/foxglove.PointCloud.json"),
    ),
    (
        FRAME_TRANSFORM,
        include_str!("../schemas/foxglove.FrameTransform.json"),
    ),
];

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn every_stored_schema_is_the_one_derived_from_the_types() {
        let bless = std::env::var_os("DELIGRASP_BLESS_SCHEMAS").is_some();
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("schemas");
        let mut stale = Vec::new();
        for name in ALL {
            let derived = schema(name).unwrap().to_string();
            if bless {
                std::fs::write(dir.join(format!("{name}.json")), format!("{derived}\n")).unwrap();
            } else if schema_json(name) != Some(derived.as_str()) {
                stale.push(name);
            }
        }
        assert!(
            stale.is_empty(),
            "crates/log/schemas/ is out of date for {stale:?}: run \
             `DELIGRASP_BLESS_SCHEMAS=1 cargo test -p deligrasp-log --lib schema` and commit"
        );
        assert_eq!(
            STORED.map(|(name, _)| name),
            ALL,
            "one stored text per name, in order"
        );
    }

    /// Every place `schema` leaves what Foxglove's `parseJsonSchema` (Foxglove Studio 1.48,
    /// `packages/mcap-support/src/parseJsonSchema.ts`; Lichtblick's is the same) turns into
    /// a message definition, rule for rule: it throws on the first, and then decodes
    /// nothing of the channel.
    fn foxglove_refusals(schema: &Value) -> Vec<String> {
        let mut out = Vec::new();
        object_refusals(schema, "", &mut out);
        out
    }

    fn object_refusals(schema: &Value, path: &str, out: &mut Vec<String>) {
        if schema.get("type") != Some(&json!("object")) {
            return out.push(format!("{path}: not \"type\": \"object\""));
        }
        let Some(properties) = schema.get("properties").and_then(Value::as_object) else {
            return out.push(format!("{path}: an object without properties"));
        };
        for (name, field) in properties {
            let path = format!("{path}.{name}");
            // A `oneOf` is read first, whatever `type` says: number constants only.
            if let Some(alternatives) = field.get("oneOf") {
                let numbers = alternatives.as_array().is_some_and(|a| {
                    a.iter()
                        .all(|a| a.get("const").is_some_and(Value::is_number))
                });
                if !numbers {
                    out.push(format!(
                        "{path}: oneOf alternatives must have number values"
                    ));
                }
                continue;
            }
            match field.get("type").and_then(Value::as_str) {
                Some("boolean" | "number" | "integer") => {}
                Some("string") => match field.get("contentEncoding") {
                    None => {}
                    Some(e) if e == "base64" => {}
                    Some(e) => out.push(format!("{path}: unsupported contentEncoding {e}")),
                },
                Some("object") => object_refusals(field, &path, out),
                Some("array") => {
                    let items = field.get("items").unwrap_or(&Value::Null);
                    match items.get("type").and_then(Value::as_str) {
                        Some("boolean" | "number" | "integer") => {}
                        Some("string") if items.get("contentEncoding").is_none() => {}
                        Some("object") => object_refusals(items, &format!("{path}[]"), out),
                        _ => out.push(format!("{path}: unsupported array item {items}")),
                    }
                }
                _ => out.push(format!("{path}: unsupported type {}", field["type"])),
            }
        }
    }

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
    fn every_schema_is_in_the_subset_foxglove_parses() {
        for name in ALL {
            let refusals = foxglove_refusals(&schema(name).unwrap());
            assert!(refusals.is_empty(), "{name}: {refusals:#?}");
        }
    }

    #[test]
    fn the_subset_check_refuses_what_foxglove_refuses() {
        let with = |field: Value| json!({"type": "object", "properties": {"f": field}});
        for refused in [
            json!({"type": ["number", "string"]}),
            json!({"type": ["integer", "null"]}),
            json!({"type": "null"}),
            json!({"description": "no type"}),
            json!({"oneOf": [{"const": "close", "type": "string"}]}),
            json!({"type": "string", "oneOf": [{"const": 1}, {"const": "two"}]}),
            json!({"type": "object", "additionalProperties": {"type": "number"}}),
            json!({"type": "object", "properties": {"g": {"type": ["object", "null"]}}}),
            json!({"type": "array", "items": {"type": "array", "items": {"type": "number"}}}),
            json!({"type": "array", "items": {"type": ["number", "string"]}}),
            json!({"type": "array"}),
            json!({"type": "string", "contentEncoding": "base16"}),
            json!({"type": "array", "items": {"type": "string", "contentEncoding": "base64"}}),
        ] {
            assert!(
                !foxglove_refusals(&with(refused.clone())).is_empty(),
                "{refused}"
            );
        }
        for accepted in [
            json!({"type": "number", "pattern": "ignored"}),
            json!({"type": "string", "enum": ["close", "hold"]}),
            json!({"oneOf": [{"const": 0, "title": "A"}, {"const": 1, "title": "B"}]}),
            json!({"type": "string", "contentEncoding": "base64"}),
            json!({"type": "object", "properties": {}, "anyOf": [{"type": "null"}]}),
            json!({"type": "array", "items": {"type": "object", "properties": {}}}),
        ] {
            assert_eq!(
                foxglove_refusals(&with(accepted.clone())),
                Vec::<String>::new()
            );
        }
        assert!(!foxglove_refusals(&json!({"type": "object"})).is_empty());
    }

    #[test]
    fn a_future_optional_enum_or_tagged_enum_is_narrowed_too() {
        use deligrasp_core::controller::{Outcome, Phase};
        /// Fields no message has yet, in the shapes schemars gives them.
        #[derive(JsonSchema)]
        #[allow(dead_code)] // only its schema is used
        struct Future {
            /// An optional string enum.
            phase: Option<Phase>,
            /// An optional tagged enum.
            outcome: Option<Outcome>,
            /// Phases, in turn.
            phases: Vec<Phase>,
        }
        let mut s = derived::<Future>();
        assert!(!foxglove_refusals(&s).is_empty(), "{s}");
        foxglove_subset(&mut s);
        assert_eq!(foxglove_refusals(&s), Vec::<String>::new(), "{s}");
        let phase = &s["properties"]["phase"];
        assert_eq!(
            (&phase["type"], &phase["nullable"]),
            (&json!("string"), &json!(true))
        );
        assert_eq!(phase["enum"].as_array().map(Vec::len), Some(5));
        let text = phase["description"].as_str().unwrap_or_default();
        assert!(text.starts_with("An optional string enum.") && text.contains("`hold`: "));
        let outcome = &s["properties"]["outcome"];
        assert_eq!(
            (&outcome["type"], &outcome["nullable"]),
            (&json!("object"), &json!(true))
        );
        assert!(
            outcome["properties"]["kind"]["enum"].is_array(),
            "{outcome}"
        );
        assert_eq!(s["properties"]["phases"]["items"]["type"], "string");
    }

    #[test]
    fn our_numbers_are_numbers_and_the_other_forms_are_documented() {
        let sample = schema(SAMPLE).unwrap();
        let force = &sample["properties"]["contact_force_n"];
        assert_eq!(force["type"], "number");
        assert!(force.get("pattern").is_none());
        assert!(sample["description"]
            .as_str()
            .unwrap()
            .contains(r#""NaN", "Infinity" or "-Infinity""#));
        // Raw registers are left out when unknown, never null.
        assert_eq!(sample["properties"]["position_ticks"]["type"], "array");
        assert!(sample["properties"]["position_ticks"]
            .get("nullable")
            .is_none());
        // An optional number, nested: a number that may be null.
        let plan = schema(PLAN).unwrap();
        let target = &plan["properties"]["estimates"]["properties"]["target_force_override_n"];
        assert_eq!(target["type"], "number");
        assert_eq!(target["nullable"], true);
        assert!(target["description"]
            .as_str()
            .unwrap()
            .ends_with("May be null."));
        assert_eq!(plan["properties"]["planner"]["type"], "object");
        assert_eq!(plan["properties"]["planner"]["nullable"], true);
        // A string enum: its values, their docs in the description.
        let phase = &sample["properties"]["phase"];
        assert_eq!(phase["type"], "string");
        assert_eq!(
            phase["enum"],
            json!(["approach", "close", "hold", "slip_response", "release"])
        );
        assert!(phase["description"]
            .as_str()
            .unwrap()
            .contains("`hold`: Lifting"));
        // A tagged enum: one object of all its fields, the exact variants under anyOf.
        let outcome = schema(OUTCOME).unwrap();
        let how = &outcome["properties"]["report"]["properties"]["outcome"];
        assert_eq!(how["type"], "object");
        assert_eq!(how["required"], json!(["kind"]));
        let kinds = how["properties"]["kind"]["enum"].as_array().unwrap();
        assert!(kinds.contains(&json!("held")) && kinds.contains(&json!("aborted")));
        assert_eq!(how["properties"]["reason"]["type"], "string");
        assert_eq!(how["properties"]["max_force_n"]["type"], "number");
        assert_eq!(how["anyOf"].as_array().unwrap().len(), kinds.len());
        // Foxglove's own types are as derived: plain numbers, base64 bytes, no note.
        for (name, derived) in [
            (FRAME_TRANSFORM, derived::<FrameTransform>()),
            (POINT_CLOUD, derived::<PointCloud>()),
            (LOG, derived::<Log>()),
        ] {
            let mut ours = schema(name).unwrap();
            ours.as_object_mut().unwrap().remove("title");
            let mut theirs = derived;
            theirs.as_object_mut().unwrap().remove("title");
            assert_eq!(ours, theirs, "{name}");
        }
        let points = schema(POINT_CLOUD).unwrap();
        assert_eq!(points["properties"]["data"]["contentEncoding"], "base64");
        // Self-contained: Foxglove does not follow references.
        for name in ALL {
            let text = schema_json(name).unwrap();
            assert!(!text.contains("$ref") && !text.contains("$defs"), "{name}");
        }
    }
}
