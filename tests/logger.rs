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
    // Where the time went, from the stage stamps in the record: every tick of a
    // lockstep run has its controller's and supervisor's stamps, and no deadline.
    let stages = report["lifetimes"][0]["timing"]["stages"]
        .as_array()
        .unwrap_or_else(|| panic!("report has the stage breakdown: {report}"));
    let count = |name: &str| {
        stages
            .iter()
            .find(|s| s["stage"] == name)
            .unwrap_or_else(|| panic!("{name} in {stages:?}"))["count"]
            .as_u64()
            .unwrap()
    };
    // 60 001 sensor samples (the closing one too) and verdicts, 60 000 commands.
    for (name, n) in [
        ("io-read", 60_001),
        ("sensor-to-verdict", 60_001),
        ("controller-wake", 60_000),
        ("controller-law", 60_000),
        ("sensor-to-command", 60_000),
    ] {
        assert_eq!(count(name), n, "{name}");
    }
    assert!(count("io-answered") >= 59_990, "{}", count("io-answered"));
    assert_eq!(count("io-wake"), 0, "lockstep has no deadline");
    assert_eq!(count("deadline-to-applied"), 0);

    let replay = ok(&cranectl(&["replay", file.to_str().unwrap()]));
    assert!(
        replay.contains("replayed 60000 commands with planned-tracking: identical"),
        "{replay}"
    );
    // Another controller over the same samples is a what-if: it differs, says where,
    // and exits 0.
    let lqr = tmp("replay-lqr.toml");
    std::fs::write(&lqr, "[control]\ncontroller = \"lqr\"\n").unwrap();
    let what_if = ok(&cranectl(&[
        "replay",
        file.to_str().unwrap(),
        "--config",
        lqr.to_str().unwrap(),
    ]));
    assert!(what_if.contains("first differs at tick"), "{what_if}");
    // The same what-if from a `--set`: named as such, the same first difference.
    let by_set = ok(&cranectl(&[
        "replay",
        file.to_str().unwrap(),
        "--set",
        "control.controller=lqr",
    ]));
    assert!(
        by_set.contains("with --set control.controller=lqr laid over"),
        "{by_set}"
    );
    let first = |t: &str| {
        t.lines()
            .find(|l| l.contains("first differs"))
            .map(str::to_owned)
    };
    assert_eq!(first(&by_set), first(&what_if));

    let csv = dir.join("csv");
    ok(&cranectl(&[
        "export",
        file.to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
    ]));
    let sensor = std::fs::read_to_string(csv.join("sensor.csv")).unwrap();
    assert_eq!(sensor.lines().count(), 60_002, "header and every record");
    assert!(sensor.starts_with("seq,lifetime,t_s,stamp_ns,deadline_ns,x_measured_m,"));
    let _ = std::fs::remove_dir_all(dir);
    let _ = std::fs::remove_file(lqr);
}

/// A logger that stops being scheduled mid-run (SIGSTOP for 0.4 s, far longer than its
/// 2048-sample buffers last at lockstep speed) still loses nothing: the lockstep
/// simulator holds its ticks until the logger has caught up, says how often it did,
/// and the run file is whole.
#[test]
fn a_lockstep_run_waits_for_a_stalled_logger_and_its_record_is_whole() {
    let _one = one_rig_at_a_time();
    let dir = run_dir("stalled");
    let p = prefix("stalled");
    let child = spawn_piped(Command::new(CRANECTL).args([
        "run",
        "--mode",
        "lockstep",
        "--prefix",
        &p,
        "--duration",
        "120",
        "--log-dir",
        dir.to_str().unwrap(),
        "--json",
    ]));
    // The logger has written its first batches of ticks (so it has told the simulator
    // how far it got): stall it.
    let logger = || {
        let found = children_of(child.id())
            .into_iter()
            .find(|(_, c)| c == "crane-logger")?;
        let file = std::fs::read_dir(&dir).ok()?.next()?.ok()?.path();
        (std::fs::metadata(file).ok()?.len() > 20_000).then_some(found.0)
    };
    let mut pid = None;
    assert!(
        until(Duration::from_secs(30), || {
            pid = logger();
            pid.is_some()
        }),
        "the logger never got going"
    );
    let pid = nix::unistd::Pid::from_raw(pid.unwrap() as i32);
    nix::sys::signal::kill(pid, nix::sys::signal::Signal::SIGSTOP).unwrap();
    std::thread::sleep(Duration::from_millis(400));
    nix::sys::signal::kill(pid, nix::sys::signal::Signal::SIGCONT).unwrap();
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    let run: Value = serde_json::from_slice(&out.stdout).unwrap();
    let log = &run["logger"];
    for channel in ["sensor", "command", "supervisor"] {
        assert_eq!(log["gaps"][channel], 0, "{channel}: {log}");
    }
    assert_eq!(log["records"]["sensor"], 120_001, "{log}");
    let sim = run["processes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["process"] == "crane-sim")
        .unwrap_or_else(|| panic!("the simulator reported: {run}"));
    let waits = sim["logger_waits"].as_u64().unwrap();
    assert!(waits >= 1, "the simulator held ticks for the logger: {sim}");
    println!("stalled logger: the simulator held {waits} ticks for it; no gap");
    let _ = std::fs::remove_dir_all(dir);
}

/// The logger compresses by default: the file is format version 2, every record is in
/// a zstd block, the blocks decode to what it received, and the file is less than half
/// the frames' size; with `logger.compression = "none"` it writes plain frames, a
/// version-1 file that `report` reads the same.
#[test]
fn the_logger_writes_zstd_blocks_by_default_and_plain_frames_with_none() {
    let _one = one_rig_at_a_time();
    let (run, file, dir) = lockstep_run("zstd", "2");
    let log = &run["logger"];
    let bytes = std::fs::read(&file).unwrap();
    let packed = crane_runfile::read(&bytes).unwrap();
    assert!(packed.is_closed(), "{:?}", packed.problem);
    assert_eq!(packed.header.compression, crane_runfile::Compression::Zstd);
    assert_eq!(u32::from_le_bytes(bytes[8..12].try_into().unwrap()), 2);
    assert!(packed.records.iter().all(|r| r.in_block.is_some()));
    let sensors = packed.channel(crane_node::record::channel::SENSOR).count() as u64;
    assert_eq!(sensors, log["records"]["sensor"].as_u64().unwrap(), "{log}");
    let (on_disk, frames) = (
        log["bytes"].as_u64().unwrap(),
        log["frame_bytes"].as_u64().unwrap(),
    );
    assert!(
        on_disk * 2 < frames,
        "{on_disk} bytes for {frames} of frames"
    );

    let plain_dir = run_dir("zstd-none");
    let config = tmp("zstd-none.toml");
    std::fs::write(&config, "[logger]\ncompression = \"none\"\n").unwrap();
    let p = prefix("zstd-none");
    ok(&cranectl(&[
        "run",
        "--mode",
        "lockstep",
        "--config",
        config.to_str().unwrap(),
        "--prefix",
        &p,
        "--duration",
        "2",
        "--log-dir",
        plain_dir.to_str().unwrap(),
        "--json",
    ]));
    let plain_file = only_file(&plain_dir);
    let plain_bytes = std::fs::read(&plain_file).unwrap();
    assert_eq!(
        u32::from_le_bytes(plain_bytes[8..12].try_into().unwrap()),
        1
    );
    let plain = crane_runfile::read(&plain_bytes).unwrap();
    assert!(plain.is_closed() && plain.records.iter().all(|r| r.in_block.is_none()));
    // Lockstep is deterministic: the same trajectory either way.
    let xs = |r: &crane_runfile::RunFile| -> Vec<f64> {
        r.channel(crane_node::record::channel::SENSOR)
            .map(|r| {
                crane_node::record::decode::<crane_ipc::SensorSample>(&r.payload)
                    .unwrap()
                    .x_m
            })
            .collect()
    };
    assert_eq!(xs(&plain), xs(&packed));
    for f in [&file, &plain_file] {
        let report: Value =
            serde_json::from_str(&ok(&cranectl(&["report", f.to_str().unwrap(), "--json"])))
                .unwrap();
        assert_eq!(report["closed"], true, "{report}");
        assert_eq!(
            report["final_position_error_m"],
            run["final_position_error_m"]
        );
    }
    let _ = std::fs::remove_dir_all(dir);
    let _ = std::fs::remove_dir_all(plain_dir);
    let _ = std::fs::remove_file(config);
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
    let second = procs.start_logger(&p, &dir, "second");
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
    let armed = crane_ipc::SupervisorState::Armed.code();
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

/// The run file of run id `id` in `dir`, if there is one yet.
fn find_file(dir: &Path, id: &str) -> Option<PathBuf> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.to_str().unwrap().ends_with(&format!("-{id}.cranerun")))
}

/// The run file of run id `id` in `dir`.
fn file_of(dir: &Path, id: &str) -> PathBuf {
    find_file(dir, id).unwrap_or_else(|| panic!("no run file of {id} in {}", dir.display()))
}

/// Wait until the logger of run id `id` has written `n` sensor records.
fn wait_for_records(dir: &Path, id: &str, n: usize) {
    assert!(
        until(Duration::from_secs(20), || find_file(dir, id).is_some_and(
            |f| {
                // A file just created may not have its header yet.
                crane_runfile::read(&std::fs::read(f).unwrap())
                    .is_ok_and(|r| r.channel(crane_node::record::channel::SENSOR).count() >= n)
            }
        )),
        "the logger of {id} did not write {n} sensor records within 20 s"
    );
}

/// The sensor samples of a run file, in file order.
fn sensors_in(file: &Path) -> Vec<crane_ipc::SensorSample> {
    let run = crane_runfile::read(&std::fs::read(file).unwrap()).unwrap();
    run.channel(crane_node::record::channel::SENSOR)
        .map(|r| crane_node::record::decode(&r.payload).unwrap())
        .collect()
}

/// What a SIGKILLed logger loses: the records it received but had not yet handed to the
/// OS (the page cache survives the process). Measured as the time from the newest
/// sensor sample in its file to the kill, over five kills at different phases of its
/// drain cycle: the logger writes every 10 ms batch straight through, so the loss is
/// about one drain period (docs/run-file.md, "The logger"); with a batch written only
/// every 100 ms it was up to 110 ms, 55 ms in the median.
#[test]
fn a_killed_logger_loses_at_most_about_one_drain_period() {
    let _one = one_rig_at_a_time();
    let p = prefix("kill-loss");
    let dir = run_dir("kill-loss");
    let mut procs = Procs::default();
    start_rig(&mut procs, &p, None);
    let mut lost_ms = Vec::new();
    for k in 0..5u64 {
        let id = format!("kill{k}");
        let logger = procs.start_logger(&p, &dir, &id);
        // Recording for a while, killed at a different phase of its cycle each time.
        wait_for_records(&dir, &id, 500);
        std::thread::sleep(Duration::from_millis(300 + 23 * k));
        let kill_ns = crane_tick::monotonic_ns();
        procs.signal(logger, nix::sys::signal::Signal::SIGKILL);
        let _ = procs.child(logger).wait();
        let sensors = sensors_in(&file_of(&dir, &id));
        assert!(
            sensors.len() > 500,
            "{id}: {} sensor records",
            sensors.len()
        );
        let newest = sensors.last().unwrap().stamp_ns;
        lost_ms.push(kill_ns.saturating_sub(newest) as f64 * 1e-6);
    }
    eprintln!("a SIGKILLed logger lost the last {lost_ms:.1?} ms of sensor records");
    let mut sorted = lost_ms.clone();
    sorted.sort_by(f64::total_cmp);
    assert!(
        sorted[2] < 25.0,
        "median loss {} ms: {lost_ms:?}",
        sorted[2]
    );
    assert!(
        sorted[4] < 60.0,
        "largest loss {} ms: {lost_ms:?}",
        sorted[4]
    );
    let _ = std::fs::remove_dir_all(dir);
}

/// The records of `channel` in a `report --json` or the logger's counts.
fn count(report: &Value, channel: &str) -> u64 {
    report["records"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r[0] == channel)
        .unwrap()[1]
        .as_u64()
        .unwrap()
}

/// A record with nothing to replay (the I/O process ran, no controller answered it):
/// `replay` says so and fails with exit code 2, where it used to print "identical to
/// the record, bit for bit" and succeed.
#[test]
fn replay_of_a_record_without_commands_fails() {
    let _one = one_rig_at_a_time();
    let p = prefix("no-commands");
    let dir = run_dir("no-commands");
    let mut procs = Procs::default();
    let logger = procs.start_logger(&p, &dir, "alone");
    procs.start("crane-sim", SIM, &["--prefix", &p]);
    wait_for_records(&dir, "alone", 300);
    let log = procs.terminate(logger);
    assert_eq!(log["records"]["command"], 0, "{log}");
    let file = file_of(&dir, "alone");
    let out = cranectl(&["replay", file.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("nothing to replay: the record has no command records"),
        "{err}"
    );
    assert!(String::from_utf8_lossy(&out.stdout).is_empty());
    let _ = std::fs::remove_dir_all(dir);
}

/// Free space falling below `logger.min_free_mib` mid-run: the logger closes the file
/// properly (the end record says why), writes nothing more, and its report counts the
/// records written (those in the file) apart from those dropped.
#[test]
fn a_logger_short_of_disk_space_closes_the_file_and_counts_the_drops() {
    let _one = one_rig_at_a_time();
    let p = prefix("space");
    let dir = run_dir("space");
    let free_mib = || {
        let s = nix::sys::statvfs::statvfs(&dir).unwrap();
        s.blocks_available() as u64 * s.fragment_size() as u64 / (1024 * 1024)
    };
    // A minimum 150 MiB below what is free now; then the disk is filled past it.
    let minimum = free_mib().saturating_sub(150);
    assert!(
        minimum > 0,
        "{} MiB free: too little for this test",
        free_mib()
    );
    let config = dir.join("space.toml");
    std::fs::write(&config, format!("[logger]\nmin_free_mib = {minimum}\n")).unwrap();
    let mut procs = Procs::default();
    let logger = procs.start(
        "crane-logger",
        LOGGER,
        &[
            "--config",
            config.to_str().unwrap(),
            "--prefix",
            &p,
            "--dir",
            dir.to_str().unwrap(),
            "--run-id",
            "space",
        ],
    );
    start_rig(&mut procs, &p, None);
    wait_for_records(&dir, "space", 500);
    let filler = dir.join("filler");
    {
        use std::io::Write;
        let mut f = std::fs::File::create(&filler).unwrap();
        let chunk = vec![0x5au8; 4 << 20];
        // Until the free space is 10 MiB under the minimum (not a fixed amount: the
        // disk may be small).
        for _ in 0..75 {
            if free_mib() + 10 < minimum {
                break;
            }
            f.write_all(&chunk).unwrap();
            f.sync_all().unwrap();
        }
    }
    let file = file_of(&dir, "space");
    let closed = || {
        crane_runfile::read(&std::fs::read(&file).unwrap())
            .unwrap()
            .footer
            .is_some()
    };
    let was_closed = until(Duration::from_secs(10), closed);
    let _ = std::fs::remove_file(&filler);
    assert!(was_closed, "no end record after the disk filled");
    let size = std::fs::metadata(&file).unwrap().len();
    std::thread::sleep(Duration::from_millis(500)); // records that are dropped
    let log = procs.terminate(logger);
    assert_eq!(
        std::fs::metadata(&file).unwrap().len(),
        size,
        "written after closing"
    );

    let note = log["end_note"].as_str().unwrap();
    assert!(
        note.starts_with("writing stopped: only")
            && note.ends_with(&format!("MiB free, logger.min_free_mib = {minimum}")),
        "{log}"
    );
    let written = log["records"]["sensor"].as_u64().unwrap();
    let received = log["received"]["sensor"].as_u64().unwrap();
    let dropped = log["dropped_records"]["sensor"].as_u64().unwrap();
    assert!(dropped >= 400, "half a second of ticks at least: {log}");
    assert_eq!(written + dropped, received, "{log}");
    assert!(log["dropped"].as_u64().unwrap() >= dropped, "{log}");

    let rep: Value = serde_json::from_str(&ok(&cranectl(&[
        "report",
        file.to_str().unwrap(),
        "--json",
    ])))
    .unwrap();
    assert_eq!(rep["closed"], true, "{rep}");
    assert_eq!(rep["end_note"], note, "{rep}");
    assert_eq!(
        count(&rep, "sensor"),
        written,
        "the file holds what was written"
    );
    let _ = std::fs::remove_dir_all(dir);
}

/// The I/O process restarted mid-run (killed, and started again with its controller
/// and supervisor, as systemd does): the logger keeps one file, in which the sensor seq
/// starts again; `report` splits it into the two lifetimes and scores each on its own
/// (two moves, to two targets; no "trip at tick 0" from the second lifetime's start-up
/// latch), and `replay` reproduces each from a fresh controller.
#[test]
fn report_scores_each_lifetime_of_a_restarted_io_process_on_its_own() {
    let _one = one_rig_at_a_time();
    let p = prefix("io-restart");
    let dir = run_dir("io-restart");
    let mut procs = Procs::default();
    let logger = procs.start_logger(&p, &dir, "restart");
    let watch = Watch::new(&p);
    let first = start_rig(&mut procs, &p, None);
    ok(&cranectl(&["move", "0.3", "--prefix", &p]));
    let mut sensors = Vec::new();
    assert!(until(Duration::from_secs(20), || {
        sensors.extend(watch.sensors());
        sensors.len() > 4000
    }));
    procs.signal(first.sim, nix::sys::signal::Signal::SIGKILL);
    let _ = procs.child(first.sim).wait();
    for i in [first.supervisor, first.controller] {
        procs.signal(i, nix::sys::signal::Signal::SIGTERM);
        let _ = procs.child(i).wait();
    }
    let _ = watch.sensors(); // the first lifetime's last samples
    start_rig(&mut procs, &p, None);
    ok(&cranectl(&["move", "0.2", "--prefix", &p]));
    // Four seconds of the second lifetime (the watch may lose samples while the rig
    // starts; the newest tick tells).
    assert!(until(Duration::from_secs(20), || {
        watch.sensors().last().is_some_and(|s| s.seq > 4000)
    }));
    let log = procs.terminate(logger);
    assert_eq!(log["restarts"]["sensor"], 1, "{log}");

    let file = file_of(&dir, "restart");
    let rep: Value = serde_json::from_str(&ok(&cranectl(&[
        "report",
        file.to_str().unwrap(),
        "--json",
    ])))
    .unwrap();
    assert_eq!(rep["io_restarts"], 1, "{rep}");
    let lives = rep["lifetimes"].as_array().unwrap();
    assert_eq!(lives.len(), 2, "{rep}");
    assert!(
        rep.get("transport_time_s").is_none(),
        "no single score for two lifetimes"
    );
    for (life, target) in lives.iter().zip([0.3, 0.2]) {
        assert_eq!(life["target_m"], target, "{life}");
        assert!(life["transport_time_s"].as_f64().is_some(), "{life}");
        assert!(life["sensor_records"].as_u64().unwrap() > 3000, "{life}");
    }
    assert_eq!(lives[0]["first_tick"], 0, "{rep}");
    assert!(lives[1]["first_tick"].as_u64().unwrap() < 100, "{rep}");
    assert!(
        lives[1]["offset"].as_u64().unwrap() > lives[0]["offset"].as_u64().unwrap(),
        "{rep}"
    );
    assert_eq!(lives[1]["trips"], serde_json::json!([]), "{rep}");

    let text = ok(&cranectl(&["report", file.to_str().unwrap()]));
    assert!(
        text.contains("the I/O process restarted 1 time in this file")
            && text.contains("lifetime 1 of 2: ticks 0 to")
            && text.contains("lifetime 2 of 2: ticks"),
        "{text}"
    );
    assert!(!text.contains("trip at tick 0:"), "{text}");
    let figs = dir.join("figs");
    ok(&cranectl(&[
        "report",
        file.to_str().unwrap(),
        "--plot",
        figs.to_str().unwrap(),
    ]));
    for n in [1, 2] {
        let png = figs.join(format!("run-restart-lifetime-{n}.png"));
        assert!(png.exists(), "{}", png.display());
    }

    let replay = ok(&cranectl(&["replay", file.to_str().unwrap()]));
    assert!(
        replay.contains("identical to the record, bit for bit (2 lifetimes"),
        "{replay}"
    );
    let _ = std::fs::remove_dir_all(dir);
}
