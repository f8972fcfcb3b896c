//! Run logs end to end: every grasp writes an MCAP file that replay summarises, plots and
//! verifies; tampered, truncated and corrupt files are reported, never a panic; a killed
//! run keeps its data.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::Duration;

use deligrasp_log::messages::SampleMessage;
use deligrasp_log::Run;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_deligrasp"))
}

fn record(dir: &Path, args: &[&str]) -> PathBuf {
    let path = dir.join("run.mcap");
    // A run log never overwrites a file; each recording here replaces the last.
    let _ = std::fs::remove_file(&path);
    let out = bin()
        .arg("grasp")
        .args(args)
        .arg("--log")
        .arg(&path)
        .output()
        .unwrap();
    assert!(
        matches!(out.status.code(), Some(0 | 2)),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains(&format!("log     {}", path.display())),
        "{stdout}"
    );
    path
}

fn replay(args: &[&str], file: &Path) -> Output {
    bin().arg("replay").arg(file).args(args).output().unwrap()
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

#[test]
fn every_run_writes_a_log_into_the_log_dir() {
    let dir = tempfile::tempdir().unwrap();
    let out = bin()
        .args(["grasp", "raspberry", "--json", "--log-dir"])
        .arg(dir.path())
        .output()
        .unwrap();
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let path = PathBuf::from(doc["log_path"].as_str().unwrap());
    assert!(path.starts_with(dir.path()));
    let name = path.file_name().unwrap().to_str().unwrap();
    assert!(name.ends_with("Z_raspberry.mcap"), "{name}");
    let run = Run::read_file(&path).unwrap();
    assert!(!run.truncated);
    assert_eq!(run.metadata.unwrap().seed, Some(0));
    assert!(run.plan.is_some() && run.outcome.is_some());
    let out = bin()
        .args(["grasp", "raspberry", "--no-log", "--json"])
        .output()
        .unwrap();
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(doc["log_path"].is_null());
}

#[test]
fn replay_summarises_plots_and_verifies() {
    let dir = tempfile::tempdir().unwrap();
    for args in [
        &["raspberry"][..],
        &["avocado", "--verb", "check ripeness", "--seed", "3"],
        &["raspberry", "--strategy", "in_motion_0_5n"],
        &["cup of water", "--strategy", "dg_direct"],
    ] {
        let path = record(dir.path(), args);
        let svg = dir.path().join("plot.svg");
        let png = dir.path().join("plot.png");
        let out = replay(&["--verify", "--plot", svg.to_str().unwrap()], &path);
        let t = text(&out);
        assert_eq!(out.status.code(), Some(0), "{args:?}: {t}");
        assert!(t.contains("verify  recorded samples: same"), "{t}");
        assert!(t.contains("verify  re-simulation: same"), "{t}");
        assert!(t.contains("outcome "), "{t}");
        assert!(std::fs::read_to_string(&svg).unwrap().contains("<svg"));
        let out = replay(&["--json", "--plot", png.to_str().unwrap()], &path);
        let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert!(
            doc["measured_k_n_per_m"].is_number() || doc["plan"]["params"]["feasible"] == false
        );
        assert!(std::fs::read(&png).unwrap().starts_with(b"\x89PNG"));
    }
}

/// Copies `from` to `to` with the MCAP writer, adding 1 N to the `n`th sample taken
/// while closing (every one for `usize::MAX`).
fn tamper(from: &Path, to: &Path, n: usize) {
    let bytes = std::fs::read(from).unwrap();
    let mut writer = mcap::WriteOptions::new()
        .create(std::io::BufWriter::new(std::fs::File::create(to).unwrap()))
        .unwrap();
    let mut seen = 0;
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let mut message = message.unwrap();
        if message.channel.topic == deligrasp_log::messages::topics::SAMPLE {
            let mut s: SampleMessage = deligrasp_log::json::from_slice(&message.data).unwrap();
            if s.phase == deligrasp_core::controller::Phase::Close {
                if n == usize::MAX || seen == n {
                    s.contact_force_n += 1.0;
                    message.data = deligrasp_log::json::to_vec(&s).unwrap().into();
                }
                seen += 1;
            }
        }
        writer.write(&message).unwrap();
    }
    for index in mcap::read::LinearReader::new(&bytes).unwrap() {
        if let Ok(mcap::records::Record::Metadata(m)) = index {
            writer.write_metadata(&m).unwrap();
        }
    }
    writer.finish().unwrap();
}

/// Copies `from` to `to` with the run metadata's recorded config passed through `edit`.
fn tamper_config(from: &Path, to: &Path, edit: impl Fn(&mut serde_json::Value)) {
    tamper_metadata(from, to, "config", edit);
}

/// Copies `from` to `to` with the run metadata's JSON entry `key` passed through `edit`.
fn tamper_metadata(from: &Path, to: &Path, key: &str, edit: impl Fn(&mut serde_json::Value)) {
    let bytes = std::fs::read(from).unwrap();
    let mut writer = mcap::WriteOptions::new()
        .create(std::io::BufWriter::new(std::fs::File::create(to).unwrap()))
        .unwrap();
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        writer.write(&message.unwrap()).unwrap();
    }
    for index in mcap::read::LinearReader::new(&bytes).unwrap() {
        if let Ok(mcap::records::Record::Metadata(mut m)) = index {
            if m.name == deligrasp_log::messages::RUN_METADATA {
                let mut value: serde_json::Value = serde_json::from_str(&m.metadata[key]).unwrap();
                edit(&mut value);
                m.metadata.insert(key.into(), value.to_string());
            }
            writer.write_metadata(&m).unwrap();
        }
    }
    writer.finish().unwrap();
}

#[test]
fn verify_refuses_a_recorded_config_no_config_file_could_give() {
    let dir = tempfile::tempdir().unwrap();
    let path = record(dir.path(), &["raspberry"]);
    let copy = dir.path().join("edited.mcap");
    // A zero tick rate would stop the simulated clock: the re-simulation would never end.
    tamper_config(&path, &copy, |c| c["sim"]["tick_hz"] = 0.0.into());
    let out = replay(&["--verify"], &copy);
    let t = text(&out);
    assert_eq!(out.status.code(), Some(1), "{t}");
    assert!(t.contains("edited.mcap") && t.contains("tick_hz"), "{t}");
}

#[test]
fn verify_never_asks_the_llm_the_recorded_config_names() {
    // A run planned from an LLM answer: here the request has no estimates and the config
    // names an LLM on a loopback port that counts every connection. Re-planning must not
    // reach it, with or without that answer in this machine's cache.
    let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let url = format!("http://{}/v1", listener.local_addr().unwrap());
    listener.set_nonblocking(true).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = record(
        dir.path(),
        &[
            "foam block",
            "--mass-g",
            "30",
            "--mu",
            "0.5",
            "--k",
            "300",
            "--width-mm",
            "40",
        ],
    );
    let planner_config = dir.path().join("planner.mcap");
    tamper_config(&path, &planner_config, |c| {
        c["planner"]["base_url"] = url.clone().into();
        c["planner"]["model"] = "mock-model".into();
        c["planner"]["max_retries"] = 0.into();
        c["planner"]["timeout_s"] = 2.0.into();
    });
    let copy = dir.path().join("from_the_llm.mcap");
    tamper_metadata(&planner_config, &copy, "request", |r| {
        for k in ["mass_g", "friction_coefficient", "k_n_per_m"] {
            r[k] = serde_json::Value::Null;
        }
    });
    let cache_home = dir.path().join("cache");
    let verify = || {
        let out = bin()
            .arg("replay")
            .arg(&copy)
            .arg("--verify")
            .env("XDG_CACHE_HOME", &cache_home)
            .env("HOME", dir.path())
            .env("OPENAI_API_KEY", "sk-test-not-a-key")
            .output()
            .unwrap();
        assert!(
            matches!(listener.accept(), Err(e) if e.kind() == std::io::ErrorKind::WouldBlock),
            "replay --verify connected to the recorded LLM endpoint"
        );
        out
    };
    // Not cached here: the plan cannot be checked, the recorded one is re-simulated.
    let out = verify();
    let t = text(&out);
    assert_eq!(out.status.code(), Some(0), "{t}");
    assert!(t.contains("verify  re-simulation: same"), "{t}");
    // Cached here under the recorded model, with another mass than the run was planned
    // with: the plan is checked against that answer, and differs.
    let answer = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/crates/planner/tests/fixtures/code_fence.txt"
    ))
    .unwrap();
    let parsed =
        deligrasp_planner::parse_descriptor(&answer, &deligrasp_planner::ApertureRange::default())
            .unwrap();
    let mut cache = deligrasp_planner::PropertyCache::open(
        &cache_home.join("deligrasp/properties.json"),
        vec![],
    )
    .unwrap();
    let key = deligrasp_planner::CacheKey::new(
        "foam block",
        "pick",
        deligrasp_planner::Variant::Dg,
        "mock-model",
    );
    cache.insert(key, deligrasp_planner::LlmPlan::Descriptor(parsed));
    cache.save().unwrap();
    let out = verify();
    let t = text(&out);
    assert_eq!(out.status.code(), Some(1), "{t}");
    assert!(
        t.contains("DIFFERENT: plan (recorded vs re-planned)"),
        "{t}"
    );
}

#[test]
fn verify_fails_on_a_tampered_run() {
    let dir = tempfile::tempdir().unwrap();
    let path = record(dir.path(), &["raspberry"]);
    let copy = dir.path().join("tampered.mcap");
    // A force that high while closing ends the closing early.
    tamper(&path, &copy, usize::MAX);
    let out = replay(&["--verify"], &copy);
    let t = text(&out);
    assert_eq!(out.status.code(), Some(1), "{t}");
    assert!(
        t.contains("verify  recorded samples: DIFFERENT: command"),
        "{t}"
    );
    assert!(t.contains("verify  re-simulation: DIFFERENT"), "{t}");
}

/// A real log with one byte of a zstd chunk flipped (found by the test below on a CI
/// machine): the decoder stops making progress inside the chunk, and mcap 0.24 looped on
/// it forever. It must be an error naming the file.
#[test]
fn a_chunk_the_decoder_stalls_on_is_an_error_not_a_hang() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/zstd_stall.mcap");
    let e = Run::read_file(&path).unwrap_err().to_string();
    assert!(
        e.contains("zstd_stall.mcap") && e.contains("decompress"),
        "{e}"
    );
    let out = replay(&["--verify"], &path);
    assert_eq!(out.status.code(), Some(1), "{}", text(&out));
    assert!(text(&out).contains("zstd_stall.mcap"), "{}", text(&out));
}

#[test]
fn truncated_and_corrupt_files_are_reported() {
    let dir = tempfile::tempdir().unwrap();
    let path = record(dir.path(), &["raspberry", "--hold-s", "3"]);
    let bytes = std::fs::read(&path).unwrap();
    let cut = dir.path().join("cut.mcap");
    for len in [
        0,
        5,
        8,
        40,
        bytes.len() / 3,
        bytes.len() / 2,
        bytes.len() - 1,
    ] {
        std::fs::write(&cut, &bytes[..len]).unwrap();
        let out = replay(&[], &cut);
        let t = text(&out);
        assert!(out.status.code().is_some(), "signal at {len}: {t}");
        assert!(!t.contains("panicked"), "{len}: {t}");
        if len < 8 {
            assert_eq!(out.status.code(), Some(1));
            assert!(t.contains("cut.mcap"), "{t}");
        } else {
            assert_eq!(out.status.code(), Some(0), "{len}: {t}");
            assert!(t.contains("TRUNCATED"), "{len}: {t}");
        }
    }
    // Flip bytes anywhere: an error naming the file, or a (truncated) read; no panic.
    let bad = dir.path().join("bad.mcap");
    for i in (8..bytes.len()).step_by(bytes.len() / 25) {
        let mut b = bytes.clone();
        b[i] ^= 0x5a;
        std::fs::write(&bad, &b).unwrap();
        let run = Run::read_file(&bad);
        if let Err(e) = &run {
            assert!(e.to_string().contains("bad.mcap"), "{e}");
        }
        let out = replay(&["--verify"], &bad);
        assert!(
            out.status.code().is_some() && !text(&out).contains("panicked"),
            "{i}"
        );
    }
    std::fs::write(&bad, b"not an mcap file at all").unwrap();
    let out = replay(&[], &bad);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        text(&out).contains("bad.mcap: corrupt MCAP log"),
        "{}",
        text(&out)
    );
}

#[test]
fn a_killed_run_keeps_its_data() {
    use std::io::BufRead;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("killed.mcap");
    let mut child = bin()
        .args([
            "grasp",
            "raspberry",
            "--realtime",
            "--hold-s",
            "30",
            "--log",
        ])
        .arg(&path)
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Once closing has begun and the file has grown past what was written before the
    // grasp, a periodic flush has put samples on disk: kill it then, as a crash would.
    let mut lines = std::io::BufReader::new(child.stdout.take().unwrap()).lines();
    assert!(lines.any(|l| l.is_ok_and(|l| l.contains(" close "))));
    let before = std::fs::metadata(&path).unwrap().len();
    let guard = std::time::Instant::now();
    while std::fs::metadata(&path).unwrap().len() == before {
        assert!(
            guard.elapsed() < Duration::from_secs(30),
            "nothing was flushed"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let run = Run::read_file(&path).unwrap();
    assert!(run.truncated, "{:?}", run.warnings);
    assert!(run.outcome.is_none());
    assert!(!run.samples.is_empty() && !run.commands.is_empty());
    assert!(run.samples.windows(2).all(|w| w[0].t_s <= w[1].t_s));
    let out = replay(&[], &path);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out));
    assert!(text(&out).contains("TRUNCATED"));
}

/// Every top-level record of an MCAP file: (opcode, offset of its opcode, its whole
/// length with opcode and length field). Stops at the footer or where the framing ends.
fn top_level_records(bytes: &[u8]) -> Vec<(u8, usize, usize)> {
    let mut records = Vec::new();
    let mut at = mcap::MAGIC.len();
    while at + 9 <= bytes.len() {
        let opcode = bytes[at];
        let len = u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
        if at + 9 + len > bytes.len() {
            break;
        }
        records.push((opcode, at, 9 + len));
        at += 9 + len;
        if opcode == mcap::records::op::FOOTER {
            break;
        }
    }
    records
}

/// Every top-level record with `opcode`: (offset, whole length).
fn records_of(bytes: &[u8], opcode: u8) -> Vec<(usize, usize)> {
    top_level_records(bytes)
        .into_iter()
        .filter(|r| r.0 == opcode)
        .map(|r| (r.1, r.2))
        .collect()
}

/// The first top-level record with `opcode`: (offset, whole length).
fn find_record(bytes: &[u8], opcode: u8) -> (usize, usize) {
    records_of(bytes, opcode)[0]
}

/// Every chunk: (offset, whole length).
fn chunks(bytes: &[u8]) -> Vec<(usize, usize)> {
    records_of(bytes, mcap::records::op::CHUNK)
}

#[test]
fn verify_fails_on_a_changed_object_name_in_the_run_metadata() {
    let dir = tempfile::tempdir().unwrap();
    let path = record(dir.path(), &["raspberry"]);
    let mut bytes = std::fs::read(&path).unwrap();
    // The run metadata record (before the first chunk): one letter of the description.
    let (at, len) = find_record(&bytes, mcap::records::op::METADATA);
    let name = bytes[at..at + len]
        .windows(9)
        .position(|w| w == b"raspberry")
        .unwrap();
    bytes[at + name + 8] = b'x';
    let changed = dir.path().join("renamed.mcap");
    std::fs::write(&changed, &bytes).unwrap();
    let out = replay(&["--verify"], &changed);
    let t = text(&out);
    assert_eq!(out.status.code(), Some(1), "{t}");
    assert!(
        t.contains("renamed.mcap") && t.contains("data section CRC"),
        "{t}"
    );
}

/// Rewrites the run log `from` with the MCAP writer as the recorder lays a run out: the
/// run metadata first, then the messages, a chunk finished after every `per_chunk` of
/// them. `edit` sees each message with its index and may change it or drop it (`None`).
/// Returns the finished file's bytes.
fn rewrite(
    from: &Path,
    per_chunk: usize,
    mut edit: impl FnMut(usize, mcap::Message<'static>) -> Option<mcap::Message<'static>>,
) -> Vec<u8> {
    let bytes = std::fs::read(from).unwrap();
    let mut writer = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .create(std::io::Cursor::new(Vec::new()))
        .unwrap();
    for record in mcap::read::LinearReader::new(&bytes).unwrap() {
        if let Ok(mcap::records::Record::Metadata(m)) = record {
            if m.name == deligrasp_log::messages::RUN_METADATA {
                writer.write_metadata(&m).unwrap();
            }
        }
    }
    let mut written = 0;
    for (i, message) in mcap::MessageStream::new(&bytes).unwrap().enumerate() {
        if let Some(message) = edit(i, message.unwrap()) {
            writer.write(&message).unwrap();
            written += 1;
            if written % per_chunk == 0 {
                writer.flush().unwrap();
            }
        }
    }
    writer.finish().unwrap();
    writer.into_inner().into_inner()
}

/// `message` with its JSON payload passed through `edit`.
fn edit_json(
    mut message: mcap::Message<'static>,
    edit: impl FnOnce(&mut serde_json::Value),
) -> mcap::Message<'static> {
    let mut value: serde_json::Value = deligrasp_log::json::from_slice(&message.data).unwrap();
    edit(&mut value);
    message.data = deligrasp_log::json::to_vec(&value).unwrap().into();
    message
}

fn is_topic(message: &mcap::Message<'_>, topic: &str) -> bool {
    message.channel.topic == topic
}

#[test]
fn an_interrupted_run_is_verified_up_to_where_the_recording_ends() {
    use deligrasp_log::messages::topics;
    let dir = tempfile::tempdir().unwrap();
    let path = record(dir.path(), &["raspberry", "--hold-s", "2"]);
    let run = Run::read_file(&path).unwrap();
    let interrupted_note = "where the recording ends (the run was interrupted)";

    // Killed: complete chunks, then half a chunk (what SIGKILL leaves), and the same cut
    // with nothing after the last complete chunk.
    let bytes = rewrite(&path, 60, |_, m| Some(m));
    let all = chunks(&bytes);
    assert!(all.len() > 8, "{} chunks", all.len());
    let (at, len) = all[all.len() / 2];
    for (name, cut) in [("killed.mcap", at + len / 2), ("cut.mcap", at)] {
        let file = dir.path().join(name);
        std::fs::write(&file, &bytes[..cut]).unwrap();
        let out = replay(&["--verify"], &file);
        let t = text(&out);
        assert_eq!(out.status.code(), Some(0), "{name}: {t}");
        assert!(t.contains("verify  recorded samples: same"), "{t}");
        assert!(t.contains("verify  re-simulation: same up to t = "), "{t}");
        assert!(t.contains(interrupted_note), "{t}");
        let cut_run = Run::read_file(&file).unwrap();
        assert!(cut_run.truncated && cut_run.samples.len() < run.samples.len());
    }

    // Stopped by Ctrl-C: a finished file whose outcome says so, without a report.
    let samples_kept = 300;
    let mut samples = 0;
    let bytes = rewrite(&path, 60, |_, m| {
        if is_topic(&m, topics::SAMPLE) {
            samples += 1;
        }
        if samples > samples_kept && !is_topic(&m, topics::OUTCOME) {
            return None;
        }
        if is_topic(&m, topics::OUTCOME) {
            return Some(edit_json(m, |o| {
                *o = serde_json::json!({"t_s": null, "report": null,
                    "error": "gripper: interrupted", "interrupted": true});
            }));
        }
        Some(m)
    });
    let file = dir.path().join("ctrl_c.mcap");
    std::fs::write(&file, &bytes).unwrap();
    let out = replay(&["--verify"], &file);
    let t = text(&out);
    assert_eq!(out.status.code(), Some(0), "{t}");
    assert!(t.contains(interrupted_note), "{t}");
    assert!(!t.contains("TRUNCATED"), "{t}");

    // The recorded part is still compared: every closing sample 1 N higher, before the
    // cut (the controller then closes differently).
    let bytes = rewrite(&path, 60, |_, m| {
        if !is_topic(&m, topics::SAMPLE) {
            return Some(m);
        }
        let sample: SampleMessage = deligrasp_log::json::from_slice(&m.data).unwrap();
        if sample.phase != deligrasp_core::controller::Phase::Close {
            return Some(m);
        }
        Some(edit_json(m, |s| {
            s["contact_force_n"] = (sample.contact_force_n + 1.0).into()
        }))
    });
    // Cut after closing (0.93 s of 3.5 s).
    let all = chunks(&bytes);
    let (at, len) = all[all.len() * 2 / 3];
    let file = dir.path().join("changed_then_killed.mcap");
    std::fs::write(&file, &bytes[..at + len / 2]).unwrap();
    let out = replay(&["--verify"], &file);
    let t = text(&out);
    assert_eq!(out.status.code(), Some(1), "{t}");
    assert!(
        t.contains("verify  recorded samples: DIFFERENT: command"),
        "{t}"
    );
    assert!(
        t.contains("verify  re-simulation: DIFFERENT: samples"),
        "{t}"
    );

    // A finished run with its outcome that lost samples is not an interrupted one.
    let bytes = rewrite(&path, 60, |i, m| {
        (i < 200 || is_topic(&m, topics::OUTCOME)).then_some(m)
    });
    let file = dir.path().join("complete_but_short.mcap");
    std::fs::write(&file, &bytes).unwrap();
    let out = replay(&["--verify"], &file);
    let t = text(&out);
    assert_eq!(out.status.code(), Some(1), "{t}");
    assert!(
        t.contains("DIFFERENT") && !t.contains(interrupted_note),
        "{t}"
    );
}

/// Whether `replay --verify` would accept `bytes` (as `file`): what it runs, in process.
fn verify_accepts(bytes: &[u8], file: &Path) -> bool {
    Run::from_bytes(bytes, file).is_ok_and(|run| {
        deligrasp_runtime::verify::verify_run(&run, file)
            .is_ok_and(|checks| checks.iter().all(|(_, v)| v.passed()))
    })
}

/// The corruption test, on a real log. The property asserted: for every sampled byte
/// position of a finished run log, the file with that byte changed is refused by
/// `replay --verify` (exit 1: a read error or a failed check), unless it decodes to
/// exactly the same [`Run`] as the original (every decoded value the same).
///
/// What covers what: the DataEnd CRC covers the data section (the opening magic, the
/// header, the metadata, the chunks with their message indexes, the attachments); each
/// chunk's CRC its decompressed records; each attachment's CRC its fields; the footer's
/// CRC the summary and the footer's own offsets. No CRC covers the DataEnd record itself,
/// the footer's CRC field or the closing magic: `--verify` checks those by structure (a
/// finished file is its data section, DataEnd, summary and footer exactly where the
/// footer says, then the magic), so changing them is refused as well. The sample takes
/// every byte of the header, of the DataEnd record and of the footer and magic, and a
/// stride through the rest, each byte changed by one bit (which bit varies).
#[test]
fn verify_refuses_every_one_byte_change_of_a_finished_log() {
    let dir = tempfile::tempdir().unwrap();
    let path = record(dir.path(), &["raspberry"]);
    let bytes = std::fs::read(&path).unwrap();
    let file = dir.path().join("changed.mcap");
    let original = Run::from_bytes(&bytes, &file).unwrap();
    assert!(verify_accepts(&bytes, &file));
    let (data_end, _) = find_record(&bytes, mcap::records::op::DATA_END);
    let footer = bytes.len() - 8 - 29;
    let mut positions: Vec<usize> = (0..64)
        .chain(data_end..data_end + 13)
        .chain(footer..bytes.len())
        .chain((0..bytes.len()).step_by(bytes.len() / 600))
        .collect();
    positions.sort_unstable();
    positions.dedup();
    assert!(positions.len() > 600, "{}", positions.len());
    let mut accepted = Vec::new();
    for &p in &positions {
        let mut changed = bytes.clone();
        changed[p] ^= 1 << (p % 8);
        if verify_accepts(&changed, &file) {
            let same = Run::from_bytes(&changed, &file).is_ok_and(|run| run == original);
            assert!(same, "byte {p} changed: --verify accepted a different run");
            accepted.push(p);
        }
    }
    // The binary agrees, at one position in each region.
    let footer_crc = bytes.len() - 8 - 4;
    for p in [
        3,
        50,
        200,
        data_end - 100,
        data_end + 2,
        data_end + 40,
        footer_crc,
        bytes.len() - 1,
    ] {
        let mut changed = bytes.clone();
        changed[p] ^= 1 << (p % 8);
        std::fs::write(&file, &changed).unwrap();
        let out = replay(&["--verify"], &file);
        let code = if accepted.contains(&p) { 0 } else { 1 };
        assert_eq!(out.status.code(), Some(code), "byte {p}: {}", text(&out));
    }
}
