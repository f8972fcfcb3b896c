//! JSON Schemas of every message type, by schema name.
//!
//! Our own types are named `deligrasp.<Type>`; Foxglove's well-known schemas keep their
//! exact names and field lists (`foxglove.Log`, `foxglove.PointCloud`,
//! `foxglove.FrameTransform`) so Foxglove draws them. Floats that may be non-finite are
//! typed `number` or `string` (`"NaN"`, `"Infinity"`; see [`crate::json`]).
//!
//! ```
//! let schema = deligrasp_log::schema::schema_json(deligrasp_log::schema::SAMPLE).unwrap();
//! assert!(schema.contains("contact_force_n"));
//! ```

use serde_json::{json, Value};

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
/// Foxglove's text log schema.
pub const LOG: &str = "foxglove.Log";
/// Foxglove's point cloud schema.
pub const POINT_CLOUD: &str = "foxglove.PointCloud";
/// Foxglove's transform schema.
pub const FRAME_TRANSFORM: &str = "foxglove.FrameTransform";

/// Every schema name this crate writes.
pub const ALL: [&str; 10] = [
    PLAN,
    COMMAND,
    SAMPLE,
    STEP,
    OUTCOME,
    BUS_COUNTERS,
    SERVO_ERROR,
    LOG,
    POINT_CLOUD,
    FRAME_TRANSFORM,
];

fn num(description: &str) -> Value {
    json!({"type": ["number", "string"], "description": description})
}

fn int(description: &str) -> Value {
    json!({"type": "integer", "minimum": 0, "description": description})
}

fn string(description: &str) -> Value {
    json!({"type": "string", "description": description})
}

fn boolean(description: &str) -> Value {
    json!({"type": "boolean", "description": description})
}

fn nullable(mut v: Value) -> Value {
    if let Some(t) = v.get("type").cloned() {
        let mut types: Vec<Value> = match t {
            Value::Array(a) => a,
            other => vec![other],
        };
        types.push(json!("null"));
        v["type"] = Value::Array(types);
    }
    v
}

fn object(title: &str, description: &str, properties: Value) -> Value {
    json!({
        "title": title,
        "description": description,
        "type": "object",
        "properties": properties,
    })
}

fn phase() -> Value {
    json!({
        "type": "string",
        "enum": ["approach", "close", "hold", "slip_response", "release"],
        "description": "Which part of the grasp",
    })
}

fn pair(description: &str) -> Value {
    json!({"type": "array", "items": {"type": ["number", "string"]}, "minItems": 2,
           "maxItems": 2, "description": description})
}

fn time() -> Value {
    json!({
        "type": "object", "title": "time",
        "properties": {
            "sec": {"type": "integer", "minimum": 0},
            "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999},
        },
    })
}

fn vector3() -> Value {
    json!({"type": "object", "title": "foxglove.Vector3", "properties": {
        "x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}}})
}

fn quaternion() -> Value {
    json!({"type": "object", "title": "foxglove.Quaternion", "properties": {
        "x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"},
        "w": {"type": "number"}}})
}

fn step() -> Value {
    object(
        STEP,
        "One controller step: a command and the state it settled to",
        json!({
            "index": int("Step number within the grasp, from 0"),
            "phase": phase(),
            "t_s": num("Gripper clock when the step settled, s"),
            "command_aperture_mm": num("Commanded aperture, mm"),
            "force_limit_n": num("Commanded force limit, N"),
            "aperture_mm": num("Measured aperture after settling, mm"),
            "contact_force_n": num("Sensed contact force after settling, N"),
        }),
    )
}

fn open_object(description: &str) -> Value {
    json!({"type": "object", "description": description})
}

/// The JSON Schema of `name`, or `None` for a name this crate does not write.
pub fn schema(name: &str) -> Option<Value> {
    Some(match name {
        PLAN => plan_schema(),
        COMMAND => command_schema(),
        SAMPLE => sample_schema(),
        STEP => step(),
        OUTCOME => outcome_schema(),
        BUS_COUNTERS => bus_counters_schema(),
        SERVO_ERROR => servo_error_schema(),
        LOG => log_schema(),
        POINT_CLOUD => point_cloud_schema(),
        FRAME_TRANSFORM => frame_transform_schema(),
        _ => return None,
    })
}

/// The plan message.
fn plan_schema() -> Value {
    object(
        PLAN,
        "The grasp plan: estimates, derived controller inputs with every clamp, warnings",
        json!({
            "description": string("The object, in words"),
            "verb": string("The grasp verb (pick, check ripeness)"),
            "strategy": string("Strategy name (dg, dg_direct, in_place_2n, ...)"),
            "source": string("Where the estimates came from (reference, user, llm, ...)"),
            "estimates": object("estimates", "The physical estimates", json!({
                "mass_g": num("Mass, g"),
                "friction_coefficient": num("Friction coefficient mu"),
                "k_n_per_m": num("Spring constant k, N/m"),
                "width_mm": num("Object width, mm"),
                "dx_mm": num("Closing step, mm"),
                "complete_grasp": boolean("Lift and hold (true) or check (false)"),
                "target_force_override_n": nullable(num("Stated target force, N")),
            })),
            "params": object("params", "The controller's inputs", json!({
                "goal_aperture_mm": num("Goal aperture, mm"),
                "start_aperture_mm": num("Where closing starts, mm"),
                "required_force_n": num("F_min before clamping, N"),
                "target_force_n": num("Contact force to reach, N"),
                "dx_mm": num("Closing step, mm"),
                "df_n": num("Force step, N"),
                "complete_grasp": boolean("Lift and hold after closing"),
                "limits": open_object("Gripper limits: min/max force (N), aperture (mm)"),
                "feasible": boolean("F_min within the gripper's maximum force"),
                "clamps": {"type": "array", "items": object("clamp", "A clamped value",
                    json!({"field": string("Which input"), "from": num("Asked"),
                           "to": num("Used"), "reason": string("Why")}))},
            })),
            "catalog_id": nullable(int("Catalog id of the object")),
            "planner": {"type": ["object", "null"], "description":
                "The planner (variant, model, response_format, valid_answers, planning_s)"},
            "warnings": {"type": "array", "items": {"type": "string"}},
        }),
    )
}

/// A gripper command.
fn command_schema() -> Value {
    object(
        COMMAND,
        "One gripper command",
        json!({
            "t_s": num("Gripper clock right after sending, s"),
            "phase": phase(),
            "aperture_mm": num("Goal aperture, mm"),
            "force_limit_n": num("Total force limit of both fingers, N"),
        }),
    )
}

/// A sensor sample.
fn sample_schema() -> Value {
    object(
        SAMPLE,
        "One sensor sample",
        json!({
            "t_s": num("Gripper clock, s"),
            "phase": phase(),
            "aperture_mm": num("Measured distance between the fingers, mm"),
            "finger_force_n": pair("Contact force per finger (left, right), N"),
            "contact_force_n": num("Total contact force, N"),
            "force_limit_n": num("Force limit in effect, N"),
            "moving": boolean("The fingers were still moving"),
            "position_ticks": {"type": "array", "items": {"type": "integer"},
                "description": "Present position register per servo (left, right), ticks"},
            "load_ticks": {"type": "array", "items": {"type": "integer"},
                "description": "Present load register per servo (left, right), ticks"},
        }),
    )
}

/// How the run ended.
fn outcome_schema() -> Value {
    object(
        OUTCOME,
        "How the run ended: the controller's report or the error that stopped it",
        json!({
            "t_s": nullable(num("Gripper clock at the end, s")),
            "report": {"type": ["object", "null"], "description":
                "GraspReport: strategy, outcome {kind, ...}, final_aperture_mm, \
                 applied_force_n, contact_force_n, final_contact_force_n, stiffness \
                 {k_n_per_m, k_max_n_per_m, samples}, steps, slip_events, timings \
                 {closing_s, hold_s, total_s}, ground_truth",
                "properties": {"steps": {"type": "array", "items": step()}}},
            "error": {"type": ["string", "null"], "description": "What stopped the run"},
            "interrupted": boolean("The user interrupted the run (Ctrl-C)"),
        }),
    )
}

/// The bus counters.
fn bus_counters_schema() -> Value {
    object(
        BUS_COUNTERS,
        "Dynamixel bus statistics, cumulative",
        json!({
            "t_s": num("Gripper clock, s"),
            "port": string("Serial port"),
            "counters": object("counters", "Counts since the bus was opened", json!({
                "sent": int("Requests written (retries included)"),
                "received": int("Valid status packets accepted"),
                "retried": int("Requests re-sent"),
                "timed_out": int("Attempts that hit the reply deadline"),
                "bad_checksum": int("Packets with a bad checksum or CRC"),
                "bad_length": int("Packets with an impossible length"),
                "wrong_id": int("Packets from another motor"),
                "malformed": int("Other malformed packets"),
                "garbage_bytes": int("Bytes skipped before a header"),
                "echo_discarded": int("Echoes removed"),
                "echo_mismatch": int("Echoes that differed from the request"),
                "servo_errors": int("Replies with the error byte set"),
                "failed": int("Calls that got no reply"),
            })),
        }),
    )
}

/// A servo error.
fn servo_error_schema() -> Value {
    object(
        SERVO_ERROR,
        "A servo reported an error byte",
        json!({
            "t_s": num("Gripper clock, s"),
            "device": string("Which motor"),
            "error_flags": int("The raw error byte"),
            "detail": string("The decoded flags"),
        }),
    )
}

/// Foxglove's log message.
fn log_schema() -> Value {
    object(
        LOG,
        "A log message",
        json!({
            "timestamp": time(),
            "level": {"type": "integer", "enum": [0, 1, 2, 3, 4, 5], "description":
                "0 UNKNOWN, 1 DEBUG, 2 INFO, 3 WARNING, 4 ERROR, 5 FATAL"},
            "message": string("Log message"),
            "name": string("Process or node name"),
            "file": string("Filename"),
            "line": int("Line number in the file"),
        }),
    )
}

/// Foxglove's point cloud.
fn point_cloud_schema() -> Value {
    object(
        POINT_CLOUD,
        "A collection of N-dimensional points",
        json!({
            "timestamp": time(),
            "frame_id": string("Frame of reference"),
            "pose": {"type": "object", "title": "foxglove.Pose", "properties": {
                "position": vector3(), "orientation": quaternion()}},
            "point_stride": int("Number of bytes between points in data"),
            "fields": {"type": "array", "items": {"type": "object",
                "title": "foxglove.PackedElementField", "properties": {
                    "name": string("Name of the field"),
                    "offset": int("Byte offset from start of data buffer"),
                    "type": {"type": "integer", "enum": [0, 1, 2, 3, 4, 5, 6, 7, 8],
                        "description": "foxglove.NumericType: 7 FLOAT32, 8 FLOAT64"},
                }}},
            "data": {"type": "string", "contentEncoding": "base64",
                "description": "Point data, interpreted using fields"},
        }),
    )
}

/// Foxglove's frame transform.
fn frame_transform_schema() -> Value {
    object(
        FRAME_TRANSFORM,
        "A transform between two reference frames in 3D space",
        json!({
            "timestamp": time(),
            "parent_frame_id": string("Name of the parent frame"),
            "child_frame_id": string("Name of the child frame"),
            "translation": vector3(),
            "rotation": quaternion(),
        }),
    )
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
}
