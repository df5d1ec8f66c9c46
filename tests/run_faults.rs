//! `cranectl run` when something dies or it is told to stop: the real binaries over real
//! iceoryx2, each test on its own prefix (docs/safety.md, "How `cranectl run` stops a
//! rig").
//!
//! What is checked is what the rig does, never how fast: the I/O process's last sensor
//! sample carries the FINAL flag (it stopped through its safe path: a stop request or
//! SIGTERM, never SIGKILL), the fake board's log ends with the DAC at zero and the axis
//! off, every process cranectl started is gone afterwards (`/proc`), the temporary
//! configuration is gone from the temporary directory, and the report names what
//! happened.

mod support;

use crane_ipc::{SensorSample, sensor_flags};
use nix::sys::signal::Signal;
use serde_json::Value;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus};
use std::time::{Duration, Instant};
use support::*;

/// The crane processes `cranectl run` starts, as `/proc/<pid>/comm` shows them (15
/// characters at most).
const CRANE_COMMS: [&str; 5] = [
    "crane-sim",
    "crane-gts400",
    "crane-superviso",
    "crane-controlle",
    "crane-logger",
];

/// Whether `pid` is a running process (a zombie is not: it has exited, and only its
/// reaper's bookkeeping is left).
fn alive(pid: u32) -> bool {
    stat(pid).is_some_and(|(_, state)| state != 'Z')
}

/// The temporary configuration files a `cranectl run` of pid `pid` may have left.
fn temp_configs(pid: u32) -> Vec<PathBuf> {
    let prefix = format!("cranectl-run-{pid}-");
    std::fs::read_dir(std::env::temp_dir())
        .unwrap()
        .filter_map(Result::ok)
        .filter(|e| e.file_name().to_string_lossy().starts_with(&prefix))
        .map(|e| e.path())
        .collect()
}

/// A fresh directory for a test's run files.
fn run_dir(name: &str) -> PathBuf {
    let d = tmp(&format!("run-faults-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A `cranectl run` in the background, with the test's own watch of its rig.
struct Run {
    prefix: String,
    child: Option<Child>,
    pid: u32,
    stdout: Option<std::thread::JoinHandle<String>>,
    stderr: Option<std::thread::JoinHandle<String>>,
    watch: Option<Watch>,
    sensors: Vec<SensorSample>,
    /// The processes cranectl started, as seen while the rig ran.
    started: Vec<(u32, String)>,
}

/// What a finished `cranectl run` left.
struct Ended {
    status: ExitStatus,
    stdout: String,
    stderr: String,
}

impl Ended {
    fn json(&self) -> Value {
        serde_json::from_str(&self.stdout).unwrap_or_else(|e| {
            panic!(
                "cranectl's output is not JSON ({e}):\nstdout:\n{}\nstderr:\n{}",
                self.stdout, self.stderr
            )
        })
    }
}

impl Run {
    /// Start `cranectl run --prefix <prefix> args` (with `env`), and wait until the I/O
    /// process is up before watching the rig (earlier, the watch's subscribers would
    /// count as the logger's, and the logger would start late).
    fn start(name: &str, args: &[&str], env: &[(&str, &str)]) -> Run {
        let prefix = prefix(name);
        let mut child = spawn_piped(
            Command::new(CRANECTL)
                .arg("run")
                .args(["--prefix", &prefix])
                .args(args)
                .envs(env.iter().copied()),
        );
        let read = |mut s: Box<dyn Read + Send>| {
            std::thread::spawn(move || {
                let mut text = String::new();
                let _ = s.read_to_string(&mut text);
                text
            })
        };
        let stdout = read(Box::new(child.stdout.take().unwrap()));
        let stderr = read(Box::new(child.stderr.take().unwrap()));
        let pid = child.id();
        let mut run = Run {
            prefix,
            child: Some(child),
            pid,
            stdout: Some(stdout),
            stderr: Some(stderr),
            watch: None,
            sensors: Vec::new(),
            started: Vec::new(),
        };
        assert!(
            until(Duration::from_secs(30), || children_of(pid)
                .iter()
                .any(|(_, c)| c == "crane-sim" || c == "crane-gts400")),
            "the I/O process did not start"
        );
        run.watch = Some(Watch::new(&run.prefix));
        run
    }

    fn collect(&mut self) {
        if let Some(w) = &self.watch {
            self.sensors.extend(w.sensors());
        }
    }

    /// Collect until the move is under way with every process up (200 ticks of force),
    /// and note the processes cranectl started.
    fn until_moving(&mut self) {
        let end = Instant::now() + Duration::from_secs(30);
        loop {
            self.collect();
            let pushed = self
                .sensors
                .iter()
                .filter(|s| s.applied_force_n.abs() > 0.05)
                .count();
            if pushed >= 200 {
                break;
            }
            assert!(
                self.child.as_mut().unwrap().try_wait().unwrap().is_none(),
                "cranectl ended before the move got under way"
            );
            assert!(Instant::now() < end, "the move never got under way");
            std::thread::sleep(Duration::from_millis(5));
        }
        self.started = children_of(self.pid);
        let comms: Vec<&str> = self.started.iter().map(|(_, c)| c.as_str()).collect();
        for c in comms.iter() {
            assert!(CRANE_COMMS.contains(c), "{comms:?}");
        }
        for needed in ["crane-superviso", "crane-controlle"] {
            assert!(comms.contains(&needed), "{comms:?}");
        }
        assert!(
            comms.contains(&"crane-sim") || comms.contains(&"crane-gts400"),
            "{comms:?}"
        );
    }

    /// The pid of the started process whose comm is `comm`.
    fn pid_of(&self, comm: &str) -> u32 {
        self.started
            .iter()
            .find(|(_, c)| c == comm)
            .unwrap_or_else(|| panic!("no {comm} among {:?}", self.started))
            .0
    }

    fn signal(&self, sig: Signal) {
        nix::sys::signal::kill(nix::unistd::Pid::from_raw(self.pid as i32), sig).unwrap();
    }

    fn last_seq(&self) -> u64 {
        self.sensors.last().map_or(0, |s| s.seq)
    }

    /// Collect until cranectl has ended (up to `timeout`).
    fn wait(&mut self, timeout: Duration) -> Ended {
        let end = Instant::now() + timeout;
        let child = self.child.as_mut().unwrap();
        let status = loop {
            if let Some(s) = child.try_wait().unwrap() {
                break s;
            }
            if let Some(w) = &self.watch {
                self.sensors.extend(w.sensors());
            }
            assert!(
                Instant::now() < end,
                "cranectl did not end within {timeout:?}"
            );
            std::thread::sleep(Duration::from_millis(5));
        };
        self.child = None;
        // Whatever was published before the processes went.
        self.collect();
        Ended {
            status,
            stdout: self.stdout.take().unwrap().join().unwrap(),
            stderr: self.stderr.take().unwrap().join().unwrap(),
        }
    }

    /// The I/O process's last sample has the FINAL flag: it stopped through its safe
    /// path (a stop request or SIGTERM), which publishes a closing sample first.
    fn assert_final(&self, what: &str) {
        let last = self
            .sensors
            .last()
            .unwrap_or_else(|| panic!("{what}: no sensor sample seen"));
        assert_ne!(
            last.flags & sensor_flags::FINAL,
            0,
            "{what}: the last sample (tick {}) is not the closing one",
            last.seq
        );
    }

    /// Every process cranectl started is gone (none left running, armed, at SCHED_FIFO).
    fn assert_none_left(&self, what: &str) {
        let left: Vec<_> = self.started.iter().filter(|(pid, _)| alive(*pid)).collect();
        assert!(left.is_empty(), "{what}: still running: {left:?}");
    }
}

impl Drop for Run {
    /// A failed test leaves nothing: SIGTERM to cranectl (it stops its rig in order),
    /// then to anything it started that is still there.
    fn drop(&mut self) {
        if let Some(c) = &mut self.child {
            let _ = nix::sys::signal::kill(
                nix::unistd::Pid::from_raw(self.pid as i32),
                Signal::SIGTERM,
            );
            let end = Instant::now() + Duration::from_secs(30);
            while Instant::now() < end && matches!(c.try_wait(), Ok(None)) {
                std::thread::sleep(Duration::from_millis(10));
            }
            let _ = c.kill();
            let _ = c.wait();
        }
        for (pid, _) in &self.started {
            if alive(*pid) {
                let _ = nix::sys::signal::kill(
                    nix::unistd::Pid::from_raw(*pid as i32),
                    Signal::SIGTERM,
                );
            }
        }
        for p in temp_configs(self.pid) {
            let _ = std::fs::remove_file(p);
        }
    }
}

/// `how` of the process `name` in the outcome's `children`.
fn ended_how<'a>(out: &'a Value, name: &str) -> &'a Value {
    &out["children"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["process"] == name)
        .unwrap_or_else(|| panic!("{name} not in {}", out["children"]))["how"]
}

fn closed(run_file: &str) -> bool {
    let report: Value = serde_json::from_str(&ok(&cranectl(&["report", run_file, "--json"])))
        .expect("cranectl report --json");
    report["closed"].as_bool().unwrap()
}

/// A logger SIGKILLed mid-move: a warning naming it, and nothing else changes. The move
/// runs to its end, the simulator stops on the stop request with its closing sample
/// (nobody SIGKILLs it), every other process reports, the run file is named and read
/// to its last whole record, and nothing is left behind.
#[test]
fn a_killed_logger_is_a_warning_and_the_run_ends_in_order() {
    let _one = one_rig_at_a_time();
    let dir = run_dir("logger");
    let mut run = Run::start(
        "logger-kill",
        &[
            "--duration",
            "4",
            "--json",
            "--log-dir",
            dir.to_str().unwrap(),
        ],
        &[],
    );
    run.until_moving();
    let logger = run.pid_of("crane-logger");
    nix::sys::signal::kill(nix::unistd::Pid::from_raw(logger as i32), Signal::SIGKILL).unwrap();
    let killed_at = run.last_seq();
    let killed = Instant::now();
    let ended = run.wait(Duration::from_secs(60));
    let after_ms = killed.elapsed().as_millis();
    let out = ended.json();
    println!(
        "run-fault: logger SIGKILLed at tick {killed_at}; cranectl ended {after_ms} ms later, \
         last tick {}, exit {:?}",
        run.last_seq(),
        ended.status.code()
    );

    assert_eq!(ended.status.code(), Some(1), "{}", ended.stderr);
    run.assert_final("killed logger");
    assert_eq!(out["samples"], 4000, "the move ran to its end: {out}");
    assert_eq!(out["final_sample"], true, "{out}");
    assert_eq!(out["interrupted"], false, "{out}");
    let problems = out["problems"].to_string();
    assert!(
        problems.contains("crane-logger died during the run") && problems.contains("SIGKILL"),
        "{problems}"
    );
    assert!(
        ended.stderr.contains("crane-logger died during the run"),
        "{}",
        ended.stderr
    );
    assert_eq!(*ended_how(&out, "crane-logger"), "died", "{out}");
    for p in ["crane-sim", "crane-supervisor", "crane-controller"] {
        assert_eq!(*ended_how(&out, p), "stopped", "{p}: {out}");
        assert!(
            out["processes"]
                .as_array()
                .unwrap()
                .iter()
                .any(|r| r["process"] == p),
            "{p} reported: {out}"
        );
    }
    let run_file = out["run_file"].as_str().expect("the run file is named");
    assert!(Path::new(run_file).starts_with(&dir), "{run_file}");
    assert!(!closed(run_file), "the killed logger did not close it");
    run.assert_none_left("killed logger");
    assert_eq!(temp_configs(run.pid), Vec::<PathBuf>::new());
    let _ = std::fs::remove_dir_all(dir);
}

/// The same on the fake GTS-400 board, where it matters most: after the logger is
/// SIGKILLed, crane-gts400 still stops through its safe path: its last DAC value is 0,
/// the axis is off, the board closed.
#[test]
fn a_killed_logger_leaves_the_board_with_the_dac_at_zero_and_the_axis_off() {
    let _one = one_rig_at_a_time();
    let lib = fake_library();
    let dir = run_dir("board");
    let config = dir.join("board.toml");
    std::fs::write(
        &config,
        format!(
            "[runtime]\nio_process = \"crane-gts400\"\n[gts400]\nlibrary = \"{}\"\n",
            lib.display()
        ),
    )
    .unwrap();
    let log = dir.join("fake-board.log");
    let control = dir.join("fake-board.control");
    let mut run = Run::start(
        "logger-kill-board",
        &[
            "--config",
            config.to_str().unwrap(),
            "--arm",
            "--duration",
            "4",
            "--json",
            "--log-dir",
            dir.to_str().unwrap(),
        ],
        &[
            ("GTS_FAKE_LOG", log.to_str().unwrap()),
            ("GTS_FAKE_CONTROL", control.to_str().unwrap()),
        ],
    );
    run.until_moving();
    let logger = run.pid_of("crane-logger");
    nix::sys::signal::kill(nix::unistd::Pid::from_raw(logger as i32), Signal::SIGKILL).unwrap();
    let killed_at = run.last_seq();
    let ended = run.wait(Duration::from_secs(60));
    let out = ended.json();
    println!(
        "run-fault: logger SIGKILLed at tick {killed_at} on the fake board: last tick {}, {} \
         ticks scored",
        run.last_seq(),
        out["samples"]
    );
    assert_eq!(ended.status.code(), Some(1), "{}", ended.stderr);
    run.assert_final("killed logger, board");
    assert_eq!(*ended_how(&out, "crane-gts400"), "stopped", "{out}");
    assert!(
        out["problems"]
            .to_string()
            .contains("crane-logger died during the run"),
        "{out}"
    );
    let lines: Vec<String> = std::fs::read_to_string(&log)
        .unwrap()
        .lines()
        .map(str::to_string)
        .collect();
    let tail: Vec<&str> = lines.iter().rev().take(6).map(String::as_str).collect();
    let last_dac = lines
        .iter()
        .rev()
        .find(|l| l.starts_with("GT_SetDac"))
        .unwrap();
    assert_eq!(last_dac, "GT_SetDac 1 0", "{tail:?}");
    let off = lines.iter().rposition(|l| l == "GT_AxisOff 1").unwrap();
    let on = lines.iter().rposition(|l| l == "GT_AxisOn 1").unwrap();
    assert!(off > on, "the axis is left off: {tail:?}");
    assert_eq!(lines.last().unwrap(), "GT_Close", "{tail:?}");
    run.assert_none_left("killed logger, board");
    let _ = std::fs::remove_dir_all(dir);
}

/// A controller SIGKILLed mid-move is a fault the rig handles by itself (the I/O process
/// holds zero force without fresh commands); the move runs to its end, and the report
/// names the dead controller.
#[test]
fn a_killed_controller_is_reported_and_the_move_runs_to_its_end() {
    let _one = one_rig_at_a_time();
    let mut run = Run::start(
        "controller-kill",
        &["--duration", "4", "--json", "--no-log"],
        &[],
    );
    run.until_moving();
    let controller = run.pid_of("crane-controlle");
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(controller as i32),
        Signal::SIGKILL,
    )
    .unwrap();
    let killed_at = run.last_seq();
    let ended = run.wait(Duration::from_secs(60));
    let out = ended.json();
    println!(
        "run-fault: controller SIGKILLed at tick {killed_at}: {} ticks scored, {} without a \
         command, {} in the safe state, last tick {}",
        out["samples"],
        out["monitor"]["ticks_without_command"],
        out["monitor"]["safe_state_ticks"],
        run.last_seq()
    );
    assert_eq!(ended.status.code(), Some(1), "{}", ended.stderr);
    run.assert_final("killed controller");
    assert_eq!(out["samples"], 4000, "the move ran to its end: {out}");
    assert!(
        out["monitor"]["ticks_without_command"].as_u64().unwrap() > 0,
        "{out}"
    );
    assert!(
        out["problems"]
            .to_string()
            .contains("crane-controller died during the run"),
        "{out}"
    );
    assert_eq!(*ended_how(&out, "crane-controller"), "died", "{out}");
    assert_eq!(*ended_how(&out, "crane-sim"), "stopped", "{out}");
    run.assert_none_left("killed controller");
}

/// SIGTERM and SIGHUP to `cranectl run` stop the rig in order: the simulator's closing
/// sample, every process stopped on its request, the run file closed, the summary of
/// the ticks so far printed, no process and no temporary configuration left behind.
#[test]
fn sigterm_or_sighup_to_cranectl_stops_the_rig_in_order_and_leaves_nothing() {
    let _one = one_rig_at_a_time();
    for sig in [Signal::SIGTERM, Signal::SIGHUP] {
        let what = format!("{sig:?}");
        let dir = run_dir(&what);
        let mut run = Run::start(
            &format!("signal-{what}"),
            &[
                "--duration",
                "10",
                "--json",
                "--log-dir",
                dir.to_str().unwrap(),
            ],
            &[],
        );
        run.until_moving();
        let at = run.last_seq();
        let sent = Instant::now();
        run.signal(sig);
        let ended = run.wait(Duration::from_secs(60));
        let after_ms = sent.elapsed().as_millis();
        println!(
            "run-fault: {what} to cranectl at tick {at}: ended {after_ms} ms later, last tick {}",
            run.last_seq()
        );
        let out = ended.json();
        assert_eq!(ended.status.code(), Some(1), "{what}: {}", ended.stderr);
        assert!(
            ended.stderr.contains("interrupted by a signal"),
            "{what}: {}",
            ended.stderr
        );
        assert_eq!(out["interrupted"], true, "{what}: {out}");
        assert_eq!(out["final_sample"], true, "{what}: {out}");
        let samples = out["samples"].as_u64().unwrap();
        assert!(samples > 0 && samples < 10_000, "{what}: {samples}");
        run.assert_final(&what);
        for c in out["children"].as_array().unwrap() {
            assert_eq!(c["how"], "stopped", "{what}: {c}");
        }
        run.assert_none_left(&what);
        assert_eq!(temp_configs(run.pid), Vec::<PathBuf>::new(), "{what}");
        let run_file = out["logger"]["path"].as_str().expect("the logger reported");
        assert!(closed(run_file), "{what}: the logger closed its file");
        let _ = std::fs::remove_dir_all(dir);
    }
}

/// Ctrl-C (SIGINT) prints the summary so far, the timing and the run file, as a whole
/// run does, then says it was interrupted.
#[test]
fn sigint_prints_the_summary_so_far_and_the_run_file() {
    let _one = one_rig_at_a_time();
    let dir = run_dir("sigint");
    let mut run = Run::start(
        "sigint",
        &["--duration", "10", "--log-dir", dir.to_str().unwrap()],
        &[],
    );
    run.until_moving();
    let at = run.last_seq();
    let sent = Instant::now();
    run.signal(Signal::SIGINT);
    let ended = run.wait(Duration::from_secs(60));
    println!(
        "run-fault: SIGINT to cranectl at tick {at}: ended {} ms later, last tick {}",
        sent.elapsed().as_millis(),
        run.last_seq()
    );
    assert_eq!(ended.status.code(), Some(1), "{}", ended.stderr);
    for line in ["transport time", "timing (realtime mode", "run file: "] {
        assert!(ended.stdout.contains(line), "{line}:\n{}", ended.stdout);
    }
    let file = ended
        .stdout
        .lines()
        .find_map(|l| l.strip_prefix("run file: "))
        .and_then(|l| l.split(' ').next())
        .unwrap();
    assert!(Path::new(file).starts_with(&dir), "{file}");
    assert!(closed(file));
    assert!(
        ended
            .stderr
            .contains("error: interrupted by a signal after"),
        "{}",
        ended.stderr
    );
    run.assert_final("SIGINT");
    run.assert_none_left("SIGINT");
    let _ = std::fs::remove_dir_all(dir);
}

/// cranectl SIGKILLed (no chance to stop anything): its children get SIGTERM from the
/// kernel (the parent-death signal) and stop through the same safe path; the logger
/// closes its file; the temporary configuration was removed once the rig was up.
#[test]
fn a_killed_cranectl_takes_its_children_down_through_their_safe_path() {
    let _one = one_rig_at_a_time();
    let dir = run_dir("sigkill");
    let mut run = Run::start(
        "cranectl-kill",
        &["--duration", "10", "--log-dir", dir.to_str().unwrap()],
        &[],
    );
    run.until_moving();
    assert_eq!(temp_configs(run.pid), Vec::<PathBuf>::new());
    let at = run.last_seq();
    let sent = Instant::now();
    run.signal(Signal::SIGKILL);
    let _ = run.wait(Duration::from_secs(10));
    let started = run.started.clone();
    assert!(
        until(Duration::from_secs(20), || {
            run.collect();
            started.iter().all(|(pid, _)| !alive(*pid))
        }),
        "still running after cranectl died: {:?}",
        started
            .iter()
            .filter(|(p, _)| alive(*p))
            .collect::<Vec<_>>()
    );
    let gone_ms = sent.elapsed().as_millis();
    run.collect();
    println!(
        "run-fault: SIGKILL to cranectl at tick {at}: its {} children gone {gone_ms} ms later, \
         last tick {}",
        started.len(),
        run.last_seq()
    );
    run.assert_final("cranectl SIGKILLed");
    let files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(Result::ok)
        .map(|e| e.path())
        .collect();
    assert_eq!(files.len(), 1, "{files:?}");
    assert!(closed(files[0].to_str().unwrap()));
    let _ = std::fs::remove_dir_all(dir);
}
