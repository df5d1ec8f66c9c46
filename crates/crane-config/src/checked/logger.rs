//! `[logger]`: the run files (docs/run-file.md).

use super::checker::{At, Checker, at};
use crate::echo::string;
use crate::raw::RawLogger;
use crane_runfile::Compression;

/// `[logger]`: the run files (docs/run-file.md).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LoggerConfig {
    /// The directory of the run files (relative: to the working directory).
    pub dir: std::path::PathBuf,
    /// The longest a record waits in memory before it is written, ms, `1..=1000`.
    pub flush_interval_ms: u32,
    /// The logger refuses to start, and stops writing, below this much free space, MiB,
    /// `0..=1_000_000`.
    pub min_free_mib: u64,
    /// How the run files are stored: `"zstd"` (format version 2, each batch one zstd
    /// block) or `"none"` (version 1).
    pub compression: Compression,
    /// The zstd level, `1..=19` (`crane_runfile::ZSTD_LEVELS`); used with `"zstd"`.
    pub compression_level: i32,
}

/// The checked `[logger]`.
pub(super) fn check(c: &mut Checker, l: At<&RawLogger>) -> LoggerConfig {
    let dir = at!(&l.dir);
    if dir.value.trim().is_empty() {
        c.other(&dir.path, string(dir.value), "a directory path");
    }
    LoggerConfig {
        dir: std::path::PathBuf::from(dir.value),
        flush_interval_ms: c.int(&at!(l.flush_interval_ms), 1, 1000) as u32,
        min_free_mib: c.int(&at!(l.min_free_mib), 0, 1_000_000) as u64,
        compression: c.one_of(
            &at!(&l.compression),
            &[("zstd", Compression::Zstd), ("none", Compression::None)],
            "\"zstd\" or \"none\"",
        ),
        compression_level: c.int(
            &at!(l.compression_level),
            i64::from(*crane_runfile::ZSTD_LEVELS.start()),
            i64::from(*crane_runfile::ZSTD_LEVELS.end()),
        ) as i32,
    }
}
