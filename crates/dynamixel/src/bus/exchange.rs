//! One transaction: write a request, collect the status packets it asks for, retry
//! the whole exchange when one is missing or damaged.

use std::io;

use super::receive::Outcome;
use super::{Bus, BusError, Protocol};
use crate::codec::DecodeError;
use crate::transport::Transport;
use crate::{StatusReturnLevel, BROADCAST_ID};

/// Which status return level a request needs to be answered.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum ReplyClass {
    /// PING: always answered (broadcast not allowed).
    Always,
    /// READ: level >= 1 (broadcast not allowed).
    Read,
    /// Everything else: level 2 only; broadcast never answered.
    Write,
}

/// One status packet a request waits for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Reply {
    /// The motor that sends it.
    pub id: u8,
    /// Its data must be exactly this long (and fills as many bytes of the output);
    /// `None` for statuses whose data is not used.
    pub data_len: Option<usize>,
}

/// Why an attempt did not get every status.
struct Miss {
    id: u8,
    timed_out: bool,
    problem: Option<DecodeError>,
}

impl<T: Transport, P: Protocol> Bus<T, P> {
    /// Whether `instruction` to `id` gets a status, given the return level.
    /// PING and READ fail instead of going unanswered.
    pub(crate) fn reply_expected(
        &self,
        id: u8,
        instruction: u8,
        class: ReplyClass,
    ) -> Result<bool, BusError> {
        let name = P::instruction_name(instruction);
        let level = self.config.status_return_level;
        match class {
            ReplyClass::Always | ReplyClass::Read if id == BROADCAST_ID => {
                Err(BusError::BroadcastNeedsReply { instruction: name })
            }
            _ if id == BROADCAST_ID => Ok(false),
            ReplyClass::Always => Ok(true),
            ReplyClass::Read if level >= StatusReturnLevel::PingAndRead => Ok(true),
            ReplyClass::Read => Err(BusError::NoStatusReturn {
                id,
                instruction: name,
                level,
            }),
            ReplyClass::Write => Ok(level == StatusReturnLevel::All),
        }
    }

    /// Sends the request in `tx[..tx_len]` to `id` and checks its one status (if
    /// the class and return level give one); a read's data goes to `out`.
    pub(crate) fn request(
        &mut self,
        tx_len: usize,
        id: u8,
        instruction: u8,
        class: ReplyClass,
        out: &mut [u8],
    ) -> Result<(), BusError> {
        let data_len = (class == ReplyClass::Read).then_some(out.len());
        let count = usize::from(self.reply_expected(id, instruction, class)?);
        self.exchange(tx_len, instruction, count, |_| Reply { id, data_len }, out)
    }

    /// Sends the request in `tx[..tx_len]` and collects `count` statuses, the
    /// `i`-th described by `nth(i)`, their data one after another into `out`.
    /// A servo error is returned (for the first motor that reported one) only
    /// after every status has arrived, so `out` is complete either way.
    pub(crate) fn exchange(
        &mut self,
        tx_len: usize,
        instruction: u8,
        count: usize,
        nth: impl Fn(usize) -> Reply,
        out: &mut [u8],
    ) -> Result<(), BusError> {
        let attempts = self.config.retries.saturating_add(1);
        let mut last = None;
        for attempt in 0..attempts {
            if attempt > 0 {
                self.counters.retried += 1;
            }
            self.send(tx_len)?;
            if count == 0 {
                if self.config.discard_echo {
                    self.swallow_echo(tx_len).map_err(|e| self.io_error(e))?;
                }
                return Ok(());
            }
            match self.collect(tx_len, count, &nth, out) {
                Ok(Ok(first_error)) => return self.servo_result(instruction, first_error),
                Ok(Err(miss)) => {
                    self.counters.timed_out += u64::from(miss.timed_out);
                    let problem = miss.problem.or(last.and_then(|m: Miss| m.problem));
                    last = Some(Miss { problem, ..miss });
                }
                Err(e) => return Err(self.io_error(e)),
            }
        }
        self.counters.failed += 1;
        let (id, last_problem) = last.map_or((nth(0).id, None), |m| (m.id, m.problem));
        Err(BusError::NoReply {
            id,
            instruction: P::instruction_name(instruction),
            port: self.transport.name(),
            attempts,
            last_problem,
        })
    }

    /// Flushes stale input and writes the request.
    fn send(&mut self, tx_len: usize) -> Result<(), BusError> {
        self.transport.clear_input().map_err(|e| self.io_error(e))?;
        let request = self.tx.get(..tx_len).unwrap_or_default();
        self.transport
            .write_all(request)
            .map_err(|e| self.io_error(e))?;
        self.counters.sent += 1;
        Ok(())
    }

    /// Reads the `count` statuses of one attempt in order. Returns the first
    /// `(id, error byte)` a motor reported, or which status was missed.
    fn collect(
        &mut self,
        tx_len: usize,
        count: usize,
        nth: &impl Fn(usize) -> Reply,
        out: &mut [u8],
    ) -> Result<Result<Option<(u8, u8)>, Miss>, io::Error> {
        self.rx_len = 0;
        let mut offset = 0;
        let mut first_error = None;
        for i in 0..count {
            let want = nth(i);
            let echo = i == 0 && self.config.discard_echo;
            let (raw, consumed) = match self.receive(want, tx_len, echo)? {
                Outcome::Reply { raw, consumed } => (raw, consumed),
                Outcome::Failed { timed_out, problem } => {
                    return Ok(Err(Miss {
                        id: want.id,
                        timed_out,
                        problem,
                    }))
                }
            };
            self.counters.received += 1;
            let len = want.data_len.unwrap_or(0);
            let data = self.rx.get(raw.data).unwrap_or_default();
            let slot = out.get_mut(offset..).unwrap_or_default();
            slot.iter_mut()
                .zip(data)
                .take(len)
                .for_each(|(o, &d)| *o = d);
            offset += len;
            if raw.error != 0 {
                self.counters.servo_errors += 1;
                first_error.get_or_insert((want.id, raw.error));
            }
            self.drain(consumed);
        }
        Ok(Ok(first_error))
    }

    fn servo_result(&self, instruction: u8, error: Option<(u8, u8)>) -> Result<(), BusError> {
        match error {
            None => Ok(()),
            Some((id, byte)) => Err(BusError::Servo {
                id,
                instruction: P::instruction_name(instruction),
                error: P::servo_error(byte),
            }),
        }
    }

    fn io_error(&self, source: io::Error) -> BusError {
        BusError::Io {
            port: self.transport.name(),
            source,
        }
    }
}
