//! The JSON schema is OpenAI strict-mode compatible and matches the keys.

use deligrasp_planner::{
    parse_descriptor, parse_json_response, plan_json_schema, response_format_json_schema,
    ApertureRange, JsonPlan, JSON_KEYS,
};
use serde_json::Value;

/// Walks every subschema and checks the strict-mode rules.
fn check_strict(v: &Value, path: &str, problems: &mut Vec<String>) {
    match v {
        Value::Object(m) => {
            for bad in [
                "$ref",
                "$defs",
                "definitions",
                "oneOf",
                "format",
                "default",
                "$schema",
            ] {
                if m.contains_key(bad) {
                    problems.push(format!("{path}: has {bad}"));
                }
            }
            if let Some(Value::Object(props)) = m.get("properties") {
                let mut req: Vec<&str> = m
                    .get("required")
                    .and_then(Value::as_array)
                    .map(|a| a.iter().filter_map(Value::as_str).collect())
                    .unwrap_or_default();
                req.sort_unstable();
                let mut keys: Vec<&str> = props.keys().map(String::as_str).collect();
                keys.sort_unstable();
                if req != keys {
                    problems.push(format!("{path}: required {req:?} != properties {keys:?}"));
                }
                if m.get("additionalProperties") != Some(&Value::Bool(false)) {
                    problems.push(format!("{path}: additionalProperties is not false"));
                }
            }
            for (k, child) in m {
                check_strict(child, &format!("{path}/{k}"), problems);
            }
        }
        Value::Array(a) => {
            for (i, child) in a.iter().enumerate() {
                check_strict(child, &format!("{path}/{i}"), problems);
            }
        }
        _ => {}
    }
}

fn allows_null(v: &Value) -> bool {
    match v.get("type") {
        Some(Value::Array(t)) if t.contains(&Value::from("null")) => return true,
        Some(Value::String(t)) if t == "null" => return true,
        _ => {}
    }
    v.get("anyOf")
        .and_then(Value::as_array)
        .is_some_and(|alts| alts.iter().any(allows_null))
}

#[test]
fn schema_is_strict_mode_compatible() {
    let s = plan_json_schema();
    let mut problems = Vec::new();
    check_strict(&s, "#", &mut problems);
    assert!(problems.is_empty(), "{problems:#?}");
    let props = s["properties"].as_object().unwrap();
    let mut keys: Vec<&str> = props.keys().map(String::as_str).collect();
    keys.sort_unstable();
    let mut want = JSON_KEYS.to_vec();
    want.sort_unstable();
    assert_eq!(keys, want);
    for nullable in ["weight", "compliance", "force_deviation"] {
        assert!(allows_null(&props[nullable]), "{nullable} is not nullable");
    }
    for required in ["mass_g", "complete_grasp", "grasp_description"] {
        assert!(!allows_null(&props[required]), "{required} is nullable");
    }
    let dev = props["force_deviation"]["anyOf"]
        .as_array()
        .unwrap()
        .iter()
        .find(|a| a.get("properties").is_some())
        .unwrap();
    assert!(allows_null(&dev["properties"]["force_n"]));
    assert_eq!(
        dev["properties"]["direction"]["enum"],
        serde_json::json!(["lower", "higher"])
    );
}

#[test]
fn response_format_wraps_the_schema() {
    let rf = response_format_json_schema();
    assert_eq!(rf["type"], "json_schema");
    assert_eq!(rf["json_schema"]["strict"], true);
    assert!(rf["json_schema"]["name"]
        .as_str()
        .is_some_and(|n| !n.is_empty()));
    assert_eq!(rf["json_schema"]["schema"], plan_json_schema());
}

#[test]
fn template_plan_round_trips_through_json() {
    let r = ApertureRange::default();
    let text = include_str!("fixtures/deviation_with_force.txt");
    let plan = parse_descriptor(text, &r).unwrap();
    let json = serde_json::to_string(&JsonPlan::from(&plan)).unwrap();
    let value: Value = serde_json::from_str(&json).unwrap();
    let mut keys: Vec<&str> = value
        .as_object()
        .unwrap()
        .keys()
        .map(String::as_str)
        .collect();
    keys.sort_unstable();
    let mut want = JSON_KEYS.to_vec();
    want.sort_unstable();
    assert_eq!(keys, want, "null optionals are present keys, not missing");
    let back = parse_json_response(&json, &r).unwrap();
    assert_eq!(JsonPlan::from(&back), JsonPlan::from(&plan));
}
