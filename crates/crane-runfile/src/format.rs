//! The byte layout: constants, the header and footer, and the encoders.

use serde::{Deserialize, Serialize};

use crate::error::RunFileError;
use crate::gap::GapRecord;

/// The first 8 bytes of every run file.
pub const MAGIC: [u8; 8] = *b"CRANERUN";
/// The format version of uncompressed files: plain frames only (`Compression::None`).
pub const FORMAT_VERSION_PLAIN: u32 = 1;
/// The format version of compressed files: plain frames and zstd blocks of frames
/// (`Compression::Zstd`). The newest version; this crate reads both.
pub const FORMAT_VERSION_BLOCKS: u32 = 2;
/// Frame channel ids at or above this are the format's own records.
pub const RESERVED_CHANNELS: u16 = 0xFFF0;
/// Channel of the gap records: payload a `GapRecord`, fixed `GAP_RECORD_LEN` (24) bytes.
pub const GAP_CHANNEL: u16 = 0xFFF0;
/// Channel of the end record: payload the `Footer` as JSON (variable length).
pub const END_CHANNEL: u16 = 0xFFF1;
/// Channel of a zstd block (format version 2): payload a u32 `L_raw`, then one zstd
/// frame that decompresses to `L_raw` bytes of ordinary frames, each with its own CRC.
pub const BLOCK_CHANNEL: u16 = 0xFFF2;
/// Bytes of a block's payload before its zstd frame: the decompressed length, u32.
pub const BLOCK_PREFIX_LEN: usize = 4;
/// The first 4 bytes of every frame (`FCRM` in the file, little-endian).
pub const FRAME_SYNC: u32 = 0x4D52_4346;
/// Bytes of a frame besides its payload: sync, channel, reserved, length, checksum.
pub const FRAME_OVERHEAD: usize = 16;
/// Bytes of the preamble besides the header JSON: magic, version, length, checksum.
pub const PREAMBLE_FIXED_LEN: usize = 20;

/// How the frames of a file are stored; the header says which, and the format version
/// follows from it ([`Compression::format_version`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Compression {
    /// Plain frames only: format version 1 (the header has no `compression` field).
    #[default]
    None,
    /// Records in zstd blocks ([`BLOCK_CHANNEL`]), plain frames allowed beside them:
    /// format version 2.
    Zstd,
}

impl Compression {
    /// The format version of files stored this way.
    pub const fn format_version(self) -> u32 {
        match self {
            Compression::None => FORMAT_VERSION_PLAIN,
            Compression::Zstd => FORMAT_VERSION_BLOCKS,
        }
    }

    /// Whether this is `Compression::None` (the header then omits the field, so an
    /// uncompressed file stays byte for byte a version-1 file).
    pub fn is_none(&self) -> bool {
        *self == Compression::None
    }
}

/// One channel declared in the header.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ChannelInfo {
    /// Channel id used in the frames; below `RESERVED_CHANNELS`.
    pub id: u16,
    /// Short name, unique in the file (e.g. `state`; the CSV export names files by it).
    pub name: String,
    /// Name of the sample type whose bytes the payloads are (e.g. `crane_ipc::StateSample`).
    pub type_name: String,
    /// Bytes of every record of this channel.
    pub record_size: u32,
}

/// The header: what the run was, and the channels it recorded.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// `compression.format_version()`: 1 for plain files, 2 for compressed ones; the
    /// same as in the preamble.
    pub format_version: u32,
    /// How the frames are stored; absent in the JSON of a version-1 file.
    #[serde(default, skip_serializing_if = "Compression::is_none")]
    pub compression: Compression,
    /// Identifier of the run (the logger's choice, e.g. a timestamp).
    pub run_id: String,
    /// Wall-clock start of the run, nanoseconds since the Unix epoch.
    pub start_unix_ns: u64,
    /// Monotonic-clock start of the run, nanoseconds (the timebase of the samples).
    pub start_monotonic_ns: u64,
    /// Host name of the machine that ran it.
    pub host: String,
    /// Git revision of the binaries.
    pub git_revision: String,
    /// Controller name (e.g. `lqr`).
    pub controller: String,
    /// Free text: e.g. the controller's gains, as the caller describes them.
    pub controller_detail: String,
    /// The full effective configuration as run (TOML text).
    pub config_toml: String,
    /// The channels, each with its record size.
    pub channels: Vec<ChannelInfo>,
}

impl Header {
    /// Checks what the reader relies on: `format_version` is
    /// `compression.format_version()`, and the channels have distinct ids below
    /// `RESERVED_CHANNELS` and distinct non-empty names.
    pub fn validate(&self) -> Result<(), RunFileError> {
        self.problem()
            .map_or(Ok(()), |what| Err(RunFileError::InvalidHeader { what }))
    }

    /// The first thing wrong with the header, if any.
    pub(crate) fn problem(&self) -> Option<String> {
        let expected = self.compression.format_version();
        if self.format_version != expected {
            return Some(format!(
                "format_version is {}, expected {expected} for compression {:?}",
                self.format_version, self.compression
            ));
        }
        for (i, c) in self.channels.iter().enumerate() {
            if c.id >= RESERVED_CHANNELS {
                return Some(format!(
                    "channel \"{}\" has id {:#06x}, in the reserved range {RESERVED_CHANNELS:#06x} and above",
                    c.name, c.id
                ));
            }
            if c.name.is_empty() {
                return Some(format!("channel {} has an empty name", c.id));
            }
            for earlier in &self.channels[..i] {
                if earlier.id == c.id {
                    return Some(format!(
                        "channel id {} declared twice (\"{}\" and \"{}\")",
                        c.id, earlier.name, c.name
                    ));
                }
                if earlier.name == c.name {
                    return Some(format!(
                        "channel name \"{}\" declared twice (ids {} and {})",
                        c.name, earlier.id, c.id
                    ));
                }
            }
        }
        None
    }

    /// The declared channel with this id.
    pub fn channel(&self, id: u16) -> Option<&ChannelInfo> {
        self.channels.iter().find(|c| c.id == id)
    }
}

/// The end record of a cleanly closed file.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct Footer {
    /// Wall-clock end of the run, nanoseconds since the Unix epoch.
    pub end_unix_ns: u64,
    /// Per channel: `(channel id, records written)`.
    pub records: Vec<(u16, u64)>,
    /// Per channel: `(channel id, samples lost)`, the sum of the gap records' ranges.
    pub gaps: Vec<(u16, u64)>,
    /// Free text: why the run ended (e.g. `clean stop`, `operator abort`).
    pub note: String,
}

/// The encoded size of a frame with a payload of `len` bytes.
pub const fn frame_len(payload_len: usize) -> usize {
    FRAME_OVERHEAD + payload_len
}

/// Append one frame to `buf` (never reallocates if `buf` has the capacity: the logger
/// pre-allocates; `frame_len` gives the size).
///
/// # Panics
///
/// If `payload` is longer than `u32::MAX` bytes.
pub fn encode_frame(buf: &mut Vec<u8>, channel: u16, payload: &[u8]) {
    let len = u32::try_from(payload.len()).expect("a run-file payload is at most u32::MAX bytes");
    let mut head = [0u8; 8];
    head[0..2].copy_from_slice(&channel.to_le_bytes());
    // head[2..4]: reserved, zero.
    head[4..8].copy_from_slice(&len.to_le_bytes());
    let mut crc = crc32fast::Hasher::new();
    crc.update(&head);
    crc.update(payload);
    buf.extend_from_slice(&FRAME_SYNC.to_le_bytes());
    buf.extend_from_slice(&head);
    buf.extend_from_slice(payload);
    buf.extend_from_slice(&crc.finalize().to_le_bytes());
}

/// The preamble (magic, version, header length, header JSON, header CRC) for `header`.
///
/// The version written is the header's `format_version`; the header is written as given
/// (`Writer::new` checks it with `Header::validate` first; a header that fails it is
/// refused by `read`).
pub fn encode_preamble(header: &Header) -> Vec<u8> {
    let json = serde_json::to_vec(header).expect("a Header always serializes to JSON");
    let len = u32::try_from(json.len()).expect("a run-file header is at most u32::MAX bytes");
    let mut out = Vec::with_capacity(PREAMBLE_FIXED_LEN + json.len());
    out.extend_from_slice(&MAGIC);
    out.extend_from_slice(&header.format_version.to_le_bytes());
    out.extend_from_slice(&len.to_le_bytes());
    out.extend_from_slice(&json);
    out.extend_from_slice(&crc32fast::hash(&json).to_le_bytes());
    out
}

/// Append a gap frame (`GAP_CHANNEL`, 24-byte payload) to `buf`; never reallocates if `buf`
/// has `frame_len(GAP_RECORD_LEN)` bytes of spare capacity.
pub fn encode_gap(buf: &mut Vec<u8>, gap: &GapRecord) {
    encode_frame(buf, GAP_CHANNEL, &gap.to_bytes());
}

/// Append the end frame (`END_CHANNEL`, the footer as JSON) to `buf`.
pub fn encode_footer(buf: &mut Vec<u8>, footer: &Footer) {
    let start = buf.len();
    buf.extend_from_slice(&FRAME_SYNC.to_le_bytes());
    buf.extend_from_slice(&END_CHANNEL.to_le_bytes());
    buf.extend_from_slice(&[0, 0, 0, 0, 0, 0]); // reserved, and the length patched below
    serde_json::to_writer(&mut *buf, footer).expect("a Footer always serializes to JSON");
    let payload_len = buf.len() - start - 12;
    let len = u32::try_from(payload_len).expect("a run-file footer is at most u32::MAX bytes");
    buf[start + 8..start + 12].copy_from_slice(&len.to_le_bytes());
    let crc = crc32fast::hash(&buf[start + 4..]);
    buf.extend_from_slice(&crc.to_le_bytes());
}
