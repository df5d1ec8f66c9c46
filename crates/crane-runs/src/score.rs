//! Scoring a move from its samples as they come, live (`cranectl run`) or from a run
//! file (`cranectl report`): the same pairing of each sensor sample with the command of
//! its tick and the force applied over it, so both score a run identically.

use crate::summary::Scored;
use crate::trajectory::Trajectory;
use crane_config::Config;
use crane_control::{Command as LimitedCommand, Diagnostics};
use crane_ipc::{CommandSample, SensorSample, SupervisorSample, command_flags, sensor_flags};
use crane_metrics::{Metrics, MetricsAccumulator};
use crane_sensing::Measurement;
use crane_simulator::TickRecord;
use serde::Serialize;
use std::collections::VecDeque;

/// What the scorer saw on the channels.
#[derive(Debug, Default, Clone, Serialize)]
pub struct MonitorCounts {
    /// Sensor samples received.
    pub sensor_samples: u64,
    /// Command samples received.
    pub command_samples: u64,
    /// Sensor samples cranectl did not receive (gaps in `seq`): the metrics are then
    /// incomplete, and the run says so.
    pub sensor_gaps: u64,
    /// Ticks of the move with no command for their tick (zero force was applied).
    pub ticks_without_command: u64,
    /// Ticks of the move the output was held in its safe state (supervisor tripped or
    /// silent, or a hardware stop input).
    pub safe_state_ticks: u64,
    /// The supervisor's trips during the run, from its last verdict.
    pub supervisor_trips: u64,
    /// Its last trip, in words (none: never tripped after arming).
    pub last_trip: Option<String>,
    /// Ticks outside the eq. (15) envelope, with `supervisor.eq15 = "warn"`.
    pub eq15_warnings: u32,
}

/// Scores the move from the samples as they come.
pub struct Score {
    accumulator: MetricsAccumulator,
    disturbance: crane_plant::Disturbance,
    period_s: f64,
    ticks: u64,
    /// The sensor tick the move began at (the first command after the set-point).
    start: Option<u64>,
    /// Commands not yet paired with their tick.
    commands: VecDeque<CommandSample>,
    /// The previous sensor sample, waiting for the force of its tick.
    pending: Option<SensorSample>,
    last_seq: Option<u64>,
    scored: u64,
    /// Where the first scored sample found the trolley.
    start_m: Option<f64>,
    final_seen: bool,
    /// What was seen on the channels.
    pub counts: MonitorCounts,
    last_verdict: Option<SupervisorSample>,
}

impl Score {
    /// A scorer of a move of `ticks` ticks to `config`'s target, on the state `scored` says.
    pub fn new(config: &Config, ticks: u64, scored: Scored) -> Self {
        Score {
            accumulator: MetricsAccumulator::new(
                scored.spec(config),
                config.control.target_m,
                config.control.period_s,
            ),
            start_m: None,
            disturbance: config.plant.disturbance,
            period_s: config.control.period_s,
            ticks,
            start: None,
            commands: VecDeque::new(),
            pending: None,
            last_seq: None,
            scored: 0,
            final_seen: false,
            counts: MonitorCounts::default(),
            last_verdict: None,
        }
    }

    /// A command sample, kept until its tick's sensor sample is scored.
    pub fn command(&mut self, c: CommandSample) {
        self.counts.command_samples += 1;
        if self.start.is_none() && c.flags & command_flags::HOLDING == 0 {
            self.start = Some(c.seq);
        }
        self.commands.push_back(c);
    }

    /// A sensor sample: it scores the previous one, whose applied force it carries, and
    /// writes its row to `trajectory`.
    pub fn sensor(&mut self, s: SensorSample, trajectory: &mut Trajectory) {
        self.counts.sensor_samples += 1;
        if let Some(l) = self.last_seq
            && s.seq > l + 1
        {
            self.counts.sensor_gaps += s.seq - l - 1;
            self.pending = None; // its force is lost with the gap
        }
        self.last_seq = Some(s.seq);
        if s.flags & sensor_flags::FINAL != 0 {
            self.final_seen = true;
        }
        if let Some(prev) = self.pending.take()
            && let Some(start) = self.start
            && prev.seq >= start
            && self.scored < self.ticks
        {
            let command = self.command_for(prev.seq);
            if command.is_none() {
                self.counts.ticks_without_command += 1;
            }
            if s.flags & sensor_flags::SAFE_STATE != 0 {
                self.counts.safe_state_ticks += 1;
            }
            let rec = record(&prev, command, s.applied_force_n, prev.seq - start, self);
            self.start_m.get_or_insert(rec.truth.x_m);
            self.accumulator.push(&rec.metric_sample());
            trajectory.write(&rec);
            self.scored += 1;
        }
        self.pending = Some(s);
    }

    /// The command that answered tick `seq`, dropping older ones.
    fn command_for(&mut self, seq: u64) -> Option<CommandSample> {
        while self.commands.front().is_some_and(|c| c.seq < seq) {
            self.commands.pop_front();
        }
        match self.commands.front() {
            Some(c) if c.seq == seq => self.commands.pop_front(),
            _ => None,
        }
    }

    /// The supervisor's newest verdict.
    pub fn verdict(&mut self, v: SupervisorSample) {
        self.last_verdict = Some(v);
    }

    /// The newest verdict seen.
    pub fn last_verdict(&self) -> Option<SupervisorSample> {
        self.last_verdict
    }

    /// The newest sensor tick seen.
    pub fn last_seq(&self) -> Option<u64> {
        self.last_seq
    }

    /// The move has begun: a command not holding has been seen.
    pub fn started(&self) -> bool {
        self.start.is_some()
    }

    /// The move has run its ticks.
    pub fn move_done(&self) -> bool {
        self.scored >= self.ticks
    }

    /// Nothing more will come: the I/O process's final sample was seen.
    pub fn finished(&self) -> bool {
        self.final_seen
    }

    /// Where the move started: the trolley at the first scored sample.
    pub fn start_m(&self) -> Option<f64> {
        self.start_m
    }

    /// The move's metrics.
    pub fn metrics(self) -> Metrics {
        self.accumulator.finish()
    }
}

/// The tick record of `sensor[k]`, its command, and the force applied over it.
fn record(
    s: &SensorSample,
    c: Option<CommandSample>,
    applied_force_n: f64,
    move_tick: u64,
    score: &Score,
) -> TickRecord {
    let t_s = move_tick as f64 * score.period_s;
    let c = c.unwrap_or_default();
    TickRecord {
        tick: move_tick,
        t_s,
        // On the board there is no truth: the metrics are of what the sensors say.
        truth: s.true_state().unwrap_or_else(|| s.estimate()),
        measurement: Measurement {
            position_counts: s.position_counts,
            angle_counts: s.angle_counts,
            estimate: s.estimate(),
        },
        command: LimitedCommand {
            force_n: applied_force_n,
            raw_force_n: c.raw_force_n,
            saturated: c.flags & command_flags::SATURATED != 0,
            non_finite: c.flags & command_flags::NON_FINITE != 0,
            diagnostics: Diagnostics {
                feedforward_n: c.feedforward_n,
                sliding_surface: c.sliding_surface,
                errors: c.errors,
                estimates: c.estimates,
                performance_bound: c.performance_bound,
                envelope_lost: c.flags & command_flags::ENVELOPE_LOST != 0,
                reference: None,
            },
        },
        disturbance_n: score.disturbance.force_n(t_s),
    }
}
