//! The typed messages of a run log, one Rust type per schema, and the topics they go on.
//!
//! Our own types are JSON with a JSON Schema named `deligrasp.<Type>` (see
//! [`crate::schema`]); what Foxglove can draw uses its well-known schemas
//! (`foxglove.Log`, `foxglove.PointCloud`, `foxglove.FrameTransform`). Field names carry
//! their units and match the core types (`aperture_mm`, `contact_force_n`, `t_s`).

use std::collections::BTreeMap;

use deligrasp_core::arm::ArmSample;
use deligrasp_core::controller::{GraspReport, Phase};
use deligrasp_core::dynamixel::bus::BusCounters;
use deligrasp_core::params::{Estimates, GraspParams};
use deligrasp_core::sim::SimObject;
use deligrasp_core::{GripperCommand, GripperState};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use serde_json::Value;

/// Topic names, one per message type.
pub mod topics {
    /// [`PlanMessage`](super::PlanMessage): the plan, once per run.
    pub const PLAN: &str = "/deligrasp/plan";
    /// [`CommandMessage`](super::CommandMessage): every gripper command.
    pub const COMMAND: &str = "/gripper/command";
    /// [`SampleMessage`](super::SampleMessage): every sensor sample.
    pub const SAMPLE: &str = "/gripper/state";
    /// `StepRecord`: every controller step.
    pub const STEP: &str = "/controller/step";
    /// [`OutcomeMessage`](super::OutcomeMessage): how the run ended, once.
    pub const OUTCOME: &str = "/deligrasp/outcome";
    /// [`BusCountersMessage`](super::BusCountersMessage): bus statistics (real gripper).
    pub const BUS_COUNTERS: &str = "/gripper/bus_counters";
    /// [`ServoErrorMessage`](super::ServoErrorMessage): servo error flags (real gripper).
    pub const SERVO_ERROR: &str = "/gripper/servo_error";
    /// [`Log`](super::Log) (`foxglove.Log`): text events.
    pub const LOG: &str = "/log";
    /// [`PointCloud`](super::PointCloud) (`foxglove.PointCloud`): the object's points.
    pub const POINTS: &str = "/perception/points";
    /// [`FrameTransform`](super::FrameTransform) (`foxglove.FrameTransform`): the grasp
    /// pose (`grasp` in `camera`) and, on an arm, the tool's path (`tool` in `base`).
    pub const TF: &str = "/tf";
    /// [`ArmMessage`](super::ArmMessage): every reading of the arm (on an arm only).
    pub const ARM: &str = "/arm/state";
    /// [`EmulatorMessage`](super::EmulatorMessage): what `sim-bus` emulates, served live
    /// only (`sim-bus --live`; no log has it).
    pub const EMULATOR: &str = "/sim/state";
}

/// The child frame of the grasp pose on [`topics::TF`].
pub const GRASP_FRAME: &str = "grasp";
/// The child frame of the tool's pose on [`topics::TF`], in [`BASE_FRAME`].
pub const TOOL_FRAME: &str = "tool";
/// The arm's base frame (z up), the parent of [`TOOL_FRAME`].
pub const BASE_FRAME: &str = "base";

/// Who produced the estimates, when an LLM planner was asked.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(default)]
pub struct PlannerInfo {
    /// Prompt variant (`descriptor`, `descriptor_cot`, `direct`, ...).
    pub variant: String,
    /// Model name as the server knows it (`gpt-4o`, `llama3.1:8b`), if an LLM was asked.
    pub model: Option<String>,
    /// Response format (`template` or `json`), if an LLM was asked.
    pub response_format: Option<String>,
    /// Number of valid LLM answers the ensemble combined.
    pub valid_answers: Option<u32>,
    /// Time the planner took, s (wall clock).
    pub planning_s: Option<f64>,
}

/// The plan: estimates, the derived controller inputs with every clamp, warnings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct PlanMessage {
    /// The object, in words.
    pub description: String,
    /// The grasp verb (`pick`, `check ripeness`).
    pub verb: String,
    /// Strategy name (`dg`, `dg_direct`, `in_place_2n`, ...).
    pub strategy: String,
    /// Where the estimates came from (`reference`, `user`, `reference_and_user`, `llm`).
    pub source: String,
    /// The physical estimates.
    pub estimates: Estimates,
    /// The controller's inputs: target and required force (N), steps, limits, clamps.
    pub params: GraspParams,
    /// Catalog id of the described object, if it is one.
    pub catalog_id: Option<u32>,
    /// The planner, when an LLM was asked.
    pub planner: Option<PlannerInfo>,
    /// Warnings raised while planning (beyond the clamps in `params`).
    pub warnings: Vec<String>,
}

/// One gripper command and when it was sent.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct CommandMessage {
    /// Gripper clock right after the command was sent, s.
    pub t_s: f64,
    /// Which part of the grasp.
    pub phase: Phase,
    /// Goal aperture, mm.
    pub aperture_mm: f64,
    /// Total force limit of both fingers, N.
    pub force_limit_n: f64,
}

impl CommandMessage {
    /// The command as the gripper received it.
    pub fn command(&self) -> GripperCommand {
        GripperCommand {
            aperture_mm: self.aperture_mm,
            force_limit_n: self.force_limit_n,
        }
    }

    /// A message for `command` sent in `phase` at gripper time `t_s`.
    pub fn new(phase: Phase, command: &GripperCommand, t_s: f64) -> Self {
        Self {
            t_s,
            phase,
            aperture_mm: command.aperture_mm,
            force_limit_n: command.force_limit_n,
        }
    }
}

/// One reading of the arm carrying the gripper.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct ArmMessage {
    /// Gripper clock when the arm was read, s.
    pub t_s: f64,
    /// Which part of the grasp.
    pub phase: Phase,
    /// Tool position in the arm's base frame (z up): x, y, z, mm.
    pub position_mm: [f64; 3],
    /// Whether a move was under way.
    pub moving: bool,
}

impl ArmMessage {
    /// A message for `sample` read in `phase`.
    pub fn new(phase: Phase, sample: &ArmSample) -> Self {
        Self {
            t_s: sample.t_s,
            phase,
            position_mm: sample.state.position_mm,
            moving: sample.state.moving,
        }
    }

    /// The tool's pose at `timestamp` as Foxglove draws it (its orientation is not
    /// followed: a lift only translates it).
    pub fn tool_pose(&self, timestamp: Time) -> FrameTransform {
        let [x, y, z] = self.position_mm.map(|mm| mm / 1000.0);
        FrameTransform {
            timestamp,
            parent_frame_id: BASE_FRAME.into(),
            child_frame_id: TOOL_FRAME.into(),
            translation: Vector3 { x, y, z },
            rotation: Quaternion {
                x: 0.0,
                y: 0.0,
                z: 0.0,
                w: 1.0,
            },
        }
    }
}

/// What `deligrasp sim-bus` emulates at one moment: the simulated object's truth and
/// the registers both emulated AX-12A servos hold, as a client on the bus would read
/// them (`sim-bus --live` serves it on [`topics::EMULATOR`], about 50 times a second).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct EmulatorMessage {
    /// The simulator's clock, s (from when sim-bus started).
    pub t_s: f64,
    /// The true distance between the fingers, mm.
    pub aperture_mm: f64,
    /// Where the fingers are driven to, mm.
    pub goal_aperture_mm: f64,
    /// The true squeeze on the object, N (0 without contact).
    pub contact_force_n: f64,
    /// Whether the fingers are moving.
    pub moving: bool,
    /// The two servos, finger 1 then finger 2.
    pub motors: [EmulatedMotor; 2],
}

/// One emulated AX-12A's registers, as its control table holds them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, JsonSchema)]
pub struct EmulatedMotor {
    /// The servo's ID on the bus.
    pub id: u8,
    /// Torque Enable (register 24): the motor drives.
    pub torque_enabled: bool,
    /// Goal Position (30), ticks (0..1023 over 300 degrees).
    pub goal_position_ticks: u16,
    /// Torque Limit (34), ticks of 1/1023 of the maximum torque (0 after an alarm
    /// shutdown).
    pub torque_limit_ticks: u16,
    /// Present Position (36), ticks.
    pub present_position_ticks: u16,
    /// Present Load (40) as the register holds it: bit 10 the direction, bits 0..9 the
    /// magnitude in ticks of 1/1023 of the maximum torque.
    pub present_load_raw: u16,
}

/// One sensor sample: what the gripper sensed, plus raw servo readings when known.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct SampleMessage {
    /// Gripper clock, s.
    pub t_s: f64,
    /// Which part of the grasp.
    pub phase: Phase,
    /// Measured distance between the fingers, mm.
    pub aperture_mm: f64,
    /// Contact force each finger senses (left, right), N.
    pub finger_force_n: [f64; 2],
    /// Total contact force, N.
    pub contact_force_n: f64,
    /// Force limit in effect, N.
    pub force_limit_n: f64,
    /// Whether the fingers were still moving.
    pub moving: bool,
    /// Present position register of each finger's servo (left, right), ticks; real
    /// gripper only.
    // Left out when unknown, never `null`: the schema says just what is written.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(with = "[u16; 2]")]
    pub position_ticks: Option<[u16; 2]>,
    /// Present load register of each finger's servo (left, right), signed ticks; real
    /// gripper only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(with = "[i16; 2]")]
    pub load_ticks: Option<[i16; 2]>,
}

impl SampleMessage {
    /// A message for `state` read in `phase`.
    pub fn new(phase: Phase, state: &GripperState) -> Self {
        Self {
            t_s: state.t_s,
            phase,
            aperture_mm: state.aperture_mm,
            finger_force_n: state.finger_force_n,
            contact_force_n: state.contact_force_n,
            force_limit_n: state.force_limit_n,
            moving: state.moving,
            position_ticks: None,
            load_ticks: None,
        }
    }

    /// The sample as the controller saw it.
    pub fn state(&self) -> GripperState {
        GripperState {
            t_s: self.t_s,
            aperture_mm: self.aperture_mm,
            finger_force_n: self.finger_force_n,
            contact_force_n: self.contact_force_n,
            force_limit_n: self.force_limit_n,
            moving: self.moving,
        }
    }
}

/// How the run ended: the controller's report, or the error that stopped it.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct OutcomeMessage {
    /// Gripper clock at the end, s, when known.
    pub t_s: Option<f64>,
    /// The report, when the controller finished.
    pub report: Option<GraspReport>,
    /// The error that stopped the run, in words.
    pub error: Option<String>,
    /// The user interrupted the run (Ctrl-C).
    pub interrupted: bool,
}

/// Bus statistics of the real gripper at one instant.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct BusCountersMessage {
    /// Gripper clock, s.
    pub t_s: f64,
    /// The serial port (`/dev/ttyUSB0`).
    pub port: String,
    /// Counters since the bus was opened.
    pub counters: BusCounters,
}

/// A servo that reported an error byte.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct ServoErrorMessage {
    /// Gripper clock, s.
    pub t_s: f64,
    /// Which motor (`motor 1 on /dev/ttyUSB0`).
    pub device: String,
    /// The raw error byte.
    pub error_flags: u8,
    /// The decoded flags (`overload, overheating`).
    pub detail: String,
}

/// `foxglove.Time`: seconds and nanoseconds since the Unix epoch.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, JsonSchema)]
pub struct Time {
    /// Whole seconds.
    pub sec: u32,
    /// Nanoseconds within the second.
    #[schemars(range(max = 999_999_999))]
    pub nsec: u32,
}

impl Time {
    /// From nanoseconds since the Unix epoch.
    ///
    /// ```
    /// let t = deligrasp_log::messages::Time::from_unix_ns(1_500_000_000);
    /// assert_eq!((t.sec, t.nsec), (1, 500_000_000));
    /// ```
    pub fn from_unix_ns(ns: u64) -> Self {
        Self {
            sec: u32::try_from(ns / 1_000_000_000).unwrap_or(u32::MAX),
            nsec: (ns % 1_000_000_000) as u32,
        }
    }

    /// Nanoseconds since the Unix epoch.
    pub fn unix_ns(&self) -> u64 {
        u64::from(self.sec) * 1_000_000_000 + u64::from(self.nsec)
    }
}

/// `foxglove.Log` severity.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum LogLevel {
    /// 1
    Debug = 1,
    /// 2
    Info = 2,
    /// 3
    Warning = 3,
    /// 4
    Error = 4,
    /// 5
    Fatal = 5,
}

/// `foxglove.Log`: one text event.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize, JsonSchema)]
pub struct Log {
    /// When it happened.
    pub timestamp: Time,
    /// Severity: 0 unknown, 1 debug, 2 info, 3 warning, 4 error, 5 fatal.
    #[schemars(range(max = 5))]
    pub level: u8,
    /// The text.
    pub message: String,
    /// The process or node that logged it.
    pub name: String,
    /// Source file, if any.
    pub file: String,
    /// Source line, if any.
    pub line: u32,
}

/// `foxglove.Vector3`, m.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct Vector3 {
    /// x, m.
    pub x: f64,
    /// y, m.
    pub y: f64,
    /// z, m.
    pub z: f64,
}

/// `foxglove.Quaternion`: a rotation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w.
    pub w: f64,
}

impl Default for Quaternion {
    fn default() -> Self {
        Self {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }
    }
}

/// `foxglove.Pose`: a position and orientation.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct Pose {
    /// Position, m.
    pub position: Vector3,
    /// Orientation.
    pub orientation: Quaternion,
}

/// `foxglove.PackedElementField`: one field of each packed point.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
pub struct PackedElementField {
    /// Field name (`x`, `y`, `z`).
    pub name: String,
    /// Byte offset within a point.
    pub offset: u32,
    /// `foxglove.NumericType`: 7 is FLOAT32, 8 is FLOAT64.
    #[serde(rename = "type")]
    #[schemars(range(max = 8))]
    pub numeric_type: u8,
}

/// `foxglove.NumericType` FLOAT32.
pub const NUMERIC_FLOAT32: u8 = 7;

/// `foxglove.PointCloud`: points packed as little-endian `f32` x, y, z (m), base64 in JSON.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct PointCloud {
    /// When the points were taken.
    pub timestamp: Time,
    /// Frame of reference (`camera`).
    pub frame_id: String,
    /// Origin of the cloud in that frame.
    pub pose: Pose,
    /// Bytes per point.
    pub point_stride: u32,
    /// Fields of each point.
    pub fields: Vec<PackedElementField>,
    /// The packed points, base64.
    // Foxglove decodes a JSON message's bytes field by this keyword.
    #[schemars(extend("contentEncoding" = "base64"))]
    pub data: String,
}

impl PointCloud {
    /// A cloud of `points` (x, y, z in m) in `frame_id`, packed as three `f32`s each.
    ///
    /// ```
    /// use deligrasp_log::messages::{PointCloud, Time};
    /// let cloud = PointCloud::from_xyz(Time::default(), "camera", &[[0.0, 0.1, 0.5]]);
    /// assert_eq!(cloud.point_stride, 12);
    /// assert_eq!(cloud.xyz().unwrap(), vec![[0.0f32, 0.1, 0.5]]);
    /// ```
    pub fn from_xyz(timestamp: Time, frame_id: &str, points: &[[f32; 3]]) -> Self {
        let mut bytes = Vec::with_capacity(points.len() * 12);
        for p in points {
            for c in p {
                bytes.extend_from_slice(&c.to_le_bytes());
            }
        }
        let fields = ["x", "y", "z"]
            .iter()
            .zip([0u32, 4, 8])
            .map(|(name, offset)| PackedElementField {
                name: name.to_string(),
                offset,
                numeric_type: NUMERIC_FLOAT32,
            })
            .collect();
        Self {
            timestamp,
            frame_id: frame_id.to_string(),
            pose: Pose::default(),
            point_stride: 12,
            fields,
            data: base64_encode(&bytes),
        }
    }

    /// The points, if packed as [`PointCloud::from_xyz`] packs them; `None` otherwise.
    pub fn xyz(&self) -> Option<Vec<[f32; 3]>> {
        let bytes = base64_decode(&self.data)?;
        let stride = usize::try_from(self.point_stride).ok()?;
        let offset = |name: &str| {
            self.fields
                .iter()
                .find(|f| f.name == name && f.numeric_type == NUMERIC_FLOAT32)
                .and_then(|f| usize::try_from(f.offset).ok())
        };
        let (ox, oy, oz) = (offset("x")?, offset("y")?, offset("z")?);
        if stride == 0 || ox.max(oy).max(oz) + 4 > stride || bytes.len() % stride != 0 {
            return None;
        }
        let f = |c: &[u8], o: usize| {
            let mut b = [0u8; 4];
            b.copy_from_slice(&c[o..o + 4]);
            f32::from_le_bytes(b)
        };
        Some(
            bytes
                .chunks_exact(stride)
                .map(|c| [f(c, ox), f(c, oy), f(c, oz)])
                .collect(),
        )
    }
}

/// `foxglove.FrameTransform`: where `child_frame_id` is in `parent_frame_id`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct FrameTransform {
    /// When.
    pub timestamp: Time,
    /// The frame the transform is expressed in (`camera`).
    pub parent_frame_id: String,
    /// The frame it places (`grasp`).
    pub child_frame_id: String,
    /// Translation, m.
    pub translation: Vector3,
    /// Rotation.
    pub rotation: Quaternion,
}

/// The run's metadata record (`deligrasp.run`): what ran, with what, from where.
///
/// Stored as an MCAP metadata record (a string map): strings as they are, everything
/// else as JSON. Never holds a secret: [`redact_secrets`] is applied to the config.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RunMetadata {
    /// Versions of the programs and crates that wrote the file (`deligrasp` -> `0.1.0`).
    pub versions: BTreeMap<String, String>,
    /// When the run started, UTC, RFC 3339.
    pub started_utc: String,
    /// The object, in words.
    pub description: String,
    /// The grasp verb.
    pub verb: String,
    /// Gripper backend (`sim`, `magpie:/dev/ttyUSB0`).
    pub gripper: String,
    /// Strategy name.
    pub strategy: String,
    /// Planner variant (`reference` when the built-in catalog answered).
    pub planner_variant: String,
    /// LLM model, if one was asked.
    pub planner_model: Option<String>,
    /// Simulator seed, for simulated runs.
    pub seed: Option<u64>,
    /// The full configuration as JSON (after command-line overrides).
    pub config: Value,
    /// Where the configuration came from (a path, or `built-in defaults`).
    pub config_source: String,
    /// The request as given (description, verb, overrides), as JSON.
    pub request: Value,
    /// The simulated object, for simulated runs.
    pub sim_object: Option<SimObject>,
    /// Gripper clock when the controller started, s (0 for the simulator).
    pub gripper_start_s: f64,
    /// Whether an arm lifts the gripper (`Gripper::begin_lift` returns `true`).
    pub arm_lifts: bool,
}

/// Name of the run metadata record.
pub const RUN_METADATA: &str = "deligrasp.run";
/// Name of the recorder's closing metadata record (message and drop counts).
pub const RECORDER_METADATA: &str = "deligrasp.recorder";
/// Attachment name of the rendered prompt.
pub const PROMPT_ATTACHMENT: &str = "prompt.txt";
/// Attachment name of the raw LLM response.
pub const LLM_RESPONSE_ATTACHMENT: &str = "llm_response.txt";

impl RunMetadata {
    /// The metadata as an MCAP string map.
    pub fn to_map(&self) -> BTreeMap<String, String> {
        let json = |v: &dyn erased::Json| v.json();
        let mut m = BTreeMap::new();
        let mut put = |k: &str, v: String| {
            m.insert(k.to_string(), v);
        };
        put("versions", json(&self.versions));
        put("started_utc", self.started_utc.clone());
        put("description", self.description.clone());
        put("verb", self.verb.clone());
        put("gripper", self.gripper.clone());
        put("strategy", self.strategy.clone());
        put("planner_variant", self.planner_variant.clone());
        if let Some(model) = &self.planner_model {
            put("planner_model", model.clone());
        }
        if let Some(seed) = self.seed {
            put("seed", seed.to_string());
        }
        let mut config = self.config.clone();
        redact_secrets(&mut config);
        put("config", config.to_string());
        put("config_source", self.config_source.clone());
        let mut request = self.request.clone();
        redact_secrets(&mut request);
        put("request", request.to_string());
        if let Some(object) = &self.sim_object {
            put("sim_object", json(object));
        }
        put("gripper_start_s", json(&self.gripper_start_s));
        put("arm_lifts", self.arm_lifts.to_string());
        m
    }

    /// Reads the map [`RunMetadata::to_map`] wrote; names the key that is malformed.
    pub fn from_map(m: &BTreeMap<String, String>) -> Result<Self, String> {
        let s = |k: &str| m.get(k).cloned().unwrap_or_default();
        fn parse<T: serde::de::DeserializeOwned>(k: &str, v: &str) -> Result<T, String> {
            crate::json::from_slice(v.as_bytes()).map_err(|e| format!("metadata key {k}: {e}"))
        }
        fn opt<'a>(m: &'a BTreeMap<String, String>, k: &'a str) -> Option<(&'a str, &'a str)> {
            m.get(k).map(|v| (k, v.as_str()))
        }
        Ok(Self {
            versions: match opt(m, "versions") {
                Some((k, v)) => parse(k, v)?,
                None => BTreeMap::new(),
            },
            started_utc: s("started_utc"),
            description: s("description"),
            verb: s("verb"),
            gripper: s("gripper"),
            strategy: s("strategy"),
            planner_variant: s("planner_variant"),
            planner_model: m.get("planner_model").cloned(),
            seed: opt(m, "seed").map(|(k, v)| parse(k, v)).transpose()?,
            config: opt(m, "config")
                .map(|(k, v)| parse(k, v))
                .transpose()?
                .unwrap_or(Value::Null),
            config_source: s("config_source"),
            request: opt(m, "request")
                .map(|(k, v)| parse(k, v))
                .transpose()?
                .unwrap_or(Value::Null),
            sim_object: opt(m, "sim_object").map(|(k, v)| parse(k, v)).transpose()?,
            gripper_start_s: opt(m, "gripper_start_s")
                .map(|(k, v)| parse(k, v))
                .transpose()?
                .unwrap_or(0.0),
            arm_lifts: opt(m, "arm_lifts")
                .map(|(k, v)| parse(k, v))
                .transpose()?
                .unwrap_or(false),
        })
    }
}

mod erased {
    /// Serialises anything to our JSON, for the metadata map.
    pub trait Json {
        fn json(&self) -> String;
    }
    impl<T: serde::Serialize> Json for T {
        fn json(&self) -> String {
            crate::json::to_string(self).unwrap_or_else(|_| "null".into())
        }
    }
}

/// Replaces the value of every key that names a secret (`api_key`, `token`, `secret`,
/// `password`, `authorization`) with `"<redacted>"`, at any depth.
///
/// ```
/// let mut v = serde_json::json!({"llm": {"api_key": "sk-123", "model": "m"}});
/// deligrasp_log::messages::redact_secrets(&mut v);
/// assert_eq!(v["llm"]["api_key"], "<redacted>");
/// assert_eq!(v["llm"]["model"], "m");
/// ```
pub fn redact_secrets(value: &mut Value) {
    const SECRET: [&str; 6] = [
        "key",
        "token",
        "secret",
        "password",
        "authorization",
        "cookie",
    ];
    match value {
        Value::Object(map) => {
            for (k, v) in map.iter_mut() {
                let k = k.to_lowercase();
                if SECRET.iter().any(|s| k.contains(s)) && !v.is_null() {
                    *v = Value::String("<redacted>".into());
                } else {
                    redact_secrets(v);
                }
            }
        }
        Value::Array(items) => items.iter_mut().for_each(redact_secrets),
        _ => {}
    }
}

const B64: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

/// Standard base64 with padding (what `foxglove` JSON expects for `bytes` fields).
///
/// ```
/// assert_eq!(deligrasp_log::messages::base64_encode(b"hi!?"), "aGkhPw==");
/// ```
pub fn base64_encode(bytes: &[u8]) -> String {
    // Whole groups of three bytes first, four characters each, into bytes (pushing
    // chars one at a time into a String cost a point cloud 0.1 ms); then the rest.
    let mut out = Vec::with_capacity(bytes.len().div_ceil(3) * 4);
    let groups = bytes.chunks_exact(3);
    let rest = groups.remainder();
    for c in groups {
        let n = (u32::from(c[0]) << 16) | (u32::from(c[1]) << 8) | u32::from(c[2]);
        out.extend_from_slice(&[18u32, 12, 6, 0].map(|shift| B64[((n >> shift) & 63) as usize]));
    }
    if !rest.is_empty() {
        let n = (u32::from(rest[0]) << 16) | (u32::from(*rest.get(1).unwrap_or(&0)) << 8);
        for (i, shift) in [18u32, 12, 6, 0].iter().enumerate() {
            out.push(if i <= rest.len() {
                B64[((n >> shift) & 63) as usize]
            } else {
                b'='
            });
        }
    }
    // Every byte is from the base64 alphabet or `=`: ASCII.
    String::from_utf8(out).unwrap_or_default()
}

/// Decodes [`base64_encode`]'s output; `None` if `text` is not base64.
pub fn base64_decode(text: &str) -> Option<Vec<u8>> {
    let text = text.trim_end_matches('=');
    let mut out = Vec::with_capacity(text.len() * 3 / 4);
    let mut acc = 0u32;
    let mut bits = 0;
    for ch in text.bytes() {
        let v = B64.iter().position(|&b| b == ch)? as u32;
        acc = (acc << 6) | v;
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_round_trip() {
        for n in 0..10 {
            let bytes: Vec<u8> = (0..n).map(|i| (i * 37 + 11) as u8).collect();
            assert_eq!(base64_decode(&base64_encode(&bytes)).unwrap(), bytes);
        }
        assert!(base64_decode("a$b").is_none());
    }

    #[test]
    fn metadata_round_trip_and_redaction() {
        let meta = RunMetadata {
            description: "raspberry".into(),
            seed: Some(7),
            config: serde_json::json!({"llm": {"api_key": "sk-x"}, "a": 1}),
            sim_object: Some(SimObject {
                name: "r".to_string(),
                width_mm: 20.0,
                mass_g: 5.0,
                k_n_per_m: 50.0,
                friction_coefficient: 0.8,
                ..SimObject::PLAIN
            }),
            gripper_start_s: 0.25,
            arm_lifts: true,
            ..Default::default()
        };
        let map = meta.to_map();
        assert!(!map.values().any(|v| v.contains("sk-x")));
        let back = RunMetadata::from_map(&map).unwrap();
        assert_eq!(back.sim_object, meta.sim_object);
        assert_eq!(
            (back.seed, back.gripper_start_s, back.arm_lifts),
            (Some(7), 0.25, true)
        );
        assert_eq!(back.config["llm"]["api_key"], "<redacted>");
    }
}
