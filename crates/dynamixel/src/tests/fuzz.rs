//! Decoders must never panic, whatever the bytes, and must keep the `consumed` contract
//! the bus relies on to make progress. Beyond that, what a damaged packet may become:
//!
//! - **One byte changed** (any byte, any value), decoded as the bus does (decode, drop
//!   what was consumed, again): no packet is ever accepted where the original lay, with
//!   its length: an altered packet is never taken for a valid one. A change to a byte the
//!   check covers (ID to the last parameter, and the check itself) leaves the framing
//!   intact, and Protocol 1.0's checksum (a byte sum) and 2.0's CRC-16 both detect every
//!   single-byte change: the packet is rejected at its header; and when no other header
//!   lies in its bytes, nothing at all is accepted. Two cases stay open, and are what the
//!   bus's own checks are for: a changed header or length byte moves the framing, so a
//!   shorter frame can pass its check by chance (1 in 256 for 1.0, 1 in 65,536 for 2.0;
//!   the bus refuses a READ status of the wrong length); and a frame carried inside a
//!   1.0 packet's parameters (`FF FF ...` there) can be found once the outer one is
//!   rejected (2.0's byte stuffing keeps a header out of the parameters).
//! - **Several bytes changed, inserted or removed**: no rejection can be promised (a
//!   byte sum misses compensating changes, `+1` here and `-1` there; any 16-bit check
//!   passes one damage in 65,536), so the property is that whatever is accepted is
//!   exactly a well-formed packet on the wire: re-encoding what the decoder reported
//!   gives back the bytes it consumed. For 2.0, a change within two adjacent bytes of
//!   the message (a burst of at most 16 bits, which CRC-16 always detects) is rejected
//!   like one byte.
//!
//! The `fuzz_` tests run 10,000 cases each; `PROPTEST_CASES=1000000 cargo test --release
//! fuzz_` runs a million.

use proptest::collection::vec;
use proptest::prelude::*;

use crate::codec::{DecodeError, Decoded};
use crate::protocol1::{self, ErrorFlags};
use crate::protocol2::{self, StatusError};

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

/// A valid status or instruction packet (status, WRITE, READ, PING) with random fields.
fn valid_packet(protocol2: bool) -> impl Strategy<Value = Vec<u8>> {
    (any::<u8>(), any::<u8>(), vec(any::<u8>(), 1..40), 0u8..4)
        .prop_map(move |(id, byte, params, kind)| {
            let mut buf = [0u8; 256];
            let len = params.len() as u8;
            let n = match (protocol2, kind) {
                (false, 0) => protocol1::encode_status(
                    &mut buf,
                    id % 254,
                    ErrorFlags::from_bits(byte),
                    &params,
                ),
                (false, 1) => protocol1::write(&mut buf, id % 254, byte, &params),
                (false, 2) => protocol1::read(&mut buf, id % 254, byte, len),
                (false, _) => protocol1::ping(&mut buf, id % 254),
                (true, 0) => protocol2::encode_status(
                    &mut buf,
                    id % 253,
                    StatusError::from_byte(byte),
                    &params,
                ),
                (true, 1) => protocol2::write(&mut buf, id % 253, u16::from(byte), &params),
                (true, 2) => protocol2::read(&mut buf, id % 253, u16::from(byte), u16::from(len)),
                (true, _) => protocol2::ping(&mut buf, id % 253),
            };
            n.map(|n| buf[..n].to_vec()).unwrap_or_default()
        })
        .prop_filter("encodable", |p| !p.is_empty())
}

/// A packet the decoder accepted: where it lay in the input and what it said.
#[derive(Debug, Clone, PartialEq)]
struct Accepted {
    start: usize,
    end: usize,
    id: u8,
    code: u8,
    params: Vec<u8>,
}

/// Every frame found by draining `input` as the bus does.
fn accepted(protocol2: bool, input: &[u8]) -> Vec<Accepted> {
    let mut found = Vec::new();
    let mut rest = input.to_vec();
    let mut base = 0;
    while !rest.is_empty() {
        // Both protocols' frames, as (start, id, code, parameter range).
        let decoded = if protocol2 {
            protocol2::decode_frame(&mut rest).map(|f| (f.start, f.id, f.code, f.params))
        } else {
            protocol1::decode_frame(&rest).map(|f| (f.start, f.id, f.code, f.params))
        };
        let consumed = decoded.consumed;
        let incomplete = matches!(decoded.result, Err(DecodeError::Incomplete { .. }));
        let frame = decoded.result.ok().map(|(start, id, code, params)| {
            let params = rest.get(params).unwrap_or_default().to_vec();
            (start, id, code, params)
        });
        if let Some((start, id, code, params)) = frame {
            found.push(Accepted {
                start: base + start,
                end: base + consumed,
                id,
                code,
                params,
            });
        }
        if incomplete && consumed == 0 {
            break;
        }
        let n = consumed.clamp(1, rest.len());
        rest.drain(..n);
        base += n;
    }
    found
}

/// The wire bytes of an accepted frame, encoded afresh from what the decoder reported.
fn reencoded(protocol2: bool, a: &Accepted) -> Vec<u8> {
    let mut buf = [0u8; 1024];
    let n = if protocol2 {
        protocol2::encode_raw(&mut buf, a.id, a.code, &a.params)
    } else {
        protocol1::encode_raw(&mut buf, a.id, a.code, &a.params)
    };
    n.map(|n| buf[..n].to_vec()).unwrap_or_default()
}

/// Whether changing byte `i` to `value` touches the framing (header, length) rather than
/// a byte the check covers. In 1.0 an ID of `FF` moves the header (`FF FF FF`).
fn framing(protocol2: bool, i: usize, value: u8) -> bool {
    if protocol2 {
        i < 4 || i == 5 || i == 6
    } else {
        i < 2 || i == 3 || (i == 2 && value == 0xFF)
    }
}

/// Whether a header pattern lies in `bytes` after the first byte (where resynchronising
/// could find a frame).
fn inner_header(protocol2: bool, bytes: &[u8]) -> bool {
    let pattern: &[u8] = if protocol2 {
        &[0xFF, 0xFF, 0xFD]
    } else {
        &[0xFF, 0xFF]
    };
    bytes
        .get(1..)
        .is_some_and(|b| b.windows(pattern.len()).any(|w| w == pattern))
}

/// The single-byte (or two-adjacent-byte, `burst`) property of the module docs.
fn check_changed_packet(
    protocol2: bool,
    packet: &[u8],
    changed: &[u8],
    positions: &[usize],
) -> Result<(), TestCaseError> {
    let found = accepted(protocol2, changed);
    for a in &found {
        prop_assert!(
            !(a.start == 0 && a.end == packet.len()),
            "{positions:?} changed, accepted as the packet: {a:?}\n{packet:02X?}\n{changed:02X?}"
        );
    }
    let covered = positions
        .iter()
        .all(|&i| !framing(protocol2, i, changed[i]));
    if covered {
        let first = if protocol2 {
            protocol2::decode_frame(&mut changed.to_vec()).result.err()
        } else {
            protocol1::decode_frame(changed).result.err()
        };
        prop_assert!(
            matches!(
                first,
                Some(
                    DecodeError::BadChecksum { .. }
                        | DecodeError::BadCrc { .. }
                        | DecodeError::InvalidId { .. }
                )
            ),
            "{positions:?} changed: {first:?}"
        );
        if !inner_header(protocol2, changed) {
            prop_assert!(found.is_empty(), "{positions:?} changed: {found:?}");
        }
    }
    Ok(())
}

fn change_one_byte(packet: &[u8], at: prop::sample::Index, delta: u8) -> (Vec<u8>, usize) {
    let mut changed = packet.to_vec();
    let i = at.index(changed.len());
    changed[i] = changed[i].wrapping_add(delta);
    (changed, i)
}

/// Every accepted frame re-encodes to the bytes it was decoded from.
fn check_accepted_are_wire_packets(protocol2: bool, input: &[u8]) -> Result<(), TestCaseError> {
    for a in accepted(protocol2, input) {
        prop_assert_eq!(
            reencoded(protocol2, &a),
            input[a.start..a.end].to_vec(),
            "{:?}",
            a
        );
    }
    Ok(())
}

#[test]
fn every_single_byte_change_of_the_manual_vectors_is_caught() {
    let vectors: [(bool, &[u8]); 5] = [
        (false, &[0xFF, 0xFF, 0x01, 0x02, 0x00, 0xFC]),
        (false, &[0xFF, 0xFF, 0x01, 0x03, 0x00, 0x20, 0xDB]),
        (false, &[0xFF, 0xFF, 0x01, 0x04, 0x02, 0x2B, 0x01, 0xCC]),
        (false, &[0xFF, 0xFF, 0x01, 0x02, 0x24, 0xD8]),
        (
            true,
            &[0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x03, 0x00, 0x01, 0x19, 0x4E],
        ),
    ];
    for (protocol2, packet) in vectors {
        assert_eq!(accepted(protocol2, packet).len(), 1);
        for i in 0..packet.len() {
            for delta in 1..=255u8 {
                let mut changed = packet.to_vec();
                changed[i] = changed[i].wrapping_add(delta);
                check_changed_packet(protocol2, packet, &changed, &[i]).unwrap();
            }
        }
    }
}

/// Why the multi-byte property is weaker for 1.0: a byte sum misses compensating changes.
#[test]
fn protocol1_misses_a_compensating_two_byte_change() {
    // Temperature 32 C from motor 1, with one parameter byte +1 and the next -1.
    let mut buf = [0u8; 16];
    let n = protocol1::encode_status(&mut buf, 1, ErrorFlags::default(), &[0x20, 0x10]).unwrap();
    buf[5] += 1;
    buf[6] -= 1;
    let status = protocol1::decode_status(&buf[..n]).result.unwrap();
    assert_eq!(status.params, [0x21, 0x0F]);
}

/// Why resynchronising can find a frame after a rejected 1.0 packet: one inside its
/// parameters.
#[test]
fn a_frame_inside_protocol1_parameters_is_found_after_the_outer_is_rejected() {
    let ping_reply = [0xFF, 0xFF, 0x01, 0x02, 0x00, 0xFC];
    let mut buf = [0u8; 32];
    let n = protocol1::encode_status(&mut buf, 2, ErrorFlags::default(), &ping_reply).unwrap();
    buf[n - 1] ^= 1;
    let found = accepted(false, &buf[..n]);
    assert_eq!(found.len(), 1);
    assert_eq!((found[0].start, found[0].id), (5, 1));
}

proptest! {
    #![proptest_config(fuzz_config())]

    #[test]
    fn fuzz_one_changed_byte_protocol1(
        packet in valid_packet(false),
        at in any::<prop::sample::Index>(),
        delta in 1u8..=255,
    ) {
        let (changed, i) = change_one_byte(&packet, at, delta);
        check_changed_packet(false, &packet, &changed, &[i])?;
    }

    #[test]
    fn fuzz_one_changed_byte_protocol2(
        packet in valid_packet(true),
        at in any::<prop::sample::Index>(),
        delta in 1u8..=255,
    ) {
        let (changed, i) = change_one_byte(&packet, at, delta);
        check_changed_packet(true, &packet, &changed, &[i])?;
    }

    /// CRC-16 detects every burst of up to 16 bits: two adjacent bytes after the length,
    /// both in the message or both the CRC. (The last message byte and the CRC's low byte
    /// are no burst: the CRC goes low byte first, so its bits are not in message order.)
    #[test]
    fn fuzz_two_adjacent_changed_bytes_protocol2(
        packet in valid_packet(true),
        at in any::<prop::sample::Index>(),
        deltas in (any::<u8>(), any::<u8>()).prop_filter("a change", |d| *d != (0, 0)),
    ) {
        let crc_low = packet.len() - 2;
        let pairs: Vec<usize> = (7..crc_low + 1).filter(|&i| i + 1 != crc_low).collect();
        let i = pairs[at.index(pairs.len())];
        let mut changed = packet.clone();
        changed[i] = changed[i].wrapping_add(deltas.0);
        changed[i + 1] = changed[i + 1].wrapping_add(deltas.1);
        check_changed_packet(true, &packet, &changed, &[i, i + 1])?;
    }

    #[test]
    fn fuzz_random_bytes(input in noisy_bytes()) {
        decode_all(&input)?;
    }

    #[test]
    fn fuzz_mutated_protocol1(input in mutated_packet(false)) {
        decode_all(&input)?;
        check_accepted_are_wire_packets(false, &input)?;
    }

    #[test]
    fn fuzz_mutated_protocol2(input in mutated_packet(true)) {
        decode_all(&input)?;
        check_accepted_are_wire_packets(true, &input)?;
    }
}
