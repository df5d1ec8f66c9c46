//! Turning the calling thread into a real-time tick thread, and saying what was granted.
//!
//! [`enter_realtime`] applies, to the thread that calls it, in this order:
//!
//! 1. **CPU affinity** (`cpu`): `sched_setaffinity` of this thread to one CPU, so its
//!    caches stay warm and it never migrates in the middle of a tick.
//! 2. **`mlockall(MCL_CURRENT | MCL_FUTURE)`** (`lock_memory`): every page mapped now
//!    or later stays resident, so the tick path never takes a major page fault (swap,
//!    or a file-backed page of the binary evicted under memory pressure).
//! 3. **Stack pre-fault** (`prefault_stack_bytes`): touch that much of this thread's
//!    stack now. Stack pages are mapped on first touch; the first deep call in the
//!    tick path would otherwise take a minor fault (a few microseconds each) in the
//!    middle of a tick. With memory locked, the touched pages also stay resident.
//! 4. **`SCHED_FIFO`** at `priority` (1..=99): the thread preempts every normal thread
//!    on its CPU the moment its timer fires.
//! 5. **PM QoS** (`pm_qos`): open `/dev/cpu_dma_latency`, write a 0 µs latency target
//!    and keep the file open (closing it withdraws the request), as `cyclictest` does.
//!    Idle CPUs then stay out of deep C-states, whose exit latency otherwise lands on
//!    every wake-up; on the development VM this cuts the p99 of a cross-core wake-up
//!    from about 150 µs to about 30 µs.
//!
//! Steps 1, 2, 4 and 5 need privilege (root, or `CAP_SYS_NICE` / `RLIMIT_RTPRIO`,
//! `CAP_IPC_LOCK` / `RLIMIT_MEMLOCK`, access to the device). When one is refused the
//! message names the step, the errno and the fix. With `require_realtime` it is an
//! error ([`RealtimeError::Refused`]); without, it is a `tracing::warn!` with the same
//! text and the thread carries on without it (e.g. as `SCHED_OTHER`, unlocked): a
//! development run still works, and the [`RealtimeGrant`] says honestly what it got.
//! A configuration that is wrong everywhere (priority outside 1..=99, a CPU that is
//! not online) is always an error ([`RealtimeError::InvalidConfig`]).

use std::fmt;
use std::fs::{File, OpenOptions};
use std::io::Write;

use nix::errno::Errno;
use nix::sched::{CpuSet, sched_getaffinity, sched_setaffinity};
use nix::sys::mman::{MlockAllFlags, mlockall};
use nix::sys::resource::{RLIM_INFINITY, Resource, getrlimit};
use nix::unistd::{Pid, geteuid};
use serde::{Deserialize, Serialize};
use thread_priority::{
    RealtimeThreadSchedulePolicy, ThreadPriority, ThreadPriorityValue, ThreadSchedulePolicy,
    set_thread_priority_and_policy, thread_native_id, thread_schedule_policy_param,
};

/// The PM QoS device: a CPU wake-up latency request held while it is open.
pub const PM_QOS_DEVICE: &str = "/dev/cpu_dma_latency";
/// The latency target written to [`PM_QOS_DEVICE`], µs (0: no deep C-states).
pub const PM_QOS_TARGET_US: i32 = 0;
/// Largest accepted [`RealtimeConfig::prefault_stack_bytes`] (8 MiB, the usual
/// main-thread stack limit). The tick thread's stack must be larger than what is
/// pre-faulted: a thread spawned by `std` gets 2 MiB unless `stack_size` says more.
pub const MAX_PREFAULT_STACK_BYTES: usize = 8 << 20;

const ONLINE_CPUS_FILE: &str = "/sys/devices/system/cpu/online";

/// How to make the tick thread real-time; see the [module docs](self).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RealtimeConfig {
    /// `SCHED_FIFO` priority, 1..=99.
    pub priority: u8,
    /// Whether a refused step is an error (production) or a warning (development).
    pub require_realtime: bool,
    /// `mlockall(MCL_CURRENT | MCL_FUTURE)`.
    pub lock_memory: bool,
    /// Bytes of the calling thread's stack to touch now, at most
    /// [`MAX_PREFAULT_STACK_BYTES`] and less than the thread's stack size.
    pub prefault_stack_bytes: usize,
    /// Pin the thread to this CPU (must be online); `None` leaves the affinity alone.
    pub cpu: Option<usize>,
    /// Hold a 0 µs PM QoS CPU latency request for the guard's life.
    pub pm_qos: bool,
}

impl Default for RealtimeConfig {
    /// Priority 80, not required, memory locked, 256 KiB of stack pre-faulted, any CPU,
    /// PM QoS held.
    fn default() -> Self {
        Self {
            priority: 80,
            require_realtime: false,
            lock_memory: true,
            prefault_stack_bytes: 256 << 10,
            cpu: None,
            pm_qos: true,
        }
    }
}

impl RealtimeConfig {
    /// Checks the machine-independent ranges; the message names the field, the value
    /// and the allowed range. Whether `cpu` is online is checked by [`enter_realtime`].
    pub fn validate(&self) -> Result<(), String> {
        if !(1..=99).contains(&self.priority) {
            return Err(format!(
                "priority = {} is out of range: SCHED_FIFO priorities are 1..=99",
                self.priority
            ));
        }
        if self.prefault_stack_bytes > MAX_PREFAULT_STACK_BYTES {
            return Err(format!(
                "prefault_stack_bytes = {} is out of range: allowed 0..={MAX_PREFAULT_STACK_BYTES} (8 MiB)",
                self.prefault_stack_bytes
            ));
        }
        if let Some(cpu) = self.cpu
            && cpu >= CpuSet::count()
        {
            return Err(format!(
                "cpu = {cpu} is out of range: allowed 0..={} (and it must be online)",
                CpuSet::count() - 1
            ));
        }
        Ok(())
    }
}

/// A thread's scheduling policy, as read back from the kernel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum SchedPolicy {
    /// `SCHED_FIFO` at a static priority.
    Fifo {
        /// 1..=99.
        priority: u8,
    },
    /// `SCHED_RR` at a static priority.
    RoundRobin {
        /// 1..=99.
        priority: u8,
    },
    /// `SCHED_DEADLINE`.
    Deadline,
    /// A normal, time-shared policy: `SCHED_OTHER`, `SCHED_BATCH` or `SCHED_IDLE`.
    Other,
}

impl SchedPolicy {
    /// Whether this is a real-time policy.
    pub fn is_realtime(&self) -> bool {
        !matches!(self, SchedPolicy::Other)
    }
}

impl fmt::Display for SchedPolicy {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SchedPolicy::Fifo { priority } => write!(f, "SCHED_FIFO {priority}"),
            SchedPolicy::RoundRobin { priority } => write!(f, "SCHED_RR {priority}"),
            SchedPolicy::Deadline => f.write_str("SCHED_DEADLINE"),
            SchedPolicy::Other => f.write_str("SCHED_OTHER"),
        }
    }
}

/// The calling thread's scheduling policy and priority, read back from the kernel
/// (`pthread_getschedparam`). [`SchedPolicy::Other`] if it cannot be read.
pub fn current_policy() -> SchedPolicy {
    let Ok((policy, params)) = thread_schedule_policy_param(thread_native_id()) else {
        return SchedPolicy::Other;
    };
    let priority = u8::try_from(params.sched_priority).unwrap_or(0);
    match policy {
        ThreadSchedulePolicy::Realtime(RealtimeThreadSchedulePolicy::Fifo) => {
            SchedPolicy::Fifo { priority }
        }
        ThreadSchedulePolicy::Realtime(RealtimeThreadSchedulePolicy::RoundRobin) => {
            SchedPolicy::RoundRobin { priority }
        }
        ThreadSchedulePolicy::Realtime(RealtimeThreadSchedulePolicy::Deadline) => {
            SchedPolicy::Deadline
        }
        ThreadSchedulePolicy::Normal(_) => SchedPolicy::Other,
    }
}

/// What [`enter_realtime`] actually obtained.
///
/// Displays as `SCHED_FIFO 80, memory locked, cpu 1, PM QoS held at 0 us` or
/// `SCHED_OTHER (no real-time privilege), memory not locked`.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Eq)]
pub struct RealtimeGrant {
    /// The thread's policy read back after the attempt ([`current_policy`]).
    pub policy: SchedPolicy,
    /// `mlockall` succeeded.
    pub memory_locked: bool,
    /// The CPU the thread is pinned to, if pinning was asked for and succeeded.
    pub cpu: Option<usize>,
    /// The PM QoS request is held (by the [`RealtimeGuard`]).
    pub pm_qos_held: bool,
}

impl fmt::Display for RealtimeGrant {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.policy)?;
        if !self.policy.is_realtime() {
            f.write_str(" (no real-time privilege)")?;
        }
        f.write_str(if self.memory_locked {
            ", memory locked"
        } else {
            ", memory not locked"
        })?;
        if let Some(cpu) = self.cpu {
            write!(f, ", cpu {cpu}")?;
        }
        if self.pm_qos_held {
            write!(f, ", PM QoS held at {PM_QOS_TARGET_US} us")?;
        }
        Ok(())
    }
}

/// Keeps what [`enter_realtime`] obtained.
///
/// Dropping it closes [`PM_QOS_DEVICE`], which withdraws the PM QoS request. The
/// scheduling policy, affinity and memory lock are attributes of the thread and the
/// process and stay as they are: keep the guard for the life of the tick thread.
#[derive(Debug)]
pub struct RealtimeGuard {
    grant: RealtimeGrant,
    _pm_qos: Option<File>,
}

impl RealtimeGuard {
    /// What was actually obtained.
    pub fn grant(&self) -> &RealtimeGrant {
        &self.grant
    }
}

/// A step of [`enter_realtime`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum RealtimeStep {
    /// `sched_setaffinity`.
    Affinity,
    /// `mlockall`.
    MemoryLock,
    /// `SCHED_FIFO`.
    Scheduler,
    /// The PM QoS request on [`PM_QOS_DEVICE`].
    PmQos,
}

impl fmt::Display for RealtimeStep {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            RealtimeStep::Affinity => "CPU affinity",
            RealtimeStep::MemoryLock => "memory lock",
            RealtimeStep::Scheduler => "SCHED_FIFO",
            RealtimeStep::PmQos => "PM QoS",
        })
    }
}

/// Why [`enter_realtime`] failed.
#[derive(Debug, thiserror::Error)]
pub enum RealtimeError {
    /// The configuration is wrong on any machine, or names a CPU that is not online.
    #[error("{process}: invalid real-time configuration: {message}")]
    InvalidConfig {
        /// The `process` given to [`enter_realtime`].
        process: String,
        /// Names the field, the value and the allowed range.
        message: String,
    },
    /// A step was refused and `require_realtime` is set.
    #[error("{process}: {message}")]
    Refused {
        /// The `process` given to [`enter_realtime`].
        process: String,
        /// The step that was refused.
        step: RealtimeStep,
        /// The kernel's answer.
        errno: Errno,
        /// Names the step, the errno and the fix.
        message: String,
    },
}

/// What the refusal messages need to know about the process's privileges.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Privileges {
    root: bool,
    /// Soft `RLIMIT_RTPRIO`; `None` if unlimited or unreadable.
    rtprio_limit: Option<u64>,
    /// Soft `RLIMIT_MEMLOCK`, bytes; `None` if unlimited or unreadable.
    memlock_limit: Option<u64>,
}

impl Privileges {
    fn current() -> Self {
        let soft = |r| match getrlimit(r) {
            Ok((soft, _)) if soft != RLIM_INFINITY => Some(soft),
            _ => None,
        };
        Self {
            root: geteuid().is_root(),
            rtprio_limit: soft(Resource::RLIMIT_RTPRIO),
            memlock_limit: soft(Resource::RLIMIT_MEMLOCK),
        }
    }
}

fn errno_name(errno: Errno) -> String {
    format!("{errno:?}")
}

fn fmt_limit(v: Option<u64>) -> String {
    v.map_or_else(|| "unlimited".to_owned(), |v| v.to_string())
}

/// The refusal message of the `SCHED_FIFO` step.
fn sched_refusal(priority: u8, errno: Errno, p: Privileges) -> String {
    let e = errno_name(errno);
    let why = match errno {
        Errno::EPERM if !p.root && p.rtprio_limit.is_none_or(|l| l < u64::from(priority)) => {
            format!(
                "RLIMIT_RTPRIO is {}; run as root, or grant LimitRTPRIO={priority} in the systemd unit / rtprio in /etc/security/limits.conf",
                fmt_limit(p.rtprio_limit)
            )
        }
        Errno::EPERM => format!(
            "{}RLIMIT_RTPRIO is {}, so the refusal comes from elsewhere: the process lacks CAP_SYS_NICE (a container: run it with --cap-add=SYS_NICE), or real-time group scheduling gives its cgroup no cpu.rt_runtime_us (set it, or run it in the root cgroup)",
            if p.root { "running as root and " } else { "" },
            fmt_limit(p.rtprio_limit)
        ),
        _ => "unexpected; check the kernel's SCHED_FIFO support (CONFIG_RT_GROUP_SCHED settings)"
            .to_owned(),
    };
    format!("SCHED_FIFO priority {priority} refused: {e} ({why})")
}

/// The refusal message of the `mlockall` step.
fn memlock_refusal(errno: Errno, p: Privileges) -> String {
    let e = errno_name(errno);
    let fix = "run as root, or grant LimitMEMLOCK=infinity in the systemd unit / memlock unlimited in /etc/security/limits.conf";
    let why = match errno {
        Errno::ENOMEM => format!(
            "RLIMIT_MEMLOCK is {} bytes, less than the process maps; {fix}",
            fmt_limit(p.memlock_limit)
        ),
        Errno::EPERM => format!(
            "no CAP_IPC_LOCK and RLIMIT_MEMLOCK is {}; {fix}",
            fmt_limit(p.memlock_limit)
        ),
        _ => "some of the memory could not be locked; retry, or run with lock_memory = false"
            .to_owned(),
    };
    format!("mlockall(MCL_CURRENT | MCL_FUTURE) refused: {e} ({why})")
}

/// The refusal message of the affinity step; `allowed` lists the CPUs this thread
/// may run on.
fn affinity_refusal(cpu: usize, errno: Errno, allowed: &str) -> String {
    let e = errno_name(errno);
    let why = match errno {
        Errno::EINVAL => format!(
            "cpu {cpu} is online but outside this process's allowed CPUs {allowed}; widen the cpuset (AllowedCPUs= in the systemd unit, docker --cpuset-cpus, taskset) or choose an allowed cpu"
        ),
        Errno::EPERM => "run as root, or grant CAP_SYS_NICE".to_owned(),
        _ => "unexpected".to_owned(),
    };
    format!("sched_setaffinity to cpu {cpu} refused: {e} ({why})")
}

/// The refusal message of the PM QoS step.
fn pm_qos_refusal(errno: Errno) -> String {
    let e = errno_name(errno);
    let why = match errno {
        Errno::ENOENT => "this kernel or container has no PM QoS device; bind-mount /dev/cpu_dma_latency into the container, or set pm_qos = false".to_owned(),
        Errno::EACCES | Errno::EPERM => "the device is root-only; run as root, or add a udev rule KERNEL==\"cpu_dma_latency\", GROUP=\"<service group>\", MODE=\"0660\"".to_owned(),
        _ => "unexpected; set pm_qos = false to run without it".to_owned(),
    };
    format!("PM QoS request on {PM_QOS_DEVICE} refused: {e} ({why})")
}

/// Parses a kernel CPU list such as `0-3,5,7-8` (as in `/sys/devices/system/cpu/online`
/// or `isolated`; empty: no CPU), sorted and without repeats; the error names what is
/// wrong.
pub fn parse_cpu_list(list: &str) -> Result<Vec<usize>, String> {
    let mut cpus = std::collections::BTreeSet::new();
    for part in list
        .trim()
        .split(',')
        .map(str::trim)
        .filter(|p| !p.is_empty())
    {
        let num = |s: &str| {
            s.trim()
                .parse::<usize>()
                .map_err(|_| format!("bad CPU list {list:?}"))
        };
        match part.split_once('-') {
            Some((a, b)) => {
                let (a, b) = (num(a)?, num(b)?);
                if a > b {
                    return Err(format!("bad CPU range {part:?}"));
                }
                cpus.extend(a..=b);
            }
            None => {
                cpus.insert(num(part)?);
            }
        }
    }
    Ok(cpus.into_iter().collect())
}

/// Formats CPUs as a kernel CPU list (`0-3,5`), in order, or `none`.
pub fn format_cpu_list(cpus: &[usize]) -> String {
    let set: std::collections::BTreeSet<usize> = cpus.iter().copied().collect();
    let mut parts = Vec::new();
    let mut iter = set.into_iter().peekable();
    while let Some(start) = iter.next() {
        let mut end = start;
        while iter.peek() == Some(&(end + 1)) {
            end += 1;
            iter.next();
        }
        parts.push(if start == end {
            start.to_string()
        } else {
            format!("{start}-{end}")
        });
    }
    if parts.is_empty() {
        "none".to_string()
    } else {
        parts.join(",")
    }
}

fn online_cpus() -> Vec<usize> {
    std::fs::read_to_string(ONLINE_CPUS_FILE)
        .ok()
        .and_then(|s| parse_cpu_list(&s).ok())
        .unwrap_or_else(|| {
            let n = std::thread::available_parallelism().map_or(1, |n| n.get());
            (0..n).collect()
        })
}

fn allowed_cpus() -> String {
    match sched_getaffinity(Pid::from_raw(0)) {
        Ok(set) => {
            let cpus: Vec<usize> = (0..CpuSet::count())
                .filter(|&c| set.is_set(c).unwrap_or(false))
                .collect();
            format_cpu_list(&cpus)
        }
        Err(_) => "(unknown)".to_owned(),
    }
}

/// Touches at least `bytes` of the calling thread's stack, in frames of one chunk.
#[inline(never)]
fn prefault_stack(bytes: usize) {
    const CHUNK: usize = 16 << 10;
    let mut frame = [0u8; CHUNK];
    std::hint::black_box(&mut frame);
    if bytes > CHUNK {
        prefault_stack(bytes - CHUNK);
    }
    // Keeps the frame alive across the call: no tail call, the frames really nest.
    std::hint::black_box(&frame);
}

fn hold_pm_qos() -> Result<File, Errno> {
    let to_errno = |e: std::io::Error| Errno::from_raw(e.raw_os_error().unwrap_or(0));
    let mut file = OpenOptions::new()
        .write(true)
        .open(PM_QOS_DEVICE)
        .map_err(to_errno)?;
    file.write_all(&PM_QOS_TARGET_US.to_ne_bytes())
        .map_err(to_errno)?;
    Ok(file)
}

/// Makes the calling thread the real-time tick thread as `cfg` says (see the [module
/// docs](self) for the steps and the failure rule). `process` names the process in
/// messages. Call it from the tick thread itself, early, before the loop.
///
/// ```no_run
/// use crane_tick::{RealtimeConfig, enter_realtime};
///
/// let cfg = RealtimeConfig { priority: 80, cpu: Some(1), ..RealtimeConfig::default() };
/// let guard = enter_realtime("crane-control", &cfg)?;
/// println!("{}", guard.grant()); // SCHED_FIFO 80, memory locked, cpu 1, PM QoS held at 0 us
/// # Ok::<(), crane_tick::RealtimeError>(())
/// ```
pub fn enter_realtime(process: &str, cfg: &RealtimeConfig) -> Result<RealtimeGuard, RealtimeError> {
    let invalid = |message: String| RealtimeError::InvalidConfig {
        process: process.to_owned(),
        message,
    };
    cfg.validate().map_err(invalid)?;
    let privileges = Privileges::current();
    let refused = |step: RealtimeStep, errno: Errno, message: String| {
        if cfg.require_realtime {
            Err(RealtimeError::Refused {
                process: process.to_owned(),
                step,
                errno,
                message,
            })
        } else {
            tracing::warn!(process, %step, "{message}");
            Ok(())
        }
    };

    // (a) CPU affinity.
    let mut pinned = None;
    if let Some(cpu) = cfg.cpu {
        let online = online_cpus();
        if !online.contains(&cpu) {
            return Err(invalid(format!(
                "cpu = {cpu} is not an online CPU: online CPUs are {}",
                format_cpu_list(&online)
            )));
        }
        let mut set = CpuSet::new();
        let result = set
            .set(cpu)
            .and_then(|()| sched_setaffinity(Pid::from_raw(0), &set));
        match result {
            Ok(()) => pinned = Some(cpu),
            Err(errno) => refused(
                RealtimeStep::Affinity,
                errno,
                affinity_refusal(cpu, errno, &allowed_cpus()),
            )?,
        }
    }

    // (b) Memory lock.
    let mut memory_locked = false;
    if cfg.lock_memory {
        match mlockall(MlockAllFlags::MCL_CURRENT | MlockAllFlags::MCL_FUTURE) {
            Ok(()) => memory_locked = true,
            Err(errno) => refused(
                RealtimeStep::MemoryLock,
                errno,
                memlock_refusal(errno, privileges),
            )?,
        }
    }

    // (c) Stack pre-fault (locked too, if (b) succeeded: MCL_FUTURE).
    if cfg.prefault_stack_bytes > 0 {
        prefault_stack(cfg.prefault_stack_bytes);
    }

    // (d) SCHED_FIFO.
    let priority = ThreadPriorityValue::try_from(cfg.priority).map_err(invalid)?;
    if let Err(e) = set_thread_priority_and_policy(
        thread_native_id(),
        ThreadPriority::Crossplatform(priority),
        ThreadSchedulePolicy::Realtime(RealtimeThreadSchedulePolicy::Fifo),
    ) {
        let errno = match e {
            thread_priority::Error::OS(code) => Errno::from_raw(code),
            _ => Errno::EINVAL,
        };
        refused(
            RealtimeStep::Scheduler,
            errno,
            sched_refusal(cfg.priority, errno, privileges),
        )?;
    }

    // (e) PM QoS.
    let mut pm_qos = None;
    if cfg.pm_qos {
        match hold_pm_qos() {
            Ok(file) => pm_qos = Some(file),
            Err(errno) => refused(RealtimeStep::PmQos, errno, pm_qos_refusal(errno))?,
        }
    }

    let grant = RealtimeGrant {
        policy: current_policy(),
        memory_locked,
        cpu: pinned,
        pm_qos_held: pm_qos.is_some(),
    };
    tracing::info!(process, %grant, "real-time set-up done");
    Ok(RealtimeGuard {
        grant,
        _pm_qos: pm_qos,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const NOBODY: Privileges = Privileges {
        root: false,
        rtprio_limit: Some(0),
        memlock_limit: Some(8 << 20),
    };

    #[test]
    fn sched_refusal_names_rlimit_and_fix() {
        assert_eq!(
            sched_refusal(80, Errno::EPERM, NOBODY),
            "SCHED_FIFO priority 80 refused: EPERM (RLIMIT_RTPRIO is 0; run as root, or grant LimitRTPRIO=80 in the systemd unit / rtprio in /etc/security/limits.conf)"
        );
    }

    #[test]
    fn sched_refusal_with_enough_rlimit_points_elsewhere() {
        let p = Privileges {
            root: true,
            rtprio_limit: None,
            ..NOBODY
        };
        let m = sched_refusal(80, Errno::EPERM, p);
        assert!(m.starts_with("SCHED_FIFO priority 80 refused: EPERM (running as root and RLIMIT_RTPRIO is unlimited"), "{m}");
        assert!(
            m.contains("CAP_SYS_NICE") && m.contains("cpu.rt_runtime_us"),
            "{m}"
        );
    }

    #[test]
    fn memlock_refusal_names_rlimit_and_fix() {
        let m = memlock_refusal(Errno::ENOMEM, NOBODY);
        assert_eq!(
            m,
            "mlockall(MCL_CURRENT | MCL_FUTURE) refused: ENOMEM (RLIMIT_MEMLOCK is 8388608 bytes, less than the process maps; run as root, or grant LimitMEMLOCK=infinity in the systemd unit / memlock unlimited in /etc/security/limits.conf)"
        );
        assert!(memlock_refusal(Errno::EPERM, NOBODY).contains("CAP_IPC_LOCK"));
    }

    #[test]
    fn affinity_and_pm_qos_refusals() {
        let m = affinity_refusal(3, Errno::EINVAL, "0-1");
        assert!(m.starts_with("sched_setaffinity to cpu 3 refused: EINVAL (cpu 3 is online but outside this process's allowed CPUs 0-1"), "{m}");
        let m = pm_qos_refusal(Errno::EACCES);
        assert!(m.starts_with("PM QoS request on /dev/cpu_dma_latency refused: EACCES (the device is root-only; run as root"), "{m}");
        assert!(pm_qos_refusal(Errno::ENOENT).contains("pm_qos = false"));
    }

    #[test]
    fn refused_error_display_names_process() {
        let e = RealtimeError::Refused {
            process: "crane-control".into(),
            step: RealtimeStep::Scheduler,
            errno: Errno::EPERM,
            message: sched_refusal(80, Errno::EPERM, NOBODY),
        };
        assert!(
            e.to_string()
                .starts_with("crane-control: SCHED_FIFO priority 80 refused: EPERM")
        );
    }

    #[test]
    fn validate_names_field_value_and_range() {
        let ok = RealtimeConfig::default();
        assert_eq!(ok.validate(), Ok(()));
        let bad = |cfg: RealtimeConfig| cfg.validate().unwrap_err();
        assert_eq!(
            bad(RealtimeConfig {
                priority: 0,
                ..ok.clone()
            }),
            "priority = 0 is out of range: SCHED_FIFO priorities are 1..=99"
        );
        assert!(
            bad(RealtimeConfig {
                priority: 100,
                ..ok.clone()
            })
            .starts_with("priority = 100")
        );
        assert!(
            bad(RealtimeConfig {
                prefault_stack_bytes: usize::MAX,
                ..ok.clone()
            })
            .starts_with("prefault_stack_bytes = ")
        );
        assert!(
            bad(RealtimeConfig {
                cpu: Some(1 << 20),
                ..ok.clone()
            })
            .starts_with("cpu = 1048576 is out of range: allowed 0..=")
        );
    }

    #[test]
    fn bad_config_is_an_error_even_when_not_required() {
        for cfg in [
            RealtimeConfig {
                priority: 0,
                require_realtime: false,
                ..RealtimeConfig::default()
            },
            RealtimeConfig {
                priority: 100,
                require_realtime: false,
                ..RealtimeConfig::default()
            },
            RealtimeConfig {
                cpu: Some(CpuSet::count() - 1),
                require_realtime: false,
                ..RealtimeConfig::default()
            },
        ] {
            // Every one fails before any step changes the thread.
            match enter_realtime("test", &cfg) {
                Err(RealtimeError::InvalidConfig { process, message }) => {
                    assert_eq!(process, "test");
                    assert!(!message.is_empty());
                }
                other => panic!("{cfg:?}: {other:?}"),
            }
        }
        assert_eq!(current_policy(), SchedPolicy::Other);
    }

    #[test]
    fn grant_display() {
        let g = RealtimeGrant {
            policy: SchedPolicy::Fifo { priority: 80 },
            memory_locked: true,
            cpu: Some(1),
            pm_qos_held: true,
        };
        assert_eq!(
            g.to_string(),
            "SCHED_FIFO 80, memory locked, cpu 1, PM QoS held at 0 us"
        );
        let g = RealtimeGrant {
            policy: SchedPolicy::Other,
            memory_locked: false,
            cpu: None,
            pm_qos_held: false,
        };
        assert_eq!(
            g.to_string(),
            "SCHED_OTHER (no real-time privilege), memory not locked"
        );
    }

    #[test]
    fn config_and_grant_serde() {
        let cfg: RealtimeConfig = serde_json::from_str(r#"{"priority": 70, "cpu": 1}"#).unwrap();
        assert_eq!(
            cfg,
            RealtimeConfig {
                priority: 70,
                cpu: Some(1),
                ..RealtimeConfig::default()
            }
        );
        assert!(serde_json::from_str::<RealtimeConfig>(r#"{"prio": 70}"#).is_err());
        let g = RealtimeGrant {
            policy: SchedPolicy::Fifo { priority: 80 },
            memory_locked: true,
            cpu: None,
            pm_qos_held: false,
        };
        let back: RealtimeGrant =
            serde_json::from_str(&serde_json::to_string(&g).unwrap()).unwrap();
        assert_eq!(back, g);
    }

    #[test]
    fn cpu_lists() {
        assert_eq!(parse_cpu_list("0-1\n"), Ok(vec![0, 1]));
        assert_eq!(parse_cpu_list("0,2-4,7"), Ok(vec![0, 2, 3, 4, 7]));
        assert_eq!(parse_cpu_list(""), Ok(vec![]));
        assert_eq!(parse_cpu_list("2-4,1"), Ok(vec![1, 2, 3, 4]));
        assert!(parse_cpu_list("3-1").is_err());
        assert!(parse_cpu_list("x").is_err());
        assert_eq!(format_cpu_list(&[]), "none");
        assert_eq!(format_cpu_list(&[4, 2, 3, 7]), "2-4,7");
        assert_eq!(format_cpu_list(&[0, 2, 3, 4, 7]), "0,2-4,7");
        assert_eq!(format_cpu_list(&[0, 1]), "0-1");
        assert!(online_cpus().contains(&0));
    }

    #[test]
    fn prefault_touches_the_stack_without_overflow() {
        // The test thread has a 2 MiB stack.
        prefault_stack(1 << 20);
        prefault_stack(0);
    }
}
