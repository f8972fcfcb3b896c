//! # deligrasp-log
//!
//! Every run of deligrasp, recorded to one [MCAP](https://mcap.dev) file that Foxglove
//! opens, Python's `mcap` package reads, and `deligrasp replay` re-verifies.
//!
//! - [`Recorder`] (configured by [`RecorderOptions`]): a writer thread fed by a bounded
//!   channel, so logging never blocks the control loop; zstd chunks, finished at least
//!   every 250 ms so a crash loses at most that much; a clean finish on drop. It writes
//!   with the crate's own MCAP writer ([`writer`]: each message encoded straight into the
//!   chunk, each chunk compressed in one call, every CRC and index filled in).
//! - [`messages`] and [`schema`]: the typed messages, JSON with a JSON Schema named
//!   `deligrasp.<Type>`, and Foxglove's `foxglove.Log`, `foxglove.PointCloud` and
//!   `foxglove.FrameTransform` for what Foxglove draws; [`messages::RunMetadata`] for
//!   the run's metadata record; the prompt and the LLM's response as attachments.
//! - [`Run`]: a reader that does no I/O of its own, into typed values; it checks every
//!   CRC the file has ([`integrity`]) and bounds what a file can make it allocate
//!   ([`bounded`]); truncated files are read up to the last complete chunk and flagged,
//!   corrupt ones are errors that name the file and the record.
//! - [`RecordingObserver`] and [`Tee`]: plug the recorder into the controller.
//! - [`replay`]: a gripper that plays a recording back, and [`replay::verify`].
//! - [`Recording`]: a log's channels and undecoded messages, to serve them again.
//! - `live` (feature `live`): the run served to Foxglove while it runs, on the log's
//!   topics with the log's schemas and bytes, or a recorded run played back.
//!
//! ```
//! use deligrasp_core::controller::{run_adaptive_observed, ControllerConfig};
//! use deligrasp_core::{params::{Estimates, GraspParams}, sim::{SimConfig, SimGripper, SimObject}};
//! use deligrasp_log::{RecorderOptions, RecordingObserver, Run};
//!
//! let params = GraspParams::from_estimates(&Estimates { mass_g: 30.0, friction_coefficient: 0.6, k_n_per_m: 300.0, width_mm: 45.0, dx_mm: 1.0, ..Estimates::PICK },
//!     &Default::default(), &Default::default()).unwrap();
//! let mut gripper = SimGripper::new(SimObject { name: "foam".to_string(), width_mm: 45.0, mass_g: 28.0, k_n_per_m: 250.0, friction_coefficient: 0.6, ..SimObject::PLAIN },
//!     SimConfig::default(), 42);
//! let dir = tempfile::tempdir().unwrap();
//! let path = dir.path().join("foam.mcap");
//! let recorder = RecorderOptions::new().create(&path).unwrap();
//! let report = run_adaptive_observed(&mut gripper, &params, &ControllerConfig::default(),
//!     &mut RecordingObserver::new(&recorder), "dg").unwrap();
//! let stats = recorder.finish().unwrap();
//! assert_eq!(stats.dropped_messages, 0);
//!
//! let run = Run::read_file(&path).unwrap();
//! assert_eq!(run.steps, report.steps);
//! assert!(run.samples.len() > run.steps.len());
//! ```

pub mod bounded;
mod chunk;
pub mod error;
mod fields;
mod framing;
mod handover;
pub mod integrity;
pub mod json;
#[cfg(feature = "live")]
pub mod live;
pub mod messages;
pub mod observer;
pub mod reader;
pub mod recorder;
pub mod recording;
mod records;
mod redact;
pub mod replay;
pub mod schema;
pub mod writer;

pub use error::LogError;
pub use integrity::{CrcStatus, Integrity};
pub use observer::{MemoryObserver, RecordingObserver, Tee};
pub use reader::{read_log_file, Attachment, Run};
pub use recorder::{Mirror, Recorder, RecorderOptions, RecorderStats};
pub use recording::{RecordedChannel, RecordedMessage, Recording};
