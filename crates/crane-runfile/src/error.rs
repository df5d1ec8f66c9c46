//! The errors of writing and reading run files.

use crate::gap::GapRecord;

/// What stopped the reading of the records before the end of the file.
///
/// Every record before `offset` was read whole and checked; `whole_records` is how many
/// channel records (not counting gap records) precede it.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ReadProblem {
    /// The file ends inside a frame: cut short (a crash), everything before is whole.
    #[error(
        "the file ends inside the record at byte offset {offset}: {needed} bytes needed from \
         there, {available} present (cut short, e.g. by a crash or because it is still being \
         written; the {whole_records} whole records before it are intact)"
    )]
    Truncated {
        /// Byte offset in the file of the incomplete frame.
        offset: u64,
        /// Bytes the frame needs from `offset`: 16, or 16 plus its payload length once the
        /// length field is present.
        needed: u64,
        /// Bytes present from `offset` to the end of the file.
        available: u64,
        /// Channel records before `offset`, all intact.
        whole_records: u64,
    },
    /// A frame inside a zstd block is damaged or cut short (the block itself is whole
    /// and its checksum matches: the writer compressed a damaged run of frames), or a
    /// record follows the end record inside the block.
    #[error(
        "corrupt record at byte offset {offset_in_block} of the zstd block at byte offset \
         {offset} (offsets in the decompressed block): {what} ({whole_records} whole records \
         before it are intact)"
    )]
    InBlock {
        /// Byte offset in the file of the block's frame.
        offset: u64,
        /// Byte offset of the damaged frame in the decompressed block.
        offset_in_block: u64,
        /// What is wrong, with what was found and what was expected.
        what: String,
        /// Channel records before it (in earlier blocks and frames, and in this block),
        /// all intact.
        whole_records: u64,
    },
    /// A frame is damaged: bad sync word, unknown channel, a length that is not the
    /// channel's record size, or a checksum mismatch; for a zstd block, also a zstd
    /// frame that does not decompress to the length the block states.
    #[error(
        "corrupt record at byte offset {offset}: {what} ({whole_records} whole records before \
         it are intact)"
    )]
    Corrupt {
        /// Byte offset in the file of the damaged frame.
        offset: u64,
        /// What is wrong, with what was found and what was expected.
        what: String,
        /// Channel records before `offset`, all intact.
        whole_records: u64,
    },
}

impl ReadProblem {
    /// Byte offset in the file of the frame where reading stopped (for a problem inside
    /// a zstd block, of the block's frame).
    pub fn offset(&self) -> u64 {
        match self {
            ReadProblem::Truncated { offset, .. }
            | ReadProblem::Corrupt { offset, .. }
            | ReadProblem::InBlock { offset, .. } => *offset,
        }
    }

    /// For a problem inside a zstd block, the offset of the damaged frame in the
    /// decompressed block.
    pub fn offset_in_block(&self) -> Option<u64> {
        match self {
            ReadProblem::InBlock {
                offset_in_block, ..
            } => Some(*offset_in_block),
            _ => None,
        }
    }

    /// Channel records before the problem, all intact.
    pub fn whole_records(&self) -> u64 {
        match self {
            ReadProblem::Truncated { whole_records, .. }
            | ReadProblem::Corrupt { whole_records, .. }
            | ReadProblem::InBlock { whole_records, .. } => *whole_records,
        }
    }
}

/// A gap record whose frame is whole and correct, but whose range cannot be true: it is
/// damage (a writer's bug, or bytes changed together with their checksum), and its
/// samples are not counted as lost. `RunFile::check_gaps` finds them; the rules are in
/// `docs/run-file.md` ("Implausible gap records").
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ImplausibleGap {
    /// The gap ends at or after the `seq` of its channel's next record: the writer puts a
    /// gap just before the record whose `seq` revealed it, so the gap ends before it.
    #[error(
        "implausible gap record at {}: channel {} samples {} to {} lost, but the channel's \
         next record (at {}) has seq {next_seq}, and a gap ends before the record after it; \
         not counted",
        place(*offset, *in_block), gap.channel, gap.from_seq, gap.to_seq,
        place(*next_offset, *next_in_block)
    )]
    PastNextRecord {
        /// Byte offset of the gap frame in the file (of its zstd block, if in one).
        offset: u64,
        /// Byte offset of the gap frame in its decompressed zstd block, if in one.
        in_block: Option<u64>,
        /// The gap as recorded.
        gap: GapRecord,
        /// Byte offset of the channel's next record (of its zstd block, if in one).
        next_offset: u64,
        /// Byte offset of that record in its decompressed zstd block, if in one.
        next_in_block: Option<u64>,
        /// That record's `seq`.
        next_seq: u64,
    },
    /// The gap reaches a `seq` its channel cannot have reached by the end of the run:
    /// more samples than the run could have had.
    #[error(
        "implausible gap record at {}: channel {} samples {} to {} ({} samples) lost, more \
         than the run could have had: by the end of the run its channel can have reached \
         seq {most} at most; not counted",
        place(*offset, *in_block), gap.channel, gap.from_seq, gap.to_seq, gap.lost()
    )]
    BeyondRun {
        /// Byte offset of the gap frame in the file (of its zstd block, if in one).
        offset: u64,
        /// Byte offset of the gap frame in its decompressed zstd block, if in one.
        in_block: Option<u64>,
        /// The gap as recorded.
        gap: GapRecord,
        /// The largest `seq` the channel can have reached by the end of the run.
        most: u64,
    },
}

impl ImplausibleGap {
    /// Byte offset of the gap frame in the file.
    pub fn offset(&self) -> u64 {
        match self {
            ImplausibleGap::PastNextRecord { offset, .. }
            | ImplausibleGap::BeyondRun { offset, .. } => *offset,
        }
    }

    /// The gap as recorded.
    pub fn gap(&self) -> &GapRecord {
        match self {
            ImplausibleGap::PastNextRecord { gap, .. } | ImplausibleGap::BeyondRun { gap, .. } => {
                gap
            }
        }
    }
}

/// An error of writing a run file, or a preamble that cannot be read.
#[derive(Debug, thiserror::Error)]
pub enum RunFileError {
    /// Writing to (or flushing) the output failed.
    #[error("I/O error on the run file: {0}")]
    Io(#[from] std::io::Error),
    /// The file does not start with `MAGIC`.
    #[error("not a crane-rt run file: it starts with {}, expected {} (\"CRANERUN\")", hex(.found), hex(.expected))]
    BadMagic {
        /// The first bytes of the file (up to 8).
        found: Vec<u8>,
        /// What a run file starts with, `MAGIC`.
        expected: [u8; 8],
    },
    /// The preamble declares a format version this build does not read.
    #[error(
        "run-file format version {found} is not supported (this build reads versions 1 to \
         {supported})"
    )]
    Version {
        /// The version in the file.
        found: u32,
        /// The newest version this build reads, `FORMAT_VERSION_BLOCKS`.
        supported: u32,
    },
    /// A zstd level outside `ZSTD_LEVELS`.
    #[error("zstd level {level} is not supported: 1 <= level <= 19")]
    Level {
        /// The level given.
        level: i32,
    },
    /// zstd failed to set up or to compress (e.g. out of memory).
    #[error("zstd failed: {0}")]
    Compress(#[source] std::io::Error),
    /// A run of frames too long for one block (more than `u32::MAX` bytes).
    #[error("{len} bytes of frames do not fit one block (at most 4294967295)")]
    BlockTooLong {
        /// Bytes given.
        len: u64,
    },
    /// The file ends inside the preamble (or the header length is damaged and points
    /// beyond the end of the file).
    #[error(
        "the file ends inside the preamble: {needed} bytes needed, {available} present (the \
         file was cut short before its header was written, or the header length is damaged)"
    )]
    ShortPreamble {
        /// Bytes the preamble needs.
        needed: u64,
        /// Bytes in the file.
        available: u64,
    },
    /// The header is unusable: checksum mismatch, invalid JSON, or an invalid channel table.
    #[error("bad run-file header at byte offset {offset}: {what}")]
    Header {
        /// Byte offset in the file of the damaged part of the preamble.
        offset: u64,
        /// What is wrong, with what was found and what was expected.
        what: String,
    },
    /// A `Header` given to the writer is not valid (e.g. a channel declared twice).
    #[error("invalid run-file header: {what}")]
    InvalidHeader {
        /// What is wrong.
        what: String,
    },
    /// A record or gap for a channel the header does not declare.
    #[error("channel {channel} is not declared in the run-file header")]
    UnknownChannel {
        /// The channel id given.
        channel: u16,
    },
    /// A record whose payload is not the declared record size of its channel.
    #[error(
        "record for channel {channel} (\"{name}\") has {got} bytes, the header declares \
         {expected}"
    )]
    WrongSize {
        /// The channel id.
        channel: u16,
        /// The channel's name in the header.
        name: String,
        /// The declared record size.
        expected: u32,
        /// The payload length given.
        got: usize,
    },
    /// A gap whose range is empty (`from_seq > to_seq`).
    #[error("gap for channel {channel} runs backwards: from sample {from_seq} to {to_seq}")]
    InvalidGap {
        /// The channel id.
        channel: u16,
        /// First lost sample.
        from_seq: u64,
        /// Last lost sample.
        to_seq: u64,
    },
    /// An earlier write failed, so the output ends in a partial frame; nothing more is
    /// written (the file stays readable to its last whole record).
    #[error("an earlier write to this run file failed; nothing more is written to it")]
    Failed,
}

/// `byte offset 1234`, or `byte offset 56 of the zstd block at byte offset 1234`.
fn place(offset: u64, in_block: Option<u64>) -> String {
    match in_block {
        Some(inner) => format!("byte offset {inner} of the zstd block at byte offset {offset}"),
        None => format!("byte offset {offset}"),
    }
}

/// `[0x43, 0x52]` as `43 52`.
fn hex(bytes: &[u8]) -> String {
    let parts: Vec<String> = bytes.iter().map(|b| format!("{b:02x}")).collect();
    if parts.is_empty() {
        "nothing (empty file)".to_owned()
    } else {
        parts.join(" ")
    }
}
