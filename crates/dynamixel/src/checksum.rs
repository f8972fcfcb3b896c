//! Protocol 1.0 checksum.
//!
//! The checksum is the bitwise NOT of the low byte of the sum of every byte
//! from the ID up to the last parameter (the two `FF` header bytes excluded).

/// Computes the Protocol 1.0 checksum of `bytes` (ID through last parameter).
///
/// ```
/// use deligrasp_dynamixel::checksum::checksum;
/// // Ping ID 1: FF FF 01 02 01 FB
/// assert_eq!(checksum(&[0x01, 0x02, 0x01]), 0xFB);
/// ```
pub fn checksum(bytes: &[u8]) -> u8 {
    !bytes.iter().fold(0u8, |sum, &b| sum.wrapping_add(b))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn manual_vectors() {
        assert_eq!(checksum(&[0x01, 0x02, 0x00]), 0xFC);
        assert_eq!(checksum(&[0x01, 0x04, 0x02, 0x2B, 0x01]), 0xCC);
        assert_eq!(checksum(&[0x01, 0x03, 0x00, 0x20]), 0xDB);
        assert_eq!(checksum(&[0xFE, 0x04, 0x03, 0x03, 0x01]), 0xF6);
        assert_eq!(checksum(&[0x01, 0x02, 0x24]), 0xD8);
    }

    #[test]
    fn empty_is_ff() {
        assert_eq!(checksum(&[]), 0xFF);
    }
}
