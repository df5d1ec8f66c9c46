//! Implausible gap records: whole, CRC-valid frames whose ranges cannot be true, set
//! apart as damage by `RunFile::check_gaps` (docs/run-file.md, "Implausible gap records").

use crane_runfile::{
    ChannelInfo, Compression, FORMAT_VERSION_PLAIN, GapBounds, GapRecord, Header, ImplausibleGap,
    Record, RunFile, Sequenced, Writer, read,
};

/// Channel 1: numbered, payload `seq` and a time stamp (ns), both u64 LE. Channel 2: not
/// numbered, 4 bytes.
const TICK: u16 = 1;
const OTHER: u16 = 2;

fn header() -> Header {
    Header {
        format_version: FORMAT_VERSION_PLAIN,
        compression: Compression::None,
        run_id: "gaps".into(),
        start_unix_ns: 0,
        start_monotonic_ns: 0,
        host: "test".into(),
        git_revision: "test".into(),
        controller: "lqr".into(),
        controller_detail: String::new(),
        config_toml: String::new(),
        channels: vec![
            ChannelInfo {
                id: TICK,
                name: "tick".into(),
                type_name: "Tick".into(),
                record_size: 16,
            },
            ChannelInfo {
                id: OTHER,
                name: "other".into(),
                type_name: "Other".into(),
                record_size: 4,
            },
        ],
    }
}

enum Item {
    /// A record of the numbered channel: seq, at the time seq ms.
    Tick(u64),
    Other,
    Gap(u64, u64),
}

fn file(items: &[Item]) -> RunFile {
    let mut w = Writer::new(Vec::new(), &header()).unwrap();
    for item in items {
        match *item {
            Item::Tick(seq) => {
                let mut p = [0u8; 16];
                p[..8].copy_from_slice(&seq.to_le_bytes());
                p[8..].copy_from_slice(&(seq * 1_000_000).to_le_bytes());
                w.record(TICK, &p).unwrap();
            }
            Item::Other => w.record(OTHER, &[7; 4]).unwrap(),
            Item::Gap(from_seq, to_seq) => w
                .gap(&GapRecord {
                    channel: TICK,
                    from_seq,
                    to_seq,
                })
                .unwrap(),
        }
    }
    let footer = w.footer(1, "clean stop");
    read(&w.finish(&footer).unwrap()).unwrap()
}

fn seq_of(r: &Record) -> Option<Sequenced> {
    (r.channel == TICK).then(|| Sequenced {
        seq: u64::from_le_bytes(r.payload[..8].try_into().unwrap()),
        at_ns: u64::from_le_bytes(r.payload[8..].try_into().unwrap()),
    })
}

/// End of the run at `end_ms`, one tick per ms at most.
fn bounds(end_ms: u64) -> GapBounds<fn(&Record) -> Option<Sequenced>> {
    GapBounds {
        seq_of,
        end_ns: end_ms * 1_000_000,
        min_tick_ns: 1_000_000,
    }
}

fn lost(run: &RunFile) -> u64 {
    run.lost_samples()
        .iter()
        .find(|(id, _)| *id == TICK)
        .unwrap()
        .1
}

#[test]
fn a_gap_of_every_seq_before_a_record_is_damage_not_lost_samples() {
    use Item::*;
    let mut run = file(&[Tick(0), Tick(1), Gap(0, u64::MAX), Tick(2), Other]);
    assert_eq!(lost(&run), u64::MAX, "unchecked, it counts every seq");
    assert_eq!(run.check_gaps(&bounds(1000)), 1);
    assert!(run.gaps.is_empty());
    assert_eq!(lost(&run), 0);
    let records = run.records.clone();
    match &run.implausible_gaps[..] {
        [
            d @ ImplausibleGap::PastNextRecord {
                offset,
                in_block: None,
                gap,
                next_offset,
                next_in_block: None,
                next_seq: 2,
            },
        ] => {
            assert_eq!(gap.to_seq, u64::MAX);
            assert_eq!(*next_offset, records[2].offset);
            assert!(*offset < *next_offset && *offset > records[1].offset);
            assert_eq!(d.offset(), *offset);
            let msg = d.to_string();
            assert!(
                msg.contains(&format!("byte offset {offset}"))
                    && msg.contains("samples 0 to 18446744073709551615")
                    && msg.contains("has seq 2")
                    && msg.contains("not counted"),
                "{msg}"
            );
        }
        other => panic!("{other:?}"),
    }
    // The records are all still there: the damage is the gap alone.
    assert_eq!(run.records.len(), 4);
    assert!(run.problem.is_none());
}

#[test]
fn a_gap_that_ends_at_its_next_records_seq_is_damage_one_before_is_not() {
    use Item::*;
    let mut run = file(&[Tick(1), Gap(2, 5), Tick(5), Gap(6, 8), Tick(9)]);
    assert_eq!(run.check_gaps(&bounds(1000)), 1);
    assert_eq!(run.gaps.len(), 1);
    assert_eq!(run.gaps[0].record.from_seq, 6);
    assert_eq!(lost(&run), 3);
    assert!(matches!(
        run.implausible_gaps[0],
        ImplausibleGap::PastNextRecord { next_seq: 5, .. }
    ));
}

#[test]
fn what_the_logger_writes_is_plausible() {
    use Item::*;
    // Joined mid-run (the ticks before the first record), a loss, a restart of the
    // numbering (the first ticks of the new lifetime lost), the records of a channel
    // without numbers between them.
    let mut run = file(&[
        Gap(0, 699),
        Tick(700),
        Other,
        Tick(701),
        Gap(702, 1500),
        Tick(1501),
        Other,
        Gap(0, 2),
        Tick(3),
        Tick(4),
    ]);
    assert_eq!(
        run.check_gaps(&bounds(2000)),
        0,
        "{:?}",
        run.implausible_gaps
    );
    assert_eq!(run.gaps.len(), 3);
    assert_eq!(lost(&run), 700 + 799 + 3);
}

#[test]
fn a_gap_after_the_last_record_is_bounded_by_the_time_left() {
    use Item::*;
    // The last record: seq 100 at 100 ms; the run ends at 1000 ms, one tick per ms at
    // most: seq 1001 at the very most (900 ticks, and one for the margin).
    let mut run = file(&[Tick(99), Tick(100), Gap(101, 1001)]);
    assert_eq!(run.check_gaps(&bounds(1000)), 0);
    let mut run = file(&[Tick(99), Tick(100), Gap(101, 1002)]);
    assert_eq!(run.check_gaps(&bounds(1000)), 1);
    match &run.implausible_gaps[0] {
        d @ ImplausibleGap::BeyondRun {
            most: 1001, gap, ..
        } => {
            assert_eq!(gap.lost(), 902);
            let msg = d.to_string();
            assert!(
                msg.contains("(902 samples)") && msg.contains("seq 1001 at most"),
                "{msg}"
            );
        }
        other => panic!("{other:?}"),
    }
    // Without any record of the channel: one tick per ms since the clock's zero.
    let mut run = file(&[Other, Gap(0, 5000)]);
    assert_eq!(run.check_gaps(&bounds(5000)), 0);
    let mut run = file(&[Other, Gap(0, 5001)]);
    assert_eq!(run.check_gaps(&bounds(5000)), 1);
    assert!(matches!(
        run.implausible_gaps[0],
        ImplausibleGap::BeyondRun { most: 5000, .. }
    ));
    // The whole range, with nothing after it, from the time bound alone.
    let mut run = file(&[Tick(0), Gap(0, u64::MAX)]);
    assert_eq!(run.check_gaps(&bounds(1000)), 1);
}

#[test]
fn without_a_time_bound_only_the_neighbours_count() {
    use Item::*;
    let mut run = file(&[Tick(10), Gap(11, u64::MAX)]);
    let neighbours_only = GapBounds {
        seq_of,
        end_ns: 0,
        min_tick_ns: 0,
    };
    assert_eq!(run.check_gaps(&neighbours_only), 0);
    let mut run = file(&[Tick(10), Gap(11, u64::MAX), Tick(12)]);
    assert_eq!(run.check_gaps(&neighbours_only), 1);
}

#[test]
fn checking_twice_changes_nothing_more() {
    use Item::*;
    let mut run = file(&[Tick(1), Gap(2, 9), Tick(5), Gap(6, 8), Tick(9)]);
    assert_eq!(run.check_gaps(&bounds(1000)), 1);
    let once = run.clone();
    assert_eq!(run.check_gaps(&bounds(1000)), 0);
    assert_eq!(run, once);
}
