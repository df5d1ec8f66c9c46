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
//! Gaps in `seq` on the tick channels are counted, recorded in the file as gap records
//! and reported; a `seq` that goes backwards (a restarted publisher) is counted as a
//! restart, and on the sensor channel (a restarted I/O process, whose `seq` starts at 0
//! again) its first `seq` above 0 is a gap, as at the start. When free space falls below
//! `logger.min_free_mib` it closes the file (the batch, then the end record with the
//! reason) and writes nothing more; when a write fails it cuts the file back to its last
//! whole batch and tries the end record. Either way it keeps draining so it can report
//! how many records it dropped, per channel. On exit (stop request, SIGINT, SIGTERM) it
//! writes what it holds and the end record, and syncs the file.

use crate::common::{Counters, NodeError, Requests, join, status_sample};
use crate::record::{self, channel};
use crane_config::Config;
use crane_ipc::{
    CommandSample, ProcessKind, RequestSample, SensorSample, SetpointSample, StatusSample,
    SupervisorSample,
};
use crane_runfile::{Footer, GapRecord};
use crane_tick::{SchedPolicy, Shutdown, TimingStats, monotonic_ns, sleep_until_ns};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{self, RecvTimeoutError};
use std::sync::{Arc, OnceLock};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

/// Gap ranges kept for the report (all are in the file).
const REPORTED_RANGES: usize = 100;
/// How often the channels are drained and the batch is written, ns (at most).
pub const DRAIN_NS: u64 = 10_000_000;
/// How often free space is looked at, ns.
const SPACE_CHECK_NS: u64 = 1_000_000_000;
/// How often the helper thread syncs the file's data to the disk.
pub const SYNC_INTERVAL: Duration = Duration::from_secs(1);
/// Channels recorded: ids 1..=6 (index id - 1).
const CHANNELS: usize = 6;
/// Tick channels, with `seq` tracked: sensor, command, supervisor (ids 1..=3).
const TICK_CHANNELS: usize = 3;

/// Where the run file goes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LoggerOptions {
    /// The directory (created if missing).
    pub dir: PathBuf,
    /// The run id in the file name and header (default: made from the time and pid).
    pub run_id: Option<String>,
}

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
    /// Bytes written.
    pub bytes: u64,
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

/// Why the run file takes no more records.
#[derive(Debug, thiserror::Error)]
enum Stop {
    /// A write of a batch failed (e.g. the disk is full).
    #[error("write failed: {0}")]
    Write(#[source] std::io::Error),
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
trait Output: Write {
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
struct Sink<W: Output> {
    out: W,
    /// Bytes of the preamble, written before the sink took over.
    base: u64,
    /// Bytes of whole batches written since.
    bytes: u64,
    /// Why writing stopped, if it did.
    error: Option<String>,
    /// The note of the end record, once written.
    end_note: Option<String>,
}

impl<W: Output> Sink<W> {
    fn new(out: W, base: u64) -> Self {
        Sink {
            out,
            base,
            bytes: 0,
            error: None,
            end_note: None,
        }
    }

    /// Whether it takes records.
    fn open(&self) -> bool {
        self.error.is_none() && self.end_note.is_none()
    }

    /// Write a batch of whole frames. On failure the output is cut back to its last
    /// whole batch, so it never ends in a partial frame.
    fn write(&mut self, batch: &[u8]) -> Result<(), std::io::Error> {
        match self.out.write_all(batch) {
            Ok(()) => {
                self.bytes += batch.len() as u64;
                Ok(())
            }
            Err(e) => {
                if let Err(t) = self.out.truncate(self.base + self.bytes) {
                    tracing::warn!("cannot cut the run file back to its last whole record: {t}");
                }
                Err(e)
            }
        }
    }

    fn stop(&mut self, why: &Stop) {
        if self.error.is_none() {
            tracing::error!("the run file takes no more records: {why}");
            self.error = Some(why.to_string());
        }
    }
}

/// The helper thread that syncs the file's data every [`SYNC_INTERVAL`], so that the
/// drain loop never waits for the disk.
struct Syncer {
    stop: mpsc::Sender<()>,
    thread: std::thread::JoinHandle<()>,
    error: Arc<OnceLock<std::io::Error>>,
}

impl Syncer {
    fn start(file: &File) -> std::io::Result<Syncer> {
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
    fn failed(&self) -> Option<std::io::Error> {
        self.error
            .get()
            .map(|e| std::io::Error::new(e.kind(), e.to_string()))
    }

    fn finish(self) {
        let _ = self.stop.send(());
        let _ = self.thread.join();
    }
}

/// `seq` bookkeeping of one tick channel.
#[derive(Debug, Default, Clone, Copy)]
struct SeqTrack {
    last: Option<u64>,
    missing: u64,
    restarts: u64,
}

impl SeqTrack {
    /// Note `seq`; the gap before it, if any, as `(first, last)` missing. With
    /// `from_zero`, a first `seq` above 0 is a gap too, and so is the first `seq` above 0
    /// after `seq` went backwards (the sensor channel: a logger started or restarted
    /// after the I/O process, or an I/O process restarted, lacks the ticks before it).
    fn next(&mut self, seq: u64, from_zero: bool) -> Option<(u64, u64)> {
        let gap = match self.last {
            None if from_zero && seq > 0 => Some((0, seq - 1)),
            Some(l) if seq > l + 1 => Some((l + 1, seq - 1)),
            Some(l) if seq < l => {
                self.restarts += 1;
                (from_zero && seq > 0).then(|| (0, seq - 1))
            }
            _ => None,
        };
        if let Some((a, b)) = gap {
            self.missing += b - a + 1;
        }
        self.last = Some(seq);
        gap
    }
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

/// Run the logger of `config` until stopped; the report says what was written.
pub fn run_logger(
    config: &Config,
    opts: &LoggerOptions,
    shutdown: &Shutdown,
) -> Result<LoggerReport, NodeError> {
    let rt = &config.runtime;
    let lc = &config.logger;
    let process = ProcessKind::Logger.binary();
    let io = |what: &str, path: &Path, e: std::io::Error| {
        NodeError::Io(format!("{what} {}: {e}", path.display()))
    };
    std::fs::create_dir_all(&opts.dir).map_err(|e| io("cannot create", &opts.dir, e))?;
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
    let start_unix_ns = unix_ns(start);
    let run_id = opts
        .run_id
        .clone()
        .unwrap_or_else(|| default_run_id(start_unix_ns));
    let path = opts.dir.join(file_name(start, &run_id));

    let (rig, _cleanup) = join(&rt.service_prefix, process)?;
    let sensor_sub = rig.sensor()?.observer(crane_ipc::channels::TICK_BUFFER)?;
    let command_sub = rig.command()?.observer(crane_ipc::channels::TICK_BUFFER)?;
    let verdict_sub = rig
        .supervisor()?
        .observer(crane_ipc::channels::TICK_BUFFER)?;
    let setpoint_sub = rig.setpoint()?.observer(16)?;
    let request_sub = rig.request()?.observer(16)?;
    let status_sub = rig.status()?.observer(64)?;
    let subs = Subs {
        sensor: sensor_sub,
        command: command_sub,
        verdict: verdict_sub,
        setpoint: setpoint_sub,
        status: status_sub,
    };
    let status_pub = rig.status()?.observer_publisher(&rig)?;

    let header = record::header(config, &run_id, start_unix_ns, monotonic_ns());
    let mut file = File::create_new(&path).map_err(|e| io("cannot create", &path, e))?;
    let preamble = crane_runfile::encode_preamble(&header);
    file.write_all(&preamble)
        .map_err(|e| io("cannot write", &path, e))?;
    let syncer = Syncer::start(&file).map_err(|e| io("cannot start syncing", &path, e))?;
    let mut sink = Sink::new(file, preamble.len() as u64);
    tracing::info!(
        prefix = rt.service_prefix,
        path = %path.display(),
        "{process} running, SCHED_OTHER (not in the safety chain)"
    );

    let mut log = Log::new();
    // Every drain's batch is written at once: `flush_interval_ms` only makes it more
    // often (docs/run-file.md, "The logger").
    let period_ns = DRAIN_NS.min(u64::from(lc.flush_interval_ms) * 1_000_000);
    let mut next_ns = monotonic_ns() + period_ns;
    let mut next_space_check = monotonic_ns() + SPACE_CHECK_NS;
    let mut stop: Option<&str> = None;
    crate::service::ready();
    while stop.is_none() {
        crate::service::beat();
        sleep_until_ns(next_ns);
        next_ns += period_ns;
        if shutdown.requested() {
            stop = Some("a signal (SIGINT or SIGTERM)");
        }
        request_sub.drain(|q: RequestSample| {
            log.record(channel::REQUEST, &q);
            let mut asked = Requests::default();
            asked.note(&q, ProcessKind::Logger);
            if asked.stop {
                stop = Some("a stop request");
            }
            log.report_asked |= asked.report;
        })?;
        log.drain_all(&subs)?;
        if sink.open()
            && let Some(e) = syncer.failed()
        {
            log.stop_writing(&mut sink, &Stop::Sync(e));
        }
        if sink.open() && monotonic_ns() >= next_space_check {
            next_space_check += SPACE_CHECK_NS;
            if let Some(free) = free_mib(&opts.dir)
                && free < lc.min_free_mib
            {
                // The batch and the end record still fit: the minimum is headroom.
                let why = Stop::DiskSpace {
                    free_mib: free,
                    min_free_mib: lc.min_free_mib,
                };
                log.close(&mut sink, &format!("writing stopped: {why}"));
                sink.stop(&why);
            }
        }
        if stop.is_none() {
            log.flush(&mut sink);
        }
        if log.report_asked {
            log.report_asked = false;
            let counters = Counters {
                ticks: log.received[0],
                overruns: 0,
                missed: log.tracks.iter().map(|t| t.missing).sum(),
            };
            status_pub.send(status_sample(
                ProcessKind::Logger,
                SchedPolicy::Other,
                counters,
                &TimingStats::new(),
            ))?;
        }
    }
    // What came in since, then the end record (unless the file is closed already).
    log.drain_all(&subs)?;
    syncer.finish();
    if sink.open() {
        log.close(
            &mut sink,
            &format!("closed cleanly: stopped by {}", stop.unwrap_or("request")),
        );
    } else {
        log.flush(&mut sink); // counts what it drops
    }
    let mut report = log.report(process, &path, &run_id, &sink);
    report.wall_s = start.elapsed().map_or(0.0, |d| d.as_secs_f64());
    report.cpu_s =
        nix::sys::resource::getrusage(nix::sys::resource::UsageWho::RUSAGE_SELF).map_or(0.0, |u| {
            let t = |tv: nix::sys::time::TimeVal| tv.tv_sec() as f64 + tv.tv_usec() as f64 * 1e-6;
            t(u.user_time()) + t(u.system_time())
        });
    tracing::info!(
        path = %path.display(),
        bytes = sink.bytes,
        gaps = ?report.gaps,
        dropped = report.dropped,
        end = report.end_note.as_deref().unwrap_or("none"),
        "run file closed"
    );
    Ok(report)
}

/// Nanoseconds since the Unix epoch.
fn unix_ns(t: SystemTime) -> u64 {
    t.duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

/// Channel names by run-file id, for reports.
fn name(id: u16) -> &'static str {
    record::name(id).unwrap_or("unknown")
}

/// The logger's subscribers to the recorded channels (requests are read apart: they
/// also steer the loop).
struct Subs {
    sensor: crane_ipc::Sub<SensorSample>,
    command: crane_ipc::Sub<CommandSample>,
    verdict: crane_ipc::Sub<SupervisorSample>,
    setpoint: crane_ipc::Sub<SetpointSample>,
    status: crane_ipc::Sub<StatusSample>,
}

/// The batch and the counters.
struct Log {
    batch: Vec<u8>,
    /// Per channel id 1..=6 (index id - 1): records received, ...
    received: [u64; CHANNELS],
    /// ... in the batch, not yet written, ...
    queued: [u64; CHANNELS],
    /// ... written to the file ...
    written: [u64; CHANNELS],
    /// ... and received but not written because writing had stopped.
    dropped: [u64; CHANNELS],
    /// Per tick channel: samples lost according to the gap records in the batch, and
    /// in the file.
    gap_queued: [u64; TICK_CHANNELS],
    gap_written: [u64; TICK_CHANNELS],
    /// Sensor, command, supervisor.
    tracks: [SeqTrack; TICK_CHANNELS],
    ranges: Vec<(String, u64, u64)>,
    /// Whether records still go into the batch (writing has not stopped).
    taking: bool,
    report_asked: bool,
}

impl Log {
    fn new() -> Self {
        Log {
            // 2 s of every channel at 1 kHz, so a batch never reallocates.
            batch: Vec::with_capacity(4 << 20),
            received: [0; CHANNELS],
            queued: [0; CHANNELS],
            written: [0; CHANNELS],
            dropped: [0; CHANNELS],
            gap_queued: [0; TICK_CHANNELS],
            gap_written: [0; TICK_CHANNELS],
            tracks: [SeqTrack::default(); TICK_CHANNELS],
            ranges: Vec::new(),
            taking: true,
            report_asked: false,
        }
    }

    fn record<T: bytemuck::Pod>(&mut self, id: u16, sample: &T) {
        let i = usize::from(id) - 1;
        self.received[i] += 1;
        if self.taking {
            crane_runfile::encode_frame(&mut self.batch, id, record::bytes(sample));
            self.queued[i] += 1;
        } else {
            self.dropped[i] += 1;
        }
    }

    /// A tick channel's sample: its gap first, if any.
    fn tick<T: bytemuck::Pod>(&mut self, id: u16, seq: u64, sample: &T) {
        let from_zero = id == channel::SENSOR;
        let i = usize::from(id) - 1;
        if let Some((from_seq, to_seq)) = self.tracks[i].next(seq, from_zero) {
            if self.taking {
                crane_runfile::encode_gap(
                    &mut self.batch,
                    &GapRecord {
                        channel: id,
                        from_seq,
                        to_seq,
                    },
                );
                self.gap_queued[i] += to_seq - from_seq + 1;
            }
            if self.ranges.len() < REPORTED_RANGES {
                self.ranges.push((name(id).to_string(), from_seq, to_seq));
            }
        }
        self.record(id, sample);
    }

    fn drain_all(&mut self, subs: &Subs) -> Result<(), NodeError> {
        let Subs {
            sensor,
            command,
            verdict,
            setpoint,
            status,
        } = subs;
        sensor.drain(|s| self.tick(channel::SENSOR, s.seq, &s))?;
        command.drain(|c| self.tick(channel::COMMAND, c.seq, &c))?;
        verdict.drain(|v| self.tick(channel::SUPERVISOR, v.seq, &v))?;
        setpoint.drain(|s| self.record(channel::SETPOINT, &s))?;
        status.drain(|s| self.record(channel::STATUS, &s))?;
        Ok(())
    }

    /// The batch is in the file.
    fn commit(&mut self) {
        for i in 0..CHANNELS {
            self.written[i] += self.queued[i];
        }
        for i in 0..TICK_CHANNELS {
            self.gap_written[i] += self.gap_queued[i];
        }
        self.clear();
    }

    /// The batch is not in the file: its records are dropped.
    fn drop_batch(&mut self) {
        for i in 0..CHANNELS {
            self.dropped[i] += self.queued[i];
        }
        self.clear();
    }

    fn clear(&mut self) {
        self.queued = [0; CHANNELS];
        self.gap_queued = [0; TICK_CHANNELS];
        self.batch.clear();
    }

    /// Write the batch; if that fails, stop writing (and try to close the file).
    fn flush<W: Output>(&mut self, sink: &mut Sink<W>) {
        if self.batch.is_empty() {
            return;
        }
        if !sink.open() {
            self.drop_batch();
            return;
        }
        match sink.write(&self.batch) {
            Ok(()) => self.commit(),
            Err(e) => self.stop_writing(sink, &Stop::Write(e)),
        }
    }

    /// Writing has failed: the batch is dropped, the file (cut back to its last whole
    /// record) gets the end record if it still takes it, and nothing more.
    fn stop_writing<W: Output>(&mut self, sink: &mut Sink<W>, why: &Stop) {
        self.drop_batch();
        sink.stop(why);
        self.taking = false;
        let note = format!("writing stopped: {why}");
        let mut end = Vec::new();
        crane_runfile::encode_footer(&mut end, &self.footer(&note));
        if sink.write(&end).is_ok() && sink.out.sync().is_ok() {
            sink.end_note = Some(note);
        }
    }

    /// Write the batch and the end record with `note`, and sync: the file is closed and
    /// takes nothing more.
    fn close<W: Output>(&mut self, sink: &mut Sink<W>, note: &str) {
        if !sink.open() {
            self.drop_batch();
            return;
        }
        // The footer counts the batch: they are written together.
        let footer = self.footer(note);
        let records_end = self.batch.len();
        crane_runfile::encode_footer(&mut self.batch, &footer);
        match sink.write(&self.batch) {
            Ok(()) => {
                self.commit();
                self.taking = false;
                sink.end_note = Some(note.to_string());
                if let Err(e) = sink.out.sync() {
                    sink.stop(&Stop::Sync(e));
                }
            }
            Err(e) => {
                // The batch with the end record failed: drop its frames, then the end
                // record alone.
                self.batch.truncate(records_end);
                self.stop_writing(sink, &Stop::Write(e));
            }
        }
    }

    /// The end record's footer: what is written, and what the batch adds.
    fn footer(&self, note: &str) -> Footer {
        Footer {
            end_unix_ns: unix_ns(SystemTime::now()),
            records: (1..=CHANNELS as u16)
                .map(|id| {
                    let i = usize::from(id) - 1;
                    (id, self.written[i] + self.queued[i])
                })
                .collect(),
            gaps: (1..=TICK_CHANNELS as u16)
                .map(|id| {
                    let i = usize::from(id) - 1;
                    (id, self.gap_written[i] + self.gap_queued[i])
                })
                .collect(),
            note: note.to_string(),
        }
    }

    fn report<W: Output>(
        &self,
        process: &str,
        path: &Path,
        run_id: &str,
        sink: &Sink<W>,
    ) -> LoggerReport {
        let per = |counts: &[u64]| -> BTreeMap<String, u64> {
            (1..=counts.len() as u16)
                .map(|id| (name(id).to_string(), counts[usize::from(id) - 1]))
                .collect()
        };
        let missing: Vec<u64> = self.tracks.iter().map(|t| t.missing).collect();
        let restarts: Vec<u64> = self.tracks.iter().map(|t| t.restarts).collect();
        LoggerReport {
            process: process.to_string(),
            path: path.display().to_string(),
            run_id: run_id.to_string(),
            records: per(&self.written),
            received: per(&self.received),
            dropped_records: per(&self.dropped),
            gaps: per(&missing),
            gap_ranges: self.ranges.clone(),
            restarts: per(&restarts),
            bytes: sink.bytes,
            dropped: self.dropped.iter().sum(),
            write_error: sink.error.clone(),
            end_note: sink.end_note.clone(),
            cpu_s: 0.0,
            wall_s: 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A disk with `room` bytes left: a write takes what fits, then fails with ENOSPC;
    /// cutting the file back frees what it cut.
    struct Disk {
        data: Vec<u8>,
        room: usize,
        syncs: u32,
    }

    impl Disk {
        fn with_preamble(room: usize) -> (Disk, u64) {
            let header = crane_runfile::Header {
                format_version: crane_runfile::FORMAT_VERSION,
                run_id: "test".into(),
                start_unix_ns: 0,
                start_monotonic_ns: 0,
                host: "test".into(),
                git_revision: "test".into(),
                controller: "lqr".into(),
                controller_detail: String::new(),
                config_toml: String::new(),
                channels: record::channels(),
            };
            let data = crane_runfile::encode_preamble(&header);
            let base = data.len() as u64;
            (
                Disk {
                    data,
                    room,
                    syncs: 0,
                },
                base,
            )
        }
    }

    impl Write for Disk {
        fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
            if self.room == 0 && !buf.is_empty() {
                return Err(std::io::Error::from_raw_os_error(28)); // ENOSPC
            }
            let n = buf.len().min(self.room);
            self.data.extend_from_slice(&buf[..n]);
            self.room -= n;
            Ok(n)
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    impl Output for Disk {
        fn truncate(&mut self, len: u64) -> std::io::Result<()> {
            let len = len as usize;
            self.room += self.data.len().saturating_sub(len);
            self.data.truncate(len);
            Ok(())
        }
        fn sync(&mut self) -> std::io::Result<()> {
            self.syncs += 1;
            Ok(())
        }
    }

    fn sensors(log: &mut Log, seqs: std::ops::Range<u64>) {
        for seq in seqs {
            log.tick(
                channel::SENSOR,
                seq,
                &SensorSample {
                    seq,
                    ..SensorSample::default()
                },
            );
        }
    }

    fn report(log: &Log, sink: &Sink<Disk>) -> LoggerReport {
        log.report("crane-logger", Path::new("x.cranerun"), "test", sink)
    }

    #[test]
    fn gaps_and_restarts_are_told_apart() {
        let mut t = SeqTrack::default();
        assert_eq!(t.next(0, true), None);
        assert_eq!(t.next(1, true), None);
        assert_eq!(t.next(5, true), Some((2, 4)));
        assert_eq!(t.next(5, true), None, "a repeated verdict is no gap");
        assert_eq!(t.next(0, true), None, "a restarted publisher");
        assert_eq!((t.missing, t.restarts), (3, 1));
        assert_eq!(
            t.next(1000, true),
            Some((1, 999)),
            "a gap in the new lifetime"
        );
        assert_eq!(
            t.next(3, true),
            Some((0, 2)),
            "restarted, and its first ticks missed"
        );
        assert_eq!((t.missing, t.restarts), (3 + 999 + 3, 2));
        let mut late = SeqTrack::default();
        assert_eq!(late.next(700, true), Some((0, 699)), "joined mid-run");
        let mut commands = SeqTrack::default();
        assert_eq!(
            commands.next(50, false),
            None,
            "a controller that started later"
        );
        assert_eq!(commands.next(60, false), Some((51, 59)));
        assert_eq!(
            commands.next(7, false),
            None,
            "restarted with its I/O process"
        );
    }

    #[test]
    fn every_batch_is_written_at_once_and_the_close_counts_what_is_written() {
        let (disk, base) = Disk::with_preamble(usize::MAX);
        let mut sink = Sink::new(disk, base);
        let mut log = Log::new();
        sensors(&mut log, 0..10);
        log.flush(&mut sink);
        let partial = crane_runfile::read(&sink.out.data).unwrap();
        assert_eq!(partial.channel(channel::SENSOR).count(), 10, "in the file");
        assert!(partial.footer.is_none() && partial.problem.is_none());
        sensors(&mut log, 12..20);
        log.close(&mut sink, "closed cleanly: stopped by a stop request");
        let run = crane_runfile::read(&sink.out.data).unwrap();
        assert!(run.is_closed());
        let footer = run.footer.unwrap();
        assert_eq!(footer.records[0], (channel::SENSOR, 18));
        assert_eq!(footer.gaps[0], (channel::SENSOR, 2));
        assert_eq!(footer.note, "closed cleanly: stopped by a stop request");
        assert_eq!(sink.out.syncs, 1);
        let r = report(&log, &sink);
        assert_eq!(r.records["sensor"], 18);
        assert_eq!(r.received["sensor"], 18);
        assert_eq!(r.dropped, 0);
        assert_eq!(r.end_note.as_deref(), Some(footer.note.as_str()));
    }

    #[test]
    fn stopping_for_disk_space_closes_the_file_and_counts_the_drops_apart() {
        let (disk, base) = Disk::with_preamble(usize::MAX);
        let mut sink = Sink::new(disk, base);
        let mut log = Log::new();
        sensors(&mut log, 0..100);
        log.flush(&mut sink);
        sensors(&mut log, 100..150);
        log.record(channel::SETPOINT, &SetpointSample::default());
        let why = Stop::DiskSpace {
            free_mib: 63,
            min_free_mib: 64,
        };
        log.close(&mut sink, &format!("writing stopped: {why}"));
        sink.stop(&why);
        let closed_at = sink.out.data.len();
        // What comes after is received, counted, and not written.
        sensors(&mut log, 150..400);
        log.record(channel::SETPOINT, &SetpointSample::default());
        log.flush(&mut sink);
        log.close(&mut sink, "closed cleanly: stopped by a stop request");
        assert_eq!(
            sink.out.data.len(),
            closed_at,
            "nothing after the end record"
        );

        let run = crane_runfile::read(&sink.out.data).unwrap();
        assert!(run.is_closed(), "{:?}", run.problem);
        let footer = run.footer.clone().unwrap();
        assert_eq!(
            footer.note,
            "writing stopped: only 63 MiB free, logger.min_free_mib = 64"
        );
        assert_eq!(footer.records[0], (channel::SENSOR, 150));
        assert_eq!(footer.records[3], (channel::SETPOINT, 1));
        assert_eq!(run.channel(channel::SENSOR).count(), 150);
        let r = report(&log, &sink);
        assert_eq!(r.records["sensor"], 150, "written");
        assert_eq!(r.received["sensor"], 400, "received");
        assert_eq!(r.dropped_records["sensor"], 250);
        assert_eq!(r.dropped_records["setpoint"], 1);
        assert_eq!(r.dropped, 251);
        assert_eq!(r.end_note.as_deref(), Some(footer.note.as_str()));
        assert_eq!(
            r.write_error.as_deref(),
            Some("only 63 MiB free, logger.min_free_mib = 64")
        );
    }

    #[test]
    fn a_failed_write_is_cut_back_and_the_end_record_still_goes_in_if_it_fits() {
        let frame = crane_runfile::frame_len(size_of::<SensorSample>());
        // Room for 10 records and then some: the second batch does not fit, whole.
        let (disk, base) = Disk::with_preamble(10 * frame + 600);
        let mut sink = Sink::new(disk, base);
        let mut log = Log::new();
        sensors(&mut log, 0..10);
        log.flush(&mut sink);
        sensors(&mut log, 10..30);
        log.flush(&mut sink);
        let why = sink.error.clone().unwrap();
        assert!(why.contains("No space left on device"), "{why}");
        let run = crane_runfile::read(&sink.out.data).unwrap();
        assert!(run.is_closed(), "no partial frame: {:?}", run.problem);
        let footer = run.footer.unwrap();
        assert!(
            footer.note.starts_with("writing stopped: write failed"),
            "{}",
            footer.note
        );
        assert_eq!(footer.records[0], (channel::SENSOR, 10));
        let r = report(&log, &sink);
        assert_eq!((r.records["sensor"], r.received["sensor"]), (10, 30));
        assert_eq!(r.dropped, 20);
        log.record(channel::SETPOINT, &SetpointSample::default());
        log.flush(&mut sink);
        assert_eq!(report(&log, &sink).dropped, 21, "nothing more is tried");

        // A disk with no room at all: no end record, but no partial frame either.
        let (disk, base) = Disk::with_preamble(frame + 5);
        let mut sink = Sink::new(disk, base);
        let mut log = Log::new();
        sensors(&mut log, 0..3);
        log.flush(&mut sink);
        let run = crane_runfile::read(&sink.out.data).unwrap();
        assert_eq!((run.footer.as_ref(), &run.problem), (None, &None));
        assert_eq!(run.records.len(), 0);
        let r = report(&log, &sink);
        assert_eq!((r.dropped, r.end_note), (3, None));
    }

    #[test]
    fn file_names_carry_the_utc_time_and_the_run_id() {
        let t = UNIX_EPOCH + Duration::from_secs(1_797_293_760); // 2026-12-15T00:16:00Z
        assert_eq!(file_name(t, "ab12"), "20261215T001600Z-ab12.cranerun");
        assert_eq!(default_run_id(123_456_789_000).len(), 8);
    }
}
