//! Crafted files that declare more than they hold: the reader refuses them, naming the
//! record, without allocating what they declare. An allocator wrapper records the largest
//! single allocation each thread asks for, so each test checks its own reads.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::path::Path;

use deligrasp_log::Run;

struct Tracking;

thread_local! {
    static LARGEST: Cell<usize> = const { Cell::new(0) };
}

fn note(bytes: usize) {
    let _ = LARGEST.try_with(|c| c.set(c.get().max(bytes)));
}

// SAFETY: every call is passed on to the system allocator unchanged.
unsafe impl GlobalAlloc for Tracking {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note(layout.size());
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note(layout.size());
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note(new_size);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static ALLOCATOR: Tracking = Tracking;

const MIB: u64 = 1024 * 1024;

/// Reads `bytes` and returns the error and the largest allocation made while reading.
fn read_refused(bytes: &[u8]) -> (String, usize) {
    LARGEST.with(|c| c.set(0));
    let result = Run::from_bytes(bytes, Path::new("crafted.mcap"));
    let largest = LARGEST.with(Cell::get);
    match result {
        Ok(run) => panic!("read: {} samples, {:?}", run.samples.len(), run.warnings),
        Err(e) => (e.to_string(), largest),
    }
}

fn record(opcode: u8, body: &[u8]) -> Vec<u8> {
    let mut r = vec![opcode];
    r.extend_from_slice(&(body.len() as u64).to_le_bytes());
    r.extend_from_slice(body);
    r
}

fn string(s: &str) -> Vec<u8> {
    let mut r = (s.len() as u32).to_le_bytes().to_vec();
    r.extend_from_slice(s.as_bytes());
    r
}

/// The opening magic and a header.
fn start() -> Vec<u8> {
    let mut file = mcap::MAGIC.to_vec();
    file.extend(record(0x01, &[string(""), string("crafted")].concat()));
    file
}

/// A zstd chunk of `records`, declaring `declared_size` uncompressed bytes (and the CRC
/// of what it holds).
fn chunk(records: &[u8], declared_size: u64) -> Vec<u8> {
    let compressed = zstd::bulk::compress(records, 3).unwrap();
    let mut body = Vec::new();
    body.extend_from_slice(&0u64.to_le_bytes());
    body.extend_from_slice(&0u64.to_le_bytes());
    body.extend_from_slice(&declared_size.to_le_bytes());
    body.extend_from_slice(&crc32fast::hash(records).to_le_bytes());
    body.extend(string("zstd"));
    body.extend_from_slice(&(compressed.len() as u64).to_le_bytes());
    body.extend(compressed);
    record(0x06, &body)
}

/// Bytes zstd cannot shrink (a fixed pseudo-random sequence).
fn noise(n: usize) -> Vec<u8> {
    let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
    (0..n)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x as u8
        })
        .collect()
}

/// A schema and a channel, then a message whose length field says `declared_len`.
fn records_with_message_declaring(declared_len: u64, payload: &[u8]) -> Vec<u8> {
    let mut records = record(
        0x03,
        &[
            &1u16.to_le_bytes()[..],
            &string("deligrasp.Sample"),
            &string("jsonschema"),
            &0u32.to_le_bytes(),
        ]
        .concat(),
    );
    records.extend(record(
        0x04,
        &[
            &1u16.to_le_bytes()[..],
            &1u16.to_le_bytes(),
            &string("/gripper/sample"),
            &string("json"),
            &0u32.to_le_bytes(),
        ]
        .concat(),
    ));
    records.push(0x05);
    records.extend_from_slice(&declared_len.to_le_bytes());
    records.extend_from_slice(payload);
    records
}

#[test]
fn a_13_kb_file_whose_chunk_declares_a_400_mib_record_is_refused_naming_it() {
    let records = records_with_message_declaring(400 * MIB, &noise(12_500));
    let mut file = start();
    file.extend(chunk(&records, records.len() as u64));
    assert!((12_000..14_000).contains(&file.len()), "{}", file.len());
    let (e, largest) = read_refused(&file);
    assert!(e.contains("crafted.mcap") && e.contains("chunk 1"), "{e}");
    assert!(e.contains("record 3") && e.contains("400 MiB"), "{e}");
    assert!(largest < MIB as usize, "allocated {largest} bytes at once");
}

#[test]
fn a_chunk_declaring_511_mib_is_refused_naming_the_chunk_and_the_cap() {
    let records = records_with_message_declaring(16, &[b'{'; 16]);
    let mut file = start();
    file.extend(chunk(&records, 511 * MIB));
    let (e, largest) = read_refused(&file);
    assert!(e.contains("chunk 1 at byte 32"), "{e}");
    assert!(e.contains("511 MiB") && e.contains("64 MiB"), "{e}");
    assert!(largest < MIB as usize, "allocated {largest} bytes at once");
}

#[test]
fn chunks_beyond_the_decompression_budget_of_a_small_file_are_refused() {
    // 40 MiB is under the cap per chunk, but far more than a 13 kB file decompresses to.
    let records = records_with_message_declaring(16, &[b'{'; 16]);
    let mut file = start();
    file.extend(chunk(&records, 40 * MIB));
    file.extend(noise(12_000));
    let (e, largest) = read_refused(&file);
    assert!(e.contains("chunk 1") && e.contains("budget"), "{e}");
    assert!(largest < MIB as usize, "allocated {largest} bytes at once");
}

#[test]
fn a_chunk_that_decompresses_to_more_than_it_declares_is_refused() {
    // A zstd bomb: 40 MiB of zeros in a few kB, declared as 1 kB.
    let zeros = vec![0u8; 40 * MIB as usize];
    let records = records_with_message_declaring(zeros.len() as u64, &zeros);
    let mut file = start();
    let mut bomb = chunk(&records, 1024);
    drop(zeros);
    file.append(&mut bomb);
    assert!(file.len() < 64 * 1024, "{}", file.len());
    let (e, largest) = read_refused(&file);
    assert!(e.contains("chunk 1") && e.contains("1 KiB"), "{e}");
    assert!(largest < MIB as usize, "allocated {largest} bytes at once");
}

#[test]
fn strings_declaring_4_gib_are_refused_without_reserving_them() {
    // A metadata record whose name says it is 4 GiB long.
    let mut body = u32::MAX.to_le_bytes().to_vec();
    body.extend(noise(64));
    let mut file = start();
    file.extend(record(0x0C, &body));
    file.extend(record(0x0F, &0u32.to_le_bytes()));
    let (e, largest) = read_refused(&file);
    assert!(e.contains("metadata") && e.contains("at byte 32"), "{e}");
    assert!(largest < MIB as usize, "allocated {largest} bytes at once");
}

#[test]
fn a_record_longer_than_the_rest_of_a_finished_file_is_corrupt_not_truncated() {
    // A finished file (it ends in the magic) whose second record runs past its end.
    let mut file = start();
    let mut body = string("deligrasp.run");
    body.extend_from_slice(&0u32.to_le_bytes());
    let mut metadata = record(0x0C, &body);
    metadata[1..9].copy_from_slice(&(300 * MIB).to_le_bytes());
    file.extend(metadata);
    file.extend(record(0x0F, &0u32.to_le_bytes()));
    file.extend(record(0x02, &[0u8; 20]));
    file.extend_from_slice(mcap::MAGIC);
    let (e, largest) = read_refused(&file);
    assert!(e.contains("at byte 32") && e.contains("300 MiB"), "{e}");
    assert!(largest < MIB as usize, "allocated {largest} bytes at once");
}

#[test]
fn a_log_file_over_1_gib_is_refused_before_it_is_read() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("huge.mcap");
    // Sparse: it takes no disk, and reading it would give 1 GiB of zeros.
    let file = std::fs::File::create(&path).unwrap();
    file.set_len(1024 * MIB + 1).unwrap();
    LARGEST.with(|c| c.set(0));
    let e = Run::read_file(&path).unwrap_err().to_string();
    let largest = LARGEST.with(Cell::get);
    assert!(e.contains("huge.mcap") && e.contains("1 GiB"), "{e}");
    assert!(largest < MIB as usize, "allocated {largest} bytes at once");
}

#[test]
fn a_device_that_is_no_log_is_refused_after_its_first_bytes() {
    LARGEST.with(|c| c.set(0));
    let e = Run::read_file(Path::new("/dev/zero"))
        .unwrap_err()
        .to_string();
    let largest = LARGEST.with(Cell::get);
    assert!(
        e.contains("/dev/zero") && e.contains("not an MCAP file"),
        "{e}"
    );
    assert!(largest < MIB as usize, "allocated {largest} bytes at once");
}
