//! One run of the rig (`cranectl run` and `cranectl bench`): its processes, steered and
//! watched over iceoryx2, the move scored.
//!
//! cranectl starts `crane-sim`, `crane-supervisor` and `crane-controller` as child
//! processes on one service prefix, with the effective configuration written to a
//! temporary file they all read (removed as soon as every process has joined the rig).
//! The supervisor starts tripped; in simulation `run`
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
//!
//! The rig is only ever stopped in order (`children.rs`): the I/O process first, by a
//! stop request (its closing sample, then its safe state), SIGTERM if that goes
//! unanswered, SIGKILL only after a bounded wait, reported as such; then the others. A
//! child that dies is reported, never a reason to kill the rest: a dead logger costs
//! the run file its end, a dead controller or supervisor puts the I/O process into its
//! safe state by itself, and the move runs on to its end (lockstep cannot wait out a
//! dead process tick by tick: it stops there). SIGINT, SIGTERM and SIGHUP to cranectl
//! stop the rig the same way, and the summary of the ticks scored so far is printed.

use crate::children::{ChildEnd, Children, How, Role, TERM_TIMEOUT, status_text};
use crate::launch::{TempConfig, bin_dir, describe, require, run_id};
use crate::operator::{self, request};
use crate::outcome::RigOutcome;
use crate::progress::{Latest, Progress};
use crate::{Mode, RigError, RigOptions};
use crane_config::Config;
use crane_ipc::{
    Channel, CommandSample, ProcessKind, Pub, RequestKind, RequestSample, Rig, SensorSample,
    SetpointSample, Sub, SupervisorSample,
};
use crane_node::LoggerReport;
use crane_runs::stages::StageTimes;
use crane_runs::{Score, Scored, Scoring, Trajectory};
use crane_tick::{Shutdown, monotonic_ns};
use std::os::unix::process::ExitStatusExt;
use std::path::PathBuf;
use std::process::ExitStatus;
use std::time::{Duration, Instant};

/// How long the processes get to come up and connect.
const STARTUP_TIMEOUT: Duration = Duration::from_secs(20);
/// How long a process gets to stop after a stop request, before SIGTERM.
const STOP_TIMEOUT: Duration = Duration::from_secs(5);
/// How long cranectl goes without a sensor sample before it stops the rig.
const SILENCE_TIMEOUT: Duration = Duration::from_secs(30);
/// Lockstep: this many ticks in a row without a command (each one waited the lockstep
/// timeout) and the run is stopped: a controller that lives but does not answer.
const LOCKSTEP_SILENT_TICKS: u32 = 5;

/// Start the processes, make the move with `config` (the effective configuration: the
/// command line's layers laid over), stop them in order, and score it.
pub fn execute(config: &Config, args: &RigOptions) -> Result<RigOutcome, RigError> {
    let mode = args.mode;
    let config = config.clone();
    let board = config.runtime.io_process == crane_config::IoProcess::Gts400;
    if board && mode == Mode::Lockstep {
        return Err(RigError::Input(
            "--mode lockstep needs the simulator: runtime.io_process = \"crane-gts400\" runs on \
             the wall clock only"
                .into(),
        ));
    }
    let ticks = config.ticks(args.duration_s);
    let prefix = config.runtime.service_prefix.clone();
    let bin_dir = bin_dir(args.bin_dir.as_deref())?;
    let trajectory = Trajectory::create(args.csv.as_deref())?;

    let rig = Rig::open(&prefix, "cranectl-run")?.0;
    let sensor = rig.sensor()?;
    if sensor.publishers() > 0 {
        return Err(RigError::Failed(format!(
            "a rig is already running on prefix {prefix:?} ({}); stop it, or pass --prefix",
            describe(&rig.alive_processes())
        )));
    }
    let sensor_sub = sensor.subscriber(crane_ipc::channels::TICK_BUFFER)?;
    let command = rig.command()?;
    let command_sub = command.subscriber(crane_ipc::channels::TICK_BUFFER)?;
    let setpoint = rig.setpoint()?;
    let setpoint_pub = setpoint.publisher(&rig)?;
    let requests = rig.request()?;
    let request_pub = requests.publisher(&rig)?;
    let verdict = rig.supervisor()?;
    let verdict_sub = verdict.subscriber(crane_ipc::channels::TICK_BUFFER)?;
    // SIGINT, SIGTERM and SIGHUP from here on stop the rig in order, not cranectl alone.
    let shutdown = Shutdown::install()?;

    let config_file = TempConfig::write(&config, &prefix)?;
    // Scored on the board's readings (there is no truth), else on the simulator's truth.
    let scored = if board {
        Scored::MeasuredState
    } else {
        Scored::TrueState
    };
    let lockstep_wait = Duration::from_millis(u64::from(config.runtime.lockstep_timeout_ms))
        + Duration::from_secs(1);
    let mut session = Session {
        children: Children::new(TERM_TIMEOUT.max(lockstep_wait)),
        request_wait: STOP_TIMEOUT.max(lockstep_wait),
        args,
        mode,
        board,
        io_kind: if board {
            ProcessKind::Gts400
        } else {
            ProcessKind::Simulator
        },
        ticks,
        bin_dir,
        shutdown,
        config_path: config_file.path_str(),
        config_file: Some(config_file),
        run_id: run_id(),
        sensor,
        command,
        verdict,
        setpoint,
        requests,
        setpoint_pub,
        request_pub,
        monitor: Monitor {
            sensor: sensor_sub,
            command: command_sub,
            verdict: verdict_sub,
            score: Score::new(&config, ticks, scored),
            trajectory,
            sensors: Vec::with_capacity(crane_ipc::channels::TICK_BUFFER),
            latest: Latest::default(),
            progress: Progress::new(args.progress, ticks, config.control.period_s),
            last_progress: Instant::now(),
            missed_in_a_row: 0,
            stages: StageTimes::new(),
        },
        interrupted: false,
        stop_sent: false,
        deaths: Vec::new(),
        notes: Vec::new(),
        config,
        _rig: rig,
    };
    let result = session
        .bring_up()
        .and_then(|()| session.arm_and_start())
        .and_then(|()| session.watch());
    session.stop_in_order();
    session.outcome(result)
}

/// A child that ended while the move still needed it.
struct Death {
    name: &'static str,
    role: Role,
    /// The newest sensor tick cranectl had seen when it noticed.
    tick: Option<u64>,
    status: Option<ExitStatus>,
}

/// cranectl's own subscribers, and what it made of the samples.
struct Monitor {
    sensor: Sub<SensorSample>,
    command: Sub<CommandSample>,
    verdict: Sub<SupervisorSample>,
    score: Score,
    trajectory: Trajectory,
    sensors: Vec<SensorSample>,
    /// The newest samples, for the progress line.
    latest: Latest,
    progress: Progress,
    last_progress: Instant,
    /// The newest sensor sample's count of ticks in a row without a fresh command.
    missed_in_a_row: u32,
    /// Where each tick's time went, from the samples' stage stamps.
    stages: StageTimes,
}

impl Monitor {
    /// Take in what has come. Sensors first, then commands: `command[k]` is published
    /// before `sensor[k + 1]`, so every command of the ticks just received is in by now.
    fn poll(&mut self) -> Result<(), RigError> {
        let sensors = &mut self.sensors;
        sensors.clear();
        let stages = &mut self.stages;
        self.sensor.drain(|s| {
            stages.sensor(&s);
            sensors.push(s)
        })?;
        let score = &mut self.score;
        let latest = &mut self.latest;
        self.command.drain(|c| {
            stages.command(&c);
            latest.command = Some(c);
            score.command(c)
        })?;
        if let Some(s) = self.sensors.last() {
            self.latest.sensor = Some(*s);
        }
        for s in self.sensors.drain(..) {
            self.missed_in_a_row = s.missed_in_a_row;
            self.score.sensor(s, &mut self.trajectory);
            self.last_progress = Instant::now();
        }
        let (score, latest, stages) = (&mut self.score, &mut self.latest, &mut self.stages);
        self.verdict.drain(|v| {
            stages.verdict(&v);
            latest.verdict = Some(v);
            score.verdict(v)
        })?;
        self.progress.update(&self.latest);
        Ok(())
    }
}

/// One `cranectl run`: the processes, the ports cranectl steers and watches the rig
/// through, and what went wrong. Fields drop in order: the children first (stopped in
/// order if anything is still running), the temporary configuration with them.
struct Session<'a> {
    children: Children,
    /// How long a process gets after a stop request before SIGTERM.
    request_wait: Duration,
    args: &'a RigOptions,
    mode: Mode,
    board: bool,
    /// The I/O process's kind.
    io_kind: ProcessKind,
    /// The ticks of the move.
    ticks: u64,
    bin_dir: PathBuf,
    shutdown: Shutdown,
    config_path: String,
    /// Removed once every process has read it.
    config_file: Option<TempConfig>,
    run_id: String,
    sensor: Channel<SensorSample>,
    command: Channel<CommandSample>,
    verdict: Channel<SupervisorSample>,
    setpoint: Channel<SetpointSample>,
    requests: Channel<RequestSample>,
    setpoint_pub: Pub<SetpointSample>,
    request_pub: Pub<RequestSample>,
    monitor: Monitor,
    interrupted: bool,
    /// The I/O process was asked to stop at the end of the move.
    stop_sent: bool,
    deaths: Vec<Death>,
    /// Other ways the run went wrong, in words.
    notes: Vec<String>,
    config: Config,
    _rig: Rig,
}

impl Session<'_> {
    /// Whether SIGINT, SIGTERM or SIGHUP has come (said once, on stderr).
    fn interrupted(&mut self) -> bool {
        if !self.interrupted && self.shutdown.requested() {
            self.interrupted = true;
            eprintln!("cranectl: interrupted: stopping the rig in order, the I/O process first");
        }
        self.interrupted
    }

    /// Lockstep: wait until the supervisor and the controller answer a report request,
    /// that is, until both are in their loops.
    fn wait_for_loops(&mut self) -> Result<(), RigError> {
        let status = self._rig.status()?.subscriber(16)?;
        let started = Instant::now();
        let (mut supervisor, mut controller) = (false, false);
        while !(supervisor && controller) {
            if self.interrupted() {
                return Ok(());
            }
            request(&self.request_pub, RequestKind::Report, None)?;
            std::thread::sleep(Duration::from_millis(10));
            status.drain(|s: crane_ipc::StatusSample| {
                supervisor |= s.process() == Ok(ProcessKind::Supervisor);
                controller |= s.process() == Ok(ProcessKind::Controller);
            })?;
            self.children.check_alive()?;
            if started.elapsed() > STARTUP_TIMEOUT {
                return Err(self.startup_timeout("the supervisor's and controller's loops"));
            }
        }
        Ok(())
    }

    fn startup_timeout(&mut self, what: &str) -> RigError {
        RigError::Failed(format!(
            "{what} did not come up within {} s{}",
            STARTUP_TIMEOUT.as_secs(),
            self.children.stderr_tail()
        ))
    }

    /// Start the processes, the logger first, and wait until they are connected.
    fn bring_up(&mut self) -> Result<(), RigError> {
        let config = ["--config".to_string(), self.config_path.clone()];
        if !self.args.no_log {
            // First, so that it records from tick 0: its subscribers are in place before
            // anything publishes.
            let mut log_args = config.to_vec();
            log_args.extend(["--run-id".to_string(), self.run_id.clone()]);
            if let Some(dir) = &self.args.log_dir {
                log_args.extend(["--dir".to_string(), dir.display().to_string()]);
            }
            self.children
                .spawn(&self.bin_dir, "crane-logger", &log_args)?;
            let started = Instant::now();
            while self.sensor.subscribers() < 2
                || self.verdict.subscribers() < 2
                || self.command.subscribers() < 2
            {
                if self.interrupted() {
                    return Ok(());
                }
                self.children.check_alive()?;
                if started.elapsed() > STARTUP_TIMEOUT {
                    return Err(self.startup_timeout("the logger"));
                }
                std::thread::sleep(Duration::from_millis(5));
            }
        }
        let mut io_args = config.to_vec();
        if self.board {
            require(&self.bin_dir, "crane-gts400")?;
            self.children
                .spawn(&self.bin_dir, "crane-gts400", &io_args)?;
        } else {
            io_args.extend(["--mode".to_string(), self.mode.name().to_string()]);
            if self.mode == Mode::Lockstep {
                io_args.extend(["--ticks".to_string(), self.ticks.to_string()]);
            }
            require(&self.bin_dir, "crane-sim")?;
            self.children.spawn(&self.bin_dir, "crane-sim", &io_args)?;
        }
        self.children
            .spawn(&self.bin_dir, "crane-supervisor", &config)?;
        self.children
            .spawn(&self.bin_dir, "crane-controller", &config)?;

        // Up and connected: the simulator publishes, the supervisor judges, the controller
        // answers and listens for set-points, and all three listen for requests.
        let started = Instant::now();
        while !(self.sensor.publishers() == 1
            && self.command.publishers() == 1
            && self.verdict.publishers() == 1
            && self.setpoint.subscribers() >= 1
            && self.requests.subscribers() >= if self.args.no_log { 3 } else { 4 })
        {
            if self.interrupted() {
                return Ok(());
            }
            self.children.check_alive()?;
            if started.elapsed() > STARTUP_TIMEOUT {
                return Err(self.startup_timeout("the rig"));
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        // Every process has read the configuration (they all join the rig after
        // loading it): the file has done its work, and nothing can leave it behind now.
        self.config_file = None;
        Ok(())
    }

    /// Arm (as the mode and the flags say), send the set-point, and in lockstep start.
    fn arm_and_start(&mut self) -> Result<(), RigError> {
        if self.interrupted() {
            return Ok(());
        }
        // In simulation `run` arms the supervisor itself; on the board only with --arm,
        // otherwise it waits for an operator's `cranectl reset` (docs/safety.md, "Arming").
        let args = self.args;
        let arm = !args.no_arm && (!self.board || args.arm);
        if arm && self.mode == Mode::Realtime {
            if !self.arm_when_at_rest()? {
                return Ok(());
            }
        } else if self.board && !args.no_arm {
            eprintln!(
                "waiting for the supervisor to be armed: `cranectl reset --prefix {}` once \
                 the crane is at rest (cranectl run does not arm the board by itself)",
                self.config.runtime.service_prefix
            );
            if !self.wait_until_armed()? {
                return Ok(());
            }
        }
        self.setpoint_pub.send(SetpointSample::new(
            self.config.control.target_m,
            monotonic_ns(),
        ))?;
        if self.mode == Mode::Lockstep {
            // Joined is not yet running: the supervisor and the controller answer a
            // report request only from inside their loops (after their real-time
            // set-up, which can take seconds on a loaded machine). Started before that,
            // tick 0 could wait out the lockstep timeout for its verdict.
            self.wait_for_loops()?;
            if arm {
                // Decided by the supervisor on sample 0, before its first verdict.
                request(
                    &self.request_pub,
                    RequestKind::Reset,
                    Some(ProcessKind::Supervisor),
                )?;
            }
            request(
                &self.request_pub,
                RequestKind::Start,
                Some(ProcessKind::Simulator),
            )?;
        }
        Ok(())
    }

    /// The board without --arm: wait (up to ten minutes) for an operator's reset;
    /// `false` if interrupted first.
    fn wait_until_armed(&mut self) -> Result<bool, RigError> {
        let started = Instant::now();
        while started.elapsed() < Duration::from_secs(600) {
            if self.interrupted() {
                return Ok(false);
            }
            self.children.check_alive()?;
            if operator::latest(&self.monitor.verdict, Duration::from_millis(100))?
                .is_some_and(|v| v.state() == Ok(crane_ipc::SupervisorState::Armed))
            {
                return Ok(true);
            }
        }
        Err(RigError::Failed(
            "the supervisor was not armed within 10 minutes".into(),
        ))
    }

    /// Real time: wait for the supervisor's first verdict, then reset it; a refusal (the
    /// simulated crane is not at rest: a `[plant.initial]` swing, say) is retried until
    /// the start-up timeout, then reported. `false` if interrupted first.
    fn arm_when_at_rest(&mut self) -> Result<bool, RigError> {
        let started = Instant::now();
        loop {
            if self.interrupted() {
                return Ok(false);
            }
            self.children.check_alive()?;
            let Some(baseline) =
                operator::latest(&self.monitor.verdict, Duration::from_millis(100))?
            else {
                if started.elapsed() > STARTUP_TIMEOUT {
                    return Err(RigError::Failed(format!(
                        "no supervisor verdict within {} s{}",
                        STARTUP_TIMEOUT.as_secs(),
                        self.children.stderr_tail()
                    )));
                }
                continue;
            };
            match operator::reset_supervisor(&self.request_pub, &self.monitor.verdict, &baseline)? {
                operator::ResetOutcome::Armed(_) => return Ok(true),
                operator::ResetOutcome::Refused(v) if started.elapsed() > STARTUP_TIMEOUT => {
                    return Err(RigError::Failed(format!(
                        "the supervisor refused to arm: {}",
                        crane_runs::reason_text(v.refusal, v.refusal_value, v.refusal_limit)
                    )));
                }
                operator::ResetOutcome::Refused(_) => std::thread::sleep(Duration::from_millis(50)),
            }
        }
    }

    /// Watch until the move is over: its closing sample, an interruption, or a fault
    /// it cannot go on through.
    fn watch(&mut self) -> Result<(), RigError> {
        loop {
            if self.interrupted() {
                return Ok(());
            }
            // A controller restarted mid-run gets the set-point from this publisher's
            // history.
            let _ = self.setpoint_pub.update_connections();
            // cranectl only watches: it polls rather than listening to `sensor-ready`, so
            // the I/O process does not pay a wake-up of this process in every tick. Its
            // buffer holds 2 s of samples.
            std::thread::sleep(Duration::from_millis(1));
            self.monitor.poll()?;
            if self.monitor.score.finished() {
                return Ok(());
            }
            if self.mode == Mode::Lockstep && self.monitor.score.counts.sensor_samples == 0 {
                // The simulator may have opened its request channel after the first start
                // was sent; a repeated start is harmless.
                request(
                    &self.request_pub,
                    RequestKind::Start,
                    Some(ProcessKind::Simulator),
                )?;
            }
            if self.monitor.score.move_done() && !self.stop_sent {
                // Real time: the move has run its duration; the next tick is the last.
                request(&self.request_pub, RequestKind::Stop, Some(self.io_kind))?;
                self.stop_sent = true;
            }
            if !self.reap()? {
                return Ok(());
            }
            if self.mode == Mode::Lockstep && self.monitor.missed_in_a_row >= LOCKSTEP_SILENT_TICKS
            {
                // Alive but not answering: every tick waits runtime.lockstep_timeout_ms,
                // so the run would never end.
                self.notes.push(format!(
                    "lockstep: {} ticks in a row without an answer from the controller (each waited runtime.lockstep_timeout_ms): cranectl stopped the rig at tick {}{}",
                    self.monitor.missed_in_a_row,
                    self.monitor.score.last_seq().unwrap_or(0),
                    self.children.stderr_tail()
                ));
                return Ok(());
            }
            if self.monitor.last_progress.elapsed() > SILENCE_TIMEOUT {
                self.notes.push(format!(
                    "no sensor sample for {} s: cranectl stopped the rig{}",
                    SILENCE_TIMEOUT.as_secs(),
                    self.children.stderr_tail()
                ));
                return Ok(());
            }
        }
    }

    /// The children that ended during the move, recorded; whether the move goes on.
    fn reap(&mut self) -> Result<bool, RigError> {
        let mut go_on = true;
        for (name, role, status) in self.children.reap() {
            let tick = self.monitor.score.last_seq();
            let at = tick.map_or("before the first tick".to_string(), |t| {
                format!("at tick {t}")
            });
            match role {
                Role::Io => {
                    // Its closing sample may have come since the last look.
                    self.monitor.poll()?;
                    if status.is_some_and(|s| s.success()) && self.monitor.score.finished() {
                        // Through its safe path (the end of a lockstep run, or a stop).
                        self.children.ended_normally(name);
                        if !self.stop_sent && !self.monitor.score.move_done() {
                            self.notes.push(format!(
                                "{name} stopped {at}, before the end of the move (a stop \
                                 request or a signal from elsewhere)"
                            ));
                        }
                    } else {
                        self.deaths.push(Death {
                            name,
                            role,
                            tick,
                            status,
                        });
                    }
                    go_on = false;
                }
                Role::Logger => self.deaths.push(Death {
                    name,
                    role,
                    tick,
                    status,
                }),
                Role::Controller | Role::Supervisor => {
                    self.deaths.push(Death {
                        name,
                        role,
                        tick,
                        status,
                    });
                    if self.mode == Mode::Lockstep {
                        // Every tick would wait runtime.lockstep_timeout_ms for it.
                        self.notes.push(format!(
                            "lockstep cannot run on without {name}: cranectl stopped the rig {at}"
                        ));
                        go_on = false;
                    } else if role == Role::Controller && !self.monitor.score.started() {
                        self.notes.push(format!(
                            "the move had not started when {name} died (no command after the \
                             set-point): cranectl stopped the rig {at}"
                        ));
                        go_on = false;
                    }
                }
            }
        }
        Ok(go_on)
    }

    /// Stop the rig in order: the I/O process first (stop request, SIGTERM, and SIGKILL
    /// only after both went unanswered), then, once the supervisor has judged the
    /// closing sample, the others. cranectl keeps reading the channels meanwhile.
    fn stop_in_order(&mut self) {
        self.monitor.progress.finish();
        let monitor = &mut self.monitor;
        let mut poll = || {
            let _ = monitor.poll();
        };
        self.children.stop_io(
            Some((&self.request_pub, self.io_kind)),
            self.request_wait,
            &mut poll,
        );
        poll();
        // The supervisor judges the closing sample too: let its verdict be published
        // before the others (the logger among them) are told to stop, so the run file has
        // it. Bounded: a supervisor that has died is reported, not waited for.
        if self.children.running(Role::Supervisor) && self.monitor.score.finished() {
            let closing = self.monitor.score.last_seq();
            let until = Instant::now() + Duration::from_millis(500);
            while self.monitor.score.last_verdict().map(|v| v.seq) < closing
                && Instant::now() < until
            {
                let _ = self.monitor.poll();
                std::thread::sleep(Duration::from_millis(1));
            }
        }
        let monitor = &mut self.monitor;
        let mut poll = || {
            let _ = monitor.poll();
        };
        self.children
            .stop_rest(Some(&self.request_pub), self.request_wait, &mut poll);
        let _ = self.monitor.poll();
    }

    /// The run file: the logger's word for it, else the file named by its run id.
    fn run_file(&self, logger: Option<&LoggerReport>) -> Option<String> {
        if self.args.no_log {
            return None;
        }
        if let Some(l) = logger {
            return Some(l.path.clone());
        }
        let dir = self
            .args
            .log_dir
            .clone()
            .unwrap_or_else(|| self.config.logger.dir.clone());
        let suffix = format!("-{}.cranerun", self.run_id);
        std::fs::read_dir(&dir)
            .ok()?
            .filter_map(Result::ok)
            .find(|e| e.file_name().to_string_lossy().ends_with(&suffix))
            .map(|e| dir.join(e.file_name()).display().to_string())
    }

    /// What went wrong, in words.
    fn problems(&mut self, ends: &[ChildEnd], run_file: Option<&str>) -> Vec<String> {
        let mut out = Vec::new();
        let deaths = std::mem::take(&mut self.deaths);
        for d in &deaths {
            let at = d.tick.map_or("before the first tick".to_string(), |t| {
                format!("at tick {t}")
            });
            let status = status_text(d.status);
            // What it logged last says why it stopped, unless a signal ended it.
            let signalled = d.status.and_then(|s| s.signal()).is_some();
            let log: String = if signalled {
                String::new()
            } else {
                self.children
                    .stderr_of(d.name, 4)
                    .iter()
                    .map(|l| format!("\n    {}: {l}", d.name))
                    .collect()
            };
            out.push(match d.role {
                Role::Logger => format!(
                    "{} died during the run, {at} ({status}); the move went on without it \
                     (the logger is not in the safety chain), but the run file {} has no end \
                     record",
                    d.name,
                    run_file.unwrap_or("(not found)")
                ),
                Role::Controller => format!(
                    "{} died during the run, {at} ({status}): no command from then on, the I/O \
                     process held zero force{log}",
                    d.name
                ),
                Role::Supervisor => format!(
                    "{} died during the run, {at} ({status}): no verdict from then on, the I/O \
                     process held its safe state (the dead-man){log}",
                    d.name
                ),
                Role::Io => {
                    format!(
                        "{} ended during the run, {at} ({status}){}{log}",
                        d.name,
                        if signalled {
                            ": killed by a signal, it could not put its output into the safe \
                             state (on the board the DAC keeps its last value)"
                        } else {
                            ""
                        }
                    )
                }
            });
        }
        out.append(&mut self.notes);
        let wait = self.request_wait.as_secs_f64();
        let term = self.children.term_wait().as_secs_f64();
        for e in ends {
            let io = Role::of(e.process) == Role::Io;
            match e.how {
                How::Terminated => out.push(format!(
                    "{} did not stop within {wait} s of the stop request: SIGTERM stopped it{}",
                    e.process,
                    if io { " (through its safe path)" } else { "" }
                )),
                How::Killed => out.push(format!(
                    "{} did not stop within {wait} s of the stop request nor {term} s of \
                     SIGTERM: cranectl killed it (SIGKILL){}",
                    e.process,
                    if io {
                        "; its output was not put into the safe state by the software (on the \
                         board the DAC keeps its last value)"
                    } else {
                        ""
                    }
                )),
                How::Died | How::Stopped => {}
            }
        }
        out
    }

    /// The outcome, once every process has ended; a start-up failure as the error, with
    /// whatever else went wrong.
    fn outcome(mut self, result: Result<(), RigError>) -> Result<RigOutcome, RigError> {
        let (ends, processes, logger, mut unreported) = self.children.finish();
        let run_file = self.run_file(logger.as_ref());
        let mut problems = self.problems(&ends, run_file.as_deref());
        problems.append(&mut unreported);
        if let Err(failure) = result {
            let with = |m: String| {
                std::iter::once(m)
                    .chain(problems.iter().cloned())
                    .collect::<Vec<_>>()
                    .join("\n  ")
            };
            let message = with(failure.to_string());
            return Err(if failure.is_input() {
                RigError::Input(message)
            } else {
                RigError::Failed(message)
            });
        }
        let Monitor {
            score,
            trajectory,
            mut stages,
            ..
        } = self.monitor;
        let mut counts = score.counts.clone();
        if let Some(v) = score.last_verdict() {
            counts.supervisor_trips = v.trips;
            counts.eq15_warnings = v.warnings;
            counts.last_trip = (v.trip_seq != crane_ipc::NO_TICK).then(|| {
                format!(
                    "tick {}: {}",
                    v.trip_seq,
                    crane_runs::reason_text(v.last_reason, v.last_value, v.last_limit)
                )
            });
        }
        let final_sample = score.finished();
        let start_m = self.config.plant.initial.x_m;
        let scored = if self.board {
            Scored::MeasuredState
        } else {
            Scored::TrueState
        };
        let moves = score.moves();
        let trajectory = trajectory.finish()?;
        Ok(RigOutcome {
            mode: self.mode.name(),
            prefix: self.config.runtime.service_prefix.clone(),
            scoring: Scoring::new(&self.config, moves, start_m, scored),
            move_ticks: self.ticks,
            monitor: counts,
            stages: stages.summary(),
            processes,
            logger,
            run_file,
            interrupted: self.interrupted,
            final_sample,
            children: ends,
            problems,
            trajectory,
        })
    }
}
