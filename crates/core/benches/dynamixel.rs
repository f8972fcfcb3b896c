//! Benchmarks of the Dynamixel path: encode + decode per packet, and one full MAGPIE
//! control cycle (one SYNC_WRITE + two block READs) through the real driver and bus
//! against a transport that answers at once, next to what the same cycle costs on the
//! wire at 1 Mbps with Return Delay 0. Run with `cargo bench -p deligrasp-core --bench dynamixel`.

use std::io;
use std::time::Duration;

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use deligrasp_core::dynamixel::{protocol1, protocol2, Transport};
use deligrasp_core::magpie::{Calibration, Magpie, WallClock};
use deligrasp_core::sim::timing::{
    READ_BLOCK_RX_BYTES, READ_BLOCK_TX_BYTES, SYNC_WRITE_GOAL_TX_BYTES,
};
use deligrasp_core::sim::BusTiming;
use deligrasp_core::{Gripper, GripperCommand, GripperLimits};

/// The control table it answers from: model 12, status return level 2, and a present
/// state of position 512, speed 0, load 64.
const TABLE: [u8; 50] = {
    let mut t = [0u8; 50];
    t[0] = 12;
    t[16] = 2;
    t[36] = 0x00;
    t[37] = 0x02;
    t[40] = 64;
    t
};

/// Answers every instruction at once with a valid status, without allocating: PINGs and
/// writes with an empty status, READs with that many bytes (model number 12 at address 0,
/// a plausible present state elsewhere).
struct Instant {
    reply: [u8; 64],
    reply_len: usize,
    read_pos: usize,
}

impl Transport for Instant {
    fn write_all(&mut self, data: &[u8]) -> io::Result<()> {
        let decoded = protocol1::decode_instruction(data);
        let Ok(packet) = decoded.result else {
            return Ok(());
        };
        let (params, len): (&[u8], usize) = match packet.instruction {
            protocol1::Instruction::Read { address, length } => {
                let start = usize::from(address);
                (
                    &TABLE[start..start + usize::from(length)],
                    usize::from(length),
                )
            }
            protocol1::Instruction::SyncWrite { .. } => return Ok(()),
            _ => (&[], 0),
        };
        self.reply_len = protocol1::encode_status(
            &mut self.reply,
            packet.id,
            Default::default(),
            &params[..len],
        )
        .unwrap_or(0);
        self.read_pos = 0;
        Ok(())
    }

    fn read(&mut self, buf: &mut [u8], _timeout: Duration) -> io::Result<usize> {
        let rest = &self.reply[self.read_pos..self.reply_len];
        let n = rest.len().min(buf.len());
        buf[..n].copy_from_slice(&rest[..n]);
        self.read_pos += n;
        Ok(n)
    }

    fn clear_input(&mut self) -> io::Result<()> {
        self.read_pos = self.reply_len;
        Ok(())
    }

    fn name(&self) -> String {
        "instant".into()
    }
}

fn codec(c: &mut Criterion) {
    let mut group = c.benchmark_group("codec");
    let mut buf = [0u8; 64];
    group.bench_function("protocol1 read block: encode + decode", |b| {
        b.iter(|| {
            let n = protocol1::read(&mut buf, black_box(1), 36, 6).unwrap();
            black_box(protocol1::decode_instruction(&buf[..n]).consumed)
        })
    });
    let status = {
        let mut s = [0u8; 16];
        let n =
            protocol1::encode_status(&mut s, 1, Default::default(), &[0, 2, 0, 0, 64, 0]).unwrap();
        s[..n].to_vec()
    };
    group.bench_function("protocol1 status (6 data bytes): decode", |b| {
        b.iter(|| black_box(protocol1::decode_status(black_box(&status)).consumed))
    });
    let entries: [(u8, &[u8]); 2] = [(1, &[0, 2, 100, 0, 200, 0]), (2, &[0, 2, 100, 0, 200, 0])];
    group.bench_function("protocol1 sync write (2 motors x 6 bytes): encode", |b| {
        b.iter(|| black_box(protocol1::sync_write(&mut buf, 30, 6, black_box(&entries)).unwrap()))
    });
    group.bench_function("protocol2 read (stuffing + CRC): encode + decode", |b| {
        b.iter(|| {
            let n = protocol2::read(&mut buf, black_box(1), 132, 4).unwrap();
            let mut copy = [0u8; 64];
            copy[..n].copy_from_slice(&buf[..n]);
            black_box(protocol2::decode_instruction(&mut copy[..n]).consumed)
        })
    });
    group.finish();
}

fn control_cycle(c: &mut Criterion) {
    let transport = Instant {
        reply: [0; 64],
        reply_len: 0,
        read_pos: 0,
    };
    let mut magpie = Magpie::connect(
        transport,
        Calibration::default(),
        GripperLimits::magpie(),
        WallClock::new(),
    )
    .expect("the instant transport answers the start-up");
    let command = GripperCommand {
        aperture_mm: 40.0,
        force_limit_n: 2.0,
    };
    let bus = BusTiming {
        baud: 1_000_000,
        return_delay_us: 0.0,
        usb_latency_ms: 0.0,
    };
    let wire_s = bus.transaction_s(SYNC_WRITE_GOAL_TX_BYTES, 0)
        + 2.0 * bus.transaction_s(READ_BLOCK_TX_BYTES, READ_BLOCK_RX_BYTES);
    println!(
        "bus time of one control cycle at 1 Mbps, Return Delay 0: {:.1} us",
        wire_s * 1e6
    );
    c.bench_function(
        "magpie control cycle (1 sync write + 2 reads), software only",
        |b| {
            b.iter(|| {
                magpie.command(black_box(command)).unwrap();
                black_box(magpie.read_state().unwrap())
            })
        },
    );
}

criterion_group!(benches, codec, control_cycle);
criterion_main!(benches);
