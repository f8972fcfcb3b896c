//! Encode -> decode round trips for every instruction and status, both protocols.

use proptest::collection::vec;
use proptest::prelude::*;

use crate::protocol1::{self, ErrorFlags, Instruction as I1};
use crate::protocol2::{self, FactoryResetMode, Instruction as I2, StatusError};
use crate::BROADCAST_ID;

/// Bytes biased towards header/stuffing patterns.
fn byte() -> impl Strategy<Value = u8> {
    prop_oneof![Just(0xFFu8), Just(0xFD), Just(0x00), any::<u8>()]
}

fn target1() -> impl Strategy<Value = u8> {
    prop_oneof![0u8..=protocol1::MAX_ID, Just(BROADCAST_ID)]
}

fn target2() -> impl Strategy<Value = u8> {
    prop_oneof![0u8..=protocol2::MAX_ID, Just(BROADCAST_ID)]
}

fn decode1(bytes: &[u8]) -> (u8, I1<'_>) {
    let d = protocol1::decode_instruction(bytes);
    assert_eq!(d.consumed, bytes.len());
    let p = d.result.unwrap();
    (p.id, p.instruction)
}

/// Decodes a Protocol 2.0 instruction from a copy and hands it to `check`.
fn with_decode2(bytes: &[u8], check: impl FnOnce(u8, I2<'_>)) {
    let mut buf = bytes.to_vec();
    let d = protocol2::decode_instruction(&mut buf);
    assert_eq!(d.consumed, bytes.len());
    let p = d.result.unwrap();
    check(p.id, p.instruction);
}

proptest! {
    #[test]
    fn p1_simple_instructions(id in target1(), address: u8, length: u8,
                              data in vec(byte(), 1..=252), garbage in vec(0u8..0xFF, 0..8)) {
        let mut buf = [0u8; protocol1::MAX_PACKET_LEN + 8];
        let g = garbage.len();
        buf[..g].copy_from_slice(&garbage);
        let n = protocol1::ping(&mut buf[g..], id).unwrap();
        let d = protocol1::decode_instruction(&buf[..g + n]);
        prop_assert_eq!(d.consumed, g + n);
        prop_assert_eq!(d.result.unwrap().instruction, I1::Ping);

        let n = protocol1::read(&mut buf, id, address, length).unwrap();
        prop_assert_eq!(decode1(&buf[..n]), (id, I1::Read { address, length }));
        let n = protocol1::write(&mut buf, id, address, &data).unwrap();
        prop_assert_eq!(decode1(&buf[..n]), (id, I1::Write { address, data: &data }));
        let n = protocol1::reg_write(&mut buf, id, address, &data).unwrap();
        prop_assert_eq!(decode1(&buf[..n]), (id, I1::RegWrite { address, data: &data }));
        let n = protocol1::action(&mut buf, id).unwrap();
        prop_assert_eq!(decode1(&buf[..n]), (id, I1::Action));
        let n = protocol1::factory_reset(&mut buf, id).unwrap();
        prop_assert_eq!(decode1(&buf[..n]), (id, I1::FactoryReset));
    }

    #[test]
    fn p1_sync_write(address: u8, data_len in 0u8..8,
                     ids in vec(0u8..=protocol1::MAX_ID, 0..20), seed in vec(byte(), 160)) {
        let dl = usize::from(data_len);
        let entries: Vec<(u8, &[u8])> =
            ids.iter().enumerate().map(|(i, &id)| (id, &seed[i * dl..(i + 1) * dl])).collect();
        let mut buf = [0u8; protocol1::MAX_PACKET_LEN];
        let n = protocol1::sync_write(&mut buf, address, data_len, &entries).unwrap();
        let (id, ins) = decode1(&buf[..n]);
        prop_assert_eq!(id, BROADCAST_ID);
        match ins {
            I1::SyncWrite { address: a, entries: e } => {
                prop_assert_eq!(a, address);
                prop_assert_eq!(e.data_len(), dl);
                prop_assert_eq!(e.iter().collect::<Vec<_>>(), entries);
            }
            other => prop_assert!(false, "decoded {:?}", other),
        }
    }

    #[test]
    fn p1_bulk_read(raw in vec((0u8..=protocol1::MAX_ID, any::<u8>(), any::<u8>()), 0..50)) {
        let entries: Vec<_> = raw.iter()
            .map(|&(id, address, length)| protocol1::BulkReadEntry { id, address, length })
            .collect();
        let mut buf = [0u8; protocol1::MAX_PACKET_LEN];
        let n = protocol1::bulk_read(&mut buf, &entries).unwrap();
        match decode1(&buf[..n]) {
            (BROADCAST_ID, I1::BulkRead { entries: e }) => {
                prop_assert_eq!(e.iter().collect::<Vec<_>>(), entries)
            }
            other => prop_assert!(false, "decoded {:?}", other),
        }
    }

    #[test]
    fn p1_status(id in 0u8..=protocol1::MAX_ID, error in 0u8..0x80, params in vec(byte(), 0..=253)) {
        let mut buf = [0u8; protocol1::MAX_PACKET_LEN];
        let n = protocol1::encode_status(&mut buf, id, ErrorFlags::from_bits(error), &params).unwrap();
        let d = protocol1::decode_status(&buf[..n]);
        prop_assert_eq!(d.consumed, n);
        let s = d.result.unwrap();
        prop_assert_eq!((s.id, s.error.bits(), s.params), (id, error, &params[..]));
    }

    #[test]
    fn p2_simple_instructions(id in target2(), address: u16, length: u16,
                              data in vec(byte(), 1..300), mode in 0usize..3) {
        let mut buf = [0u8; 1024];
        let n = protocol2::ping(&mut buf, id).unwrap();
        with_decode2(&buf[..n], |i, ins| assert_eq!((i, ins), (id, I2::Ping)));
        let n = protocol2::read(&mut buf, id, address, length).unwrap();
        with_decode2(&buf[..n], |i, ins| assert_eq!((i, ins), (id, I2::Read { address, length })));
        let n = protocol2::write(&mut buf, id, address, &data).unwrap();
        with_decode2(&buf[..n], |i, ins| assert_eq!((i, ins), (id, I2::Write { address, data: &data })));
        let n = protocol2::reg_write(&mut buf, id, address, &data).unwrap();
        with_decode2(&buf[..n], |i, ins| assert_eq!((i, ins), (id, I2::RegWrite { address, data: &data })));
        let n = protocol2::action(&mut buf, id).unwrap();
        with_decode2(&buf[..n], |i, ins| assert_eq!((i, ins), (id, I2::Action)));
        let n = protocol2::reboot(&mut buf, id).unwrap();
        with_decode2(&buf[..n], |i, ins| assert_eq!((i, ins), (id, I2::Reboot)));
        let mode = [FactoryResetMode::All, FactoryResetMode::ExceptId, FactoryResetMode::ExceptIdAndBaud][mode];
        let n = protocol2::factory_reset(&mut buf, id, mode).unwrap();
        with_decode2(&buf[..n], |i, ins| assert_eq!((i, ins), (id, I2::FactoryReset { mode })));
    }

    #[test]
    fn p2_multi_motor(address: u16, data_len in 0u16..6,
                      ids in vec(0u8..=protocol2::MAX_ID, 0..20), seed in vec(byte(), 120)) {
        let dl = usize::from(data_len);
        let entries: Vec<(u8, &[u8])> =
            ids.iter().enumerate().map(|(i, &id)| (id, &seed[i * dl..(i + 1) * dl])).collect();
        let mut buf = [0u8; 1024];
        let n = protocol2::sync_write(&mut buf, address, data_len, &entries).unwrap();
        with_decode2(&buf[..n], |id, ins| match ins {
            I2::SyncWrite { address: a, entries: e } => {
                assert_eq!((id, a), (BROADCAST_ID, address));
                assert_eq!(e.iter().collect::<Vec<_>>(), entries);
            }
            other => panic!("decoded {other:?}"),
        });
        let n = protocol2::sync_read(&mut buf, address, data_len, &ids).unwrap();
        with_decode2(&buf[..n], |id, ins| {
            assert_eq!((id, ins), (BROADCAST_ID, I2::SyncRead { address, length: data_len, ids: &ids }))
        });
        let reads: Vec<_> = ids.iter().map(|&id| protocol2::BulkReadEntry { id, address, length: data_len }).collect();
        let n = protocol2::bulk_read(&mut buf, &reads).unwrap();
        with_decode2(&buf[..n], |_, ins| match ins {
            I2::BulkRead { entries: e } => assert_eq!(e.iter().collect::<Vec<_>>(), reads),
            other => panic!("decoded {other:?}"),
        });
        let writes: Vec<_> = entries.iter().enumerate()
            .map(|(i, &(id, data))| protocol2::BulkWriteEntry { id, address: address ^ i as u16, data: &data[..i.min(data.len())] })
            .collect();
        let n = protocol2::bulk_write(&mut buf, &writes).unwrap();
        with_decode2(&buf[..n], |_, ins| match ins {
            I2::BulkWrite { entries: e } => assert_eq!(e.iter().collect::<Vec<_>>(), writes),
            other => panic!("decoded {other:?}"),
        });
    }

    #[test]
    fn p2_status(id in 0u8..=protocol2::MAX_ID, error: u8, params in vec(byte(), 0..400)) {
        let mut buf = [0u8; 1024];
        let n = protocol2::encode_status(&mut buf, id, StatusError::from_byte(error), &params).unwrap();
        let d = protocol2::decode_status(&mut buf[..n]);
        prop_assert_eq!(d.consumed, n);
        let s = d.result.unwrap();
        prop_assert_eq!((s.id, s.error.byte(), s.params), (id, error, &params[..]));
    }
}
