//! The processes of a `cranectl run`, and how they end: only in order.
//!
//! The I/O process is stopped first, and always through its own safe path: a stop
//! request (it publishes a closing sample with the FINAL flag and puts the device into
//! its safe state), then, if it has not gone after a bounded wait, SIGTERM (the same
//! path), and SIGKILL only after a second bounded wait, reported as such (a SIGKILLed
//! board driver leaves the DAC at its last value). The others follow, the same three
//! steps. A child that dies by itself is reaped and reported: never a reason to kill
//! the others.
//!
//! Each child runs in its own process group, so a Ctrl-C at the terminal reaches only
//! cranectl, which then stops the rig in this order; and each has
//! [`crane_node::process::PARENT_PID_ENV`] set, so it gets SIGTERM if cranectl dies
//! without stopping it. The kernel sends that signal when the *thread* that forked the
//! child ends: children are spawned from cranectl's main thread only.

use crate::RigError;
use crane_ipc::{ProcessKind, Pub, RequestKind, RequestSample};
use crane_node::process::PARENT_PID_ENV;
use crane_node::{LoggerReport, ProcessReport};
use serde::Serialize;
use std::io::{BufRead, BufReader};
use std::os::unix::process::CommandExt;
use std::path::Path;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::mpsc::{self, TryRecvError};
use std::time::{Duration, Instant};

/// How long a process gets to stop after SIGTERM before SIGKILL, at least.
pub const TERM_TIMEOUT: Duration = Duration::from_secs(3);
/// How long the reader threads get to pass on a stopped child's last lines.
const PIPE_TIMEOUT: Duration = Duration::from_secs(2);

/// What part a child plays in the rig.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// `crane-sim` or `crane-gts400`: drives the actuator.
    Io,
    /// `crane-supervisor`: judges every sample, gates the force.
    Supervisor,
    /// `crane-controller`: answers every sample with a command.
    Controller,
    /// Not in the safety chain.
    Logger,
}

impl Role {
    /// The role of the process `name`.
    pub fn of(name: &str) -> Role {
        match name {
            "crane-supervisor" => Role::Supervisor,
            "crane-controller" => Role::Controller,
            "crane-logger" => Role::Logger,
            _ => Role::Io,
        }
    }
}

/// How a child ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum How {
    /// By itself, while the run still needed it.
    Died,
    /// On the stop request, or by itself once its work was done (the simulator after
    /// the last tick of a lockstep run).
    Stopped,
    /// On SIGTERM, after the stop request went unanswered: its safe path all the same.
    Terminated,
    /// By SIGKILL, after SIGTERM went unanswered too: no safe path.
    Killed,
}

/// A child's end, as the outcome reports it.
#[derive(Debug, Clone, Serialize)]
pub struct ChildEnd {
    /// Its binary.
    pub process: &'static str,
    /// Its pid.
    pub pid: u32,
    /// How it ended.
    pub how: How,
    /// Its exit status in words (`exit status: 0`, `signal: 9 (SIGKILL)`).
    pub status: String,
}

/// One child process, its stdout (the report line) and stderr (its log) collected by
/// reader threads.
struct ChildProc {
    name: &'static str,
    role: Role,
    child: Child,
    stdout: mpsc::Receiver<String>,
    stderr: mpsc::Receiver<String>,
    stdout_lines: Vec<String>,
    stderr_lines: Vec<String>,
    end: Option<(How, Option<ExitStatus>)>,
}

impl ChildProc {
    /// Take in the lines read so far; whether both pipes are closed.
    fn collect(&mut self) -> bool {
        fn take(rx: &mpsc::Receiver<String>, into: &mut Vec<String>) -> bool {
            loop {
                match rx.try_recv() {
                    Ok(l) => into.push(l),
                    Err(TryRecvError::Empty) => return false,
                    Err(TryRecvError::Disconnected) => return true,
                }
            }
        }
        let out = take(&self.stdout, &mut self.stdout_lines);
        let err = take(&self.stderr, &mut self.stderr_lines);
        out && err
    }

    fn running(&self) -> bool {
        self.end.is_none()
    }

    fn signal(&self, signal: nix::sys::signal::Signal) {
        // Not reaped yet (only `end` records that), so the pid is still this child's.
        let _ = nix::sys::signal::kill(nix::unistd::Pid::from_raw(self.child.id() as i32), signal);
    }
}

/// The child processes. On drop, any still running is stopped in order (SIGTERM to the
/// I/O process first, SIGKILL only after a bounded wait), so no path out of a run leaves
/// one behind or kills the I/O process first.
pub struct Children {
    procs: Vec<ChildProc>,
    /// How long a process gets after SIGTERM before SIGKILL.
    term_wait: Duration,
}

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

/// A child's exit status in words.
pub fn status_text(status: Option<ExitStatus>) -> String {
    status.map_or_else(|| "status unknown".to_string(), |s| s.to_string())
}

impl Children {
    /// No children yet; `term_wait` is how long each gets after SIGTERM before SIGKILL.
    pub fn new(term_wait: Duration) -> Self {
        Children {
            procs: Vec::new(),
            term_wait,
        }
    }

    /// How long each child gets after SIGTERM before SIGKILL.
    pub fn term_wait(&self) -> Duration {
        self.term_wait
    }

    /// Start `name` from `dir`: in its own process group, with SIGTERM on cranectl's
    /// death. Call from the main thread only (see the module docs).
    pub fn spawn(
        &mut self,
        dir: &Path,
        name: &'static str,
        args: &[String],
    ) -> Result<(), RigError> {
        let mut child = Command::new(dir.join(name))
            .args(args)
            .env(PARENT_PID_ENV, std::process::id().to_string())
            .process_group(0)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| RigError::Failed(format!("cannot start {name}: {e}")))?;
        let (Some(out), Some(err)) = (child.stdout.take(), child.stderr.take()) else {
            let _ = child.kill();
            let _ = child.wait();
            return Err(RigError::Failed(format!("{name}: no pipe to its output")));
        };
        self.procs.push(ChildProc {
            name,
            role: Role::of(name),
            child,
            stdout: reader(out),
            stderr: reader(err),
            stdout_lines: Vec::new(),
            stderr_lines: Vec::new(),
            end: None,
        });
        Ok(())
    }

    /// The last lines each child logged, for an error message.
    pub fn stderr_tail(&mut self) -> String {
        let mut out = String::new();
        for c in &mut self.procs {
            c.collect();
            for line in c.stderr_lines.iter().rev().take(8).rev() {
                out.push_str(&format!("\n  {}: {line}", c.name));
            }
        }
        out
    }

    /// The last lines one child logged.
    pub fn stderr_of(&mut self, name: &str, lines: usize) -> Vec<String> {
        self.procs
            .iter_mut()
            .filter(|c| c.name == name)
            .flat_map(|c| {
                c.collect();
                let n = c.stderr_lines.len();
                c.stderr_lines[n.saturating_sub(lines)..].to_vec()
            })
            .collect()
    }

    /// While the rig comes up: every child still runs (one that died is reaped and
    /// named).
    pub fn check_alive(&mut self) -> Result<(), RigError> {
        match self.reap().first() {
            Some(&(name, _, status)) => Err(RigError::Failed(format!(
                "{name} stopped during start-up ({}){}",
                status_text(status),
                self.stderr_tail()
            ))),
            None => Ok(()),
        }
    }

    /// The children that ended since the last look, each recorded as [`How::Died`]
    /// (see [`Children::ended_normally`]).
    pub fn reap(&mut self) -> Vec<(&'static str, Role, Option<ExitStatus>)> {
        let mut dead = Vec::new();
        for c in self.procs.iter_mut().filter(|c| c.running()) {
            if let Ok(Some(status)) = c.child.try_wait() {
                c.end = Some((How::Died, Some(status)));
                dead.push((c.name, c.role, Some(status)));
            }
        }
        dead
    }

    /// A reaped child ended because its work was done, not by dying.
    pub fn ended_normally(&mut self, name: &str) {
        for c in self.procs.iter_mut().filter(|c| c.name == name) {
            if let Some((how @ How::Died, _)) = &mut c.end {
                *how = How::Stopped;
            }
        }
    }

    /// Whether the child of `role` is still running.
    pub fn running(&self, role: Role) -> bool {
        self.procs.iter().any(|c| c.role == role && c.running())
    }

    /// Stop the I/O process: a stop request (if a publisher is given, with the I/O
    /// process's kind), up to `request_wait` for it to go, then SIGTERM, up to the
    /// SIGTERM wait, then SIGKILL. `poll` runs while waiting (cranectl keeps reading the
    /// channels, so it sees the closing sample).
    pub fn stop_io(
        &mut self,
        ask: Option<(&Pub<RequestSample>, ProcessKind)>,
        request_wait: Duration,
        poll: &mut dyn FnMut(),
    ) {
        self.stop(
            |r| r == Role::Io,
            ask.map(|(p, io_kind)| (p, Some(io_kind))),
            request_wait,
            poll,
        );
    }

    /// Stop every other child the same way, with one stop request for all.
    pub fn stop_rest(
        &mut self,
        requests: Option<&Pub<RequestSample>>,
        request_wait: Duration,
        poll: &mut dyn FnMut(),
    ) {
        self.stop(
            |r| r != Role::Io,
            requests.map(|p| (p, None)),
            request_wait,
            poll,
        );
    }

    fn stop(
        &mut self,
        which: impl Fn(Role) -> bool,
        ask: Option<(&Pub<RequestSample>, Option<ProcessKind>)>,
        request_wait: Duration,
        poll: &mut dyn FnMut(),
    ) {
        if !self.procs.iter().any(|c| c.running() && which(c.role)) {
            return;
        }
        if let Some((publisher, target)) = ask {
            // A failed request only means SIGTERM comes sooner.
            if crate::operator::request(publisher, RequestKind::Stop, target).is_ok() {
                self.wait_for(&which, How::Stopped, Instant::now() + request_wait, poll);
            }
        }
        for c in self.procs.iter().filter(|c| c.running() && which(c.role)) {
            c.signal(nix::sys::signal::Signal::SIGTERM);
        }
        self.wait_for(
            &which,
            How::Terminated,
            Instant::now() + self.term_wait,
            poll,
        );
        for c in self
            .procs
            .iter_mut()
            .filter(|c| c.running() && which(c.role))
        {
            let _ = c.child.kill();
            c.end = Some((How::Killed, c.child.wait().ok()));
        }
    }

    fn wait_for(
        &mut self,
        which: &impl Fn(Role) -> bool,
        how: How,
        until: Instant,
        poll: &mut dyn FnMut(),
    ) {
        loop {
            let mut left = false;
            for c in self
                .procs
                .iter_mut()
                .filter(|c| c.running() && which(c.role))
            {
                match c.child.try_wait() {
                    Ok(Some(status)) => c.end = Some((how, Some(status))),
                    _ => left = true,
                }
            }
            if !left || Instant::now() >= until {
                return;
            }
            poll();
            std::thread::sleep(Duration::from_millis(2));
        }
    }

    /// Once every child has ended: how each did, their report lines, and what is wrong
    /// with them (a child that ended well but printed no report).
    pub fn finish(
        &mut self,
    ) -> (
        Vec<ChildEnd>,
        Vec<ProcessReport>,
        Option<LoggerReport>,
        Vec<String>,
    ) {
        let mut ends = Vec::new();
        let mut reports = Vec::new();
        let mut logger = None;
        let mut problems = Vec::new();
        let until = Instant::now() + PIPE_TIMEOUT;
        for c in &mut self.procs {
            let Some((how, status)) = c.end else {
                continue;
            };
            // The reader threads end with the pipes; give them a moment.
            while !c.collect() && Instant::now() < until {
                std::thread::sleep(Duration::from_millis(5));
            }
            ends.push(ChildEnd {
                process: c.name,
                pid: c.child.id(),
                how,
                status: status_text(status),
            });
            let success = status.is_some_and(|s| s.success());
            let lines = c.stdout_lines.iter().rev();
            let found = if c.role == Role::Logger {
                let r = lines
                    .clone()
                    .find_map(|l| serde_json::from_str::<LoggerReport>(l).ok());
                let found = r.is_some();
                logger = r.filter(|_| success);
                found
            } else {
                let r = lines
                    .clone()
                    .find_map(|l| serde_json::from_str::<ProcessReport>(l).ok());
                let found = r.is_some();
                reports.extend(r.filter(|_| success));
                found
            };
            // Deaths and kills are reported by the caller, with their circumstances.
            if matches!(how, How::Stopped | How::Terminated) && !(success && found) {
                problems.push(format!(
                    "{} exited with {} and no report{}",
                    c.name,
                    status_text(status),
                    tail(&c.stderr_lines, c.name)
                ));
            }
        }
        (ends, reports, logger, problems)
    }
}

fn tail(lines: &[String], name: &str) -> String {
    lines
        .iter()
        .rev()
        .take(8)
        .rev()
        .map(|l| format!("\n  {name}: {l}"))
        .collect()
}

impl Drop for Children {
    fn drop(&mut self) {
        if self.procs.iter().any(ChildProc::running) {
            self.stop_io(None, Duration::ZERO, &mut || {});
            self.stop_rest(None, Duration::ZERO, &mut || {});
        }
    }
}
