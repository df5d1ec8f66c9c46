//! The supervisor process loop: judge every sensor sample against the envelope, latch
//! a trip, publish `supervisor[seq]` and wake the I/O process (docs/safety.md).
//!
//! One wake-up (on `sensor-ready`):
//! 1. operator requests: an e-stop trips at once; a reset or a recovery is kept pending
//!    and decided on the next sample (it needs a state to judge); a new set-point
//!    restarts the clock of the optional eq. (15) check. Each e-stop, reset, recovery
//!    and stop is answered on `action` (accepted, or refused and why) once decided;
//! 2. new commands go into a ring indexed by tick, so each sample is judged with the
//!    newest command that answers it or an earlier tick (never a later one);
//! 3. every sensor sample that came in is judged in order (a backlog after a stall is
//!    judged too, so the gap check sees what was lost);
//! 4. the pending reset or recovery, if any, is accepted or refused against the newest
//!    sample (a recovery arms by itself once the latch has judged the crane at rest for
//!    `supervisor.recovery_settle_ms`);
//! 5. the verdict for the newest sample is published and `answer` notified.
//!
//! The supervisor waits for nothing but sensor samples: it never depends on the
//! controller's health to trip (a controller that stops answering trips the command
//! age check). Nothing in the loop allocates, locks, logs or does file I/O. The loop
//! runs inside [`crate::runner`]: one step is one wake-up.

use crate::error::NodeError;
use crate::report::ProcessReport;
use crate::runner::{self, Flow, Operator, Run, Scheduling, Setup, Task};
use crate::status::Counters;
use crane_config::Config;
use crane_envelope::{
    Envelope, Latch, LatchState, Observation, ResetRefusal, Transient, TripCause, Verdict,
};
use crane_ipc::{
    ActionKind, ActionSample, CommandSample, NO_TICK, ProcessKind, Reason, RequestKind,
    RequestSample, Rig, SensorSample, SupervisorSample, SupervisorState, sensor_flags,
};
use crane_tick::{Shutdown, TimingStats, monotonic_ns};
use std::time::Duration;

/// How long one wait for a sample lasts before the loop looks at requests and the
/// shutdown flag.
const IDLE_WAIT: Duration = Duration::from_millis(20);

/// Sensor samples the supervisor's subscriber holds.
const SENSOR_BUFFER: usize = 32;

/// Commands remembered by tick (more than `supervisor.max_command_age_ticks` allows).
const RING: usize = 1024;

/// The newest command answering each recent tick.
struct Commands {
    ring: [(u64, f64); RING],
    newest: Option<(u64, f64)>,
}

impl Commands {
    fn new() -> Self {
        Commands {
            ring: [(NO_TICK, 0.0); RING],
            newest: None,
        }
    }

    fn insert(&mut self, c: &CommandSample) {
        self.ring[(c.seq % RING as u64) as usize] = (c.seq, c.force_n);
        if self.newest.is_none_or(|(s, _)| c.seq >= s) {
            self.newest = Some((c.seq, c.force_n));
        }
    }

    /// The command to judge tick `seq` with: the newest answering `seq` or one of the
    /// `max_age` ticks before it; if there is none, the newest seen (too old, or, if it
    /// is newer than `seq`, placed just beyond the age limit: stale either way). `None`
    /// before the controller's first answer.
    fn for_tick(&self, seq: u64, max_age: u64) -> Option<(u64, f64)> {
        let newest = self.newest?;
        for age in 0..=max_age.min(RING as u64 - 1) {
            let Some(tick) = seq.checked_sub(age) else {
                break;
            };
            let slot = self.ring[(tick % RING as u64) as usize];
            if slot.0 == tick {
                return Some(slot);
            }
        }
        if newest.0 <= seq {
            Some(newest)
        } else {
            Some((seq.saturating_sub(max_age + 1), newest.1))
        }
    }
}

/// What the supervisor publishes about its latch, kept between ticks.
#[derive(Debug, Clone, Copy)]
struct History {
    resets: u32,
    refusals: u32,
    refusal: (Reason, f64, f64),
    estops: u32,
}

/// `(reason, value, limit)` of a trip cause.
fn cause_fields(cause: TripCause) -> (Reason, f64, f64) {
    match cause {
        TripCause::StartUp => (Reason::StartUp, 0.0, 0.0),
        TripCause::EStop => (Reason::EStop, 0.0, 0.0),
        TripCause::Envelope(v) => (Reason::Check(v.check.code()), v.value, v.limit),
    }
}

/// `(reason, value, limit)` of a refused reset.
fn refusal_fields(r: ResetRefusal) -> (Reason, f64, f64) {
    match r {
        ResetRefusal::Outside(v) => (Reason::Check(v.check.code()), v.value, v.limit),
        ResetRefusal::NotAtRest(what, value, limit) => {
            let reason = match what {
                "speed" => Reason::NotAtRestSpeed,
                "swing" => Reason::NotAtRestSwing,
                _ => Reason::NotAtRestSwingRate,
            };
            (reason, value, limit)
        }
        ResetRefusal::NoObservation => (Reason::NoObservation, 0.0, 0.0),
        ResetRefusal::NoRecovery => (Reason::NoRecovery, 0.0, 0.0),
    }
}

/// The sample describing the latch after judging tick `seq`.
/// The verdict on sensor sample `seq` (stamped `sensor_stamp_ns`), judged after a
/// wake-up at `woke_ns`.
fn verdict_sample(
    (seq, sensor_stamp_ns): (u64, u64),
    woke_ns: u64,
    latch: &Latch,
    h: &History,
) -> SupervisorSample {
    let none = (Reason::None, 0.0, 0.0);
    let (state, (reason, value, limit)) = match latch.state() {
        LatchState::Armed => (SupervisorState::Armed, none),
        LatchState::Recovering => (SupervisorState::Recovering, none),
        LatchState::Tripped(cause) => (SupervisorState::Tripped, cause_fields(cause)),
    };
    let (trip_seq, (last_reason, last_value, last_limit)) = match latch.last_trip() {
        Some((cause, at)) => (at, cause_fields(cause)),
        None => (NO_TICK, none),
    };
    let verdict = match latch.last_verdict() {
        Some(Verdict::Outside(v)) => v.check.code(),
        _ => 0,
    };
    let (warnings, warning) = latch.warnings();
    SupervisorSample {
        seq,
        stamp_ns: monotonic_ns(),
        state: state.code(),
        reason: reason.code(),
        value,
        limit,
        trips: latch.trips(),
        trip_seq,
        last_reason: last_reason.code(),
        refusal: h.refusal.0.code(),
        last_value,
        last_limit,
        refusal_value: h.refusal.1,
        refusal_limit: h.refusal.2,
        resets: h.resets,
        refusals: h.refusals,
        verdict,
        estops: h.estops,
        warnings: u32::try_from(warnings).unwrap_or(u32::MAX),
        warning: warning.map_or(0, |v| v.check.code()),
        woke_ns,
        sensor_stamp_ns,
    }
}

/// What the supervisor knows of tick `s`.
fn observation(s: &SensorSample, command: Option<(u64, f64)>) -> Observation {
    Observation {
        seq: s.seq,
        stamp_ns: s.stamp_ns,
        wall_clock: s.flags & sensor_flags::LOCKSTEP == 0,
        x_m: s.x_m,
        v_m_per_s: s.v_m_per_s,
        theta_rad: s.theta_rad,
        omega_rad_per_s: s.omega_rad_per_s,
        applied_force_n: s.applied_force_n,
        command,
        hardware_stop: s.flags & sensor_flags::HARDWARE_STOP,
    }
}

/// Run the supervisor of `config` until stopped (SIGINT/SIGTERM or a `stop` request).
pub fn run_supervisor(config: &Config, shutdown: &Shutdown) -> Result<ProcessReport, NodeError> {
    let rt = &config.runtime;
    let setup = Setup {
        process: ProcessKind::Supervisor,
        prefix: &rt.service_prefix,
        scheduling: Scheduling::Realtime(&rt.supervisor),
    };
    runner::run(setup, |rig| SupervisorTask::open(rig, config, shutdown))
}

/// The supervisor's ports on the rig, besides the operator's.
struct Ports {
    verdict_pub: crane_ipc::Pub<SupervisorSample>,
    sensor_sub: crane_ipc::Sub<SensorSample>,
    command_sub: crane_ipc::Sub<CommandSample>,
    ready: crane_ipc::Listen,
    answer: crane_ipc::Notify,
    setpoint_sub: crane_ipc::Sub<crane_ipc::SetpointSample>,
    action_pub: crane_ipc::Pub<ActionSample>,
}

/// The supervisor loop as a [`Task`]: one step is one wake-up.
struct SupervisorTask<'a> {
    ports: Ports,
    config: &'a Config,
    shutdown: &'a Shutdown,
    latch: Latch,
    /// Boxed: the ring is 16 KiB, kept off the stack.
    commands: Box<Commands>,
    history: History,
    stats: TimingStats,
    judged: u64,
    lost: u64,
    /// The newest sample judged: its `seq` and stamp.
    last: Option<(u64, u64)>,
    /// A reset or recovery asked for, decided on the next sample.
    reset_pending: Option<RequestSample>,
    recover_pending: Option<RequestSample>,
    /// Answers published on `action`.
    answers: u64,
}

impl<'a> SupervisorTask<'a> {
    fn open(rig: &Rig, config: &'a Config, shutdown: &'a Shutdown) -> Result<Self, NodeError> {
        let ports = Ports {
            // Taken first: a second supervisor on this rig stops here.
            verdict_pub: rig.supervisor()?.publisher(rig)?,
            // Small on purpose: a supervisor stalled for more than about SENSOR_BUFFER
            // ticks loses samples, and the gap trips it when it resumes (docs/safety.md).
            sensor_sub: rig.sensor()?.subscriber(SENSOR_BUFFER)?,
            command_sub: rig.command()?.subscriber(256)?,
            ready: rig.sensor_ready()?.listener()?,
            answer: rig.answer()?.notifier()?,
            setpoint_sub: rig.setpoint()?.subscriber(16)?,
            action_pub: rig.action()?.publisher(rig)?,
        };
        let sc = &config.supervisor;
        let latch = Latch::new(Envelope::new(sc.limits), sc.reset)
            .with_eq15(
                Transient::new(config.metrics.envelope, config.control.period_s),
                sc.eq15,
            )
            .with_recovery(sc.recovery);
        Ok(SupervisorTask {
            ports,
            config,
            shutdown,
            latch,
            commands: Box::new(Commands::new()),
            history: History {
                resets: 0,
                refusals: 0,
                refusal: (Reason::None, 0.0, 0.0),
                estops: 0,
            },
            stats: TimingStats::new(),
            judged: 0,
            lost: 0,
            last: None,
            reset_pending: None,
            recover_pending: None,
            answers: 0,
        })
    }

    /// Judge every sensor sample that came in, in order; the newest one's `seq` and
    /// stamp.
    fn judge(&mut self, woke_ns: u64) -> Result<Option<(u64, u64)>, NodeError> {
        let max_age = self.config.supervisor.limits.max_command_age_ticks;
        let mut newest: Option<(u64, u64)> = None;
        let (latch, commands, stats) = (&mut self.latch, &self.commands, &mut self.stats);
        let (last, lost, judged) = (&mut self.last, &mut self.lost, &mut self.judged);
        self.ports.sensor_sub.drain(|s| {
            latch.observe(&observation(&s, commands.for_tick(s.seq, max_age)));
            if let Some((l, _)) = *last
                && s.seq > l + 1
            {
                *lost += s.seq - l - 1;
            }
            *last = Some((s.seq, s.stamp_ns));
            newest = Some((s.seq, s.stamp_ns));
            *judged += 1;
            stats.lateness.record_ns(woke_ns.saturating_sub(s.stamp_ns));
        })?;
        Ok(newest)
    }

    /// The pending reset or recovery, decided against the newest sample, and answered.
    fn decide_pending(&mut self) -> Result<(), NodeError> {
        let (reset, recover) = (self.reset_pending.take(), self.recover_pending.take());
        // A reset that the state allows arms at once; otherwise, if asked, the recovery
        // is tried.
        let first = self.latch.reset();
        let outcome = match first {
            Err(_) if recover.is_some() => self.latch.recover(),
            other => other,
        };
        let h = &mut self.history;
        match outcome {
            Ok(()) => h.resets = h.resets.saturating_add(1),
            Err(r) => {
                h.refusals = h.refusals.saturating_add(1);
                h.refusal = refusal_fields(r);
            }
        }
        if let Some(q) = reset {
            self.answer(&q, ActionKind::Reset, first.err())?;
        }
        if let Some(q) = recover {
            self.answer(&q, ActionKind::Recover, outcome.err())?;
        }
        Ok(())
    }

    /// Publish what came of the operator's request `q` (`refused`: why not).
    fn answer(
        &mut self,
        q: &RequestSample,
        kind: ActionKind,
        refused: Option<ResetRefusal>,
    ) -> Result<(), NodeError> {
        let mut a = ActionSample::of_request(q, kind, ProcessKind::Supervisor);
        if let Some(r) = refused {
            let (reason, value, limit) = refusal_fields(r);
            a = a.refused(reason, value, limit);
        }
        self.answers += 1;
        let state = match self.latch.state() {
            LatchState::Armed => SupervisorState::Armed,
            LatchState::Recovering => SupervisorState::Recovering,
            LatchState::Tripped(_) => SupervisorState::Tripped,
        };
        self.ports.action_pub.send(ActionSample {
            seq: self.answers,
            stamp_ns: monotonic_ns(),
            tick: self.last.map_or(NO_TICK, |(seq, _)| seq),
            state: state.code(),
            ..a
        })?;
        Ok(())
    }
}

impl Task for SupervisorTask<'_> {
    type Report = ProcessReport;

    fn started(&mut self, run: &Run) {
        let limits = self.config.supervisor.limits;
        tracing::info!(
            prefix = self.config.runtime.service_prefix,
            scheduling = run.scheduling,
            max_swing_deg = limits.max_swing_rad.to_degrees(),
            x4_limit = limits.x4_limit(),
            "{} running, tripped until an operator's reset",
            run.process
        );
    }

    fn step(&mut self, operator: &mut Operator) -> Result<Flow, NodeError> {
        if self.shutdown.requested() {
            return Ok(Flow::Stop);
        }
        // Woken by a sample or by the idle timeout: either way, look at everything.
        self.ports.ready.wait(IDLE_WAIT)?;
        let woke_ns = monotonic_ns();
        let a = operator.requests()?;
        if let Some(q) = a.sample(RequestKind::Stop) {
            self.answer(&q, ActionKind::Stop, None)?;
            return Ok(Flow::Stop);
        }
        if let Some(q) = a.sample(RequestKind::Estop) {
            self.latch.estop();
            self.history.estops = self.history.estops.saturating_add(1);
            self.answer(&q, ActionKind::Estop, None)?;
        }
        if let Some(q) = a.sample(RequestKind::Reset) {
            self.reset_pending = Some(q);
        }
        if let Some(q) = a.sample(RequestKind::Recover) {
            self.recover_pending = Some(q);
        }
        let (latch, commands) = (&mut self.latch, &mut self.commands);
        self.ports
            .setpoint_sub
            .drain(|s| latch.set_target(s.target_m))?;
        self.ports.command_sub.drain(|c| commands.insert(&c))?;
        let newest = self.judge(woke_ns)?;
        if newest.is_some() && (self.reset_pending.is_some() || self.recover_pending.is_some()) {
            self.decide_pending()?;
        }
        // A verdict for the newest sample; with none new, only an e-stop is worth
        // telling at once (on the last tick judged).
        if let Some(judged) = newest.or(self.last.filter(|_| a.estop)) {
            self.ports.verdict_pub.send(verdict_sample(
                judged,
                woke_ns,
                &self.latch,
                &self.history,
            ))?;
            self.ports.answer.notify()?;
            self.stats.compute.record_ns(monotonic_ns() - woke_ns);
        }
        Ok(Flow::Continue)
    }

    fn status(&self) -> (Counters, &TimingStats) {
        let counters = Counters::without_overruns(self.judged, self.lost);
        (counters, &self.stats)
    }

    fn finish(self, run: Run) -> Result<ProcessReport, NodeError> {
        tracing::info!(
            trips = self.latch.trips(),
            resets = self.history.resets,
            recoveries = self.latch.recoveries(),
            refusals = self.history.refusals,
            "{} stopping (the I/O process goes to its safe state without verdicts)",
            run.process
        );
        Ok(ProcessReport::of_loop(
            run.process,
            (run.policy, run.scheduling),
            self.judged,
            0,
            self.lost,
            run.cleaned_up,
            self.stats.summary(),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cmd(seq: u64, force_n: f64) -> CommandSample {
        CommandSample {
            seq,
            force_n,
            ..CommandSample::default()
        }
    }

    #[test]
    fn each_tick_is_judged_with_the_newest_command_not_after_it() {
        let mut c = Commands::new();
        assert_eq!(
            c.for_tick(5, 3),
            None,
            "before the controller's first answer"
        );
        for seq in [3, 4, 5, 6] {
            c.insert(&cmd(seq, seq as f64));
        }
        assert_eq!(c.for_tick(5, 3), Some((5, 5.0)));
        assert_eq!(c.for_tick(7, 3), Some((6, 6.0)));
        // A backlog sample older than every remembered command: stale, not "answered".
        let mut d = Commands::new();
        d.insert(&cmd(100, 1.0));
        let (answers, _) = d.for_tick(10, 3).unwrap();
        assert!(10 - answers > 3);
        // The controller stopped: the newest is too old and is reported as it is.
        assert_eq!(c.for_tick(20, 3), Some((6, 6.0)));
    }
}
