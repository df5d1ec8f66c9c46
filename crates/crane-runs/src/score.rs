//! Scoring the moves of a run from its samples as they come, live (`cranectl run`) or
//! from a run file (`cranectl report`): the same pairing of each sensor sample with the
//! command of its tick and the force applied over it, so both score a run identically.
//!
//! A run is split into moves where the controller takes a new set-point: at the first
//! command that works to a target other than the one before (a command that holds, at
//! start-up or after a trip, ends the target before it, so the same target sent again
//! is a new move). Each move is scored against its own target, from its first tick to
//! the next move's.

use crate::summary::Scored;
use crate::trajectory::Trajectory;
use crane_config::Config;
use crane_control::{Command as LimitedCommand, Diagnostics};
use crane_ipc::{CommandSample, SensorSample, SupervisorSample, command_flags, sensor_flags};
use crane_metrics::{MetricSample, Metrics, MetricsAccumulator, MetricsSpec};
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

/// One move being scored.
struct MoveScore {
    start_tick: u64,
    target_m: f64,
    start_m: Option<f64>,
    accumulator: MetricsAccumulator,
}

/// One move of a run, scored against its own target.
#[derive(Debug, Clone, Copy)]
pub struct ScoredMove {
    /// 1, 2, ... in the run.
    pub number: usize,
    /// The sensor tick it began at (the first command working to its target).
    pub start_tick: u64,
    /// Its start, s after the run's first move began.
    pub start_s: f64,
    /// Its target, m.
    pub target_m: f64,
    /// Where its first scored sample found the trolley, m.
    pub start_m: f64,
    /// Its metrics, with time from its own start.
    pub metrics: Metrics,
}

/// Scores the moves from the samples as they come.
pub struct Score {
    spec: MetricsSpec,
    disturbance: crane_plant::Disturbance,
    period_s: f64,
    ticks: u64,
    /// The sensor tick the first move began at (the first command after the set-point).
    start: Option<u64>,
    /// Where each move begins, `(tick, target)`, not yet reached by the scoring.
    starts: VecDeque<(u64, f64)>,
    /// The target of the newest command that was not holding (`None` after one that
    /// held).
    last_target: Option<f64>,
    current: Option<MoveScore>,
    done: Vec<ScoredMove>,
    /// Commands not yet paired with their tick.
    commands: VecDeque<CommandSample>,
    /// The previous sensor sample, waiting for the force of its tick.
    pending: Option<SensorSample>,
    last_seq: Option<u64>,
    scored: u64,
    final_seen: bool,
    /// What was seen on the channels.
    pub counts: MonitorCounts,
    last_verdict: Option<SupervisorSample>,
}

impl Score {
    /// A scorer of a run of `ticks` ticks from its first move on, on the state `scored`
    /// says.
    pub fn new(config: &Config, ticks: u64, scored: Scored) -> Self {
        Score {
            spec: scored.spec(config),
            disturbance: config.plant.disturbance,
            period_s: config.control.period_s,
            ticks,
            start: None,
            starts: VecDeque::new(),
            last_target: None,
            current: None,
            done: Vec::new(),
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
        if c.flags & command_flags::HOLDING != 0 {
            self.last_target = None;
        } else if self.last_target != Some(c.target_m) {
            self.start.get_or_insert(c.seq);
            self.starts.push_back((c.seq, c.target_m));
            self.last_target = Some(c.target_m);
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
            let period_s = self.period_s;
            if let Some(m) = self.move_at(prev.seq) {
                m.start_m.get_or_insert(rec.truth.x_m);
                m.accumulator.push(&MetricSample {
                    t_s: (prev.seq - m.start_tick) as f64 * period_s,
                    ..rec.metric_sample()
                });
            }
            trajectory.write(&rec);
            self.scored += 1;
        }
        self.pending = Some(s);
    }

    /// The move tick `seq` belongs to: a new one if a move began at or before it (none
    /// before the first move's start).
    fn move_at(&mut self, seq: u64) -> Option<&mut MoveScore> {
        while let Some(&(tick, target_m)) = self.starts.front()
            && (tick <= seq || self.current.is_none())
        {
            self.starts.pop_front();
            self.finish_move();
            self.current = Some(MoveScore {
                start_tick: tick,
                target_m,
                start_m: None,
                accumulator: MetricsAccumulator::new(self.spec, target_m, self.period_s),
            });
        }
        self.current.as_mut()
    }

    fn finish_move(&mut self) {
        if let Some(m) = self.current.take() {
            let first = self.start.unwrap_or(m.start_tick);
            self.done.push(ScoredMove {
                number: self.done.len() + 1,
                start_tick: m.start_tick,
                start_s: m.start_tick.saturating_sub(first) as f64 * self.period_s,
                target_m: m.target_m,
                start_m: m.start_m.unwrap_or(m.target_m),
                metrics: m.accumulator.finish(),
            });
        }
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

    /// The moves, scored, in order (none if no move began, or none was scored).
    pub fn moves(mut self) -> Vec<ScoredMove> {
        self.finish_move();
        self.done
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

#[cfg(test)]
mod tests {
    use super::*;

    fn sensor(seq: u64, x_m: f64) -> SensorSample {
        SensorSample {
            seq,
            stamp_ns: seq * 1_000_000,
            x_m,
            truth: [x_m, 0.0, 0.0, 0.0],
            flags: sensor_flags::TRUTH_VALID,
            ..SensorSample::default()
        }
    }

    fn command(seq: u64, target_m: f64, holding: bool) -> CommandSample {
        CommandSample {
            seq,
            target_m,
            flags: if holding { command_flags::HOLDING } else { 0 },
            ..CommandSample::default()
        }
    }

    /// A trolley that sits at 0 while holding, then jumps to each target.
    #[test]
    fn a_run_is_split_at_each_new_target_and_each_move_is_scored_on_its_own() {
        let config = Config::default_sim();
        let mut score = Score::new(&config, 10_000, Scored::TrueState);
        let mut none = Trajectory::create(None).unwrap();
        // Ticks 0..100 hold; 100..1100 to 0.4; 1100..1400 holding after a trip at 0.4;
        // 1400..2400 to 0.4 again (a new move); 2400..3400 to 0.1.
        let plan = |k: u64| match k {
            0..100 => (0.0, true),
            100..1100 => (0.4, false),
            1100..1400 => (0.4, true),
            1400..2400 => (0.4, false),
            _ => (0.1, false),
        };
        for k in 0..3400 {
            let (target, holding) = plan(k);
            score.command(command(k, target, holding));
            let x = if k < 150 {
                0.0
            } else if k < 2450 {
                0.4
            } else {
                0.1
            };
            score.sensor(sensor(k, x), &mut none);
        }
        let moves = score.moves();
        let got: Vec<(usize, u64, f64, f64)> = moves
            .iter()
            .map(|m| (m.number, m.start_tick, m.target_m, m.start_m))
            .collect();
        assert_eq!(
            got,
            [(1, 100, 0.4, 0.0), (2, 1400, 0.4, 0.4), (3, 2400, 0.1, 0.4)]
        );
        // Each against its own target, its time from its own start: the first arrives
        // 50 ticks in, the third too; the second starts where it ends.
        let arrived: Vec<f64> = moves
            .iter()
            .map(|m| m.metrics.transport_time_s.unwrap())
            .collect();
        for (got, want) in arrived.iter().zip([0.05, 0.0, 0.05]) {
            assert!((got - want).abs() < 1e-9, "{arrived:?}");
        }
        assert!(
            moves
                .iter()
                .all(|m| m.metrics.final_position_error_m == 0.0)
        );
        assert!((moves[2].start_s - 2.3).abs() < 1e-9);
        // Scored up to the next move's start (the last: the last sample but one, whose
        // force the last carries).
        let samples: Vec<u64> = moves.iter().map(|m| m.metrics.samples).collect();
        assert_eq!(samples, [1300, 1000, 999]);
    }
}
