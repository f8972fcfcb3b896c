//! Errors of the log: every one names the file and what was wrong with it.

use std::path::PathBuf;

/// What went wrong writing or reading a run log.
#[derive(Debug, thiserror::Error)]
pub enum LogError {
    /// The file could not be created, written or read.
    #[error("{path}: {action}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What was being done (`creating the log`, `reading`).
        action: &'static str,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// The log would overwrite an existing file, which a run log never does.
    #[error("{path}: exists already (a run log never overwrites a file)")]
    Exists {
        /// The file.
        path: PathBuf,
    },
    /// The MCAP writer failed.
    #[error("{path}: writing the MCAP log failed: {detail}")]
    Write {
        /// The file.
        path: PathBuf,
        /// The writer's message.
        detail: String,
    },
    /// The file is not a readable MCAP run log.
    #[error("{path}: corrupt MCAP log: {detail}")]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// What was wrong, and where.
        detail: String,
    },
    /// The file is larger than a run log may be
    /// ([`crate::bounded::MAX_LOG_FILE_BYTES`]).
    #[error("{path}: the file is larger than {limit}, the most a run log may be")]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// The limit, in words (`1 GiB`).
        limit: String,
    },
    /// The recorder's writer thread is gone (it failed earlier or panicked).
    #[error("{path}: the log writer stopped: {detail}")]
    WriterGone {
        /// The file.
        path: PathBuf,
        /// Why, when known.
        detail: String,
    },
}
