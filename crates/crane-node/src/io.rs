//! The I/O process loop: owns the tick, samples the device, publishes `sensor[k]`,
//! waits (bounded) for the answer, applies the force the fail-safe rule allows.
//!
//! One tick `k` (docs/architecture.md, "One tick"):
//! 1. real time: sleep to the absolute deadline `t_k`; lockstep: go at once;
//! 2. read the device, publish `sensor[k]`, notify `sensor-ready`;
//! 3. wait for `command[k]` and `supervisor[k]`: real time until `t_k + command_budget`,
//!    lockstep until both come (or `lockstep_timeout`);
//! 4. the fail-safe rules (docs/safety.md), one pure decision ([`FailSafe::decide`]) of
//!    the tick, the clock as the force is about to be applied, the hardware inputs and
//!    the newest verdict and command: a hardware stop or a verdict that is not a recent
//!    "armed" puts the output into its safe state in this same tick; a tick decided too
//!    late, or a command that is not recent (in ticks and on the wall clock) or not a
//!    finite force within the limit, holds zero force; the loop counts what it says;
//! 5. handle operator requests (stop, report).
//!
//! The safe state is zero force, and on the device [`IoDevice::safe_state`] (the board
//! disables the servo); leaving it calls [`IoDevice::enable`]. Nothing in the loop
//! allocates, locks, logs or does file I/O. On every exit the device is put into its
//! safe state.

use crate::common::{
    Counters, NodeError, ProcessReport, Requests, join, realtime_config, requests, scheduling,
    status_sample,
};
use crate::device::IoDevice;
use crate::failsafe::{
    Clock, CommandSeen, FailSafe, HeldZeroBecause, Permit, TickInputs, VerdictSeen,
};
use crane_config::Config;
use crane_ipc::{
    CommandSample, RequestSample, SensorSample, SupervisorSample, SupervisorState, sensor_flags,
};
use crane_tick::{Shutdown, Ticker, TimingStats, enter_realtime, monotonic_ns, sleep_until_ns};
use std::time::Duration;

/// How the I/O process keeps time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// On the wall clock, 1 ms ticks at absolute deadlines, SCHED_FIFO.
    Realtime,
    /// As soon as the answers are in; waits for a `start` request before tick 0.
    /// Deterministic; SCHED_OTHER.
    Lockstep,
}

/// Options of one run of the I/O loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct IoOptions {
    /// Time keeping.
    pub mode: Mode,
    /// Stop after this many ticks (publishing one closing sensor sample); `None`: run
    /// until stopped.
    pub ticks: Option<u64>,
}

/// Run the I/O loop of `device` on the rig of `config` until stopped (SIGINT/SIGTERM,
/// a `stop` request, or `opts.ticks`), then leave the device in its safe state.
pub fn run_io<D: IoDevice>(
    device: &mut D,
    config: &Config,
    opts: IoOptions,
    shutdown: &Shutdown,
) -> Result<ProcessReport, NodeError> {
    let result = io_loop(device, config, opts, shutdown);
    let safe = device.safe_state();
    match safe {
        Ok(()) => tracing::info!("actuator in its safe state (zero force)"),
        Err(e) => tracing::error!("could not put the actuator into its safe state: {e}"),
    }
    result
}

fn io_loop<D: IoDevice>(
    device: &mut D,
    config: &Config,
    opts: IoOptions,
    shutdown: &Shutdown,
) -> Result<ProcessReport, NodeError> {
    let rt = &config.runtime;
    let process = device.process_kind().binary();
    let (rig, cleanup) = join(&rt.service_prefix, process)?;
    let sensor_ch = rig.sensor()?;
    // Taken first: a second I/O process on this rig stops here, before it touches
    // anything else.
    let sensor_pub = sensor_ch.publisher(&rig)?;
    let ready = rig.sensor_ready()?.notifier()?;
    let command_sub = rig.command()?.subscriber(16)?;
    let verdict_sub = rig.supervisor()?.subscriber(16)?;
    let answer = rig.answer()?.listener()?;
    let request_sub = rig.request()?.subscriber(16)?;
    let status_pub = rig.status()?.publisher(&rig)?;

    let rule = FailSafe::new(
        rt.staleness_ticks,
        rt.verdict_staleness_ticks,
        u64::from(rt.max_answer_age_ms) * 1_000_000,
        u64::from(rt.max_tick_lateness_ms) * 1_000_000,
        config.control.max_force_n,
    )
    .with_recovery_limit(config.supervisor.recovery.max_force_n);
    let period_ns = (config.control.period_s * 1e9).round() as u64;
    let budget_ns = u64::from(rt.command_budget_us) * 1000;
    let lockstep_timeout = Duration::from_millis(u64::from(rt.lockstep_timeout_ms));
    let lockstep = opts.mode == Mode::Lockstep;

    let guard = match opts.mode {
        Mode::Realtime => Some(enter_realtime(process, &realtime_config(&rt.io))?),
        Mode::Lockstep => None,
    };
    let (policy_now, sched) = scheduling(guard.as_ref().map(|g| g.grant()));
    tracing::info!(
        prefix = rt.service_prefix,
        mode = ?opts.mode,
        scheduling = sched,
        "{process} running"
    );

    let mut stats = TimingStats::new();
    let mut ticker = None;
    if lockstep {
        if !wait_for_start(&request_sub, device.process_kind(), shutdown)? {
            return Ok(report(
                process,
                sched,
                policy_now,
                &Loop::default(),
                &stats,
                0,
            ));
        }
    } else {
        // First deadline one period from now, so set-up work is not charged to tick 0.
        ticker = Some(Ticker::new(period_ns, monotonic_ns() + period_ns));
    }

    let mut l = Loop::default();
    let mut newest: Option<CommandSample> = None;
    let mut verdict: Option<SupervisorSample> = None;
    let mut stop = false;
    let mut k: u64 = 0;
    loop {
        let (deadline_ns, woke_ns) = match ticker.as_mut() {
            Some(t) => {
                let tick = t.wait();
                stats.lateness.record_ns(tick.lateness_ns);
                l.overruns += tick.missed;
                (tick.deadline_ns, tick.woke_ns)
            }
            None => (0, monotonic_ns()),
        };
        let last_tick = opts.ticks.is_some_and(|n| k >= n) || stop || shutdown.requested();

        // 2. Sample and publish.
        let reading = device
            .read()
            .map_err(|e| NodeError::Device(e.to_string()))?;
        let m = reading.measurement;
        let truth = reading.truth.unwrap_or_default();
        let mut flags = reading.flags;
        if lockstep {
            flags |= sensor_flags::LOCKSTEP;
        }
        if l.held_zero {
            flags |= sensor_flags::FORCE_HELD_ZERO;
        }
        if l.safe {
            flags |= sensor_flags::SAFE_STATE;
        }
        if last_tick {
            flags |= sensor_flags::FINAL;
        }
        let sample = SensorSample {
            seq: k,
            stamp_ns: monotonic_ns(),
            deadline_ns,
            x_m: m.estimate.x_m,
            v_m_per_s: m.estimate.v_m_per_s,
            theta_rad: m.estimate.theta_rad,
            omega_rad_per_s: m.estimate.omega_rad_per_s,
            position_counts: m.position_counts,
            angle_counts: m.angle_counts,
            applied_force_n: l.last_force_n,
            applied_command_seq: l.last_command_seq,
            truth: [
                truth.x_m,
                truth.v_m_per_s,
                truth.theta_rad,
                truth.omega_rad_per_s,
            ],
            flags,
            missed_in_a_row: l.missed_in_a_row,
        };
        // A notification left from an answer that came after its tick's budget only
        // makes the wait below look at the channel once more: cheaper than a system
        // call every tick to clear it.
        sensor_pub.send(sample)?;
        ready.notify()?;
        let published_ns = monotonic_ns();
        if last_tick {
            // The closing sample carries the force of the last tick; nothing more is
            // applied.
            break;
        }

        // 3. Wait for command[k] and supervisor[k], bounded.
        let wait_until = if lockstep {
            published_ns + lockstep_timeout.as_nanos() as u64
        } else {
            deadline_ns + budget_ns
        };
        loop {
            command_sub.drain(|c| {
                if newest.is_none_or(|n| c.seq >= n.seq) {
                    newest = Some(c);
                }
            })?;
            verdict_sub.drain(|v| {
                if verdict.is_none_or(|n| v.seq >= n.seq) {
                    verdict = Some(v);
                }
            })?;
            if newest.is_some_and(|c| c.seq >= k) && verdict.is_some_and(|v| v.seq >= k) {
                break;
            }
            let now = monotonic_ns();
            if now >= wait_until {
                break;
            }
            answer.wait(Duration::from_nanos(wait_until - now))?;
        }
        let work_start = monotonic_ns();

        // 4. The fail-safe rules, decided as the force is about to be applied (a stall
        // anywhere in this tick makes it late).
        let decision = rule.decide(&TickInputs {
            tick: k,
            clock: (!lockstep).then(|| Clock {
                deadline_ns,
                now_ns: monotonic_ns(),
            }),
            hardware_stop: reading.flags & sensor_flags::HARDWARE_STOP != 0,
            verdict: verdict.map(|v| VerdictSeen {
                seq: v.seq,
                stamp_ns: v.stamp_ns,
                permit: match v.state() {
                    Ok(SupervisorState::Armed) => Permit::Armed,
                    Ok(SupervisorState::Recovering) => Permit::Recovering,
                    Ok(SupervisorState::Tripped) | Err(_) => Permit::None,
                },
            }),
            command: newest.map(|c| CommandSeen {
                seq: c.seq,
                stamp_ns: c.stamp_ns,
                force_n: c.force_n,
            }),
        });
        let safe = decision.safe.is_some();
        if safe != l.safe {
            if safe {
                device.safe_state()
            } else {
                device.enable()
            }
            .map_err(|e| NodeError::Device(e.to_string()))?;
            l.safe = safe;
        }
        if safe {
            l.safe_ticks += 1;
        }
        if let Some(c) = newest
            && c.seq == k
        {
            stats
                .latency
                .record_ns(c.stamp_ns.saturating_sub(c.sensor_stamp_ns));
        }
        match decision.held_zero {
            Some(HeldZeroBecause::Rejected | HeldZeroBecause::BeyondRecoveryLimit) => {
                l.rejected += 1
            }
            Some(HeldZeroBecause::LateTick | HeldZeroBecause::CommandStaleTime) => l.stale += 1,
            _ => {}
        }
        if decision.fresh() {
            if newest.is_some_and(|c| c.seq != k) {
                l.late += 1;
            }
            l.missed_in_a_row = 0;
            l.connected = true;
        } else if l.connected {
            l.missed += 1;
            l.missed_in_a_row = l.missed_in_a_row.saturating_add(1);
        } else {
            l.waiting += 1;
        }
        l.held_zero = !decision.fresh();
        let force_n = decision.force_n;
        device
            .apply(force_n)
            .map_err(|e| NodeError::Device(e.to_string()))?;
        l.last_force_n = force_n;
        l.last_command_seq = match newest {
            Some(c) if decision.fresh() && !safe => c.seq,
            _ => crane_ipc::NO_COMMAND,
        };

        // 5. Operator requests.
        let counters = Counters {
            ticks: k + 1,
            overruns: l.overruns,
            missed: l.missed,
        };
        let asked = requests(&request_sub, device.process_kind())?;
        stop |= asked.stop;
        let report_now = asked.report;
        if report_now {
            status_pub.send(status_sample(
                device.process_kind(),
                policy_now,
                counters,
                &stats,
            ))?;
        }
        // The tick's own work: sampling and publishing, and applying; not the wait.
        let done = monotonic_ns();
        stats
            .compute
            .record_ns((published_ns - woke_ns) + (done - work_start));
        k += 1;
        l.ticks = k;
        crate::service::beat();
        if k == 1 {
            crate::service::ready();
        }
    }
    Ok(report(
        process,
        sched,
        policy_now,
        &l,
        &stats,
        cleanup.removed,
    ))
}

/// Lockstep: wait for a `start` request; `false` if stopped first.
fn wait_for_start(
    request_sub: &crane_ipc::Sub<RequestSample>,
    process: crane_ipc::ProcessKind,
    shutdown: &Shutdown,
) -> Result<bool, NodeError> {
    loop {
        let Requests { start, stop, .. } = requests(request_sub, process)?;
        if stop || shutdown.requested() {
            return Ok(false);
        }
        if start {
            return Ok(true);
        }
        sleep_until_ns(monotonic_ns() + 1_000_000);
    }
}

#[derive(Debug)]
struct Loop {
    ticks: u64,
    overruns: u64,
    missed: u64,
    missed_in_a_row: u32,
    waiting: u64,
    late: u64,
    rejected: u64,
    stale: u64,
    connected: bool,
    held_zero: bool,
    safe: bool,
    safe_ticks: u64,
    last_force_n: f64,
    last_command_seq: u64,
}

impl Default for Loop {
    fn default() -> Self {
        Loop {
            ticks: 0,
            overruns: 0,
            missed: 0,
            missed_in_a_row: 0,
            waiting: 0,
            late: 0,
            rejected: 0,
            stale: 0,
            connected: false,
            held_zero: false,
            // The device starts in its safe state: the first armed verdict enables it.
            safe: true,
            safe_ticks: 0,
            last_force_n: 0.0,
            last_command_seq: crane_ipc::NO_COMMAND,
        }
    }
}

fn report(
    process: &str,
    scheduling: String,
    policy: crane_tick::SchedPolicy,
    l: &Loop,
    stats: &TimingStats,
    cleaned_up: u64,
) -> ProcessReport {
    ProcessReport {
        process: process.to_string(),
        scheduling,
        policy,
        ticks: l.ticks,
        overruns: l.overruns,
        missed: l.missed,
        waiting: l.waiting,
        late: l.late,
        rejected: l.rejected,
        safe: l.safe_ticks,
        stale: l.stale,
        cleaned_up,
        timing: stats.summary(),
    }
}
