//! Protocol 2.0 byte stuffing.
//!
//! The header `FF FF FD` must not appear inside a packet body, so wherever it
//! appears in the instruction and parameter fields an extra `FD` is inserted
//! after it (`FF FF FD` becomes `FF FF FD FD`). The receiver drops that `FD`.
//! LEN and CRC are computed over the stuffed bytes.

/// Streaming pattern tracker shared by stuffing and unstuffing: counts how many
/// `FF` bytes precede the current position (saturating at 2).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Matcher {
    trailing_ff: u8,
}

impl Matcher {
    /// Feeds one byte; returns `true` when it completes `FF FF FD`.
    pub(crate) fn feed(&mut self, byte: u8) -> bool {
        match byte {
            0xFF => {
                self.trailing_ff = (self.trailing_ff + 1).min(2);
                false
            }
            0xFD if self.trailing_ff == 2 => {
                self.trailing_ff = 0;
                true
            }
            _ => {
                self.trailing_ff = 0;
                false
            }
        }
    }
}

/// Returns the length of `raw` once stuffed.
pub fn stuffed_len(raw: &[u8]) -> usize {
    let mut matcher = Matcher::default();
    raw.iter().filter(|&&b| matcher.feed(b)).count() + raw.len()
}

/// Error returned when the output buffer cannot hold the result.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("output buffer too small: {needed} bytes needed, {capacity} available")]
pub struct BufferTooSmall {
    /// Bytes the result needs.
    pub needed: usize,
    /// Bytes the buffer has.
    pub capacity: usize,
}

/// Stuffs `raw` into `out`, returning the number of bytes written.
///
/// ```
/// use deligrasp_dynamixel::stuffing::stuff;
/// let mut out = [0u8; 8];
/// let n = stuff(&[0xFF, 0xFF, 0xFD, 0x01], &mut out).unwrap();
/// assert_eq!(&out[..n], &[0xFF, 0xFF, 0xFD, 0xFD, 0x01]);
/// ```
pub fn stuff(raw: &[u8], out: &mut [u8]) -> Result<usize, BufferTooSmall> {
    let needed = stuffed_len(raw);
    let capacity = out.len();
    if needed > capacity {
        return Err(BufferTooSmall { needed, capacity });
    }
    let mut matcher = Matcher::default();
    let mut slots = out.iter_mut();
    for &b in raw {
        let extra = matcher.feed(b);
        // Capacity was checked above, so the iterator cannot run dry; the
        // `if let` keeps this panic-free regardless.
        if let Some(slot) = slots.next() {
            *slot = b;
        }
        if extra {
            if let Some(slot) = slots.next() {
                *slot = 0xFD;
            }
        }
    }
    Ok(needed)
}

/// Iterator adaptor that removes stuffing from a byte stream.
///
/// Lenient: an `FF FF FD` not followed by `FD` is passed through unchanged, as
/// the ROBOTIS SDK does.
#[derive(Debug, Clone)]
pub struct Unstuff<I: Iterator<Item = u8>> {
    inner: std::iter::Peekable<I>,
    matcher: Matcher,
}

impl<I: Iterator<Item = u8>> Iterator for Unstuff<I> {
    type Item = u8;

    fn next(&mut self) -> Option<u8> {
        let b = self.inner.next()?;
        if self.matcher.feed(b) && self.inner.peek() == Some(&0xFD) {
            // Drop the inserted FD; it does not restart the pattern.
            self.inner.next();
        }
        Some(b)
    }
}

/// Wraps a byte iterator so that it yields unstuffed bytes.
pub fn unstuff_iter<I: IntoIterator<Item = u8>>(stuffed: I) -> Unstuff<I::IntoIter> {
    Unstuff {
        inner: stuffed.into_iter().peekable(),
        matcher: Matcher::default(),
    }
}

/// Unstuffs `stuffed` into `out`, returning the number of bytes written.
pub fn unstuff(stuffed: &[u8], out: &mut [u8]) -> Result<usize, BufferTooSmall> {
    let needed = unstuff_iter(stuffed.iter().copied()).count();
    let capacity = out.len();
    if needed > capacity {
        return Err(BufferTooSmall { needed, capacity });
    }
    for (slot, b) in out.iter_mut().zip(unstuff_iter(stuffed.iter().copied())) {
        *slot = b;
    }
    Ok(needed)
}

/// Unstuffs `buf` in place and returns the new (shorter or equal) length.
///
/// Bytes past the returned length are left unspecified.
pub fn unstuff_in_place(buf: &mut [u8]) -> usize {
    let mut matcher = Matcher::default();
    let mut write = 0;
    let mut read = 0;
    let len = buf.len();
    while read < len {
        // `read < len` and `write <= read`, so both indices are in bounds;
        // `get`/`get_mut` keep it panic-free anyway.
        let b = buf.get(read).copied().unwrap_or_default();
        read += 1;
        if let Some(slot) = buf.get_mut(write) {
            *slot = b;
        }
        write += 1;
        if matcher.feed(b) && buf.get(read) == Some(&0xFD) {
            read += 1;
        }
    }
    write
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn examples() {
        let mut out = [0u8; 16];
        let n = stuff(&[0xFF, 0xFF, 0xFF, 0xFD], &mut out).unwrap();
        assert_eq!(&out[..n], &[0xFF, 0xFF, 0xFF, 0xFD, 0xFD]);
        let n = stuff(&[0xFF, 0xFF, 0xFD, 0xFD], &mut out).unwrap();
        assert_eq!(&out[..n], &[0xFF, 0xFF, 0xFD, 0xFD, 0xFD]);
        let n = stuff(&[0xFF, 0xFD, 0xFF], &mut out).unwrap();
        assert_eq!(&out[..n], &[0xFF, 0xFD, 0xFF]);
        assert_eq!(
            stuff(&[0xFF, 0xFF, 0xFD], &mut [0u8; 3]),
            Err(BufferTooSmall {
                needed: 4,
                capacity: 3
            })
        );
    }

    /// Bytes biased towards the stuffing pattern so the interesting paths are hit.
    fn pattern_bytes() -> impl Strategy<Value = Vec<u8>> {
        proptest::collection::vec(prop_oneof![Just(0xFFu8), Just(0xFDu8), any::<u8>()], 0..64)
    }

    proptest! {
        #[test]
        fn round_trip(raw in pattern_bytes()) {
            let mut stuffed = vec![0u8; stuffed_len(&raw)];
            let n = stuff(&raw, &mut stuffed).unwrap();
            prop_assert_eq!(n, stuffed.len());
            // The stuffed body never contains a header followed by a non-FD byte.
            let mut back = vec![0u8; raw.len()];
            let m = unstuff(&stuffed, &mut back).unwrap();
            prop_assert_eq!(&back[..m], &raw[..]);
            let mut in_place = stuffed.clone();
            let k = unstuff_in_place(&mut in_place);
            prop_assert_eq!(&in_place[..k], &raw[..]);
        }

        #[test]
        fn unstuff_never_panics(data in pattern_bytes()) {
            let mut copy = data.clone();
            let k = unstuff_in_place(&mut copy);
            prop_assert!(k <= data.len());
            let via_iter: Vec<u8> = unstuff_iter(data.iter().copied()).collect();
            prop_assert_eq!(&copy[..k], &via_iter[..]);
        }
    }
}
