//! Every CRC a log has is checked and a mismatch names the record; what no CRC covers is
//! checked by structure; a file cut short is read up to its last complete chunk.

use std::path::Path;

use deligrasp_core::controller::Phase;
use deligrasp_core::GripperState;
use deligrasp_log::{CrcStatus, RecorderOptions, Run};

/// A finished log with `samples` samples, a chunk finished after every 10, and a prompt
/// attachment.
fn log_bytes(samples: usize) -> Vec<u8> {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    let recorder = RecorderOptions::new().create(&path).unwrap();
    recorder.attach_prompt("How heavy is a raspberry?");
    for i in 0..samples {
        let state = GripperState {
            t_s: i as f64 * 0.01,
            aperture_mm: 30.0 - i as f64 * 0.1,
            finger_force_n: [0.0, 0.0],
            contact_force_n: 0.0,
            force_limit_n: 0.2,
            moving: true,
        };
        recorder.sample(Phase::Close, &state);
        if i % 10 == 9 {
            recorder.flush();
        }
    }
    recorder.finish().unwrap();
    std::fs::read(&path).unwrap()
}

/// Top-level records: (opcode, offset, whole length), up to and with the footer.
fn records(bytes: &[u8]) -> Vec<(u8, usize, usize)> {
    let mut out = Vec::new();
    let mut at = 8;
    while at + 9 <= bytes.len() {
        let len = u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
        out.push((bytes[at], at, 9 + len));
        if bytes[at] == 0x02 {
            break;
        }
        at += 9 + len;
    }
    out
}

fn first(bytes: &[u8], opcode: u8) -> (usize, usize) {
    records(bytes)
        .into_iter()
        .find(|r| r.0 == opcode)
        .map(|r| (r.1, r.2))
        .unwrap()
}

fn read(bytes: &[u8]) -> Result<Run, String> {
    Run::from_bytes(bytes, Path::new("log.mcap")).map_err(|e| e.to_string())
}

fn flipped(bytes: &[u8], at: usize) -> Vec<u8> {
    let mut b = bytes.to_vec();
    b[at] ^= 0x10;
    b
}

#[test]
fn a_finished_log_reports_every_crc_it_checked() {
    let run = read(&log_bytes(35)).unwrap();
    let i = &run.integrity;
    assert!(i.finished && !run.truncated);
    assert_eq!(i.data_section_crc, CrcStatus::Matched);
    assert_eq!(i.summary_crc, CrcStatus::Matched);
    assert_eq!((i.chunks_checked, i.attachments_checked), (4, 1));
    assert_eq!(
        i.summary(),
        "CRCs match: data section, summary, 4 chunks, 1 attachment"
    );
    assert_eq!(run.samples.len(), 35);
}

#[test]
fn a_changed_metadata_byte_fails_the_data_section_crc() {
    let bytes = log_bytes(5);
    let (at, len) = first(&bytes, 0x0C);
    let e = read(&flipped(&bytes, at + len - 1)).unwrap_err();
    let (data_end, _) = first(&bytes, 0x0F);
    assert!(
        e.contains(&format!(
            "log.mcap: corrupt MCAP log: data section CRC mismatch (DataEnd at byte {data_end})"
        )),
        "{e}"
    );
}

#[test]
fn a_changed_attachment_is_refused_naming_it() {
    let bytes = log_bytes(5);
    let (at, len) = first(&bytes, 0x09);
    let e = read(&flipped(&bytes, at + len - 10)).unwrap_err();
    assert!(
        e.contains(&format!(
            "attachment 1 at byte {at}: \"prompt.txt\": CRC mismatch"
        )),
        "{e}"
    );
}

#[test]
fn a_changed_summary_is_refused_naming_the_footer() {
    let bytes = log_bytes(5);
    let (data_end, _) = first(&bytes, 0x0F);
    let (footer, _) = first(&bytes, 0x02);
    let e = read(&flipped(&bytes, data_end + 30)).unwrap_err();
    assert!(
        e.contains(&format!(
            "the footer at byte {footer}: summary CRC mismatch"
        )),
        "{e}"
    );
}

#[test]
fn a_changed_chunk_is_refused_naming_it() {
    // Uncompressed chunks, so a changed byte reaches the chunk's CRC.
    let mut writer = mcap::WriteOptions::new()
        .compression(None)
        .create(std::io::Cursor::new(Vec::new()))
        .unwrap();
    let channel = writer
        .add_channel(0, "/t", "json", &Default::default())
        .unwrap();
    for sequence in 0..3 {
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence,
            log_time: 0,
            publish_time: 0,
        };
        writer.write_to_known_channel(&header, b"{}").unwrap();
        writer.flush().unwrap();
    }
    writer.finish().unwrap();
    let bytes = writer.into_inner().into_inner();
    let chunks: Vec<_> = records(&bytes)
        .into_iter()
        .filter(|r| r.0 == 0x06)
        .collect();
    let (_, at, len) = chunks[1];
    let e = read(&flipped(&bytes, at + len - 3)).unwrap_err();
    assert!(
        e.contains(&format!("chunk 2 at byte {at}: uncompressed CRC mismatch")),
        "{e}"
    );
}

#[test]
fn zero_crcs_are_reported_as_not_computed() {
    let mut writer = mcap::WriteOptions::new()
        .calculate_chunk_crcs(false)
        .calculate_data_section_crc(false)
        .calculate_summary_section_crc(false)
        .calculate_attachment_crcs(false)
        .create(std::io::Cursor::new(Vec::new()))
        .unwrap();
    writer
        .attach(&mcap::Attachment {
            log_time: 0,
            create_time: 0,
            name: "a.txt".into(),
            media_type: "text/plain".into(),
            data: std::borrow::Cow::Borrowed(b"a"),
        })
        .unwrap();
    let channel = writer
        .add_channel(0, "/t", "json", &Default::default())
        .unwrap();
    let header = mcap::records::MessageHeader {
        channel_id: channel,
        sequence: 0,
        log_time: 0,
        publish_time: 0,
    };
    writer.write_to_known_channel(&header, b"{}").unwrap();
    writer.finish().unwrap();
    let run = read(&writer.into_inner().into_inner()).unwrap();
    let i = &run.integrity;
    assert_eq!(i.data_section_crc, CrcStatus::NotComputed);
    assert_eq!(i.summary_crc, CrcStatus::NotComputed);
    assert_eq!((i.chunks_without_crc, i.attachments_without_crc), (1, 1));
    assert_eq!(
        i.summary(),
        "CRCs match: 0 chunks, 0 attachments; not computed (CRC 0): data section, summary, \
         1 chunk, 1 attachment"
    );
}

#[test]
fn what_no_crc_covers_is_checked_by_structure() {
    let bytes = log_bytes(5);
    let (data_end, _) = first(&bytes, 0x0F);
    let n = bytes.len();
    // The closing magic.
    let e = read(&flipped(&bytes, n - 3)).unwrap_err();
    assert!(e.contains("not the closing MCAP magic"), "{e}");
    // The DataEnd record's opcode: no DataEnd before the footer.
    let e = read(&flipped(&bytes, data_end)).unwrap_err();
    assert!(e.contains("before any DataEnd record"), "{e}");
    // Its length: the records after it no longer line up with the footer.
    let e = read(&flipped(&bytes, data_end + 1)).unwrap_err();
    assert!(e.contains("log.mcap: corrupt MCAP log"), "{e}");
    // Its CRC.
    let e = read(&flipped(&bytes, data_end + 9)).unwrap_err();
    assert!(e.contains("data section CRC mismatch"), "{e}");
    // The footer's CRC.
    let e = read(&flipped(&bytes, n - 10)).unwrap_err();
    assert!(e.contains("summary CRC mismatch"), "{e}");
    // Bytes after the closing magic.
    let mut longer = bytes.clone();
    longer.push(0);
    let e = read(&longer).unwrap_err();
    assert!(e.contains("not the closing MCAP magic"), "{e}");
}

#[test]
fn a_file_cut_short_is_read_up_to_its_last_complete_chunk() {
    let bytes = log_bytes(35);
    let chunks: Vec<_> = records(&bytes)
        .into_iter()
        .filter(|r| r.0 == 0x06)
        .collect();
    let (_, third, len) = chunks[2];
    // Mid-chunk (a kill), on a record boundary, and followed by blocks never written.
    let mut zeros = bytes[..third].to_vec();
    zeros.resize(third + 4096, 0);
    for (cut, at) in [
        (bytes[..third + len / 2].to_vec(), third),
        (bytes[..third].to_vec(), third),
        (zeros, third),
    ] {
        let run = read(&cut).unwrap();
        assert!(run.truncated && !run.integrity.finished);
        assert_eq!(run.integrity.cut_at_byte, Some(at as u64));
        assert_eq!(run.integrity.data_section_crc, CrcStatus::Absent);
        assert_eq!(run.samples.len(), 20);
        assert!(run.interrupted());
        assert!(run.warnings[0].contains("truncated"), "{:?}", run.warnings);
    }
    // A zero opcode followed by anything else is no unwritten block: corruption.
    let mut garbage = bytes[..third].to_vec();
    garbage.extend([0, 1, 2, 3, 4, 5, 6, 7, 8, 9]);
    let e = read(&garbage).unwrap_err();
    assert!(e.contains(&format!("byte {third} holds opcode 0")), "{e}");
    // Cut inside the summary, or inside the closing magic: the data section is checked.
    let (data_end, _) = first(&bytes, 0x0F);
    for cut in [data_end + 30, bytes.len() - 3] {
        let run = read(&bytes[..cut]).unwrap();
        assert!(run.truncated, "{cut}");
        assert_eq!(run.integrity.data_section_crc, CrcStatus::Matched);
        assert_eq!(run.samples.len(), 35);
    }
}
