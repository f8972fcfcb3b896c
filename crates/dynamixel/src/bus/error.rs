//! What can go wrong on the bus, and what a motor reports.

use std::fmt;
use std::io;

use crate::codec::{DecodeError, EncodeError};
use crate::{protocol1, protocol2, StatusReturnLevel};

/// Error reported by a motor in its status packet.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ServoError {
    /// Protocol 1.0 error flags.
    Protocol1(protocol1::ErrorFlags),
    /// Protocol 2.0 alert bit and error code.
    Protocol2(protocol2::StatusError),
}

impl fmt::Display for ServoError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Protocol1(flags) => write!(f, "{flags}"),
            Self::Protocol2(error) => write!(f, "{error}"),
        }
    }
}

fn describe_problem(problem: &Option<DecodeError>) -> String {
    match problem {
        None => " (silence)".to_owned(),
        Some(e) => format!(" (last problem: {e})"),
    }
}

/// Failure of a bus call.
#[derive(Debug, thiserror::Error)]
pub enum BusError {
    /// The port failed.
    #[error("I/O error on {port}: {source}")]
    Io {
        /// Port name.
        port: String,
        /// Underlying error.
        #[source]
        source: io::Error,
    },
    /// No valid status arrived within the deadline, on any attempt.
    #[error("no valid reply from motor {id} to {instruction} on {port} after {attempts} attempt(s){}", describe_problem(.last_problem))]
    NoReply {
        /// Motor addressed.
        id: u8,
        /// Instruction name.
        instruction: &'static str,
        /// Port name.
        port: String,
        /// Requests sent (1 + retries).
        attempts: u32,
        /// Last bad packet seen, `None` if the line stayed silent.
        last_problem: Option<DecodeError>,
    },
    /// The motor answered, with its error byte set. The reply was otherwise
    /// valid: for reads, the output buffer holds the returned data.
    #[error("motor {id} reported {error} in reply to {instruction}")]
    Servo {
        /// Motor that answered.
        id: u8,
        /// Instruction name.
        instruction: &'static str,
        /// Decoded error byte.
        error: ServoError,
    },
    /// The request could not be encoded (bad ID, too long, ...).
    #[error("cannot encode {instruction}: {source}")]
    Encode {
        /// Instruction name.
        instruction: &'static str,
        /// Why.
        #[source]
        source: EncodeError,
    },
    /// A request that needs an answer was addressed to the broadcast ID.
    #[error("{instruction} needs a reply, but broadcast is never answered")]
    BroadcastNeedsReply {
        /// Instruction name.
        instruction: &'static str,
    },
    /// The configured status return level means the motor will not answer.
    #[error("motor {id} does not answer {instruction} at status return level {level:?}")]
    NoStatusReturn {
        /// Motor addressed.
        id: u8,
        /// Instruction name.
        instruction: &'static str,
        /// Configured level.
        level: StatusReturnLevel,
    },
    /// The output buffer of a multi-motor read is not as long as the replies'
    /// data together.
    #[error("{instruction} returns {needed} data bytes, but the output buffer holds {actual}")]
    OutputLength {
        /// Instruction name.
        instruction: &'static str,
        /// Bytes the replies carry together.
        needed: usize,
        /// Length of the buffer given.
        actual: usize,
    },
    /// A register value does not fit the register.
    #[error("value {value} does not fit register {register}")]
    ValueOutOfRange {
        /// Register name.
        register: &'static str,
        /// Rejected value.
        value: u16,
    },
}
