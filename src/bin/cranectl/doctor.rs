//! `cranectl doctor`: the real-time preflight a rig operator runs first.
//!
//! Each check reads the real system (files under /proc, /sys and /dev, rlimits,
//! capabilities, one short SCHED_FIFO trial, the iceoryx2 node registry) and prints one
//! line: `ok`, `warn` or `FAIL`, the check name, what it found and, unless ok, a
//! concrete fix. A FAIL is what stops a process configured with
//! `require_realtime = true` from starting, or the rig from running at all; a missing
//! optimisation is a warn. The parsing is kept in small pure functions, tested below.

use crate::Failure;
use crate::cli::DoctorArgs;
use crane_config::{ProcessRealtime, RuntimeConfig};
use crane_tick::{format_cpu_list, parse_cpu_list};
use serde::Serialize;
use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// RLIMIT_MEMLOCK from which mlockall of a crane process is taken as safe.
const MEMLOCK_ENOUGH: u64 = 256 * 1024 * 1024;
/// Bit of CAP_IPC_LOCK in the capability sets of /proc/self/status.
const CAP_IPC_LOCK: u32 = 14;
/// Bit of CAP_SYS_NICE in the capability sets of /proc/self/status.
const CAP_SYS_NICE: u32 = 23;

/// The verdict of one check.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    /// Nothing to do.
    Ok,
    /// A missing optimisation: the rig runs, with worse timing.
    Warn,
    /// A process with `require_realtime = true`, or the rig as a whole, cannot start.
    Fail,
}

impl Status {
    fn label(self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::Warn => "warn",
            Status::Fail => "FAIL",
        }
    }
}

/// One line of the report.
#[derive(Debug, Clone, Serialize)]
pub struct Check {
    /// Stable name of the check (also the JSON key `name`).
    pub name: &'static str,
    /// The verdict.
    pub status: Status,
    /// What was found on this machine.
    pub found: String,
    /// What to do about it (none when ok).
    pub fix: Option<String>,
}

impl Check {
    fn ok(name: &'static str, found: impl Into<String>) -> Check {
        Check {
            name,
            status: Status::Ok,
            found: found.into(),
            fix: None,
        }
    }

    fn warn(name: &'static str, found: impl Into<String>, fix: impl Into<String>) -> Check {
        Check {
            name,
            status: Status::Warn,
            found: found.into(),
            fix: Some(fix.into()),
        }
    }

    fn fail(name: &'static str, found: impl Into<String>, fix: impl Into<String>) -> Check {
        Check {
            name,
            status: Status::Fail,
            found: found.into(),
            fix: Some(fix.into()),
        }
    }

    /// Warn, or FAIL when `fatal`.
    fn warn_or_fail(
        name: &'static str,
        fatal: bool,
        found: impl Into<String>,
        fix: impl Into<String>,
    ) -> Check {
        if fatal {
            Check::fail(name, found, fix)
        } else {
            Check::warn(name, found, fix)
        }
    }

    fn line(&self) -> String {
        let mut s = format!(
            "{:<4} {:<14} {}",
            self.status.label(),
            self.name,
            self.found
        );
        if let Some(fix) = &self.fix {
            let _ = write!(s, "; fix: {fix}");
        }
        s
    }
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

/// Run every check, print the report, fail (exit 1) if any check failed.
pub fn run(args: &DoctorArgs) -> Result<(), Failure> {
    let config = crate::load(args.config.as_deref())?;
    let rt = &config.runtime;
    // iceoryx2 logs to stderr; the report says what matters.
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);

    let checks = vec![
        check_kernel_preempt(),
        check_sched_fifo(rt),
        check_mlockall(rt),
        check_rt_throttling(),
        check_cpu_governor(),
        check_isolated_cpus(rt),
        check_cpu_pinning(rt),
        check_pm_qos(rt),
        check_iceoryx2_dirs(),
        check_iceoryx2_nodes(args.clean),
        check_priorities(rt),
    ];
    debug_assert!(
        checks
            .iter()
            .map(|c| c.name)
            .eq(CHECK_NAMES.iter().copied())
    );

    let failed = checks.iter().filter(|c| c.status == Status::Fail).count();
    let warned = checks.iter().filter(|c| c.status == Status::Warn).count();
    if args.json {
        let out = serde_json::json!({ "checks": checks, "failed": failed, "warned": warned });
        println!("{out}");
    } else {
        for c in &checks {
            println!("{}", c.line());
        }
    }
    match failed {
        0 => Ok(()),
        1 => Err(Failure::Runtime("1 check failed".into())),
        n => Err(Failure::Runtime(format!("{n} checks failed"))),
    }
}

// ---------------------------------------------------------------------------------------
// Reading the system

fn read_trimmed(path: impl AsRef<Path>) -> Option<String> {
    std::fs::read_to_string(path)
        .ok()
        .map(|s| s.trim().to_string())
}

fn processes(rt: &RuntimeConfig) -> [(&'static str, &ProcessRealtime); 3] {
    [
        ("io", &rt.io),
        ("controller", &rt.controller),
        ("supervisor", &rt.supervisor),
    ]
}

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
// 1. Kernel preemption model

/// The preemption model of the running kernel.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Preempt {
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
pub fn classify_preempt(realtime_flag: Option<&str>, version: &str) -> Preempt {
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
pub fn selected_mode(list: &str) -> Option<&str> {
    list.split_whitespace().find_map(|t| {
        t.strip_prefix('(')
            .and_then(|t| t.strip_suffix(')'))
            .or_else(|| t.strip_prefix('[').and_then(|t| t.strip_suffix(']')))
    })
}

/// The value of `preempt=` on a kernel command line.
pub fn cmdline_preempt(cmdline: &str) -> Option<&str> {
    cmdline
        .split_whitespace()
        .find_map(|t| t.strip_prefix("preempt="))
}

fn check_kernel_preempt() -> Check {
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
// 2. SCHED_FIFO

/// CapEff of /proc/self/status, a hexadecimal bit set.
pub fn parse_cap_eff(status: &str) -> Option<u64> {
    status.lines().find_map(|l| {
        l.strip_prefix("CapEff:")
            .and_then(|v| u64::from_str_radix(v.trim(), 16).ok())
    })
}

/// Whether capability `bit` is in the set.
pub fn has_cap(caps: u64, bit: u32) -> bool {
    caps >> bit & 1 == 1
}

/// An rlimit for the report: `unlimited` for RLIM_INFINITY, bytes in B/KiB/MiB/GiB.
pub fn format_rlimit(soft: Option<u64>, bytes: bool) -> String {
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

fn check_sched_fifo(rt: &RuntimeConfig) -> Check {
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
// 3. mlockall

/// Whether mlockall(MCL_CURRENT | MCL_FUTURE) of a crane process can be granted.
pub fn memlock_sufficient(soft: Option<u64>, cap_ipc_lock: bool) -> bool {
    cap_ipc_lock || soft.is_none_or(|v| v >= MEMLOCK_ENOUGH)
}

fn check_mlockall(rt: &RuntimeConfig) -> Check {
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
// 4. Real-time throttling

/// Judge /proc/sys/kernel/sched_rt_runtime_us (`period_us` from sched_rt_period_us).
pub fn classify_rt_runtime(runtime: &str, period_us: i64) -> Check {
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

fn check_rt_throttling() -> Check {
    let runtime = read_trimmed("/proc/sys/kernel/sched_rt_runtime_us").unwrap_or_default();
    let period = read_trimmed("/proc/sys/kernel/sched_rt_period_us")
        .and_then(|s| s.parse().ok())
        .unwrap_or(1_000_000);
    classify_rt_runtime(&runtime, period)
}

// ---------------------------------------------------------------------------------------
// 5. CPU frequency governor

/// Judge the scaling governors, one `(cpu, governor)` per CPU that exposes cpufreq.
pub fn classify_governors(governors: &[(usize, String)]) -> Check {
    const NAME: &str = "cpu_governor";
    if governors.is_empty() {
        return Check::ok(NAME, "not exposed (virtual machine or fixed clock)");
    }
    let mut by_gov: Vec<(&str, Vec<usize>)> = Vec::new();
    for (cpu, gov) in governors {
        match by_gov.iter_mut().find(|(g, _)| g == gov) {
            Some((_, cpus)) => cpus.push(*cpu),
            None => by_gov.push((gov, vec![*cpu])),
        }
    }
    let found = by_gov
        .iter()
        .map(|(g, cpus)| format!("{g} on CPU {}", format_cpu_list(cpus)))
        .collect::<Vec<_>>()
        .join(", ");
    if by_gov.iter().all(|(g, _)| *g == "performance") {
        Check::ok(NAME, found)
    } else {
        Check::warn(
            NAME,
            format!("{found}: frequency changes add latency"),
            "cpupower frequency-set -g performance",
        )
    }
}

fn check_cpu_governor() -> Check {
    let mut governors = Vec::new();
    if let Ok(dir) = std::fs::read_dir("/sys/devices/system/cpu") {
        for entry in dir.flatten() {
            let name = entry.file_name();
            let Some(cpu) = name
                .to_str()
                .and_then(|n| n.strip_prefix("cpu"))
                .and_then(|n| n.parse::<usize>().ok())
            else {
                continue;
            };
            if let Some(gov) = read_trimmed(entry.path().join("cpufreq/scaling_governor")) {
                governors.push((cpu, gov));
            }
        }
    }
    governors.sort();
    classify_governors(&governors)
}

// ---------------------------------------------------------------------------------------
// 6. Isolated CPUs and pinning

fn read_cpu_list(path: &str) -> Vec<usize> {
    read_trimmed(path)
        .and_then(|s| parse_cpu_list(&s).ok())
        .unwrap_or_default()
}

fn pinned(rt: &RuntimeConfig) -> Vec<(&'static str, usize)> {
    processes(rt)
        .iter()
        .filter_map(|(n, p)| p.cpu.map(|c| (*n, c as usize)))
        .collect()
}

/// Judge the isolated CPUs against the pinned tick threads.
pub fn classify_isolation(
    isolated: &[usize],
    nohz_full: &[usize],
    pinned: &[(&str, usize)],
) -> Check {
    const NAME: &str = "isolated_cpus";
    let found = format!(
        "isolated {}, nohz_full {}",
        format_cpu_list(isolated),
        format_cpu_list(nohz_full)
    );
    if isolated.is_empty() {
        return Check::warn(
            NAME,
            format!("{found}: the tick shares its CPU with everything else"),
            "isolcpus=1 nohz_full=1 rcu_nocbs=1 on the kernel command line, and runtime.io.cpu = 1",
        );
    }
    let on_isolated: Vec<String> = pinned
        .iter()
        .filter(|(_, c)| isolated.contains(c))
        .map(|(n, c)| format!("{n} on CPU {c}"))
        .collect();
    if on_isolated.is_empty() {
        return Check::warn(
            NAME,
            format!("{found}, but no tick thread is pinned to an isolated CPU"),
            format!("runtime.io.cpu = {} in the configuration", isolated[0]),
        );
    }
    Check::ok(NAME, format!("{found}; {}", on_isolated.join(", ")))
}

/// Judge the pinned CPUs against the online ones.
pub fn classify_pinning(online: &[usize], pinned: &[(&str, usize)]) -> Check {
    const NAME: &str = "cpu_pinning";
    if pinned.is_empty() {
        return Check::ok(
            NAME,
            format!(
                "no tick thread pinned (runtime.*.cpu unset); online CPUs {}",
                format_cpu_list(online)
            ),
        );
    }
    let offline: Vec<String> = pinned
        .iter()
        .filter(|(_, c)| !online.contains(c))
        .map(|(n, c)| format!("runtime.{n}.cpu = {c}"))
        .collect();
    let online_list = format_cpu_list(online);
    if offline.is_empty() {
        let all = pinned
            .iter()
            .map(|(n, c)| format!("{n} on CPU {c}"))
            .collect::<Vec<_>>()
            .join(", ");
        return Check::ok(NAME, format!("{all}; online CPUs {online_list}"));
    }
    Check::fail(
        NAME,
        format!(
            "{} but the online CPUs are {online_list}: pinning fails",
            offline.join(", ")
        ),
        format!("set runtime.*.cpu to an online CPU ({online_list}) or remove it"),
    )
}

fn check_isolated_cpus(rt: &RuntimeConfig) -> Check {
    classify_isolation(
        &read_cpu_list("/sys/devices/system/cpu/isolated"),
        &read_cpu_list("/sys/devices/system/cpu/nohz_full"),
        &pinned(rt),
    )
}

fn check_cpu_pinning(rt: &RuntimeConfig) -> Check {
    classify_pinning(
        &read_cpu_list("/sys/devices/system/cpu/online"),
        &pinned(rt),
    )
}

// ---------------------------------------------------------------------------------------
// 7. PM QoS

fn check_pm_qos(rt: &RuntimeConfig) -> Check {
    const NAME: &str = "pm_qos";
    const DEV: &str = "/dev/cpu_dma_latency";
    let users: Vec<&str> = processes(rt)
        .iter()
        .filter(|(_, p)| p.pm_qos)
        .map(|(n, _)| *n)
        .collect();
    if users.is_empty() {
        return Check::warn(
            NAME,
            "pm_qos = false for every process: deep C-states add wake-up latency",
            "runtime.io.pm_qos = true (and controller, supervisor) in the configuration",
        );
    }
    // Opened and closed at once: the request it makes lives only while it is open.
    match std::fs::OpenOptions::new().write(true).open(DEV) {
        Ok(_) => Check::ok(
            NAME,
            format!(
                "{DEV} writable ({} hold it at 0 while running)",
                users.join(", ")
            ),
        ),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Check::warn(
            NAME,
            format!("{DEV} missing: C-state exit latency is not held down"),
            "use a kernel with CONFIG_CPU_IDLE and PM QoS (every Debian kernel), or \
             intel_idle.max_cstate=1 on the kernel command line",
        ),
        Err(e) => Check::warn(
            NAME,
            format!("{DEV} not writable ({e}): C-state exit latency is not held down"),
            "run the rig as root, or a udev rule KERNEL==\"cpu_dma_latency\", \
             GROUP=\"crane\", MODE=\"0660\" for the crane user",
        ),
    }
}

// ---------------------------------------------------------------------------------------
// 8. iceoryx2 state

/// Create `dir` if missing, then create and remove a probe file in it.
fn probe_writable(dir: &Path, create: bool) -> Result<bool, String> {
    let mut created = false;
    if create && !dir.exists() {
        std::fs::create_dir_all(dir).map_err(|e| format!("cannot create: {e}"))?;
        created = true;
    }
    let probe = dir.join(format!(".cranectl-doctor-{}", std::process::id()));
    std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&probe)
        .map_err(|e| format!("not writable: {e}"))?;
    std::fs::remove_file(&probe).map_err(|e| format!("probe not removable: {e}"))?;
    Ok(created)
}

fn iceoryx2_root() -> PathBuf {
    let config = iceoryx2::prelude::Config::global_config();
    PathBuf::from(config.global.root_path().to_string())
}

fn check_iceoryx2_dirs() -> Check {
    const NAME: &str = "iceoryx2_dirs";
    let root = iceoryx2_root();
    let shm = Path::new("/dev/shm");
    let mut found = Vec::new();
    let mut fixes = Vec::new();
    match probe_writable(shm, false) {
        Ok(_) => found.push(format!("{} writable", shm.display())),
        Err(e) => {
            found.push(format!("{} {e}", shm.display()));
            fixes.push("mount -t tmpfs -o mode=1777 tmpfs /dev/shm".to_string());
        }
    }
    match probe_writable(&root, true) {
        Ok(created) => found.push(format!(
            "{} writable{}",
            root.display(),
            if created { " (created)" } else { "" }
        )),
        Err(e) => {
            found.push(format!("{} {e}", root.display()));
            fixes.push(format!(
                "run the rig as the owner of {0}, or remove {0} and let the rig's user create it",
                root.display()
            ));
        }
    }
    if fixes.is_empty() {
        Check::ok(NAME, found.join(", "))
    } else {
        Check::fail(
            NAME,
            format!("{}: no process can open a channel", found.join(", ")),
            fixes.join("; "),
        )
    }
}

/// What the iceoryx2 node registry holds.
#[derive(Debug, Default, Clone, PartialEq, Eq)]
pub struct NodeCensus {
    /// Nodes of running processes, described as `name (pid N)`.
    pub alive: Vec<String>,
    /// Nodes of dead processes still holding resources (after --clean: not removed).
    pub dead: usize,
    /// Dead nodes whose resources --clean removed.
    pub removed: usize,
    /// Dead nodes --clean could not remove, with the reason.
    pub clean_errors: Vec<String>,
    /// Nodes this user may not inspect.
    pub inaccessible: usize,
    /// Nodes in an undefined (corrupted) state.
    pub undefined: usize,
}

/// Judge the node census.
pub fn classify_nodes(census: &NodeCensus, clean: bool) -> Check {
    const NAME: &str = "iceoryx2_nodes";
    let mut found = format!("{} alive", census.alive.len());
    if !census.alive.is_empty() {
        let _ = write!(found, " ({})", census.alive.join(", "));
    }
    let _ = write!(found, ", {} dead", census.dead);
    if clean {
        let _ = write!(found, ", {} removed by --clean", census.removed);
    }
    if !census.clean_errors.is_empty() {
        let _ = write!(found, " (not removed: {})", census.clean_errors.join(", "));
    }
    if census.inaccessible > 0 {
        let _ = write!(found, ", {} inaccessible", census.inaccessible);
    }
    if census.undefined > 0 {
        let _ = write!(found, ", {} undefined", census.undefined);
    }
    let mut fixes = Vec::new();
    if census.dead > 0 {
        fixes.push(if clean {
            "stop the rig and run cranectl doctor --clean as root".to_string()
        } else {
            "cranectl doctor --clean".to_string()
        });
    }
    if census.inaccessible > 0 {
        fixes.push("run cranectl doctor as the rig's user or as root".to_string());
    }
    if census.undefined > 0 {
        fixes.push(
            "stop every crane process, then remove the iceoryx2 directory and /dev/shm/iox2_*"
                .to_string(),
        );
    }
    if fixes.is_empty() {
        Check::ok(NAME, found)
    } else {
        Check::warn(NAME, found, fixes.join("; "))
    }
}

fn node_census(clean: bool) -> Result<NodeCensus, String> {
    use iceoryx2::node::{NodeCleanupFailure, NodeView};
    use iceoryx2::prelude::{CallbackProgression, Config, Node, NodeState, ipc};
    let mut census = NodeCensus::default();
    Node::<ipc::Service>::list(Config::global_config(), |state| {
        match state {
            NodeState::Alive(view) => census.alive.push(match view.details() {
                Some(d) => format!("{} pid {}", d.executable(), d.process_id()),
                None => "? pid ?".to_string(),
            }),
            NodeState::Dead(view) if clean => match view.try_remove_stale_resources() {
                Ok(()) | Err(NodeCleanupFailure::ResourcesAlreadyCleanedUp) => census.removed += 1,
                Err(e) => {
                    census.dead += 1;
                    census.clean_errors.push(format!("{e:?}"));
                }
            },
            NodeState::Dead(_) => census.dead += 1,
            NodeState::Inaccessible(_) => census.inaccessible += 1,
            NodeState::Undefined(_) => census.undefined += 1,
        }
        CallbackProgression::Continue
    })
    .map_err(|e| e.to_string())?;
    Ok(census)
}

fn check_iceoryx2_nodes(clean: bool) -> Check {
    match node_census(clean) {
        Ok(census) => classify_nodes(&census, clean),
        Err(e) => Check::warn(
            "iceoryx2_nodes",
            format!(
                "cannot list the nodes under {} ({e})",
                iceoryx2_root().display()
            ),
            "make the iceoryx2 directory readable (see iceoryx2_dirs)",
        ),
    }
}

// ---------------------------------------------------------------------------------------
// 9. Configured priorities

/// io above supervisor above controller: the I/O tick must preempt everything, and the
/// supervisor must be able to stop a runaway controller.
pub fn classify_priorities(io: u8, supervisor: u8, controller: u8) -> Check {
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

fn check_priorities(rt: &RuntimeConfig) -> Check {
    classify_priorities(
        rt.io.priority,
        rt.supervisor.priority,
        rt.controller.priority,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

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
    fn governor_lists() {
        assert_eq!(classify_governors(&[]).status, Status::Ok);
        assert!(classify_governors(&[]).found.contains("not exposed"));
        let perf = classify_governors(&[(0, "performance".into()), (1, "performance".into())]);
        assert_eq!(perf.status, Status::Ok);
        assert_eq!(perf.found, "performance on CPU 0-1");
        let mixed = classify_governors(&[
            (0, "powersave".into()),
            (1, "powersave".into()),
            (2, "performance".into()),
            (3, "powersave".into()),
        ]);
        assert_eq!(mixed.status, Status::Warn);
        assert!(
            mixed
                .found
                .starts_with("powersave on CPU 0-1,3, performance on CPU 2"),
            "{}",
            mixed.found
        );
        assert_eq!(
            mixed.fix.as_deref(),
            Some("cpupower frequency-set -g performance")
        );
    }

    #[test]
    fn cpu_lists() {}

    #[test]
    fn isolation_and_pinning() {
        let none = classify_isolation(&[], &[], &[]);
        assert_eq!(none.status, Status::Warn);
        assert!(
            none.fix
                .unwrap()
                .starts_with("isolcpus=1 nohz_full=1 rcu_nocbs=1")
        );
        assert_eq!(
            classify_isolation(&[1], &[1], &[("controller", 0)]).status,
            Status::Warn
        );
        assert_eq!(
            classify_isolation(&[1], &[1], &[("io", 1)]).status,
            Status::Ok
        );
        assert_eq!(classify_pinning(&[0, 1], &[]).status, Status::Ok);
        assert_eq!(classify_pinning(&[0, 1], &[("io", 1)]).status, Status::Ok);
        let offline = classify_pinning(&[0, 1], &[("io", 1), ("controller", 3)]);
        assert_eq!(offline.status, Status::Fail);
        assert!(offline.found.contains("runtime.controller.cpu = 3"));
    }

    #[test]
    fn node_census_verdicts() {
        let clean = NodeCensus::default();
        assert_eq!(classify_nodes(&clean, false).status, Status::Ok);
        let dead = NodeCensus {
            alive: vec!["crane-sim pid 7".into()],
            dead: 2,
            ..NodeCensus::default()
        };
        let c = classify_nodes(&dead, false);
        assert_eq!(c.status, Status::Warn);
        assert_eq!(c.found, "1 alive (crane-sim pid 7), 2 dead");
        assert_eq!(c.fix.as_deref(), Some("cranectl doctor --clean"));
        let removed = NodeCensus {
            removed: 2,
            ..NodeCensus::default()
        };
        let c = classify_nodes(&removed, true);
        assert_eq!(c.status, Status::Ok);
        assert_eq!(c.found, "0 alive, 0 dead, 2 removed by --clean");
    }

    #[test]
    fn priority_order() {
        assert_eq!(classify_priorities(80, 75, 70).status, Status::Ok);
        let bad = classify_priorities(70, 75, 80);
        assert_eq!(bad.status, Status::Warn);
        assert!(bad.found.contains("io 70, supervisor 75, controller 80"));
        assert_eq!(classify_priorities(80, 80, 70).status, Status::Warn);
    }

    #[test]
    fn report_lines() {
        let ok = Check::ok("priorities", "fine");
        assert!(ok.line().starts_with("ok   priorities"));
        assert!(!ok.line().contains("fix:"));
        let fail = Check::fail("cpu_pinning", "offline", "pick another");
        assert!(fail.line().starts_with("FAIL cpu_pinning"));
        assert!(fail.line().ends_with("; fix: pick another"));
    }
}
