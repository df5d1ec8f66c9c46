//! The gap record: samples of a channel that were lost, and its 24-byte encoding.

/// Bytes of the payload of a gap record.
pub const GAP_RECORD_LEN: usize = 24;

/// Samples `from_seq..=to_seq` of `channel` were lost (not recorded).
///
/// Encoded as: u16 channel, 6 zero bytes, u64 `from_seq`, u64 `to_seq`, little-endian:
/// `GAP_RECORD_LEN` (24) bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct GapRecord {
    /// The channel that lost samples; declared in the header.
    pub channel: u16,
    /// Sequence number of the first lost sample.
    pub from_seq: u64,
    /// Sequence number of the last lost sample (inclusive; `>= from_seq`).
    pub to_seq: u64,
}

impl GapRecord {
    /// Number of samples lost, `to_seq - from_seq + 1` (saturating).
    pub fn lost(&self) -> u64 {
        self.to_seq.saturating_sub(self.from_seq).saturating_add(1)
    }

    /// The 24-byte payload.
    pub fn to_bytes(&self) -> [u8; GAP_RECORD_LEN] {
        let mut b = [0u8; GAP_RECORD_LEN];
        b[0..2].copy_from_slice(&self.channel.to_le_bytes());
        b[8..16].copy_from_slice(&self.from_seq.to_le_bytes());
        b[16..24].copy_from_slice(&self.to_seq.to_le_bytes());
        b
    }

    /// Decodes a 24-byte payload; `Err` says what is wrong (non-zero padding, or a range
    /// that runs backwards).
    pub fn from_bytes(b: &[u8; GAP_RECORD_LEN]) -> Result<Self, String> {
        if b[2..8].iter().any(|&x| x != 0) {
            return Err(format!(
                "gap record padding is {:02x?}, expected six zero bytes",
                &b[2..8]
            ));
        }
        let gap = GapRecord {
            channel: u16::from_le_bytes([b[0], b[1]]),
            from_seq: u64::from_le_bytes(b[8..16].try_into().expect("8 bytes")),
            to_seq: u64::from_le_bytes(b[16..24].try_into().expect("8 bytes")),
        };
        if gap.from_seq > gap.to_seq {
            return Err(format!(
                "gap record for channel {} runs backwards: from sample {} to {}",
                gap.channel, gap.from_seq, gap.to_seq
            ));
        }
        Ok(gap)
    }
}
