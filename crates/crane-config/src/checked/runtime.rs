//! `[runtime]`: the processes, their channels and their tick (docs/realtime.md).

use super::checker::{At, Checker, at};
use crate::echo::string;
use crate::raw::{RawRealtime, RawRuntime};

/// `[runtime]`: the processes, their channels and their tick (docs/realtime.md).
#[derive(Debug, Clone, PartialEq)]
pub struct RuntimeConfig {
    /// iceoryx2 service names are `<service_prefix>/<channel>`: two rigs (or two tests)
    /// on one machine use different prefixes. 1 to 64 characters of `A-Z a-z 0-9 _ -`,
    /// segments separated by `/`.
    pub service_prefix: String,
    /// The I/O process applies `command[j]` at tick `k` only if `k - j <` this, `1..=1000`;
    /// otherwise it holds zero force and counts a missed command.
    pub staleness_ticks: u32,
    /// The dead-man: the I/O process applies a force at tick `k` only while the newest
    /// supervisor verdict is armed and judged a tick `j` with `k - j <` this,
    /// `1..=1000`; otherwise the output goes to its safe state.
    pub verdict_staleness_ticks: u32,
    /// Real time: a command or verdict published more than this long ago is stale,
    /// whatever the tick count says (a stalled I/O process resumes with old answers),
    /// milliseconds, `1..=1000`.
    pub max_answer_age_ms: u32,
    /// Real time: a tick decided more than this long after its deadline applies no
    /// force (and is counted), milliseconds, `1..=1000`.
    pub max_tick_lateness_ms: u32,
    /// Real time: how long after its deadline the I/O process waits for the answers of
    /// its tick before it applies the latest fresh command, microseconds, `10..=950`.
    pub command_budget_us: u32,
    /// Real time: how long after publishing its sample the I/O process looks for the
    /// answers without blocking (a bounded spin) before it sleeps on the `answer`
    /// event, microseconds, `0..=200`; 0 (the default) never spins.
    pub answer_spin_us: u32,
    /// Lockstep: how long the simulator waits for an answer before counting a miss,
    /// milliseconds, `1..=60000`.
    pub lockstep_timeout_ms: u32,
    /// How the controller wakes for a new sensor sample.
    pub controller_wake: WakeMode,
    /// The I/O process `cranectl run` starts.
    pub io_process: IoProcess,
    /// Poll mode: the controller reads the sensor channel this long after each tick
    /// deadline, microseconds, `0..=900`.
    pub poll_offset_us: u32,
    /// The I/O process (`crane-sim`, `crane-gts400`).
    pub io: ProcessRealtime,
    /// `crane-controller`.
    pub controller: ProcessRealtime,
    /// `crane-supervisor`.
    pub supervisor: ProcessRealtime,
    /// The iceoryx2 configuration file every process of this rig loads (none: iceoryx2's
    /// own search, `config/iceoryx2.toml` under the working directory first). The
    /// installed rig names `/etc/crane/iceoryx2.toml`, which moves iceoryx2's state to
    /// `/run/crane/iceoryx2` (docs/operations.md).
    pub iceoryx2_config: Option<std::path::PathBuf>,
}

/// How `crane-controller` learns that a new sensor sample is there.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WakeMode {
    /// Block on the iceoryx2 event the I/O process sends after each sample.
    Event,
    /// Its own absolute 1 ms schedule, `poll_offset_us` behind the I/O process's, reading
    /// whatever sample is there.
    Poll,
}

impl WakeMode {
    /// The name used in the config.
    pub fn name(self) -> &'static str {
        match self {
            WakeMode::Event => "event",
            WakeMode::Poll => "poll",
        }
    }
}

/// Which I/O process drives the rig (`runtime.io_process`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IoProcess {
    /// `crane-sim`: the simulated plant.
    Simulator,
    /// `crane-gts400`: the GTS-400 board.
    Gts400,
}

impl IoProcess {
    /// The binary's name, as the config names it.
    pub fn binary(self) -> &'static str {
        match self {
            IoProcess::Simulator => "crane-sim",
            IoProcess::Gts400 => "crane-gts400",
        }
    }

    /// The I/O process a config name means.
    pub fn from_binary(name: &str) -> Option<IoProcess> {
        [IoProcess::Simulator, IoProcess::Gts400]
            .into_iter()
            .find(|p| p.binary() == name)
    }
}

/// How a process's tick thread is scheduled.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ProcessRealtime {
    /// SCHED_FIFO priority, `1..=99`.
    pub priority: u8,
    /// Refuse to start without SCHED_FIFO and locked memory (otherwise: warn and run as
    /// SCHED_OTHER).
    pub require_realtime: bool,
    /// mlockall(MCL_CURRENT | MCL_FUTURE).
    pub lock_memory: bool,
    /// Stack pre-faulted at start-up, KiB, `0..=65536`.
    pub prefault_stack_kib: u32,
    /// Hold /dev/cpu_dma_latency at 0 while running.
    pub pm_qos: bool,
    /// Pin the tick thread to this CPU (none: any CPU).
    pub cpu: Option<u32>,
}

/// The checked `[runtime]`.
pub(super) fn check(c: &mut Checker, r: At<&RawRuntime>) -> RuntimeConfig {
    let prefix = at!(&r.service_prefix);
    if !valid_prefix(prefix.value) {
        c.other(
            &prefix.path,
            string(prefix.value),
            "1 to 64 characters of A-Z a-z 0-9 _ -, segments separated by /",
        );
    }
    let controller_wake = c.one_of(
        &at!(&r.controller_wake),
        &[("event", WakeMode::Event), ("poll", WakeMode::Poll)],
        "\"event\" or \"poll\"",
    );
    let io = at!(&r.io_process);
    let io_process = IoProcess::from_binary(io.value).unwrap_or_else(|| {
        c.other(
            &io.path,
            string(io.value),
            "\"crane-sim\" or \"crane-gts400\"",
        );
        IoProcess::Simulator
    });
    RuntimeConfig {
        io_process,
        service_prefix: prefix.value.clone(),
        staleness_ticks: c.int(&at!(r.staleness_ticks), 1, 1000) as u32,
        verdict_staleness_ticks: c.int(&at!(r.verdict_staleness_ticks), 1, 1000) as u32,
        max_answer_age_ms: c.int(&at!(r.max_answer_age_ms), 1, 1000) as u32,
        max_tick_lateness_ms: c.int(&at!(r.max_tick_lateness_ms), 1, 1000) as u32,
        command_budget_us: c.int(&at!(r.command_budget_us), 10, 950) as u32,
        answer_spin_us: c.int(&at!(r.answer_spin_us), 0, 200) as u32,
        lockstep_timeout_ms: c.int(&at!(r.lockstep_timeout_ms), 1, 60_000) as u32,
        controller_wake,
        poll_offset_us: c.int(&at!(r.poll_offset_us), 0, 900) as u32,
        io: realtime(c, at!(&r.io)),
        controller: realtime(c, at!(&r.controller)),
        supervisor: realtime(c, at!(&r.supervisor)),
        iceoryx2_config: iceoryx2_config(c, at!(&r.iceoryx2_config)),
    }
}

/// `runtime.iceoryx2_config`: empty, or an absolute path.
fn iceoryx2_config(c: &mut Checker, path: At<&String>) -> Option<std::path::PathBuf> {
    if path.value.is_empty() {
        return None;
    }
    if !path.value.starts_with('/') || path.value.len() > 255 {
        c.other(
            &path.path,
            string(path.value),
            "\"\" (iceoryx2's own search) or an absolute path of at most 255 bytes",
        );
        return None;
    }
    Some(std::path::PathBuf::from(path.value))
}

/// `[runtime.io]`, `[runtime.controller]` or `[runtime.supervisor]`.
fn realtime(c: &mut Checker, r: At<&RawRealtime>) -> ProcessRealtime {
    ProcessRealtime {
        priority: c.int(&at!(r.priority), 1, 99) as u8,
        require_realtime: r.value.require_realtime,
        lock_memory: r.value.lock_memory,
        prefault_stack_kib: c.int(&at!(r.prefault_stack_kib), 0, 65_536) as u32,
        pm_qos: r.value.pm_qos,
        cpu: at!(r.cpu).given().map(|cpu| c.int(&cpu, 0, 1023) as u32),
    }
}

/// `A-Z a-z 0-9 _ -` segments separated by single `/`, 1 to 64 characters in all.
fn valid_prefix(p: &str) -> bool {
    (1..=64).contains(&p.len())
        && p.split('/').all(|seg| {
            !seg.is_empty()
                && seg
                    .bytes()
                    .all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-')
        })
}
