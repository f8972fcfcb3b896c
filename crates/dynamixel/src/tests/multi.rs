//! Instructions answered by several motors in turn (SYNC_READ, BULK_READ) and the
//! broadcast BULK_WRITE, over the mock transport and its clock.

use std::time::Duration;

use crate::bus::{Bus, Bus2, BusError, ServoError};
use crate::mock::MockTransport;
use crate::protocol1::{self, ErrorFlags};
use crate::protocol2::{self, BulkReadEntry, BulkWriteEntry, ErrorCode, StatusError};
use crate::StatusReturnLevel;

use super::{config, TIMEOUT};

fn status2(id: u8, error: StatusError, data: &[u8]) -> Vec<u8> {
    let mut buf = [0u8; 512];
    let n = protocol2::encode_status(&mut buf, id, error, data).unwrap();
    buf[..n].to_vec()
}

fn ok2(id: u8, data: &[u8]) -> Vec<u8> {
    status2(id, StatusError::NONE, data)
}

fn bus2(replies: impl IntoIterator<Item = Vec<u8>>) -> Bus2<MockTransport> {
    let mut mock = MockTransport::new("mock2");
    replies.into_iter().for_each(|r| mock.push_reply(r));
    Bus2::with_protocol(mock, config())
}

#[test]
fn sync_read_collects_each_motor_in_turn_across_split_reads() {
    let replies = [
        ok2(1, &[0x00, 0x08]),
        ok2(2, &[0x00, 0x04]),
        ok2(3, &[7, 0]),
    ]
    .concat();
    let mut bus = bus2([replies]);
    // Two bytes per read: statuses straddle reads, and one read holds two packets' parts.
    bus.transport_mut().set_max_read_len(2);
    let mut out = [0u8; 6];
    bus.sync_read(132, 2, &[1, 2, 3], &mut out).unwrap();
    assert_eq!(out, [0x00, 0x08, 0x00, 0x04, 7, 0]);
    let mut request = [0u8; 64];
    let n = protocol2::sync_read(&mut request, 132, 2, &[1, 2, 3]).unwrap();
    assert_eq!(bus.transport().written(), [request[..n].to_vec()]);
    let c = bus.counters();
    assert_eq!(
        (c.sent, c.received, c.retried, c.garbage_bytes),
        (1, 3, 0, 0)
    );
}

#[test]
fn sync_read_sends_again_when_a_motor_is_silent_and_names_it_at_the_end() {
    // First attempt: motor 2 never answers. Second: both do.
    let mut bus = bus2([ok2(1, &[1]), [ok2(1, &[5]), ok2(2, &[6])].concat()]);
    let mut out = [0u8; 2];
    bus.sync_read(64, 1, &[1, 2], &mut out).unwrap();
    assert_eq!(out, [5, 6]);
    // Motor 1's status came at once; only motor 2's deadline was waited out.
    assert_eq!(bus.transport().elapsed(), TIMEOUT);
    let c = bus.counters();
    assert_eq!((c.sent, c.retried, c.timed_out, c.received), (2, 1, 1, 3));

    let mut silent = bus2([ok2(1, &[1]), ok2(1, &[1]), ok2(1, &[1])]);
    let err = silent.sync_read(64, 1, &[1, 2], &mut out).unwrap_err();
    match err {
        BusError::NoReply {
            id: 2,
            instruction: "SYNC_READ",
            attempts: 3,
            ..
        } => {}
        other => panic!("unexpected {other:?}"),
    }
    assert_eq!(silent.transport().elapsed(), TIMEOUT * 3);
}

#[test]
fn a_servo_error_names_its_motor_after_every_status_arrived() {
    let refused = StatusError::new(true, Some(ErrorCode::Access));
    let replies = [ok2(1, &[1]), status2(2, refused, &[0x2C, 0x01])].concat();
    let mut bus = bus2([replies]);
    let entries = [
        BulkReadEntry {
            id: 1,
            address: 64,
            length: 1,
        },
        BulkReadEntry {
            id: 2,
            address: 126,
            length: 2,
        },
    ];
    let mut out = [0u8; 3];
    let err = bus.bulk_read(&entries, &mut out).unwrap_err();
    match err {
        BusError::Servo {
            id: 2,
            instruction: "BULK_READ",
            error: ServoError::Protocol2(e),
        } => assert_eq!(e, refused),
        other => panic!("unexpected {other:?}"),
    }
    assert_eq!(out, [1, 0x2C, 0x01], "the data arrived all the same");
    assert_eq!(bus.counters().servo_errors, 1);
}

#[test]
fn a_status_of_the_wrong_length_sends_the_request_again() {
    let mut bus = bus2([
        [ok2(1, &[1, 2]), ok2(2, &[3])].concat(),
        [ok2(1, &[1]), ok2(2, &[3])].concat(),
    ]);
    let mut out = [0u8; 2];
    bus.sync_read(64, 1, &[1, 2], &mut out).unwrap();
    assert_eq!(out, [1, 3]);
    let c = bus.counters();
    assert_eq!((c.sent, c.bad_length), (2, 1));
}

#[test]
fn a_buffer_of_the_wrong_size_is_refused_before_anything_is_sent() {
    let mut bus = bus2([]);
    let err = bus.sync_read(64, 2, &[1, 2], &mut [0u8; 3]).unwrap_err();
    assert!(
        matches!(
            err,
            BusError::OutputLength {
                instruction: "SYNC_READ",
                needed: 4,
                actual: 3
            }
        ),
        "{err}"
    );
    let too_long = bus.sync_read(0, 1020, &[1], &mut [0u8; 1020]).unwrap_err();
    assert!(matches!(too_long, BusError::Encode { .. }), "{too_long}");
    assert!(bus.transport().written().is_empty());
}

#[test]
fn motors_that_answer_only_pings_are_not_waited_for() {
    let mut bus = bus2([]);
    bus.set_status_return_level(StatusReturnLevel::PingOnly);
    let err = bus.sync_read(64, 1, &[4, 5], &mut [0u8; 2]).unwrap_err();
    assert!(
        matches!(err, BusError::NoStatusReturn { id: 4, .. }),
        "{err}"
    );
    // No motors, no statuses: the request goes out and nothing is awaited.
    bus.sync_read(64, 1, &[], &mut []).unwrap();
    assert_eq!(bus.transport().elapsed(), Duration::ZERO);
}

#[test]
fn bulk_write_goes_out_as_encoded_and_waits_for_nothing() {
    let mut bus = bus2([]);
    let goal = 2048u32.to_le_bytes();
    let entries = [
        BulkWriteEntry {
            id: 1,
            address: 64,
            data: &[1],
        },
        BulkWriteEntry {
            id: 2,
            address: 116,
            data: &goal,
        },
    ];
    bus.bulk_write(&entries).unwrap();
    let mut request = [0u8; 64];
    let n = protocol2::bulk_write(&mut request, &entries).unwrap();
    assert_eq!(bus.transport().written(), [request[..n].to_vec()]);
    assert_eq!(bus.transport().elapsed(), Duration::ZERO);
}

#[test]
fn protocol1_bulk_read_reads_each_entry_and_resyncs_past_noise() {
    let status = |id: u8, data: &[u8]| {
        let mut buf = [0u8; protocol1::MAX_PACKET_LEN];
        let n = protocol1::encode_status(&mut buf, id, ErrorFlags::default(), data).unwrap();
        buf[..n].to_vec()
    };
    let mut corrupt = status(2, &[9, 9]);
    *corrupt.last_mut().unwrap() ^= 0xFF;
    // Noise between the two statuses, and motor 2's first status damaged.
    let replies = [
        status(1, &[0x20]),
        vec![0x00, 0x13],
        corrupt,
        status(2, &[0x00, 0x02]),
    ];
    let mut mock = MockTransport::new("mock1");
    mock.push_reply(replies.concat());
    let mut bus = Bus::with_config(mock, config());
    let entries = [
        protocol1::BulkReadEntry {
            id: 1,
            address: 43,
            length: 1,
        },
        protocol1::BulkReadEntry {
            id: 2,
            address: 36,
            length: 2,
        },
    ];
    let mut out = [0u8; 3];
    bus.bulk_read(&entries, &mut out).unwrap();
    assert_eq!(out, [0x20, 0x00, 0x02]);
    let c = bus.counters();
    assert_eq!((c.sent, c.received, c.bad_checksum), (1, 2, 1));
    let mut request = [0u8; 64];
    let n = protocol1::bulk_read(&mut request, &entries).unwrap();
    assert_eq!(bus.transport().written(), [request[..n].to_vec()]);
}
