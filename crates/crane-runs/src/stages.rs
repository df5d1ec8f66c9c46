//! Where a tick's time goes: the stage stamps the sensor, command and supervisor
//! samples carry, joined by tick, as the duration of each stage (docs/realtime.md,
//! "Where the time goes").
//!
//! One tick `k` on the wall clock, and the samples whose stamps mark it:
//!
//! | stamp | taken by | carried in |
//! |---|---|---|
//! | deadline | the I/O process's ticker | `sensor[k].deadline_ns` |
//! | I/O woke | the I/O process, back from its sleep | `sensor[k].woke_ns` |
//! | sensor stamped | the I/O process, device read | `sensor[k].stamp_ns` |
//! | sensor notified | the I/O process, publish and notify returned | `sensor[k+1].prev_notified_ns` |
//! | controller woke | the controller, back from its wait | `command[k].woke_ns` |
//! | command stamped | the controller, law computed, before its publish | `command[k].stamp_ns` |
//! | supervisor woke | the supervisor, back from its wait | `supervisor[k].woke_ns` |
//! | verdict stamped | the supervisor, judged, before its publish | `supervisor[k].stamp_ns` |
//! | answers in | the I/O process, with command and verdict | `sensor[k+1].prev_answered_ns` |
//! | force out | the I/O process, output written | `sensor[k+1].prev_applied_ns` |
//!
//! All are CLOCK_MONOTONIC on one machine, so differences across processes are
//! exact. A stage is counted for a tick only when both its stamps are there (a missing
//! sample, a wait that ended without an answer, a file of an older version, lockstep's
//! absent deadline); a stage that ends "before" it starts (a supervisor already awake
//! when the sample came) counts as 0. Pure: samples in, percentiles out.

use crane_ipc::{CommandSample, SensorSample, SupervisorSample};
use crane_tick::{DisplayNs, LatencyHistogram, Percentiles};
use serde::Serialize;

/// A stage of the tick, or a span across several.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Stage {
    /// Deadline to the I/O process awake: the wake-up lateness of the tick.
    IoWake,
    /// I/O awake to its sample stamped: the device read and the estimator.
    IoRead,
    /// Sample stamped to its publish and notification returned.
    IoPublish,
    /// Sample stamped to the controller awake.
    ControllerWake,
    /// Controller awake to its command stamped: taking the samples, the law.
    ControllerLaw,
    /// Sample stamped to the supervisor awake.
    SupervisorWake,
    /// Supervisor awake to its verdict stamped: requests, commands, the envelope.
    SupervisorJudge,
    /// The later of command and verdict stamped to the I/O process holding both.
    IoAnswered,
    /// Both answers in to the force out: the fail-safe decision and the output.
    IoApply,
    /// Sample stamped to command stamped (the figure `bench` has always shown).
    SensorToCommand,
    /// Sample stamped to verdict stamped.
    SensorToVerdict,
    /// Deadline to force out: the whole tick.
    DeadlineToApplied,
}

impl Stage {
    /// Every stage, in the order of the tick, then the spans.
    pub const ALL: [Stage; 12] = [
        Stage::IoWake,
        Stage::IoRead,
        Stage::IoPublish,
        Stage::ControllerWake,
        Stage::ControllerLaw,
        Stage::SupervisorWake,
        Stage::SupervisorJudge,
        Stage::IoAnswered,
        Stage::IoApply,
        Stage::SensorToCommand,
        Stage::SensorToVerdict,
        Stage::DeadlineToApplied,
    ];

    /// Its name in tables and JSON.
    pub fn name(self) -> &'static str {
        match self {
            Stage::IoWake => "io-wake",
            Stage::IoRead => "io-read",
            Stage::IoPublish => "io-publish",
            Stage::ControllerWake => "controller-wake",
            Stage::ControllerLaw => "controller-law",
            Stage::SupervisorWake => "supervisor-wake",
            Stage::SupervisorJudge => "supervisor-judge",
            Stage::IoAnswered => "io-answered",
            Stage::IoApply => "io-apply",
            Stage::SensorToCommand => "sensor-to-command",
            Stage::SensorToVerdict => "sensor-to-verdict",
            Stage::DeadlineToApplied => "deadline-to-applied",
        }
    }

    /// From which stamp to which, for a table's legend.
    pub fn span(self) -> &'static str {
        match self {
            Stage::IoWake => "deadline -> I/O woke",
            Stage::IoRead => "I/O woke -> sensor stamped",
            Stage::IoPublish => "sensor stamped -> published and notified",
            Stage::ControllerWake => "sensor stamped -> controller woke",
            Stage::ControllerLaw => "controller woke -> command stamped",
            Stage::SupervisorWake => "sensor stamped -> supervisor woke",
            Stage::SupervisorJudge => "supervisor woke -> verdict stamped",
            Stage::IoAnswered => "later answer stamped -> I/O has both",
            Stage::IoApply => "I/O has both -> force out",
            Stage::SensorToCommand => "sensor stamped -> command stamped",
            Stage::SensorToVerdict => "sensor stamped -> verdict stamped",
            Stage::DeadlineToApplied => "deadline -> force out",
        }
    }

    /// A span across stages, not one stage.
    pub fn is_span(self) -> bool {
        matches!(
            self,
            Stage::SensorToCommand | Stage::SensorToVerdict | Stage::DeadlineToApplied
        )
    }
}

/// One stage's durations over the ticks that had both its stamps.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StageTiming {
    /// Which.
    pub stage: Stage,
    /// Its percentiles; `count` is the ticks measured.
    #[serde(flatten)]
    pub timing: Percentiles,
}

/// Ticks kept open for their late stamps (a command or the next sensor sample):
/// far more than ever arrive out of order.
const WINDOW: usize = 256;

/// The stamps of one tick collected so far, ns (0: not seen).
#[derive(Debug, Clone, Copy, Default)]
struct Tick {
    seq: Option<u64>,
    deadline: u64,
    io_woke: u64,
    sensor: u64,
    notified: u64,
    answered: u64,
    applied: u64,
    controller_woke: u64,
    command: u64,
    supervisor_woke: u64,
    verdict: u64,
}

/// The durations of every stage, from samples fed in any interleaving of channels
/// (each channel in order).
pub struct StageTimes {
    open: Box<[Tick; WINDOW]>,
    stages: Vec<LatencyHistogram>,
}

impl Default for StageTimes {
    fn default() -> Self {
        Self::new()
    }
}

impl StageTimes {
    /// Nothing measured yet. Allocates its histograms and window once.
    pub fn new() -> Self {
        StageTimes {
            open: Box::new([Tick::default(); WINDOW]),
            stages: Stage::ALL.iter().map(|_| LatencyHistogram::new()).collect(),
        }
    }

    /// A sensor sample: its tick's first stamps, and the previous tick's last.
    pub fn sensor(&mut self, s: &SensorSample) {
        if let Some(t) = self.tick(s.seq) {
            t.deadline = s.deadline_ns;
            t.io_woke = s.woke_ns;
            t.sensor = s.stamp_ns;
        }
        if let Some(prev) = s.seq.checked_sub(1)
            && let Some(t) = self.tick(prev)
        {
            t.notified = s.prev_notified_ns;
            t.answered = s.prev_answered_ns;
            t.applied = s.prev_applied_ns;
        }
    }

    /// A command: the controller's stamps of the tick it answers.
    pub fn command(&mut self, c: &CommandSample) {
        if let Some(t) = self.tick(c.seq) {
            t.controller_woke = c.woke_ns;
            t.command = c.stamp_ns;
        }
    }

    /// A verdict: the supervisor's stamps of the tick it judged.
    pub fn verdict(&mut self, v: &SupervisorSample) {
        if let Some(t) = self.tick(v.seq) {
            t.supervisor_woke = v.woke_ns;
            t.verdict = v.stamp_ns;
        }
    }

    /// Every stage's percentiles over the ticks closed so far and the ones still
    /// open, in [`Stage::ALL`] order.
    pub fn summary(&mut self) -> Vec<StageTiming> {
        for i in 0..WINDOW {
            let t = std::mem::take(&mut self.open[i]);
            self.close(&t);
        }
        Stage::ALL
            .iter()
            .zip(&self.stages)
            .map(|(&stage, h)| StageTiming {
                stage,
                timing: h.summary(),
            })
            .collect()
    }

    /// The open tick `seq`, closing the one it replaces in the window; `None` for a
    /// tick already closed.
    fn tick(&mut self, seq: u64) -> Option<&mut Tick> {
        let i = (seq % WINDOW as u64) as usize;
        match self.open[i].seq {
            Some(s) if s == seq => {}
            Some(s) if s > seq => return None,
            _ => {
                let old = std::mem::replace(
                    &mut self.open[i],
                    Tick {
                        seq: Some(seq),
                        ..Tick::default()
                    },
                );
                self.close(&old);
            }
        }
        Some(&mut self.open[i])
    }

    /// Record the stages of a tick whose stamps are all in.
    fn close(&mut self, t: &Tick) {
        if t.seq.is_none() {
            return;
        }
        let last_answer = if t.command != 0 && t.verdict != 0 {
            t.command.max(t.verdict)
        } else {
            0
        };
        for (i, stage) in Stage::ALL.iter().enumerate() {
            let (from, to) = match stage {
                Stage::IoWake => (t.deadline, t.io_woke),
                Stage::IoRead => (t.io_woke, t.sensor),
                Stage::IoPublish => (t.sensor, t.notified),
                Stage::ControllerWake => (t.sensor, t.controller_woke),
                Stage::ControllerLaw => (t.controller_woke, t.command),
                Stage::SupervisorWake => (t.sensor, t.supervisor_woke),
                Stage::SupervisorJudge => (t.supervisor_woke, t.verdict),
                Stage::IoAnswered => (last_answer, t.answered),
                Stage::IoApply => (t.answered, t.applied),
                Stage::SensorToCommand => (t.sensor, t.command),
                Stage::SensorToVerdict => (t.sensor, t.verdict),
                Stage::DeadlineToApplied => (t.deadline, t.applied),
            };
            if from != 0 && to != 0 {
                self.stages[i].record_ns(to.saturating_sub(from));
            }
        }
    }
}

/// The stage breakdown as a text table: each stage's span, ticks measured, p50, p99,
/// p99.9 and max; the spans across stages after a blank line.
pub fn table(stages: &[StageTiming]) -> String {
    let mut out = format!(
        "  {:20} {:42} {:>7} {:>9} {:>9} {:>9} {:>9}\n",
        "stage", "from -> to", "ticks", "p50", "p99", "p99.9", "max"
    );
    let mut spans = false;
    for t in stages {
        if t.stage.is_span() && !spans {
            spans = true;
            out.push('\n');
        }
        let p = t.timing;
        let ns = |v: u64| {
            if p.count == 0 {
                "-".to_string()
            } else {
                DisplayNs(v).to_string()
            }
        };
        out.push_str(&format!(
            "  {:20} {:42} {:>7} {:>9} {:>9} {:>9} {:>9}\n",
            t.stage.name(),
            t.stage.span(),
            p.count,
            ns(p.p50_ns),
            ns(p.p99_ns),
            ns(p.p999_ns),
            ns(p.max_ns)
        ));
    }
    out
}

/// The stages of a recorded run, from its samples.
pub fn of_records(
    sensors: &[SensorSample],
    commands: &[CommandSample],
    verdicts: &[SupervisorSample],
) -> Vec<StageTiming> {
    let mut times = StageTimes::new();
    // A tick stays open until the tick one window later comes: fed interleaved in tick
    // order, every stamp of a tick comes while it is open.
    let (mut c, mut v) = (0, 0);
    for s in sensors {
        times.sensor(s);
        while c < commands.len() && commands[c].seq <= s.seq {
            times.command(&commands[c]);
            c += 1;
        }
        while v < verdicts.len() && verdicts[v].seq <= s.seq {
            times.verdict(&verdicts[v]);
            v += 1;
        }
    }
    for cmd in &commands[c..] {
        times.command(cmd);
    }
    for verdict in &verdicts[v..] {
        times.verdict(verdict);
    }
    times.summary()
}

#[cfg(test)]
mod tests {
    use super::*;

    const US: u64 = 1_000;

    /// Tick `k` at `base`: deadline, woke +5 us, stamped +8, notified +12; controller
    /// woke +30, command +40; supervisor woke +25, verdict +35; both in +45, out +47.
    fn tick(k: u64, base: u64) -> (SensorSample, CommandSample, SupervisorSample) {
        let s = SensorSample {
            seq: k,
            deadline_ns: base,
            woke_ns: base + 5 * US,
            stamp_ns: base + 8 * US,
            ..SensorSample::default()
        };
        let c = CommandSample {
            seq: k,
            woke_ns: base + 30 * US,
            stamp_ns: base + 40 * US,
            sensor_stamp_ns: s.stamp_ns,
            ..CommandSample::default()
        };
        let v = SupervisorSample {
            seq: k,
            woke_ns: base + 25 * US,
            stamp_ns: base + 35 * US,
            sensor_stamp_ns: s.stamp_ns,
            ..SupervisorSample::default()
        };
        (s, c, v)
    }

    fn next_carries(mut next: SensorSample, base: u64) -> SensorSample {
        next.prev_notified_ns = base + 12 * US;
        next.prev_answered_ns = base + 45 * US;
        next.prev_applied_ns = base + 47 * US;
        next
    }

    fn p50(summary: &[StageTiming], stage: Stage) -> (u64, u64) {
        let t = summary.iter().find(|t| t.stage == stage).unwrap().timing;
        (t.count, t.p50_ns)
    }

    #[test]
    fn each_stage_is_the_difference_of_its_two_stamps() {
        const MS: u64 = 1_000_000;
        let mut sensors = Vec::new();
        let (mut commands, mut verdicts) = (Vec::new(), Vec::new());
        for k in 0..100 {
            let (s, c, v) = tick(k, 1_000 * MS + k * MS);
            let s = if k == 0 {
                s
            } else {
                next_carries(s, 1_000 * MS + (k - 1) * MS)
            };
            sensors.push(s);
            commands.push(c);
            verdicts.push(v);
        }
        let got = of_records(&sensors, &commands, &verdicts);
        let near = |ns: u64, us: u64| ns.abs_diff(us * US) <= us * US / 100 + 1;
        for (stage, us, count) in [
            (Stage::IoWake, 5, 100),
            (Stage::IoRead, 3, 100),
            (Stage::ControllerWake, 22, 100),
            (Stage::ControllerLaw, 10, 100),
            (Stage::SupervisorWake, 17, 100),
            (Stage::SupervisorJudge, 10, 100),
            (Stage::SensorToCommand, 32, 100),
            (Stage::SensorToVerdict, 27, 100),
            // The last tick's closing stamps come with a sample that never came.
            (Stage::IoPublish, 4, 99),
            (Stage::IoAnswered, 5, 99),
            (Stage::IoApply, 2, 99),
            (Stage::DeadlineToApplied, 47, 99),
        ] {
            let (n, ns) = p50(&got, stage);
            assert_eq!(n, count, "{stage:?}");
            assert!(near(ns, us), "{stage:?}: {ns} ns, not {us} us");
        }
    }

    #[test]
    fn a_missing_stamp_leaves_its_stages_out_and_lockstep_has_no_deadline() {
        let mut times = StageTimes::new();
        let (mut s, c, _) = tick(7, 0);
        // Lockstep: no deadline; and no verdict came.
        s.deadline_ns = 0;
        s.woke_ns = 50 * US;
        s.stamp_ns = 58 * US;
        times.sensor(&s);
        times.command(&CommandSample {
            woke_ns: 80 * US,
            stamp_ns: 90 * US,
            ..c
        });
        let got = times.summary();
        assert_eq!(p50(&got, Stage::IoWake).0, 0);
        assert_eq!(p50(&got, Stage::DeadlineToApplied).0, 0);
        assert_eq!(p50(&got, Stage::SupervisorJudge).0, 0);
        assert_eq!(p50(&got, Stage::IoAnswered).0, 0, "needs both answers");
        assert_eq!(p50(&got, Stage::IoRead).0, 1);
        assert_eq!(p50(&got, Stage::SensorToCommand).0, 1);
    }

    #[test]
    fn a_supervisor_already_awake_counts_zero_and_a_closed_tick_takes_no_stamp() {
        let mut times = StageTimes::new();
        let (s, _, v) = tick(3, 10_000 * US);
        times.sensor(&s);
        times.verdict(&SupervisorSample {
            woke_ns: s.stamp_ns - US,
            ..v
        });
        // A tick a window later closes tick 3; a late verdict for 3 is ignored.
        let (later, _, _) = tick(3 + WINDOW as u64, 20_000 * US);
        times.sensor(&later);
        times.verdict(&v);
        let got = times.summary();
        assert_eq!(p50(&got, Stage::SupervisorWake), (1, 0));
        assert_eq!(p50(&got, Stage::IoRead).0, 2);
    }
}
