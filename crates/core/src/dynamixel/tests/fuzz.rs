//! Decoders must never panic, whatever the bytes. Also checks the `consumed`
//! contract the bus relies on to make progress.
//!
//! `PROPTEST_CASES=1000000 cargo test --release fuzz_` runs a million cases each.

use proptest::collection::vec;
use proptest::prelude::*;

use crate::dynamixel::codec::{DecodeError, Decoded};
use crate::dynamixel::protocol1::{self, ErrorFlags};
use crate::dynamixel::protocol2::{self, StatusError};

use super::fuzz_config;

/// Bytes rich in header and stuffing values so that decoders get past the header
/// search. Biased by a cheap map rather than a per-byte union: generation speed
/// dominates a million-case run.
fn noisy_bytes() -> impl Strategy<Value = Vec<u8>> {
    vec(any::<u16>(), 0..300).prop_map(|raw| {
        raw.into_iter()
            .map(|r| {
                let [kind, value] = r.to_le_bytes();
                match kind % 12 {
                    0..=2 => 0xFF,
                    3 | 4 => 0xFD,
                    5 | 6 => 0x00,
                    7 => value % 8,
                    _ => value,
                }
            })
            .collect()
    })
}

/// A valid packet (status or instruction) with random edits and garbage around it.
fn mutated_packet(protocol2: bool) -> impl Strategy<Value = Vec<u8>> {
    (
        any::<u8>(),
        vec(any::<u8>(), 0..40),
        vec(any::<u8>(), 0..6),
        vec((any::<usize>(), any::<u8>(), 0u8..3), 0..4),
        any::<bool>(),
    )
        .prop_map(move |(id, params, garbage, edits, status)| {
            let mut buf = [0u8; 256];
            let n = match (protocol2, status) {
                (false, true) => {
                    protocol1::encode_status(&mut buf, id % 254, ErrorFlags::from_bits(id), &params)
                }
                (false, false) => protocol1::write(&mut buf, id % 254, id, &params),
                (true, true) => protocol2::encode_status(
                    &mut buf,
                    id % 253,
                    StatusError::from_byte(id),
                    &params,
                ),
                (true, false) => protocol2::write(&mut buf, id % 253, u16::from(id), &params),
            }
            .unwrap_or(0);
            let mut out = garbage;
            out.extend_from_slice(&buf[..n]);
            for (pos, value, kind) in edits {
                if out.is_empty() {
                    break;
                }
                let pos = pos % out.len();
                match kind {
                    0 => out[pos] = value,
                    1 => out.insert(pos, value),
                    _ => {
                        out.remove(pos);
                    }
                }
            }
            out
        })
}

/// The contract: never consume more than given; non-Incomplete outcomes make progress.
fn check_contract<T>(d: &Decoded<T>, len: usize) -> Result<(), TestCaseError> {
    prop_assert!(d.consumed <= len);
    match &d.result {
        Err(DecodeError::Incomplete { needed }) => prop_assert!(*needed > 0),
        _ => prop_assert!(d.consumed > 0),
    }
    Ok(())
}

/// Runs every decoder over `input` (protocol 2.0 ones on copies, as they mutate).
fn decode_all(input: &[u8]) -> Result<(), TestCaseError> {
    check_contract(&protocol1::decode_status(input), input.len())?;
    check_contract(&protocol1::decode_instruction(input), input.len())?;
    let mut copy = input.to_vec();
    check_contract(&protocol2::decode_status(&mut copy), input.len())?;
    let mut copy = input.to_vec();
    check_contract(&protocol2::decode_instruction(&mut copy), input.len())?;
    // Drain the whole buffer the way the bus does: must terminate.
    let mut rest = input.to_vec();
    let mut rounds = 0;
    while !rest.is_empty() {
        let d = protocol2::decode_status(&mut rest);
        let (consumed, incomplete) = (
            d.consumed,
            matches!(d.result, Err(DecodeError::Incomplete { .. })),
        );
        if incomplete && consumed == 0 {
            break;
        }
        rest.drain(..consumed.max(1));
        rounds += 1;
        prop_assert!(rounds <= input.len());
    }
    Ok(())
}

proptest! {
    #![proptest_config(fuzz_config())]

    #[test]
    fn fuzz_random_bytes(input in noisy_bytes()) {
        decode_all(&input)?;
    }

    #[test]
    fn fuzz_mutated_protocol1(input in mutated_packet(false)) {
        decode_all(&input)?;
    }

    #[test]
    fn fuzz_mutated_protocol2(input in mutated_packet(true)) {
        decode_all(&input)?;
    }
}
