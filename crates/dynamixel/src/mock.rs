//! In-memory transport for testing the bus (and later the virtual servo)
//! without hardware: scripted, dropped or corrupted replies, garbage, echo.

use std::collections::VecDeque;
use std::io;
use std::time::{Duration, Instant};

use super::transport::Transport;

/// What the mock does after one write.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum MockReply {
    /// Deliver these bytes as input.
    Bytes(Vec<u8>),
    /// Deliver nothing (a dropped reply).
    Silence,
}

/// A closure that answers written packets (e.g. a virtual servo).
pub type Responder = Box<dyn FnMut(&[u8]) -> Option<Vec<u8>> + Send>;

/// Scripted in-memory [`Transport`].
///
/// Each `write_all` is logged, optionally echoed (half-duplex adapter), and
/// answered by the responder if one is set, else by the next scripted reply
/// (silence when the script is empty). Time is the mock's own ([`Transport::now`]):
/// `read` with no input waits out the whole timeout, like a real port, but on that
/// clock and at once; [`MockTransport::elapsed`] says how much passed, so tests check
/// deadlines exactly and without sleeping.
///
/// ```
/// use deligrasp_dynamixel::{Bus, mock::MockTransport};
/// let mut mock = MockTransport::new("mock0");
/// mock.push_reply([0xFF, 0xFF, 0x01, 0x02, 0x00, 0xFC]);
/// let mut bus = Bus::new(mock);
/// bus.ping(1).unwrap();
/// assert_eq!(bus.transport().written()[0], [0xFF, 0xFF, 0x01, 0x02, 0x01, 0xFB]);
/// ```
pub struct MockTransport {
    name: String,
    script: VecDeque<MockReply>,
    input: VecDeque<u8>,
    written: Vec<Vec<u8>>,
    echo: bool,
    max_read_len: usize,
    clears: usize,
    responder: Option<Responder>,
    origin: Instant,
    elapsed: Duration,
    read_cost: Duration,
}

impl std::fmt::Debug for MockTransport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MockTransport")
            .field("name", &self.name)
            .field("script", &self.script)
            .field("input", &self.input)
            .field("written", &self.written)
            .field("echo", &self.echo)
            .field("elapsed", &self.elapsed)
            .finish_non_exhaustive()
    }
}

impl MockTransport {
    /// An empty mock named `name` (the name shows up in bus errors).
    pub fn new(name: &str) -> Self {
        Self {
            name: name.to_owned(),
            script: VecDeque::new(),
            input: VecDeque::new(),
            written: Vec::new(),
            echo: false,
            max_read_len: usize::MAX,
            clears: 0,
            responder: None,
            origin: Instant::now(),
            elapsed: Duration::ZERO,
            read_cost: Duration::ZERO,
        }
    }

    /// How long each `read` that delivers bytes takes on the mock's clock (default 0):
    /// a slow, trickling port.
    pub fn set_read_cost(&mut self, cost: Duration) {
        self.read_cost = cost;
    }

    /// Time passed on the mock's clock: the deadlines waited out and the read costs.
    pub fn elapsed(&self) -> Duration {
        self.elapsed
    }

    /// Echo every write back as input, like a half-duplex adapter.
    pub fn set_echo(&mut self, echo: bool) {
        self.echo = echo;
    }

    /// Deliver at most `len` bytes per `read` (simulates trickling input; min 1).
    pub fn set_max_read_len(&mut self, len: usize) {
        self.max_read_len = len.max(1);
    }

    /// Answers writes with `responder` instead of the script.
    pub fn set_responder(&mut self, responder: Responder) {
        self.responder = Some(responder);
    }

    /// Scripts a reply for the next unanswered write.
    pub fn push_reply(&mut self, bytes: impl Into<Vec<u8>>) {
        self.script.push_back(MockReply::Bytes(bytes.into()));
    }

    /// Scripts a dropped reply.
    pub fn push_silence(&mut self) {
        self.script.push_back(MockReply::Silence);
    }

    /// Puts bytes in the input right now (e.g. stale data before a transaction).
    pub fn inject_input(&mut self, bytes: &[u8]) {
        self.input.extend(bytes);
    }

    /// Every packet written so far.
    pub fn written(&self) -> &[Vec<u8>] {
        &self.written
    }

    /// Number of `clear_input` calls.
    pub fn clears(&self) -> usize {
        self.clears
    }

    /// Scripted replies not consumed yet.
    pub fn pending_script(&self) -> usize {
        self.script.len()
    }
}

impl Transport for MockTransport {
    fn write_all(&mut self, data: &[u8]) -> io::Result<()> {
        self.written.push(data.to_vec());
        if self.echo {
            self.input.extend(data);
        }
        let reply = match self.responder.as_mut() {
            Some(responder) => responder(data).map(MockReply::Bytes),
            None => self.script.pop_front(),
        };
        if let Some(MockReply::Bytes(bytes)) = reply {
            self.input.extend(bytes);
        }
        Ok(())
    }

    fn read(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize> {
        if self.input.is_empty() {
            self.elapsed = self.elapsed.saturating_add(timeout);
            return Ok(0);
        }
        self.elapsed = self.elapsed.saturating_add(self.read_cost);
        let n = buf.len().min(self.input.len()).min(self.max_read_len);
        for (slot, byte) in buf.iter_mut().zip(self.input.drain(..n)) {
            *slot = byte;
        }
        Ok(n)
    }

    fn clear_input(&mut self) -> io::Result<()> {
        self.clears += 1;
        self.input.clear();
        Ok(())
    }

    fn name(&self) -> String {
        self.name.clone()
    }

    fn now(&self) -> Instant {
        // Past what an Instant holds (absurd timeouts), a century on: still later than
        // any deadline the bus sets (it caps them at a day).
        self.origin
            .checked_add(self.elapsed)
            .or_else(|| {
                self.origin
                    .checked_add(Duration::from_secs(100 * 365 * 86_400))
            })
            .unwrap_or(self.origin)
    }
}
