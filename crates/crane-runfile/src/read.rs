//! Reading: the preamble, the streaming frame reader, and the whole-file reader.

use std::collections::BTreeMap;

use crate::block::BlockDecoder;
use crate::error::{ImplausibleGap, ReadProblem, RunFileError};
use crate::format::{
    BLOCK_CHANNEL, BLOCK_PREFIX_LEN, ChannelInfo, Compression, END_CHANNEL, FORMAT_VERSION_BLOCKS,
    FORMAT_VERSION_PLAIN, FRAME_OVERHEAD, FRAME_SYNC, Footer, GAP_CHANNEL, Header, MAGIC,
    PREAMBLE_FIXED_LEN, RESERVED_CHANNELS,
};
use crate::gap::{GAP_RECORD_LEN, GapRecord};

/// One record read back.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Record {
    /// The channel id, declared in the header.
    pub channel: u16,
    /// Byte offset of its frame in the file; for a record in a zstd block, of the
    /// block's frame.
    pub offset: u64,
    /// For a record in a zstd block, the byte offset of its frame in the decompressed
    /// block.
    pub in_block: Option<u64>,
    /// The payload, the channel's record size in bytes.
    pub payload: Vec<u8>,
}

impl Record {
    /// Its place in the file, ordered as the frames are.
    fn place(&self) -> (u64, Option<u64>) {
        (self.offset, self.in_block)
    }
}

/// One gap record read back, with its place in the file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Gap {
    /// Byte offset of its frame in the file; for a gap record in a zstd block, of the
    /// block's frame.
    pub offset: u64,
    /// For a gap record in a zstd block, the byte offset of its frame in the
    /// decompressed block.
    pub in_block: Option<u64>,
    /// The lost samples.
    pub record: GapRecord,
}

impl Gap {
    /// Its place in the file, ordered as the frames are.
    fn place(&self) -> (u64, Option<u64>) {
        (self.offset, self.in_block)
    }
}

/// A record's place in its channel's numbering, for checking gap records
/// ([`RunFile::check_gaps`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Sequenced {
    /// The record's sequence number in its channel.
    pub seq: u64,
    /// The time the record stands for, ns, on the clock of [`GapBounds::end_ns`]; its
    /// channel's `seq` advances by at most one per [`GapBounds::min_tick_ns`] of it.
    pub at_ns: u64,
}

/// What bounds the gap records of a run: how its records are numbered, and how fast the
/// numbers can grow ([`RunFile::check_gaps`]; the format itself does not know where a
/// payload keeps its sequence number).
#[derive(Debug, Clone, Copy)]
pub struct GapBounds<F> {
    /// A record's sequence number and time; `None` for records of channels that are not
    /// numbered.
    pub seq_of: F,
    /// The latest time any sample of the run can have, ns (e.g. the end of the run plus
    /// a margin).
    pub end_ns: u64,
    /// The shortest time between two consecutive sequence numbers of a channel, ns; 0
    /// checks gaps against the neighbouring records only.
    pub min_tick_ns: u64,
}

/// A whole run file, read back.
#[derive(Debug, Clone, PartialEq)]
pub struct RunFile {
    /// The header.
    pub header: Header,
    /// The channel records, in file order.
    pub records: Vec<Record>,
    /// The gap records, in file order (those [`RunFile::check_gaps`] found implausible
    /// are moved to `implausible_gaps`).
    pub gaps: Vec<Gap>,
    /// Gap records whose frames are whole and correct but whose ranges cannot be true,
    /// in file order: damage, not counted as lost samples. Empty until
    /// [`RunFile::check_gaps`] runs.
    pub implausible_gaps: Vec<ImplausibleGap>,
    /// The footer; `None` if the file was not closed (a crash, or still being written) or
    /// its end record is damaged.
    pub footer: Option<Footer>,
    /// What stopped the reading before the end of the file, if anything.
    pub problem: Option<ReadProblem>,
}

impl RunFile {
    /// Records of one channel, in file order.
    pub fn channel(&self, id: u16) -> impl Iterator<Item = &Record> {
        self.records.iter().filter(move |r| r.channel == id)
    }

    /// The declared channel with this name.
    pub fn channel_info(&self, name: &str) -> Option<&ChannelInfo> {
        self.header.channels.iter().find(|c| c.name == name)
    }

    /// Whether the file ends with its end record (closed cleanly, nothing damaged after).
    pub fn is_closed(&self) -> bool {
        self.footer.is_some() && self.problem.is_none()
    }

    /// Per declared channel, in header order: `(channel id, records read)`.
    pub fn record_counts(&self) -> Vec<(u16, u64)> {
        self.header
            .channels
            .iter()
            .map(|c| (c.id, self.channel(c.id).count() as u64))
            .collect()
    }

    /// Per declared channel, in header order: `(channel id, samples lost)` according to
    /// the gap records read.
    pub fn lost_samples(&self) -> Vec<(u16, u64)> {
        self.header
            .channels
            .iter()
            .map(|c| {
                let lost = self
                    .gaps
                    .iter()
                    .filter(|g| g.record.channel == c.id)
                    .fold(0u64, |sum, g| sum.saturating_add(g.record.lost()));
                (c.id, lost)
            })
            .collect()
    }

    /// Moves the gap records whose ranges cannot be true from `gaps` to
    /// `implausible_gaps`, and returns how many it moved. A gap of channel `c` is
    /// implausible when
    ///
    /// - it ends at or after the `seq` of `c`'s next record in the file (a gap is
    ///   written just before the record whose `seq` revealed it, so it ends before that
    ///   `seq`, and no more samples can be missing before a record than its `seq`); or
    /// - with `min_tick_ns > 0`, it ends beyond the `seq` that `c` can have reached by
    ///   `end_ns`: the `seq` of `c`'s record before the gap plus one per `min_tick_ns`
    ///   from that record's time to `end_ns`, plus one; without a record before it, one
    ///   per `min_tick_ns` from 0 to `end_ns` (the numbering starts at 0, at a time of 0
    ///   or later).
    ///
    /// A backwards range is not checked here: it makes its frame corrupt when reading.
    pub fn check_gaps<F>(&mut self, bounds: &GapBounds<F>) -> usize
    where
        F: Fn(&Record) -> Option<Sequenced>,
    {
        // The neighbours of each gap on its channel: the record before it (forward
        // pass) and the record after it (backward pass).
        let mut before: Vec<Option<Sequenced>> = Vec::with_capacity(self.gaps.len());
        let mut last: BTreeMap<u16, Sequenced> = BTreeMap::new();
        let mut records = self.records.iter().peekable();
        for g in &self.gaps {
            while let Some(r) = records.next_if(|r| r.place() < g.place()) {
                if let Some(s) = (bounds.seq_of)(r) {
                    last.insert(r.channel, s);
                }
            }
            before.push(last.get(&g.record.channel).copied());
        }
        type Place = (u64, Option<u64>);
        let mut after: Vec<Option<(Place, Sequenced)>> = vec![None; self.gaps.len()];
        let mut next: BTreeMap<u16, (Place, Sequenced)> = BTreeMap::new();
        let mut records = self.records.iter().rev().peekable();
        for (i, g) in self.gaps.iter().enumerate().rev() {
            while let Some(r) = records.next_if(|r| r.place() > g.place()) {
                if let Some(s) = (bounds.seq_of)(r) {
                    next.insert(r.channel, (r.place(), s));
                }
            }
            after[i] = next.get(&g.record.channel).copied();
        }
        let mut kept = Vec::with_capacity(self.gaps.len());
        let mut moved = 0;
        for ((g, before), after) in self.gaps.drain(..).zip(before).zip(after) {
            let damage = match after {
                Some(((next_offset, next_in_block), n)) if g.record.to_seq >= n.seq => {
                    Some(ImplausibleGap::PastNextRecord {
                        offset: g.offset,
                        in_block: g.in_block,
                        gap: g.record,
                        next_offset,
                        next_in_block,
                        next_seq: n.seq,
                    })
                }
                _ if bounds.min_tick_ns > 0 => {
                    let most = match before {
                        Some(b) => b
                            .seq
                            .saturating_add(
                                bounds.end_ns.saturating_sub(b.at_ns) / bounds.min_tick_ns,
                            )
                            .saturating_add(1),
                        None => bounds.end_ns / bounds.min_tick_ns,
                    };
                    (g.record.to_seq > most).then_some(ImplausibleGap::BeyondRun {
                        offset: g.offset,
                        in_block: g.in_block,
                        gap: g.record,
                        most,
                    })
                }
                _ => None,
            };
            match damage {
                Some(d) => {
                    self.implausible_gaps.push(d);
                    moved += 1;
                }
                None => kept.push(g),
            }
        }
        self.gaps = kept;
        moved
    }
}

/// Reads the preamble: the header, and the byte offset of the first frame.
///
/// `Err` if the preamble is unusable: bad magic, unsupported version, the file ends
/// inside it, header checksum mismatch, header JSON invalid, or an invalid channel table.
pub fn read_preamble(bytes: &[u8]) -> Result<(Header, usize), RunFileError> {
    let short = |needed: usize| RunFileError::ShortPreamble {
        needed: needed as u64,
        available: bytes.len() as u64,
    };
    let magic_len = bytes.len().min(MAGIC.len());
    if bytes[..magic_len] != MAGIC[..magic_len] {
        return Err(RunFileError::BadMagic {
            found: bytes[..magic_len].to_vec(),
            expected: MAGIC,
        });
    }
    if bytes.len() < 12 {
        return Err(short(PREAMBLE_FIXED_LEN));
    }
    let version = u32_at(bytes, 8);
    if !(FORMAT_VERSION_PLAIN..=FORMAT_VERSION_BLOCKS).contains(&version) {
        return Err(RunFileError::Version {
            found: version,
            supported: FORMAT_VERSION_BLOCKS,
        });
    }
    if bytes.len() < 16 {
        return Err(short(PREAMBLE_FIXED_LEN));
    }
    let h = u32_at(bytes, 12) as usize;
    let end = PREAMBLE_FIXED_LEN
        .checked_add(h)
        .ok_or_else(|| short(usize::MAX))?;
    if bytes.len() < end {
        return Err(short(end));
    }
    let json = &bytes[16..16 + h];
    let stored = u32_at(bytes, 16 + h);
    let computed = crc32fast::hash(json);
    if stored != computed {
        return Err(RunFileError::Header {
            offset: (16 + h) as u64,
            what: format!(
                "header checksum {stored:#010x} stored, {computed:#010x} computed over the \
                 {h} header bytes (the header is damaged)"
            ),
        });
    }
    let header: Header = serde_json::from_slice(json).map_err(|e| RunFileError::Header {
        offset: 16,
        what: format!("header JSON invalid: {e}"),
    })?;
    if let Some(what) = header.problem() {
        return Err(RunFileError::Header { offset: 16, what });
    }
    if header.format_version != version {
        return Err(RunFileError::Header {
            offset: 16,
            what: format!(
                "header format_version is {}, the preamble says {version}",
                header.format_version
            ),
        });
    }
    Ok((header, end))
}

/// One frame read back, borrowing its payload from the file's bytes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Frame<'a> {
    /// A record of a declared channel.
    Record {
        /// The channel id.
        channel: u16,
        /// Byte offset of the frame in the file.
        offset: u64,
        /// The payload, the channel's record size in bytes.
        payload: &'a [u8],
    },
    /// A gap record.
    Gap {
        /// Byte offset of the frame in the file.
        offset: u64,
        /// The lost samples.
        gap: GapRecord,
    },
    /// The end record.
    End {
        /// Byte offset of the frame in the file.
        offset: u64,
        /// The footer.
        footer: Footer,
    },
    /// A zstd block (format version 2): [`BlockDecoder::decode`] gives its frames, and
    /// [`Frames::in_block`] walks them.
    Block {
        /// Byte offset of the frame in the file.
        offset: u64,
        /// The payload: the u32 decompressed length, then the zstd frame.
        payload: &'a [u8],
    },
}

/// The streaming frame reader: yields the frames in file order, each checked.
///
/// After the first problem (yielded as `Err`) it yields nothing more. A file cut exactly
/// at a frame boundary ends without a problem (and without an `End` frame). A zstd
/// block is yielded whole, as `Frame::Block`; [`read`] shows how to walk its frames.
#[derive(Debug, Clone)]
pub struct Frames<'a> {
    bytes: &'a [u8],
    pos: usize,
    /// `(id, record size)` of the declared channels, sorted by id.
    sizes: Vec<(u16, u32)>,
    whole_records: u64,
    ended: bool,
    done: bool,
    /// Whether zstd blocks may come (a version-2 file, not inside a block).
    blocks: bool,
    /// Inside a block: the block's byte offset in the file.
    block: Option<u64>,
}

impl<'a> Frames<'a> {
    /// A reader of the frames of `bytes` (the whole file) from byte offset `start` (as
    /// returned by `read_preamble`), checking them against `header`.
    pub fn new(bytes: &'a [u8], start: usize, header: &Header) -> Self {
        let mut sizes: Vec<(u16, u32)> = header
            .channels
            .iter()
            .map(|c| (c.id, c.record_size))
            .collect();
        sizes.sort_unstable();
        Frames {
            bytes,
            pos: start.min(bytes.len()),
            sizes,
            whole_records: 0,
            ended: false,
            done: false,
            blocks: header.compression == Compression::Zstd,
            block: None,
        }
    }

    /// A reader of the frames of a zstd block: `raw` its decompressed bytes
    /// ([`BlockDecoder::decode`]), `offset` the block's byte offset in the file, and
    /// `whole_records` the channel records before it (they count on from there). Its
    /// frames' offsets are offsets in `raw`; its problems are `ReadProblem::InBlock`,
    /// and a frame cut short in it is one (the writer compresses whole frames).
    pub fn in_block(raw: &'a [u8], header: &Header, offset: u64, whole_records: u64) -> Self {
        Frames {
            whole_records,
            blocks: false,
            block: Some(offset),
            ..Frames::new(raw, 0, header)
        }
    }

    /// Whether the end record has been yielded.
    pub fn ended(&self) -> bool {
        self.ended
    }

    /// Takes on what a block's reader read: its records count on, and an end record in
    /// it ends this reader's frames too.
    fn absorb(&mut self, inner: &Frames<'_>) {
        self.whole_records = inner.whole_records;
        self.ended |= inner.ended;
    }

    /// Byte offset of the next frame (after the last one yielded).
    pub fn position(&self) -> usize {
        self.pos
    }

    /// Channel records yielded so far.
    pub fn whole_records(&self) -> u64 {
        self.whole_records
    }

    fn size_of(&self, channel: u16) -> Option<u32> {
        self.sizes
            .binary_search_by_key(&channel, |&(id, _)| id)
            .ok()
            .map(|i| self.sizes[i].1)
    }

    fn corrupt(&self, what: String) -> ReadProblem {
        match self.block {
            Some(offset) => ReadProblem::InBlock {
                offset,
                offset_in_block: self.pos as u64,
                what,
                whole_records: self.whole_records,
            },
            None => ReadProblem::Corrupt {
                offset: self.pos as u64,
                what,
                whole_records: self.whole_records,
            },
        }
    }

    /// Parses the frame at `self.pos`, returning it and its length.
    fn parse(&self) -> Result<(Frame<'a>, usize), ReadProblem> {
        let rest = &self.bytes[self.pos..];
        let available = rest.len();
        let offset = self.pos as u64;
        if self.ended {
            return Err(self.corrupt(format!(
                "data after the end record ({available} more bytes; a closed file ends with \
                 its end record)"
            )));
        }
        if available >= 4 {
            let sync = u32_at(rest, 0);
            if sync != FRAME_SYNC {
                return Err(self.corrupt(format!(
                    "bad frame sync {sync:#010x}, expected {FRAME_SYNC:#010x}"
                )));
            }
        }
        // The payload length this channel requires; None for the end record (any length).
        let mut required: Option<u32> = None;
        if available >= 6 {
            let channel = u16_at(rest, 4);
            required = match channel {
                GAP_CHANNEL => Some(GAP_RECORD_LEN as u32),
                END_CHANNEL => None,
                BLOCK_CHANNEL if self.blocks => None,
                BLOCK_CHANNEL if self.block.is_some() => {
                    return Err(self.corrupt(
                        "a zstd block inside a zstd block (blocks hold plain frames only)"
                            .to_string(),
                    ));
                }
                c if c >= RESERVED_CHANNELS => {
                    return Err(self.corrupt(format!(
                        "unknown channel {c} ({c:#06x}): reserved, but not defined in format \
                         version {FORMAT_VERSION_PLAIN} (zstd blocks, {BLOCK_CHANNEL:#06x}, \
                         are version {FORMAT_VERSION_BLOCKS})"
                    )));
                }
                c => match self.size_of(c) {
                    Some(size) => Some(size),
                    None => {
                        return Err(self
                            .corrupt(format!("unknown channel {c}: not declared in the header")));
                    }
                },
            };
        }
        if available >= 8 {
            let reserved = u16_at(rest, 6);
            if reserved != 0 {
                return Err(self.corrupt(format!("reserved field is {reserved:#06x}, expected 0")));
            }
        }
        let mut needed = FRAME_OVERHEAD as u64;
        if available >= 12 {
            let len = u32_at(rest, 8);
            if let Some(expected) = required
                && len != expected
            {
                let channel = u16_at(rest, 4);
                return Err(self.corrupt(format!(
                    "payload length {len} for channel {channel}, expected its record size \
                     {expected}"
                )));
            }
            needed += u64::from(len);
        }
        if (available as u64) < needed && self.block.is_some() {
            return Err(self.corrupt(format!(
                "the block's frames end inside a frame: {needed} bytes needed from there, \
                 {available} present"
            )));
        }
        if (available as u64) < needed {
            return Err(ReadProblem::Truncated {
                offset,
                needed,
                available: available as u64,
                whole_records: self.whole_records,
            });
        }
        let needed = needed as usize;
        let channel = u16_at(rest, 4);
        let payload = &rest[12..needed - 4];
        let stored = u32_at(rest, needed - 4);
        let computed = crc32fast::hash(&rest[4..needed - 4]);
        if stored != computed {
            return Err(self.corrupt(format!(
                "checksum {stored:#010x} stored, {computed:#010x} computed"
            )));
        }
        let frame = match channel {
            GAP_CHANNEL => {
                let bytes: &[u8; GAP_RECORD_LEN] = payload.try_into().expect("length checked");
                let gap = GapRecord::from_bytes(bytes).map_err(|what| self.corrupt(what))?;
                if self.size_of(gap.channel).is_none() {
                    return Err(self.corrupt(format!(
                        "gap record for channel {}, which is not declared in the header",
                        gap.channel
                    )));
                }
                Frame::Gap { offset, gap }
            }
            END_CHANNEL => {
                let footer: Footer = serde_json::from_slice(payload)
                    .map_err(|e| self.corrupt(format!("end record: footer JSON invalid: {e}")))?;
                Frame::End { offset, footer }
            }
            BLOCK_CHANNEL => {
                if payload.len() < BLOCK_PREFIX_LEN {
                    return Err(self.corrupt(format!(
                        "zstd block of {} bytes, shorter than its {BLOCK_PREFIX_LEN}-byte length",
                        payload.len()
                    )));
                }
                Frame::Block { offset, payload }
            }
            channel => Frame::Record {
                channel,
                offset,
                payload,
            },
        };
        Ok((frame, needed))
    }
}

impl<'a> Iterator for Frames<'a> {
    type Item = Result<Frame<'a>, ReadProblem>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.done || self.pos >= self.bytes.len() {
            return None;
        }
        match self.parse() {
            Ok((frame, len)) => {
                self.pos += len;
                match frame {
                    Frame::Record { .. } => self.whole_records += 1,
                    Frame::End { .. } => self.ended = true,
                    Frame::Gap { .. } | Frame::Block { .. } => {}
                }
                Some(Ok(frame))
            }
            Err(problem) => {
                self.done = true;
                Some(Err(problem))
            }
        }
    }
}

/// Read a whole file from its bytes, plain (version 1) or compressed (version 2).
///
/// `Err` only if the preamble itself is unusable (bad magic, unsupported version, header
/// length beyond the file, header checksum mismatch, header JSON invalid); anything wrong
/// after the header is reported in `RunFile::problem`, with every whole record before it
/// kept: for damage inside a zstd block, the records of the block before the damaged
/// frame too.
pub fn read(bytes: &[u8]) -> Result<RunFile, RunFileError> {
    let (header, start) = read_preamble(bytes)?;
    let mut run = RunFile {
        records: Vec::new(),
        gaps: Vec::new(),
        implausible_gaps: Vec::new(),
        footer: None,
        problem: None,
        header,
    };
    let mut decoder: Option<BlockDecoder> = None;
    let mut frames = Frames::new(bytes, start, &run.header);
    while let Some(frame) = frames.next() {
        let block = match frame {
            Ok(Frame::Block { offset, payload }) => (offset, payload),
            Ok(frame) => {
                run.take(frame, None);
                continue;
            }
            Err(problem) => {
                run.problem = Some(problem);
                break;
            }
        };
        let (offset, payload) = block;
        let decoder = match &mut decoder {
            Some(d) => d,
            None => decoder.insert(BlockDecoder::new()?),
        };
        let raw = match decoder.decode(payload) {
            Ok(raw) => raw,
            Err(what) => {
                run.problem = Some(ReadProblem::Corrupt {
                    offset,
                    what,
                    whole_records: frames.whole_records(),
                });
                break;
            }
        };
        let mut inner = Frames::in_block(raw, &run.header, offset, frames.whole_records());
        for frame in inner.by_ref() {
            match frame {
                Ok(frame) => run.take(frame, Some(offset)),
                Err(problem) => run.problem = Some(problem),
            }
        }
        if run.problem.is_some() {
            break;
        }
        frames.absorb(&inner);
    }
    Ok(run)
}

impl RunFile {
    /// Keeps a frame read: `block` is the file offset of the zstd block it is in, if it
    /// is (its offset is then the one in the block).
    fn take(&mut self, frame: Frame<'_>, block: Option<u64>) {
        let place = |offset: u64| match block {
            Some(b) => (b, Some(offset)),
            None => (offset, None),
        };
        match frame {
            Frame::Record {
                channel,
                offset,
                payload,
            } => {
                let (offset, in_block) = place(offset);
                self.records.push(Record {
                    channel,
                    offset,
                    in_block,
                    payload: payload.to_vec(),
                });
            }
            Frame::Gap { offset, gap } => {
                let (offset, in_block) = place(offset);
                self.gaps.push(Gap {
                    offset,
                    in_block,
                    record: gap,
                });
            }
            Frame::End { footer, .. } => self.footer = Some(footer),
            // Blocks are walked by `read`, and never hold blocks.
            Frame::Block { .. } => {}
        }
    }
}

fn u16_at(b: &[u8], at: usize) -> u16 {
    u16::from_le_bytes([b[at], b[at + 1]])
}

fn u32_at(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]])
}
