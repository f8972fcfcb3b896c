//! What the recorder writes, with secrets redacted ([`deligrasp_core::secret`]): the
//! attachments and metadata records here, the JSON messages through
//! [`crate::json::outgoing`].

use std::borrow::Cow;
use std::collections::BTreeMap;

use deligrasp_core::secret;

/// An attachment's bytes, redacted (no copy when there is nothing to redact).
pub(crate) fn bytes(data: Vec<u8>) -> Vec<u8> {
    match secret::redact_bytes(&data) {
        Cow::Owned(redacted) => redacted,
        Cow::Borrowed(_) => data,
    }
}

/// A metadata record, its keys and values redacted.
pub(crate) fn map(map: BTreeMap<String, String>) -> BTreeMap<String, String> {
    map.into_iter().map(|(k, v)| (text(k), text(v))).collect()
}

/// One string, redacted (no copy when there is nothing to redact).
pub(crate) fn text(s: String) -> String {
    match secret::redact(&s) {
        Cow::Owned(redacted) => redacted,
        Cow::Borrowed(_) => s,
    }
}

#[cfg(test)]
mod tests {
    use crate::messages::LogLevel;
    use crate::{RecorderOptions, Run};
    use std::collections::BTreeMap;

    #[test]
    fn every_kind_of_record_is_written_redacted() {
        const KEY: &str = "sk-rEc0rd-9f8e7d6c5b4a3210";
        deligrasp_core::secret::register(KEY);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.mcap");
        let recorder = RecorderOptions::new().create(&path).unwrap();
        recorder.attach_llm_response(&format!("the key is {KEY}"));
        recorder.attach("raw.bin", "application/octet-stream", {
            let mut data = b"\xff\x00".to_vec();
            data.extend_from_slice(KEY.as_bytes());
            data
        });
        recorder.log(LogLevel::Warning, &format!("echoed {KEY}"), Some(0.0));
        let mut map = BTreeMap::new();
        map.insert(format!("k {KEY}"), format!("v {KEY}"));
        recorder.metadata_map("extra", map);
        recorder.finish().unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let leak = bytes
            .windows(8)
            .position(|w| KEY.as_bytes().windows(8).any(|k| k == w));
        assert_eq!(
            leak,
            None,
            "{}",
            String::from_utf8_lossy(&bytes[leak.unwrap_or(0).saturating_sub(60)..][..120])
        );
        let run = Run::read_file(&path).unwrap();
        let text = |name: &str| {
            let a = run.attachments.iter().find(|a| a.name == name).unwrap();
            String::from_utf8_lossy(&a.data).into_owned()
        };
        assert_eq!(text("llm_response.txt"), "the key is <redacted>");
        assert!(text("raw.bin").ends_with("<redacted>"));
        assert_eq!(run.logs[0].message, "echoed <redacted>");
        assert_eq!(
            run.metadata_records["extra"]["k <redacted>"],
            "v <redacted>"
        );
    }
}
