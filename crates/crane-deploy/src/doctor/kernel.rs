//! The kernel and scheduling probes: the preemption model, SCHED_FIFO (a short trial),
//! mlockall (RLIMIT_MEMLOCK and CAP_IPC_LOCK), RT throttling and the configured
//! priorities.

use super::{Check, processes, read_trimmed};
use crane_config::{ProcessRealtime, RuntimeConfig};
use std::collections::BTreeSet;

/// RLIMIT_MEMLOCK from which mlockall of a crane process is taken as safe.
const MEMLOCK_ENOUGH: u64 = 256 * 1024 * 1024;
/// Bit of CAP_IPC_LOCK in the capability sets of /proc/self/status.
const CAP_IPC_LOCK: u32 = 14;
/// Bit of CAP_SYS_NICE in the capability sets of /proc/self/status.
const CAP_SYS_NICE: u32 = 23;

/// Effective capabilities of this process, from /proc/self/status.
fn cap_eff() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| parse_cap_eff(&s))
        .unwrap_or(0)
}

/// A soft rlimit; `None` is RLIM_INFINITY, `Err` the rlimit could not be read.
fn soft_rlimit(resource: nix::sys::resource::Resource) -> Result<Option<u64>, String> {
    match nix::sys::resource::getrlimit(resource) {
        Ok((soft, _hard)) if soft == nix::sys::resource::RLIM_INFINITY => Ok(None),
        Ok((soft, _hard)) => Ok(Some(soft)),
        Err(e) => Err(e.to_string()),
    }
}

// ---------------------------------------------------------------------------------------
// Kernel preemption model

/// The preemption model of the running kernel.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Preempt {
    /// PREEMPT_RT: fully preemptible, threaded interrupts.
    Rt,
    /// PREEMPT_DYNAMIC: the model chosen at boot; the selected mode if known.
    Dynamic(Option<String>),
    /// CONFIG_PREEMPT (low-latency desktop), not RT.
    Full,
    /// No forced preemption (server or voluntary).
    None,
}

/// Classify from /sys/kernel/realtime (if present) and `uname -v`.
fn classify_preempt(realtime_flag: Option<&str>, version: &str) -> Preempt {
    if realtime_flag.map(str::trim) == Some("1") {
        return Preempt::Rt;
    }
    let has = |word: &str| version.split_whitespace().any(|t| t == word);
    if has("PREEMPT_RT") {
        Preempt::Rt
    } else if has("PREEMPT_DYNAMIC") {
        Preempt::Dynamic(None)
    } else if has("PREEMPT") {
        Preempt::Full
    } else {
        Preempt::None
    }
}

/// The selected entry of a kernel choice list such as `none voluntary (full) lazy`
/// (/sys/kernel/debug/sched/preempt) or `[none] voluntary full`.
fn selected_mode(list: &str) -> Option<&str> {
    list.split_whitespace().find_map(|t| {
        t.strip_prefix('(')
            .and_then(|t| t.strip_suffix(')'))
            .or_else(|| t.strip_prefix('[').and_then(|t| t.strip_suffix(']')))
    })
}

/// The value of `preempt=` on a kernel command line.
fn cmdline_preempt(cmdline: &str) -> Option<&str> {
    cmdline
        .split_whitespace()
        .find_map(|t| t.strip_prefix("preempt="))
}

pub(super) fn check_kernel_preempt() -> Check {
    const NAME: &str = "kernel_preempt";
    const FIX: &str = "install a PREEMPT_RT kernel (Debian: linux-image-rt-amd64) and boot it";
    let realtime = read_trimmed("/sys/kernel/realtime");
    let version = nix::sys::utsname::uname()
        .ok()
        .map(|u| u.version().to_string_lossy().into_owned())
        .or_else(|| read_trimmed("/proc/sys/kernel/version"))
        .unwrap_or_default();
    let model = match classify_preempt(realtime.as_deref(), &version) {
        Preempt::Dynamic(_) => {
            let debug = read_trimmed("/sys/kernel/debug/sched/preempt");
            let cmdline = read_trimmed("/proc/cmdline");
            let mode = debug
                .as_deref()
                .and_then(selected_mode)
                .or_else(|| cmdline.as_deref().and_then(cmdline_preempt))
                .map(str::to_string);
            Preempt::Dynamic(mode)
        }
        other => other,
    };
    match model {
        Preempt::Rt => Check::ok(NAME, format!("PREEMPT_RT ({version})")),
        Preempt::Dynamic(mode) => {
            let mode = mode.map_or("mode not readable (no debugfs)".to_string(), |m| {
                format!("mode {m}")
            });
            Check::warn(
                NAME,
                format!("PREEMPT_DYNAMIC, {mode}, not PREEMPT_RT ({version})"),
                FIX,
            )
        }
        Preempt::Full => Check::warn(NAME, format!("PREEMPT, not PREEMPT_RT ({version})"), FIX),
        Preempt::None => Check::warn(
            NAME,
            format!("no forced preemption, not PREEMPT_RT ({version})"),
            FIX,
        ),
    }
}

// ---------------------------------------------------------------------------------------
// SCHED_FIFO

/// CapEff of /proc/self/status, a hexadecimal bit set.
fn parse_cap_eff(status: &str) -> Option<u64> {
    status.lines().find_map(|l| {
        l.strip_prefix("CapEff:")
            .and_then(|v| u64::from_str_radix(v.trim(), 16).ok())
    })
}

/// Whether capability `bit` is in the set.
fn has_cap(caps: u64, bit: u32) -> bool {
    caps >> bit & 1 == 1
}

/// An rlimit for the report: `unlimited` for RLIM_INFINITY, bytes in B/KiB/MiB/GiB.
fn format_rlimit(soft: Option<u64>, bytes: bool) -> String {
    match soft {
        None => "unlimited".to_string(),
        Some(v) if !bytes => v.to_string(),
        Some(v) => {
            const UNITS: [(u64, &str); 3] = [(1 << 30, "GiB"), (1 << 20, "MiB"), (1 << 10, "KiB")];
            UNITS
                .iter()
                .find(|(size, _)| v >= *size && v % size == 0)
                .map_or(format!("{v} B"), |(size, unit)| {
                    format!("{} {unit}", v / size)
                })
        }
    }
}

/// Set SCHED_FIFO at each priority in a short-lived thread, each time straight back to
/// SCHED_OTHER; the thread does nothing else and ends at once (it never runs at FIFO
/// longer than two system calls).
fn try_fifo(priorities: &[u8]) -> Vec<(u8, Result<(), String>)> {
    use thread_priority::{
        NormalThreadSchedulePolicy, RealtimeThreadSchedulePolicy, ThreadPriority,
        ThreadPriorityOsValue, ThreadPriorityValue, ThreadSchedulePolicy,
        set_thread_priority_and_policy, thread_native_id,
    };
    let priorities = priorities.to_vec();
    let trial = move || {
        let me = thread_native_id();
        let fifo = ThreadSchedulePolicy::Realtime(RealtimeThreadSchedulePolicy::Fifo);
        let other = ThreadSchedulePolicy::Normal(NormalThreadSchedulePolicy::Other);
        priorities
            .iter()
            .map(|&p| {
                let result = ThreadPriorityValue::try_from(p)
                    .map_err(|e| e.to_string())
                    .and_then(|v| {
                        set_thread_priority_and_policy(me, ThreadPriority::Crossplatform(v), fifo)
                            .map_err(|e| e.to_string())
                    });
                if result.is_ok() {
                    // Back to SCHED_OTHER, nice 0. Should the nice value fail, the policy
                    // is reverted already, and the thread ends right after.
                    let _ = set_thread_priority_and_policy(
                        me,
                        ThreadPriority::Os(ThreadPriorityOsValue::default()),
                        other,
                    );
                }
                (p, result)
            })
            .collect::<Vec<_>>()
    };
    match std::thread::Builder::new()
        .name("doctor-fifo".into())
        .spawn(trial)
    {
        Ok(handle) => handle.join().unwrap_or_else(|_| Vec::new()),
        Err(e) => vec![(1, Err(format!("cannot spawn the trial thread: {e}")))],
    }
}

pub(super) fn check_sched_fifo(rt: &RuntimeConfig) -> Check {
    const NAME: &str = "sched_fifo";
    let procs = processes(rt);
    let wanted: BTreeSet<u8> = std::iter::once(1)
        .chain(procs.iter().map(|(_, p)| p.priority))
        .collect();
    let max_prio = procs.iter().map(|(_, p)| p.priority).max().unwrap_or(1);
    let wanted: Vec<u8> = wanted.into_iter().collect();
    let results = try_fifo(&wanted);
    let granted = |p: u8| results.iter().any(|(q, r)| *q == p && r.is_ok());

    let euid = nix::unistd::geteuid().as_raw();
    let cap_nice = has_cap(cap_eff(), CAP_SYS_NICE);
    let rtprio = soft_rlimit(nix::sys::resource::Resource::RLIMIT_RTPRIO)
        .map_or_else(|e| format!("unreadable ({e})"), |v| format_rlimit(v, false));
    let rights = format!(
        "euid {euid}, CAP_SYS_NICE {}, RLIMIT_RTPRIO {rtprio}",
        if cap_nice { "yes" } else { "no" }
    );

    let refused: Vec<(&str, &ProcessRealtime)> = procs
        .iter()
        .filter(|(_, p)| !granted(p.priority))
        .copied()
        .collect();
    if refused.is_empty() {
        let tried = wanted
            .iter()
            .map(u8::to_string)
            .collect::<Vec<_>>()
            .join(", ");
        return Check::ok(
            NAME,
            format!("SCHED_FIFO granted at priorities {tried} ({rights})"),
        );
    }
    let error = results
        .iter()
        .find_map(|(p, r)| r.as_ref().err().map(|e| format!("priority {p}: {e}")))
        .unwrap_or_default();
    let who = refused
        .iter()
        .map(|(n, p)| format!("{n} {}", p.priority))
        .collect::<Vec<_>>()
        .join(", ");
    let fatal = refused.iter().any(|(_, p)| p.require_realtime);
    let limit = max_prio.max(90);
    Check::warn_or_fail(
        NAME,
        fatal,
        format!(
            "SCHED_FIFO refused for {who} ({error}; {rights}){}",
            if fatal {
                ", and require_realtime = true"
            } else {
                ": those processes run as SCHED_OTHER"
            }
        ),
        format!(
            "LimitRTPRIO={limit} in the systemd unit, or `@crane - rtprio {limit}` in \
             /etc/security/limits.conf (log in again)"
        ),
    )
}

// ---------------------------------------------------------------------------------------
// mlockall

/// Whether mlockall(MCL_CURRENT | MCL_FUTURE) of a crane process can be granted.
fn memlock_sufficient(soft: Option<u64>, cap_ipc_lock: bool) -> bool {
    cap_ipc_lock || soft.is_none_or(|v| v >= MEMLOCK_ENOUGH)
}

pub(super) fn check_mlockall(rt: &RuntimeConfig) -> Check {
    const NAME: &str = "mlockall";
    let cap = has_cap(cap_eff(), CAP_IPC_LOCK);
    let soft = soft_rlimit(nix::sys::resource::Resource::RLIMIT_MEMLOCK);
    let limit = match &soft {
        Ok(v) => format_rlimit(*v, true),
        Err(e) => format!("unreadable ({e})"),
    };
    let found = format!(
        "RLIMIT_MEMLOCK {limit}, CAP_IPC_LOCK {}",
        if cap { "yes" } else { "no" }
    );
    let enough = match soft {
        Ok(v) => memlock_sufficient(v, cap),
        Err(_) => cap,
    };
    let lockers: Vec<&str> = processes(rt)
        .iter()
        .filter(|(_, p)| p.lock_memory)
        .map(|(n, _)| *n)
        .collect();
    if enough {
        let how = if cap {
            "CAP_IPC_LOCK lifts the limit"
        } else {
            "enough"
        };
        return Check::ok(NAME, format!("{found}: {how}"));
    }
    if lockers.is_empty() {
        return Check::ok(
            NAME,
            format!("{found}: too low to lock, but no process has lock_memory = true"),
        );
    }
    let fatal = processes(rt)
        .iter()
        .any(|(_, p)| p.lock_memory && p.require_realtime);
    Check::warn_or_fail(
        NAME,
        fatal,
        format!(
            "{found}: below 256 MiB, mlockall of {} may fail{}",
            lockers.join(", "),
            if fatal {
                " and require_realtime = true"
            } else {
                " (page faults in the tick)"
            }
        ),
        "LimitMEMLOCK=infinity in the systemd unit, or `@crane - memlock unlimited` in \
         /etc/security/limits.conf (log in again)",
    )
}

// ---------------------------------------------------------------------------------------
// Real-time throttling

/// Judge /proc/sys/kernel/sched_rt_runtime_us (`period_us` from sched_rt_period_us).
fn classify_rt_runtime(runtime: &str, period_us: i64) -> Check {
    const NAME: &str = "rt_throttling";
    const DEFAULT_FIX: &str = "sysctl -w kernel.sched_rt_runtime_us=950000 (and in /etc/sysctl.d/)";
    let Ok(us) = runtime.trim().parse::<i64>() else {
        return Check::warn(
            NAME,
            format!("sched_rt_runtime_us unreadable ({:?})", runtime.trim()),
            "check /proc/sys/kernel/sched_rt_runtime_us",
        );
    };
    if us < 0 {
        return Check::warn(
            NAME,
            "sched_rt_runtime_us = -1: RT throttling off, a runaway FIFO loop can hang the machine",
            format!("{DEFAULT_FIX}; -1 only when every FIFO thread is pinned to an isolated core"),
        );
    }
    let idle_ms = (period_us - us).max(0) as f64 / 1000.0;
    if us < 900_000 {
        return Check::warn(
            NAME,
            format!(
                "sched_rt_runtime_us = {us} of {period_us}: all FIFO threads together are \
                 stopped for {idle_ms} ms per period, which can stall the tick"
            ),
            DEFAULT_FIX,
        );
    }
    Check::ok(
        NAME,
        format!(
            "sched_rt_runtime_us = {us} of {period_us}: a runaway FIFO loop is stopped for \
             {idle_ms} ms per period so the machine stays usable (a 1 ms tick needs far less)"
        ),
    )
}

pub(super) fn check_rt_throttling() -> Check {
    let runtime = read_trimmed("/proc/sys/kernel/sched_rt_runtime_us").unwrap_or_default();
    let period = read_trimmed("/proc/sys/kernel/sched_rt_period_us")
        .and_then(|s| s.parse().ok())
        .unwrap_or(1_000_000);
    classify_rt_runtime(&runtime, period)
}

// ---------------------------------------------------------------------------------------
// Configured priorities

/// io above supervisor above controller: the I/O tick must preempt everything, and the
/// supervisor must be able to stop a runaway controller.
fn classify_priorities(io: u8, supervisor: u8, controller: u8) -> Check {
    const NAME: &str = "priorities";
    let found = format!("io {io}, supervisor {supervisor}, controller {controller}");
    if io > supervisor && supervisor > controller {
        Check::ok(NAME, format!("{found}: io > supervisor > controller"))
    } else {
        Check::warn(
            NAME,
            format!("{found}: expected io > supervisor > controller"),
            "runtime.io.priority = 80, runtime.supervisor.priority = 75, \
             runtime.controller.priority = 70 (or any strictly decreasing values)",
        )
    }
}

pub(super) fn check_priorities(rt: &RuntimeConfig) -> Check {
    classify_priorities(
        rt.io.priority,
        rt.supervisor.priority,
        rt.controller.priority,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::doctor::Status;

    #[test]
    fn preempt_models_from_uname() {
        assert_eq!(classify_preempt(Some("1\n"), "#1 SMP"), Preempt::Rt);
        assert_eq!(
            classify_preempt(None, "#1 SMP PREEMPT_RT Debian 6.12.57-1"),
            Preempt::Rt
        );
        assert_eq!(
            classify_preempt(Some("0"), "#1 SMP PREEMPT_DYNAMIC @0"),
            Preempt::Dynamic(None)
        );
        assert_eq!(
            classify_preempt(None, "#1 SMP PREEMPT Tue Jan 1"),
            Preempt::Full
        );
        assert_eq!(classify_preempt(None, "#1 SMP Debian 6.1.0"), Preempt::None);
    }

    #[test]
    fn selected_preempt_mode() {
        assert_eq!(selected_mode("none voluntary (full) lazy"), Some("full"));
        assert_eq!(selected_mode("[none] voluntary full"), Some("none"));
        assert_eq!(selected_mode("none voluntary full"), None);
        assert_eq!(
            cmdline_preempt("BOOT_IMAGE=/vmlinuz root=/dev/sda1 preempt=full quiet"),
            Some("full")
        );
        assert_eq!(cmdline_preempt("root=/dev/sda1"), None);
    }

    #[test]
    fn capabilities() {
        let status = "Name:\tcat\nCapInh:\t0000000000000000\nCapEff:\t000001fffeffffff\n";
        let caps = parse_cap_eff(status).unwrap();
        assert!(has_cap(caps, CAP_SYS_NICE));
        assert!(has_cap(caps, CAP_IPC_LOCK));
        assert!(!has_cap(caps, 24));
        assert_eq!(parse_cap_eff("CapEff:\t0000000000000000\n"), Some(0));
        assert_eq!(parse_cap_eff("Name: x\n"), None);
    }

    #[test]
    fn rlimit_formatting() {
        assert_eq!(format_rlimit(None, true), "unlimited");
        assert_eq!(format_rlimit(None, false), "unlimited");
        assert_eq!(format_rlimit(Some(0), false), "0");
        assert_eq!(format_rlimit(Some(95), false), "95");
        assert_eq!(format_rlimit(Some(8 << 20), true), "8 MiB");
        assert_eq!(format_rlimit(Some(64 << 10), true), "64 KiB");
        assert_eq!(format_rlimit(Some(2 << 30), true), "2 GiB");
        assert_eq!(format_rlimit(Some(1000), true), "1000 B");
        assert_eq!(format_rlimit(Some(0), true), "0 B");
    }

    #[test]
    fn memlock_limits() {
        assert!(memlock_sufficient(None, false));
        assert!(memlock_sufficient(Some(256 << 20), false));
        assert!(!memlock_sufficient(Some(8 << 20), false));
        assert!(memlock_sufficient(Some(8 << 20), true));
    }

    #[test]
    fn rt_runtime_levels() {
        let default = classify_rt_runtime("950000\n", 1_000_000);
        assert_eq!(default.status, Status::Ok);
        assert!(default.found.contains("50 ms"), "{}", default.found);
        let off = classify_rt_runtime("-1", 1_000_000);
        assert_eq!(off.status, Status::Warn);
        assert!(off.found.contains("hang the machine"));
        assert_eq!(
            classify_rt_runtime("500000", 1_000_000).status,
            Status::Warn
        );
        assert_eq!(classify_rt_runtime("", 1_000_000).status, Status::Warn);
    }

    #[test]
    fn priority_order() {
        assert_eq!(classify_priorities(80, 75, 70).status, Status::Ok);
        let bad = classify_priorities(70, 75, 80);
        assert_eq!(bad.status, Status::Warn);
        assert!(bad.found.contains("io 70, supervisor 75, controller 80"));
        assert_eq!(classify_priorities(80, 80, 70).status, Status::Warn);
    }
}
