//! The logger's exit report.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// What the logger prints as one JSON line when it stops.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LoggerReport {
    /// `crane-logger`.
    pub process: String,
    /// The run file.
    pub path: String,
    /// The run id.
    pub run_id: String,
    /// Records written to the file, per channel (what the end record counts).
    pub records: BTreeMap<String, u64>,
    /// Records received, per channel: those written, and those dropped.
    #[serde(default)]
    pub received: BTreeMap<String, u64>,
    /// Records received but not written because writing had stopped, per channel.
    #[serde(default)]
    pub dropped_records: BTreeMap<String, u64>,
    /// Samples missing (gaps in `seq`), per tick channel.
    pub gaps: BTreeMap<String, u64>,
    /// The first gaps: channel, first and last missing `seq`.
    pub gap_ranges: Vec<(String, u64, u64)>,
    /// Times `seq` went backwards (a restarted publisher), per channel.
    pub restarts: BTreeMap<String, u64>,
    /// Bytes written after the preamble (compressed, as on the disk).
    pub bytes: u64,
    /// Bytes of the frames written, before compression (`bytes` for an uncompressed
    /// file).
    #[serde(default)]
    pub frame_bytes: u64,
    /// Records received but not written because writing had stopped (all channels).
    pub dropped: u64,
    /// Why writing stopped, if it did.
    pub write_error: Option<String>,
    /// The note of the end record written (why the run file was closed); `None` if the
    /// file has no end record (a write failed, and so did the end record after it).
    #[serde(default)]
    pub end_note: Option<String>,
    /// CPU time the logger used, s (user + system).
    pub cpu_s: f64,
    /// Wall time it ran, s.
    pub wall_s: f64,
}

impl LoggerReport {
    /// One JSON line (no newline).
    pub fn to_json_line(&self) -> String {
        serde_json::to_string(self).unwrap_or_else(|e| format!("{{\"error\":\"{e}\"}}"))
    }
}
