//! Reading a run back into typed values.
//!
//! [`Run::from_bytes`] does no I/O of its own: it parses bytes you read (or mapped)
//! however you like; [`Run::read_file`] is the convenience that reads a path first,
//! refusing files over [`MAX_LOG_FILE_BYTES`] (1 GiB). Nothing a file declares is
//! trusted: every length is checked against the bytes left before it is used, and chunks
//! decompress within the caps of [`crate::bounded`] (64 MiB each, 8 MiB plus 64 times the
//! file's size together). Every CRC the file has is checked ([`crate::integrity`]): a
//! mismatch, like any corruption (bad magic, a record out of place, a message that is not
//! what its schema says), is an error naming the file, the record and where it is. A file
//! cut short (a crash, a kill, a full disk: no DataEnd, summary or footer) is read up to
//! its last complete chunk and marked [`Run::truncated`].
//!
//! ```
//! use deligrasp_log::{RecorderOptions, Run};
//! use deligrasp_core::{controller::Phase, GripperState};
//! let dir = tempfile::tempdir().unwrap();
//! let path = dir.path().join("run.mcap");
//! let recorder = RecorderOptions::new().create(&path).unwrap();
//! let state = GripperState { t_s: 0.1, aperture_mm: 20.0, finger_force_n: [0.1, 0.1],
//!     contact_force_n: 0.2, force_limit_n: 0.3, moving: false };
//! recorder.sample(Phase::Close, &state);
//! recorder.finish().unwrap();
//!
//! let bytes = std::fs::read(&path).unwrap();
//! let run = Run::from_bytes(&bytes, &path).unwrap();
//! assert_eq!(run.samples[0].state(), state);
//! assert!(!run.truncated);
//! // Cut the file short: the summary is lost, the data before it is kept.
//! let run = Run::from_bytes(&bytes[..bytes.len() - 20], &path).unwrap();
//! assert!(run.truncated);
//! assert_eq!(run.samples.len(), 1);
//! ```

use std::collections::{BTreeMap, HashMap};
use std::io::Read;
use std::path::{Path, PathBuf};

use deligrasp_core::controller::StepRecord;
use serde::de::DeserializeOwned;

use crate::bounded::{read_capped, size_text, MAX_LOG_FILE_BYTES};
use crate::error::LogError;
use crate::fields::Record;
use crate::framing::{self, MAGIC};
use crate::integrity::{CrcStatus, Integrity};
use crate::messages::{
    ArmMessage, BusCountersMessage, CommandMessage, FrameTransform, Log, OutcomeMessage,
    PlanMessage, PointCloud, RunMetadata, SampleMessage, ServoErrorMessage, RECORDER_METADATA,
    RUN_METADATA, TOOL_FRAME,
};
use crate::recorder::RecorderStats;
use crate::schema;

/// An attachment of the run (prompt, LLM response).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Attachment {
    /// Its name (`prompt.txt`).
    pub name: String,
    /// Its media type (`text/plain`).
    pub media_type: String,
    /// Its content.
    pub data: Vec<u8>,
}

/// Everything a run log holds, typed, in file order within each kind.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Run {
    /// The file (or name) it was read from.
    pub source: PathBuf,
    /// The run's metadata record, if present.
    pub metadata: Option<RunMetadata>,
    /// Every metadata record by name, as written.
    pub metadata_records: BTreeMap<String, BTreeMap<String, String>>,
    /// The recorder's closing counts (absent when the run was cut short).
    pub recorder: Option<RecorderStats>,
    /// The plan.
    pub plan: Option<PlanMessage>,
    /// Every gripper command.
    pub commands: Vec<CommandMessage>,
    /// Every sensor sample.
    pub samples: Vec<SampleMessage>,
    /// Every controller step.
    pub steps: Vec<StepRecord>,
    /// How the run ended (absent when it was cut short).
    pub outcome: Option<OutcomeMessage>,
    /// Bus statistics (real gripper).
    pub bus_counters: Vec<BusCountersMessage>,
    /// Servo error reports (real gripper).
    pub servo_errors: Vec<ServoErrorMessage>,
    /// Text events.
    pub logs: Vec<Log>,
    /// Point clouds.
    pub point_clouds: Vec<PointCloud>,
    /// Grasp poses (`grasp` in `camera` on `/tf`).
    pub grasp_poses: Vec<FrameTransform>,
    /// The tool's poses (`tool` in `base` on `/tf`), one per reading of the arm.
    pub tool_poses: Vec<FrameTransform>,
    /// Every reading of the arm.
    pub arm: Vec<ArmMessage>,
    /// Attachments.
    pub attachments: Vec<Attachment>,
    /// Messages on topics this reader does not know.
    pub other_messages: usize,
    /// The file ended before its footer: read up to its last complete record.
    pub truncated: bool,
    /// What its CRCs and structure said.
    pub integrity: Integrity,
    /// What the reader noticed (truncation, unknown schemas), in words.
    pub warnings: Vec<String>,
}

impl Run {
    /// Reads `path` (at most [`MAX_LOG_FILE_BYTES`], 1 GiB) and parses it with
    /// [`Run::from_bytes`]. What is not an MCAP file (`/dev/zero`) is refused after its
    /// first 8 bytes.
    pub fn read_file(path: &Path) -> Result<Self, LogError> {
        Self::from_bytes(&read_log_file(path)?, path)
    }

    /// Parses a run log from `bytes`; `source` names it in errors and warnings.
    pub fn from_bytes(bytes: &[u8], source: &Path) -> Result<Self, LogError> {
        let corrupt = |detail: String| LogError::Corrupt {
            path: source.to_path_buf(),
            detail,
        };
        if bytes.is_empty() {
            return Err(corrupt("the file is empty".into()));
        }
        let mut run = Run {
            source: source.to_path_buf(),
            ..Default::default()
        };
        // Schema id -> name; channel id -> (topic, schema name).
        let mut schemas: HashMap<u16, String> = HashMap::new();
        let mut channels: HashMap<u16, (String, String)> = HashMap::new();
        let integrity = framing::walk(bytes, |record| {
            run.take(record, &mut schemas, &mut channels)
        })
        .map_err(corrupt)?;
        run.truncated = !integrity.finished;
        run.warnings
            .extend(cut_warning(&integrity, bytes.len(), source));
        run.integrity = integrity;
        if !run.truncated && run.recorder.is_none() && run.outcome.is_none() {
            run.warnings.push(format!(
                "{}: complete file without an outcome or recorder record",
                source.display()
            ));
        }
        Ok(run)
    }

    fn take(
        &mut self,
        record: Record<'_>,
        schemas: &mut HashMap<u16, String>,
        channels: &mut HashMap<u16, (String, String)>,
    ) -> Result<(), String> {
        match record {
            Record::Schema { id, name, .. } => {
                schemas.insert(id, name.to_string());
            }
            Record::Channel {
                id,
                schema_id,
                topic,
                ..
            } => {
                let schema = schemas.get(&schema_id).cloned().unwrap_or_default();
                channels.insert(id, (topic.to_string(), schema));
            }
            Record::Message {
                channel_id,
                sequence,
                data,
                ..
            } => {
                let Some((topic, schema)) = channels.get(&channel_id) else {
                    return Err(format!(
                        "message {sequence} on unknown channel {channel_id}"
                    ));
                };
                self.take_message(schema, data)
                    .map_err(|e| format!("message {sequence} on {topic} ({schema}): {e}"))?;
            }
            Record::Metadata { name, map } => self.take_metadata(name, map)?,
            Record::Attachment(a) => self.attachments.push(Attachment {
                name: a.name.to_string(),
                media_type: a.media_type.to_string(),
                data: a.data.to_vec(),
            }),
            Record::Other => {}
        }
        Ok(())
    }

    fn take_message(&mut self, schema: &str, data: &[u8]) -> Result<(), String> {
        fn decode<T: DeserializeOwned>(data: &[u8]) -> Result<T, String> {
            crate::json::from_slice(data).map_err(|e| e.to_string())
        }
        match schema {
            schema::PLAN => self.plan = Some(decode(data)?),
            schema::COMMAND => self.commands.push(decode(data)?),
            schema::SAMPLE => self.samples.push(decode(data)?),
            schema::STEP => self.steps.push(decode(data)?),
            schema::OUTCOME => self.outcome = Some(decode(data)?),
            schema::BUS_COUNTERS => self.bus_counters.push(decode(data)?),
            schema::SERVO_ERROR => self.servo_errors.push(decode(data)?),
            schema::LOG => self.logs.push(decode(data)?),
            schema::POINT_CLOUD => self.point_clouds.push(decode(data)?),
            schema::FRAME_TRANSFORM => {
                let transform: FrameTransform = decode(data)?;
                match transform.child_frame_id.as_str() {
                    TOOL_FRAME => self.tool_poses.push(transform),
                    _ => self.grasp_poses.push(transform),
                }
            }
            schema::ARM => self.arm.push(decode(data)?),
            _ => self.other_messages += 1,
        }
        Ok(())
    }

    fn take_metadata(&mut self, name: &str, map: BTreeMap<String, String>) -> Result<(), String> {
        if name == RUN_METADATA {
            self.metadata = Some(RunMetadata::from_map(&map)?);
        } else if name == RECORDER_METADATA {
            let n = |k: &str| map.get(k).and_then(|v| v.parse().ok()).unwrap_or_default();
            self.recorder = Some(RecorderStats {
                messages_written: n("messages_written"),
                dropped_messages: n("dropped_messages"),
                flushes: 0,
            });
        }
        self.metadata_records.insert(name.to_string(), map);
        Ok(())
    }

    /// The attachment called `name`, as text, if present and UTF-8.
    pub fn attachment_text(&self, name: &str) -> Option<&str> {
        self.attachments
            .iter()
            .find(|a| a.name == name)
            .and_then(|a| std::str::from_utf8(&a.data).ok())
    }

    /// Gripper time of the last sample, s (0 without samples).
    pub fn last_sample_t_s(&self) -> f64 {
        self.samples.last().map_or(0.0, |s| s.t_s)
    }

    /// The run did not end by itself: no outcome was recorded (the process was killed,
    /// the file cut short) or the outcome says it was interrupted (Ctrl-C). Its recording
    /// then holds what happened up to some point, and no report.
    pub fn interrupted(&self) -> bool {
        self.outcome.as_ref().is_none_or(|o| o.interrupted)
    }

    /// Gripper time of the last command, sample or step recorded, s (0 without any).
    pub fn recorded_until_s(&self) -> f64 {
        let last = [
            self.commands.last().map(|c| c.t_s),
            self.samples.last().map(|s| s.t_s),
            self.steps.last().map(|s| s.t_s),
        ];
        last.into_iter()
            .flatten()
            .filter(|t| t.is_finite())
            .fold(0.0, f64::max)
    }
}

/// The bytes of the log at `path` (at most [`MAX_LOG_FILE_BYTES`], 1 GiB), for
/// [`Run::from_bytes`] or [`crate::Recording::from_bytes`]. What is not an MCAP file
/// (`/dev/zero`) is refused after its first 8 bytes.
pub fn read_log_file(path: &Path) -> Result<Vec<u8>, LogError> {
    let io = |source| LogError::Io {
        path: path.to_path_buf(),
        action: "reading the log",
        source,
    };
    let too_large = || LogError::TooLarge {
        path: path.to_path_buf(),
        limit: size_text(MAX_LOG_FILE_BYTES),
    };
    let mut file = std::fs::File::open(path).map_err(io)?;
    let len = file.metadata().map_err(io)?.len();
    if len > MAX_LOG_FILE_BYTES {
        return Err(too_large());
    }
    let mut bytes = Vec::with_capacity(len as usize);
    (&mut file)
        .take(MAGIC.len() as u64)
        .read_to_end(&mut bytes)
        .map_err(io)?;
    if bytes == MAGIC && !read_capped(&mut file, &mut bytes, MAX_LOG_FILE_BYTES).map_err(io)? {
        return Err(too_large());
    }
    Ok(bytes)
}

/// The warning for a file cut short, if it was.
fn cut_warning(integrity: &Integrity, len: usize, source: &Path) -> Option<String> {
    let at = integrity.cut_at_byte?;
    let file = source.display();
    let ends = if at as usize == len {
        format!("the file ends after {len} bytes")
    } else {
        format!("the file ends in an unfinished record at byte {at} of {len}")
    };
    Some(if integrity.data_section_crc == CrcStatus::Absent {
        format!(
            "{file}: truncated: {ends}, without DataEnd, summary or footer; read up to its \
             last complete chunk"
        )
    } else {
        format!("{file}: truncated: {ends}, in its summary; the data section is complete")
    })
}
