//! The real-time preflight a rig operator runs first (`cranectl doctor`).
//!
//! Each check reads the real system (files under /proc, /sys and /dev, rlimits,
//! capabilities, one short SCHED_FIFO trial, the iceoryx2 node registry) and gives one
//! [`Check`]: `ok`, `warn` or `FAIL`, the check name, what it found and, unless ok, a
//! concrete fix. A FAIL is what stops a process configured with
//! `require_realtime = true` from starting, or the rig from running at all; a missing
//! optimisation is a warn. The judging is kept in small pure functions, tested in the
//! module of each group of probes: `kernel` (preemption, SCHED_FIFO, mlockall, RT
//! throttling, priorities), `cpu` (governors, isolation, pinning, PM QoS) and
//! `ipc_state` (iceoryx2 directories and nodes). [`run`] returns the checks as data, a
//! [`Report`]; printing it is the caller's.

mod check;
mod cpu;
mod ipc_state;
mod kernel;

pub use check::{Check, Report, Status};

use crane_config::{ProcessRealtime, RuntimeConfig};
use std::path::Path;

/// How the doctor runs (cranectl's `doctor` flags, but the configuration, which
/// is given to [`run`] as loaded).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DoctorOptions {
    /// Remove the iceoryx2 resources left by dead processes.
    pub clean: bool,
}

/// The names of all checks, in report order.
pub const CHECK_NAMES: [&str; 11] = [
    "kernel_preempt",
    "sched_fifo",
    "mlockall",
    "rt_throttling",
    "cpu_governor",
    "isolated_cpus",
    "cpu_pinning",
    "pm_qos",
    "iceoryx2_dirs",
    "iceoryx2_nodes",
    "priorities",
];

/// Run every check against this machine and the configuration's `runtime` table. The
/// iceoryx2 checks use the iceoryx2 configuration in use in this process.
pub fn run(runtime: &RuntimeConfig, options: &DoctorOptions) -> Report {
    let checks = vec![
        kernel::check_kernel_preempt(),
        kernel::check_sched_fifo(runtime),
        kernel::check_mlockall(runtime),
        kernel::check_rt_throttling(),
        cpu::check_cpu_governor(),
        cpu::check_isolated_cpus(runtime),
        cpu::check_cpu_pinning(runtime),
        cpu::check_pm_qos(runtime),
        ipc_state::check_iceoryx2_dirs(),
        ipc_state::check_iceoryx2_nodes(options.clean),
        kernel::check_priorities(runtime),
    ];
    debug_assert!(
        checks
            .iter()
            .map(|c| c.name)
            .eq(CHECK_NAMES.iter().copied())
    );
    Report { checks }
}

/// A file's content without the surrounding whitespace; `None` if it cannot be read
/// (a probe then reports what is missing instead of failing).
fn read_trimmed(path: impl AsRef<Path>) -> Option<String> {
    std::fs::read_to_string(path)
        .ok()
        .map(|s| s.trim().to_string())
}

/// The real-time processes, by the name the report and the configuration use.
fn processes(rt: &RuntimeConfig) -> [(&'static str, &ProcessRealtime); 3] {
    [
        ("io", &rt.io),
        ("controller", &rt.controller),
        ("supervisor", &rt.supervisor),
    ]
}
