//! The bare hop: the floor under the tick's sensor-to-command figure.
//!
//! Two processes, started from the rig's own binaries with the rig's own scheduling
//! and placement (`crane-sim --bare-hop` as the I/O process, `crane-controller
//! --bare-hop` as the controller, each with its `[runtime.*]` section), exchange the
//! rig's own samples over the rig's own channels (`sensor` + `sensor-ready`, then
//! `command` + `answer`) on a prefix of their own, with no work on either side: the
//! pinger owns a 1 ms tick at absolute deadlines, stamps a sensor sample, publishes it
//! and notifies; the echo wakes, takes it, stamps a command and publishes and notifies
//! it; the pinger waits for it as the I/O process waits for its answer. `cranectl
//! bench` runs it beside the rig and prints every figure as a ratio to it
//! (docs/realtime.md, "The floors").
//!
//! What it measures, per tick: `one_way` (sensor stamped to command stamped, the
//! counterpart of the rig's sensor-to-command), `echo_wake` (sensor stamped to the echo
//! awake), `round_trip` (sensor stamped to the pinger holding the answer), `publish`
//! (sensor stamped to its notification sent: one sample sent and one listener
//! notified, the least a process that answers a tick spends on it) and the pinger's
//! wake-up lateness.

use crate::error::NodeError;
use crate::runner::{self, Flow, Operator, Run, Scheduling, Setup, Task};
use crate::status::Counters;
use crane_config::Config;
use crane_ipc::{CommandSample, ProcessKind, Rig, SensorSample, sensor_flags};
use crane_tick::{Percentiles, Shutdown, Ticker, TimingStats, monotonic_ns};
use serde::{Deserialize, Serialize};
use std::time::Duration;

/// How long the echo waits for a sample before it looks at its requests again.
const IDLE_WAIT: Duration = Duration::from_millis(100);

/// Which side of the hop a process is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HopRole {
    /// Owns the tick and sends `ticks` samples (then a closing one), as the I/O process.
    Ping {
        /// Ticks to measure.
        ticks: u64,
    },
    /// Answers every sample, as the controller; stops at the closing sample.
    Echo,
}

/// What one side of the hop measured; one JSON line on stdout.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct HopReport {
    /// `crane-sim` (the pinger) or `crane-controller` (the echo).
    pub process: String,
    /// `ping` or `echo`.
    pub role: String,
    /// The scheduling it obtained.
    pub scheduling: String,
    /// Samples sent (ping) or answered (echo).
    pub samples: u64,
    /// Ping: ticks whose answer did not come within the command budget.
    pub unanswered: u64,
    /// Ping: deadlines missed.
    pub overruns: u64,
    /// Ping: sensor stamped to the echo's command stamped.
    pub one_way: Percentiles,
    /// Ping: sensor stamped to the echo awake.
    pub echo_wake: Percentiles,
    /// Ping: sensor stamped to the pinger holding the answer.
    pub round_trip: Percentiles,
    /// Ping: wake-up lateness after the deadline.
    pub lateness: Percentiles,
    /// Ping: sensor stamped to its notification sent (send + notify of one listener).
    #[serde(default)]
    pub publish: Percentiles,
}

/// Run one side of the hop on the rig of `config` (its own prefix: never a rig's).
pub fn run_hop(
    config: &Config,
    role: HopRole,
    shutdown: &Shutdown,
) -> Result<HopReport, NodeError> {
    let rt = &config.runtime;
    let (process, scheduling) = match role {
        HopRole::Ping { .. } => (ProcessKind::Simulator, Scheduling::Realtime(&rt.io)),
        HopRole::Echo => (
            ProcessKind::Controller,
            Scheduling::Realtime(&rt.controller),
        ),
    };
    let setup = Setup {
        process,
        prefix: &rt.service_prefix,
        scheduling,
    };
    let period_ns = (config.control.period_s * 1e9).round() as u64;
    let budget_ns = u64::from(rt.command_budget_us) * 1000;
    runner::run(setup, |rig| {
        HopTask::open(rig, role, period_ns, budget_ns, shutdown)
    })
}

/// One side's ports: what it sends and what it takes.
struct HopTask<'a> {
    role: HopRole,
    shutdown: &'a Shutdown,
    sensor_pub: Option<crane_ipc::Pub<SensorSample>>,
    ready: Option<crane_ipc::Notify>,
    answer_listen: Option<crane_ipc::Listen>,
    command_sub: Option<crane_ipc::Sub<CommandSample>>,
    sensor_sub: Option<crane_ipc::Sub<SensorSample>>,
    ready_listen: Option<crane_ipc::Listen>,
    command_pub: Option<crane_ipc::Pub<CommandSample>>,
    answer: Option<crane_ipc::Notify>,
    period_ns: u64,
    budget_ns: u64,
    ticker: Option<Ticker>,
    seq: u64,
    unanswered: u64,
    overruns: u64,
    /// `lateness`: the pinger's; `latency`: one way; `compute`: round trip.
    stats: TimingStats,
    echo_wake: crane_tick::LatencyHistogram,
    publish: crane_tick::LatencyHistogram,
}

impl<'a> HopTask<'a> {
    fn open(
        rig: &Rig,
        role: HopRole,
        period_ns: u64,
        budget_ns: u64,
        shutdown: &'a Shutdown,
    ) -> Result<Self, NodeError> {
        let mut t = HopTask {
            role,
            shutdown,
            sensor_pub: None,
            ready: None,
            answer_listen: None,
            command_sub: None,
            sensor_sub: None,
            ready_listen: None,
            command_pub: None,
            answer: None,
            period_ns,
            budget_ns,
            ticker: None,
            seq: 0,
            unanswered: 0,
            overruns: 0,
            stats: TimingStats::new(),
            echo_wake: crane_tick::LatencyHistogram::new(),
            publish: crane_tick::LatencyHistogram::new(),
        };
        match role {
            HopRole::Ping { .. } => {
                t.sensor_pub = Some(rig.sensor()?.publisher(rig)?);
                t.ready = Some(rig.sensor_ready()?.notifier()?);
                t.command_sub = Some(rig.command()?.subscriber(16)?);
                t.answer_listen = Some(rig.answer()?.listener()?);
            }
            HopRole::Echo => {
                t.sensor_sub = Some(rig.sensor()?.subscriber(16)?);
                t.ready_listen = Some(rig.sensor_ready()?.listener()?);
                t.command_pub = Some(rig.command()?.publisher(rig)?);
                t.answer = Some(rig.answer()?.notifier()?);
            }
        }
        Ok(t)
    }

    /// The pinger's tick: sleep to the deadline, send, wait for the answer.
    fn ping(&mut self, ticks: u64) -> Result<Flow, NodeError> {
        let period_ns = self.period_ns;
        let ticker = self
            .ticker
            .get_or_insert_with(|| Ticker::new(period_ns, monotonic_ns() + period_ns));
        let tick = ticker.wait();
        self.overruns += tick.missed;
        self.stats.lateness.record_ns(tick.lateness_ns);
        let k = self.seq;
        let last = k >= ticks || self.shutdown.requested();
        let (Some(sensor_pub), Some(ready), Some(command_sub), Some(answer)) = (
            &self.sensor_pub,
            &self.ready,
            &self.command_sub,
            &self.answer_listen,
        ) else {
            return Ok(Flow::Stop);
        };
        let stamp_ns = monotonic_ns();
        sensor_pub.send(SensorSample {
            seq: k,
            stamp_ns,
            deadline_ns: tick.deadline_ns,
            woke_ns: tick.woke_ns,
            flags: if last { sensor_flags::FINAL } else { 0 },
            ..SensorSample::default()
        })?;
        ready.notify()?;
        self.publish.record_ns(monotonic_ns() - stamp_ns);
        if last {
            return Ok(Flow::Stop);
        }
        let until = tick.deadline_ns + self.budget_ns;
        let mut got = None;
        loop {
            command_sub.drain(|c| {
                if c.seq == k {
                    got = Some(c);
                }
            })?;
            let now = monotonic_ns();
            if let Some(c) = got {
                self.stats
                    .latency
                    .record_ns(c.stamp_ns.saturating_sub(stamp_ns));
                self.echo_wake.record_ns(c.woke_ns.saturating_sub(stamp_ns));
                self.stats.compute.record_ns(now - stamp_ns);
                break;
            }
            if now >= until {
                self.unanswered += 1;
                break;
            }
            answer.wait(Duration::from_nanos(until - now))?;
        }
        self.seq = k + 1;
        Ok(Flow::Continue)
    }

    /// The echo's turn: wake on the sample, answer at once.
    fn echo(&mut self, operator: &mut Operator) -> Result<Flow, NodeError> {
        let (Some(sensor_sub), Some(ready), Some(command_pub), Some(answer)) = (
            &self.sensor_sub,
            &self.ready_listen,
            &self.command_pub,
            &self.answer,
        ) else {
            return Ok(Flow::Stop);
        };
        if !ready.wait(IDLE_WAIT)? {
            let stop = operator.requests()?.stop || self.shutdown.requested();
            return Ok(if stop { Flow::Stop } else { Flow::Continue });
        }
        let woke_ns = monotonic_ns();
        let mut newest = None;
        sensor_sub.drain(|s| newest = Some(s))?;
        let Some(s) = newest else {
            return Ok(Flow::Continue);
        };
        if s.flags & sensor_flags::FINAL != 0 {
            return Ok(Flow::Stop);
        }
        command_pub.send(CommandSample {
            seq: s.seq,
            stamp_ns: monotonic_ns(),
            sensor_stamp_ns: s.stamp_ns,
            woke_ns,
            ..CommandSample::default()
        })?;
        answer.notify()?;
        self.seq += 1;
        Ok(Flow::Continue)
    }
}

impl Task for HopTask<'_> {
    type Report = HopReport;

    fn started(&mut self, run: &Run) {
        tracing::info!(
            role = ?self.role,
            scheduling = run.scheduling,
            "{} running the bare hop",
            run.process
        );
    }

    fn step(&mut self, operator: &mut Operator) -> Result<Flow, NodeError> {
        match self.role {
            HopRole::Ping { ticks } => self.ping(ticks),
            HopRole::Echo => self.echo(operator),
        }
    }

    fn status(&self) -> (Counters, &TimingStats) {
        (
            Counters {
                ticks: self.seq,
                overruns: self.overruns,
                missed: self.unanswered,
            },
            &self.stats,
        )
    }

    fn finish(self, run: Run) -> Result<HopReport, NodeError> {
        let ping = matches!(self.role, HopRole::Ping { .. });
        Ok(HopReport {
            process: run.process.to_string(),
            role: if ping { "ping" } else { "echo" }.to_string(),
            scheduling: run.scheduling,
            samples: self.seq,
            unanswered: self.unanswered,
            overruns: self.overruns,
            one_way: self.stats.latency.summary(),
            echo_wake: self.echo_wake.summary(),
            round_trip: self.stats.compute.summary(),
            lateness: self.stats.lateness.summary(),
            publish: self.publish.summary(),
        })
    }
}
