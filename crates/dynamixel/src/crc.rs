//! CRC-16 used by Protocol 2.0 (CRC-16/UMTS, also known as CRC-16/BUYPASS).
//!
//! Polynomial 0x8005, initial value 0, input and output not reflected, no final
//! XOR. It covers the header through the last (stuffed) parameter and is sent
//! low byte first.

/// CRC-16/UMTS generator polynomial.
pub const POLYNOMIAL: u16 = 0x8005;

/// Lookup table, built at compile time so there is no start-up cost and no
/// risk of a hand-typed table being wrong.
const TABLE: [u16; 256] = build_table();

// Runs at compile time only: an out-of-bounds index would fail the build, not panic.
#[allow(clippy::indexing_slicing)]
const fn build_table() -> [u16; 256] {
    let mut table = [0u16; 256];
    let mut i = 0;
    while i < 256 {
        let mut crc = (i as u16) << 8;
        let mut bit = 0;
        while bit < 8 {
            crc = if crc & 0x8000 != 0 {
                (crc << 1) ^ POLYNOMIAL
            } else {
                crc << 1
            };
            bit += 1;
        }
        table[i] = crc;
        i += 1;
    }
    table
}

/// Continues a CRC computation: feeds `bytes` into a running `crc`.
///
/// Start with `0`; `update(update(0, a), b) == crc16(a ++ b)`.
pub fn update(crc: u16, bytes: &[u8]) -> u16 {
    bytes.iter().fold(crc, |crc, &b| {
        let index = usize::from((crc >> 8) as u8 ^ b);
        // A u8 index always hits the 256-entry table; `get` keeps the code
        // visibly panic-free and optimises to a plain load.
        (crc << 8) ^ TABLE.get(index).copied().unwrap_or(0)
    })
}

/// Computes the Protocol 2.0 CRC-16 of `bytes`.
///
/// ```
/// use deligrasp_dynamixel::crc::crc16;
/// assert_eq!(crc16(b"123456789"), 0xFEE8);
/// // Ping ID 1: FF FF FD 00 01 03 00 01 | CRC 19 4E (low byte first)
/// assert_eq!(crc16(&[0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x03, 0x00, 0x01]), 0x4E19);
/// ```
pub fn crc16(bytes: &[u8]) -> u16 {
    update(0, bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Bit-by-bit reference implementation to check the table against.
    fn crc16_bitwise(bytes: &[u8]) -> u16 {
        let mut crc = 0u16;
        for &b in bytes {
            crc ^= u16::from(b) << 8;
            for _ in 0..8 {
                crc = if crc & 0x8000 != 0 {
                    (crc << 1) ^ POLYNOMIAL
                } else {
                    crc << 1
                };
            }
        }
        crc
    }

    #[test]
    fn check_value() {
        assert_eq!(crc16(b"123456789"), 0xFEE8);
        assert_eq!(crc16(&[]), 0);
    }

    #[test]
    fn incremental_equals_whole() {
        let data = b"hello dynamixel";
        let (a, b) = data.split_at(5);
        assert_eq!(update(update(0, a), b), crc16(data));
    }

    proptest::proptest! {
        #[test]
        fn table_matches_bitwise(data in proptest::collection::vec(proptest::num::u8::ANY, 0..64)) {
            proptest::prop_assert_eq!(crc16(&data), crc16_bitwise(&data));
        }
    }
}
