//! The status sample a loop publishes when an operator asks for a report.

use crane_ipc::{PercentilesNs, ProcessKind, StatusSample, policy};
use crane_tick::{Percentiles, SchedPolicy, TimingStats};

/// The counters of a loop, for the status sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Counters {
    /// See [`crate::ProcessReport::ticks`].
    pub ticks: u64,
    /// See [`crate::ProcessReport::overruns`].
    pub overruns: u64,
    /// See [`crate::ProcessReport::missed`].
    pub missed: u64,
}

impl Counters {
    /// The counters of a loop whose status reports no overruns (the supervisor, the
    /// controller, the logger: they answer samples rather than keep deadlines).
    pub fn without_overruns(ticks: u64, missed: u64) -> Self {
        Counters {
            ticks,
            overruns: 0,
            missed,
        }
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
