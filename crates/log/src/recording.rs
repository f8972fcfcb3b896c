//! A log's messages as they were recorded: each channel's topic and schema, and every
//! message's log time and bytes, undecoded, for serving a run again (`replay --live`).
//!
//! [`Recording::from_bytes`] walks the file as [`crate::Run::from_bytes`] does, with the
//! same bounds and CRC checks, and does no I/O of its own.
//!
//! ```
//! use deligrasp_log::{RecorderOptions, Recording};
//! use deligrasp_core::{controller::Phase, GripperState};
//! let dir = tempfile::tempdir().unwrap();
//! let path = dir.path().join("run.mcap");
//! let recorder = RecorderOptions::new().create(&path).unwrap();
//! let state = GripperState { t_s: 0.1, aperture_mm: 20.0, finger_force_n: [0.1, 0.1],
//!     contact_force_n: 0.2, force_limit_n: 0.3, moving: false };
//! recorder.sample(Phase::Close, &state);
//! recorder.finish().unwrap();
//!
//! let recording = Recording::from_bytes(&std::fs::read(&path).unwrap(), &path).unwrap();
//! let sample = &recording.messages[0];
//! let channel = &recording.channels[sample.channel];
//! assert_eq!(channel.topic, "/gripper/state");
//! assert_eq!(channel.schema_name, "deligrasp.SensorSample");
//! assert!(std::str::from_utf8(&sample.data).unwrap().contains("contact_force_n"));
//! ```

use std::collections::HashMap;
use std::path::Path;

use crate::error::LogError;
use crate::fields::Record;
use crate::framing;

/// A channel of the log, with its schema.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RecordedChannel {
    /// Its topic (`/gripper/state`).
    pub topic: String,
    /// How its messages are encoded (`json`).
    pub message_encoding: String,
    /// Its schema's name (`deligrasp.SensorSample`; empty for a channel without one).
    pub schema_name: String,
    /// How the schema is written (`jsonschema`).
    pub schema_encoding: String,
    /// The schema itself.
    pub schema_data: Vec<u8>,
}

/// One message as recorded.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RecordedMessage {
    /// Its channel: an index into [`Recording::channels`].
    pub channel: usize,
    /// Its log time, ns since the Unix epoch.
    pub log_time_ns: u64,
    /// Its bytes.
    pub data: Vec<u8>,
}

/// Every channel and message of a log, in file order.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Recording {
    /// The channels, in the order the file declares them.
    pub channels: Vec<RecordedChannel>,
    /// The messages, in file order.
    pub messages: Vec<RecordedMessage>,
    /// The file ended before its footer (see [`crate::Run::truncated`]).
    pub truncated: bool,
}

/// A schema as the file declares it: name, encoding and data.
type SchemaRecord = (String, String, Vec<u8>);

impl Recording {
    /// Reads the channels and messages of a log from `bytes`; `source` names it in
    /// errors. Corruption is an error as for [`crate::Run::from_bytes`].
    pub fn from_bytes(bytes: &[u8], source: &Path) -> Result<Self, LogError> {
        let mut recording = Recording::default();
        let mut schemas: HashMap<u16, SchemaRecord> = HashMap::new();
        // Channel id -> index in `channels`.
        let mut index: HashMap<u16, usize> = HashMap::new();
        let integrity = framing::walk(bytes, |record| {
            recording.take(record, &mut schemas, &mut index)
        })
        .map_err(|detail| LogError::Corrupt {
            path: source.to_path_buf(),
            detail,
        })?;
        recording.truncated = !integrity.finished;
        Ok(recording)
    }

    fn take(
        &mut self,
        record: Record<'_>,
        schemas: &mut HashMap<u16, SchemaRecord>,
        index: &mut HashMap<u16, usize>,
    ) -> Result<(), String> {
        match record {
            Record::Schema {
                id,
                name,
                encoding,
                data,
            } => {
                schemas.insert(id, (name.into(), encoding.into(), data.to_vec()));
            }
            Record::Channel {
                id,
                schema_id,
                topic,
                message_encoding,
            } => {
                // The summary repeats every channel: keep the first.
                if index.contains_key(&id) {
                    return Ok(());
                }
                let (schema_name, schema_encoding, schema_data) =
                    schemas.get(&schema_id).cloned().unwrap_or_default();
                index.insert(id, self.channels.len());
                self.channels.push(RecordedChannel {
                    topic: topic.into(),
                    message_encoding: message_encoding.into(),
                    schema_name,
                    schema_encoding,
                    schema_data,
                });
            }
            Record::Message {
                channel_id,
                sequence,
                log_time_ns,
                data,
            } => {
                let channel = *index
                    .get(&channel_id)
                    .ok_or_else(|| format!("message {sequence} on unknown channel {channel_id}"))?;
                self.messages.push(RecordedMessage {
                    channel,
                    log_time_ns,
                    data: data.to_vec(),
                });
            }
            _ => {}
        }
        Ok(())
    }

    /// The messages' indices in log-time order (file order among equal times).
    pub fn in_log_time_order(&self) -> Vec<usize> {
        let mut order: Vec<usize> = (0..self.messages.len()).collect();
        order.sort_by_key(|&i| self.messages[i].log_time_ns);
        order
    }

    /// The time from the first message's log time to the last one's, ns (0 for fewer
    /// than two messages).
    pub fn span_ns(&self) -> u64 {
        let times = self.messages.iter().map(|m| m.log_time_ns);
        match (times.clone().min(), times.max()) {
            (Some(first), Some(last)) => last - first,
            _ => 0,
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::messages::topics;
    use crate::RecorderOptions;
    use deligrasp_core::controller::{Phase, StepRecord};
    use deligrasp_core::GripperCommand;

    /// A finished log of two commands (at 0.5 s and 0.25 s) and a step (at 0.75 s).
    pub(crate) fn a_small_log() -> (tempfile::TempDir, std::path::PathBuf) {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.mcap");
        let recorder = RecorderOptions::new().create(&path).unwrap();
        let command = GripperCommand {
            aperture_mm: 30.0,
            force_limit_n: 0.2,
        };
        recorder.command(Phase::Close, &command, 0.5);
        recorder.command(Phase::Close, &command, 0.25);
        recorder.step(&StepRecord {
            index: 0,
            phase: Phase::Close,
            t_s: 0.75,
            command_aperture_mm: 30.0,
            force_limit_n: 0.2,
            aperture_mm: 31.0,
            contact_force_n: 0.0,
        });
        recorder.finish().unwrap();
        (dir, path)
    }

    #[test]
    fn every_message_keeps_its_channel_schema_and_log_time() {
        let (_dir, path) = a_small_log();
        let bytes = std::fs::read(&path).unwrap();
        let recording = Recording::from_bytes(&bytes, &path).unwrap();
        assert!(!recording.truncated);
        let on = |topic: &str| {
            recording
                .messages
                .iter()
                .filter(|m| recording.channels[m.channel].topic == topic)
                .count()
        };
        assert_eq!(on(topics::COMMAND), 2);
        assert_eq!(on(topics::STEP), 1);
        let command = recording
            .channels
            .iter()
            .find(|c| c.topic == topics::COMMAND)
            .unwrap();
        assert_eq!(command.message_encoding, "json");
        assert_eq!(command.schema_encoding, "jsonschema");
        let schema = crate::schema::schema_json(&command.schema_name).unwrap();
        assert_eq!(command.schema_data, schema.as_bytes());
        // Each channel once, though the summary repeats them.
        let mut topics: Vec<_> = recording.channels.iter().map(|c| &c.topic).collect();
        topics.sort();
        topics.dedup();
        assert_eq!(topics.len(), recording.channels.len());
    }

    #[test]
    fn the_order_is_by_log_time_and_the_span_from_first_to_last() {
        let (_dir, path) = a_small_log();
        let bytes = std::fs::read(&path).unwrap();
        let recording = Recording::from_bytes(&bytes, &path).unwrap();
        let times: Vec<u64> = recording
            .in_log_time_order()
            .into_iter()
            .map(|i| recording.messages[i].log_time_ns)
            .collect();
        assert!(times.windows(2).all(|w| w[0] <= w[1]), "{times:?}");
        let (first, last) = (times[0], times[times.len() - 1]);
        assert_eq!(recording.span_ns(), last - first);
        // The commands at 0.5 s and 0.25 s, the step at 0.75 s: 0.5 s apart at least.
        assert!(
            recording.span_ns() >= 500_000_000,
            "{}",
            recording.span_ns()
        );
    }

    #[test]
    fn a_corrupt_file_is_an_error_naming_it() {
        let (_dir, path) = a_small_log();
        let mut bytes = std::fs::read(&path).unwrap();
        let middle = bytes.len() / 2;
        bytes[middle] ^= 0xff;
        let err = Recording::from_bytes(&bytes, &path).unwrap_err();
        assert!(err.to_string().contains("run.mcap"), "{err}");
    }
}
