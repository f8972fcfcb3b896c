//! The Foxglove layout `foxglove/deligrasp.json` against the project's own run logs: every
//! topic, message path and frame a panel names must be in real logs that `grasp` writes
//! (a held raspberry, and a stuffed toy that slips with points from a file), so the layout
//! cannot drift from what is recorded. Message paths are resolved as Foxglove does, on the
//! JSON each message carries: `/topic.field.sub`, `[i]`, `[:]` and `{field==literal}`.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use deligrasp_log::Run;
use serde_json::Value;

const LAYOUT: &str = include_str!("../foxglove/deligrasp.json");

/// The schemas the 3D panel draws among those our logs carry.
const THREE_D_SCHEMAS: &[&str] = &["foxglove.PointCloud", "foxglove.FrameTransform"];
/// The schema the Log panel reads.
const LOG_SCHEMAS: &[&str] = &["foxglove.Log"];

// ---- message paths ---------------------------------------------------------------------

/// One step of a message path after its topic.
#[derive(Debug, Clone, PartialEq)]
enum Seg {
    /// `.name`
    Field(String),
    /// `[i]`, negative from the end.
    Index(i64),
    /// `[:]`: every element.
    All,
    /// `{a.b==literal}`: keep the value only where the field equals the literal.
    Filter(Vec<String>, Value),
}

/// A message path: its topic and the steps into each message.
#[derive(Debug, Clone, PartialEq)]
struct MessagePath {
    topic: String,
    segs: Vec<Seg>,
}

impl MessagePath {
    fn parse(path: &str) -> Result<Self, String> {
        let end = path.find(['.', '[', '{']).unwrap_or(path.len());
        let (topic, mut rest) = path.split_at(end);
        if !topic.starts_with('/') {
            return Err(format!("`{path}` does not start with a topic"));
        }
        let mut segs = Vec::new();
        while !rest.is_empty() {
            let (seg, tail) = parse_seg(rest).map_err(|e| format!("`{path}`: {e}"))?;
            segs.push(seg);
            rest = tail;
        }
        let topic = topic.to_string();
        Ok(Self { topic, segs })
    }

    fn has_filter(&self) -> bool {
        self.segs.iter().any(|s| matches!(s, Seg::Filter(..)))
    }
}

/// The first step of `s` and what follows it.
fn parse_seg(s: &str) -> Result<(Seg, &str), String> {
    if let Some(rest) = s.strip_prefix('.') {
        let end = rest
            .find(|c: char| !(c.is_alphanumeric() || c == '_'))
            .unwrap_or(rest.len());
        if end == 0 {
            return Err("an empty field name".into());
        }
        return Ok((Seg::Field(rest[..end].into()), &rest[end..]));
    }
    let (open, close) = match s.chars().next() {
        Some('[') => ('[', ']'),
        Some('{') => ('{', '}'),
        _ => return Err(format!("unexpected `{s}`")),
    };
    let end = s.find(close).ok_or(format!("`{open}` without `{close}`"))?;
    let inner = &s[1..end];
    let seg = if open == '[' {
        parse_index(inner)?
    } else {
        parse_filter(inner)?
    };
    Ok((seg, &s[end + 1..]))
}

fn parse_index(inner: &str) -> Result<Seg, String> {
    if inner == ":" {
        return Ok(Seg::All);
    }
    // Partial slices and `$variables` are Foxglove syntax the layout does not use.
    inner
        .parse()
        .map(Seg::Index)
        .map_err(|_| format!("unsupported index `[{inner}]`"))
}

fn parse_filter(inner: &str) -> Result<Seg, String> {
    let (field, literal) = inner
        .split_once("==")
        .ok_or(format!("unsupported filter `{{{inner}}}` (only `==`)"))?;
    let field: Vec<String> = field.trim().split('.').map(String::from).collect();
    let literal = literal.trim();
    let quoted = ['"', '\''].into_iter().find_map(|q| {
        literal
            .strip_prefix(q)
            .and_then(|l| l.strip_suffix(q))
            .map(|s| Value::String(s.into()))
    });
    let value = match quoted {
        Some(v) => v,
        None => serde_json::from_str(literal)
            .map_err(|_| format!("unsupported literal `{literal}` in a filter"))?,
    };
    Ok(Seg::Filter(field, value))
}

/// Every value `segs` reaches in `v`.
fn resolve<'a>(v: &'a Value, segs: &[Seg]) -> Vec<&'a Value> {
    let Some((seg, rest)) = segs.split_first() else {
        return vec![v];
    };
    match seg {
        Seg::Field(name) => v.get(name).map_or(vec![], |x| resolve(x, rest)),
        Seg::Index(i) => {
            let items = v.as_array().map_or(&[][..], Vec::as_slice);
            let at = if *i < 0 { items.len() as i64 + i } else { *i };
            usize::try_from(at)
                .ok()
                .and_then(|at| items.get(at))
                .map_or(vec![], |x| resolve(x, rest))
        }
        Seg::All => v.as_array().map_or(vec![], |a| {
            a.iter().flat_map(|x| resolve(x, rest)).collect()
        }),
        Seg::Filter(field, value) => {
            let here = field.iter().try_fold(v, |at, name| at.get(name));
            if here == Some(value) {
                resolve(v, rest)
            } else {
                vec![]
            }
        }
    }
}

// ---- what the layout names ---------------------------------------------------------------

/// What a panel needs of the values a path resolves to.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Want {
    /// A plot series: numbers.
    Number,
    /// A state transition: strings, booleans or numbers.
    Scalar,
    /// A table or raw message: anything.
    Any,
}

/// One thing a panel names.
#[derive(Debug, Clone, PartialEq)]
enum Need {
    /// A message path whose values must be of a kind.
    Path(String, Want),
    /// A topic that must carry one of these schemas.
    Schema(String, &'static [&'static str]),
    /// A coordinate frame that must be on `/tf` (or be a point cloud's frame).
    Frame(String),
}

/// A need and the panel that has it.
#[derive(Debug, Clone)]
struct Use {
    panel: String,
    need: Need,
}

/// Every need of every panel in the layout.
fn uses(layout: &Value) -> Vec<Use> {
    let configs = layout["configById"].as_object().expect("configById");
    let mut out = Vec::new();
    for (id, config) in configs {
        let kind = id.split('!').next().unwrap_or_default();
        let needs = match kind {
            "Plot" => series_needs(config, Want::Number),
            "StateTransitions" => series_needs(config, Want::Scalar),
            "Table" => vec![Need::Path(text(&config["topicPath"]), Want::Any)],
            "RawMessages" => raw_message_needs(config),
            "3D" => three_d_needs(config),
            "RosOut" => vec![Need::Schema(text(&config["topicToRender"]), LOG_SCHEMAS)],
            other => panic!("{id}: this test does not check panels of type {other}: add it"),
        };
        let panel = id.clone();
        out.extend(needs.into_iter().map(|need| Use {
            panel: panel.clone(),
            need,
        }));
    }
    out
}

fn text(v: &Value) -> String {
    v.as_str().unwrap_or_default().to_string()
}

/// A Plot's or State Transitions' series (a number alone is a Plot's reference line), and
/// the header stamp a series ordered by it needs.
fn series_needs(config: &Value, want: Want) -> Vec<Need> {
    let mut needs = Vec::new();
    for series in config["paths"].as_array().into_iter().flatten() {
        let value = text(&series["value"]);
        if value.parse::<f64>().is_ok() {
            continue;
        }
        if series["timestampMethod"] == "headerStamp" {
            let topic = MessagePath::parse(&value).map_or(value.clone(), |p| p.topic);
            needs.push(Need::Path(format!("{topic}.header.stamp"), Want::Any));
        }
        needs.push(Need::Path(value, want));
    }
    if config["xAxisVal"] == "custom" || config["xAxisVal"] == "currentCustom" {
        needs.push(Need::Path(
            text(&config["xAxisPath"]["value"]),
            Want::Number,
        ));
    }
    needs
}

fn raw_message_needs(config: &Value) -> Vec<Need> {
    let mut needs = vec![Need::Path(text(&config["topicPath"]), Want::Any)];
    if config["diffEnabled"] == true {
        needs.push(Need::Path(text(&config["diffTopicPath"]), Want::Any));
    }
    needs
}

fn three_d_needs(config: &Value) -> Vec<Need> {
    let topics = config["topics"].as_object().into_iter().flatten();
    let frames = config["transforms"].as_object().into_iter().flatten();
    let mut needs: Vec<Need> = topics
        .map(|(topic, _)| Need::Schema(topic.clone(), THREE_D_SCHEMAS))
        .collect();
    needs.extend(
        frames.map(|(key, _)| Need::Frame(key.strip_prefix("frame:").unwrap_or(key).to_string())),
    );
    if let Some(follow) = config["followTf"].as_str() {
        needs.push(Need::Frame(follow.to_string()));
    }
    needs
}

/// The panel ids the layout tree places, in order.
fn placed(tree: &Value, out: &mut Vec<String>) {
    match tree {
        Value::String(id) => out.push(id.clone()),
        Value::Object(split) => {
            placed(&split["first"], out);
            placed(&split["second"], out);
        }
        other => panic!("a layout node that is neither a panel id nor a split: {other}"),
    }
}

// ---- real logs ------------------------------------------------------------------------------

/// One topic of a log: its schema and every message as the JSON it carries.
struct Topic {
    schema: String,
    messages: Vec<Value>,
}

/// A run log, read as Foxglove reads it.
struct Log {
    name: &'static str,
    topics: BTreeMap<String, Topic>,
}

impl Log {
    fn read(name: &'static str, path: &Path) -> Self {
        // Our reader first: a finished log that passes every check it makes.
        let run = Run::read_file(path).unwrap();
        assert!(!run.truncated, "{name}: {}", path.display());
        let bytes = std::fs::read(path).unwrap();
        let mut topics = BTreeMap::<String, Topic>::new();
        for message in mcap::MessageStream::new(&bytes).unwrap() {
            let message = message.unwrap();
            let channel = &message.channel;
            let topic = topics.entry(channel.topic.clone()).or_insert(Topic {
                schema: channel.schema.as_ref().map_or("", |s| &s.name).into(),
                messages: Vec::new(),
            });
            topic
                .messages
                .push(serde_json::from_slice(&message.data).unwrap());
        }
        Self { name, topics }
    }

    /// The frames Foxglove learns from this log: both ends of every transform (on a topic
    /// of Foxglove's transform schema), and the frame each other message with a
    /// `frame_id` is in.
    fn frames(&self) -> BTreeSet<&str> {
        let mut frames = BTreeSet::new();
        for topic in self.topics.values() {
            let keys: &[&str] = if topic.schema == "foxglove.FrameTransform" {
                &["parent_frame_id", "child_frame_id"]
            } else {
                &["frame_id"]
            };
            for m in &topic.messages {
                frames.extend(keys.iter().filter_map(|k| m[*k].as_str()));
            }
        }
        frames
    }
}

/// Why a need is not met in one log.
#[derive(Debug, Clone, PartialEq)]
enum Miss {
    /// The topic is not in the log (or has another schema).
    Topic(String),
    /// The path reaches no value in any message of its topic.
    Value(String),
    /// The path reaches values of the wrong kind.
    Kind(String),
    /// The path itself cannot be read.
    Syntax(String),
}

impl Miss {
    fn text(&self) -> &str {
        match self {
            Miss::Topic(t) | Miss::Value(t) | Miss::Kind(t) | Miss::Syntax(t) => t,
        }
    }
}

fn check(need: &Need, log: &Log) -> Result<(), Miss> {
    match need {
        Need::Path(path, want) => check_path(path, *want, log),
        Need::Schema(topic, schemas) => match log.topics.get(topic) {
            Some(t) if schemas.contains(&t.schema.as_str()) => Ok(()),
            Some(t) => Err(Miss::Topic(format!(
                "{topic} has schema {}, not one of {schemas:?}",
                t.schema
            ))),
            None => Err(missing_topic(topic, log)),
        },
        Need::Frame(frame) if log.frames().contains(frame.as_str()) => Ok(()),
        Need::Frame(frame) => Err(Miss::Topic(format!(
            "no transform or message names frame `{frame}` (frames: {:?})",
            log.frames()
        ))),
    }
}

fn missing_topic(topic: &str, log: &Log) -> Miss {
    let names: Vec<&String> = log.topics.keys().collect();
    Miss::Topic(format!("no topic {topic} (topics: {names:?})"))
}

fn check_path(path: &str, want: Want, log: &Log) -> Result<(), Miss> {
    let parsed = MessagePath::parse(path).map_err(Miss::Syntax)?;
    let topic = log
        .topics
        .get(&parsed.topic)
        .ok_or_else(|| missing_topic(&parsed.topic, log))?;
    let values: Vec<&Value> = topic
        .messages
        .iter()
        .flat_map(|m| resolve(m, &parsed.segs))
        .collect();
    if values.is_empty() {
        let fields = topic.messages.first().and_then(Value::as_object);
        let fields: Vec<&String> = fields.map(|f| f.keys().collect()).unwrap_or_default();
        return Err(Miss::Value(format!(
            "reaches no value in any of the {} messages on {} (their fields: {fields:?})",
            topic.messages.len(),
            parsed.topic
        )));
    }
    let fits = |v: &&Value| match want {
        Want::Number => v.is_number(),
        Want::Scalar => v.is_number() || v.is_string() || v.is_boolean(),
        Want::Any => true,
    };
    match values.iter().find(|v| !fits(v)) {
        Some(bad) => Err(Miss::Kind(format!("reaches {bad}, not a {want:?}"))),
        None => Ok(()),
    }
}

/// Why `u` fails across `logs`, if it does: a topic, frame or kind must hold in every log;
/// a value must be reached in every log, except through a filter, which needs only one
/// log where it selects something (a held grasp has no slip to select).
fn failure(u: &Use, logs: &[Log]) -> Option<String> {
    let filtered = matches!(&u.need, Need::Path(p, _)
        if MessagePath::parse(p).is_ok_and(|p| p.has_filter()));
    let results: Vec<(&str, Result<(), Miss>)> =
        logs.iter().map(|l| (l.name, check(&u.need, l))).collect();
    let any_ok = results.iter().any(|(_, r)| r.is_ok());
    let misses: Vec<String> = results
        .into_iter()
        .filter_map(|(name, r)| match r {
            Ok(()) => None,
            Err(Miss::Value(_)) if filtered && any_ok => None,
            Err(miss) => Some(format!("in {name}: {}", miss.text())),
        })
        .collect();
    let what = match &u.need {
        Need::Path(p, _) | Need::Schema(p, _) | Need::Frame(p) => p,
    };
    (!misses.is_empty()).then(|| format!("{}: {what}: {}", u.panel, misses.join("; ")))
}

/// Runs `grasp` in an empty directory (no stray deligrasp.toml) into `dir/name.mcap`.
fn grasp(dir: &Path, name: &str, args: &[&str], code: i32) -> PathBuf {
    let log = dir.join(format!("{name}.mcap"));
    let out = Command::new(env!("CARGO_BIN_EXE_deligrasp"))
        .arg("grasp")
        .args(args)
        .arg("--log")
        .arg(&log)
        .current_dir(dir)
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(code),
        "grasp {args:?}: {}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    log
}

/// The two runs, recorded once for every test here.
fn logs() -> &'static [Log] {
    static LOGS: OnceLock<Vec<Log>> = OnceLock::new();
    LOGS.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let points = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/box.ply");
        let held = grasp(dir.path(), "held", &["raspberry"], 0);
        // GPT-4's 50 g for a 74 g toy: it slips in the lift and the controller answers.
        let slip = ["tail of a stuffed animal", "--points", points];
        let slipped = grasp(dir.path(), "slipped", &slip, 2);
        vec![
            Log::read("a held raspberry", &held),
            Log::read("a slipping stuffed toy seen in box.ply", &slipped),
        ]
    })
}

fn layout() -> Value {
    serde_json::from_str(LAYOUT).expect("foxglove/deligrasp.json is JSON")
}

// ---- the tests --------------------------------------------------------------------------------

#[test]
fn the_layout_has_the_import_format_and_places_every_panel_once() {
    let layout = layout();
    for key in [
        "configById",
        "layout",
        "globalVariables",
        "userNodes",
        "playbackConfig",
    ] {
        assert!(layout.get(key).is_some(), "the layout has no `{key}`");
    }
    let mut ids = Vec::new();
    placed(&layout["layout"], &mut ids);
    let mut configured: Vec<&String> = layout["configById"].as_object().unwrap().keys().collect();
    let mut sorted: Vec<&String> = ids.iter().collect();
    configured.sort();
    sorted.sort();
    assert_eq!(sorted, configured, "placed panels vs configured panels");
}

#[test]
fn every_topic_path_and_frame_the_layout_names_is_in_real_logs() {
    let uses = uses(&layout());
    let mut failures: Vec<String> = uses.iter().filter_map(|u| failure(u, logs())).collect();
    // What Figure 5 shows, and the rest the issue asks for, is really there.
    for path in [
        "/gripper/state.contact_force_n",
        "/gripper/state.force_limit_n",
        "/gripper/state.aperture_mm",
        "/gripper/command.phase",
        "/gripper/command{phase==\"slip_response\"}.force_limit_n",
        "/deligrasp/plan",
        "/deligrasp/outcome",
    ] {
        if !uses
            .iter()
            .any(|u| matches!(&u.need, Need::Path(p, _) if p == path))
        {
            failures.push(format!("no panel shows {path}"));
        }
    }
    assert!(failures.is_empty(), "\n{}", failures.join("\n"));
}

#[test]
fn made_up_paths_topics_and_frames_are_reported_missing() {
    let logs = logs();
    let made_up = |need: Need| Use {
        panel: "Plot!made_up".into(),
        need,
    };
    for need in [
        Need::Path("/gripper/state.no_such_field".into(), Want::Number),
        Need::Path("/no/such/topic.t_s".into(), Want::Number),
        Need::Path("/gripper/state.finger_force_n[2]".into(), Want::Number),
        Need::Path("/gripper/state.phase".into(), Want::Number),
        Need::Path(
            "/gripper/command{phase==\"slipped\"}.t_s".into(),
            Want::Number,
        ),
        Need::Path("/gripper/state.t_s[1:2]".into(), Want::Number),
        Need::Schema("/gripper/state".into(), THREE_D_SCHEMAS),
        Need::Frame("no_such_frame".into()),
    ] {
        let u = made_up(need.clone());
        let message = failure(&u, logs).unwrap_or_else(|| panic!("{need:?} passed"));
        assert!(message.starts_with("Plot!made_up: "), "{message}");
    }
    let message = failure(
        &made_up(Need::Path(
            "/gripper/state.no_such_field".into(),
            Want::Number,
        )),
        logs,
    )
    .unwrap();
    assert!(
        message.contains("/gripper/state.no_such_field")
            && message.contains("reaches no value")
            && message.contains("contact_force_n"),
        "{message}"
    );
}

#[test]
fn a_filter_selects_the_slip_response_only_where_there_was_one() {
    let [held, slipped] = logs() else {
        panic!("two logs")
    };
    let slip = Need::Path(
        "/gripper/command{phase==\"slip_response\"}.aperture_mm".into(),
        Want::Number,
    );
    assert!(matches!(check(&slip, held), Err(Miss::Value(_))));
    assert_eq!(check(&slip, slipped), Ok(()));
    // Indexing reaches into arrays: the arm's z, the last finger's force.
    let z = Need::Path("/arm/state.position_mm[2]".into(), Want::Number);
    let last = Need::Path("/gripper/state.finger_force_n[-1]".into(), Want::Number);
    let all = Need::Path("/gripper/state.finger_force_n[:]".into(), Want::Number);
    for need in [z, last, all] {
        assert_eq!(check(&need, held), Ok(()), "{need:?}");
    }
}

#[test]
fn message_paths_parse_as_foxglove_writes_them() {
    let p = MessagePath::parse("/a/b{phase==\"hold\"}.c[2][:].d{x.y==3}").unwrap();
    assert_eq!(p.topic, "/a/b");
    assert_eq!(
        p.segs,
        vec![
            Seg::Filter(vec!["phase".into()], Value::String("hold".into())),
            Seg::Field("c".into()),
            Seg::Index(2),
            Seg::All,
            Seg::Field("d".into()),
            Seg::Filter(vec!["x".into(), "y".into()], serde_json::json!(3)),
        ]
    );
    assert!(p.has_filter());
    let single = MessagePath::parse("/t{on=='yes'}").unwrap();
    assert_eq!(single.segs[0], Seg::Filter(vec!["on".into()], "yes".into()));
    for bad in [
        "no_topic.x",
        "/t.",
        "/t[1:2]",
        "/t[$i]",
        "/t{a>1}",
        "/t{a==b}",
        "/t[0",
    ] {
        assert!(MessagePath::parse(bad).is_err(), "{bad}");
    }
    let message = serde_json::json!({"c": [1, {"d": 2}], "phase": "hold"});
    let at = |path: &str| resolve(&message, &MessagePath::parse(path).unwrap().segs).len();
    assert_eq!(at("/t.c[1].d"), 1);
    assert_eq!(at("/t{phase==\"hold\"}.c[:]"), 2);
    assert_eq!(at("/t{phase==\"close\"}.c"), 0);
    assert_eq!(at("/t.c[-3]"), 0);
}
