//! The crane-rt run-file format: what the logger process writes for each run, and what
//! `cranectl export`, `report` and `replay` read.
//!
//! The crate is pure: it knows nothing of IPC, threads or clocks, and works on bytes
//! (`&[u8]` and `std::io::Write`). It does not know the sample types either: a record is a
//! channel id plus a fixed-size payload of bytes (the caller turns its `#[repr(C)]` samples
//! into bytes). The header declares the channels (id, name, type name, record size), so a
//! file is self-describing.
//!
//! Layout (little-endian everywhere; the full table is in `docs/run-file.md`):
//!
//! ```text
//! preamble: MAGIC (8) | version u32 | header length H u32 | header JSON (H) | CRC-32 of the JSON u32
//! frame:    FRAME_SYNC u32 | channel u16 | reserved u16 = 0 | payload length L u32 | payload (L)
//!           | CRC-32 over (channel, reserved, length, payload) u32        -> 16 + L bytes
//! ```
//!
//! A cleanly closed file ends with an [`END_CHANNEL`] frame carrying the [`Footer`] as JSON.
//! Lost samples are recorded in [`GAP_CHANNEL`] frames carrying a [`GapRecord`].
//!
//! Writing: either batch by hand with [`encode_preamble`], [`encode_frame`], [`encode_gap`]
//! and [`encode_footer`] (none of them allocates when the buffer has the capacity, except
//! the preamble and the footer), or use [`Writer`] over any `std::io::Write`, which also
//! checks every record against the header.
//!
//! Reading: [`read`] parses a whole file from its bytes into a [`RunFile`]. Damage after
//! the header never makes it fail: every whole record before the damage is kept and the
//! damage is described in [`RunFile::problem`]. [`Frames`] is the streaming form of the
//! same reader, for callers that do not want the records copied. A gap record can be
//! whole and correct and still claim samples that cannot have existed (e.g. `0` to
//! `u64::MAX`): [`RunFile::check_gaps`], given where the payloads keep their sequence
//! numbers, sets those apart as damage ([`ImplausibleGap`]).
//!
//! ```
//! use crane_runfile::{ChannelInfo, Compression, Footer, GapRecord, Header, Writer};
//!
//! let header = Header {
//!     format_version: Compression::Zstd.format_version(),
//!     compression: Compression::Zstd,
//!     run_id: "2024-05-01T10-00-00-sim".into(),
//!     start_unix_ns: 1_714_557_600_000_000_000,
//!     start_monotonic_ns: 12_345,
//!     host: "lab-pc".into(),
//!     git_revision: "abc123".into(),
//!     controller: "lqr".into(),
//!     controller_detail: "K = [1, 2, 3, 4]".into(),
//!     config_toml: "[plant]\nmass_kg = 1.0\n".into(),
//!     channels: vec![ChannelInfo {
//!         id: 0,
//!         name: "state".into(),
//!         type_name: "StateSample".into(),
//!         record_size: 8,
//!     }],
//! };
//! let mut writer = Writer::new(Vec::new(), &header)?;
//! writer.record(0, &1.5f64.to_le_bytes())?;
//! writer.gap(&GapRecord { channel: 0, from_seq: 1, to_seq: 3 })?;
//! writer.record(0, &2.5f64.to_le_bytes())?;
//! let footer = writer.footer(1_714_557_601_000_000_000, "clean stop");
//! let bytes = writer.finish(&footer)?;
//!
//! let run = crane_runfile::read(&bytes)?;
//! assert_eq!(run.header, header);
//! assert_eq!(run.channel(0).count(), 2);
//! assert_eq!(run.gaps[0].record, GapRecord { channel: 0, from_seq: 1, to_seq: 3 });
//! assert_eq!(run.footer, Some(footer));
//! assert!(run.problem.is_none());
//! # Ok::<(), crane_runfile::RunFileError>(())
//! ```

mod block;
mod error;
mod format;
mod gap;
mod read;
mod write;

pub use block::{BlockDecoder, BlockEncoder, ZSTD_LEVELS};
pub use error::{ImplausibleGap, ReadProblem, RunFileError};
pub use format::{
    BLOCK_CHANNEL, BLOCK_PREFIX_LEN, ChannelInfo, Compression, END_CHANNEL, FORMAT_VERSION_BLOCKS,
    FORMAT_VERSION_PLAIN, FRAME_OVERHEAD, FRAME_SYNC, Footer, GAP_CHANNEL, Header, MAGIC,
    PREAMBLE_FIXED_LEN, RESERVED_CHANNELS, encode_footer, encode_frame, encode_gap,
    encode_preamble, frame_len,
};
pub use gap::{GAP_RECORD_LEN, GapRecord};
pub use read::{Frame, Frames, Gap, GapBounds, Record, RunFile, Sequenced, read, read_preamble};
pub use write::{DEFAULT_ZSTD_LEVEL, WRITER_BLOCK_LEN, Writer};
