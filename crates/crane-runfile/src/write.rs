//! The checking writer over any `std::io::Write`.

use std::io::Write;

use crate::block::BlockEncoder;
use crate::error::RunFileError;
use crate::format::{
    ChannelInfo, Compression, Footer, Header, encode_footer, encode_frame, encode_gap,
    encode_preamble, frame_len,
};
use crate::gap::{GAP_RECORD_LEN, GapRecord};

/// The zstd level of [`Writer`]'s blocks, and the logger's default.
pub const DEFAULT_ZSTD_LEVEL: i32 = 3;
/// Bytes of frames [`Writer`] gathers into one zstd block (about 150 ms of the rig).
pub const WRITER_BLOCK_LEN: usize = 64 * 1024;

/// A writer over any `std::io::Write`, for callers that do not batch by hand.
///
/// For an uncompressed header each call writes whole frames with `write_all`; wrap a
/// file in a `std::io::BufWriter` to batch the system calls. For a compressed one
/// (`Compression::Zstd`) the frames are gathered and written as one zstd block (at
/// [`DEFAULT_ZSTD_LEVEL`]) each [`WRITER_BLOCK_LEN`] bytes, and at `flush` and `finish`.
/// After a failed write the output may end in a partial frame, so the writer refuses
/// every later call with `RunFileError::Failed` (the file then reads back to its last
/// whole record).
#[derive(Debug)]
pub struct Writer<W: Write> {
    out: W,
    channels: Vec<ChannelInfo>,
    /// Records written, per entry of `channels`.
    records: Vec<u64>,
    /// Samples lost, per entry of `channels`.
    lost: Vec<u64>,
    /// Frames not yet written: one at a time uncompressed, a block's worth compressed.
    scratch: Vec<u8>,
    /// The compressor, for a compressed header.
    blocks: Option<BlockEncoder>,
    failed: bool,
}

impl<W: Write> Writer<W> {
    /// Checks `header` (`Header::validate`) and writes the preamble.
    pub fn new(mut out: W, header: &Header) -> Result<Self, RunFileError> {
        header.validate()?;
        let blocks = match header.compression {
            Compression::None => None,
            Compression::Zstd => Some(BlockEncoder::new(DEFAULT_ZSTD_LEVEL, WRITER_BLOCK_LEN)?),
        };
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
            scratch: Vec::with_capacity(frame_len(largest).max(if blocks.is_some() {
                WRITER_BLOCK_LEN + frame_len(largest)
            } else {
                0
            })),
            blocks,
            failed: false,
        })
    }

    fn index(&self, channel: u16) -> Result<usize, RunFileError> {
        self.channels
            .iter()
            .position(|c| c.id == channel)
            .ok_or(RunFileError::UnknownChannel { channel })
    }

    /// Writes the frames gathered: at once uncompressed; compressed, once they fill a
    /// block, or with `whole` (`flush`, `finish`) whatever there is.
    fn emit(&mut self, whole: bool) -> Result<(), RunFileError> {
        if self.failed {
            return Err(RunFileError::Failed);
        }
        let result = match &mut self.blocks {
            None => self
                .out
                .write_all(&self.scratch)
                .map_err(RunFileError::from),
            Some(_) if self.scratch.is_empty() => Ok(()),
            Some(_) if !whole && self.scratch.len() < WRITER_BLOCK_LEN => return Ok(()),
            Some(blocks) => blocks
                .encode(&self.scratch)
                .and_then(|block| Ok(self.out.write_all(block)?)),
        };
        self.scratch.clear();
        if result.is_err() {
            self.failed = true;
        }
        result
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
        self.emit(false)?;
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
        self.emit(false)?;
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

    /// Writes what is gathered (as a block, compressed) and flushes the output (the
    /// file stays open: a reader sees it as "not closed").
    pub fn flush(&mut self) -> Result<(), RunFileError> {
        self.emit(true)?;
        Ok(self.out.flush()?)
    }

    /// Writes the end record with `footer`, flushes, and returns the output.
    pub fn finish(mut self, footer: &Footer) -> Result<W, RunFileError> {
        encode_footer(&mut self.scratch, footer);
        self.emit(true)?;
        self.out.flush()?;
        Ok(self.out)
    }
}
