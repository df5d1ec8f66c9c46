//! `[logger]`: the run files (docs/run-file.md).

use super::checker::{At, Checker, at};
use crate::echo::string;
use crate::raw::RawLogger;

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
    }
}
