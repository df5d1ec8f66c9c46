//! What every process loop shares: errors, the real-time set-up from config, the
//! report printed at exit, and the status sample published on request.

use crane_config::ProcessRealtime;
use crane_ipc::{IpcError, PercentilesNs, PortError, StatusSample, policy};
use crane_ipc::{ProcessKind, RequestKind};
use crane_tick::{
    Percentiles, RealtimeConfig, RealtimeError, RealtimeGrant, SchedPolicy, TimingStats,
    TimingSummary,
};
use serde::{Deserialize, Serialize};

/// Why a process loop stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    /// Opening the channels failed.
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// Real time was required and refused.
    #[error(transparent)]
    Realtime(#[from] RealtimeError),
    /// A channel failed in the loop.
    #[error(transparent)]
    Port(#[from] PortError),
    /// The I/O device failed.
    #[error("I/O device: {0}")]
    Device(String),
    /// The controller could not be built from the configuration.
    #[error("{0}")]
    Config(String),
    /// A file could not be created or written (the logger).
    #[error("{0}")]
    Io(String),
}

/// The `crane-tick` settings of a process's `[runtime.*]` table.
pub fn realtime_config(p: &ProcessRealtime) -> RealtimeConfig {
    RealtimeConfig {
        priority: p.priority,
        require_realtime: p.require_realtime,
        lock_memory: p.lock_memory,
        prefault_stack_bytes: p.prefault_stack_kib as usize * 1024,
        cpu: p.cpu.map(|c| c as usize),
        pm_qos: p.pm_qos,
    }
}

/// What a process prints as one JSON line on stdout when it stops, and what
/// `cranectl run` and `bench` read.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProcessReport {
    /// `crane-sim`, `crane-controller`, ...
    pub process: String,
    /// The scheduling it obtained (or "lockstep: SCHED_OTHER").
    pub scheduling: String,
    /// The policy read back from the kernel.
    pub policy: SchedPolicy,
    /// Ticks run (I/O process) or control steps (controller).
    pub ticks: u64,
    /// Deadlines missed because a tick ran past the next one.
    pub overruns: u64,
    /// I/O: ticks with no fresh command after the first one came (zero force held).
    /// Controller: sensor samples it never saw (gaps in `seq`).
    pub missed: u64,
    /// I/O: ticks before the first command arrived (zero force held).
    pub waiting: u64,
    /// I/O: ticks whose own command was not in within the budget, so the previous
    /// (still fresh) command was applied: a one-tick delay, not a miss.
    pub late: u64,
    /// I/O: commands refused because their force was not finite or over the limit.
    pub rejected: u64,
    /// I/O: ticks the output was held in its safe state by the supervisor's verdict
    /// (tripped, missing or stale) or a hardware stop input.
    pub safe: u64,
    /// I/O: ticks that held zero force because of the wall clock: decided more than
    /// `runtime.max_tick_lateness_ms` after their deadline, or with a command published
    /// more than `runtime.max_answer_age_ms` ago (a stalled I/O process resuming).
    #[serde(default)]
    pub stale: u64,
    /// Dead processes' iceoryx2 resources removed at start-up.
    pub cleaned_up: u64,
    /// Timing distributions, ns.
    pub timing: TimingSummary,
}

impl ProcessReport {
    /// The report of a loop that is not the I/O process: the I/O-only counters
    /// (`waiting`, `late`, `rejected`, `safe`, `stale`) are zero.
    pub fn of_loop(
        process: &str,
        (policy, scheduling): (SchedPolicy, String),
        ticks: u64,
        overruns: u64,
        missed: u64,
        cleaned_up: u64,
        timing: TimingSummary,
    ) -> Self {
        ProcessReport {
            process: process.to_string(),
            scheduling,
            policy,
            ticks,
            overruns,
            missed,
            waiting: 0,
            late: 0,
            rejected: 0,
            safe: 0,
            stale: 0,
            cleaned_up,
            timing,
        }
    }

    /// One JSON line (no newline).
    pub fn to_json_line(&self) -> String {
        serde_json::to_string(self).unwrap_or_else(|e| format!("{{\"error\":\"{e}\"}}"))
    }
}

/// The policy and its description for a report.
pub fn scheduling(grant: Option<&RealtimeGrant>) -> (SchedPolicy, String) {
    match grant {
        Some(g) => (g.policy, g.to_string()),
        None => (
            crane_tick::current_policy(),
            "lockstep: SCHED_OTHER, not real time".to_string(),
        ),
    }
}

fn percentiles(p: &Percentiles) -> PercentilesNs {
    PercentilesNs {
        count: p.count,
        p50_ns: p.p50_ns,
        p99_ns: p.p99_ns,
        p999_ns: p.p999_ns,
        max_ns: p.max_ns,
    }
}

/// The counters of a loop, for the status sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Counters {
    /// See [`ProcessReport::ticks`].
    pub ticks: u64,
    /// See [`ProcessReport::overruns`].
    pub overruns: u64,
    /// See [`ProcessReport::missed`].
    pub missed: u64,
}

/// A status sample from the loop's counters and timing (computing the percentiles
/// walks the histograms: done on request only, never every tick).
pub fn status_sample(
    process: ProcessKind,
    policy_now: SchedPolicy,
    counters: Counters,
    stats: &TimingStats,
) -> StatusSample {
    let t = stats.summary();
    let (policy, priority) = match policy_now {
        SchedPolicy::Fifo { priority } | SchedPolicy::RoundRobin { priority } => {
            (policy::FIFO, u32::from(priority))
        }
        _ => (policy::OTHER, 0),
    };
    StatusSample {
        process: process.code(),
        pid: std::process::id(),
        stamp_ns: crane_tick::monotonic_ns(),
        ticks: counters.ticks,
        overruns: counters.overruns,
        missed: counters.missed,
        policy,
        priority,
        lateness: percentiles(&t.lateness),
        compute: percentiles(&t.compute),
        latency: percentiles(&t.latency),
    }
}

/// The operator requests addressed to one process since the last look.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Requests {
    /// `start` (lockstep).
    pub start: bool,
    /// `stop`.
    pub stop: bool,
    /// `report`.
    pub report: bool,
    /// `estop` (the supervisor).
    pub estop: bool,
    /// `reset` (the supervisor).
    pub reset: bool,
    /// `recover` (the supervisor).
    pub recover: bool,
}

impl Requests {
    /// Note one request for `me`; requests for other processes and codes this build
    /// does not know are ignored.
    pub fn note(&mut self, q: &crane_ipc::RequestSample, me: ProcessKind) {
        if !q.is_for(me) {
            return;
        }
        match q.kind() {
            Ok(RequestKind::Start) => self.start = true,
            Ok(RequestKind::Stop) => self.stop = true,
            Ok(RequestKind::Report) => self.report = true,
            Ok(RequestKind::Estop) => self.estop = true,
            Ok(RequestKind::Reset) => self.reset = true,
            Ok(RequestKind::Recover) => self.recover = true,
            Err(_) => {}
        }
    }
}

/// Read the waiting requests for `me` (requests for every process included).
#[inline]
pub fn requests(
    subscriber: &crane_ipc::Sub<crane_ipc::RequestSample>,
    me: ProcessKind,
) -> Result<Requests, NodeError> {
    let mut r = Requests::default();
    subscriber.drain(|q| r.note(&q, me))?;
    Ok(r)
}

/// Join the rig `prefix` as `process`, logging what dead processes left behind and
/// was removed.
pub fn join(
    prefix: &str,
    process: &str,
) -> Result<(crane_ipc::Rig, crane_ipc::Cleanup), NodeError> {
    let (rig, cleanup) = crane_ipc::Rig::open(prefix, process)?;
    if cleanup.removed > 0 || cleanup.failed > 0 {
        tracing::warn!(
            removed = cleanup.removed,
            failed = cleanup.failed,
            "removed the iceoryx2 resources of dead processes"
        );
    }
    Ok((rig, cleanup))
}
