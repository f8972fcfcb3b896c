//! The JSON response format: schema for `response_format` and its parser.

use crate::number::{read_number, NumberError};
use crate::text::{quote, strip_think};
use crate::{
    validate, ApertureRange, DeviationDirection, Field, ForceDeviation, Level, ParseError,
    ParsedPlan,
};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use serde_json::value::RawValue;
use serde_json::{Map, Value};
use std::collections::HashMap;

/// The plan as the LLM writes it in JSON; its schema is sent as
/// `response_format`. Units are in the key names.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[schemars(
    title = "GraspPlan",
    description = "Grasp plan for a two-finger force-controlled gripper: estimated object properties and slip response. Units are in the key names."
)]
pub struct JsonPlan {
    /// What the grasp should be, from the user's instruction, with the object's relevant physical traits.
    pub grasp_description: String,
    /// True to hold and lift the object; false for a probing grasp that only squeezes and releases it.
    pub complete_grasp: bool,
    /// Weight class of the object.
    pub weight: Option<Level>,
    /// Estimated mass of the object as described, in grams.
    pub mass_g: f64,
    /// Compliance class of the object (high = soft).
    pub compliance: Option<Level>,
    /// Estimated spring constant k in N/m (about 20 for very soft, 2000 for very stiff objects).
    pub k_n_per_m: f64,
    /// Estimated Coulomb friction coefficient between the fingertips and the object.
    pub friction_coefficient: f64,
    /// Aperture in mm at which the fingers should come to rest on the object, usually a little under its width.
    pub goal_aperture_mm: f64,
    /// How much further to close, in mm, if the object slips (the closing step dx).
    pub dx_mm: f64,
    /// How much to raise the output force, in N, if the object slips (the force step dF): normally max(0.01, k * dx_mm * 0.0001).
    pub df_n: f64,
    /// Null unless the task calls for a softer or firmer grip than mass * g / friction.
    pub force_deviation: Option<ForceDeviation>,
}

impl From<&ParsedPlan> for JsonPlan {
    fn from(p: &ParsedPlan) -> Self {
        JsonPlan {
            grasp_description: p.grasp_description.clone(),
            complete_grasp: p.complete_grasp,
            weight: p.weight,
            mass_g: p.mass_g,
            compliance: p.compliance,
            k_n_per_m: p.k_n_per_m,
            friction_coefficient: p.friction_coefficient,
            goal_aperture_mm: p.goal_aperture_mm,
            dx_mm: p.dx_mm,
            df_n: p.df_n,
            force_deviation: p.force_deviation.clone(),
        }
    }
}

/// The JSON keys of [`JsonPlan`], in order.
pub const JSON_KEYS: [&str; 11] = [
    "grasp_description",
    "complete_grasp",
    "weight",
    "mass_g",
    "compliance",
    "k_n_per_m",
    "friction_coefficient",
    "goal_aperture_mm",
    "dx_mm",
    "df_n",
    "force_deviation",
];

/// Deepest `$ref` nesting inlined; our types are not recursive, this only
/// guards against a future recursive type looping forever.
const MAX_INLINE_DEPTH: usize = 16;

/// The JSON Schema of [`JsonPlan`], made OpenAI strict-mode compatible.
///
/// Post-processing of the schemars output: `$ref`s inlined and `$defs`
/// dropped, every property listed in `required`, `additionalProperties:
/// false` on every object, `oneOf` of constants turned into `enum`, and
/// keywords strict mode rejects (`format`, `default`, `$schema`) removed.
/// Optional values stay nullable types (`["number", "null"]` or an `anyOf`
/// with `{"type": "null"}`), never missing keys.
pub fn plan_json_schema() -> Value {
    let mut root = schemars::schema_for!(JsonPlan).to_value();
    let defs = match &mut root {
        Value::Object(m) => {
            m.remove("$schema");
            let defs = m.remove("$defs").or_else(|| m.remove("definitions"));
            match defs {
                Some(Value::Object(d)) => d,
                _ => Map::new(),
            }
        }
        _ => Map::new(),
    };
    strictify(&mut root, &defs, 0);
    root
}

fn strictify(v: &mut Value, defs: &Map<String, Value>, depth: usize) {
    match v {
        Value::Array(items) => items.iter_mut().for_each(|i| strictify(i, defs, depth)),
        Value::Object(m) => {
            if let Some(Value::String(r)) = m.get("$ref").cloned() {
                let name = r.rsplit('/').next().unwrap_or("");
                if let (Some(Value::Object(target)), true) =
                    (defs.get(name), depth < MAX_INLINE_DEPTH)
                {
                    m.remove("$ref");
                    for (k, val) in target {
                        // Keep the referring site's own description.
                        m.entry(k.clone()).or_insert_with(|| val.clone());
                    }
                    strictify(v, defs, depth + 1);
                    return;
                }
            }
            for k in ["format", "default", "$schema", "examples"] {
                m.remove(k);
            }
            if let Some(one_of) = m.remove("oneOf") {
                m.insert("anyOf".to_string(), one_of);
            }
            collapse_consts(m);
            for val in m.values_mut() {
                strictify(val, defs, depth);
            }
            if let Some(Value::Object(props)) = m.get("properties") {
                let keys: Vec<Value> = props.keys().cloned().map(Value::String).collect();
                m.insert("required".to_string(), Value::Array(keys));
                m.insert("additionalProperties".to_string(), Value::Bool(false));
            } else if m.get("type").and_then(Value::as_str) == Some("object") {
                m.insert("additionalProperties".to_string(), Value::Bool(false));
            }
        }
        _ => {}
    }
}

/// `anyOf: [{const: "a"}, {const: "b"}]` becomes `type: string, enum: [a, b]`.
fn collapse_consts(m: &mut Map<String, Value>) {
    let Some(Value::Array(alts)) = m.get("anyOf") else {
        return;
    };
    let consts: Option<Vec<Value>> = alts
        .iter()
        .map(|a| a.get("const").filter(|c| c.is_string()).cloned())
        .collect();
    if let Some(values) = consts.filter(|c| !c.is_empty()) {
        m.remove("anyOf");
        m.insert("type".to_string(), Value::String("string".to_string()));
        m.insert("enum".to_string(), Value::Array(values));
    }
}

/// The `response_format` object for an OpenAI-compatible chat request.
///
/// # Example
/// ```
/// let rf = deligrasp_planner::response_format_json_schema();
/// assert_eq!(rf["type"], "json_schema");
/// assert_eq!(rf["json_schema"]["strict"], true);
/// assert_eq!(rf["json_schema"]["schema"]["additionalProperties"], false);
/// ```
pub fn response_format_json_schema() -> Value {
    serde_json::json!({
        "type": "json_schema",
        "json_schema": {
            "name": "deligrasp_grasp_plan",
            "strict": true,
            "schema": plan_json_schema(),
        }
    })
}

/// At most this many `{` positions are tried, so adversarial input stays linear-ish.
const MAX_JSON_CANDIDATES: usize = 64;

/// Whether `key` is one a plan had before it took its project-wide name.
fn is_former_key(key: &str) -> bool {
    crate::error::FORMER_NAMES
        .iter()
        .any(|(_, name)| *name == key)
}

fn has_plan_keys(m: &Map<String, Value>) -> bool {
    m.keys()
        .any(|k| JSON_KEYS.contains(&k.as_str()) || is_former_key(k))
}

/// The plan object of a response, with each key's value as the model wrote it.
struct Found {
    map: Map<String, Value>,
    /// Key -> the value's text in the response (`1e-30`, `"200 g"`).
    raw: HashMap<String, String>,
}

/// Each key's value as written in `object`, the text of one JSON object.
fn raw_values(object: &str) -> HashMap<String, String> {
    serde_json::from_str::<HashMap<String, Box<RawValue>>>(object)
        .map(|m| {
            m.into_iter()
                .map(|(k, v)| (k, v.get().to_string()))
                .collect()
        })
        .unwrap_or_default()
}

/// Finds the plan object in a response: bare, fenced, or with prose around.
fn find_object(text: &str, warnings: &mut Vec<String>) -> Result<Found, ParseError> {
    let mut first_error: Option<String> = None;
    for (i, _) in text.match_indices('{').take(MAX_JSON_CANDIDATES) {
        let Some(tail) = text.get(i..) else { continue };
        let mut stream = serde_json::Deserializer::from_str(tail).into_iter::<Value>();
        let next = stream.next();
        let written = tail.get(..stream.byte_offset()).unwrap_or("");
        match next {
            Some(Ok(Value::Object(m))) => {
                if has_plan_keys(&m) {
                    let raw = raw_values(written);
                    return Ok(Found { map: m, raw });
                }
                // A wrapper such as {"plan": {...}}.
                let inner = m.iter().find_map(|(k, v)| match v {
                    Value::Object(o) if has_plan_keys(o) => Some((k.clone(), o.clone())),
                    _ => None,
                });
                if let Some((k, o)) = inner {
                    warnings.push(format!("read the plan from inside the {k:?} key"));
                    let inner_written = raw_values(written).remove(&k).unwrap_or_default();
                    let raw = raw_values(&inner_written);
                    return Ok(Found { map: o, raw });
                }
            }
            Some(Err(e)) if first_error.is_none() => first_error = Some(e.to_string()),
            _ => {}
        }
    }
    Err(match first_error {
        Some(message) => ParseError::InvalidJson { message },
        None => ParseError::NoJsonObject,
    })
}

struct JsonReader<'a> {
    map: &'a Map<String, Value>,
    /// Each key's value as the model wrote it.
    raw: &'a HashMap<String, String>,
    warnings: Vec<String>,
}

/// `"key": value` for an error, the value as the model wrote it (else re-serialised).
fn pair_written(key: &str, v: &Value, raw: Option<&String>) -> String {
    match raw {
        Some(written) => quote(&format!("\"{key}\": {written}")),
        None => quote(&format!("\"{key}\": {v}")),
    }
}

fn missing(field: Field) -> ParseError {
    let expected = match field {
        Field::GraspDescription => "a \"grasp_description\" string",
        Field::CompleteGrasp => "a \"complete_grasp\" boolean",
        _ => "a number for this key",
    };
    ParseError::MissingField { field, expected }
}

impl JsonReader<'_> {
    /// `"key": value` as the model wrote it.
    fn pair(&self, key: &str, v: &Value) -> String {
        pair_written(key, v, self.raw.get(key))
    }
    /// The key `field` is given under: its name, or failing that its former name
    /// (a key that is null counts as not given).
    fn key(&self, field: Field) -> &'static str {
        std::iter::once(field.name())
            .chain(field.former_name())
            .find(|k| self.given(k).is_some())
            .unwrap_or(field.name())
    }

    /// The value under `key`, unless it is null.
    fn given(&self, key: &str) -> Option<&Value> {
        self.map.get(key).filter(|v| !v.is_null())
    }

    fn get(&self, field: Field) -> Option<&Value> {
        self.given(self.key(field))
    }

    fn number_value(&mut self, field: Field, key: &str, v: &Value) -> Result<f64, ParseError> {
        match v {
            Value::Number(n) => n.as_f64().ok_or(ParseError::NonFinite {
                field,
                line: self.pair(key, v),
            }),
            Value::String(s) => match read_number(s) {
                Ok(r) => {
                    self.warnings
                        .push(format!("{field}: read a number from the string {s:?}"));
                    self.warnings
                        .extend(r.warnings.iter().map(|w| format!("{field}: {w}")));
                    Ok(r.value)
                }
                Err(NumberError::NotFound) => Err(ParseError::InvalidNumber {
                    field,
                    line: self.pair(key, v),
                }),
                Err(NumberError::NonFinite) => Err(ParseError::NonFinite {
                    field,
                    line: self.pair(key, v),
                }),
            },
            _ => Err(ParseError::WrongType {
                field,
                expected: "a number",
                line: self.pair(key, v),
            }),
        }
    }

    fn number(&mut self, field: Field) -> Result<(f64, String), ParseError> {
        let key = self.key(field);
        let v = self.given(key).cloned().ok_or(missing(field))?;
        if key != field.name() {
            self.warnings
                .push(format!("read \"{key}\" under its current name \"{field}\""));
        } else if let Some(former) = field.former_name().filter(|k| self.map.contains_key(*k)) {
            self.warnings
                .push(format!("ignored \"{former}\": \"{field}\" is given too"));
        }
        let n = self.number_value(field, key, &v)?;
        Ok((n, self.pair(key, &v)))
    }

    fn level(&mut self, field: Field) -> Result<Option<Level>, ParseError> {
        let Some(v) = self.get(field) else {
            return Ok(None);
        };
        let bad = || ParseError::InvalidChoice {
            field,
            expected: "high, medium, low, null",
            line: self.pair(field.name(), v),
        };
        match v.as_str().map(|s| s.trim().to_lowercase()).as_deref() {
            Some("high") => Ok(Some(Level::High)),
            Some("medium") | Some("moderate") => Ok(Some(Level::Medium)),
            Some("low") => Ok(Some(Level::Low)),
            _ => Err(bad()),
        }
    }

    fn complete(&mut self) -> Result<bool, ParseError> {
        let field = Field::CompleteGrasp;
        let v = self.get(field).ok_or(missing(field))?;
        match v {
            Value::Bool(b) => Ok(*b),
            Value::String(s) => {
                let b = match s.trim().to_lowercase().as_str() {
                    "true" | "complete" | "yes" => true,
                    "false" | "incomplete" | "no" => false,
                    _ => {
                        return Err(ParseError::InvalidChoice {
                            field,
                            expected: "true, false",
                            line: self.pair(field.name(), v),
                        })
                    }
                };
                self.warnings
                    .push(format!("{field}: read a boolean from the string {s:?}"));
                Ok(b)
            }
            _ => Err(ParseError::WrongType {
                field,
                expected: "a boolean",
                line: self.pair(field.name(), v),
            }),
        }
    }

    fn deviation(&mut self) -> Result<Option<ForceDeviation>, ParseError> {
        let field = Field::ForceDeviation;
        let Some(v) = self.get(field).cloned() else {
            return Ok(None);
        };
        let line = self.pair(field.name(), &v);
        let Value::Object(o) = &v else {
            return Err(ParseError::WrongType {
                field,
                expected: "an object or null",
                line,
            });
        };
        let direction = match o
            .get("direction")
            .and_then(Value::as_str)
            .map(|s| s.trim().to_lowercase())
            .as_deref()
        {
            Some("lower") => DeviationDirection::Lower,
            Some("higher") => DeviationDirection::Higher,
            _ => {
                return Err(ParseError::InvalidChoice {
                    field,
                    expected: "direction lower, higher",
                    line,
                })
            }
        };
        let force_n = match o.get("force_n").filter(|f| !f.is_null()) {
            None => None,
            Some(f) => {
                let n = self.number_value(field, "force_n", f)?;
                Some(validate::positive_force(field, n, &line)?)
            }
        };
        let reason = match o.get("reason") {
            Some(Value::String(s)) => s.trim().to_string(),
            _ => {
                self.warnings
                    .push("force_deviation: no reason given".to_string());
                String::new()
            }
        };
        Ok(Some(ForceDeviation {
            direction,
            force_n,
            reason,
        }))
    }
}

/// Parses a JSON-format response (see [`response_format_json_schema`]).
///
/// Accepts the object bare, inside a code fence, after a `<think>` block or
/// with prose around it. Numbers given as strings are read leniently (with a
/// warning); the same range checks as [`crate::parse_descriptor`] apply.
///
/// # Errors
/// [`ParseError`]: no object, invalid JSON, a missing or mistyped field, or
/// an out-of-range value; field errors quote the `"key": value` pair.
///
/// # Example
/// ```
/// use deligrasp_planner::{parse_json_response, ApertureRange};
/// let response = r#"```json
/// {"grasp_description": "pick a mandarin", "complete_grasp": true, "weight": "medium",
///  "mass_g": 150, "compliance": "low", "k_n_per_m": 500,
///  "friction_coefficient": 0.8, "goal_aperture_mm": 45, "dx_mm": 2,
///  "df_n": 0.1, "force_deviation": null}
/// ```"#;
/// let plan = parse_json_response(response, &ApertureRange::default())?;
/// assert_eq!(plan.mass_g, 150.0);
/// # Ok::<(), deligrasp_planner::ParseError>(())
/// ```
pub fn parse_json_response(
    text: &str,
    apertures: &ApertureRange,
) -> Result<ParsedPlan, ParseError> {
    apertures.check()?;
    let visible = strip_think(text);
    let mut warnings = Vec::new();
    let Found { map, raw } = find_object(&visible, &mut warnings)?;
    let unknown: Vec<&String> = map
        .keys()
        .filter(|k| !JSON_KEYS.contains(&k.as_str()) && !is_former_key(k))
        .collect();
    if !unknown.is_empty() {
        warnings.push(format!("ignored unknown keys: {unknown:?}"));
    }
    let mut r = JsonReader {
        map: &map,
        raw: &raw,
        warnings,
    };
    let grasp_description = match r.get(Field::GraspDescription) {
        Some(Value::String(s)) => s.trim().to_string(),
        Some(v) => {
            return Err(ParseError::WrongType {
                field: Field::GraspDescription,
                expected: "a string",
                line: r.pair("grasp_description", v),
            })
        }
        None => return Err(missing(Field::GraspDescription)),
    };
    let complete_grasp = r.complete()?;
    let weight = r.level(Field::Weight)?;
    let compliance = r.level(Field::Compliance)?;
    let (m, line) = r.number(Field::MassG)?;
    let mass_g = validate::mass_g(Field::MassG, m, &line)?;
    let (k, line) = r.number(Field::KNPerM)?;
    let k_n_per_m = validate::spring(k, &line)?;
    let (mu, line) = r.number(Field::FrictionCoefficient)?;
    let friction_coefficient = validate::friction(mu, &line)?;
    let (g, line) = r.number(Field::GoalApertureMm)?;
    let goal_aperture_mm = validate::goal_aperture(g, apertures, &line)?;
    let (c, line) = r.number(Field::DxMm)?;
    let dx_mm = validate::closure(Field::DxMm, c, apertures, &line)?;
    let (f, line) = r.number(Field::DfN)?;
    let df_n = validate::force_step(Field::DfN, f, &line)?;
    let force_deviation = r.deviation()?;
    Ok(ParsedPlan {
        grasp_description,
        complete_grasp,
        weight,
        mass_g,
        compliance,
        k_n_per_m,
        friction_coefficient,
        goal_aperture_mm,
        dx_mm,
        df_n,
        force_deviation,
        mass_comparisons: None,
        warnings: r.warnings,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_response_with_the_former_key_names_still_parses() {
        let response = r#"{"grasp_description": "pick a mandarin", "complete_grasp": true,
            "weight": "medium", "mass_g": 150, "compliance": "low",
            "spring_constant_n_per_m": 500, "friction_coefficient": 0.8,
            "goal_aperture_mm": 45, "slip_closure_mm": 2, "slip_force_increase_n": 0.1,
            "force_deviation": null}"#;
        let plan = parse_json_response(response, &ApertureRange::default()).unwrap();
        assert_eq!(plan.k_n_per_m, 500.0);
        assert_eq!(plan.dx_mm, 2.0);
        assert_eq!(plan.df_n, 0.1);
        assert!(
            plan.warnings
                .iter()
                .any(|w| w.contains("\"slip_closure_mm\"") && w.contains("\"dx_mm\"")),
            "{:?}",
            plan.warnings
        );
        assert!(!plan.warnings.iter().any(|w| w.contains("unknown keys")));
    }

    #[test]
    fn the_current_name_wins_over_a_former_one() {
        let response = r#"{"grasp_description": "x", "complete_grasp": true, "weight": null,
            "mass_g": 10, "compliance": null, "k_n_per_m": 300,
            "spring_constant_n_per_m": 900, "friction_coefficient": 0.5,
            "goal_aperture_mm": 20, "dx_mm": 1, "df_n": 0.03, "force_deviation": null}"#;
        let plan = parse_json_response(response, &ApertureRange::default()).unwrap();
        assert_eq!(plan.k_n_per_m, 300.0);
        assert!(plan.warnings.iter().all(|w| !w.contains("current name")));
        assert!(
            plan.warnings
                .iter()
                .any(|w| w.contains("ignored \"spring_constant_n_per_m\"")),
            "{:?}",
            plan.warnings
        );
    }

    #[test]
    fn a_null_current_key_falls_back_to_the_former_one() {
        let response = r#"{"grasp_description": "x", "complete_grasp": true, "weight": null,
            "mass_g": 10, "compliance": null, "k_n_per_m": null,
            "spring_constant_n_per_m": 900, "friction_coefficient": 0.5,
            "goal_aperture_mm": 20, "dx_mm": 1, "df_n": 0.03, "force_deviation": null}"#;
        let plan = parse_json_response(response, &ApertureRange::default()).unwrap();
        assert_eq!(plan.k_n_per_m, 900.0);
    }

    #[test]
    fn a_cached_plan_with_the_former_field_names_deserializes() {
        let old = serde_json::json!({
            "goal_aperture_mm": 30.0, "complete_grasp": true, "f_min_n": 1.0,
            "force_step_n": 0.05, "closure_step_mm": 2.0, "warnings": []
        });
        let plan: crate::DirectPlan = serde_json::from_value(old).unwrap();
        assert_eq!((plan.df_n, plan.dx_mm), (0.05, 2.0));
    }
}
