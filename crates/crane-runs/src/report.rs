//! `cranectl report RUN`: a run file scored exactly as `cranectl run` scores a live
//! run, each lifetime of the I/O process on its own, with its timing and trips, as text,
//! JSON or a figure.

use crate::RunsError;
use crate::load::{Lifetime, Run, lifetimes};
use crate::score::Score;
use crate::stages::{self, StageTiming};
use crate::summary::{self, Scored, Scoring};
use crate::trajectory::Trajectory;
use crate::words::reason_text;
use crane_config::Config;
use crane_ipc::command_flags;
use crane_runfile::RunFile;
use crane_tick::TimingStats;
use serde::Serialize;
use std::fmt;
use std::path::Path;

/// What `report --json` prints. With one lifetime of the I/O process in the file, its
/// scoring (the summary, `timing`, `trips`) is at the top level too, as it always was.
#[derive(Debug, Serialize)]
struct Report {
    path: String,
    run_id: String,
    host: String,
    git_revision: String,
    closed: bool,
    /// The end record's note: why the file was closed.
    end_note: Option<String>,
    problem: Option<String>,
    /// Gap records set apart as damage (not counted in `gaps`).
    damaged_gaps: Vec<String>,
    records: Vec<(String, u64)>,
    gaps: Vec<(String, u64)>,
    /// Times the I/O process restarted in the file (`lifetimes` has one more entry).
    io_restarts: usize,
    /// Each lifetime of the I/O process, scored on its own.
    lifetimes: Vec<LifetimeReport>,
}

/// The scoring of one lifetime of the I/O process.
#[derive(Debug, Serialize)]
struct LifetimeReport {
    /// 1, 2, ...
    lifetime: usize,
    /// Its first and last sensor `seq` in the file.
    first_tick: Option<u64>,
    last_tick: Option<u64>,
    /// Byte offset of its first sensor record.
    offset: Option<u64>,
    sensor_records: usize,
    command_records: usize,
    supervisor_records: usize,
    /// Each move against its own target, the totals, and the last move's figures.
    #[serde(flatten)]
    scoring: Scoring,
    timing: TimingFigures,
    trips: Vec<Trip>,
}

#[derive(Debug, Serialize)]
struct TimingFigures {
    /// Real time only: sensor read after the tick deadline.
    lateness: crane_tick::Percentiles,
    /// Sensor sample to its command.
    latency: crane_tick::Percentiles,
    /// Deadlines skipped (from the deadlines of consecutive samples).
    overruns: u64,
    /// Ticks with zero force for want of a fresh command.
    missed: u64,
    /// Ticks in the safe state.
    safe_state: u64,
    /// Each stage of the tick, from the samples' stage stamps (the stages a file of
    /// an older version has no stamps for have a count of 0).
    stages: Vec<StageTiming>,
}

#[derive(Debug, Serialize)]
struct Trip {
    tick: u64,
    reason: String,
}

fn channel_name(file: &RunFile, id: u16) -> String {
    file.header
        .channels
        .iter()
        .find(|c| c.id == id)
        .map_or_else(|| format!("channel {id}"), |c| c.name.clone())
}

/// One lifetime scored exactly as `cranectl run` scores a live run: split into moves
/// where the controller took a new set-point, each against its own target.
fn score_lifetime(r: &Run, l: &Lifetime) -> Result<LifetimeReport, RunsError> {
    let period_ns = (r.config.control.period_s * 1e9).round() as u64;
    // A simulated run's samples carry the true state; a board's do not.
    let scored = match l.sensors.first() {
        Some(s) if s.flags & crane_ipc::sensor_flags::TRUTH_VALID == 0 => Scored::MeasuredState,
        _ => Scored::TrueState,
    };
    let config = &r.config;
    let mut score = Score::new(config, l.sensors.len() as u64, scored);
    for c in &l.commands {
        score.command(*c);
    }
    let mut none = Trajectory::create(None)?;
    for s in &l.sensors {
        score.sensor(*s, &mut none);
    }
    let mut stats = TimingStats::new();
    let mut overruns = 0;
    let mut missed = 0;
    let mut safe = 0;
    for (i, s) in l.sensors.iter().enumerate() {
        if s.deadline_ns > 0 && s.stamp_ns >= s.deadline_ns {
            stats.lateness.record_ns(s.stamp_ns - s.deadline_ns);
        }
        if let Some(next) = l.sensors.get(i + 1)
            && s.deadline_ns > 0
            && next.seq == s.seq + 1
            && period_ns > 0
        {
            overruns +=
                (next.deadline_ns.saturating_sub(s.deadline_ns) / period_ns).saturating_sub(1);
        }
        if s.flags & crane_ipc::sensor_flags::FORCE_HELD_ZERO != 0 && s.missed_in_a_row > 0 {
            missed += 1;
        }
        // The first sample reports the tick before the record began.
        if i > 0 && s.flags & crane_ipc::sensor_flags::SAFE_STATE != 0 {
            safe += 1;
        }
    }
    for c in &l.commands {
        stats
            .latency
            .record_ns(c.stamp_ns.saturating_sub(c.sensor_stamp_ns));
    }
    let mut trips = Vec::new();
    let mut armed = false;
    for v in &l.verdicts {
        // Armed or recovering: force allowed, so a change to tripped is a trip.
        let now_armed = v.permits_force();
        if armed && !now_armed {
            trips.push(Trip {
                tick: v.trip_seq,
                reason: reason_text(v.reason, v.value, v.limit),
            });
        }
        armed = now_armed;
    }
    let t = stats.summary();
    Ok(LifetimeReport {
        lifetime: l.number,
        first_tick: l.sensors.first().map(|s| s.seq),
        last_tick: l.sensors.last().map(|s| s.seq),
        offset: l.offset,
        sensor_records: l.sensors.len(),
        command_records: l.commands.len(),
        supervisor_records: l.verdicts.len(),
        scoring: {
            let start_m = l.sensors.first().map_or(config.plant.initial.x_m, |s| {
                s.true_state().unwrap_or_else(|| s.estimate()).x_m
            });
            Scoring::new(config, score.moves(), start_m, scored)
        },
        timing: TimingFigures {
            lateness: t.lateness,
            latency: t.latency,
            overruns,
            missed,
            safe_state: safe,
            stages: stages::of_records(&l.sensors, &l.commands, &l.verdicts),
        },
        trips,
    })
}

fn build_report(r: &Run, lives: &[Lifetime]) -> Result<Report, RunsError> {
    Ok(Report {
        path: r.path.display().to_string(),
        run_id: r.file.header.run_id.clone(),
        host: r.file.header.host.clone(),
        git_revision: r.file.header.git_revision.clone(),
        closed: r.file.is_closed(),
        end_note: r.file.footer.as_ref().map(|f| f.note.clone()),
        problem: r.file.problem.as_ref().map(ToString::to_string),
        damaged_gaps: r
            .file
            .implausible_gaps
            .iter()
            .map(ToString::to_string)
            .collect(),
        records: r
            .file
            .record_counts()
            .into_iter()
            .map(|(id, n)| (channel_name(&r.file, id), n))
            .collect(),
        gaps: r
            .file
            .lost_samples()
            .into_iter()
            .map(|(id, n)| (channel_name(&r.file, id), n))
            .collect(),
        io_restarts: lives.len() - 1,
        lifetimes: lives
            .iter()
            .map(|l| score_lifetime(r, l))
            .collect::<Result<_, _>>()?,
    })
}

/// The JSON of `report --json`: a single lifetime's scoring also at the top level.
fn report_json(rep: &Report) -> Result<serde_json::Value, serde_json::Error> {
    let mut value = serde_json::to_value(rep)?;
    if let [only] = &rep.lifetimes[..]
        && let (Some(top), serde_json::Value::Object(life)) =
            (value.as_object_mut(), serde_json::to_value(only)?)
    {
        for (k, v) in life {
            if !matches!(
                k.as_str(),
                "lifetime" | "first_tick" | "last_tick" | "offset"
            ) {
                top.entry(k).or_insert(v);
            }
        }
    }
    Ok(value)
}

fn write_scoring(f: &mut fmt::Formatter<'_>, l: &LifetimeReport, config: &Config) -> fmt::Result {
    write!(f, "{}", summary::scoring_table(&l.scoring, config))?;
    writeln!(f)?;
    writeln!(f, "timing (from the record):")?;
    if l.timing.lateness.count > 0 {
        writeln!(f, "  tick lateness             {}", l.timing.lateness)?;
    }
    writeln!(f, "  sensor-to-command latency {}", l.timing.latency)?;
    writeln!(
        f,
        "  {} overruns, {} ticks without a fresh command, {} ticks in the safe state",
        l.timing.overruns, l.timing.missed, l.timing.safe_state
    )?;
    if l.timing.stages.iter().any(|t| t.timing.count > 0) {
        writeln!(f, "where the time went, stage by stage (from the record):")?;
        write!(f, "{}", stages::table(&l.timing.stages))?;
    }
    if l.trips.is_empty() {
        writeln!(f, "supervisor: no trip after arming")?;
    }
    for t in &l.trips {
        writeln!(f, "supervisor trip at tick {}: {}", t.tick, t.reason)?;
    }
    Ok(())
}

/// A run file read and scored: `cranectl report RUN`. [`fmt::Display`] is the text
/// report; [`Analysis::json`] the JSON of `--json`; [`Analysis::plot`] the figures.
pub struct Analysis {
    /// The run file read back.
    pub run: Run,
    lives: Vec<Lifetime>,
    report: Report,
}

/// Score each lifetime of the I/O process in the run file `run` ([`crate::load()`]).
pub fn analyse(run: Run) -> Result<Analysis, RunsError> {
    let lives = lifetimes(&run);
    let report = build_report(&run, &lives)?;
    Ok(Analysis { run, lives, report })
}

impl Analysis {
    /// The figure of each lifetime, written to `dir`.
    pub fn plot(&self, dir: &Path) -> Result<Vec<crane_plot::Written>, RunsError> {
        self.lives
            .iter()
            .map(|l| plots(&self.run, l, self.lives.len(), dir))
            .collect()
    }

    /// The JSON of `report --json`; field names are stable, SI units in the names.
    pub fn json(&self) -> Result<String, RunsError> {
        Ok(serde_json::to_string_pretty(&report_json(&self.report)?)?)
    }
}

impl fmt::Display for Analysis {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (r, rep) = (&self.run, &self.report);
        let h = &r.file.header;
        writeln!(
            f,
            "run {} on {} (build {}), {}",
            h.run_id,
            h.host,
            h.git_revision,
            humantime::format_rfc3339_seconds(
                std::time::UNIX_EPOCH + std::time::Duration::from_nanos(h.start_unix_ns)
            )
        )?;
        writeln!(
            f,
            "file {}: {}",
            rep.path,
            match (&rep.problem, rep.closed, &rep.end_note) {
                (Some(p), _, _) => format!("read up to a problem: {p}"),
                (None, true, Some(note)) => format!("closed ({note})"),
                (None, true, None) => "closed".to_string(),
                (None, false, _) => "not closed (no end record)".to_string(),
            }
        )?;
        writeln!(f)?;
        if let [only] = &rep.lifetimes[..] {
            write_scoring(f, only, &r.config)?;
        } else {
            writeln!(
                f,
                "the I/O process restarted {} time{} in this file (its sensor seq started again): \
                 {} lifetimes, each scored on its own",
                rep.io_restarts,
                if rep.io_restarts == 1 { "" } else { "s" },
                rep.lifetimes.len()
            )?;
            for l in &rep.lifetimes {
                writeln!(f)?;
                writeln!(
                    f,
                    "lifetime {} of {}: ticks {} to {}, {} sensor, {} command and {} supervisor \
                     records{}",
                    l.lifetime,
                    rep.lifetimes.len(),
                    l.first_tick.map_or("-".to_string(), |t| t.to_string()),
                    l.last_tick.map_or("-".to_string(), |t| t.to_string()),
                    l.sensor_records,
                    l.command_records,
                    l.supervisor_records,
                    l.offset
                        .map_or(String::new(), |o| format!(", from byte offset {o}"))
                )?;
                write_scoring(f, l, &r.config)?;
            }
            writeln!(f)?;
        }
        let records: Vec<String> = rep
            .records
            .iter()
            .map(|(c, n)| format!("{c} {n}"))
            .collect();
        writeln!(f, "records: {}", records.join(", "))?;
        let gaps: Vec<String> = rep.gaps.iter().map(|(c, n)| format!("{c} {n}")).collect();
        writeln!(
            f,
            "seq gaps (not received by the logger; on command and supervisor also ticks never \
             answered, docs/run-file.md): {}",
            if gaps.is_empty() {
                "none".to_string()
            } else {
                gaps.join(", ")
            }
        )?;
        for d in &rep.damaged_gaps {
            writeln!(f, "damage: {d}")?;
        }
        Ok(())
    }
}

/// The figure of lifetime `l` (of `lives`) of the I/O process in `r`.
fn plots(
    r: &Run,
    l: &Lifetime,
    lives: usize,
    dir: &Path,
) -> Result<crane_plot::Written, RunsError> {
    use crane_plot::{Figure, Panel, Rgb, Series, decimate};
    std::fs::create_dir_all(dir).map_err(|source| RunsError::CreateDir {
        path: dir.to_path_buf(),
        source,
    })?;
    let period = r.config.control.period_s;
    let t = |seq: u64| seq as f64 * period;
    let first = l.sensors.first().map_or(0, |s| s.seq);
    let ts = |seq: u64| t(seq.saturating_sub(first));
    const MAX: usize = 4000;
    let blue = Rgb(31, 119, 180);
    let orange = Rgb(255, 127, 14);
    let green = Rgb(44, 160, 44);
    let red = Rgb(214, 39, 40);
    let x: Vec<_> = l.sensors.iter().map(|s| (ts(s.seq), s.x_m)).collect();
    let xd: Vec<_> = l.commands.iter().map(|c| (ts(c.seq), c.target_m)).collect();
    let theta: Vec<_> = l
        .sensors
        .iter()
        .map(|s| (ts(s.seq), s.theta_rad.to_degrees()))
        .collect();
    let u: Vec<_> = l
        .sensors
        .iter()
        .map(|s| (ts(s.seq.saturating_sub(1)), s.applied_force_n))
        .collect();
    let state: Vec<_> = l
        .verdicts
        .iter()
        .map(|v| (ts(v.seq), f64::from(v.state)))
        .collect();
    // The eq. (15) bounds from the first set-point the controller worked to.
    let env = r.config.metrics.envelope;
    let start = l
        .commands
        .iter()
        .find(|c| c.flags & command_flags::HOLDING == 0)
        .map(|c| c.seq);
    let mut error_panel = Panel::new("|x - x_d| (m)");
    let mut theta_panel =
        Panel::new("theta (deg)").series(Series::line("theta", decimate(&theta, MAX), blue));
    if let Some(k0) = start {
        let end = l.sensors.last().map_or(0, |s| s.seq);
        let span = t(end.saturating_sub(k0));
        let e: Vec<_> = l
            .commands
            .iter()
            .filter(|c| c.seq >= k0)
            .filter_map(|c| {
                l.sensors
                    .binary_search_by_key(&c.seq, |s| s.seq)
                    .ok()
                    .map(|i| (ts(c.seq), (l.sensors[i].x_m - c.target_m).abs()))
            })
            .collect();
        let x0 = e.first().map_or(env.x0_m, |p| p.1.max(env.x0_m));
        let shift = |pts: Vec<(f64, f64)>| -> Vec<(f64, f64)> {
            pts.into_iter().map(|(tt, v)| (tt + ts(k0), v)).collect()
        };
        error_panel = error_panel
            .series(Series::line("|x - x_d|", decimate(&e, MAX), blue))
            .series(Series::bound(
                "eq. (15) bound",
                shift(crane_plot::exponential_bound(
                    x0,
                    env.beta_x_m,
                    env.alpha_per_s,
                    span,
                    400,
                )),
            ));
        let th = shift(crane_plot::exponential_bound(
            env.theta0_rad.to_degrees(),
            env.beta_theta_rad.to_degrees(),
            env.alpha_per_s,
            span,
            400,
        ));
        let neg: Vec<_> = th.iter().map(|(a, b)| (*a, -b)).collect();
        theta_panel = theta_panel
            .series(Series::bound("eq. (15) bound", th))
            .series(Series::bound("", neg));
    }
    let (title, suffix) = if lives > 1 {
        (
            format!(" (lifetime {} of {lives} of the I/O process)", l.number),
            format!("-lifetime-{}", l.number),
        )
    } else {
        (String::new(), String::new())
    };
    let figure = Figure::new(
        format!(
            "run {}: {}{title}",
            r.file.header.run_id,
            r.config.control.kind.name()
        ),
        "t (s)",
    )
    .panel(
        Panel::new("x (m)")
            .series(Series::line("x", decimate(&x, MAX), blue))
            .series(Series::dashed("x_d", decimate(&xd, MAX), orange)),
    )
    .panel(error_panel)
    .panel(theta_panel)
    .panel(Panel::new("u (N)").series(Series::line("applied force", decimate(&u, MAX), green)))
    .panel(Panel::new("supervisor (1 armed)").series(Series::line(
        "state",
        decimate(&state, MAX),
        red,
    )))
    .with_size(1000, 1200);
    let stem = dir.join(format!("run-{}{suffix}", r.file.header.run_id));
    Ok(figure.write(&stem)?)
}
