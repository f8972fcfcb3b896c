//! Reading one status packet out of the receive buffer: echo removal, resync past
//! garbage and bad packets, one deadline per status.

use std::io;
use std::time::{Duration, Instant};

use super::sealed::RawStatus;
use super::{Bus, Protocol, Reply, RX_CAPACITY};
use crate::codec::DecodeError;
use crate::transport::Transport;

/// How waiting for one status ended.
pub(super) enum Outcome {
    /// A valid status from the expected motor; `consumed` bytes of the buffer hold it.
    Reply { raw: RawStatus, consumed: usize },
    /// None arrived, or the one that did was unusable.
    Failed {
        timed_out: bool,
        problem: Option<DecodeError>,
    },
}

/// What the scan for one status has seen so far.
struct Scan {
    echo_pending: bool,
    problem: Option<DecodeError>,
    corrupt_seen: bool,
}

impl<T: Transport, P: Protocol> Bus<T, P> {
    /// Reads one status from `want.id` against one deadline. The buffer keeps what
    /// it holds: bytes after an earlier status are the start of this one.
    pub(super) fn receive(
        &mut self,
        want: Reply,
        tx_len: usize,
        echo: bool,
    ) -> Result<Outcome, io::Error> {
        let deadline = deadline_after(self.transport.now(), self.config.reply_timeout);
        let mut scan = Scan {
            echo_pending: echo,
            problem: None,
            corrupt_seen: false,
        };
        loop {
            if scan.echo_pending {
                scan.echo_pending = self.strip_echo(tx_len);
            }
            if !scan.echo_pending {
                if let Some(outcome) = self.scan_buffer(want, &mut scan) {
                    return Ok(outcome);
                }
            }
            if self.fill(deadline)?.is_none() {
                return Ok(Outcome::Failed {
                    timed_out: true,
                    problem: scan.problem,
                });
            }
        }
    }

    /// Removes our own request from the front of the buffer once all of it has
    /// arrived. Returns whether an echo is still awaited.
    fn strip_echo(&mut self, tx_len: usize) -> bool {
        let have = self.rx_len.min(tx_len);
        if self.rx.get(..have) != self.tx.get(..have) {
            // Not an echo after all: treat the bytes as the reply.
            self.counters.echo_mismatch += 1;
            return false;
        }
        if have < tx_len {
            return true;
        }
        self.drain(tx_len);
        self.counters.echo_discarded += 1;
        false
    }

    /// Decodes what the buffer holds until a status from `want.id` or a reason to
    /// give up; `None` means read more.
    fn scan_buffer(&mut self, want: Reply, scan: &mut Scan) -> Option<Outcome> {
        while self.rx_len > 0 {
            let filled = self.rx.get_mut(..self.rx_len).unwrap_or_default();
            let decoded = P::decode_status_raw(filled);
            match decoded.result {
                Ok(raw) => {
                    if let Some(outcome) = self.accept(raw, decoded.consumed, want, scan) {
                        return Some(outcome);
                    }
                }
                Err(DecodeError::Incomplete { .. }) => {
                    self.counters.garbage_bytes += decoded.consumed as u64;
                    self.drain(decoded.consumed);
                    if scan.corrupt_seen && self.rx_len == 0 {
                        // The reply itself was damaged and nothing else is
                        // pending: re-ask now rather than wait out the deadline.
                        return Some(Outcome::Failed {
                            timed_out: false,
                            problem: scan.problem.take(),
                        });
                    }
                    if self.rx_len < RX_CAPACITY {
                        return None;
                    }
                    // A "header" claiming more than we can hold is noise.
                    self.counters.bad_length += 1;
                    self.drain(1);
                }
                Err(e) => self.reject(e, decoded.consumed, scan),
            }
        }
        None
    }

    /// A valid packet: the status wanted, or one to skip.
    fn accept(
        &mut self,
        raw: RawStatus,
        consumed: usize,
        want: Reply,
        scan: &mut Scan,
    ) -> Option<Outcome> {
        self.counters.garbage_bytes += raw.start as u64;
        if raw.id != want.id {
            // Probably a late reply to an earlier request: skip it.
            self.counters.wrong_id += 1;
            scan.problem = Some(DecodeError::WrongId {
                expected: want.id,
                actual: raw.id,
            });
            self.drain(consumed);
            return None;
        }
        match want.data_len {
            Some(expected) if raw.data.len() != expected => {
                self.counters.bad_length += 1;
                Some(Outcome::Failed {
                    timed_out: false,
                    problem: Some(DecodeError::UnexpectedDataLength {
                        expected,
                        actual: raw.data.len(),
                    }),
                })
            }
            _ => Some(Outcome::Reply { raw, consumed }),
        }
    }

    /// A bad packet: count it by kind and skip past it.
    fn reject(&mut self, e: DecodeError, consumed: usize, scan: &mut Scan) {
        let corrupt = matches!(
            e,
            DecodeError::BadChecksum { .. } | DecodeError::BadCrc { .. }
        );
        match e {
            _ if corrupt => self.counters.bad_checksum += 1,
            DecodeError::BadLength { .. } => self.counters.bad_length += 1,
            _ => self.counters.malformed += 1,
        }
        self.counters.garbage_bytes += consumed.saturating_sub(1) as u64;
        scan.problem = Some(e);
        scan.corrupt_seen |= corrupt;
        self.drain(consumed);
    }

    /// Drops the first `n` bytes of the receive buffer.
    pub(super) fn drain(&mut self, n: usize) {
        let n = n.min(self.rx_len);
        self.rx.copy_within(n..self.rx_len, 0);
        self.rx_len -= n;
    }

    /// Reads into the receive buffer until `deadline`; returns bytes added, `None`
    /// once the deadline has passed.
    fn fill(&mut self, deadline: Instant) -> Result<Option<usize>, io::Error> {
        let remaining = deadline.saturating_duration_since(self.transport.now());
        if remaining.is_zero() {
            return Ok(None);
        }
        let Some(free) = self.rx.get_mut(self.rx_len..) else {
            return Ok(Some(0));
        };
        let n = self.transport.read(free, remaining)?.min(free.len());
        self.rx_len += n;
        Ok(Some(n))
    }

    /// After a request that gets no reply, waits for its echo so it cannot be
    /// mistaken for the next transaction's status.
    pub(super) fn swallow_echo(&mut self, tx_len: usize) -> Result<(), io::Error> {
        let deadline = deadline_after(self.transport.now(), self.config.reply_timeout);
        self.rx_len = 0;
        while self.rx_len < tx_len {
            if self.fill(deadline)?.is_none() {
                break;
            }
        }
        if self.rx.get(..tx_len) == self.tx.get(..tx_len) {
            self.counters.echo_discarded += 1;
        } else {
            self.counters.echo_mismatch += 1;
        }
        self.rx_len = 0;
        Ok(())
    }
}

/// `now + timeout`, saturating instead of panicking on absurd timeouts.
fn deadline_after(now: Instant, timeout: Duration) -> Instant {
    now.checked_add(timeout)
        .or_else(|| now.checked_add(Duration::from_secs(86_400)))
        .unwrap_or(now)
}
