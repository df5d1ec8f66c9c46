//! Why scoring or reading a run failed, with the error it came from.

use std::path::{Path, PathBuf};

/// A failure of this crate's work. [`RunsError::is_input`] tells the user's input (a
/// file that cannot be read, a configuration, a record that cannot be replayed) from a
/// failure of the work itself.
#[derive(Debug, thiserror::Error)]
pub enum RunsError {
    /// A file could not be read.
    #[error("{}: cannot read: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// Not a run file, or one damaged before its first record.
    #[error("{}: {source}", path.display())]
    RunFile {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: crane_runfile::RunFileError,
    },
    /// A configuration layer file that is not TOML.
    #[error("{}: {source}", path.display())]
    Layer {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: toml::de::Error,
    },
    /// A record whose payload is not the sample its channel carries.
    #[error("{}: record at byte offset {offset} has {len} bytes, not a {sample}", path.display())]
    Record {
        /// The run file.
        path: PathBuf,
        /// The record's byte offset.
        offset: u64,
        /// Its payload's length.
        len: usize,
        /// The sample type its channel carries.
        sample: &'static str,
    },
    /// The configuration (of a run file's header, or a layer over it).
    #[error(transparent)]
    Config(#[from] crane_config::ConfigError),
    /// The record has nothing `replay` can compare.
    #[error(transparent)]
    NothingToReplay(#[from] crate::replay::NothingToReplay),
    /// The trajectory CSV (`--csv`) cannot be created.
    #[error("--csv {}: cannot create: {source}", path.display())]
    CreateCsv {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: csv::Error,
    },
    /// An output directory cannot be created.
    #[error("{}: cannot create: {source}", path.display())]
    CreateDir {
        /// The directory.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// An output file cannot be written.
    #[error("{}: cannot write: {source}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// Why (an I/O or CSV error).
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// The time-optimal reference could not be computed.
    #[error("the time-optimal move: {0}")]
    TimeOptimal(#[source] crane_optimal::OptimalError),
    /// A figure could not be drawn or written.
    #[error(transparent)]
    Plot(#[from] crane_plot::PlotError),
    /// JSON could not be written.
    #[error(transparent)]
    Json(#[from] serde_json::Error),
}

impl RunsError {
    /// A write error on `path`.
    pub fn write(path: &Path, source: impl Into<Box<dyn std::error::Error + Send + Sync>>) -> Self {
        RunsError::Write {
            path: path.to_path_buf(),
            source: source.into(),
        }
    }

    /// The user's input was at fault (exit code 2), not the work.
    pub fn is_input(&self) -> bool {
        match self {
            RunsError::Read { .. }
            | RunsError::RunFile { .. }
            | RunsError::Layer { .. }
            | RunsError::Record { .. }
            | RunsError::Config(_)
            | RunsError::NothingToReplay(_)
            | RunsError::CreateCsv { .. } => true,
            RunsError::CreateDir { .. }
            | RunsError::Write { .. }
            | RunsError::TimeOptimal(_)
            | RunsError::Plot(_)
            | RunsError::Json(_) => false,
        }
    }
}
