//! The logger and its run files, end to end: the real binaries over real iceoryx2, and
//! `cranectl export`, `report` and `replay` on the files they wrote.

mod support;

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;
use support::*;

/// A fresh directory for a test's run files.
fn run_dir(name: &str) -> PathBuf {
    let d = tmp(&format!("runs-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn only_file(dir: &Path) -> PathBuf {
    let files: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "cranerun"))
        .collect();
    assert_eq!(files.len(), 1, "{files:?}");
    files[0].clone()
}

fn lockstep_run(name: &str, seconds: &str) -> (Value, PathBuf, PathBuf) {
    let dir = run_dir(name);
    let p = prefix(name);
    let out: Value = serde_json::from_str(&ok(&cranectl(&[
        "run",
        "--mode",
        "lockstep",
        "--controller",
        "planned-tracking",
        "--prefix",
        &p,
        "--duration",
        seconds,
        "--log-dir",
        dir.to_str().unwrap(),
        "--json",
    ])))
    .unwrap();
    let file = only_file(&dir);
    (out, file, dir)
}

/// A lockstep minute (60 000 ticks) is in the run file whole: no gap, a record for
/// every tick on every tick channel; `report` scores it as `run` did, `export` writes
/// every record, and `replay` reproduces every force bit for bit.
#[test]
fn a_lockstep_minute_is_logged_whole_and_replays_bit_for_bit() {
    let _one = one_rig_at_a_time();
    let (run, file, dir) = lockstep_run("minute", "60");
    let log = &run["logger"];
    assert_eq!(log["path"], file.to_str().unwrap(), "{log}");
    for channel in ["sensor", "command", "supervisor"] {
        assert_eq!(log["gaps"][channel], 0, "{channel}: {log}");
    }
    // 60 000 ticks, and the closing sample of the simulator; the controller answers
    // every tick, the supervisor judges every sample.
    assert_eq!(log["records"]["sensor"], 60_001, "{log}");
    assert_eq!(log["records"]["command"], 60_000, "{log}");
    assert_eq!(log["records"]["supervisor"], 60_001, "{log}");
    assert!(log["write_error"].is_null());

    let report: Value = serde_json::from_str(&ok(&cranectl(&[
        "report",
        file.to_str().unwrap(),
        "--json",
    ])))
    .unwrap();
    assert_eq!(report["closed"], true, "{report}");
    for key in [
        "transport_time_s",
        "max_swing_rad",
        "final_position_error_m",
        "peak_force_n",
        "control_effort_n2_s",
    ] {
        assert_eq!(report[key], run[key], "{key}");
    }
    assert_eq!(
        report["git_revision"].as_str().map(str::is_empty),
        Some(false)
    );

    let replay = ok(&cranectl(&["replay", file.to_str().unwrap()]));
    assert!(
        replay.contains("replayed 60000 commands with planned-tracking: identical"),
        "{replay}"
    );
    // Another controller over the same samples diverges, and says where.
    let lqr = tmp("replay-lqr.toml");
    std::fs::write(&lqr, "[control]\ncontroller = \"lqr\"\n").unwrap();
    let out = cranectl(&[
        "replay",
        file.to_str().unwrap(),
        "--config",
        lqr.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("first at tick"), "{err}");

    let csv = dir.join("csv");
    ok(&cranectl(&[
        "export",
        file.to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
    ]));
    let sensor = std::fs::read_to_string(csv.join("sensor.csv")).unwrap();
    assert_eq!(sensor.lines().count(), 60_002, "header and every record");
    assert!(sensor.starts_with("seq,stamp_ns,deadline_ns,x_m,"));
    let _ = std::fs::remove_dir_all(dir);
    let _ = std::fs::remove_file(lqr);
}

/// A damaged file: a flipped byte and a cut tail are reported with their byte offset,
/// and everything before them is still read; a damaged header is refused, naming it.
#[test]
fn a_corrupt_or_cut_file_is_read_up_to_the_damage() {
    let _one = one_rig_at_a_time();
    let (_, file, dir) = lockstep_run("corrupt", "2");
    let bytes = std::fs::read(&file).unwrap();
    let rows = |csv: &Path| {
        std::fs::read_to_string(csv.join("sensor.csv"))
            .unwrap()
            .lines()
            .count()
            - 1
    };

    let flipped = dir.join("flipped.cranerun");
    let mut b = bytes.clone();
    let at = b.len() * 3 / 5;
    b[at] ^= 0x40;
    std::fs::write(&flipped, &b).unwrap();
    let csv = dir.join("csv-flipped");
    let out = cranectl(&[
        "export",
        flipped.to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
    ]);
    ok(&out);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("corrupt record at byte offset"), "{err}");
    let n = rows(&csv);
    assert!(n > 500 && n < 2001, "{n} sensor rows before the damage");

    let cut = dir.join("cut.cranerun");
    std::fs::write(&cut, &bytes[..bytes.len() - 100]).unwrap();
    let out = cranectl(&["report", cut.to_str().unwrap()]);
    ok(&out);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("byte offset"), "{err}");
    assert!(err.contains("whole records before it"), "{err}");

    let header = dir.join("header.cranerun");
    let mut b = bytes.clone();
    b[40] ^= 0x01;
    std::fs::write(&header, &b).unwrap();
    let out = cranectl(&["report", header.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("header"), "{err}");
    let _ = std::fs::remove_dir_all(dir);
}

/// The logger killed (SIGKILL) mid-run and restarted: the control loop does not notice
/// (no sensor sample lost on the rig, the supervisor stays armed), the first file is
/// readable to its last whole record, and the restarted logger reports the ticks it
/// missed as a gap.
#[test]
fn a_killed_logger_leaves_a_readable_file_and_the_restart_reports_the_gap() {
    let _one = one_rig_at_a_time();
    let p = prefix("logger-kill");
    let dir = run_dir("kill");
    let logger_args = [
        "--prefix",
        p.as_str(),
        "--dir",
        dir.to_str().unwrap(),
        "--run-id",
        "first",
    ];
    let mut procs = Procs::default();
    let watch = Watch::new(&p);
    let first = procs.start("crane-logger", LOGGER, &logger_args);
    let rig = start_rig(&mut procs, &p, None);
    ok(&cranectl(&["move", "0.4", "--prefix", &p]));
    let mut sensors = Vec::new();
    let mut verdicts = Vec::new();
    let mut collect = |sensors: &mut Vec<crane_ipc::SensorSample>| {
        sensors.extend(watch.sensors());
        verdicts.extend(watch.verdicts());
    };
    assert!(until(Duration::from_secs(10), || {
        collect(&mut sensors);
        sensors.len() > 1000
    }));
    procs.signal(first, nix::sys::signal::Signal::SIGKILL);
    let _ = procs.child(first).wait();
    let killed_at = sensors.last().unwrap().seq;
    assert!(until(Duration::from_secs(10), || {
        collect(&mut sensors);
        sensors.last().unwrap().seq > killed_at + 500
    }));
    let second = procs.start(
        "crane-logger",
        LOGGER,
        &[
            "--prefix",
            p.as_str(),
            "--dir",
            dir.to_str().unwrap(),
            "--run-id",
            "second",
        ],
    );
    assert!(until(Duration::from_secs(10), || {
        collect(&mut sensors);
        sensors.last().unwrap().seq > killed_at + 2000
    }));
    procs.signal(second, nix::sys::signal::Signal::SIGTERM);
    let (_, child) = procs.0.remove(second);
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(0));
    let report: Value = serde_json::from_str(String::from_utf8_lossy(&out.stdout).trim()).unwrap();
    let missed = report["gaps"]["sensor"].as_u64().unwrap();
    assert!(
        missed > 500,
        "the restarted logger reports what it missed: {report}"
    );
    assert_eq!(report["gap_ranges"][0][1], 0, "{report}");

    // The loop did not notice: every tick on the rig, the supervisor armed throughout.
    collect(&mut sensors);
    for w in sensors.windows(2) {
        assert_eq!(w[1].seq, w[0].seq + 1, "the test's own watch lost samples");
    }
    let armed = crane_ipc::supervisor_state::ARMED;
    assert!(
        verdicts
            .iter()
            .skip_while(|v| v.state != armed)
            .all(|v| v.state == armed),
        "the supervisor tripped while the logger died"
    );
    assert!(procs.child(rig.sim).try_wait().unwrap().is_none());

    // The killed logger's file: no end record, read to its last whole record.
    let first_file = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.to_str().unwrap().ends_with("-first.cranerun"))
        .unwrap();
    let out = cranectl(&["report", first_file.to_str().unwrap(), "--json"]);
    let rep: Value = serde_json::from_str(&ok(&out)).unwrap();
    assert_eq!(rep["closed"], false, "{rep}");
    let recorded = rep["records"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r[0] == "sensor")
        .unwrap()[1]
        .as_u64()
        .unwrap();
    assert!(recorded > 500, "{rep}");
    let _ = std::fs::remove_dir_all(dir);
}

/// `cranectl run` logs by default and prints where.
#[test]
fn run_writes_a_run_file_by_default_and_says_where() {
    let _one = one_rig_at_a_time();
    let cwd = run_dir("default");
    let out = Command::new(CRANECTL)
        .args([
            "run",
            "--mode",
            "lockstep",
            "--duration",
            "1",
            "--prefix",
            &prefix("default"),
        ])
        .current_dir(&cwd)
        .output()
        .unwrap();
    let text = ok(&out);
    let file = only_file(&cwd.join("runs"));
    assert!(
        text.contains(&format!(
            "run file: runs/{}",
            file.file_name().unwrap().to_str().unwrap()
        )),
        "{text}"
    );
    let _ = std::fs::remove_dir_all(cwd);
}

/// Below `logger.min_free_mib` of free space the logger refuses to start, saying how
/// much there is and which setting asks for more (the same check stops writing during a
/// run: `crane_node::logger`'s unit tests show a failed write stopping it cleanly).
#[test]
fn the_logger_refuses_to_start_on_a_full_disk() {
    let dir = run_dir("full");
    let config = dir.join("huge.toml");
    std::fs::write(&config, "[logger]\nmin_free_mib = 1000000\n").unwrap();
    let out = Command::new(LOGGER)
        .args([
            "--config",
            config.to_str().unwrap(),
            "--prefix",
            &prefix("full"),
            "--dir",
            dir.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("MiB free, logger.min_free_mib = 1000000"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(dir);
}
