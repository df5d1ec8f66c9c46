//! The logger process loop: every channel into one run file (docs/run-file.md).
//!
//! The logger is never in the safety chain: it only subscribes, with buffers of 2 s of
//! ticks on the tick channels, so a disk that stalls for a second costs nothing but
//! time, and the publishers never wait for it (safe overflow: a logger too slow for
//! longer loses the oldest samples, which it sees as gaps). It runs as SCHED_OTHER.
//!
//! Every 10 ms (or every `logger.flush_interval_ms`, if that is shorter) it drains all
//! channels into one batch (frames encoded into a pre-allocated buffer), looks at
//! requests, and writes the batch with one `write`: straight through to the OS, whose
//! page cache survives the process, so a killed logger loses only what it received since
//! the last batch (about one drain period). A helper thread calls `fdatasync` every
//! second, so a power loss costs about a second more; the drain loop never waits for
//! the disk. Draining that often keeps up with a lockstep run, which ticks far faster
//! than 1 kHz (2048 samples in 10 ms).
//! After every drain it says on `logged` how far it has read the sensor channel; a
//! lockstep simulator keeps within half a buffer of that (`crate::io::pace`), so even
//! a logger starved for longer than its buffer lasts at lockstep speed loses nothing.
//! Gaps in `seq` on the tick channels are counted, recorded in the file as gap records
//! and reported; a `seq` that goes backwards (a restarted publisher) is counted as a
//! restart, and on the sensor channel (a restarted I/O process, whose `seq` starts at 0
//! again) its first `seq` above 0 is a gap, as at the start. When free space falls below
//! `logger.min_free_mib` it closes the file (the batch, then the end record with the
//! reason) and writes nothing more; when a write fails it cuts the file back to its last
//! whole batch and tries the end record. Either way it keeps draining so it can report
//! how many records it dropped, per channel. On exit (stop request, SIGINT, SIGTERM) it
//! writes what it holds and the end record, and syncs.
//!
//! With `logger.compression = "zstd"` (the default) each batch is written as one zstd
//! block of its frames (format version 2), with a compressor and a buffer made once:
//! the blocks are independent, so a killed logger still loses one drain period at most
//! and the file reads to its last whole block.

use crate::error::NodeError;
use crate::record::{self, channel};
use crate::runner::{self, Flow, Operator, Run, Scheduling, Setup, Task};
use crate::status::Counters;
use batch::{Log, Subs};
use crane_config::Config;
use crane_ipc::{LoggedSample, ProcessKind, RequestSample, Rig};
use crane_runfile::{BlockEncoder, Compression};
use crane_tick::{Shutdown, TimingStats, monotonic_ns, sleep_until_ns};
use sink::{Sink, Stop, Syncer};
use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

mod batch;
mod report;
mod sink;

pub use report::LoggerReport;

/// How often the channels are drained and the batch is written, ns (at most).
pub const DRAIN_NS: u64 = 10_000_000;
/// How often free space is looked at, ns.
const SPACE_CHECK_NS: u64 = 1_000_000_000;
/// How often the helper thread syncs the file's data to the disk.
pub const SYNC_INTERVAL: Duration = Duration::from_secs(1);

/// Where the run file goes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LoggerOptions {
    /// The directory (created if missing).
    pub dir: PathBuf,
    /// The run id in the file name and header (default: made from the time and pid).
    pub run_id: Option<String>,
}

/// Free space of the file system holding `dir`, MiB.
fn free_mib(dir: &Path) -> Option<u64> {
    let s = nix::sys::statvfs::statvfs(dir).ok()?;
    Some(s.blocks_available() as u64 * s.fragment_size() as u64 / (1024 * 1024))
}

/// `20261215T003600Z-<run id>.cranerun`.
fn file_name(start: SystemTime, run_id: &str) -> String {
    let stamp: String = humantime::format_rfc3339_seconds(start)
        .to_string()
        .chars()
        .filter(|c| *c != '-' && *c != ':')
        .collect();
    format!("{stamp}-{run_id}.cranerun")
}

/// A run id from the start time and the pid: 8 hex digits.
fn default_run_id(unix_ns: u64) -> String {
    let mixed = (unix_ns / 1_000_000) as u32 ^ (std::process::id().rotate_left(16));
    format!("{mixed:08x}")
}

/// Nanoseconds since the Unix epoch.
fn unix_ns(t: SystemTime) -> u64 {
    t.duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

/// `what` failed on `path`, as the logger's error.
fn io_error(what: &str, path: &Path, e: std::io::Error) -> NodeError {
    NodeError::Io(format!("{what} {}: {e}", path.display()))
}

/// The run file of this run: where, under which id, since when.
struct RunFile {
    dir: PathBuf,
    path: PathBuf,
    run_id: String,
    start: SystemTime,
}

/// Run the logger of `config` until stopped; the report says what was written.
pub fn run_logger(
    config: &Config,
    opts: &LoggerOptions,
    shutdown: &Shutdown,
) -> Result<LoggerReport, NodeError> {
    let lc = &config.logger;
    std::fs::create_dir_all(&opts.dir).map_err(|e| io_error("cannot create", &opts.dir, e))?;
    if let Some(free) = free_mib(&opts.dir)
        && free < lc.min_free_mib
    {
        return Err(NodeError::Io(format!(
            "{}: only {free} MiB free, logger.min_free_mib = {}",
            opts.dir.display(),
            lc.min_free_mib
        )));
    }
    let start = SystemTime::now();
    let run_id = opts
        .run_id
        .clone()
        .unwrap_or_else(|| default_run_id(unix_ns(start)));
    let file = RunFile {
        dir: opts.dir.clone(),
        path: opts.dir.join(file_name(start, &run_id)),
        run_id,
        start,
    };
    let setup = Setup {
        process: ProcessKind::Logger,
        prefix: &config.runtime.service_prefix,
        scheduling: Scheduling::Observer,
    };
    runner::run(setup, |rig| LoggerTask::open(rig, config, file, shutdown))
}

/// The logger loop as a [`Task`]: one step is one drain of every channel.
struct LoggerTask<'a> {
    subs: Subs,
    /// How far it has read, for a lockstep simulator's pacing.
    logged: crane_ipc::Pub<LoggedSample>,
    sink: Sink<File>,
    syncer: Syncer,
    log: Log,
    file: RunFile,
    config: &'a Config,
    shutdown: &'a Shutdown,
    period_ns: u64,
    next_ns: u64,
    next_space_check: u64,
    /// Why the loop stops, once it does.
    stop: Option<&'static str>,
    /// The logger keeps no timing: its status samples say so with empty histograms.
    no_timing: TimingStats,
}

impl<'a> LoggerTask<'a> {
    fn open(
        rig: &Rig,
        config: &'a Config,
        file: RunFile,
        shutdown: &'a Shutdown,
    ) -> Result<Self, NodeError> {
        let tick_buffer = crane_ipc::channels::TICK_BUFFER;
        let subs = Subs {
            sensor: rig.sensor()?.observer(tick_buffer)?,
            command: rig.command()?.observer(tick_buffer)?,
            verdict: rig.supervisor()?.observer(tick_buffer)?,
            setpoint: rig.setpoint()?.observer(16)?,
            status: rig.status()?.observer(64)?,
            action: rig
                .action()?
                .observer(crane_ipc::channels::ACTION.max_buffer)?,
        };
        // Not an observer's slot: nothing in the safety chain publishes `logged`.
        let logged = rig.logged()?.publisher(rig)?;
        let path = &file.path;
        let header = record::header(config, &file.run_id, unix_ns(file.start), monotonic_ns());
        let mut out = File::create_new(path).map_err(|e| io_error("cannot create", path, e))?;
        let preamble = crane_runfile::encode_preamble(&header);
        out.write_all(&preamble)
            .map_err(|e| io_error("cannot write", path, e))?;
        let syncer = Syncer::start(&out).map_err(|e| io_error("cannot start syncing", path, e))?;
        // Each batch one zstd block, so that a killed logger still loses one drain
        // period at most (docs/run-file.md, "Size on disk").
        let blocks = match config.logger.compression {
            Compression::None => None,
            Compression::Zstd => Some(
                BlockEncoder::new(config.logger.compression_level, batch::BATCH_CAPACITY)
                    .map_err(|e| NodeError::Io(format!("{}: {e}", path.display())))?,
            ),
        };
        // Every drain's batch is written at once: `flush_interval_ms` only makes it
        // more often (docs/run-file.md, "The logger").
        let period_ns = DRAIN_NS.min(u64::from(config.logger.flush_interval_ms) * 1_000_000);
        Ok(LoggerTask {
            subs,
            logged,
            sink: Sink::new(out, preamble.len() as u64, blocks),
            syncer,
            log: Log::new(),
            file,
            config,
            shutdown,
            period_ns,
            next_ns: monotonic_ns() + period_ns,
            next_space_check: monotonic_ns() + SPACE_CHECK_NS,
            stop: None,
            no_timing: TimingStats::new(),
        })
    }

    /// A failed sync, or too little free space (looked at every [`SPACE_CHECK_NS`]),
    /// stops the writing.
    fn check_disk(&mut self) {
        if self.sink.open()
            && let Some(e) = self.syncer.failed()
        {
            self.log.stop_writing(&mut self.sink, &Stop::Sync(e));
        }
        let min_free_mib = self.config.logger.min_free_mib;
        if self.sink.open() && monotonic_ns() >= self.next_space_check {
            self.next_space_check += SPACE_CHECK_NS;
            if let Some(free) = free_mib(&self.file.dir)
                && free < min_free_mib
            {
                // The batch and the end record still fit: the minimum is headroom.
                let why = Stop::DiskSpace {
                    free_mib: free,
                    min_free_mib,
                };
                self.log
                    .close(&mut self.sink, &format!("writing stopped: {why}"));
                self.sink.stop(&why);
            }
        }
    }
}

impl Task for LoggerTask<'_> {
    type Report = LoggerReport;

    fn started(&mut self, run: &Run) {
        tracing::info!(
            prefix = self.config.runtime.service_prefix,
            path = %self.file.path.display(),
            "{} running, {}",
            run.process,
            run.scheduling
        );
    }

    fn step(&mut self, operator: &mut Operator) -> Result<Flow, NodeError> {
        sleep_until_ns(self.next_ns);
        self.next_ns += self.period_ns;
        if self.shutdown.requested() {
            self.stop = Some("a signal (SIGINT or SIGTERM)");
        }
        let log = &mut self.log;
        let asked = operator.requests_each(|q: &RequestSample| log.record(channel::REQUEST, q))?;
        if asked.stop {
            self.stop = Some("a stop request");
        }
        self.log.drain_all(&self.subs)?;
        if let Some(seq) = self.log.tracks[0].last() {
            self.logged.send(LoggedSample {
                pid: std::process::id(),
                reserved: 0,
                sensor_seq: seq,
                stamp_ns: monotonic_ns(),
            })?;
        }
        self.check_disk();
        if self.stop.is_none() {
            self.log.flush(&mut self.sink);
            return Ok(Flow::Continue);
        }
        Ok(Flow::Stop)
    }

    fn status(&self) -> (Counters, &TimingStats) {
        let counters = Counters::without_overruns(
            self.log.received[0],
            self.log.tracks.iter().map(|t| t.missing).sum(),
        );
        (counters, &self.no_timing)
    }

    fn finish(mut self, run: Run) -> Result<LoggerReport, NodeError> {
        // What came in since, then the end record (unless the file is closed already).
        self.log.drain_all(&self.subs)?;
        self.syncer.finish();
        let (log, sink) = (&mut self.log, &mut self.sink);
        if sink.open() {
            log.close(
                sink,
                &format!(
                    "closed cleanly: stopped by {}",
                    self.stop.unwrap_or("request")
                ),
            );
        } else {
            log.flush(sink); // counts what it drops
        }
        let path = &self.file.path;
        let mut report = log.report(run.process, path, &self.file.run_id, sink);
        report.wall_s = self.file.start.elapsed().map_or(0.0, |d| d.as_secs_f64());
        report.cpu_s = nix::sys::resource::getrusage(nix::sys::resource::UsageWho::RUSAGE_SELF)
            .map_or(0.0, |u| {
                let t =
                    |tv: nix::sys::time::TimeVal| tv.tv_sec() as f64 + tv.tv_usec() as f64 * 1e-6;
                t(u.user_time()) + t(u.system_time())
            });
        tracing::info!(
            path = %path.display(),
            bytes = sink.bytes,
            frame_bytes = sink.frame_bytes,
            gaps = ?report.gaps,
            dropped = report.dropped,
            end = report.end_note.as_deref().unwrap_or("none"),
            "run file closed"
        );
        Ok(report)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn file_names_carry_the_utc_time_and_the_run_id() {
        let t = UNIX_EPOCH + Duration::from_secs(1_797_293_760); // 2026-12-15T00:16:00Z
        assert_eq!(file_name(t, "ab12"), "20261215T001600Z-ab12.cranerun");
        assert_eq!(default_run_id(123_456_789_000).len(), 8);
    }
}
