//! `cranectl run` and `cranectl bench`: the simulated rig as separate processes.
//!
//! cranectl starts `crane-sim`, `crane-supervisor` and `crane-controller` as child
//! processes on one service prefix, with the effective configuration written to a
//! temporary file they all read. The supervisor starts tripped; in simulation `run`
//! arms it with a reset (unless `--no-arm`), as an operator would with
//! `cranectl reset`: real time, once it has judged the crane at rest, before the
//! set-point is sent; lockstep, by a reset it decides on the first sample, so tick 0 is
//! already armed (docs/safety.md, "Arming"). It watches the channels like any other subscriber (it is not in the
//! loop), sends the target as a set-point, and scores the move from the samples:
//! tick `k` is the true state in `sensor[k]` (the simulator fills it in) and the
//! force applied over it, which `sensor[k + 1]` reports. That is the record
//! `cranectl sim` scores in-process, so the two compare sample for sample.
//!
//! - real time: the move starts with the first command that follows the set-point, and
//!   runs `--duration` seconds of ticks from there; then cranectl asks the processes to
//!   stop.
//! - lockstep: the simulator runs exactly `--duration` seconds of ticks after a `start`
//!   request that cranectl sends once the set-point is in the controller's buffer.

use crate::Failure;
use crate::cli::{ModeArg, RigArgs};
use crate::moves;
use crate::report::{self, RunSummary, Scored};
use crate::safety::{self, request};
use crate::trajectory::Trajectory;
use crane_config::Config;
use crane_control::{Command as LimitedCommand, Diagnostics};
use crane_ipc::{
    CommandSample, Rig, SensorSample, SetpointSample, command_flags, drain, process_kind,
    request_kind, send, sensor_flags,
};
use crane_metrics::{Metrics, MetricsAccumulator};
use crane_node::{LoggerReport, ProcessReport};
use crane_plant::State;
use crane_sensing::Measurement;
use crane_simulator::TickRecord;
use crane_tick::{DisplayNs, Percentiles, monotonic_ns};
use serde::Serialize;
use std::collections::VecDeque;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// How long the processes get to come up and connect.
const STARTUP_TIMEOUT: Duration = Duration::from_secs(20);
/// How long the processes get to stop after a stop request, before SIGTERM/SIGKILL.
const STOP_TIMEOUT: Duration = Duration::from_secs(5);

/// Everything a run produced.
#[derive(Debug, Serialize)]
pub struct RigOutcome {
    /// `realtime` or `lockstep`.
    pub mode: &'static str,
    /// The service prefix it ran on.
    pub prefix: String,
    #[serde(flatten)]
    pub summary: RunSummary,
    /// The monitor's view of the channels.
    pub monitor: MonitorCounts,
    /// What each process reported when it stopped.
    pub processes: Vec<ProcessReport>,
    /// What the logger wrote (absent with `--no-log`).
    pub logger: Option<LoggerReport>,
}

/// What cranectl itself saw on the channels.
#[derive(Debug, Default, Clone, Serialize)]
pub struct MonitorCounts {
    /// Sensor samples received.
    pub sensor_samples: u64,
    /// Command samples received.
    pub command_samples: u64,
    /// Sensor samples cranectl did not receive (gaps in `seq`): the metrics are then
    /// incomplete, and the run says so.
    pub sensor_gaps: u64,
    /// Ticks of the move with no command for their tick (zero force was applied).
    pub ticks_without_command: u64,
    /// Ticks of the move the output was held in its safe state (supervisor tripped or
    /// silent, or a hardware stop input).
    pub safe_state_ticks: u64,
    /// The supervisor's trips during the run, from its last verdict.
    pub supervisor_trips: u64,
    /// Its last trip, in words (none: never tripped after arming).
    pub last_trip: Option<String>,
    /// Ticks outside the eq. (15) envelope, with `supervisor.eq15 = "warn"`.
    pub eq15_warnings: u32,
}

pub fn run(config: &Config, args: &RigArgs) -> Result<(), Failure> {
    let outcome = execute(config, args, args.mode)?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&outcome).map_err(|e| Failure::Runtime(e.to_string()))?
        );
        return Ok(());
    }
    let config = effective(config, args)?;
    print!("{}", report::table(&outcome.summary, &config));
    println!();
    print!("{}", timing_table(&outcome));
    if let Some(l) = &outcome.logger {
        println!();
        print!("{}", logger_lines(l));
    }
    Ok(())
}

/// What the logger wrote, for the text output of `run`.
fn logger_lines(l: &LoggerReport) -> String {
    let records: Vec<String> = l.records.iter().map(|(c, n)| format!("{c} {n}")).collect();
    let mut out = format!(
        "run file: {} ({} bytes; records: {})\n",
        l.path,
        l.bytes,
        records.join(", ")
    );
    if l.wall_s > 0.0 {
        let total: u64 = l.records.values().sum();
        out.push_str(&format!(
            "  logger: {:.2} % of one CPU ({:.3} s CPU in {:.1} s), {:.0} records/s\n",
            100.0 * l.cpu_s / l.wall_s,
            l.cpu_s,
            l.wall_s,
            total as f64 / l.wall_s
        ));
    }
    let gaps: u64 = l.gaps.values().sum();
    if gaps > 0 {
        let per: Vec<String> = l
            .gaps
            .iter()
            .filter(|(_, n)| **n > 0)
            .map(|(c, n)| format!("{c} {n}"))
            .collect();
        out.push_str(&format!(
            "  gaps: {} (the file records each range)\n",
            per.join(", ")
        ));
    }
    if let Some(e) = &l.write_error {
        out.push_str(&format!(
            "  warning: the logger stopped writing: {e}; {} records dropped\n",
            l.dropped
        ));
    }
    out
}

pub fn bench(config: &Config, args: &RigArgs) -> Result<(), Failure> {
    if args.mode == ModeArg::Lockstep {
        return Err(Failure::Input(
            "--mode lockstep: bench measures the real-time tick; leave --mode out".into(),
        ));
    }
    let outcome = execute(config, args, ModeArg::Realtime)?;
    let bench = BenchResult::from(&outcome);
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&bench).map_err(|e| Failure::Runtime(e.to_string()))?
        );
    } else {
        print!("{}", bench_table(&bench, &outcome));
        if let Some(l) = &outcome.logger {
            print!("{}", logger_lines(l));
        }
    }
    Ok(())
}

/// The configuration with the command-line layers and the prefix applied.
fn effective(config: &Config, args: &RigArgs) -> Result<Config, Failure> {
    let mut layers = moves::overrides(args.controller, args.run.target, None);
    if let Some(prefix) = &args.prefix {
        let mut runtime = toml::Table::new();
        runtime.insert("service_prefix".into(), prefix.clone().into());
        let mut t = toml::Table::new();
        t.insert("runtime".into(), toml::Value::Table(runtime));
        layers.push(("--prefix", t));
    }
    moves::apply_layers(config, layers)
}

/// Start the processes, make the move, stop them, and score it.
pub fn execute(config: &Config, args: &RigArgs, mode: ModeArg) -> Result<RigOutcome, Failure> {
    moves::check_duration(args.run.duration)?;
    let config = effective(config, args)?;
    let board = config.runtime.io_process == "crane-gts400";
    if board && mode == ModeArg::Lockstep {
        return Err(Failure::Input(
            "--mode lockstep needs the simulator: runtime.io_process = \"crane-gts400\" runs on \
             the wall clock only"
                .into(),
        ));
    }
    let ticks = moves::ticks(&config, args.run.duration);
    let prefix = config.runtime.service_prefix.clone();
    let bin_dir = bin_dir(args.bin_dir.as_deref())?;
    let mut trajectory = Trajectory::create(args.csv.as_deref())?;

    let rig = Rig::open(&prefix, "cranectl-run")
        .map_err(|e| Failure::Runtime(e.to_string()))?
        .0;
    let ipc = |e: crane_ipc::IpcError| Failure::Runtime(e.to_string());
    let sensor = rig.sensor().map_err(ipc)?;
    if sensor.publishers() > 0 {
        return Err(Failure::Runtime(format!(
            "a rig is already running on prefix {prefix:?} ({}); stop it, or pass --prefix",
            describe(&rig.alive_processes())
        )));
    }
    let sensor_sub = sensor
        .subscriber(crane_ipc::channels::TICK_BUFFER)
        .map_err(ipc)?;
    let command = rig.command().map_err(ipc)?;
    let command_sub = command
        .subscriber(crane_ipc::channels::TICK_BUFFER)
        .map_err(ipc)?;
    let setpoint = rig.setpoint().map_err(ipc)?;
    let setpoint_pub = setpoint.publisher(&rig).map_err(ipc)?;
    let requests = rig.request().map_err(ipc)?;
    let request_pub = requests.publisher(&rig).map_err(ipc)?;
    let verdict = rig.supervisor().map_err(ipc)?;
    let verdict_sub = verdict
        .subscriber(crane_ipc::channels::TICK_BUFFER)
        .map_err(ipc)?;

    let config_file = TempConfig::write(&config, &prefix)?;
    let mut children = Children::default();
    if !args.no_log {
        // First, so that it records from tick 0: its subscribers are in place before
        // anything publishes.
        let mut log_args = vec!["--config".to_string(), config_file.path_str()];
        if let Some(dir) = &args.log_dir {
            log_args.extend(["--dir".to_string(), dir.display().to_string()]);
        }
        children.spawn(&bin_dir, "crane-logger", &log_args)?;
        let started = Instant::now();
        while sensor.subscribers() < 2 || verdict.subscribers() < 2 || command.subscribers() < 2 {
            children.check_alive()?;
            if started.elapsed() > STARTUP_TIMEOUT {
                return Err(Failure::Runtime(format!(
                    "the logger did not come up within {} s{}",
                    STARTUP_TIMEOUT.as_secs(),
                    children.stderr_tail()
                )));
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }
    let sim_mode = match mode {
        ModeArg::Realtime => "realtime",
        ModeArg::Lockstep => "lockstep",
    };
    let mut sim_args = vec!["--config".to_string(), config_file.path_str()];
    if board {
        require(&bin_dir, "crane-gts400")?;
        children.spawn(&bin_dir, "crane-gts400", &sim_args)?;
    } else {
        sim_args.extend(["--mode".to_string(), sim_mode.to_string()]);
        if mode == ModeArg::Lockstep {
            sim_args.extend(["--ticks".to_string(), ticks.to_string()]);
        }
        require(&bin_dir, "crane-sim")?;
        children.spawn(&bin_dir, "crane-sim", &sim_args)?;
    }
    children.spawn(
        &bin_dir,
        "crane-supervisor",
        &["--config".to_string(), config_file.path_str()],
    )?;
    children.spawn(
        &bin_dir,
        "crane-controller",
        &["--config".to_string(), config_file.path_str()],
    )?;

    // Up and connected: the simulator publishes, the supervisor judges, the controller
    // answers and listens for set-points, and all three listen for requests.
    let started = Instant::now();
    while !(sensor.publishers() == 1
        && command.publishers() == 1
        && verdict.publishers() == 1
        && setpoint.subscribers() >= 1
        && requests.subscribers() >= if args.no_log { 3 } else { 4 })
    {
        children.check_alive()?;
        if started.elapsed() > STARTUP_TIMEOUT {
            return Err(Failure::Runtime(format!(
                "the rig did not come up within {} s{}",
                STARTUP_TIMEOUT.as_secs(),
                children.stderr_tail()
            )));
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    // In simulation `run` arms the supervisor itself; on the board only with --arm,
    // otherwise it waits for an operator's `cranectl reset` (docs/safety.md, "Arming").
    let arm = !args.no_arm && (!board || args.arm);
    if arm && mode == ModeArg::Realtime {
        arm_when_at_rest(&request_pub, &verdict_sub, &mut children)?;
    } else if board && !args.no_arm {
        eprintln!(
            "waiting for the supervisor to be armed: `cranectl reset --prefix {prefix}` once \
             the crane is at rest (cranectl run does not arm the board by itself)"
        );
        wait_until_armed(&verdict_sub, &mut children)?;
    }
    let target_m = config.control.target_m;
    send(
        "setpoint",
        &setpoint_pub,
        SetpointSample {
            seq: 0,
            stamp_ns: monotonic_ns(),
            target_m,
        },
    )
    .map_err(|e| Failure::Runtime(e.to_string()))?;
    if mode == ModeArg::Lockstep {
        if arm {
            // Decided by the supervisor on sample 0, before its first verdict.
            request(&request_pub, request_kind::RESET, process_kind::SUPERVISOR)?;
        }
        request(&request_pub, request_kind::START, process_kind::SIMULATOR)?;
    }

    // Watch until the move is over.
    // On the board there is no truth: the sensors' readings are scored.
    let scored = if config.runtime.io_process == "crane-gts400" {
        Scored::MeasuredState
    } else {
        Scored::TrueState
    };
    let mut score = Score::new(&config, ticks, scored);
    let mut stop_sent = false;
    let mut last_progress = Instant::now();
    let mut sensors = Vec::with_capacity(crane_ipc::channels::TICK_BUFFER);
    loop {
        // A controller restarted mid-run gets the set-point from this publisher's history.
        let _ = iceoryx2::port::update_connections::UpdateConnections::update_connections(
            &setpoint_pub,
        );
        // cranectl only watches: it polls rather than listening to `sensor-ready`, so
        // the I/O process does not pay a wake-up of this process in every tick. Its
        // buffer holds 2 s of samples.
        std::thread::sleep(Duration::from_millis(1));
        // Sensors first, then commands: command[k] is published before sensor[k + 1],
        // so every command of the ticks just received is in by now.
        sensors.clear();
        drain("sensor", &sensor_sub, |s| sensors.push(s))
            .map_err(|e| Failure::Runtime(e.to_string()))?;
        drain("command", &command_sub, |c| score.command(c))
            .map_err(|e| Failure::Runtime(e.to_string()))?;
        for s in sensors.drain(..) {
            score.sensor(s, &mut trajectory);
            last_progress = Instant::now();
        }
        if score.finished() {
            break;
        }
        if mode == ModeArg::Lockstep && score.counts.sensor_samples == 0 {
            // The simulator may have opened its request channel after the first start
            // was sent; a repeated start is harmless.
            request(&request_pub, request_kind::START, process_kind::SIMULATOR)?;
        }
        drain("supervisor", &verdict_sub, |v| score.last_verdict = Some(v))
            .map_err(|e| Failure::Runtime(e.to_string()))?;
        if score.move_done() && !stop_sent {
            // Real time: the move has run its duration; the next tick is the last.
            let io = if board {
                process_kind::GTS400
            } else {
                process_kind::SIMULATOR
            };
            request(&request_pub, request_kind::STOP, io)?;
            stop_sent = true;
        }
        if let Some(failure) = children.exited_early() {
            return Err(failure);
        }
        if last_progress.elapsed() > Duration::from_secs(30) {
            return Err(Failure::Runtime(format!(
                "no sensor sample for 30 s{}",
                children.stderr_tail()
            )));
        }
    }
    // The supervisor judges the closing sample too: let its verdict be published
    // before the others (the logger among them) are told to stop, so the run file has
    // it. Bounded: a supervisor that has died is reported below, not waited for.
    let closing = score.last_seq;
    let until = Instant::now() + Duration::from_millis(500);
    while score.last_verdict.map(|v| v.seq) < closing && Instant::now() < until {
        drain("supervisor", &verdict_sub, |v| score.last_verdict = Some(v))
            .map_err(|e| Failure::Runtime(e.to_string()))?;
        std::thread::sleep(Duration::from_millis(1));
    }
    request(&request_pub, request_kind::STOP, 0)?;
    let (processes, logger) = children.stop_all()?;
    drain("supervisor", &verdict_sub, |v| score.last_verdict = Some(v))
        .map_err(|e| Failure::Runtime(e.to_string()))?;
    let mut counts = score.counts.clone();
    if let Some(v) = score.last_verdict {
        counts.supervisor_trips = v.trips;
        counts.eq15_warnings = v.warnings;
        counts.last_trip = (v.trip_seq != crane_ipc::NO_TICK).then(|| {
            format!(
                "tick {}: {}",
                v.trip_seq,
                safety::reason_text(v.last_reason, v.last_value, v.last_limit)
            )
        });
    }
    let start_m = score.start_m().unwrap_or(config.plant.initial.x_m);
    let metrics = score.metrics();
    let written = trajectory.finish()?;
    if let Some((path, rows)) = written
        && !args.json
    {
        println!("trajectory: {} ({rows} rows)", path.display());
    }
    Ok(RigOutcome {
        mode: sim_mode,
        prefix,
        summary: RunSummary::new(&config, start_m, target_m, metrics, scored),
        monitor: counts,
        processes,
        logger,
    })
}

/// The board without --arm: wait (up to ten minutes) for an operator's reset.
fn wait_until_armed(
    verdict_sub: &crane_ipc::Sub<crane_ipc::SupervisorSample>,
    children: &mut Children,
) -> Result<(), Failure> {
    let started = Instant::now();
    while started.elapsed() < Duration::from_secs(600) {
        children.check_alive()?;
        if safety::latest(verdict_sub, Duration::from_millis(100))?
            .is_some_and(|v| v.state == crane_ipc::supervisor_state::ARMED)
        {
            return Ok(());
        }
    }
    Err(Failure::Runtime(
        "the supervisor was not armed within 10 minutes".into(),
    ))
}

/// Real time: wait for the supervisor's first verdict, then reset it; a refusal (the
/// simulated crane is not at rest: a `[plant.initial]` swing, say) is retried until
/// the start-up timeout, then reported.
fn arm_when_at_rest(
    request_pub: &crane_ipc::Pub<crane_ipc::RequestSample>,
    verdict_sub: &crane_ipc::Sub<crane_ipc::SupervisorSample>,
    children: &mut Children,
) -> Result<(), Failure> {
    let started = Instant::now();
    loop {
        children.check_alive()?;
        let Some(baseline) = safety::latest(verdict_sub, Duration::from_millis(100))? else {
            if started.elapsed() > STARTUP_TIMEOUT {
                return Err(Failure::Runtime(format!(
                    "no supervisor verdict within {} s{}",
                    STARTUP_TIMEOUT.as_secs(),
                    children.stderr_tail()
                )));
            }
            continue;
        };
        match safety::reset_supervisor(request_pub, verdict_sub, &baseline)? {
            safety::ResetOutcome::Armed(_) => return Ok(()),
            safety::ResetOutcome::Refused(v) if started.elapsed() > STARTUP_TIMEOUT => {
                return Err(Failure::Runtime(format!(
                    "the supervisor refused to arm: {}",
                    safety::reason_text(v.refusal, v.refusal_value, v.refusal_limit)
                )));
            }
            safety::ResetOutcome::Refused(_) => std::thread::sleep(Duration::from_millis(50)),
        }
    }
}

fn describe(alive: &[(String, i32)]) -> String {
    if alive.is_empty() {
        return "process unknown".into();
    }
    alive
        .iter()
        .map(|(n, pid)| format!("{n} pid {pid}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Where crane-sim and crane-controller are: `--bin-dir`, else next to this cranectl.
fn bin_dir(arg: Option<&Path>) -> Result<PathBuf, Failure> {
    let dir = match arg {
        Some(d) => d.to_path_buf(),
        None => std::env::current_exe()
            .ok()
            .and_then(|p| p.parent().map(Path::to_path_buf))
            .ok_or_else(|| Failure::Runtime("cannot find the directory of cranectl".into()))?,
    };
    for bin in ["crane-supervisor", "crane-controller", "crane-logger"] {
        if !dir.join(bin).is_file() {
            return Err(Failure::Input(format!(
                "--bin-dir {}: no {bin} there (build it with `cargo build --release`)",
                dir.display()
            )));
        }
    }
    Ok(dir)
}

fn require(dir: &Path, bin: &str) -> Result<(), Failure> {
    if dir.join(bin).is_file() {
        Ok(())
    } else {
        Err(Failure::Input(format!(
            "--bin-dir {}: no {bin} there (build it with `cargo build --release`)",
            dir.display()
        )))
    }
}

/// The effective configuration in a file the child processes read; removed on drop.
struct TempConfig(PathBuf);

impl TempConfig {
    fn write(config: &Config, prefix: &str) -> Result<Self, Failure> {
        let safe: String = prefix
            .chars()
            .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
            .collect();
        let path =
            std::env::temp_dir().join(format!("cranectl-run-{}-{safe}.toml", std::process::id()));
        let text = format!(
            "# effective configuration of `cranectl run`, from {}\n{}",
            config.source_name,
            config.to_toml()
        );
        std::fs::write(&path, text)
            .map_err(|e| Failure::Runtime(format!("{}: cannot write: {e}", path.display())))?;
        Ok(TempConfig(path))
    }

    fn path_str(&self) -> String {
        self.0.display().to_string()
    }
}

impl Drop for TempConfig {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

/// One child process, its stdout (the report line) and stderr (its log) collected by
/// reader threads.
struct ChildProc {
    name: &'static str,
    child: Child,
    stdout: mpsc::Receiver<String>,
    stderr: mpsc::Receiver<String>,
    stdout_lines: Vec<String>,
    stderr_lines: Vec<String>,
}

impl ChildProc {
    fn collect(&mut self) {
        self.stdout_lines.extend(self.stdout.try_iter());
        self.stderr_lines.extend(self.stderr.try_iter());
    }
}

/// The child processes; killed on drop if still running, so a failed run leaves
/// nothing behind.
#[derive(Default)]
struct Children(Vec<ChildProc>);

fn reader(stream: impl std::io::Read + Send + 'static) -> mpsc::Receiver<String> {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stream).lines().map_while(Result::ok) {
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    rx
}

impl Children {
    fn spawn(&mut self, dir: &Path, name: &'static str, args: &[String]) -> Result<(), Failure> {
        let mut child = Command::new(dir.join(name))
            .args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| Failure::Runtime(format!("cannot start {name}: {e}")))?;
        let (Some(out), Some(err)) = (child.stdout.take(), child.stderr.take()) else {
            let _ = child.kill();
            return Err(Failure::Runtime(format!("{name}: no pipe to its output")));
        };
        let stdout = reader(out);
        let stderr = reader(err);
        self.0.push(ChildProc {
            name,
            child,
            stdout,
            stderr,
            stdout_lines: Vec::new(),
            stderr_lines: Vec::new(),
        });
        Ok(())
    }

    fn stderr_tail(&mut self) -> String {
        let mut out = String::new();
        for c in &mut self.0 {
            c.collect();
            for line in c.stderr_lines.iter().rev().take(8).rev() {
                out.push_str(&format!("\n  {}: {line}", c.name));
            }
        }
        out
    }

    fn check_alive(&mut self) -> Result<(), Failure> {
        match self.exited_early() {
            Some(f) => Err(f),
            None => Ok(()),
        }
    }

    /// A child that exited while the run still needs it.
    fn exited_early(&mut self) -> Option<Failure> {
        let mut dead = None;
        for c in &mut self.0 {
            if let Ok(Some(status)) = c.child.try_wait() {
                dead = Some((c.name, status));
                break;
            }
        }
        let (name, status) = dead?;
        Some(Failure::Runtime(format!(
            "{name} stopped during the run ({status}){}",
            self.stderr_tail()
        )))
    }

    /// Wait for every child to exit (they were asked to stop), then SIGTERM, then
    /// SIGKILL; their report lines.
    fn stop_all(&mut self) -> Result<(Vec<ProcessReport>, Option<LoggerReport>), Failure> {
        let deadline = Instant::now() + STOP_TIMEOUT;
        let mut reports = Vec::new();
        let mut logger = None;
        let mut problems = Vec::new();
        for c in &mut self.0 {
            let status = loop {
                match c.child.try_wait() {
                    Ok(Some(s)) => break Some(s),
                    Ok(None) if Instant::now() < deadline => {
                        std::thread::sleep(Duration::from_millis(5))
                    }
                    _ => break None,
                }
            };
            let status = match status {
                Some(s) => s,
                None => {
                    let _ = nix::sys::signal::kill(
                        nix::unistd::Pid::from_raw(c.child.id() as i32),
                        nix::sys::signal::Signal::SIGTERM,
                    );
                    std::thread::sleep(Duration::from_millis(500));
                    let _ = c.child.kill();
                    c.child
                        .wait()
                        .map_err(|e| Failure::Runtime(format!("{}: {e}", c.name)))?
                }
            };
            // The reader threads end with the pipes; give them a moment.
            let until = Instant::now() + Duration::from_secs(2);
            loop {
                c.collect();
                let done = c.stdout_lines.iter().any(|l| {
                    serde_json::from_str::<ProcessReport>(l).is_ok()
                        || serde_json::from_str::<LoggerReport>(l).is_ok()
                });
                if done || Instant::now() > until {
                    break;
                }
                std::thread::sleep(Duration::from_millis(5));
            }
            if c.name == "crane-logger" {
                match c
                    .stdout_lines
                    .iter()
                    .rev()
                    .find_map(|l| serde_json::from_str::<LoggerReport>(l).ok())
                {
                    Some(r) if status.success() => logger = Some(r),
                    _ => problems.push(format!("{} exited with {status}", c.name)),
                }
                continue;
            }
            match c
                .stdout_lines
                .iter()
                .rev()
                .find_map(|l| serde_json::from_str::<ProcessReport>(l).ok())
            {
                Some(r) if status.success() => reports.push(r),
                _ => problems.push(format!("{} exited with {status}", c.name)),
            }
        }
        if problems.is_empty() {
            self.0.clear();
            Ok((reports, logger))
        } else {
            Err(Failure::Runtime(format!(
                "{}{}",
                problems.join("; "),
                self.stderr_tail()
            )))
        }
    }
}

impl Drop for Children {
    fn drop(&mut self) {
        for c in &mut self.0 {
            if let Ok(None) = c.child.try_wait() {
                let _ = c.child.kill();
                let _ = c.child.wait();
            }
        }
    }
}

/// Scores the move from the samples as they come.
pub(crate) struct Score {
    accumulator: MetricsAccumulator,
    disturbance: crane_plant::Disturbance,
    period_s: f64,
    ticks: u64,
    /// The sensor tick the move began at (the first command after the set-point).
    start: Option<u64>,
    /// Commands not yet paired with their tick.
    commands: VecDeque<CommandSample>,
    /// The previous sensor sample, waiting for the force of its tick.
    pending: Option<SensorSample>,
    last_seq: Option<u64>,
    scored: u64,
    /// Where the first scored sample found the trolley.
    start_m: Option<f64>,
    final_seen: bool,
    pub(crate) counts: MonitorCounts,
    last_verdict: Option<crane_ipc::SupervisorSample>,
}

impl Score {
    pub(crate) fn new(config: &Config, ticks: u64, scored: Scored) -> Self {
        Score {
            accumulator: MetricsAccumulator::new(
                scored.spec(config),
                config.control.target_m,
                config.control.period_s,
            ),
            start_m: None,
            disturbance: config.plant.disturbance,
            period_s: config.control.period_s,
            ticks,
            start: None,
            commands: VecDeque::new(),
            pending: None,
            last_seq: None,
            scored: 0,
            final_seen: false,
            counts: MonitorCounts::default(),
            last_verdict: None,
        }
    }

    pub(crate) fn command(&mut self, c: CommandSample) {
        self.counts.command_samples += 1;
        if self.start.is_none() && c.flags & command_flags::HOLDING == 0 {
            self.start = Some(c.seq);
        }
        self.commands.push_back(c);
    }

    pub(crate) fn sensor(&mut self, s: SensorSample, trajectory: &mut Trajectory) {
        self.counts.sensor_samples += 1;
        if let Some(l) = self.last_seq
            && s.seq > l + 1
        {
            self.counts.sensor_gaps += s.seq - l - 1;
            self.pending = None; // its force is lost with the gap
        }
        self.last_seq = Some(s.seq);
        if s.flags & sensor_flags::FINAL != 0 {
            self.final_seen = true;
        }
        if let Some(prev) = self.pending.take()
            && let Some(start) = self.start
            && prev.seq >= start
            && self.scored < self.ticks
        {
            let command = self.command_for(prev.seq);
            if command.is_none() {
                self.counts.ticks_without_command += 1;
            }
            if s.flags & sensor_flags::SAFE_STATE != 0 {
                self.counts.safe_state_ticks += 1;
            }
            let rec = record(&prev, command, s.applied_force_n, prev.seq - start, self);
            self.start_m.get_or_insert(rec.truth.x_m);
            self.accumulator.push(&rec.metric_sample());
            trajectory.write(&rec);
            self.scored += 1;
        }
        self.pending = Some(s);
    }

    /// The command that answered tick `seq`, dropping older ones.
    fn command_for(&mut self, seq: u64) -> Option<CommandSample> {
        while self.commands.front().is_some_and(|c| c.seq < seq) {
            self.commands.pop_front();
        }
        match self.commands.front() {
            Some(c) if c.seq == seq => self.commands.pop_front(),
            _ => None,
        }
    }

    /// The move has run its ticks.
    fn move_done(&self) -> bool {
        self.scored >= self.ticks
    }

    /// Nothing more will come.
    fn finished(&self) -> bool {
        self.final_seen
    }

    /// Where the move started: the trolley at the first scored sample.
    pub(crate) fn start_m(&self) -> Option<f64> {
        self.start_m
    }

    pub(crate) fn metrics(self) -> Metrics {
        self.accumulator.finish()
    }
}

/// The tick record of `sensor[k]`, its command, and the force applied over it.
fn record(
    s: &SensorSample,
    c: Option<CommandSample>,
    applied_force_n: f64,
    move_tick: u64,
    score: &Score,
) -> TickRecord {
    let t_s = move_tick as f64 * score.period_s;
    let c = c.unwrap_or_default();
    TickRecord {
        tick: move_tick,
        t_s,
        // On the board there is no truth: the metrics are of what the sensors say.
        truth: if s.flags & sensor_flags::TRUTH_VALID != 0 {
            State {
                x_m: s.truth[0],
                v_m_per_s: s.truth[1],
                theta_rad: s.truth[2],
                omega_rad_per_s: s.truth[3],
            }
        } else {
            State {
                x_m: s.x_m,
                v_m_per_s: s.v_m_per_s,
                theta_rad: s.theta_rad,
                omega_rad_per_s: s.omega_rad_per_s,
            }
        },
        measurement: Measurement {
            position_counts: s.position_counts,
            angle_counts: s.angle_counts,
            estimate: State {
                x_m: s.x_m,
                v_m_per_s: s.v_m_per_s,
                theta_rad: s.theta_rad,
                omega_rad_per_s: s.omega_rad_per_s,
            },
        },
        command: LimitedCommand {
            force_n: applied_force_n,
            raw_force_n: c.raw_force_n,
            saturated: c.flags & command_flags::SATURATED != 0,
            non_finite: c.flags & command_flags::NON_FINITE != 0,
            diagnostics: Diagnostics {
                feedforward_n: c.feedforward_n,
                sliding_surface: c.sliding_surface,
                errors: c.errors,
                estimates: c.estimates,
                performance_bound: c.performance_bound,
                envelope_lost: c.flags & command_flags::ENVELOPE_LOST != 0,
                reference: None,
            },
        },
        disturbance_n: score.disturbance.force_n(t_s),
    }
}

fn find<'a>(outcome: &'a RigOutcome, process: &str) -> Option<&'a ProcessReport> {
    outcome.processes.iter().find(|p| p.process == process)
}

fn timing_table(o: &RigOutcome) -> String {
    let mut out = format!("timing ({} mode, prefix {}):\n", o.mode, o.prefix);
    if let Some(sim) = find(o, "crane-sim").or_else(|| find(o, "crane-gts400")) {
        if o.mode == "realtime" {
            out.push_str(&format!(
                "  tick lateness             {}\n",
                sim.timing.lateness
            ));
        }
        out.push_str(&format!(
            "  sensor-to-command latency {}\n",
            sim.timing.latency
        ));
        out.push_str(&format!(
            "  {}: {} ticks, {} overruns, {} commands a tick late, {} missed (zero force), {} waiting for the controller; {}\n",
            sim.process, sim.ticks, sim.overruns, sim.late, sim.missed, sim.waiting, sim.scheduling
        ));
    }
    if let Some(c) = find(o, "crane-controller") {
        out.push_str(&format!(
            "  controller compute        {}\n  crane-controller: {} steps, {} sensor samples missed; {}\n",
            c.timing.compute, c.ticks, c.missed, c.scheduling
        ));
    }
    if let Some(v) = find(o, "crane-supervisor") {
        out.push_str(&format!(
            "  supervisor judging        {}\n  crane-supervisor: {} samples judged, {} never seen, {} trips; {}\n",
            v.timing.compute, v.ticks, v.missed, o.monitor.supervisor_trips, v.scheduling
        ));
    }
    if let Some(t) = &o.monitor.last_trip {
        out.push_str(&format!("  supervisor's last trip: {t}\n"));
    }
    if o.monitor.eq15_warnings > 0 {
        out.push_str(&format!(
            "  supervisor: {} ticks outside the eq. (15) envelope (warn mode)\n",
            o.monitor.eq15_warnings
        ));
    }
    if o.monitor.safe_state_ticks > 0 {
        out.push_str(&format!(
            "  note: the output was in its safe state (zero force) for {} ticks of the move\n",
            o.monitor.safe_state_ticks
        ));
    }
    if o.monitor.sensor_gaps > 0 {
        out.push_str(&format!(
            "  warning: cranectl missed {} sensor samples: the metrics above leave them out\n",
            o.monitor.sensor_gaps
        ));
    }
    out
}

/// What `cranectl bench` prints.
#[derive(Debug, Serialize)]
pub struct BenchResult {
    /// Ticks measured.
    pub ticks: u64,
    /// Scheduling each process obtained.
    pub scheduling: Vec<(String, String)>,
    /// I/O tick wake-up lateness after its absolute deadline.
    pub tick_lateness: Percentiles,
    /// The I/O process's own work per tick.
    pub io_compute: Percentiles,
    /// Controller wake-up after the sensor sample was stamped.
    pub controller_wake: Percentiles,
    /// The control law's step.
    pub controller_compute: Percentiles,
    /// Sensor sample stamped to command published.
    pub sensor_to_command: Percentiles,
    /// Deadlines missed by the I/O tick.
    pub overruns: u64,
    /// Ticks without a fresh command after the first.
    pub missed_commands: u64,
    /// Ticks whose command came after the budget (the previous one was applied).
    pub late_commands: u64,
}

impl From<&RigOutcome> for BenchResult {
    fn from(o: &RigOutcome) -> Self {
        let sim = find(o, "crane-sim").or_else(|| find(o, "crane-gts400"));
        let ctl = find(o, "crane-controller");
        BenchResult {
            ticks: sim.map_or(0, |s| s.ticks),
            scheduling: o
                .processes
                .iter()
                .map(|p| (p.process.clone(), p.scheduling.clone()))
                .collect(),
            tick_lateness: sim.map(|s| s.timing.lateness).unwrap_or_default(),
            io_compute: sim.map(|s| s.timing.compute).unwrap_or_default(),
            controller_wake: ctl.map(|c| c.timing.lateness).unwrap_or_default(),
            controller_compute: ctl.map(|c| c.timing.compute).unwrap_or_default(),
            sensor_to_command: sim.map(|s| s.timing.latency).unwrap_or_default(),
            overruns: sim.map_or(0, |s| s.overruns),
            missed_commands: sim.map_or(0, |s| s.missed),
            late_commands: sim.map_or(0, |s| s.late),
        }
    }
}

fn bench_table(b: &BenchResult, o: &RigOutcome) -> String {
    let mut out = format!(
        "bench: {} ticks of the simulated rig in real time ({} controller, prefix {})\n",
        b.ticks, o.summary.controller, o.prefix
    );
    for (p, s) in &b.scheduling {
        out.push_str(&format!("  {p}: {s}\n"));
    }
    out.push_str(&format!(
        "\n  {:28} {:>10} {:>10} {:>10} {:>10}\n",
        "distribution", "p50", "p99", "p99.9", "max"
    ));
    for (name, p) in [
        ("tick lateness", b.tick_lateness),
        ("I/O work per tick", b.io_compute),
        ("controller wake-up", b.controller_wake),
        ("controller compute", b.controller_compute),
        ("sensor-to-command latency", b.sensor_to_command),
    ] {
        out.push_str(&format!(
            "  {name:28} {:>10} {:>10} {:>10} {:>10}\n",
            DisplayNs(p.p50_ns).to_string(),
            DisplayNs(p.p99_ns).to_string(),
            DisplayNs(p.p999_ns).to_string(),
            DisplayNs(p.max_ns).to_string()
        ));
    }
    out.push_str(&format!(
        "\n  overruns {}   commands a tick late {}   missed commands {}\n",
        b.overruns, b.late_commands, b.missed_commands
    ));
    out
}
