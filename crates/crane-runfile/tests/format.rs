//! Round trip, truncation, corruption and writer checks of the run-file format.

use crane_runfile::{
    ChannelInfo, Compression, END_CHANNEL, FORMAT_VERSION_PLAIN, FRAME_SYNC, Footer, GAP_CHANNEL,
    Gap, GapRecord, Header, MAGIC, ReadProblem, Record, RunFileError, Writer, encode_footer,
    encode_frame, encode_gap, encode_preamble, frame_len, read,
};
use proptest::prelude::*;

fn header(sizes: &[u32]) -> Header {
    Header {
        format_version: FORMAT_VERSION_PLAIN,
        compression: Compression::None,
        run_id: "2024-05-01T10-00-00-test".into(),
        start_unix_ns: 1_714_557_600_123_456_789,
        start_monotonic_ns: 987_654_321,
        host: "lab-pc \u{e9}".into(),
        git_revision: "0123abcd".into(),
        controller: "lqr".into(),
        controller_detail: "K = [3.16, 4.2, -12.5, -1.1] \"quoted\"".into(),
        config_toml: "[plant]\nmass_kg = 1.0\n\n[control]\nperiod_s = 0.002\n".into(),
        channels: sizes
            .iter()
            .enumerate()
            .map(|(i, &size)| ChannelInfo {
                id: i as u16 * 3 + 1,
                name: format!("ch{i}"),
                type_name: format!("crane_ipc::Sample{i}"),
                record_size: size,
            })
            .collect(),
    }
}

/// What a test file contains, frame by frame.
#[derive(Debug, Clone)]
enum Item {
    Rec(u16, Vec<u8>),
    Gap(GapRecord),
}

/// A file built with the `encode_*` functions, with the offset of every frame.
struct Built {
    bytes: Vec<u8>,
    preamble_len: usize,
    /// `(offset, length, is a channel record)` of every frame, the end record last.
    frames: Vec<(usize, usize, bool)>,
    records: Vec<Record>,
    gaps: Vec<Gap>,
    footer: Footer,
}

fn build(header: &Header, items: &[Item]) -> Built {
    let mut bytes = encode_preamble(header);
    let preamble_len = bytes.len();
    let mut frames = Vec::new();
    let mut records = Vec::new();
    let mut gaps = Vec::new();
    for item in items {
        let at = bytes.len();
        match item {
            Item::Rec(ch, payload) => {
                encode_frame(&mut bytes, *ch, payload);
                records.push(Record {
                    channel: *ch,
                    offset: at as u64,
                    in_block: None,
                    payload: payload.clone(),
                });
            }
            Item::Gap(g) => {
                encode_gap(&mut bytes, g);
                gaps.push(Gap {
                    offset: at as u64,
                    in_block: None,
                    record: *g,
                });
            }
        }
        frames.push((at, bytes.len() - at, matches!(item, Item::Rec(..))));
    }
    let footer = Footer {
        end_unix_ns: 1_714_557_660_000_000_000,
        records: header
            .channels
            .iter()
            .map(|c| {
                (
                    c.id,
                    records.iter().filter(|r| r.channel == c.id).count() as u64,
                )
            })
            .collect(),
        gaps: vec![(1, 7)],
        note: "clean stop".into(),
    };
    let at = bytes.len();
    encode_footer(&mut bytes, &footer);
    frames.push((at, bytes.len() - at, false));
    Built {
        bytes,
        preamble_len,
        frames,
        records,
        gaps,
        footer,
    }
}

/// A small file: 20 records on 2 channels, 2 gaps, a footer.
fn small() -> (Header, Built) {
    let h = header(&[12, 5]);
    let mut items = Vec::new();
    for k in 0..20u8 {
        let ch = if k % 3 == 0 { 4 } else { 1 };
        let size = h.channel(ch).unwrap().record_size as usize;
        items.push(Item::Rec(
            ch,
            (0..size).map(|i| k.wrapping_mul(31) ^ i as u8).collect(),
        ));
        if k == 6 || k == 13 {
            items.push(Item::Gap(GapRecord {
                channel: ch,
                from_seq: u64::from(k) * 10,
                to_seq: u64::from(k) * 10 + 3,
            }));
        }
    }
    let built = build(&h, &items);
    (h, built)
}

#[test]
fn small_file_round_trips_and_matches_the_writer() {
    let (h, built) = small();
    let run = read(&built.bytes).unwrap();
    assert_eq!(run.header, h);
    assert_eq!(run.records, built.records);
    assert_eq!(run.gaps, built.gaps);
    assert_eq!(run.footer.as_ref(), Some(&built.footer));
    assert_eq!(run.problem, None);
    assert!(run.is_closed());
    assert_eq!(run.channel_info("ch1").unwrap().id, 4);
    assert!(run.channel_info("nope").is_none());
    assert_eq!(run.channel(4).count(), 7);
    assert_eq!(run.channel(1).count(), 13);
    assert_eq!(run.record_counts(), vec![(1, 13), (4, 7)]);
    assert_eq!(run.lost_samples(), vec![(1, 4), (4, 4)]);

    // The Writer writes the same bytes as the hand-batched encoders.
    let mut w = Writer::new(Vec::new(), &h).unwrap();
    let mut r = built.records.iter();
    let mut g = built.gaps.iter();
    for &(_, _, is_record) in &built.frames[..built.frames.len() - 1] {
        if is_record {
            let rec = r.next().unwrap();
            w.record(rec.channel, &rec.payload).unwrap();
        } else {
            w.gap(&g.next().unwrap().record).unwrap();
        }
    }
    let counted = w.footer(built.footer.end_unix_ns, "clean stop");
    assert_eq!(counted.records, built.footer.records);
    assert_eq!(counted.gaps, vec![(1, 4), (4, 4)]);
    let bytes = w.finish(&built.footer).unwrap();
    assert_eq!(bytes, built.bytes);
}

#[test]
fn layout_is_as_documented() {
    let (h, built) = small();
    let b = &built.bytes;
    assert_eq!(b[..8], MAGIC);
    assert_eq!(
        u32::from_le_bytes(b[8..12].try_into().unwrap()),
        FORMAT_VERSION_PLAIN
    );
    let hl = u32::from_le_bytes(b[12..16].try_into().unwrap()) as usize;
    assert_eq!(built.preamble_len, 20 + hl);
    let json: Header = serde_json::from_slice(&b[16..16 + hl]).unwrap();
    assert_eq!(json, h);
    assert_eq!(
        u32::from_le_bytes(b[16 + hl..20 + hl].try_into().unwrap()),
        crc32fast::hash(&b[16..16 + hl])
    );
    let f = &b[built.preamble_len..];
    assert_eq!(f[..4], *b"FCRM");
    assert_eq!(u32::from_le_bytes(f[..4].try_into().unwrap()), FRAME_SYNC);
    assert_eq!(u16::from_le_bytes([f[4], f[5]]), 4); // the first record is on channel id 4
    assert_eq!(f[6..8], [0, 0]);
    assert_eq!(u32::from_le_bytes(f[8..12].try_into().unwrap()), 5);
    assert_eq!(
        u32::from_le_bytes(f[17..21].try_into().unwrap()),
        crc32fast::hash(&f[4..17])
    );
    assert_eq!(frame_len(5), 21);
    // The gap frame and its payload.
    let (at, len, _) = built.frames[7];
    assert_eq!(len, 40);
    assert_eq!(u16::from_le_bytes([b[at + 4], b[at + 5]]), GAP_CHANNEL);
    let p = &b[at + 12..at + 36];
    assert_eq!(u16::from_le_bytes([p[0], p[1]]), 4);
    assert_eq!(p[2..8], [0; 6]);
    assert_eq!(u64::from_le_bytes(p[8..16].try_into().unwrap()), 60);
    assert_eq!(u64::from_le_bytes(p[16..24].try_into().unwrap()), 63);
    // The end frame: the footer JSON, last.
    let (at, len, _) = *built.frames.last().unwrap();
    assert_eq!(at + len, b.len());
    assert_eq!(u16::from_le_bytes([b[at + 4], b[at + 5]]), END_CHANNEL);
    let footer: Footer = serde_json::from_slice(&b[at + 12..at + len - 4]).unwrap();
    assert_eq!(footer, built.footer);
}

#[test]
fn truncation_at_every_byte_never_panics_and_keeps_whole_records() {
    let (_, built) = small();
    let b = &built.bytes;
    for cut in 0..=b.len() {
        let result = read(&b[..cut]);
        if cut < built.preamble_len {
            match result {
                Err(RunFileError::ShortPreamble { needed, available }) => {
                    assert_eq!(available, cut as u64);
                    assert!(needed > available, "cut {cut}");
                }
                other => panic!("cut {cut} inside the preamble: {other:?}"),
            }
            continue;
        }
        let run = result.unwrap_or_else(|e| panic!("cut {cut}: {e}"));
        let whole: Vec<_> = built
            .frames
            .iter()
            .filter(|&&(at, len, _)| at + len <= cut)
            .collect();
        let whole_records = whole.iter().filter(|f| f.2).count();
        assert_eq!(run.records.len(), whole_records, "cut {cut}");
        assert_eq!(run.records[..], built.records[..whole_records], "cut {cut}");
        let at_boundary =
            cut == built.preamble_len || built.frames.iter().any(|&(at, len, _)| at + len == cut);
        if at_boundary {
            assert_eq!(run.problem, None, "cut {cut}");
            assert_eq!(run.footer.is_some(), cut == b.len(), "cut {cut}");
        } else {
            let &(at, len, _) = built
                .frames
                .iter()
                .find(|&&(at, len, _)| at < cut && cut < at + len)
                .unwrap();
            assert_eq!(run.footer, None);
            match run.problem {
                Some(ReadProblem::Truncated {
                    offset,
                    needed,
                    available,
                    whole_records: w,
                }) => {
                    assert_eq!(offset, at as u64, "cut {cut}");
                    assert_eq!(available, (cut - at) as u64, "cut {cut}");
                    let expected_needed = if cut - at >= 12 { len } else { 16 };
                    assert_eq!(needed, expected_needed as u64, "cut {cut}");
                    assert_eq!(w, whole_records as u64, "cut {cut}");
                }
                ref other => panic!("cut {cut}: expected Truncated, got {other:?}"),
            }
        }
    }
}

#[test]
fn flipping_any_record_byte_is_detected_at_its_frame() {
    let (_, built) = small();
    for (k, &(at, len, _)) in built.frames.iter().enumerate() {
        let records_before = built.frames[..k].iter().filter(|f| f.2).count();
        for pos in at..at + len {
            for mask in [0x01u8, 0x80, 0xFF] {
                let mut b = built.bytes.clone();
                b[pos] ^= mask;
                let run = read(&b).unwrap_or_else(|e| panic!("flip at {pos}: {e}"));
                let problem = run
                    .problem
                    .unwrap_or_else(|| panic!("flip {mask:#04x} at {pos} silently accepted"));
                assert_eq!(problem.offset(), at as u64, "flip at {pos}: {problem}");
                assert_eq!(problem.whole_records(), records_before as u64);
                assert_eq!(run.records[..], built.records[..records_before]);
                assert!(
                    problem.to_string().contains(&format!("byte offset {at}")),
                    "{problem}"
                );
            }
        }
    }
}

#[test]
fn corruption_messages_name_offset_found_expected_and_whole_records() {
    let (_, built) = small();
    let (at, _, _) = built.frames[3]; // three channel records before it
    let problem = |b: &[u8]| read(b).unwrap().problem.unwrap().to_string();

    // A flipped payload byte: the checksum.
    let mut b = built.bytes.clone();
    b[at + 13] ^= 0x10;
    let msg = problem(&b);
    let stored = u32::from_le_bytes(b[at + 17..at + 21].try_into().unwrap());
    let computed = crc32fast::hash(&b[at + 4..at + 17]);
    assert_eq!(
        msg,
        format!(
            "corrupt record at byte offset {at}: checksum {stored:#010x} stored, \
             {computed:#010x} computed (3 whole records before it are intact)"
        )
    );

    // Bad sync.
    let mut b = built.bytes.clone();
    b[at] = b'X';
    let msg = problem(&b);
    assert!(
        msg.contains("bad frame sync") && msg.contains("0x4d524346"),
        "{msg}"
    );

    // Unknown channel.
    let mut b = built.bytes.clone();
    b[at + 4] = 9;
    assert!(problem(&b).contains("unknown channel 9"), "{}", problem(&b));

    // A length that is not the record size.
    let mut b = built.bytes.clone();
    b[at + 8] = 200;
    let msg = problem(&b);
    assert!(
        msg.contains("payload length 200") && msg.contains("record size 5"),
        "{msg}"
    );

    // Data after the end record.
    let mut b = built.bytes.clone();
    let end = b.len();
    encode_frame(&mut b, 1, &[0; 12]);
    let run = read(&b).unwrap();
    assert_eq!(run.footer.as_ref(), Some(&built.footer));
    assert_eq!(run.records, built.records);
    let p = run.problem.unwrap();
    assert_eq!(p.offset(), end as u64);
    assert!(p.to_string().contains("data after the end record"), "{p}");

    // Truncation message.
    let cut = &built.bytes[..at + 14];
    let msg = problem(cut);
    assert!(
        msg.contains(&format!("byte offset {at}"))
            && msg.contains("21 bytes needed")
            && msg.contains("14 present")
            && msg.contains("3 whole records"),
        "{msg}"
    );
}

#[test]
fn flipping_a_header_byte_is_an_error_naming_the_header_checksum() {
    let (_, built) = small();
    for pos in 16..built.preamble_len - 4 {
        let mut b = built.bytes.clone();
        b[pos] ^= 0x01;
        match read(&b) {
            Err(e @ RunFileError::Header { .. }) => {
                assert!(e.to_string().contains("header checksum"), "{e}");
            }
            other => panic!("flip at {pos}: {other:?}"),
        }
    }
    // The stored checksum itself.
    let mut b = built.bytes.clone();
    b[built.preamble_len - 1] ^= 0x40;
    assert!(
        read(&b)
            .unwrap_err()
            .to_string()
            .contains("header checksum")
    );
}

#[test]
fn preamble_errors() {
    let (_, built) = small();
    let mut b = built.bytes.clone();
    b[0] = b'X';
    let e = read(&b).unwrap_err();
    assert!(matches!(e, RunFileError::BadMagic { .. }), "{e}");
    assert!(e.to_string().contains("58 52 41"), "{e}");
    assert!(matches!(
        read(b"PK\x03\x04"),
        Err(RunFileError::BadMagic { .. })
    ));
    assert!(matches!(read(b""), Err(RunFileError::ShortPreamble { .. })));

    let mut b = built.bytes.clone();
    b[8] = 3;
    assert!(matches!(
        read(&b),
        Err(RunFileError::Version {
            found: 3,
            supported: 2
        })
    ));
    // Version 2 in the preamble, a version-1 header.
    let mut b = built.bytes.clone();
    b[8] = 2;
    let e = read(&b).unwrap_err();
    assert!(
        e.to_string()
            .contains("header format_version is 1, the preamble says 2"),
        "{e}"
    );

    let mut b = built.bytes.clone();
    b[15] = 0x7F; // header length far beyond the file
    assert!(matches!(read(&b), Err(RunFileError::ShortPreamble { .. })));

    // Valid checksum over invalid JSON.
    let mut b = MAGIC.to_vec();
    b.extend_from_slice(&1u32.to_le_bytes());
    b.extend_from_slice(&3u32.to_le_bytes());
    b.extend_from_slice(b"{x}");
    b.extend_from_slice(&crc32fast::hash(b"{x}").to_le_bytes());
    let e = read(&b).unwrap_err();
    assert!(e.to_string().contains("header JSON invalid"), "{e}");

    // Valid JSON, invalid channel table.
    let mut h = header(&[4, 4]);
    h.channels[1].id = h.channels[0].id;
    let e = read(&encode_preamble(&h)).unwrap_err();
    assert!(e.to_string().contains("declared twice"), "{e}");
}

#[test]
fn writer_refuses_undeclared_channels_and_wrong_sizes() {
    let h = header(&[12, 5]);
    let mut w = Writer::new(Vec::new(), &h).unwrap();
    match w.record(2, &[0; 12]) {
        Err(e @ RunFileError::UnknownChannel { channel: 2 }) => {
            assert!(e.to_string().contains("channel 2"), "{e}");
        }
        other => panic!("{other:?}"),
    }
    assert!(matches!(
        w.record(GAP_CHANNEL, &[0; 24]),
        Err(RunFileError::UnknownChannel { .. })
    ));
    match w.record(4, &[0; 6]) {
        Err(
            e @ RunFileError::WrongSize {
                channel: 4,
                expected: 5,
                got: 6,
                ..
            },
        ) => {
            let msg = e.to_string();
            assert!(
                msg.contains("channel 4") && msg.contains("\"ch1\"") && msg.contains("6 bytes"),
                "{msg}"
            );
            assert!(msg.contains("declares 5"), "{msg}");
        }
        other => panic!("{other:?}"),
    }
    assert!(matches!(
        w.gap(&GapRecord {
            channel: 3,
            from_seq: 0,
            to_seq: 1
        }),
        Err(RunFileError::UnknownChannel { channel: 3 })
    ));
    assert!(matches!(
        w.gap(&GapRecord {
            channel: 1,
            from_seq: 5,
            to_seq: 4
        }),
        Err(RunFileError::InvalidGap { .. })
    ));
    // Nothing refused was written.
    let bytes = w.finish(&Footer::default()).unwrap();
    let run = read(&bytes).unwrap();
    assert!(run.records.is_empty() && run.gaps.is_empty() && run.is_closed());

    let mut bad = header(&[4]);
    bad.channels[0].id = END_CHANNEL;
    assert!(matches!(
        Writer::new(Vec::new(), &bad),
        Err(RunFileError::InvalidHeader { .. })
    ));
}

#[test]
fn writer_stops_after_a_failed_write() {
    struct Full(usize);
    impl std::io::Write for Full {
        fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
            if self.0 == 0 {
                return Err(std::io::Error::other("disk full"));
            }
            let n = buf.len().min(self.0);
            self.0 -= n;
            Ok(n)
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }
    let h = header(&[8]);
    let mut w = Writer::new(Full(encode_preamble(&h).len() + 30), &h).unwrap();
    w.record(1, &[1; 8]).unwrap();
    assert!(matches!(w.record(1, &[2; 8]), Err(RunFileError::Io(_))));
    assert!(matches!(w.record(1, &[3; 8]), Err(RunFileError::Failed)));
    assert!(matches!(
        w.finish(&Footer::default()),
        Err(RunFileError::Failed)
    ));
}

#[test]
fn encode_frame_does_not_reallocate_with_enough_capacity() {
    let payload = [7u8; 100];
    let mut buf = Vec::with_capacity(10 * frame_len(payload.len()) + frame_len(24));
    let ptr = buf.as_ptr();
    let cap = buf.capacity();
    for ch in 0..10 {
        encode_frame(&mut buf, ch, &payload);
    }
    encode_gap(
        &mut buf,
        &GapRecord {
            channel: 0,
            from_seq: 1,
            to_seq: 2,
        },
    );
    assert_eq!(buf.len(), 10 * frame_len(100) + frame_len(24));
    assert_eq!(buf.as_ptr(), ptr);
    assert_eq!(buf.capacity(), cap);
}

/// One random operation: channel index, payload bytes (cut to the record size), kind (0: a
/// gap), gap start, gap span.
type Op = (usize, Vec<u8>, u8, u64, u64);

fn scenario() -> impl Strategy<Value = (Vec<u32>, Vec<Op>)> {
    (
        prop::collection::vec(0u32..48, 2..=3),
        prop::collection::vec(
            (
                0..3usize,
                prop::collection::vec(any::<u8>(), 48),
                0u8..8,
                any::<u64>(),
                0u64..1000,
            ),
            0..300,
        ),
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn random_runs_round_trip((sizes, ops) in scenario()) {
        let h = header(&sizes);
        let mut w = Writer::new(Vec::new(), &h).unwrap();
        let mut items = Vec::new();
        for (ch, bytes, kind, from, span) in ops {
            let info = &h.channels[ch % sizes.len()];
            if kind == 0 {
                let from = from / 2;
                let g = GapRecord { channel: info.id, from_seq: from, to_seq: from + span };
                w.gap(&g).unwrap();
                items.push(Item::Gap(g));
            } else {
                let payload = bytes[..info.record_size as usize].to_vec();
                w.record(info.id, &payload).unwrap();
                items.push(Item::Rec(info.id, payload));
            }
        }
        let built = build(&h, &items);
        let bytes = w.finish(&built.footer).unwrap();
        prop_assert_eq!(&bytes, &built.bytes);
        let run = read(&bytes).unwrap();
        prop_assert_eq!(&run.header, &h);
        prop_assert_eq!(&run.records, &built.records);
        prop_assert_eq!(&run.gaps, &built.gaps);
        prop_assert_eq!(run.footer.as_ref(), Some(&built.footer));
        prop_assert_eq!(&run.problem, &None);
        for c in &h.channels {
            let expected: Vec<_> = built.records.iter().filter(|r| r.channel == c.id).collect();
            let got: Vec<_> = run.channel(c.id).collect();
            prop_assert_eq!(got, expected);
        }
    }

    #[test]
    fn random_bytes_after_a_header_never_panic(tail in prop::collection::vec(any::<u8>(), 0..200)) {
        let h = header(&[4, 0]);
        let mut bytes = encode_preamble(&h);
        bytes.extend_from_slice(&tail);
        let _ = read(&bytes).unwrap();
        let _ = read(&tail);
    }
}
