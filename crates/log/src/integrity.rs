//! What a log's checksums and structure said when it was read ([`crate::Run::integrity`]).
//!
//! An MCAP file has four kinds of CRC, each optional (0 means "not computed"): the data
//! section's (in the DataEnd record: every byte from the opening magic up to DataEnd),
//! each chunk's (its uncompressed records), each attachment's (its fields) and the
//! summary's (in the footer: the summary section and the footer's own offsets). The
//! reader checks each one the file has and refuses a mismatch, naming the record. What
//! no CRC covers (the DataEnd record itself, the footer's CRC field, the closing magic)
//! is checked by structure: a finished file is its data section, DataEnd, summary and
//! footer, exactly to its last byte, then the magic.

use serde::Serialize;

/// What one optional CRC said.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CrcStatus {
    /// The file has no such record (it was cut short).
    #[default]
    Absent,
    /// The record is there with CRC 0: not computed by the writer.
    NotComputed,
    /// Checked, and it matched.
    Matched,
}

impl CrcStatus {
    /// `Matched` for a recorded (non-zero) CRC, `NotComputed` for 0.
    pub fn checked(recorded: u32) -> Self {
        if recorded == 0 {
            Self::NotComputed
        } else {
            Self::Matched
        }
    }
}

/// What the checksums and structure of a log said. Mismatches are errors, so a
/// [`crate::Run`] that was read has only matched, uncomputed or absent CRCs.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
pub struct Integrity {
    /// The file ends as a finished MCAP file does (DataEnd, summary, footer, magic).
    pub finished: bool,
    /// The data section's CRC (in DataEnd).
    pub data_section_crc: CrcStatus,
    /// The summary's CRC (in the footer).
    pub summary_crc: CrcStatus,
    /// Chunks whose CRC matched.
    pub chunks_checked: usize,
    /// Chunks recorded with CRC 0.
    pub chunks_without_crc: usize,
    /// Attachments whose CRC matched.
    pub attachments_checked: usize,
    /// Attachments recorded with CRC 0.
    pub attachments_without_crc: usize,
    /// For a file cut short: the byte where its readable part ends (what follows is a
    /// record the writer did not finish, or nothing).
    pub cut_at_byte: Option<u64>,
}

impl Integrity {
    /// The checks in words: `CRCs match: data section, summary, 3 chunks, 1 attachment`,
    /// then what was not computed, then what a file cut short lacks.
    pub fn summary(&self) -> String {
        let plural = |n: usize, what: &str| format!("{n} {what}{}", if n == 1 { "" } else { "s" });
        let sections = [
            ("data section", self.data_section_crc),
            ("summary", self.summary_crc),
        ];
        let with = |status: CrcStatus| -> Vec<String> {
            sections
                .iter()
                .filter(|(_, s)| *s == status)
                .map(|(what, _)| what.to_string())
                .collect()
        };
        let mut matched = with(CrcStatus::Matched);
        matched.push(plural(self.chunks_checked, "chunk"));
        matched.push(plural(self.attachments_checked, "attachment"));
        let mut text = format!("CRCs match: {}", matched.join(", "));
        let mut not_computed = with(CrcStatus::NotComputed);
        for (n, what) in [
            (self.chunks_without_crc, "chunk"),
            (self.attachments_without_crc, "attachment"),
        ] {
            if n > 0 {
                not_computed.push(plural(n, what));
            }
        }
        if !not_computed.is_empty() {
            text += &format!("; not computed (CRC 0): {}", not_computed.join(", "));
        }
        let absent = with(CrcStatus::Absent);
        if !absent.is_empty() {
            text += &format!("; none for the {}", absent.join(" or the "));
            if let Some(at) = self.cut_at_byte {
                text += &format!(": the file is cut short at byte {at}");
            }
        }
        text
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_summary_says_what_was_checked() {
        let finished = Integrity {
            finished: true,
            data_section_crc: CrcStatus::Matched,
            summary_crc: CrcStatus::Matched,
            chunks_checked: 3,
            attachments_checked: 1,
            ..Default::default()
        };
        assert_eq!(
            finished.summary(),
            "CRCs match: data section, summary, 3 chunks, 1 attachment"
        );
        let cut = Integrity {
            chunks_checked: 2,
            chunks_without_crc: 1,
            cut_at_byte: Some(900),
            ..Default::default()
        };
        assert_eq!(
            cut.summary(),
            "CRCs match: 2 chunks, 0 attachments; not computed (CRC 0): 1 chunk; none for \
             the data section or the summary: the file is cut short at byte 900"
        );
    }
}
