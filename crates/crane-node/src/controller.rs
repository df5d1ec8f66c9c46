//! The controller process loop: wake on a new sensor sample, run the configured law
//! (wrapped in its force limit), publish `command[seq]`, wake the I/O process.
//!
//! Two ways to wake (config `runtime.controller_wake`, measured in docs/realtime.md):
//! - `event`: block on the `sensor-ready` event the I/O process sends after each sample;
//! - `poll`: an own absolute schedule on the I/O process's tick grid, `poll_offset_us`
//!   behind it, reading whatever sample is there.
//!
//! What it works to follows the supervisor's verdicts ([`crate::intent`]): until an
//! operator sends a set-point the law holds the trolley where the first sample found
//! it; a trip cancels the move; while the supervisor is "recovering" the recovery law
//! (`[control.recovery]`, limited to `supervisor.recovery_max_force_n`) holds where the
//! recovery began and damps the swing. A set-point outside the rail
//! (`supervisor.rail_min_m`, `supervisor.rail_max_m`) is refused; each is answered on
//! `action` with the tick it took effect at. Each sample's `seq` is checked: samples it
//! never saw are counted. The loop runs inside [`crate::runner`]: one step is one wake-up.

use crate::error::NodeError;
use crate::intent::{Intent, Law, Plan, Supervision, SupervisorMode};
use crate::report::ProcessReport;
use crate::runner::{self, Flow, Operator, Run, Scheduling, Setup, Task};
use crate::status::Counters;
use crane_config::{Config, WakeMode};
use crane_control::{AnyController, Command, Limited, Lqr, Setpoint};
use crane_envelope::Check;
use crane_ipc::{
    ActionKind, ActionSample, CommandSample, NO_STATE, ProcessKind, Reason, Rig, SensorSample,
    SetpointSample, SupervisorSample, SupervisorState, command_flags,
};
use crane_plant::State;
use crane_tick::{Shutdown, Ticker, TimingStats, monotonic_ns};
use std::time::Duration;

/// How long one wait for a sample lasts before the loop looks at the shutdown flag.
const IDLE_WAIT: Duration = Duration::from_millis(50);

/// Run the controller of `config` until stopped (SIGINT/SIGTERM or a `stop` request).
pub fn run_controller(config: &Config, shutdown: &Shutdown) -> Result<ProcessReport, NodeError> {
    let law = config
        .control
        .build(&config.source_name)
        .map_err(|e| NodeError::Config(e.to_string()))?;
    let recovery_law = config
        .control
        .build_recovery(&config.source_name, config.supervisor.recovery.max_force_n)
        .map_err(|e| NodeError::Config(e.to_string()))?;
    let rt = &config.runtime;
    let setup = Setup {
        process: ProcessKind::Controller,
        prefix: &rt.service_prefix,
        scheduling: Scheduling::Realtime(&rt.controller),
    };
    runner::run(setup, |rig| {
        Ok(ControllerTask {
            ports: Ports::open(rig)?,
            law,
            recovery_law,
            config,
            shutdown,
            period_ns: (config.control.period_s * 1e9).round() as u64,
            ticker: None,
            stats: TimingStats::new(),
            steps: 0,
            lost: 0,
            last: None,
            intent: Intent::new(),
            verdict: None,
            latest_state: NO_STATE,
            answers: 0,
        })
    })
}

/// The controller's ports on the rig, besides the operator's.
struct Ports {
    command_pub: crane_ipc::Pub<CommandSample>,
    sensor_sub: crane_ipc::Sub<SensorSample>,
    ready: crane_ipc::Listen,
    answer: crane_ipc::Notify,
    setpoint_sub: crane_ipc::Sub<SetpointSample>,
    verdict_sub: crane_ipc::Sub<SupervisorSample>,
    action_pub: crane_ipc::Pub<ActionSample>,
}

impl Ports {
    fn open(rig: &Rig) -> Result<Self, NodeError> {
        Ok(Ports {
            command_pub: rig.command()?.publisher(rig)?,
            sensor_sub: rig.sensor()?.subscriber(4)?,
            ready: rig.sensor_ready()?.listener()?,
            answer: rig.answer()?.notifier()?,
            setpoint_sub: rig.setpoint()?.subscriber(16)?,
            verdict_sub: rig.supervisor()?.subscriber(16)?,
            action_pub: rig.action()?.publisher(rig)?,
        })
    }
}

/// The controller loop as a [`Task`]: one step is one wake-up.
struct ControllerTask<'a> {
    ports: Ports,
    law: Limited<AnyController>,
    recovery_law: Limited<Lqr>,
    config: &'a Config,
    shutdown: &'a Shutdown,
    period_ns: u64,
    /// Poll mode: the own schedule, once the I/O process's grid is known.
    ticker: Option<Ticker>,
    stats: TimingStats,
    steps: u64,
    lost: u64,
    last: Option<SensorSample>,
    intent: Intent,
    verdict: Option<Supervision>,
    /// The newest verdict's state code ([`NO_STATE`] before the first).
    latest_state: u32,
    /// Answers published on `action`.
    answers: u64,
}

/// How a wait for the next sample ended.
enum Wake {
    /// Woken: look for a sample.
    Woke,
    /// Event mode: nothing came within [`IDLE_WAIT`]; look at the requests.
    Idle,
    /// Poll mode, before the first sample: nothing came; wait again.
    NotYet,
}

impl ControllerTask<'_> {
    fn wake(&mut self) -> Result<Wake, NodeError> {
        Ok(match self.config.runtime.controller_wake {
            WakeMode::Event if !self.ports.ready.wait(IDLE_WAIT)? => Wake::Idle,
            WakeMode::Event => Wake::Woke,
            WakeMode::Poll => match self.ticker.as_mut() {
                Some(t) => {
                    t.wait();
                    Wake::Woke
                }
                // Learn the I/O process's grid from its first sample.
                None if self.ports.ready.wait(IDLE_WAIT)? => Wake::Woke,
                None => Wake::NotYet,
            },
        })
    }

    /// The newest sample, if it is one to answer; anything older that was waiting is
    /// skipped (and counted).
    fn take_sample(&mut self, woke_ns: u64) -> Result<Option<SensorSample>, NodeError> {
        let mut newest: Option<SensorSample> = None;
        self.ports.sensor_sub.drain(|s| newest = Some(s))?;
        let Some(sample) = newest else {
            return Ok(None);
        };
        if let Some(l) = self.last
            && sample.seq <= l.seq
        {
            if sample.seq < l.seq && sample.stamp_ns > l.stamp_ns {
                // The I/O process restarted (its seq began again): a new plant lifetime,
                // which the law starts afresh.
                tracing::warn!(
                    from = l.seq,
                    to = sample.seq,
                    "the I/O process restarted: the law starts afresh"
                );
                self.law.reset();
                self.last = None;
                self.intent.restart();
            } else {
                return Ok(None); // poll mode: no new sample this period
            }
        }
        if let Some(l) = &self.last {
            self.lost += sample.seq - l.seq - 1;
            // The law's clock follows the plant's: the ticks it did not see passed too,
            // and so did the time a stalled I/O process left the board's plant alone.
            self.law
                .skip(sample.periods_since(l, self.period_ns).saturating_sub(1));
        }
        self.last = Some(sample);
        let rt = &self.config.runtime;
        if rt.controller_wake == WakeMode::Poll && self.ticker.is_none() && sample.deadline_ns > 0 {
            let offset_ns = u64::from(rt.poll_offset_us) * 1000;
            let mut first = sample.deadline_ns + offset_ns;
            while first <= woke_ns {
                first += self.period_ns;
            }
            self.ticker = Some(Ticker::new(self.period_ns, first));
        }
        if sample.flags & crane_ipc::sensor_flags::FINAL != 0 {
            return Ok(None); // the I/O process is closing: it waits for no answer
        }
        Ok(Some(sample))
    }

    /// Take the operator's new set-points (one outside the rail is refused) and answer
    /// each on `action`, with the tick `seq` they take effect at.
    fn take_setpoints(&mut self, seq: u64) -> Result<(), NodeError> {
        let limits = &self.config.supervisor.limits;
        let (rail_min_m, rail_max_m) = (limits.rail_min_m, limits.rail_max_m);
        let (intent, answers, state) = (&mut self.intent, &mut self.answers, self.latest_state);
        let action_pub = &self.ports.action_pub;
        let mut sent = Ok(());
        self.ports.setpoint_sub.drain(|s| {
            let a = ActionSample::accepted(
                ActionKind::Move,
                ProcessKind::Controller,
                s.sender_pid,
                s.seq,
                s.stamp_ns,
            );
            let a = match s.target_m {
                // NaN is below every limit: refused with the low one.
                t if t.is_nan() || t < rail_min_m => {
                    a.refused(Reason::Check(Check::RailLow.code()), t, rail_min_m)
                }
                t if t > rail_max_m => {
                    a.refused(Reason::Check(Check::RailHigh.code()), t, rail_max_m)
                }
                t => {
                    intent.set_target(t);
                    a
                }
            };
            *answers += 1;
            if sent.is_ok() {
                sent = action_pub.send(ActionSample {
                    seq: *answers,
                    stamp_ns: monotonic_ns(),
                    tick: seq,
                    target_m: s.target_m,
                    state,
                    ..a
                });
            }
        })?;
        Ok(sent?)
    }

    /// Step the law the plan names on `sample`; the command and the time it took.
    fn control(&mut self, sample: &SensorSample, plan: &Plan) -> (Command, u64) {
        let measured = State {
            x_m: sample.x_m,
            v_m_per_s: sample.v_m_per_s,
            theta_rad: sample.theta_rad,
            omega_rad_per_s: sample.omega_rad_per_s,
        };
        // What the I/O process really applied over the last tick (zero while it held the
        // safe state): the model-based laws predict with it.
        self.law.observe_applied(sample.applied_force_n);
        let t0 = monotonic_ns();
        let setpoint = Setpoint {
            target_m: plan.target_m,
        };
        let c = match plan.law {
            Law::Configured => {
                if plan.reset_law {
                    self.law.reset();
                }
                self.law.step(&measured, &setpoint)
            }
            Law::Recovery => {
                if plan.reset_law {
                    self.recovery_law.reset();
                }
                self.recovery_law.step(&measured, &setpoint)
            }
        };
        (c, monotonic_ns() - t0)
    }
}

/// `command[seq]` for `sample`: the force and the law's diagnostics, for the logger.
fn command_sample(
    sample: &SensorSample,
    plan: &Plan,
    c: &Command,
    compute_ns: u64,
    woke_ns: u64,
) -> CommandSample {
    let d = &c.diagnostics;
    let mut flags = 0;
    for (on, flag) in [
        (c.saturated, command_flags::SATURATED),
        (c.non_finite, command_flags::NON_FINITE),
        (d.envelope_lost, command_flags::ENVELOPE_LOST),
        (plan.holding, command_flags::HOLDING),
        (plan.law == Law::Recovery, command_flags::RECOVERING),
        (plan.reset_law, command_flags::LAW_RESET),
    ] {
        if on {
            flags |= flag;
        }
    }
    CommandSample {
        seq: sample.seq,
        stamp_ns: monotonic_ns(),
        sensor_stamp_ns: sample.stamp_ns,
        force_n: c.force_n,
        raw_force_n: c.raw_force_n,
        target_m: plan.target_m,
        feedforward_n: d.feedforward_n,
        sliding_surface: d.sliding_surface,
        errors: d.errors,
        estimates: d.estimates,
        performance_bound: d.performance_bound,
        compute_ns: u32::try_from(compute_ns).unwrap_or(u32::MAX),
        flags,
        woke_ns,
    }
}

impl Task for ControllerTask<'_> {
    type Report = ProcessReport;

    fn started(&mut self, run: &Run) {
        let rt = &self.config.runtime;
        tracing::info!(
            prefix = rt.service_prefix,
            controller = self.config.control.kind.name(),
            wake = rt.controller_wake.name(),
            scheduling = run.scheduling,
            "{} running",
            run.process
        );
    }

    fn step(&mut self, operator: &mut Operator) -> Result<Flow, NodeError> {
        if self.shutdown.requested() {
            return Ok(Flow::Stop);
        }
        match self.wake()? {
            Wake::Woke => {}
            Wake::Idle => return stop_if_asked(operator),
            Wake::NotYet => return Ok(Flow::Continue),
        }
        let woke_ns = monotonic_ns();
        let Some(sample) = self.take_sample(woke_ns)? else {
            return Ok(Flow::Continue);
        };
        let (verdict, state) = (&mut self.verdict, &mut self.latest_state);
        self.ports.verdict_sub.drain(|v| {
            *verdict = Some(supervision(&v));
            *state = v.state;
        })?;
        self.take_setpoints(sample.seq)?;
        let plan = self.intent.plan(sample.x_m, self.verdict);
        let (c, compute_ns) = self.control(&sample, &plan);
        self.ports
            .command_pub
            .send(command_sample(&sample, &plan, &c, compute_ns, woke_ns))?;
        self.ports.answer.notify()?;
        self.steps += 1;
        self.stats
            .lateness
            .record_ns(woke_ns.saturating_sub(sample.stamp_ns));
        self.stats.compute.record_ns(compute_ns);
        stop_if_asked(operator)
    }

    fn status(&self) -> (Counters, &TimingStats) {
        let counters = Counters::without_overruns(self.steps, self.lost);
        (counters, &self.stats)
    }

    fn finish(self, run: Run) -> Result<ProcessReport, NodeError> {
        let overruns = self.ticker.as_ref().map_or(0, Ticker::overruns);
        Ok(ProcessReport::of_loop(
            run.process,
            (run.policy, run.scheduling),
            self.steps,
            overruns,
            self.lost,
            run.cleaned_up,
            self.stats.summary(),
        ))
    }
}

/// Operator requests for the controller: stop on `stop` (a `report` is the runner's).
fn stop_if_asked(operator: &mut Operator) -> Result<Flow, NodeError> {
    Ok(if operator.requests()?.stop {
        Flow::Stop
    } else {
        Flow::Continue
    })
}

/// What the controller needs of a verdict.
fn supervision(v: &SupervisorSample) -> Supervision {
    Supervision {
        state: match v.state() {
            Ok(SupervisorState::Armed) => SupervisorMode::Armed,
            Ok(SupervisorState::Recovering) => SupervisorMode::Recovering,
            Ok(SupervisorState::Tripped) | Err(_) => SupervisorMode::Tripped,
        },
        trips: v.trips,
    }
}
