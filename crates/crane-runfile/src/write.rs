//! The checking writer over any `std::io::Write`.

use std::io::Write;

use crate::error::RunFileError;
use crate::format::{
    ChannelInfo, Footer, Header, encode_footer, encode_frame, encode_gap, encode_preamble,
    frame_len,
};
use crate::gap::{GAP_RECORD_LEN, GapRecord};

/// A writer over any `std::io::Write`, for callers that do not batch by hand.
///
/// Each call writes whole frames with `write_all`; wrap a file in a `std::io::BufWriter` to
/// batch the system calls. After a failed write the output may end in a partial frame, so
/// the writer refuses every later call with `RunFileError::Failed` (the file then reads
/// back to its last whole record).
#[derive(Debug)]
pub struct Writer<W: Write> {
    out: W,
    channels: Vec<ChannelInfo>,
    /// Records written, per entry of `channels`.
    records: Vec<u64>,
    /// Samples lost, per entry of `channels`.
    lost: Vec<u64>,
    scratch: Vec<u8>,
    failed: bool,
}

impl<W: Write> Writer<W> {
    /// Checks `header` (`Header::validate`) and writes the preamble.
    pub fn new(mut out: W, header: &Header) -> Result<Self, RunFileError> {
        header.validate()?;
        out.write_all(&encode_preamble(header))?;
        let largest = header
            .channels
            .iter()
            .map(|c| c.record_size as usize)
            .max()
            .unwrap_or(0)
            .max(GAP_RECORD_LEN);
        Ok(Writer {
            out,
            channels: header.channels.clone(),
            records: vec![0; header.channels.len()],
            lost: vec![0; header.channels.len()],
            scratch: Vec::with_capacity(frame_len(largest)),
            failed: false,
        })
    }

    fn index(&self, channel: u16) -> Result<usize, RunFileError> {
        self.channels
            .iter()
            .position(|c| c.id == channel)
            .ok_or(RunFileError::UnknownChannel { channel })
    }

    fn emit(&mut self) -> Result<(), RunFileError> {
        if self.failed {
            return Err(RunFileError::Failed);
        }
        let result = self.out.write_all(&self.scratch);
        self.scratch.clear();
        if result.is_err() {
            self.failed = true;
        }
        Ok(result?)
    }

    /// Writes one record; `channel` must be declared in the header and `payload` must be
    /// its record size.
    pub fn record(&mut self, channel: u16, payload: &[u8]) -> Result<(), RunFileError> {
        let i = self.index(channel)?;
        let info = &self.channels[i];
        if payload.len() != info.record_size as usize {
            return Err(RunFileError::WrongSize {
                channel,
                name: info.name.clone(),
                expected: info.record_size,
                got: payload.len(),
            });
        }
        encode_frame(&mut self.scratch, channel, payload);
        self.emit()?;
        self.records[i] += 1;
        Ok(())
    }

    /// Writes a gap record; its channel must be declared and `from_seq <= to_seq`.
    pub fn gap(&mut self, gap: &GapRecord) -> Result<(), RunFileError> {
        let i = self.index(gap.channel)?;
        if gap.from_seq > gap.to_seq {
            return Err(RunFileError::InvalidGap {
                channel: gap.channel,
                from_seq: gap.from_seq,
                to_seq: gap.to_seq,
            });
        }
        encode_gap(&mut self.scratch, gap);
        self.emit()?;
        self.lost[i] = self.lost[i].saturating_add(gap.lost());
        Ok(())
    }

    /// A footer with the counts of what this writer wrote: records and samples lost per
    /// declared channel, in header order.
    pub fn footer(&self, end_unix_ns: u64, note: impl Into<String>) -> Footer {
        Footer {
            end_unix_ns,
            records: self
                .channels
                .iter()
                .map(|c| c.id)
                .zip(self.records.iter().copied())
                .collect(),
            gaps: self
                .channels
                .iter()
                .map(|c| c.id)
                .zip(self.lost.iter().copied())
                .collect(),
            note: note.into(),
        }
    }

    /// The output, e.g. to look at what was written so far.
    pub fn get_ref(&self) -> &W {
        &self.out
    }

    /// Flushes the output (the file stays open: a reader sees it as "not closed").
    pub fn flush(&mut self) -> Result<(), RunFileError> {
        if self.failed {
            return Err(RunFileError::Failed);
        }
        Ok(self.out.flush()?)
    }

    /// Writes the end record with `footer`, flushes, and returns the output.
    pub fn finish(mut self, footer: &Footer) -> Result<W, RunFileError> {
        encode_footer(&mut self.scratch, footer);
        self.emit()?;
        self.out.flush()?;
        Ok(self.out)
    }
}
