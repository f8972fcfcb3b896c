//! Reading a run back into typed values.
//!
//! [`Run::from_bytes`] does no I/O of its own: it parses bytes you read (or mapped)
//! however you like; [`Run::read_file`] is the convenience that reads a path first. A
//! truncated file (a crash, a kill, a full disk) is read up to its last complete chunk
//! and marked [`Run::truncated`]; a corrupt one (bad magic, a CRC mismatch, a message
//! that is not what its schema says) is an error naming the file and the place.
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
use std::path::{Path, PathBuf};

use deligrasp_core::controller::StepRecord;
use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};
use serde::de::DeserializeOwned;

use crate::error::LogError;
use crate::messages::{
    BusCountersMessage, CommandMessage, FrameTransform, Log, OutcomeMessage, PlanMessage,
    PointCloud, RunMetadata, SampleMessage, ServoErrorMessage, RECORDER_METADATA, RUN_METADATA,
};
use crate::recorder::RecorderStats;
use crate::schema;

/// Largest record the reader accepts, bytes (guards against a corrupt length field).
const RECORD_LENGTH_LIMIT: usize = 512 * 1024 * 1024;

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
    /// Grasp poses.
    pub grasp_poses: Vec<FrameTransform>,
    /// Attachments.
    pub attachments: Vec<Attachment>,
    /// Messages on topics this reader does not know.
    pub other_messages: usize,
    /// The file ended before its footer: read up to its last complete record.
    pub truncated: bool,
    /// What the reader noticed (truncation, unknown schemas), in words.
    pub warnings: Vec<String>,
}

impl Run {
    /// Reads `path` and parses it with [`Run::from_bytes`].
    pub fn read_file(path: &Path) -> Result<Self, LogError> {
        let bytes = std::fs::read(path).map_err(|source| LogError::Io {
            path: path.to_path_buf(),
            action: "reading the log",
            source,
        })?;
        Self::from_bytes(&bytes, path)
    }

    /// Parses a run log from `bytes`; `source` names it in errors and warnings.
    pub fn from_bytes(bytes: &[u8], source: &Path) -> Result<Self, LogError> {
        let corrupt = |detail: String| LogError::Corrupt {
            path: source.to_path_buf(),
            detail,
        };
        if bytes.len() < mcap::MAGIC.len() || !bytes.starts_with(mcap::MAGIC) {
            return Err(corrupt(if bytes.is_empty() {
                "the file is empty".into()
            } else {
                "not an MCAP file (no MCAP magic at the start)".into()
            }));
        }
        let mut run = Run {
            source: source.to_path_buf(),
            ..Default::default()
        };
        let mut reader = LinearReader::new_with_options(
            LinearReaderOptions::default()
                .with_prevalidate_chunk_crcs(true)
                .with_validate_summary_section_crc(true)
                .with_record_length_limit(RECORD_LENGTH_LIMIT),
        );
        // Schema id -> name; channel id -> (topic, schema name).
        let mut schemas: HashMap<u16, String> = HashMap::new();
        let mut channels: HashMap<u16, (String, String)> = HashMap::new();
        let mut offset = 0usize;
        let mut records = 0usize;
        while let Some(event) = reader.next_event() {
            let event = match event {
                Ok(event) => event,
                Err(mcap::McapError::UnexpectedEof) => {
                    run.truncated = true;
                    run.warnings.push(format!(
                        "{}: truncated: the file ends inside a record after {records} \
                         complete records ({} bytes); read up to the last complete chunk",
                        source.display(),
                        bytes.len()
                    ));
                    break;
                }
                Err(e) => return Err(corrupt(format!("after {records} records: {e}"))),
            };
            match event {
                LinearReadEvent::ReadRequest(need) => {
                    let n = need.min(bytes.len() - offset);
                    let buf = reader.insert(n);
                    buf.copy_from_slice(&bytes[offset..offset + n]);
                    reader.notify_read(n);
                    offset += n;
                }
                LinearReadEvent::Record { opcode, data } => {
                    records += 1;
                    let record = mcap::parse_record(opcode, data)
                        .map_err(|e| corrupt(format!("record {records}: {e}")))?;
                    run.take(record, &mut schemas, &mut channels)
                        .map_err(|detail| corrupt(format!("record {records}: {detail}")))?;
                }
            }
        }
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
        record: mcap::records::Record<'_>,
        schemas: &mut HashMap<u16, String>,
        channels: &mut HashMap<u16, (String, String)>,
    ) -> Result<(), String> {
        use mcap::records::Record;
        match record {
            Record::Schema { header, .. } => {
                schemas.insert(header.id, header.name);
            }
            Record::Channel(c) => {
                let schema = schemas.get(&c.schema_id).cloned().unwrap_or_default();
                channels.insert(c.id, (c.topic, schema));
            }
            Record::Message { header, data } => {
                let Some((topic, schema)) = channels.get(&header.channel_id) else {
                    return Err(format!(
                        "message {} on unknown channel {}",
                        header.sequence, header.channel_id
                    ));
                };
                let at = || format!("message {} on {topic} ({schema})", header.sequence);
                fn decode<T: DeserializeOwned>(
                    data: &[u8],
                    at: &dyn Fn() -> String,
                ) -> Result<T, String> {
                    crate::json::from_slice(data).map_err(|e| format!("{}: {e}", at()))
                }
                match schema.as_str() {
                    schema::PLAN => self.plan = Some(decode(&data, &at)?),
                    schema::COMMAND => self.commands.push(decode(&data, &at)?),
                    schema::SAMPLE => self.samples.push(decode(&data, &at)?),
                    schema::STEP => self.steps.push(decode(&data, &at)?),
                    schema::OUTCOME => self.outcome = Some(decode(&data, &at)?),
                    schema::BUS_COUNTERS => self.bus_counters.push(decode(&data, &at)?),
                    schema::SERVO_ERROR => self.servo_errors.push(decode(&data, &at)?),
                    schema::LOG => self.logs.push(decode(&data, &at)?),
                    schema::POINT_CLOUD => self.point_clouds.push(decode(&data, &at)?),
                    schema::FRAME_TRANSFORM => self.grasp_poses.push(decode(&data, &at)?),
                    _ => self.other_messages += 1,
                }
            }
            Record::Metadata(m) => {
                if m.name == RUN_METADATA {
                    self.metadata = Some(RunMetadata::from_map(&m.metadata)?);
                } else if m.name == RECORDER_METADATA {
                    let n = |k: &str| {
                        m.metadata
                            .get(k)
                            .and_then(|v| v.parse().ok())
                            .unwrap_or_default()
                    };
                    self.recorder = Some(RecorderStats {
                        messages_written: n("messages_written"),
                        dropped_messages: n("dropped_messages"),
                        flushes: 0,
                    });
                }
                self.metadata_records.insert(m.name, m.metadata);
            }
            Record::Attachment { header, data, .. } => self.attachments.push(Attachment {
                name: header.name,
                media_type: header.media_type,
                data: data.into_owned(),
            }),
            _ => {}
        }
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
}
