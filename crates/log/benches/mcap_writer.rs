//! The recorder's MCAP writer (`deligrasp_log::writer`) and the mcap crate's (0.26, the
//! peer it replaced), side by side in one process on the same messages: what does a
//! message cost each to write?
//!
//! `cargo bench -p deligrasp-log --bench mcap_writer`; the interleaved ratio is printed
//! at the end. Both write into memory with the recorder's settings (zstd level 1,
//! 512 KiB chunks, no seeking), so the disk is not part of the figure.

use std::collections::BTreeMap;
use std::io::Cursor;
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use deligrasp_core::controller::Phase;
use deligrasp_log::messages::SampleMessage;
use deligrasp_log::writer::{McapWriter, MessageHeader, WriterOptions};

mod common;
use common::state;

const MESSAGES: u64 = 50_000;
/// Interleaved rounds for the ratio.
const ROUNDS: u32 = 20;
const CHUNK_BYTES: u64 = 512 * 1024;
const ZSTD_LEVEL: u32 = 1;

/// The JSON payloads of `MESSAGES` hold-phase samples, as the recorder encodes them.
fn payloads() -> Vec<Vec<u8>> {
    (0..MESSAGES)
        .map(|i| {
            deligrasp_log::json::to_vec(&SampleMessage::new(Phase::Hold, &state(i)))
                .expect("a sample encodes")
        })
        .collect()
}

/// Writes every payload on one channel with the mcap crate and finishes the file;
/// returns its size.
fn write_mcap_crate(payloads: &[Vec<u8>]) -> usize {
    let mut writer = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .compression_level(ZSTD_LEVEL)
        .chunk_size(Some(CHUNK_BYTES))
        .disable_seeking(true)
        .create(Cursor::new(Vec::new()))
        .expect("writer");
    let schema = writer
        .add_schema("deligrasp.Sample", "jsonschema", b"{}")
        .expect("schema");
    let channel = writer
        .add_channel(schema, "/gripper/sample", "json", &BTreeMap::new())
        .expect("channel");
    for (i, data) in payloads.iter().enumerate() {
        let time = i as u64 * 1_000_000;
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: i as u32,
            log_time: time,
            publish_time: time,
        };
        writer
            .write_to_known_channel(&header, data)
            .expect("message");
    }
    writer.finish().expect("finish");
    writer.into_inner().into_inner().len()
}

/// The same with the recorder's writer.
fn write_ours(payloads: &[Vec<u8>]) -> usize {
    let options = WriterOptions {
        chunk_size_bytes: CHUNK_BYTES as usize,
        compression_level: ZSTD_LEVEL as i32,
        ..WriterOptions::default()
    };
    let mut writer = McapWriter::new(Vec::new(), options).expect("writer");
    let schema = writer
        .add_schema("deligrasp.Sample", "jsonschema", b"{}")
        .expect("schema");
    let channel = writer
        .add_channel(schema, "/gripper/sample", "json")
        .expect("channel");
    for (i, data) in payloads.iter().enumerate() {
        let header = MessageHeader {
            channel_id: channel,
            sequence: i as u32,
            log_time_ns: i as u64 * 1_000_000,
        };
        let written = writer.message(&header, |out| {
            out.extend_from_slice(data);
            true
        });
        assert!(written.expect("message"));
    }
    writer.finish().expect("finish");
    writer.into_inner().len()
}

fn writers(c: &mut Criterion) {
    let payloads = payloads();
    let mut group = c.benchmark_group("mcap_writer");
    group.throughput(Throughput::Elements(MESSAGES));
    group.sample_size(10);
    group.bench_function("mcap_crate_0_26", |b| {
        b.iter(|| write_mcap_crate(&payloads))
    });
    group.bench_function("ours", |b| b.iter(|| write_ours(&payloads)));
    group.finish();

    // Interleaved, so both writers meet the same machine load (one round when the test
    // suite only checks that the bench runs).
    let rounds = common::rounds(ROUNDS);
    let (mut old, mut new) = (Duration::ZERO, Duration::ZERO);
    let (mut old_bytes, mut new_bytes) = (0, 0);
    for _ in 0..rounds {
        let t = Instant::now();
        old_bytes = write_mcap_crate(&payloads);
        old += t.elapsed();
        let t = Instant::now();
        new_bytes = write_ours(&payloads);
        new += t.elapsed();
    }
    let rate = |d: Duration| MESSAGES as f64 * f64::from(rounds) / d.as_secs_f64() / 1e3;
    println!(
        "MCAP writers, interleaved over {rounds} rounds: the mcap crate {:.0} k msg/s \
         ({old_bytes} bytes), ours {:.0} k msg/s ({new_bytes} bytes): ours takes {:.2}x the \
         time of the mcap crate's",
        rate(old),
        rate(new),
        new.as_secs_f64() / old.as_secs_f64()
    );
}

criterion_group!(benches, writers);
criterion_main!(benches);
