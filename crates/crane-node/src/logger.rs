//! The logger process loop: every channel into one run file (docs/run-file.md).
//!
//! The logger is never in the safety chain: it only subscribes, with buffers of 2 s of
//! ticks on the tick channels, so a disk that stalls for a second costs nothing but
//! time, and the publishers never wait for it (safe overflow: a logger too slow for
//! longer loses the oldest samples, which it sees as gaps). It runs as SCHED_OTHER.
//!
//! Every 10 ms it drains all channels into one batch (frames encoded into a
//! pre-allocated buffer) and looks at requests; every `flush_interval_ms` it writes the
//! batch with one `write`. Draining that often keeps up with a lockstep run, which
//! ticks far faster than 1 kHz (2048 samples in 10 ms).
//! Gaps in `seq` on the tick channels are counted, recorded in the file as gap records
//! and reported; a `seq` that goes backwards (a restarted publisher) is counted as a
//! restart. When the disk fills up (a write fails, or free space falls below
//! `logger.min_free_mib`) it stops writing and says so, keeps draining so it can report
//! how many records it dropped, and leaves the file readable up to its last whole
//! record. On exit (stop request, SIGINT, SIGTERM) it writes what it holds and the end
//! record, and syncs the file.

use crate::common::{Counters, NodeError, join, status_sample};
use crate::record::{self, channel};
use crane_config::Config;
use crane_ipc::{
    CommandSample, RequestSample, SensorSample, SetpointSample, StatusSample, SupervisorSample,
    drain, process_kind, request_kind, send,
};
use crane_runfile::{Footer, GapRecord};
use crane_tick::{SchedPolicy, Shutdown, TimingStats, monotonic_ns, sleep_until_ns};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

/// Gap ranges kept for the report (all are in the file).
const REPORTED_RANGES: usize = 100;
/// How often the channels are drained, ns.
const DRAIN_NS: u64 = 10_000_000;
/// How often free space is looked at, ns.
const SPACE_CHECK_NS: u64 = 1_000_000_000;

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
    /// Records written, per channel.
    pub records: BTreeMap<String, u64>,
    /// Samples missing (gaps in `seq`), per tick channel.
    pub gaps: BTreeMap<String, u64>,
    /// The first gaps: channel, first and last missing `seq`.
    pub gap_ranges: Vec<(String, u64, u64)>,
    /// Times `seq` went backwards (a restarted publisher), per channel.
    pub restarts: BTreeMap<String, u64>,
    /// Bytes written.
    pub bytes: u64,
    /// Records received but not written because writing had stopped.
    pub dropped: u64,
    /// Why writing stopped, if it did.
    pub write_error: Option<String>,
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

/// The file and whether it still takes writes.
struct Sink<W: Write> {
    out: W,
    bytes: u64,
    error: Option<String>,
}

impl<W: Write> Sink<W> {
    /// Write a batch; `false` if writing has stopped (now or before).
    fn write(&mut self, batch: &[u8]) -> bool {
        if self.error.is_some() {
            return false;
        }
        match self.out.write_all(batch) {
            Ok(()) => {
                self.bytes += batch.len() as u64;
                true
            }
            Err(e) => {
                self.stop(format!("write failed: {e}"));
                false
            }
        }
    }

    fn stop(&mut self, why: String) {
        if self.error.is_none() {
            tracing::error!("the run file takes no more records: {why}");
            self.error = Some(why);
        }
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
    /// `from_zero`, a first `seq` above 0 is a gap too (the sensor channel: a logger
    /// started or restarted after the I/O process lacks the ticks before it).
    fn next(&mut self, seq: u64, from_zero: bool) -> Option<(u64, u64)> {
        let gap = match self.last {
            None if from_zero && seq > 0 => Some((0, seq - 1)),
            Some(l) if seq > l + 1 => Some((l + 1, seq - 1)),
            Some(l) if seq < l => {
                self.restarts += 1;
                None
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
    let process = process_kind::name(process_kind::LOGGER);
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
    let start_unix_ns = start
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64);
    let run_id = opts
        .run_id
        .clone()
        .unwrap_or_else(|| default_run_id(start_unix_ns));
    let path = opts.dir.join(file_name(start, &run_id));

    let (rig, _cleanup) = join(&rt.service_prefix, process)?;
    let sensor_sub = rig.sensor()?.subscriber(crane_ipc::channels::TICK_BUFFER)?;
    let command_sub = rig
        .command()?
        .subscriber(crane_ipc::channels::TICK_BUFFER)?;
    let verdict_sub = rig
        .supervisor()?
        .subscriber(crane_ipc::channels::TICK_BUFFER)?;
    let setpoint_sub = rig.setpoint()?.subscriber(16)?;
    let request_sub = rig.request()?.subscriber(16)?;
    let status_sub = rig.status()?.subscriber(64)?;
    let subs = Subs {
        sensor: sensor_sub,
        command: command_sub,
        verdict: verdict_sub,
        setpoint: setpoint_sub,
        status: status_sub,
    };
    let status_pub = rig.status()?.publisher(&rig)?;

    let header = record::header(config, &run_id, start_unix_ns, monotonic_ns());
    let mut file = File::create_new(&path).map_err(|e| io("cannot create", &path, e))?;
    file.write_all(&crane_runfile::encode_preamble(&header))
        .map_err(|e| io("cannot write", &path, e))?;
    let mut sink = Sink {
        out: file,
        bytes: 0,
        error: None,
    };
    tracing::info!(
        prefix = rt.service_prefix,
        path = %path.display(),
        "{process} running, SCHED_OTHER (not in the safety chain)"
    );

    let mut log = Log::new();
    let flush_ns = u64::from(lc.flush_interval_ms) * 1_000_000;
    let period_ns = DRAIN_NS.min(flush_ns);
    let mut next_ns = monotonic_ns() + period_ns;
    let mut next_flush = monotonic_ns() + flush_ns;
    let mut next_space_check = monotonic_ns() + SPACE_CHECK_NS;
    let mut stop = false;
    crate::service::ready();
    while !stop {
        crate::service::beat();
        sleep_until_ns(next_ns);
        next_ns += period_ns;
        stop = shutdown.requested();
        drain("request", &request_sub, |q: RequestSample| {
            log.record(channel::REQUEST, &q);
            let for_me = q.target_process == 0 || q.target_process == process_kind::LOGGER;
            if for_me && q.kind == request_kind::STOP {
                stop = true;
            }
            if for_me && q.kind == request_kind::REPORT {
                log.report_asked = true;
            }
        })?;
        log.drain_all(&subs)?;
        if monotonic_ns() >= next_space_check {
            next_space_check += SPACE_CHECK_NS;
            if let Some(free) = free_mib(&opts.dir)
                && free < lc.min_free_mib
            {
                sink.stop(format!(
                    "only {free} MiB free, logger.min_free_mib = {}",
                    lc.min_free_mib
                ));
            }
        }
        if monotonic_ns() >= next_flush || stop {
            next_flush += flush_ns;
            log.flush(&mut sink);
        }
        if log.report_asked {
            log.report_asked = false;
            let counters = Counters {
                ticks: log.written[0],
                overruns: 0,
                missed: log.tracks.iter().map(|t| t.missing).sum(),
            };
            send(
                "status",
                &status_pub,
                status_sample(
                    process_kind::LOGGER,
                    SchedPolicy::Other,
                    counters,
                    &TimingStats::new(),
                ),
            )?;
        }
    }
    // What came in since, then the end record.
    log.drain_all(&subs)?;
    let footer = log.footer(start_unix_ns, &sink);
    crane_runfile::encode_footer(&mut log.batch, &footer);
    log.flush(&mut sink);
    if sink.error.is_none()
        && let Err(e) = sink.out.sync_all()
    {
        sink.stop(format!("sync failed: {e}"));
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
        "run file closed"
    );
    Ok(report)
}

/// Channel names by run-file id, for reports.
fn name(id: u16) -> &'static str {
    match id {
        channel::SENSOR => "sensor",
        channel::COMMAND => "command",
        channel::SUPERVISOR => "supervisor",
        channel::SETPOINT => "setpoint",
        channel::REQUEST => "request",
        channel::STATUS => "status",
        _ => "unknown",
    }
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
    /// Records written or waiting, per channel id 1..=6 (index id - 1).
    written: [u64; 6],
    /// Sensor, command, supervisor.
    tracks: [SeqTrack; 3],
    ranges: Vec<(String, u64, u64)>,
    dropped: u64,
    report_asked: bool,
}

impl Log {
    fn new() -> Self {
        Log {
            // 2 s of every channel at 1 kHz, so a batch never reallocates.
            batch: Vec::with_capacity(4 << 20),
            written: [0; 6],
            tracks: [SeqTrack::default(); 3],
            ranges: Vec::new(),
            dropped: 0,
            report_asked: false,
        }
    }

    fn record<T: bytemuck::Pod>(&mut self, id: u16, sample: &T) {
        crane_runfile::encode_frame(&mut self.batch, id, record::bytes(sample));
        self.written[usize::from(id) - 1] += 1;
    }

    /// A tick channel's sample: its gap first, if any.
    fn tick<T: bytemuck::Pod>(&mut self, id: u16, seq: u64, sample: &T) {
        let from_zero = id == channel::SENSOR;
        if let Some((from_seq, to_seq)) = self.tracks[usize::from(id) - 1].next(seq, from_zero) {
            crane_runfile::encode_gap(
                &mut self.batch,
                &GapRecord {
                    channel: id,
                    from_seq,
                    to_seq,
                },
            );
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
        drain("sensor", sensor, |s| self.tick(channel::SENSOR, s.seq, &s))?;
        drain("command", command, |c| {
            self.tick(channel::COMMAND, c.seq, &c)
        })?;
        drain("supervisor", verdict, |v| {
            self.tick(channel::SUPERVISOR, v.seq, &v)
        })?;
        drain("setpoint", setpoint, |s| self.record(channel::SETPOINT, &s))?;
        drain("status", status, |s| self.record(channel::STATUS, &s))?;
        Ok(())
    }

    /// Write the batch (or count it as dropped when writing has stopped).
    fn flush<W: Write>(&mut self, sink: &mut Sink<W>) {
        if self.batch.is_empty() {
            return;
        }
        if !sink.write(&self.batch) {
            self.dropped += count_frames(&self.batch);
        }
        self.batch.clear();
    }

    fn footer<W: Write>(&self, _start_unix_ns: u64, sink: &Sink<W>) -> Footer {
        let end_unix_ns = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos() as u64);
        Footer {
            end_unix_ns,
            records: (1..=6u16)
                .map(|id| (id, self.written[usize::from(id) - 1]))
                .collect(),
            gaps: (1..=3u16)
                .map(|id| (id, self.tracks[usize::from(id) - 1].missing))
                .collect(),
            note: match &sink.error {
                None => "closed cleanly".to_string(),
                Some(e) => format!("writing stopped: {e}"),
            },
        }
    }

    fn report<W: Write>(
        &self,
        process: &str,
        path: &Path,
        run_id: &str,
        sink: &Sink<W>,
    ) -> LoggerReport {
        let per = |f: &dyn Fn(usize) -> u64, n: u16| -> BTreeMap<String, u64> {
            (1..=n)
                .map(|id| (name(id).to_string(), f(usize::from(id) - 1)))
                .collect()
        };
        LoggerReport {
            process: process.to_string(),
            path: path.display().to_string(),
            run_id: run_id.to_string(),
            records: per(&|i| self.written[i], 6),
            gaps: per(&|i| self.tracks[i].missing, 3),
            gap_ranges: self.ranges.clone(),
            restarts: per(&|i| self.tracks[i].restarts, 3),
            bytes: sink.bytes,
            dropped: self.dropped,
            write_error: sink.error.clone(),
            cpu_s: 0.0,
            wall_s: 0.0,
        }
    }
}

/// Frames in a batch this process encoded (walking the length fields).
fn count_frames(batch: &[u8]) -> u64 {
    let mut n = 0;
    let mut at = 0;
    while at + 12 <= batch.len() {
        let len = u32::from_le_bytes([batch[at + 8], batch[at + 9], batch[at + 10], batch[at + 11]])
            as usize;
        at += crane_runfile::frame_len(len);
        n += 1;
    }
    n
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaps_and_restarts_are_told_apart() {
        let mut t = SeqTrack::default();
        assert_eq!(t.next(0, true), None);
        assert_eq!(t.next(1, true), None);
        assert_eq!(t.next(5, true), Some((2, 4)));
        assert_eq!(t.next(5, true), None, "a repeated verdict is no gap");
        assert_eq!(t.next(0, true), None, "a restarted publisher");
        assert_eq!((t.missing, t.restarts), (3, 1));
        let mut late = SeqTrack::default();
        assert_eq!(late.next(700, true), Some((0, 699)), "joined mid-run");
        let mut commands = SeqTrack::default();
        assert_eq!(
            commands.next(50, false),
            None,
            "a controller that started later"
        );
    }

    #[test]
    fn a_full_disk_stops_writing_and_counts_what_is_dropped() {
        struct Full;
        impl Write for Full {
            fn write(&mut self, _: &[u8]) -> std::io::Result<usize> {
                Err(std::io::Error::from_raw_os_error(28)) // ENOSPC
            }
            fn flush(&mut self) -> std::io::Result<()> {
                Ok(())
            }
        }
        let mut sink = Sink {
            out: Full,
            bytes: 0,
            error: None,
        };
        let mut log = Log::new();
        for seq in 0..10 {
            log.tick(
                channel::SENSOR,
                seq,
                &SensorSample {
                    seq,
                    ..SensorSample::default()
                },
            );
        }
        log.flush(&mut sink);
        assert_eq!(log.dropped, 10);
        let why = sink.error.clone().unwrap();
        assert!(why.contains("No space left on device"), "{why}");
        log.record(channel::SETPOINT, &SetpointSample::default());
        log.flush(&mut sink);
        assert_eq!(log.dropped, 11, "nothing more is tried");
    }

    #[test]
    fn file_names_carry_the_utc_time_and_the_run_id() {
        let t = UNIX_EPOCH + std::time::Duration::from_secs(1_797_293_760); // 2026-12-15T00:16:00Z
        assert_eq!(file_name(t, "ab12"), "20261215T001600Z-ab12.cranerun");
        assert_eq!(default_run_id(123_456_789_000).len(), 8);
    }
}
