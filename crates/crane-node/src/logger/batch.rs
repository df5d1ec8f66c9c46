//! The batch of one drain and the logger's counters: every record received, queued,
//! written or dropped, per channel, and the `seq` of the tick channels tracked for
//! gaps and restarts.

use super::sink::{Output, Sink, Stop};
use super::{LoggerReport, unix_ns};
use crate::error::NodeError;
use crate::record::{self, channel};
use crane_ipc::{
    ActionSample, CommandSample, SensorSample, SetpointSample, StatusSample, SupervisorSample,
};
use crane_runfile::{Footer, GapRecord};
use std::collections::BTreeMap;
use std::path::Path;
use std::time::SystemTime;

/// Bytes the batch holds without reallocating: 2 s of every channel at 1 kHz.
pub(super) const BATCH_CAPACITY: usize = 4 << 20;
/// Gap ranges kept for the report (all are in the file).
const REPORTED_RANGES: usize = 100;
/// Channels recorded: ids 1..=7 (index id - 1).
const CHANNELS: usize = 7;
/// Tick channels, with `seq` tracked: sensor, command, supervisor (ids 1..=3).
const TICK_CHANNELS: usize = 3;

/// `seq` bookkeeping of one tick channel.
#[derive(Debug, Default, Clone, Copy)]
pub(super) struct SeqTrack {
    last: Option<u64>,
    pub(super) missing: u64,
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
    /// The newest `seq` seen.
    pub(super) fn last(&self) -> Option<u64> {
        self.last
    }
}

/// Channel names by run-file id, for reports.
fn name(id: u16) -> &'static str {
    record::name(id).unwrap_or("unknown")
}

/// The logger's subscribers to the recorded channels (requests are read apart: they
/// also steer the loop).
pub(super) struct Subs {
    pub(super) sensor: crane_ipc::Sub<SensorSample>,
    pub(super) command: crane_ipc::Sub<CommandSample>,
    pub(super) verdict: crane_ipc::Sub<SupervisorSample>,
    pub(super) setpoint: crane_ipc::Sub<SetpointSample>,
    pub(super) status: crane_ipc::Sub<StatusSample>,
    pub(super) action: crane_ipc::Sub<ActionSample>,
}

/// The batch and the counters.
pub(super) struct Log {
    batch: Vec<u8>,
    /// Per channel id 1..=7 (index id - 1): records received, ...
    pub(super) received: [u64; CHANNELS],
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
    pub(super) tracks: [SeqTrack; TICK_CHANNELS],
    ranges: Vec<(String, u64, u64)>,
    /// Whether records still go into the batch (writing has not stopped).
    taking: bool,
}

impl Log {
    pub(super) fn new() -> Self {
        Log {
            batch: Vec::with_capacity(BATCH_CAPACITY),
            received: [0; CHANNELS],
            queued: [0; CHANNELS],
            written: [0; CHANNELS],
            dropped: [0; CHANNELS],
            gap_queued: [0; TICK_CHANNELS],
            gap_written: [0; TICK_CHANNELS],
            tracks: [SeqTrack::default(); TICK_CHANNELS],
            ranges: Vec::new(),
            taking: true,
        }
    }

    pub(super) fn record<T: bytemuck::Pod>(&mut self, id: u16, sample: &T) {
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

    pub(super) fn drain_all(&mut self, subs: &Subs) -> Result<(), NodeError> {
        let Subs {
            sensor,
            command,
            verdict,
            setpoint,
            status,
            action,
        } = subs;
        sensor.drain(|s| self.tick(channel::SENSOR, s.seq, &s))?;
        command.drain(|c| self.tick(channel::COMMAND, c.seq, &c))?;
        verdict.drain(|v| self.tick(channel::SUPERVISOR, v.seq, &v))?;
        setpoint.drain(|s| self.record(channel::SETPOINT, &s))?;
        status.drain(|s| self.record(channel::STATUS, &s))?;
        action.drain(|a| self.record(channel::ACTION, &a))?;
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
    pub(super) fn flush<W: Output>(&mut self, sink: &mut Sink<W>) {
        if self.batch.is_empty() {
            return;
        }
        if !sink.open() {
            self.drop_batch();
            return;
        }
        match sink.write(&self.batch) {
            Ok(()) => self.commit(),
            Err(why) => self.stop_writing(sink, &why),
        }
    }

    /// Writing has failed: the batch is dropped, the file (cut back to its last whole
    /// record) gets the end record if it still takes it, and nothing more.
    pub(super) fn stop_writing<W: Output>(&mut self, sink: &mut Sink<W>, why: &Stop) {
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
    pub(super) fn close<W: Output>(&mut self, sink: &mut Sink<W>, note: &str) {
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
            Err(why) => {
                // The batch with the end record failed: drop its frames, then the end
                // record alone.
                self.batch.truncate(records_end);
                self.stop_writing(sink, &why);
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

    pub(super) fn report<W: Output>(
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
            frame_bytes: sink.frame_bytes,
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
    use crane_ipc::channels::{SENSOR, SETPOINT};
    use crane_runfile::{BlockEncoder, Compression};
    use std::io::Write;

    /// A disk with `room` bytes left: a write takes what fits, then fails with ENOSPC;
    /// cutting the file back frees what it cut.
    struct Disk {
        data: Vec<u8>,
        room: usize,
        syncs: u32,
    }

    impl Disk {
        fn with_preamble(room: usize) -> (Disk, u64) {
            Disk::of(room, Compression::None)
        }

        fn of(room: usize, compression: Compression) -> (Disk, u64) {
            let header = crane_runfile::Header {
                format_version: compression.format_version(),
                compression,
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
        let mut sink = Sink::new(disk, base, None);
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
        assert_eq!(r.records[SENSOR.name], 18);
        assert_eq!(r.received[SENSOR.name], 18);
        assert_eq!(r.dropped, 0);
        assert_eq!(r.end_note.as_deref(), Some(footer.note.as_str()));
    }

    #[test]
    fn stopping_for_disk_space_closes_the_file_and_counts_the_drops_apart() {
        let (disk, base) = Disk::with_preamble(usize::MAX);
        let mut sink = Sink::new(disk, base, None);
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
        assert_eq!(r.records[SENSOR.name], 150, "written");
        assert_eq!(r.received[SENSOR.name], 400, "received");
        assert_eq!(r.dropped_records[SENSOR.name], 250);
        assert_eq!(r.dropped_records[SETPOINT.name], 1);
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
        let mut sink = Sink::new(disk, base, None);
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
        assert_eq!((r.records[SENSOR.name], r.received[SENSOR.name]), (10, 30));
        assert_eq!(r.dropped, 20);
        log.record(channel::SETPOINT, &SetpointSample::default());
        log.flush(&mut sink);
        assert_eq!(report(&log, &sink).dropped, 21, "nothing more is tried");

        // A disk with no room at all: no end record, but no partial frame either.
        let (disk, base) = Disk::with_preamble(frame + 5);
        let mut sink = Sink::new(disk, base, None);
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
    fn compressed_batches_go_in_as_one_block_each_and_read_back() {
        let (disk, base) = Disk::of(usize::MAX, Compression::Zstd);
        let blocks = BlockEncoder::new(3, BATCH_CAPACITY).unwrap();
        let mut sink = Sink::new(disk, base, Some(blocks));
        let mut log = Log::new();
        sensors(&mut log, 0..500);
        log.flush(&mut sink);
        let first = sink.out.data.len();
        sensors(&mut log, 500..1000);
        log.close(&mut sink, "closed cleanly: stopped by a stop request");
        assert!(
            sink.bytes * 2 < sink.frame_bytes,
            "{} bytes on disk for {} bytes of frames",
            sink.bytes,
            sink.frame_bytes
        );
        let run = crane_runfile::read(&sink.out.data).unwrap();
        assert!(run.is_closed(), "{:?}", run.problem);
        assert_eq!(run.header.compression, Compression::Zstd);
        let sensors: Vec<_> = run.channel(channel::SENSOR).collect();
        assert_eq!(sensors.len(), 1000);
        assert_eq!((sensors[0].offset, sensors[0].in_block), (base, Some(0)));
        assert_eq!(sensors[999].offset, first as u64, "the second block");
        let last: SensorSample = record::decode(&sensors[999].payload).unwrap();
        assert_eq!(last.seq, 999);
        assert_eq!(report(&log, &sink).frame_bytes, sink.frame_bytes);
    }

    #[test]
    fn a_failed_compressed_write_is_cut_back_and_the_end_record_goes_in_as_its_own_block() {
        let (disk, base) = Disk::of(usize::MAX, Compression::Zstd);
        let blocks = BlockEncoder::new(3, BATCH_CAPACITY).unwrap();
        let mut sink = Sink::new(disk, base, Some(blocks));
        let mut log = Log::new();
        sensors(&mut log, 0..100);
        log.flush(&mut sink);
        // Room for a part of the next block, and for the end record's alone.
        sink.out.room = 400;
        sensors(&mut log, 100..2000);
        log.flush(&mut sink);
        let run = crane_runfile::read(&sink.out.data).unwrap();
        assert!(run.is_closed(), "no partial block: {:?}", run.problem);
        assert_eq!(run.channel(channel::SENSOR).count(), 100);
        let note = run.footer.unwrap().note;
        assert!(note.starts_with("writing stopped: write failed"), "{note}");
        assert_eq!(report(&log, &sink).dropped, 1900);
    }
}
