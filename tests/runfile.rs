//! `cranectl report`, `export` and `replay` on run files made here, record by record, to
//! hold what a logger rarely writes: gap records whose ranges cannot be true, and
//! records with nothing to replay (docs/run-file.md).

mod support;

use crane_config::Config;
use crane_ipc::{CommandSample, SensorSample, sensor_flags};
use crane_node::record::{self, channel};
use crane_runfile::{GapRecord, Writer};
use serde_json::Value;
use std::path::{Path, PathBuf};
use support::*;

/// What goes into a made file, in order.
enum Item {
    /// The sensor sample of tick `seq` (and, with `true`, the command answering it).
    Tick(u64, bool),
    /// The command answering tick `seq` alone.
    Command(u64),
    Gap(u64, u64),
}

/// The command answering `s`.
fn command(s: &SensorSample) -> CommandSample {
    CommandSample {
        seq: s.seq,
        stamp_ns: s.stamp_ns + 50_000,
        sensor_stamp_ns: s.stamp_ns,
        target_m: 0.4,
        ..CommandSample::default()
    }
}

/// Tick `seq` of a real-time run at 1 kHz that started at 5 s on the monotonic clock.
fn sensor(seq: u64) -> SensorSample {
    let t = 5_000_000_000 + seq * 1_000_000;
    SensorSample {
        seq,
        stamp_ns: t + 20_000,
        deadline_ns: t,
        truth: [0.0; 4],
        flags: sensor_flags::TRUTH_VALID,
        ..SensorSample::default()
    }
}

/// A run file of the built-in configuration holding `items`; closed, or not.
fn made(name: &str, items: &[Item], closed: bool) -> PathBuf {
    let config = Config::default_sim();
    let header = record::header(&config, name, 1_800_000_000_000_000_000, 4_000_000_000);
    let path = tmp(&format!("{name}.cranerun"));
    let mut w = Writer::new(Vec::new(), &header).unwrap();
    for item in items {
        match *item {
            Item::Tick(seq, answered) => {
                let s = sensor(seq);
                w.record(channel::SENSOR, record::bytes(&s)).unwrap();
                if answered {
                    w.record(channel::COMMAND, record::bytes(&command(&s)))
                        .unwrap();
                }
            }
            Item::Command(seq) => w
                .record(channel::COMMAND, record::bytes(&command(&sensor(seq))))
                .unwrap(),
            Item::Gap(from_seq, to_seq) => w
                .gap(&GapRecord {
                    channel: channel::SENSOR,
                    from_seq,
                    to_seq,
                })
                .unwrap(),
        }
    }
    let bytes = if closed {
        // Ten seconds after the start.
        let footer = w.footer(1_800_000_010_000_000_000, "closed cleanly");
        w.finish(&footer).unwrap()
    } else {
        // What a logger killed after its last batch leaves: every record written, no
        // end record.
        w.flush().unwrap();
        w.get_ref().clone()
    };
    std::fs::write(&path, bytes).unwrap();
    path
}

fn ticks(range: std::ops::Range<u64>, answered: bool) -> impl Iterator<Item = Item> {
    range.map(move |k| Item::Tick(k, answered))
}

fn report_json(path: &Path) -> (Value, String) {
    let out = cranectl(&["report", path.to_str().unwrap(), "--json"]);
    let json = serde_json::from_str(&ok(&out)).unwrap();
    (json, String::from_utf8_lossy(&out.stderr).into_owned())
}

fn lost_sensor_samples(report: &Value) -> u64 {
    report["gaps"]
        .as_array()
        .unwrap()
        .iter()
        .find(|g| g[0] == "sensor")
        .unwrap()[1]
        .as_u64()
        .unwrap()
}

/// A CRC-valid gap record of every seq, 0 to u64::MAX, between two consecutive sensor
/// records is damage: reported with its byte offset, not counted as 18446744073709551615
/// lost samples, not exported; a true gap beside it still counts.
#[test]
fn a_gap_of_every_seq_is_reported_as_damage_not_as_lost_samples() {
    let mut items: Vec<Item> = ticks(0..1000, true).collect();
    items.push(Item::Gap(0, u64::MAX));
    items.extend(ticks(1000..1200, true));
    items.push(Item::Gap(1200, 1299)); // a true gap: ticks 1200 to 1299 are not there
    items.extend(ticks(1300..2000, true));
    let file = made("every-seq", &items, true);

    let (rep, stderr) = report_json(&file);
    assert_eq!(lost_sensor_samples(&rep), 100, "{rep}");
    let damaged = rep["damaged_gaps"].as_array().unwrap();
    assert_eq!(damaged.len(), 1, "{rep}");
    let d = damaged[0].as_str().unwrap();
    assert!(
        d.contains("implausible gap record at byte offset")
            && d.contains("samples 0 to 18446744073709551615")
            && d.contains("has seq 1000"),
        "{d}"
    );
    assert!(stderr.contains("implausible gap record"), "{stderr}");
    assert_eq!(rep["closed"], true);

    let text = ok(&cranectl(&["report", file.to_str().unwrap()]));
    assert!(text.contains("damage: implausible gap record"), "{text}");
    assert!(text.contains("sensor 100"), "{text}");
    assert!(!text.contains("sensor 18446744073709551615"), "{text}");

    let csv = tmp("every-seq-csv");
    ok(&cranectl(&[
        "export",
        file.to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
    ]));
    let gaps = std::fs::read_to_string(csv.join("gaps.csv")).unwrap();
    let lines: Vec<&str> = gaps.lines().collect();
    assert_eq!(lines.len(), 2, "{gaps}");
    assert_eq!(
        lines[0],
        "channel,from_seq,to_seq,lost,offset,offset_in_block"
    );
    assert!(lines[1].starts_with("sensor,1200,1299,100,"), "{gaps}");
    let _ = std::fs::remove_dir_all(csv);
    let _ = std::fs::remove_file(file);
}

/// A gap record at the end of a file that was not closed has no record after it: it is
/// bounded by the ticks the run can have had by the time the file was last written (one
/// per period after the last sensor sample). A few ticks are plausible; a range up to
/// u64::MAX is not.
#[test]
fn a_gap_after_the_last_record_is_bounded_by_the_runs_duration() {
    let mut items: Vec<Item> = ticks(0..500, false).collect();
    items.push(Item::Gap(500, 520));
    let plausible = made("tail-plausible", &items, false);
    let (rep, _) = report_json(&plausible);
    assert_eq!(rep["closed"], false);
    assert_eq!(rep["damaged_gaps"].as_array().unwrap().len(), 0, "{rep}");
    assert_eq!(lost_sensor_samples(&rep), 21);

    items.pop();
    items.push(Item::Gap(500, u64::MAX));
    let damaged = made("tail-damaged", &items, false);
    let (rep, _) = report_json(&damaged);
    assert_eq!(lost_sensor_samples(&rep), 0, "{rep}");
    let d = rep["damaged_gaps"][0].as_str().unwrap();
    assert!(d.contains("more than the run could have had"), "{d}");
    let _ = std::fs::remove_file(plausible);
    let _ = std::fs::remove_file(damaged);
}

/// `replay` of a record with nothing to replay is an error, exit code 2, saying why:
/// no command records at all, or commands whose sensor samples are not in the record.
#[test]
fn replay_with_nothing_to_replay_is_an_error() {
    let no_commands = made(
        "no-commands",
        &ticks(0..300, false).collect::<Vec<_>>(),
        true,
    );
    let out = cranectl(&["replay", no_commands.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("nothing to replay") && err.contains("no command records"),
        "{err}"
    );
    assert!(err.contains("300 sensor samples"), "{err}");
    assert!(!String::from_utf8_lossy(&out.stdout).contains("identical"));
    let out = cranectl(&["replay", no_commands.to_str().unwrap(), "--json"]);
    assert_eq!(out.status.code(), Some(2));

    // The commands of ticks 100 to 199, the sensor samples of 0 to 99 only.
    let mut items: Vec<Item> = ticks(0..100, false).collect();
    items.extend((100..200).map(Item::Command));
    let file = made("commands-only", &items, true);
    let out = cranectl(&["replay", file.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("nothing to replay")
            && err.contains("100 command records")
            && err.contains("sensor sample of tick 100"),
        "{err}"
    );
    let _ = std::fs::remove_file(no_commands);
    let _ = std::fs::remove_file(file);
}
