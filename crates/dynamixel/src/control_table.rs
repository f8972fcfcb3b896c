//! Control-table entries of Protocol 1.0 motors: where a register is, how wide,
//! in which memory, and whether it can be written. [`crate::ax12`] lists the
//! AX-12A's.

/// Which memory a register lives in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Area {
    /// Non-volatile; keep writes rare.
    Eeprom,
    /// Volatile; reset at power-up.
    Ram,
}

/// Whether a register can be written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Access {
    /// Read only.
    Read,
    /// Read and write.
    ReadWrite,
}

/// A control-table entry.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Register {
    /// First byte's address.
    pub address: u8,
    /// Size in bytes (1 or 2).
    pub len: u8,
    /// Name as in the e-manual, for logs and errors.
    pub name: &'static str,
    /// EEPROM or RAM.
    pub area: Area,
    /// Read-only or read-write.
    pub access: Access,
}

impl Register {
    /// A register at `address`, `len` bytes wide (1 or 2).
    ///
    /// ```
    /// use deligrasp_dynamixel::control_table::{Access, Area, Register};
    /// // An MX-28's Goal Acceleration, which the AX-12A does not have.
    /// const GOAL_ACCELERATION: Register = Register::new(73, 1, "Goal Acceleration", Area::Ram, Access::ReadWrite);
    /// assert_eq!(GOAL_ACCELERATION.encode(300), None);
    /// ```
    pub const fn new(address: u8, len: u8, name: &'static str, area: Area, access: Access) -> Self {
        Self {
            address,
            len,
            name,
            area,
            access,
        }
    }

    /// Encodes `value` little endian into the register's width.
    ///
    /// Returns the bytes buffer and how many of them to send. A 1-byte register
    /// sends only the low byte; values that do not fit return `None`.
    pub fn encode(&self, value: u16) -> Option<([u8; 2], usize)> {
        match self.len {
            1 => u8::try_from(value).ok().map(|v| ([v, 0], 1)),
            2 => Some((value.to_le_bytes(), 2)),
            _ => None,
        }
    }

    /// Decodes the register's value from its bytes (little endian).
    pub fn decode(&self, bytes: &[u8]) -> Option<u16> {
        match (self.len, bytes) {
            (1, [v]) => Some(u16::from(*v)),
            (2, [lo, hi]) => Some(u16::from_le_bytes([*lo, *hi])),
            _ => None,
        }
    }
}
