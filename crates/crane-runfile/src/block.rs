//! Zstd blocks (format version 2): a run of ordinary frames, compressed, in one frame of
//! `BLOCK_CHANNEL`. The frames inside keep their own CRCs; the block's frame has its own
//! over the compressed bytes.

use crate::error::RunFileError;
use crate::format::{BLOCK_CHANNEL, BLOCK_PREFIX_LEN, FRAME_OVERHEAD, FRAME_SYNC};

/// The zstd levels an encoder takes (zstd's own range without its "ultra" levels 20 to
/// 22, which need far more memory to decode).
pub const ZSTD_LEVELS: std::ops::RangeInclusive<i32> = 1..=19;

/// Compresses runs of frames into block frames, reusing its zstd context and its output
/// buffer: once the buffer has grown to the largest block, encoding allocates nothing.
pub struct BlockEncoder {
    compressor: zstd::bulk::Compressor<'static>,
    /// The block frame being built: head, prefix, zstd frame, CRC.
    frame: Vec<u8>,
}

impl std::fmt::Debug for BlockEncoder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BlockEncoder")
            .field("capacity", &self.frame.capacity())
            .finish_non_exhaustive()
    }
}

impl BlockEncoder {
    /// An encoder at zstd `level`, one of [`ZSTD_LEVELS`]; `capacity` is the largest run
    /// of frames expected, so that its block never reallocates.
    pub fn new(level: i32, capacity: usize) -> Result<Self, RunFileError> {
        if !ZSTD_LEVELS.contains(&level) {
            return Err(RunFileError::Level { level });
        }
        let compressor = zstd::bulk::Compressor::new(level).map_err(RunFileError::Compress)?;
        Ok(BlockEncoder {
            compressor,
            frame: Vec::with_capacity(Self::bound(capacity)),
        })
    }

    /// The largest block frame `len` bytes of frames can make.
    fn bound(len: usize) -> usize {
        FRAME_OVERHEAD + BLOCK_PREFIX_LEN + zstd::zstd_safe::compress_bound(len)
    }

    /// The block frame holding `frames` (whole, encoded frames; at most `u32::MAX`
    /// bytes), valid until the next call.
    pub fn encode(&mut self, frames: &[u8]) -> Result<&[u8], RunFileError> {
        let raw_len = u32::try_from(frames.len()).map_err(|_| RunFileError::BlockTooLong {
            len: frames.len() as u64,
        })?;
        let start = 12 + BLOCK_PREFIX_LEN;
        let bound = Self::bound(frames.len());
        self.frame.clear();
        self.frame.resize(bound, 0);
        let packed = self
            .compressor
            .compress_to_buffer(frames, &mut self.frame[start..bound - 4])
            .map_err(RunFileError::Compress)?;
        let payload_len = BLOCK_PREFIX_LEN + packed;
        let f = &mut self.frame;
        f[0..4].copy_from_slice(&FRAME_SYNC.to_le_bytes());
        f[4..6].copy_from_slice(&BLOCK_CHANNEL.to_le_bytes());
        f[6..8].copy_from_slice(&[0, 0]);
        // The payload is at most the bound, which fits: `frames` does.
        f[8..12].copy_from_slice(&(payload_len as u32).to_le_bytes());
        f[12..16].copy_from_slice(&raw_len.to_le_bytes());
        let end = 12 + payload_len;
        let crc = crc32fast::hash(&f[4..end]);
        f[end..end + 4].copy_from_slice(&crc.to_le_bytes());
        f.truncate(end + 4);
        Ok(&self.frame)
    }
}

/// Decompresses blocks, reusing its zstd context and its output buffer.
pub struct BlockDecoder {
    decompressor: zstd::bulk::Decompressor<'static>,
    raw: Vec<u8>,
}

impl std::fmt::Debug for BlockDecoder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BlockDecoder")
            .field("capacity", &self.raw.capacity())
            .finish_non_exhaustive()
    }
}

impl BlockDecoder {
    /// A decoder.
    pub fn new() -> Result<Self, RunFileError> {
        Ok(BlockDecoder {
            decompressor: zstd::bulk::Decompressor::new().map_err(RunFileError::Compress)?,
            raw: Vec::new(),
        })
    }

    /// The frames in a block's payload (as `Frame::Block` gives it: the u32 decompressed
    /// length, then the zstd frame), valid until the next call. `Err` says why they
    /// cannot be had: the zstd frame is damaged, or decompresses to another length than
    /// the block states.
    pub fn decode(&mut self, payload: &[u8]) -> Result<&[u8], String> {
        let Some((prefix, packed)) = payload.split_first_chunk::<BLOCK_PREFIX_LEN>() else {
            return Err(format!(
                "block payload of {} bytes, shorter than its {BLOCK_PREFIX_LEN}-byte length",
                payload.len()
            ));
        };
        let raw_len = u32::from_le_bytes(*prefix) as usize;
        self.raw.clear();
        self.raw.try_reserve(raw_len).map_err(|_| {
            format!("block states {raw_len} decompressed bytes, more than can be allocated")
        })?;
        // The output goes to the spare capacity (at least `raw_len`): more than fits is
        // an error of zstd's, less or more than `raw_len` one of ours.
        let got = self
            .decompressor
            .decompress_to_buffer(packed, &mut self.raw)
            .map_err(|e| format!("zstd block does not decompress: {e}"))?;
        if got != raw_len {
            return Err(format!(
                "zstd block decompresses to {got} bytes, its length says {raw_len}"
            ));
        }
        Ok(&self.raw)
    }
}
