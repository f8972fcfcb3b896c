//! Faults injected on one motor of the virtual bus from a given moment: servo error
//! conditions (the Protocol 1.0 status error bits), dropped replies and corrupted
//! replies. Triggers count packets, not time, so a test can inject an overload in the
//! middle of a grasp deterministically.
//!
//! The written form, for `deligrasp sim-bus --inject` and its `inject` command:
//! `KIND:ID[xN][@packet=N|@sync_write=N]`, e.g. `overload:1@sync_write=3`.

use std::fmt;
use std::str::FromStr;

use crate::dynamixel::protocol1::ErrorFlags;

/// What goes wrong on the motor.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FaultKind {
    /// An error condition (overload, overheating, ...): its bits ride on every status the
    /// motor sends while it lasts, and Alarm Shutdown acts on it.
    Servo(ErrorFlags),
    /// The motor's replies are lost.
    Drop,
    /// The motor's replies arrive with a wrong checksum.
    Corrupt,
}

/// When an injected fault starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Trigger {
    /// At once.
    Now,
    /// From the N-th instruction packet the bus receives on (counted from 1, start-up
    /// included; that packet's reply already carries the fault).
    Packet(u64),
    /// From the N-th SYNC_WRITE on (the driver sends one per command, none at start-up,
    /// so `SyncWrite(3)` is the grasp's third command).
    SyncWrite(u64),
}

/// One fault on one motor.
///
/// ```
/// use deligrasp_core::dynamixel::protocol1::ErrorFlags;
/// use deligrasp_core::magpie::virtual_bus::{FaultKind, Injection, Trigger};
/// let overload: Injection = "overload:1@sync_write=3".parse().unwrap();
/// assert_eq!(overload.kind, FaultKind::Servo(ErrorFlags::OVERLOAD));
/// assert_eq!((overload.id, overload.trigger), (1, Trigger::SyncWrite(3)));
/// let drops: Injection = "drop:2x4@packet=100".parse().unwrap();
/// assert_eq!((drops.kind, drops.times), (FaultKind::Drop, Some(4)));
/// assert_eq!(drops.to_string(), "drop:2x4@packet=100");
/// assert!("overlord:1".parse::<Injection>().unwrap_err().to_string().contains("overlord"));
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Injection {
    /// What goes wrong.
    pub kind: FaultKind,
    /// The motor's ID.
    pub id: u8,
    /// How many of the motor's replies it affects (then it ends); `None`: until cleared.
    pub times: Option<u32>,
    /// When it starts.
    pub trigger: Trigger,
}

/// A fault written wrongly, or naming a motor that is not on the bus.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("fault {spec:?}: {problem}")]
pub struct InjectionError {
    /// The fault as written.
    pub spec: String,
    /// What is wrong with it.
    pub problem: String,
}

/// How an injected fault is written.
pub const SYNTAX: &str = "KIND:ID[xN][@packet=N|@sync_write=N], KIND one of input_voltage, \
                          angle_limit, overheating, range, checksum, overload, instruction \
                          (joined with +), drop, corrupt";

impl FromStr for Injection {
    type Err = InjectionError;

    fn from_str(spec: &str) -> Result<Self, Self::Err> {
        let fail = |problem: String| InjectionError {
            spec: spec.to_string(),
            problem: format!("{problem} (the form is {SYNTAX})"),
        };
        let (what, trigger) = match spec.trim().split_once('@') {
            Some((what, when)) => (what, parse_trigger(when).map_err(&fail)?),
            None => (spec.trim(), Trigger::Now),
        };
        let (kind, motor) = what
            .split_once(':')
            .ok_or_else(|| fail("no motor: write KIND:ID".into()))?;
        let (id, times) = match motor.split_once('x') {
            Some((id, times)) => (id, Some(positive(times, "xN").map_err(&fail)?)),
            None => (motor, None),
        };
        let id = id
            .trim()
            .parse::<u8>()
            .ok()
            .filter(|&id| id <= crate::dynamixel::protocol1::MAX_ID)
            .ok_or_else(|| fail(format!("motor {id:?} is not an ID 0..=253")))?;
        Ok(Self {
            kind: parse_kind(kind).map_err(&fail)?,
            id,
            times,
            trigger,
        })
    }
}

fn parse_kind(kind: &str) -> Result<FaultKind, String> {
    match kind.trim() {
        "drop" => return Ok(FaultKind::Drop),
        "corrupt" => return Ok(FaultKind::Corrupt),
        _ => {}
    }
    kind.split('+')
        .try_fold(ErrorFlags::default(), |flags, name| {
            ErrorFlags::from_name(name)
                .map(|flag| flags | flag)
                .ok_or_else(|| format!("unknown kind {:?}", name.trim()))
        })
        .map(FaultKind::Servo)
}

fn parse_trigger(when: &str) -> Result<Trigger, String> {
    match when.trim().split_once('=') {
        Some(("packet", n)) => Ok(Trigger::Packet(positive(n, "packet")?.into())),
        Some(("sync_write", n)) => Ok(Trigger::SyncWrite(positive(n, "sync_write")?.into())),
        _ => Err(format!(
            "unknown trigger {:?}: write @packet=N or @sync_write=N",
            when.trim()
        )),
    }
}

fn positive(text: &str, what: &str) -> Result<u32, String> {
    text.trim()
        .parse::<u32>()
        .ok()
        .filter(|&n| n > 0)
        .ok_or_else(|| format!("{what} wants a whole number from 1, not {:?}", text.trim()))
}

impl fmt::Display for Injection {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.kind {
            FaultKind::Drop => f.write_str("drop")?,
            FaultKind::Corrupt => f.write_str("corrupt")?,
            FaultKind::Servo(flags) => {
                let names: Vec<String> = flags.names().map(|n| n.replace(' ', "_")).collect();
                f.write_str(&names.join("+"))?;
            }
        }
        write!(f, ":{}", self.id)?;
        if let Some(times) = self.times {
            write!(f, "x{times}")?;
        }
        match self.trigger {
            Trigger::Now => Ok(()),
            Trigger::Packet(n) => write!(f, "@packet={n}"),
            Trigger::SyncWrite(n) => write!(f, "@sync_write={n}"),
        }
    }
}

/// What becomes of one reply.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Fate {
    Deliver,
    Drop,
    Corrupt,
}

/// An injection that has started.
#[derive(Debug, Clone, Copy)]
struct Active {
    kind: FaultKind,
    id: u8,
    left: Option<u32>,
}

/// The injections waiting for their trigger and those under way, with the packet counts
/// the triggers refer to.
#[derive(Debug, Clone, Default)]
pub(super) struct Schedule {
    pending: Vec<Injection>,
    active: Vec<Active>,
    packets: u64,
    sync_writes: u64,
}

impl Schedule {
    fn reached(&self, trigger: Trigger) -> bool {
        match trigger {
            Trigger::Now => true,
            Trigger::Packet(n) => self.packets >= n,
            Trigger::SyncWrite(n) => self.sync_writes >= n,
        }
    }

    /// Adds `injection`; returns whether it started at once (its trigger already passed).
    pub(super) fn add(&mut self, injection: Injection) -> bool {
        self.pending.push(injection);
        self.start_due()
    }

    /// Counts one instruction packet before it is handled; returns whether a fault
    /// started.
    pub(super) fn count_packet(&mut self, sync_write: bool) -> bool {
        self.packets += 1;
        self.sync_writes += u64::from(sync_write);
        self.start_due()
    }

    fn start_due(&mut self) -> bool {
        let (due, waiting): (Vec<Injection>, Vec<Injection>) = self
            .pending
            .iter()
            .partition(|injection| self.reached(injection.trigger));
        self.pending = waiting;
        self.active.extend(due.iter().map(|i| Active {
            kind: i.kind,
            id: i.id,
            left: i.times,
        }));
        !due.is_empty()
    }

    /// The error conditions present on motor `id`.
    pub(super) fn conditions(&self, id: u8) -> ErrorFlags {
        self.active
            .iter()
            .filter(|a| a.id == id)
            .fold(ErrorFlags::default(), |flags, a| match a.kind {
                FaultKind::Servo(f) => flags | f,
                FaultKind::Drop | FaultKind::Corrupt => flags,
            })
    }

    /// Decides the fate of one reply from motor `id` and counts it against the motor's
    /// limited faults. Returns the fate and whether a servo condition ended.
    pub(super) fn reply_from(&mut self, id: u8) -> (Fate, bool) {
        let mut fate = Fate::Deliver;
        for a in self.active.iter_mut().filter(|a| a.id == id) {
            fate = match (a.kind, fate) {
                (FaultKind::Drop, _) => Fate::Drop,
                (FaultKind::Corrupt, Fate::Deliver) => Fate::Corrupt,
                (_, fate) => fate,
            };
            if let Some(left) = &mut a.left {
                *left = left.saturating_sub(1);
            }
        }
        let before = self.conditions(id);
        self.active.retain(|a| a.left != Some(0));
        (fate, self.conditions(id) != before)
    }

    /// Ends every injected fault on motor `id` (every motor for `None`), pending or not.
    pub(super) fn clear(&mut self, id: Option<u8>) {
        let keep = |motor: u8| id.is_some_and(|id| id != motor);
        self.pending.retain(|i| keep(i.id));
        self.active.retain(|a| keep(a.id));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn specs_read_back_as_written() {
        for spec in [
            "overload:1",
            "overheating+overload:2@packet=60",
            "input_voltage:1x3@sync_write=2",
            "angle_limit:1",
            "range:2",
            "checksum:1",
            "instruction:2",
            "corrupt:1x2@packet=5",
            "drop:2",
        ] {
            let injection: Injection = spec.parse().unwrap();
            assert_eq!(injection.to_string(), spec);
        }
    }

    #[test]
    fn bad_specs_are_named() {
        for (spec, problem) in [
            ("overload", "no motor"),
            ("overload:300", "\"300\""),
            ("overload:one", "\"one\""),
            ("melted:1", "\"melted\""),
            ("overload:1@t=3", "\"t=3\""),
            ("overload:1@packet=0", "from 1"),
            ("drop:1x0", "from 1"),
        ] {
            let err = spec.parse::<Injection>().unwrap_err().to_string();
            assert!(
                err.contains(&format!("{spec:?}")) && err.contains(problem),
                "{spec}: {err}"
            );
        }
    }

    #[test]
    fn triggers_count_packets_and_sync_writes() {
        let mut s = Schedule::default();
        assert!(!s.add("overload:1@sync_write=2".parse().unwrap()));
        assert!(!s.add("drop:2@packet=4".parse().unwrap()));
        assert!(!s.count_packet(false)); // 1
        assert!(!s.count_packet(true)); // 2, SYNC_WRITE 1
        assert!(s.count_packet(true)); // 3, SYNC_WRITE 2
        assert_eq!(s.conditions(1), ErrorFlags::OVERLOAD);
        assert_eq!(s.reply_from(2), (Fate::Deliver, false));
        assert!(s.count_packet(false)); // 4
        assert_eq!(s.reply_from(2), (Fate::Drop, false));
        // A trigger already passed starts at once.
        assert!(s.add("corrupt:1@packet=2".parse().unwrap()));
        assert_eq!(s.reply_from(1), (Fate::Corrupt, false));
        s.clear(Some(1));
        assert!(s.conditions(1).is_empty());
        assert_eq!(s.reply_from(2), (Fate::Drop, false));
        s.clear(None);
        assert_eq!(s.reply_from(2), (Fate::Deliver, false));
    }

    #[test]
    fn a_counted_fault_ends_after_its_replies() {
        let mut s = Schedule::default();
        s.add("overheating:1x2".parse().unwrap());
        assert_eq!(s.reply_from(1), (Fate::Deliver, false));
        assert_eq!(s.conditions(1), ErrorFlags::OVERHEATING);
        assert_eq!(s.reply_from(1), (Fate::Deliver, true));
        assert!(s.conditions(1).is_empty());
        s.add("drop:1x1".parse().unwrap());
        assert_eq!(s.reply_from(1), (Fate::Drop, false));
        assert_eq!(s.reply_from(1), (Fate::Deliver, false));
    }
}
