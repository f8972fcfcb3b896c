//! Bus behaviour over the mock transport: retries, corruption, garbage, echo,
//! timeouts, status return level, and a tiny virtual servo via the responder.
//!
//! Deadlines are checked on the mock's own clock (time passes only as the bus waits
//! for input), never on the wall clock: exact, and immune to a loaded machine.

use std::time::Duration;

use crate::bus::{Bus, BusConfig, BusError, Protocol2, ServoError};
use crate::mock::MockTransport;
use crate::protocol1::{self, ErrorFlags};
use crate::protocol2::{self, StatusError};
use crate::{ax12, DecodeError, StatusReturnLevel, BROADCAST_ID};

use super::{config, TIMEOUT};

fn status1(id: u8, error: ErrorFlags, params: &[u8]) -> Vec<u8> {
    let mut buf = [0u8; protocol1::MAX_PACKET_LEN];
    let n = protocol1::encode_status(&mut buf, id, error, params).unwrap();
    buf[..n].to_vec()
}

fn status2(id: u8, params: &[u8]) -> Vec<u8> {
    let mut buf = [0u8; 512];
    let n = protocol2::encode_status(&mut buf, id, StatusError::NONE, params).unwrap();
    buf[..n].to_vec()
}

fn bus_with(replies: impl IntoIterator<Item = Option<Vec<u8>>>) -> Bus<MockTransport> {
    let mut mock = MockTransport::new("mock0");
    for r in replies {
        match r {
            Some(bytes) => mock.push_reply(bytes),
            None => mock.push_silence(),
        }
    }
    Bus::with_config(mock, config())
}

#[test]
fn read_exact_bytes_on_the_wire() {
    let mut bus = bus_with([Some(vec![0xFF, 0xFF, 0x01, 0x03, 0x00, 0x20, 0xDB])]);
    let mut t = [0u8; 1];
    bus.read(1, 0x2B, &mut t).unwrap();
    assert_eq!(t, [32]);
    assert_eq!(
        bus.transport().written(),
        [vec![0xFF, 0xFF, 0x01, 0x04, 0x02, 0x2B, 0x01, 0xCC]]
    );
    let c = bus.counters();
    assert_eq!((c.sent, c.received, c.retried, c.timed_out), (1, 1, 0, 0));
    assert_eq!(bus.transport().clears(), 1, "stale input is flushed first");
}

#[test]
fn retries_after_dropped_reply() {
    let mut bus = bus_with([None, Some(status1(1, ErrorFlags::default(), &[0x00, 0x02]))]);
    let value = bus.read_register(1, ax12::PRESENT_POSITION).unwrap();
    assert_eq!(value, 512);
    let c = bus.counters();
    assert_eq!((c.sent, c.retried, c.timed_out, c.received), (2, 1, 1, 1));
}

#[test]
fn retries_at_once_after_corrupt_reply() {
    let mut corrupt = status1(1, ErrorFlags::default(), &[0x00, 0x02]);
    corrupt[5] ^= 0x10;
    let mut bus = bus_with([
        Some(corrupt),
        Some(status1(1, ErrorFlags::default(), &[0x00, 0x02])),
    ]);
    assert_eq!(bus.read_register(1, ax12::GOAL_POSITION).unwrap(), 512);
    assert_eq!(
        bus.transport().elapsed(),
        Duration::ZERO,
        "no wait for the deadline on corruption"
    );
    let c = bus.counters();
    assert_eq!(
        (c.sent, c.retried, c.bad_checksum, c.timed_out),
        (2, 1, 1, 0)
    );
}

#[test]
fn skips_garbage_and_stale_replies() {
    let mut reply = vec![0x00, 0x13, 0xFF, 0x42, 0xFF, 0xFF, 0xFF];
    // A late reply from motor 2, then ours.
    reply.extend(status1(2, ErrorFlags::default(), &[7]));
    reply.extend(status1(1, ErrorFlags::default(), &[9]));
    let mut bus = bus_with([Some(reply)]);
    bus.transport_mut().set_max_read_len(3); // trickle in
    let mut out = [0u8];
    bus.read(1, 43, &mut out).unwrap();
    assert_eq!(out, [9]);
    let c = bus.counters();
    assert_eq!((c.wrong_id, c.retried), (1, 0));
    assert!(c.garbage_bytes >= 6, "{c:?}");
}

#[test]
fn flushes_stale_input() {
    let mut bus = bus_with([Some(status1(1, ErrorFlags::default(), &[5]))]);
    bus.transport_mut()
        .inject_input(&status1(1, ErrorFlags::default(), &[99]));
    let mut out = [0u8];
    bus.read(1, 43, &mut out).unwrap();
    assert_eq!(out, [5]);
}

#[test]
fn discards_half_duplex_echo() {
    let mut bus = bus_with([Some(status1(1, ErrorFlags::default(), &[0x20]))]);
    bus.transport_mut().set_echo(true);
    bus.transport_mut().set_max_read_len(2);
    bus.set_config(BusConfig {
        discard_echo: true,
        ..config()
    });
    let mut out = [0u8];
    bus.read(1, 43, &mut out).unwrap();
    assert_eq!(out, [0x20]);
    // A broadcast write waits for its own echo only.
    bus.write(BROADCAST_ID, 24, &[1]).unwrap();
    let c = bus.counters();
    assert_eq!((c.echo_discarded, c.echo_mismatch, c.retried), (2, 0, 0));
}

#[test]
fn echo_expected_but_absent_still_reads() {
    let mut bus = bus_with([Some(status1(1, ErrorFlags::default(), &[0x20]))]);
    bus.set_config(BusConfig {
        discard_echo: true,
        ..config()
    });
    let mut out = [0u8];
    bus.read(1, 43, &mut out).unwrap();
    assert_eq!(out, [0x20]);
    assert_eq!(bus.counters().echo_mismatch, 1);
}

#[test]
fn silent_motor_gives_named_error_within_deadline() {
    let mut bus = bus_with([]);
    let err = bus.read(7, 36, &mut [0u8; 6]).unwrap_err();
    // Each attempt waits out exactly one deadline.
    let attempts = config().retries + 1;
    assert_eq!(bus.transport().elapsed(), TIMEOUT * attempts);
    match &err {
        BusError::NoReply {
            id: 7,
            instruction: "READ",
            port,
            attempts: 3,
            last_problem: None,
        } if port == "mock0" => {}
        other => panic!("unexpected {other:?}"),
    }
    let text = err.to_string();
    assert!(
        text.contains("motor 7") && text.contains("READ") && text.contains("mock0"),
        "{text}"
    );
    let c = bus.counters();
    assert_eq!((c.sent, c.retried, c.timed_out, c.failed), (3, 2, 3, 1));
}

/// A port that trickles noise (a byte per read, each taking 3 ms) cannot stretch a
/// transaction: the deadline is overall, not per read.
#[test]
fn a_trickling_port_cannot_stretch_the_deadline() {
    let noise = || Some(vec![0x00; 500]);
    let mut bus = bus_with([noise(), noise(), noise()]);
    bus.transport_mut().set_max_read_len(1);
    bus.transport_mut().set_read_cost(Duration::from_millis(3));
    let err = bus.read(1, 36, &mut [0u8; 6]).unwrap_err();
    assert!(matches!(err, BusError::NoReply { id: 1, .. }), "{err}");
    // Each attempt ends at its deadline, give or take the read under way.
    let attempts = config().retries + 1;
    let elapsed = bus.transport().elapsed();
    assert!(elapsed >= TIMEOUT * attempts, "{elapsed:?}");
    assert!(
        elapsed <= (TIMEOUT + Duration::from_millis(3)) * attempts,
        "{elapsed:?}"
    );
}

#[test]
fn wrong_length_reply_is_retried() {
    let mut bus = bus_with([
        Some(status1(1, ErrorFlags::default(), &[1])),
        Some(status1(1, ErrorFlags::default(), &[1, 2])),
    ]);
    let mut out = [0u8; 2];
    bus.read(1, 36, &mut out).unwrap();
    assert_eq!(out, [1, 2]);
    assert_eq!(bus.counters().bad_length, 1);
}

#[test]
fn servo_error_is_surfaced_with_data() {
    let mut bus = bus_with([Some(status1(1, ErrorFlags::OVERLOAD, &[0x2C, 0x05]))]);
    let mut out = [0u8; 2];
    match bus.read(1, 40, &mut out) {
        Err(BusError::Servo {
            id: 1,
            instruction: "READ",
            error: ServoError::Protocol1(flags),
        }) => assert!(flags.contains(ErrorFlags::OVERLOAD)),
        other => panic!("unexpected {other:?}"),
    }
    assert_eq!(out, [0x2C, 0x05]);
    assert_eq!(bus.counters().servo_errors, 1);
}

#[test]
fn status_return_level_controls_waiting() {
    // Level 2: WRITE waits for its status.
    let mut bus = bus_with([Some(status1(1, ErrorFlags::default(), &[]))]);
    bus.write_register(1, ax12::TORQUE_ENABLE, 1).unwrap();
    assert_eq!(bus.counters().received, 1);
    // Level 1: WRITE does not wait, READ still does.
    let mut bus = bus_with([None]);
    bus.set_status_return_level(StatusReturnLevel::PingAndRead);
    bus.write(1, 24, &[1]).unwrap();
    assert_eq!(bus.transport().elapsed(), Duration::ZERO);
    assert_eq!(bus.counters().timed_out, 0);
    // Level 0: READ is impossible.
    bus.set_status_return_level(StatusReturnLevel::PingOnly);
    assert!(matches!(
        bus.read(1, 43, &mut [0]),
        Err(BusError::NoStatusReturn { id: 1, .. })
    ));
}

#[test]
fn broadcast_never_waits() {
    let mut bus = bus_with([]);
    bus.sync_write(30, 2, &[(1, &[0x00, 0x02]), (2, &[0xFF, 0x01])])
        .unwrap();
    bus.action(BROADCAST_ID).unwrap();
    bus.write(BROADCAST_ID, 3, &[1]).unwrap();
    assert_eq!(bus.transport().elapsed(), Duration::ZERO);
    assert_eq!(bus.counters().sent, 3);
    assert_eq!(
        bus.transport().written()[2],
        [0xFF, 0xFF, 0xFE, 0x04, 0x03, 0x03, 0x01, 0xF6]
    );
    assert!(matches!(
        bus.ping(BROADCAST_ID),
        Err(BusError::BroadcastNeedsReply { .. })
    ));
    assert!(matches!(
        bus.write_register(1, ax12::LED, 300),
        Err(BusError::ValueOutOfRange { .. })
    ));
}

#[test]
fn present_state_block() {
    let block = [0xCE, 0x01, 0x64, 0x04, 0x2C, 0x01];
    let mut bus = bus_with([Some(status1(2, ErrorFlags::default(), &block))]);
    let s = bus.read_present_state(2).unwrap();
    assert_eq!(s.position_ticks, 462);
    assert_eq!(s.speed.signed(), -100);
    assert_eq!(s.load.signed(), 300);
}

#[test]
fn protocol2_bus() {
    let mut mock = MockTransport::new("mock2");
    mock.push_reply(status2(1, &[0x06, 0x04, 0x26]));
    mock.push_silence();
    // Data containing the header pattern arrives stuffed.
    mock.push_reply(status2(1, &[0xFF, 0xFF, 0xFD, 0x01]));
    let mut corrupt = status2(1, &[]);
    let last = corrupt.len() - 1;
    corrupt[last] ^= 1;
    mock.push_reply(corrupt);
    mock.push_reply(status2(1, &[]));
    let mut bus: Bus<_, Protocol2> = Bus::with_protocol(mock, config());
    let info = bus.ping(1).unwrap();
    assert_eq!((info.model_number, info.firmware_version), (1030, 38));
    let mut out = [0u8; 4];
    bus.read(1, 132, &mut out).unwrap();
    assert_eq!(out, [0xFF, 0xFF, 0xFD, 0x01]);
    bus.write(1, 116, &512u32.to_le_bytes()).unwrap();
    let c = bus.counters();
    assert_eq!(
        (c.timed_out, c.bad_checksum, c.retried, c.received),
        (1, 1, 2, 3)
    );
    bus.sync_write(116, 4, &[(1, &[0; 4]), (2, &[1; 4])])
        .unwrap();
    assert_eq!(bus.counters().sent, 6);
    let err = bus.read(9, 0, &mut [0u8; 2]).unwrap_err();
    assert!(matches!(err, BusError::NoReply { id: 9, .. }), "{err}");
}

#[test]
fn protocol2_servo_error() {
    let mut buf = [0u8; 64];
    let n = protocol2::encode_status(
        &mut buf,
        1,
        StatusError::new(false, Some(protocol2::ErrorCode::Access)),
        &[],
    )
    .unwrap();
    let mut mock = MockTransport::new("mock2");
    mock.push_reply(buf[..n].to_vec());
    let mut bus: Bus<_, Protocol2> = Bus::with_protocol(mock, config());
    let err = bus.write(1, 0, &[1]).unwrap_err();
    assert!(err.to_string().contains("access error"), "{err}");
}

/// A minimal virtual AX-12 behind the responder: decodes instructions, keeps
/// a control table, answers READ/WRITE/PING. Exercises the instruction decoder.
#[test]
fn virtual_servo_round_trip() {
    let mut table = [0u8; 50];
    table[0] = ax12::MODEL_NUMBER as u8;
    let mut mock = MockTransport::new("virtual");
    mock.set_responder(Box::new(move |packet| {
        let d = protocol1::decode_instruction(packet);
        let p = d.result.ok()?;
        if p.id != 1 {
            return None;
        }
        let params: Vec<u8> = match p.instruction {
            protocol1::Instruction::Ping => vec![],
            protocol1::Instruction::Read { address, length } => {
                let a = usize::from(address);
                table.get(a..a + usize::from(length))?.to_vec()
            }
            protocol1::Instruction::Write { address, data } => {
                let a = usize::from(address);
                table.get_mut(a..a + data.len())?.copy_from_slice(data);
                vec![]
            }
            _ => return None,
        };
        Some(status1(1, ErrorFlags::default(), &params))
    }));
    let mut bus = Bus::with_config(mock, config());
    bus.ping(1).unwrap();
    assert_eq!(bus.read_model_number(1).unwrap(), ax12::MODEL_NUMBER);
    bus.write_register(1, ax12::GOAL_POSITION, 700).unwrap();
    assert_eq!(bus.read_register(1, ax12::GOAL_POSITION).unwrap(), 700);
    let err = bus.ping(3).unwrap_err();
    assert!(matches!(
        err,
        BusError::NoReply {
            id: 3,
            instruction: "PING",
            ..
        }
    ));
    assert!(matches!(
        DecodeError::WrongId {
            expected: 1,
            actual: 2
        },
        DecodeError::WrongId { .. }
    ));
}

proptest::proptest! {
    #![proptest_config(proptest::test_runner::Config { cases: 300, failure_persistence: None, ..Default::default() })]

    /// Whatever comes back (noise, fragments, valid packets), the bus neither
    /// panics nor overruns its deadlines.
    #[test]
    fn bus_survives_any_reply(
        replies in proptest::collection::vec(proptest::collection::vec(
            proptest::prop_oneof![proptest::strategy::Just(0xFFu8), proptest::strategy::Just(0xFD), proptest::num::u8::ANY], 0..80), 0..3),
        chunk in 1usize..16,
        echo: bool,
    ) {
        let mut mock = MockTransport::new("fuzz");
        for r in &replies {
            mock.push_reply(r.clone());
        }
        mock.set_max_read_len(chunk);
        mock.set_echo(echo);
        let cfg = BusConfig { reply_timeout: Duration::from_millis(1), retries: 1, discard_echo: echo, ..BusConfig::default() };
        let mut bus = Bus::with_config(mock, cfg);
        let _ = bus.read(1, 36, &mut [0u8; 6]);
        let mut bus2: Bus<_, Protocol2> = Bus::with_protocol(bus.into_transport(), cfg);
        let _ = bus2.read(1, 132, &mut [0u8; 4]);
        // Two reads of two attempts: never more than one deadline each.
        let bound = cfg.reply_timeout * 2 * (cfg.retries + 1);
        proptest::prop_assert!(bus2.transport().elapsed() <= bound);
    }
}
