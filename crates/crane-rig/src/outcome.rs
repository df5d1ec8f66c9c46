//! What a run of the rig produced, and its text for people: the timing table, the
//! run file, the bench figures.

use crate::RigError;
use crate::children::ChildEnd;
use crate::floor::{Floors, Ratio, RigFigures};
use crane_node::{LoggerReport, ProcessReport};
use crane_runs::stages::{self, StageTiming};
use crane_runs::{MonitorCounts, Scoring};
use crane_tick::{DisplayNs, Percentiles};
use serde::Serialize;
use std::path::PathBuf;

/// Everything a run produced.
#[derive(Debug, Serialize)]
pub struct RigOutcome {
    /// `realtime` or `lockstep`.
    pub mode: &'static str,
    /// The service prefix it ran on.
    pub prefix: String,
    /// The moves, scored each against its own target, and the run's totals (the last
    /// move's figures also at the top level of the JSON).
    #[serde(flatten)]
    pub scoring: Scoring,
    /// The ticks the run was to score (`totals` and each move say how many were).
    pub move_ticks: u64,
    /// The monitor's view of the channels.
    pub monitor: MonitorCounts,
    /// Where the ticks' time went, stage by stage, from the samples cranectl saw
    /// (docs/realtime.md, "Where the time goes").
    pub stages: Vec<StageTiming>,
    /// What each process reported when it stopped.
    pub processes: Vec<ProcessReport>,
    /// What the logger wrote (absent with `--no-log`, or when it did not stop cleanly).
    pub logger: Option<LoggerReport>,
    /// The run file, also when the logger could not say (it died): then it has no end
    /// record, and `cranectl report` reads it up to its last whole record.
    pub run_file: Option<String>,
    /// cranectl was stopped by SIGINT, SIGTERM or SIGHUP: it stopped the rig in order,
    /// and the metrics are of the ticks scored until then.
    pub interrupted: bool,
    /// cranectl saw the I/O process's closing sample (FINAL flag): it stopped through
    /// its safe path.
    pub final_sample: bool,
    /// How each process ended.
    pub children: Vec<ChildEnd>,
    /// What went wrong, in words (a process that died, or had to be terminated or
    /// killed); empty for a clean run. Any makes the exit code 1.
    pub problems: Vec<String>,
    /// The trajectory CSV written, with its rows.
    #[serde(skip)]
    pub trajectory: Option<(PathBuf, u64)>,
}

impl RigOutcome {
    /// Why the command fails although the run was reported: an interruption, problems.
    pub fn failure(&self) -> Option<RigError> {
        let mut parts = Vec::new();
        if self.interrupted {
            parts.push(format!(
                "interrupted by a signal after {} of the move's {} ticks: the rig was stopped in \
                 order, the I/O process first",
                self.scoring
                    .moves
                    .iter()
                    .map(|m| m.summary.metrics.samples)
                    .sum::<u64>(),
                self.move_ticks
            ));
        }
        parts.extend(self.problems.iter().cloned());
        (!parts.is_empty()).then(|| RigError::Failed(parts.join("\n  ")))
    }
}

/// The run file, for the text output of `run` and `bench`.
pub fn run_file_lines(o: &RigOutcome) -> Option<String> {
    match (&o.logger, &o.run_file) {
        (Some(l), _) => Some(logger_lines(l)),
        (None, Some(path)) => Some(format!(
            "run file: {path} (not closed: the logger did not stop cleanly; `cranectl report` \
             reads it up to its last whole record)\n"
        )),
        (None, None) => None,
    }
}

/// What the logger wrote, for the text output of `run`.
fn logger_lines(l: &LoggerReport) -> String {
    let records: Vec<String> = l.records.iter().map(|(c, n)| format!("{c} {n}")).collect();
    let mut out = format!(
        "run file: {} ({} bytes; records: {})\n",
        l.path,
        l.bytes,
        records.join(", ")
    );
    if l.wall_s > 0.0 {
        let total: u64 = l.records.values().sum();
        out.push_str(&format!(
            "  logger: {:.2} % of one CPU ({:.3} s CPU in {:.1} s), {:.0} records/s\n",
            100.0 * l.cpu_s / l.wall_s,
            l.cpu_s,
            l.wall_s,
            total as f64 / l.wall_s
        ));
    }
    let gaps: u64 = l.gaps.values().sum();
    if gaps > 0 {
        let per: Vec<String> = l
            .gaps
            .iter()
            .filter(|(_, n)| **n > 0)
            .map(|(c, n)| format!("{c} {n}"))
            .collect();
        out.push_str(&format!(
            "  gaps: {} (the file records each range)\n",
            per.join(", ")
        ));
    }
    if let Some(e) = &l.write_error {
        out.push_str(&format!(
            "  warning: the logger stopped writing: {e}; {} records dropped\n",
            l.dropped
        ));
    }
    out
}

fn find<'a>(outcome: &'a RigOutcome, process: &str) -> Option<&'a ProcessReport> {
    outcome.processes.iter().find(|p| p.process == process)
}

/// The I/O process's report: the simulator's or the board's.
fn io_report(o: &RigOutcome) -> Option<&ProcessReport> {
    find(o, "crane-sim").or_else(|| find(o, "crane-gts400"))
}

/// The first line of `run`'s text: how long the move ran, and how the rig kept time
/// (`period_s`: the tick, `control.period_s`).
pub fn header(o: &RigOutcome, period_s: f64) -> String {
    let io = io_report(o).map_or("the I/O process", |p| p.process.as_str());
    let seconds = o.move_ticks as f64 * period_s;
    let ms = period_s * 1e3;
    let clock = if o.mode == crate::Mode::Lockstep.name() {
        format!(
            "in lockstep, not real time: {io} steps as soon as the controller has answered, \
             as fast as the processes go"
        )
    } else {
        format!("in real time: {io} ticks every {ms} ms on the wall clock")
    };
    format!(
        "rig run on prefix {}: {} ticks ({seconds:.1} s) {clock}\n",
        o.prefix, o.move_ticks
    )
}

/// The timing of each process, for the text output of `run`: each figure as the
/// process measured it live (`cranectl report` recomputes its own from the record's
/// stamps, over other samples: docs/realtime.md, "What run, report and status count").
pub fn timing_table(o: &RigOutcome) -> String {
    let mut out = format!(
        "timing ({} mode, prefix {}; measured live by each process):\n",
        o.mode, o.prefix
    );
    if let Some(sim) = io_report(o) {
        if o.mode == "realtime" {
            out.push_str(&format!(
                "  tick lateness             {}\n    (wake-up after each tick's deadline, every tick)\n",
                sim.timing.lateness
            ));
        }
        out.push_str(&format!(
            "  sensor-to-command latency {}\n    (only the commands {} applied in their own tick; \
             late ones are counted below, not here)\n",
            sim.timing.latency, sim.process
        ));
        out.push_str(&format!(
            "  {}: {} ticks, {} overruns, {} commands a tick late, {} missed (zero force), {} waiting for the controller; {}\n",
            sim.process, sim.ticks, sim.overruns, sim.late, sim.missed, sim.waiting, sim.scheduling
        ));
    }
    if let Some(c) = find(o, "crane-controller") {
        out.push_str(&format!(
            "  controller compute        {}\n  crane-controller: {} steps, {} sensor samples missed; {}\n",
            c.timing.compute, c.ticks, c.missed, c.scheduling
        ));
    }
    if let Some(v) = find(o, "crane-supervisor") {
        out.push_str(&format!(
            "  supervisor judging        {}\n  crane-supervisor: {} samples judged, {} never seen, {} trips; {}\n",
            v.timing.compute, v.ticks, v.missed, o.monitor.supervisor_trips, v.scheduling
        ));
    }
    if let Some(t) = &o.monitor.last_trip {
        out.push_str(&format!("  supervisor's last trip: {t}\n"));
    }
    if o.monitor.eq15_warnings > 0 {
        out.push_str(&format!(
            "  supervisor: {} ticks outside the eq. (15) envelope (warn mode)\n",
            o.monitor.eq15_warnings
        ));
    }
    if o.monitor.safe_state_ticks > 0 {
        out.push_str(&format!(
            "  note: the output was in its safe state (zero force) for {} ticks of the move\n",
            o.monitor.safe_state_ticks
        ));
    }
    if o.monitor.sensor_gaps > 0 {
        out.push_str(&format!(
            "  warning: cranectl missed {} sensor samples: the metrics above leave them out\n",
            o.monitor.sensor_gaps
        ));
    }
    out
}

/// What `cranectl bench` prints.
#[derive(Debug, Serialize)]
pub struct BenchResult {
    /// Ticks measured.
    pub ticks: u64,
    /// Scheduling each process obtained.
    pub scheduling: Vec<(String, String)>,
    /// I/O tick wake-up lateness after its absolute deadline.
    pub tick_lateness: Percentiles,
    /// The I/O process's own work per tick.
    pub io_compute: Percentiles,
    /// Controller wake-up after the sensor sample was stamped.
    pub controller_wake: Percentiles,
    /// The control law's step.
    pub controller_compute: Percentiles,
    /// Sensor sample stamped to command published.
    pub sensor_to_command: Percentiles,
    /// Deadlines missed by the I/O tick.
    pub overruns: u64,
    /// Ticks without a fresh command after the first.
    pub missed_commands: u64,
    /// Ticks whose command came after the budget (the previous one was applied).
    pub late_commands: u64,
    /// The supervisor's own work per sample it judged (woke to verdict published).
    pub supervisor_compute: Percentiles,
    /// Each stage of the tick, from the samples' stamps.
    pub stages: Vec<StageTiming>,
    /// The floors measured beside the rig (absent with `--no-floors`).
    pub floors: Option<Floors>,
    /// The rig's figures as ratios to the floors.
    pub ratios: Vec<Ratio>,
}

impl BenchResult {
    /// The figures of a bench run, with the floors measured beside it.
    pub fn new(o: &RigOutcome, floors: Option<Floors>) -> Self {
        let sim = io_report(o);
        let ctl = find(o, "crane-controller");
        let sup = find(o, "crane-supervisor");
        let sensor_to_command = sim.map(|s| s.timing.latency).unwrap_or_default();
        let tick_lateness = sim.map(|s| s.timing.lateness).unwrap_or_default();
        let io_work = sim.map(|s| s.timing.compute).unwrap_or_default();
        let supervisor_work = sup.map(|s| s.timing.compute).unwrap_or_default();
        BenchResult {
            supervisor_compute: supervisor_work,
            ratios: floors.as_ref().map_or_else(Vec::new, |f| {
                f.ratios(&RigFigures {
                    sensor_to_command,
                    tick_lateness,
                    io_work,
                    supervisor_work,
                })
            }),
            floors,
            ticks: sim.map_or(0, |s| s.ticks),
            scheduling: o
                .processes
                .iter()
                .map(|p| (p.process.clone(), p.scheduling.clone()))
                .collect(),
            tick_lateness: sim.map(|s| s.timing.lateness).unwrap_or_default(),
            io_compute: sim.map(|s| s.timing.compute).unwrap_or_default(),
            controller_wake: ctl.map(|c| c.timing.lateness).unwrap_or_default(),
            controller_compute: ctl.map(|c| c.timing.compute).unwrap_or_default(),
            sensor_to_command: sim.map(|s| s.timing.latency).unwrap_or_default(),
            overruns: sim.map_or(0, |s| s.overruns),
            missed_commands: sim.map_or(0, |s| s.missed),
            late_commands: sim.map_or(0, |s| s.late),
            stages: o.stages.clone(),
        }
    }
}

/// The bench figures, for the text output of `bench`.
pub fn bench_table(b: &BenchResult, o: &RigOutcome) -> String {
    let io = io_report(o).map_or("the I/O process", |p| p.process.as_str());
    let mut out = format!(
        "bench: {} ticks of the rig in real time ({io}, {} controller, prefix {})\n",
        b.ticks, o.scoring.last.controller, o.prefix
    );
    for (p, s) in &b.scheduling {
        out.push_str(&format!("  {p}: {s}\n"));
    }
    out.push_str(&format!(
        "\n  {:28} {:>10} {:>10} {:>10} {:>10}\n",
        "distribution", "p50", "p99", "p99.9", "max"
    ));
    for (name, p) in [
        ("tick lateness", b.tick_lateness),
        ("I/O work per tick", b.io_compute),
        ("controller wake-up", b.controller_wake),
        ("controller compute", b.controller_compute),
        ("supervisor work per sample", b.supervisor_compute),
        ("sensor-to-command latency", b.sensor_to_command),
    ] {
        out.push_str(&percentile_row(name, &p));
    }
    out.push_str(&format!(
        "\n  overruns {}   commands a tick late {}   missed commands {}\n",
        b.overruns, b.late_commands, b.missed_commands
    ));
    if b.ticks > 0 {
        out.push_str(&format!(
            "  late commands: {:.3} % of ticks\n",
            100.0 * b.late_commands as f64 / b.ticks as f64
        ));
    }
    out.push_str("\nwhere the time went, stage by stage (the samples' stamps):\n");
    out.push_str(&stages::table(&b.stages));
    if let Some(f) = &b.floors {
        out.push_str(&floors_table(f, &b.ratios));
    }
    out
}

/// One row of a percentile table: the name, then p50, p99, p99.9 and max.
fn percentile_row(name: &str, p: &Percentiles) -> String {
    format!(
        "  {name:28} {:>10} {:>10} {:>10} {:>10}\n",
        DisplayNs(p.p50_ns).to_string(),
        DisplayNs(p.p99_ns).to_string(),
        DisplayNs(p.p999_ns).to_string(),
        DisplayNs(p.max_ns).to_string()
    )
}

/// The floors and the ratios to them, for `bench_table`.
fn floors_table(f: &Floors, ratios: &[Ratio]) -> String {
    let mut out = String::from("\nthe floors, measured in the same minutes:\n");
    let row = percentile_row;
    out.push_str(&format!(
        "  {:28} {:>10} {:>10} {:>10} {:>10}\n",
        "floor", "p50", "p99", "p99.9", "max"
    ));
    match &f.cyclictest_before {
        Some(c) => out.push_str(&row("cyclictest before", &c.latency)),
        None => out.push_str("  cyclictest: not installed (rt-tests), no wake-up floor\n"),
    }
    if let Some(c) = &f.cyclictest_after {
        out.push_str(&row("cyclictest after", &c.latency));
    }
    if let Some(h) = &f.bare_hop {
        out.push_str(&row("bare hop, one way", &h.one_way));
        out.push_str(&row("bare hop, echo wake-up", &h.echo_wake));
        out.push_str(&row("bare hop, round trip", &h.round_trip));
        out.push_str(&row("bare hop, send + notify", &h.publish));
        out.push_str(&format!(
            "  bare hop: {} samples, {} unanswered within the budget ({})\n",
            h.samples, h.unanswered, h.scheduling
        ));
    }
    if !ratios.is_empty() {
        out.push_str("\nratios to the floors:\n");
        for r in ratios {
            out.push_str(&format!(
                "  {:48} {:>10} / {:>10} = {:.2}x\n",
                r.what,
                DisplayNs(r.figure_ns).to_string(),
                DisplayNs(r.floor_ns).to_string(),
                r.ratio
            ));
        }
    }
    out
}
