//! Where the batches go: the run file (or a fake disk in the tests), cut back to its
//! last whole batch when a write fails, and the helper thread that syncs it.

use super::SYNC_INTERVAL;
use crane_runfile::{BlockEncoder, RunFileError};
use std::fs::File;
use std::io::Write;
use std::sync::mpsc::{self, RecvTimeoutError};
use std::sync::{Arc, OnceLock};

/// Why the run file takes no more records.
#[derive(Debug, thiserror::Error)]
pub(super) enum Stop {
    /// A write of a batch failed (e.g. the disk is full).
    #[error("write failed: {0}")]
    Write(#[source] std::io::Error),
    /// Compressing a batch failed (zstd out of memory).
    #[error("compression failed: {0}")]
    Compress(#[source] RunFileError),
    /// Syncing the file to the disk failed.
    #[error("sync failed: {0}")]
    Sync(#[source] std::io::Error),
    /// Free space fell below `logger.min_free_mib`.
    #[error("only {free_mib} MiB free, logger.min_free_mib = {min_free_mib}")]
    DiskSpace {
        /// Free space found, MiB.
        free_mib: u64,
        /// The configured minimum, MiB.
        min_free_mib: u64,
    },
}

/// What the run file is written to: a file, or a fake in the tests.
pub(super) trait Output: Write {
    /// Cut the output back to `len` bytes (after a failed write: no partial frame).
    fn truncate(&mut self, len: u64) -> std::io::Result<()>;
    /// Data and size on the disk.
    fn sync(&mut self) -> std::io::Result<()>;
}

impl Output for File {
    fn truncate(&mut self, len: u64) -> std::io::Result<()> {
        self.set_len(len)
    }
    fn sync(&mut self) -> std::io::Result<()> {
        self.sync_all()
    }
}

/// The file and whether it still takes writes.
pub(super) struct Sink<W: Output> {
    pub(super) out: W,
    /// Bytes of the preamble, written before the sink took over.
    pub(super) base: u64,
    /// Bytes of whole batches written since (compressed, as on the disk).
    pub(super) bytes: u64,
    /// Bytes of the frames of those batches (before compression).
    pub(super) frame_bytes: u64,
    /// With `logger.compression = "zstd"`: each batch goes in as one zstd block.
    blocks: Option<BlockEncoder>,
    /// Why writing stopped, if it did.
    pub(super) error: Option<String>,
    /// The note of the end record, once written.
    pub(super) end_note: Option<String>,
}

impl<W: Output> Sink<W> {
    /// A sink of `out`, which holds the `base` bytes of the preamble; `blocks`
    /// compresses each batch into a zstd block (a file whose header says so).
    pub(super) fn new(out: W, base: u64, blocks: Option<BlockEncoder>) -> Self {
        Sink {
            out,
            base,
            bytes: 0,
            frame_bytes: 0,
            blocks,
            error: None,
            end_note: None,
        }
    }

    /// Whether it takes records.
    pub(super) fn open(&self) -> bool {
        self.error.is_none() && self.end_note.is_none()
    }

    /// Write a batch of whole frames (compressed: as one zstd block), with one write.
    /// On failure the output is cut back to its last whole batch, so it never ends in a
    /// partial frame.
    pub(super) fn write(&mut self, batch: &[u8]) -> Result<(), Stop> {
        let bytes = match &mut self.blocks {
            Some(blocks) => blocks.encode(batch).map_err(Stop::Compress)?,
            None => batch,
        };
        match self.out.write_all(bytes) {
            Ok(()) => {
                self.bytes += bytes.len() as u64;
                self.frame_bytes += batch.len() as u64;
                Ok(())
            }
            Err(e) => {
                if let Err(t) = self.out.truncate(self.base + self.bytes) {
                    tracing::warn!("cannot cut the run file back to its last whole record: {t}");
                }
                Err(Stop::Write(e))
            }
        }
    }

    pub(super) fn stop(&mut self, why: &Stop) {
        if self.error.is_none() {
            tracing::error!("the run file takes no more records: {why}");
            self.error = Some(why.to_string());
        }
    }
}

/// The helper thread that syncs the file's data every [`SYNC_INTERVAL`], so that the
/// drain loop never waits for the disk.
pub(super) struct Syncer {
    stop: mpsc::Sender<()>,
    thread: std::thread::JoinHandle<()>,
    error: Arc<OnceLock<std::io::Error>>,
}

impl Syncer {
    pub(super) fn start(file: &File) -> std::io::Result<Syncer> {
        let file = file.try_clone()?;
        let (stop, stopped) = mpsc::channel::<()>();
        let error = Arc::new(OnceLock::new());
        let failed = Arc::clone(&error);
        let thread = std::thread::Builder::new()
            .name("logger-sync".into())
            .spawn(move || {
                while let Err(RecvTimeoutError::Timeout) = stopped.recv_timeout(SYNC_INTERVAL) {
                    if let Err(e) = file.sync_data() {
                        let _ = failed.set(e);
                        return;
                    }
                }
            })?;
        Ok(Syncer {
            stop,
            thread,
            error,
        })
    }

    /// The error of a failed sync, once (the thread has stopped then).
    pub(super) fn failed(&self) -> Option<std::io::Error> {
        self.error
            .get()
            .map(|e| std::io::Error::new(e.kind(), e.to_string()))
    }

    pub(super) fn finish(self) {
        let _ = self.stop.send(());
        let _ = self.thread.join();
    }
}
