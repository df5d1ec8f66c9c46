//! Compressed run files (format version 2): round trip, damage inside and outside a
//! zstd block, a file cut inside a block, and version 1 beside them.

use crane_runfile::{
    BLOCK_CHANNEL, BlockEncoder, ChannelInfo, Compression, FORMAT_VERSION_BLOCKS, GapRecord,
    Header, ReadProblem, Writer, encode_footer, encode_frame, encode_preamble, read,
};

fn header(compression: Compression) -> Header {
    Header {
        format_version: compression.format_version(),
        compression,
        run_id: "compressed".into(),
        start_unix_ns: 1_714_557_600_000_000_000,
        start_monotonic_ns: 5,
        host: "lab-pc".into(),
        git_revision: "abc".into(),
        controller: "lqr".into(),
        controller_detail: String::new(),
        config_toml: String::new(),
        channels: vec![
            ChannelInfo {
                id: 1,
                name: "sensor".into(),
                type_name: "Sensor".into(),
                record_size: 48,
            },
            ChannelInfo {
                id: 2,
                name: "command".into(),
                type_name: "Command".into(),
                record_size: 24,
            },
        ],
    }
}

/// A record payload that looks like a sample: a seq and slowly changing floats.
fn payload(seq: u64, len: usize) -> Vec<u8> {
    let mut p = seq.to_le_bytes().to_vec();
    let mut i = 0u64;
    while p.len() < len {
        p.extend_from_slice(&((seq as f64 * 1e-3 + i as f64).sin()).to_le_bytes());
        i += 1;
    }
    p.truncate(len);
    p
}

/// `n` ticks of both channels written through `Writer`, a gap after tick 100.
fn written(compression: Compression, n: u64) -> Vec<u8> {
    let mut w = Writer::new(Vec::new(), &header(compression)).unwrap();
    for seq in 0..n {
        if seq == 101 {
            w.gap(&GapRecord {
                channel: 1,
                from_seq: 101,
                to_seq: 101,
            })
            .unwrap();
            continue;
        }
        w.record(1, &payload(seq, 48)).unwrap();
        w.record(2, &payload(seq, 24)).unwrap();
    }
    let footer = w.footer(1_714_557_601_000_000_000, "clean stop");
    w.finish(&footer).unwrap()
}

#[test]
fn a_compressed_file_round_trips_and_is_smaller() {
    let plain = read(&written(Compression::None, 5000)).unwrap();
    let bytes = written(Compression::Zstd, 5000);
    let packed = read(&bytes).unwrap();
    assert!(packed.is_closed(), "{:?}", packed.problem);
    assert_eq!(packed.header.format_version, FORMAT_VERSION_BLOCKS);
    assert_eq!(packed.header.compression, Compression::Zstd);
    assert_eq!(u32::from_le_bytes(bytes[8..12].try_into().unwrap()), 2);
    let payloads = |r: &crane_runfile::RunFile| -> Vec<(u16, Vec<u8>)> {
        r.records
            .iter()
            .map(|r| (r.channel, r.payload.clone()))
            .collect()
    };
    assert_eq!(payloads(&packed), payloads(&plain));
    assert_eq!(packed.records.len(), 2 * 4999);
    assert_eq!(packed.gaps.len(), 1);
    assert_eq!(packed.gaps[0].record, plain.gaps[0].record);
    assert_eq!(packed.footer, plain.footer);
    // Several blocks, every record placed in one.
    let blocks: std::collections::BTreeSet<u64> = packed.records.iter().map(|r| r.offset).collect();
    assert!(blocks.len() > 1, "{blocks:?}");
    assert!(packed.records.iter().all(|r| r.in_block.is_some()));
    let plain_len = written(Compression::None, 5000).len();
    assert!(
        bytes.len() * 2 < plain_len,
        "{} bytes compressed, {plain_len} plain",
        bytes.len()
    );
}

/// The frames of `n` sensor records from `first`, as the logger batches them.
fn frames(first: u64, n: u64) -> Vec<u8> {
    let mut b = Vec::new();
    for seq in first..first + n {
        encode_frame(&mut b, 1, &payload(seq, 48));
    }
    b
}

/// A file of three blocks of 100 sensor records each, the second with a damaged frame
/// (its 41st, a checksum byte flipped before compression): the block's own checksum
/// matches. Returns the file and the offset of every block.
fn with_damage_inside_the_second_block() -> (Vec<u8>, Vec<u64>) {
    let mut file = encode_preamble(&header(Compression::Zstd));
    let mut enc = BlockEncoder::new(3, 1 << 16).unwrap();
    let mut offsets = Vec::new();
    for i in 0..3u64 {
        let mut batch = frames(i * 100, 100);
        if i == 1 {
            let at = 40 * 64 + 63; // the 41st frame's last checksum byte
            batch[at] ^= 0x01;
        }
        offsets.push(file.len() as u64);
        file.extend_from_slice(enc.encode(&batch).unwrap());
    }
    (file, offsets)
}

#[test]
fn a_damaged_frame_inside_a_block_is_reported_with_both_offsets_and_the_records_before_kept() {
    let (file, blocks) = with_damage_inside_the_second_block();
    let run = read(&file).unwrap();
    assert_eq!(run.records.len(), 140, "a whole block and 40 of the next");
    assert_eq!(run.records[139].offset, blocks[1]);
    assert_eq!(run.records[139].in_block, Some(39 * 64));
    match run.problem.as_ref().unwrap() {
        p @ ReadProblem::InBlock {
            offset,
            offset_in_block,
            what,
            whole_records,
        } => {
            assert_eq!((*offset, *offset_in_block), (blocks[1], 40 * 64));
            assert_eq!(*whole_records, 140);
            assert!(what.starts_with("checksum"), "{what}");
            assert_eq!(p.offset(), blocks[1]);
            assert_eq!(p.offset_in_block(), Some(2560));
            let msg = p.to_string();
            assert!(
                msg.contains(&format!(
                    "byte offset 2560 of the zstd block at byte offset {}",
                    blocks[1]
                )) && msg.contains("140 whole records before it"),
                "{msg}"
            );
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_damaged_byte_in_the_compressed_bytes_is_the_block_s_checksum() {
    let mut file = encode_preamble(&header(Compression::Zstd));
    let mut enc = BlockEncoder::new(3, 1 << 16).unwrap();
    file.extend_from_slice(enc.encode(&frames(0, 100)).unwrap());
    let second = file.len();
    file.extend_from_slice(enc.encode(&frames(100, 100)).unwrap());
    file[second + 30] ^= 0x40;
    let run = read(&file).unwrap();
    assert_eq!(run.records.len(), 100);
    match run.problem.as_ref().unwrap() {
        ReadProblem::Corrupt {
            offset,
            what,
            whole_records: 100,
        } => {
            assert_eq!(*offset, second as u64);
            assert!(what.starts_with("checksum"), "{what}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_file_cut_inside_a_block_reads_to_the_last_whole_block() {
    let mut file = encode_preamble(&header(Compression::Zstd));
    let mut enc = BlockEncoder::new(3, 1 << 16).unwrap();
    let mut ends = Vec::new();
    for i in 0..4u64 {
        file.extend_from_slice(enc.encode(&frames(i * 50, 50)).unwrap());
        ends.push(file.len());
    }
    let last = ends[2];
    for cut in last + 1..ends[3] {
        let run = read(&file[..cut]).unwrap();
        assert_eq!(run.records.len(), 150, "cut at {cut}");
        match run.problem {
            Some(ReadProblem::Truncated {
                offset,
                whole_records: 150,
                ..
            }) => assert_eq!(offset, last as u64),
            other => panic!("cut at {cut}: {other:?}"),
        }
    }
    let run = read(&file[..last]).unwrap();
    assert_eq!((run.records.len(), run.problem), (150, None));
}

#[test]
fn an_end_record_inside_a_block_closes_the_file_and_nothing_may_follow() {
    let h = header(Compression::Zstd);
    let mut file = encode_preamble(&h);
    let mut enc = BlockEncoder::new(1, 0).unwrap();
    let mut batch = frames(0, 10);
    encode_footer(&mut batch, &crane_runfile::Footer::default());
    file.extend_from_slice(enc.encode(&batch).unwrap());
    let run = read(&file).unwrap();
    assert!(run.is_closed(), "{:?}", run.problem);
    let end = file.len() as u64;
    file.extend_from_slice(enc.encode(&frames(10, 1)).unwrap());
    let run = read(&file).unwrap();
    match run.problem {
        Some(ReadProblem::Corrupt { offset, what, .. }) => {
            assert_eq!(offset, end);
            assert!(what.contains("data after the end record"), "{what}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_block_in_a_version_1_file_is_corrupt_and_a_block_never_holds_a_block() {
    let mut file = encode_preamble(&header(Compression::None));
    let at = file.len() as u64;
    let mut enc = BlockEncoder::new(3, 0).unwrap();
    let block = enc.encode(&frames(0, 3)).unwrap().to_vec();
    file.extend_from_slice(&block);
    match read(&file).unwrap().problem {
        Some(ReadProblem::Corrupt { offset, what, .. }) => {
            assert_eq!(offset, at);
            assert!(what.contains("not defined in format version 1"), "{what}");
        }
        other => panic!("{other:?}"),
    }
    let mut file = encode_preamble(&header(Compression::Zstd));
    file.extend_from_slice(enc.encode(&block).unwrap());
    match read(&file).unwrap().problem {
        Some(ReadProblem::InBlock {
            offset_in_block: 0,
            what,
            ..
        }) => assert!(what.contains("inside a zstd block"), "{what}"),
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_block_that_decompresses_to_another_length_is_corrupt() {
    let mut file = encode_preamble(&header(Compression::Zstd));
    let at = file.len();
    let mut enc = BlockEncoder::new(3, 0).unwrap();
    file.extend_from_slice(enc.encode(&frames(0, 3)).unwrap());
    // Say one byte more, and mend the block's checksum.
    let raw = u32::from_le_bytes(file[at + 12..at + 16].try_into().unwrap());
    file[at + 12..at + 16].copy_from_slice(&(raw + 1).to_le_bytes());
    let end = file.len() - 4;
    let crc = crc32fast::hash(&file[at + 4..end]);
    file[end..].copy_from_slice(&crc.to_le_bytes());
    assert_eq!(
        u16::from_le_bytes([file[at + 4], file[at + 5]]),
        BLOCK_CHANNEL
    );
    match read(&file).unwrap().problem {
        Some(ReadProblem::Corrupt { what, .. }) => {
            assert!(what.contains("its length says"), "{what}")
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn the_encoder_reuses_its_buffer_and_refuses_levels_out_of_range() {
    let batch = frames(0, 100);
    let mut enc = BlockEncoder::new(3, batch.len()).unwrap();
    let first = enc.encode(&batch).unwrap().as_ptr();
    let again = enc.encode(&frames(100, 100)).unwrap().as_ptr();
    assert_eq!(first, again, "no reallocation");
    for level in [0, 20, -1] {
        let e = BlockEncoder::new(level, 0).unwrap_err();
        assert!(e.to_string().contains("1 <= level <= 19"), "{e}");
    }
}
