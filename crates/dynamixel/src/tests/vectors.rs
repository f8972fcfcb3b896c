//! Exact byte vectors from the ROBOTIS e-manual's Protocol 1.0 and 2.0 pages.

use crate::protocol1::{self, ErrorFlags};
use crate::protocol2::{self, StatusError};
use crate::BROADCAST_ID;

fn enc1(f: impl FnOnce(&mut [u8]) -> Result<usize, crate::EncodeError>) -> Vec<u8> {
    let mut buf = [0u8; protocol1::MAX_PACKET_LEN];
    let n = f(&mut buf).unwrap();
    buf[..n].to_vec()
}

fn enc2(f: impl FnOnce(&mut [u8]) -> Result<usize, crate::EncodeError>) -> Vec<u8> {
    let mut buf = [0u8; 512];
    let n = f(&mut buf).unwrap();
    buf[..n].to_vec()
}

#[test]
fn p1_ping() {
    assert_eq!(
        enc1(|b| protocol1::ping(b, 1)),
        [0xFF, 0xFF, 0x01, 0x02, 0x01, 0xFB]
    );
    let reply = [0xFF, 0xFF, 0x01, 0x02, 0x00, 0xFC];
    let d = protocol1::decode_status(&reply);
    assert_eq!(d.consumed, reply.len());
    let s = d.result.unwrap();
    assert_eq!(
        (s.id, s.error, s.params),
        (1, ErrorFlags::default(), &[][..])
    );
    assert_eq!(
        enc1(|b| protocol1::encode_status(b, 1, ErrorFlags::default(), &[])),
        reply
    );
}

#[test]
fn p1_read_temperature() {
    assert_eq!(
        enc1(|b| protocol1::read(b, 1, 0x2B, 1)),
        [0xFF, 0xFF, 0x01, 0x04, 0x02, 0x2B, 0x01, 0xCC]
    );
    let reply = [0xFF, 0xFF, 0x01, 0x03, 0x00, 0x20, 0xDB];
    let s = protocol1::decode_status(&reply).result.unwrap();
    assert_eq!((s.id, s.params), (1, &[32u8][..]));
    assert_eq!(
        enc1(|b| protocol1::encode_status(b, 1, ErrorFlags::default(), &[0x20])),
        reply
    );
}

#[test]
fn p1_broadcast_write_id() {
    let bytes = enc1(|b| protocol1::write(b, BROADCAST_ID, 0x03, &[0x01]));
    assert_eq!(bytes, [0xFF, 0xFF, 0xFE, 0x04, 0x03, 0x03, 0x01, 0xF6]);
    let p = protocol1::decode_instruction(&bytes).result.unwrap();
    assert_eq!(p.id, BROADCAST_ID);
    assert_eq!(
        p.instruction,
        protocol1::Instruction::Write {
            address: 3,
            data: &[1]
        }
    );
}

#[test]
fn p1_overload_and_overheating() {
    let reply = [0xFF, 0xFF, 0x01, 0x02, 0x24, 0xD8];
    let s = protocol1::decode_status(&reply).result.unwrap();
    assert_eq!(s.error, ErrorFlags::OVERLOAD | ErrorFlags::OVERHEATING);
    assert!(s.error.contains(ErrorFlags::OVERLOAD));
    assert!(!s.error.contains(ErrorFlags::INPUT_VOLTAGE));
    assert_eq!(s.error.to_string(), "overheating, overload");
    assert_eq!(
        enc1(|b| protocol1::encode_status(
            b,
            1,
            ErrorFlags::OVERLOAD | ErrorFlags::OVERHEATING,
            &[]
        )),
        reply
    );
}

/// AX-12 e-manual SYNC_WRITE example: 4 motors, goal position + speed.
#[test]
fn p1_sync_write_manual_example() {
    let entries: [(u8, &[u8]); 4] = [
        (0, &[0x10, 0x00, 0x50, 0x01]),
        (1, &[0x20, 0x02, 0x60, 0x03]),
        (2, &[0x30, 0x00, 0x70, 0x01]),
        (3, &[0x20, 0x02, 0x80, 0x03]),
    ];
    let bytes = enc1(|b| protocol1::sync_write(b, 0x1E, 4, &entries));
    assert_eq!(
        bytes,
        [
            0xFF, 0xFF, 0xFE, 0x18, 0x83, 0x1E, 0x04, 0x00, 0x10, 0x00, 0x50, 0x01, 0x01, 0x20,
            0x02, 0x60, 0x03, 0x02, 0x30, 0x00, 0x70, 0x01, 0x03, 0x20, 0x02, 0x80, 0x03, 0x12
        ]
    );
}

#[test]
fn p2_ping() {
    assert_eq!(
        enc2(|b| protocol2::ping(b, 1)),
        [0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x03, 0x00, 0x01, 0x19, 0x4E]
    );
    // e-manual reply from an XM430-W210 (model 1030, firmware 38).
    let reply = [
        0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x07, 0x00, 0x55, 0x00, 0x06, 0x04, 0x26, 0x65, 0x5D,
    ];
    assert_eq!(
        enc2(|b| protocol2::encode_status(b, 1, StatusError::NONE, &[0x06, 0x04, 0x26])),
        reply
    );
    let mut buf = reply;
    let s = protocol2::decode_status(&mut buf).result.unwrap();
    assert_eq!(
        (s.id, s.error, s.params),
        (1, StatusError::NONE, &[6u8, 4, 0x26][..])
    );
}

#[test]
fn p2_read_and_write_manual_examples() {
    // Read Present Position (132, 4 bytes) of ID 1.
    assert_eq!(
        enc2(|b| protocol2::read(b, 1, 132, 4)),
        [0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x07, 0x00, 0x02, 0x84, 0x00, 0x04, 0x00, 0x1D, 0x15]
    );
    let mut reply = [
        0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x08, 0x00, 0x55, 0x00, 0xA6, 0x00, 0x00, 0x00, 0x8C, 0xC0,
    ];
    let s = protocol2::decode_status(&mut reply).result.unwrap();
    assert_eq!(s.params, &[0xA6, 0, 0, 0]);
    // Write Goal Position (116) = 512 to ID 1.
    assert_eq!(
        enc2(|b| protocol2::write(b, 1, 116, &512u32.to_le_bytes())),
        [
            0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x09, 0x00, 0x03, 0x74, 0x00, 0x00, 0x02, 0x00, 0x00,
            0xCA, 0x89
        ]
    );
    let mut reply = [
        0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x04, 0x00, 0x55, 0x00, 0xA1, 0x0C,
    ];
    let s = protocol2::decode_status(&mut reply).result.unwrap();
    assert!(s.error.is_empty() && s.params.is_empty());
}

#[test]
fn p2_status_error_decoding() {
    let e = StatusError::from_byte(0x80 | 4);
    assert!(e.alert());
    assert_eq!(e.code(), Some(protocol2::ErrorCode::DataRange));
    assert_eq!(e.to_string(), "data range error, hardware alert");
    assert_eq!(
        StatusError::new(false, Some(protocol2::ErrorCode::Access)).byte(),
        7
    );
    for code in 1..=7u8 {
        assert_eq!(protocol2::ErrorCode::from_code(code).code(), code);
    }
}

#[test]
fn p2_stuffed_status_is_unstuffed() {
    let data = [0xFF, 0xFF, 0xFD, 0x42];
    let bytes = enc2(|b| protocol2::encode_status(b, 3, StatusError::NONE, &data));
    // One FD inserted: LEN = 1 (inst) + 1 (err) + 5 (stuffed data) + 2 (CRC).
    assert_eq!(&bytes[5..7], &[9, 0]);
    assert_eq!(&bytes[9..14], &[0xFF, 0xFF, 0xFD, 0xFD, 0x42]);
    let mut buf = bytes.clone();
    let d = protocol2::decode_status(&mut buf);
    assert_eq!(d.consumed, bytes.len());
    assert_eq!(d.result.unwrap().params, &data);
}

#[test]
fn decoders_report_errors() {
    use crate::DecodeError;
    // Bad checksum.
    let d = protocol1::decode_status(&[0xFF, 0xFF, 0x01, 0x02, 0x00, 0xFD]);
    assert_eq!(
        d.result,
        Err(DecodeError::BadChecksum {
            expected: 0xFC,
            actual: 0xFD
        })
    );
    assert_eq!(d.consumed, 1);
    // Incomplete, with garbage in front dropped.
    let d = protocol1::decode_status(&[0x12, 0x34, 0xFF, 0xFF, 0x01, 0x03, 0x00]);
    assert_eq!(d.result, Err(DecodeError::Incomplete { needed: 2 }));
    assert_eq!(d.consumed, 2);
    // Garbage, including FF FF FF, before a good packet.
    let input = [
        0x00, 0xFF, 0x13, 0xFF, 0xFF, 0xFF, 0x01, 0x02, 0x00, 0xFC, 0x99,
    ];
    let d = protocol1::decode_status(&input);
    assert_eq!(d.consumed, 10);
    assert_eq!(d.result.unwrap().id, 1);
    // Bad length.
    let d = protocol1::decode_status(&[0xFF, 0xFF, 0x01, 0x01, 0x00, 0xFC]);
    assert_eq!(d.result, Err(DecodeError::BadLength { length: 1 }));
    // Wrong ID.
    let s = protocol1::decode_status(&[0xFF, 0xFF, 0x01, 0x02, 0x00, 0xFC])
        .result
        .unwrap();
    assert_eq!(
        s.expect_id(2),
        Err(DecodeError::WrongId {
            expected: 2,
            actual: 1
        })
    );
    // Protocol 2: bad CRC, instruction where a status was expected.
    let mut ping = [0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x03, 0x00, 0x01, 0x19, 0x4E];
    assert_eq!(
        protocol2::decode_status(&mut ping).result,
        Err(DecodeError::NotStatus { instruction: 1 })
    );
    let mut bad = [0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x03, 0x00, 0x01, 0x19, 0x4F];
    assert_eq!(
        protocol2::decode_status(&mut bad).result,
        Err(DecodeError::BadCrc {
            expected: 0x4E19,
            actual: 0x4F19
        })
    );
    // Partial header kept for the next read.
    let mut tail = [0x01, 0x02, 0xFF, 0xFF, 0xFD];
    let d = protocol2::decode_status(&mut tail);
    assert_eq!(d.consumed, 2);
    assert!(matches!(d.result, Err(DecodeError::Incomplete { .. })));
    let mut tail = [0x01, 0x02, 0xFF];
    assert_eq!(protocol2::decode_status(&mut tail).consumed, 2);
}

#[test]
fn encoders_reject_bad_input() {
    use crate::EncodeError;
    let mut small = [0u8; 5];
    assert!(matches!(
        protocol1::ping(&mut small, 1),
        Err(EncodeError::BufferTooSmall { needed: 6, .. })
    ));
    let mut buf = [0u8; 600];
    assert_eq!(
        protocol1::ping(&mut buf, 0xFF),
        Err(EncodeError::InvalidId { id: 0xFF })
    );
    assert!(matches!(
        protocol1::write(&mut buf, 1, 0, &[0u8; 253]),
        Err(EncodeError::TooLong { .. })
    ));
    assert!(protocol1::write(&mut buf, 1, 0, &[0u8; 252]).is_ok());
    assert_eq!(
        protocol1::sync_write(&mut buf, 30, 2, &[(1, &[0, 0]), (2, &[0])]),
        Err(EncodeError::SyncDataLength {
            id: 2,
            expected: 2,
            actual: 1
        })
    );
    assert_eq!(
        protocol2::ping(&mut buf, 0xFD),
        Err(EncodeError::InvalidId { id: 0xFD })
    );
    let mut small = [0u8; 12];
    assert!(matches!(
        protocol2::write(&mut small, 1, 0, &[0xFF, 0xFF, 0xFD]),
        Err(EncodeError::BufferTooSmall { .. })
    ));
}
