//! The I/O process loop: owns the tick, samples the device, publishes `sensor[k]`,
//! waits (bounded) for the answer, applies the force the fail-safe rule allows.
//!
//! One tick `k` (docs/architecture.md, "One tick"):
//! 1. real time: sleep to the absolute deadline `t_k`; lockstep: go at once, unless a
//!    live logger is too far behind ([`pace`]: then wait for it);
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
//!
//! A device error is ruled on by its kind ([`crate::fault`]): a retryable one holds
//! zero force for its tick and the loop goes on (a failed read publishes no sample, and
//! the tick, `seq` included, is tried again on the next deadline), for at most
//! [`MAX_RETRYABLE_IN_A_ROW`](crate::fault::MAX_RETRYABLE_IN_A_ROW) ticks in a row;
//! the report counts them (`device_retries`). A fatal error, or one too many, ends the
//! loop through the safe path. The loop runs inside [`crate::runner`], which does the
//! set-up, the heartbeat, the status samples and the exit report.

use crate::device::{IoDevice, Reading};
use crate::error::NodeError;
use crate::failsafe::{
    Clock, CommandSeen, FailSafe, HeldZeroBecause, Permit, TickDecision, TickInputs, VerdictSeen,
};
use crate::report::ProcessReport;
use crate::runner::{self, Flow, Operator, Run, Scheduling, Setup, Task};
use crate::status::Counters;
use crane_config::Config;
use crane_ipc::{
    CommandSample, LoggedSample, Rig, SensorSample, SupervisorSample, SupervisorState, sensor_flags,
};
use crane_tick::{Shutdown, Ticker, TimingStats, monotonic_ns, sleep_until_ns};
use hardware::Hardware;
use pace::LoggerPace;
use std::time::Duration;

mod hardware;
pub mod pace;

/// How often a lockstep tick held for a logger looks again whether it has caught up.
const LOGGER_POLL_NS: u64 = 200_000;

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
    let rt = &config.runtime;
    let setup = Setup {
        process: device.process_kind(),
        prefix: &rt.service_prefix,
        scheduling: match opts.mode {
            Mode::Realtime => Scheduling::Realtime(&rt.io),
            Mode::Lockstep => Scheduling::Lockstep,
        },
    };
    let result = runner::run(setup, |rig| {
        IoTask::open(&mut *device, rig, config, opts, shutdown)
    });
    let safe = device.safe_state();
    match safe {
        Ok(()) => tracing::info!("actuator in its safe state (zero force)"),
        Err(e) => tracing::error!("could not put the actuator into its safe state: {e}"),
    }
    result
}

/// The I/O process's ports on the rig, besides the operator's.
struct Ports {
    sensor_pub: crane_ipc::Pub<SensorSample>,
    ready: crane_ipc::Notify,
    command_sub: crane_ipc::Sub<CommandSample>,
    verdict_sub: crane_ipc::Sub<SupervisorSample>,
    answer: crane_ipc::Listen,
    /// Lockstep only: how far the loggers have read.
    logged_sub: Option<crane_ipc::Sub<LoggedSample>>,
}

/// The time keeping of the loop, from the configuration.
#[derive(Debug, Clone, Copy)]
struct Timing {
    period_ns: u64,
    /// How long after its deadline a tick waits for its answers (real time).
    budget_ns: u64,
    /// Real time: how long after publishing it looks for them before it sleeps.
    spin_ns: u64,
    /// How long after its sample a tick waits for its answers (lockstep).
    lockstep_timeout_ns: u64,
    lockstep: bool,
}

/// The I/O loop as a [`Task`]: one step is one tick.
struct IoTask<'a, D: IoDevice> {
    hw: Hardware<'a, D>,
    ports: Ports,
    rule: FailSafe,
    timing: Timing,
    opts: IoOptions,
    prefix: &'a str,
    shutdown: &'a Shutdown,
    stats: TimingStats,
    /// Real time: the deadlines, made at the first step.
    ticker: Option<Ticker>,
    started: bool,
    l: Loop,
    newest: Option<CommandSample>,
    verdict: Option<SupervisorSample>,
    /// A stop was asked for: the next tick is the closing one.
    stop: bool,
    /// Lockstep: the loggers it keeps pace with.
    pace: LoggerPace,
}

impl<'a, D: IoDevice> IoTask<'a, D> {
    fn open(
        device: &'a mut D,
        rig: &Rig,
        config: &'a Config,
        opts: IoOptions,
        shutdown: &'a Shutdown,
    ) -> Result<Self, NodeError> {
        let rt = &config.runtime;
        let sensor_ch = rig.sensor()?;
        // Taken first: a second I/O process on this rig stops here, before it touches
        // anything else.
        let sensor_pub = sensor_ch.publisher(rig)?;
        let ports = Ports {
            sensor_pub,
            ready: rig.sensor_ready()?.notifier()?,
            command_sub: rig.command()?.subscriber(16)?,
            verdict_sub: rig.supervisor()?.subscriber(16)?,
            answer: rig.answer()?.listener()?,
            logged_sub: match opts.mode {
                Mode::Lockstep => Some(rig.logged()?.subscriber(16)?),
                Mode::Realtime => None,
            },
        };
        let rule = FailSafe::new(
            rt.staleness_ticks,
            rt.verdict_staleness_ticks,
            u64::from(rt.max_answer_age_ms) * 1_000_000,
            u64::from(rt.max_tick_lateness_ms) * 1_000_000,
            config.control.max_force_n,
        )
        .with_recovery_limit(config.supervisor.recovery.max_force_n);
        let timing = Timing {
            period_ns: (config.control.period_s * 1e9).round() as u64,
            budget_ns: u64::from(rt.command_budget_us) * 1000,
            spin_ns: u64::from(rt.answer_spin_us) * 1000,
            lockstep_timeout_ns: Duration::from_millis(u64::from(rt.lockstep_timeout_ms)).as_nanos()
                as u64,
            lockstep: opts.mode == Mode::Lockstep,
        };
        Ok(IoTask {
            hw: Hardware::new(device),
            ports,
            rule,
            timing,
            opts,
            prefix: &rt.service_prefix,
            shutdown,
            stats: TimingStats::new(),
            ticker: None,
            started: false,
            l: Loop::default(),
            newest: None,
            verdict: None,
            stop: false,
            pace: LoggerPace::new(
                crane_ipc::channels::LOCKSTEP_LOGGER_LAG,
                timing.lockstep_timeout_ns,
            ),
        })
    }

    /// Before tick 0: lockstep waits for a `start` request (`false`: stopped first);
    /// real time sets its first deadline one period from now, so that set-up work is not
    /// charged to tick 0.
    fn begin(&mut self, operator: &mut Operator) -> Result<bool, NodeError> {
        if !self.timing.lockstep {
            let period_ns = self.timing.period_ns;
            self.ticker = Some(Ticker::new(period_ns, monotonic_ns() + period_ns));
            return Ok(true);
        }
        loop {
            let asked = operator.requests()?;
            if asked.stop || self.shutdown.requested() {
                return Ok(false);
            }
            if asked.start {
                return Ok(true);
            }
            sleep_until_ns(monotonic_ns() + 1_000_000);
        }
    }

    /// Step 1 of a tick: its deadline and when the loop woke for it.
    fn wait_for_deadline(&mut self) -> (u64, u64) {
        match self.ticker.as_mut() {
            Some(t) => {
                let tick = t.wait();
                self.stats.lateness.record_ns(tick.lateness_ns);
                self.l.overruns += tick.missed;
                (tick.deadline_ns, tick.woke_ns)
            }
            None => (0, monotonic_ns()),
        }
    }

    /// Step 1, lockstep: hold tick `k` while a live logger is more than
    /// [`LOCKSTEP_LOGGER_LAG`](crane_ipc::channels::LOCKSTEP_LOGGER_LAG) ticks behind,
    /// so that it never loses a sample (at most `lockstep_timeout_ms` for a logger that
    /// went silent).
    fn keep_pace_with_loggers(&mut self, k: u64) -> Result<(), NodeError> {
        let Some(logged) = &self.ports.logged_sub else {
            return Ok(());
        };
        let mut held = false;
        loop {
            let pace = &mut self.pace;
            logged.drain(|l| pace.heard(l.pid, l.sensor_seq, l.stamp_ns))?;
            let now = monotonic_ns();
            if !pace.must_wait(k, now) || self.shutdown.requested() {
                break;
            }
            held = true;
            sleep_until_ns(now + LOGGER_POLL_NS);
        }
        self.l.logger_waits += u64::from(held);
        Ok(())
    }

    /// Step 2: publish `sensor[k]` and notify; when it was done.
    fn publish(
        &mut self,
        reading: &Reading,
        (deadline_ns, woke_ns): (u64, u64),
        last_tick: bool,
    ) -> Result<u64, NodeError> {
        let l = &self.l;
        let m = reading.measurement;
        let truth = reading.truth.unwrap_or_default();
        let mut flags = reading.flags;
        for (on, flag) in [
            (self.timing.lockstep, sensor_flags::LOCKSTEP),
            (l.held_zero, sensor_flags::FORCE_HELD_ZERO),
            (self.hw.safe(), sensor_flags::SAFE_STATE),
            (last_tick, sensor_flags::FINAL),
        ] {
            if on {
                flags |= flag;
            }
        }
        let sample = SensorSample {
            seq: l.ticks,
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
            woke_ns,
            prev_notified_ns: l.stages.notified_ns,
            prev_answered_ns: l.stages.answered_ns,
            prev_applied_ns: l.stages.applied_ns,
        };
        // A notification left from an answer that came after its tick's budget only
        // makes the wait for answers look at the channel once more: cheaper than a
        // system call every tick to clear it.
        self.ports.sensor_pub.send(sample)?;
        self.ports.ready.notify()?;
        let notified_ns = monotonic_ns();
        self.l.stages = Stamps {
            notified_ns,
            ..Stamps::default()
        };
        Ok(notified_ns)
    }

    /// Step 3: wait for `command[k]` and `supervisor[k]`, bounded.
    fn wait_for_answers(
        &mut self,
        k: u64,
        published_ns: u64,
        deadline_ns: u64,
    ) -> Result<(), NodeError> {
        let (wait_until, spin_until) = if self.timing.lockstep {
            (published_ns + self.timing.lockstep_timeout_ns, 0)
        } else {
            let wait_until = deadline_ns + self.timing.budget_ns;
            (
                wait_until,
                wait_until.min(published_ns + self.timing.spin_ns),
            )
        };
        let (newest, verdict) = (&mut self.newest, &mut self.verdict);
        loop {
            self.ports.command_sub.drain(|c| {
                if newest.is_none_or(|n| c.seq >= n.seq) {
                    *newest = Some(c);
                }
            })?;
            self.ports.verdict_sub.drain(|v| {
                if verdict.is_none_or(|n| v.seq >= n.seq) {
                    *verdict = Some(v);
                }
            })?;
            if newest.is_some_and(|c| c.seq >= k) && verdict.is_some_and(|v| v.seq >= k) {
                self.l.stages.answered_ns = monotonic_ns();
                return Ok(());
            }
            let now = monotonic_ns();
            if now >= wait_until {
                return Ok(());
            }
            if now < spin_until {
                // A bounded spin (`runtime.answer_spin_us`): look again without a
                // system call.
                std::hint::spin_loop();
                continue;
            }
            self.ports
                .answer
                .wait(Duration::from_nanos(wait_until - now))?;
        }
    }

    /// Step 4: the fail-safe rules, decided as the force is about to be applied (a
    /// stall anywhere in this tick makes it late).
    fn decide(&self, reading: &Reading, k: u64, deadline_ns: u64) -> TickDecision {
        self.rule.decide(&TickInputs {
            tick: k,
            clock: (!self.timing.lockstep).then(|| Clock {
                deadline_ns,
                now_ns: monotonic_ns(),
            }),
            hardware_stop: reading.flags & sensor_flags::HARDWARE_STOP != 0,
            verdict: self.verdict.map(|v| VerdictSeen {
                seq: v.seq,
                stamp_ns: v.stamp_ns,
                permit: match v.state() {
                    Ok(SupervisorState::Armed) => Permit::Armed,
                    Ok(SupervisorState::Recovering) => Permit::Recovering,
                    Ok(SupervisorState::Tripped) | Err(_) => Permit::None,
                },
            }),
            command: self.newest.map(|c| CommandSeen {
                seq: c.seq,
                stamp_ns: c.stamp_ns,
                force_n: c.force_n,
            }),
        })
    }

    /// Step 4, continued: put out what the decision allows, and count what it says.
    fn actuate(&mut self, decision: &TickDecision, k: u64) -> Result<(), NodeError> {
        let safe = decision.safe.is_some();
        let out = self.hw.output(safe, decision.force_n)?;
        let l = &mut self.l;
        l.stages.applied_ns = monotonic_ns();
        if safe {
            l.safe_ticks += 1;
        }
        if let Some(c) = self.newest
            && c.seq == k
        {
            self.stats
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
            if self.newest.is_some_and(|c| c.seq != k) {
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
        // A ridden-out device error put out zero force instead.
        l.held_zero = !decision.fresh() || !out;
        l.last_force_n = if out { decision.force_n } else { 0.0 };
        l.last_command_seq = match self.newest {
            Some(c) if decision.fresh() && !safe && out => c.seq,
            _ => crane_ipc::NO_COMMAND,
        };
        Ok(())
    }
}

impl<D: IoDevice> Task for IoTask<'_, D> {
    type Report = ProcessReport;

    fn started(&mut self, run: &Run) {
        tracing::info!(
            prefix = self.prefix,
            mode = ?self.opts.mode,
            scheduling = run.scheduling,
            "{} running",
            run.process
        );
    }

    fn step(&mut self, operator: &mut Operator) -> Result<Flow, NodeError> {
        if !self.started {
            self.started = true;
            if !self.begin(operator)? {
                return Ok(Flow::Stop);
            }
        }
        let k = self.l.ticks;
        self.keep_pace_with_loggers(k)?;
        let (deadline_ns, woke_ns) = self.wait_for_deadline();
        let last_tick =
            self.opts.ticks.is_some_and(|n| k >= n) || self.stop || self.shutdown.requested();
        let Some(reading) = self.hw.read()? else {
            // A read that failed retryably: no sample, zero force is out, and the tick
            // is tried again on the next deadline (unless the loop is closing anyway).
            self.l.held_zero = true;
            self.l.stages = Stamps::default();
            self.l.last_force_n = 0.0;
            self.l.last_command_seq = crane_ipc::NO_COMMAND;
            self.stop |= operator.requests()?.stop;
            self.hw.end_tick();
            return Ok(if last_tick {
                Flow::Stop
            } else {
                Flow::Continue
            });
        };
        let published_ns = self.publish(&reading, (deadline_ns, woke_ns), last_tick)?;
        if last_tick {
            // The closing sample carries the force of the last tick; nothing more is
            // applied.
            return Ok(Flow::Stop);
        }
        self.wait_for_answers(k, published_ns, deadline_ns)?;
        let work_start = monotonic_ns();
        let decision = self.decide(&reading, k, deadline_ns);
        self.actuate(&decision, k)?;
        // 5. Operator requests.
        self.stop |= operator.requests()?.stop;
        // The tick's own work: sampling and publishing, and applying; not the wait.
        let done = monotonic_ns();
        self.stats
            .compute
            .record_ns((published_ns - woke_ns) + (done - work_start));
        self.l.ticks = k + 1;
        self.hw.end_tick();
        Ok(Flow::Continue)
    }

    fn status(&self) -> (Counters, &TimingStats) {
        let counters = Counters {
            ticks: self.l.ticks,
            overruns: self.l.overruns,
            missed: self.l.missed,
        };
        (counters, &self.stats)
    }

    fn finish(self, run: Run) -> Result<ProcessReport, NodeError> {
        let l = &self.l;
        Ok(ProcessReport {
            process: run.process.to_string(),
            scheduling: run.scheduling,
            policy: run.policy,
            ticks: l.ticks,
            overruns: l.overruns,
            missed: l.missed,
            waiting: l.waiting,
            late: l.late,
            rejected: l.rejected,
            safe: l.safe_ticks,
            stale: l.stale,
            device_retries: self.hw.retries(),
            logger_waits: l.logger_waits,
            cleaned_up: run.cleaned_up,
            timing: self.stats.summary(),
        })
    }
}

/// The loop's counters and what the next sensor sample says of the last tick.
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
    safe_ticks: u64,
    /// Lockstep ticks held until a logger caught up.
    logger_waits: u64,
    last_force_n: f64,
    last_command_seq: u64,
    /// The stage stamps of the tick in progress, carried by the next sample.
    stages: Stamps,
}

/// When a tick's stages ended, ns (0: not reached): its sample published and
/// notified, both answers in, the force put out.
#[derive(Debug, Clone, Copy, Default)]
struct Stamps {
    notified_ns: u64,
    answered_ns: u64,
    applied_ns: u64,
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
            safe_ticks: 0,
            logger_waits: 0,
            last_force_n: 0.0,
            last_command_seq: crane_ipc::NO_COMMAND,
            stages: Stamps::default(),
        }
    }
}
