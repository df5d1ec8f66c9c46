//! The report a process prints as one JSON line on stdout when it stops.

use crane_tick::{SchedPolicy, TimingSummary};
use serde::{Deserialize, Serialize};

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
    /// I/O: ticks on which the device failed with a retryable error that the loop rode
    /// out, zero force on that tick (`crate::fault`, at most
    /// [`MAX_RETRYABLE_IN_A_ROW`](crate::fault::MAX_RETRYABLE_IN_A_ROW) in a row).
    #[serde(default)]
    pub device_retries: u64,
    /// I/O, lockstep: ticks held until a logger had caught up (`crate::io::pace`).
    #[serde(default)]
    pub logger_waits: u64,
    /// Dead processes' iceoryx2 resources removed at start-up.
    pub cleaned_up: u64,
    /// Timing distributions, ns.
    pub timing: TimingSummary,
}

impl ProcessReport {
    /// The report of a loop that is not the I/O process: the I/O-only counters
    /// (`waiting`, `late`, `rejected`, `safe`, `stale`, `device_retries`) are zero.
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
            device_retries: 0,
            logger_waits: 0,
            cleaned_up,
            timing,
        }
    }

    /// One JSON line (no newline).
    pub fn to_json_line(&self) -> String {
        serde_json::to_string(self).unwrap_or_else(|e| format!("{{\"error\":\"{e}\"}}"))
    }
}
