//! `cranectl export`, `report` and `replay`: what a control engineer does with a run
//! file (docs/run-file.md).

use crate::Failure;
use crate::report::{self, RunSummary, Scored};
use crate::rig::Score;
use crate::safety::reason_text;
use crate::trajectory::Trajectory;
use crane_config::Config;
use crane_control::Setpoint;
use crane_ipc::{
    CommandSample, RequestSample, SensorSample, SetpointSample, StatusSample, SupervisorSample,
    command_flags, supervisor_state,
};
use crane_node::record::{self, channel};
use crane_plant::State;
use crane_runfile::RunFile;
use crane_tick::TimingStats;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// A run file read back, its samples decoded.
pub struct Run {
    pub path: PathBuf,
    pub file: RunFile,
    pub config: Config,
    pub sensors: Vec<SensorSample>,
    pub commands: Vec<CommandSample>,
    pub verdicts: Vec<SupervisorSample>,
    pub setpoints: Vec<SetpointSample>,
    pub requests: Vec<RequestSample>,
    pub statuses: Vec<StatusSample>,
}

fn decoded<T: bytemuck::Pod>(file: &RunFile, id: u16, path: &Path) -> Result<Vec<T>, Failure> {
    file.channel(id)
        .map(|r| {
            record::decode::<T>(&r.payload).ok_or_else(|| {
                Failure::Input(format!(
                    "{}: record at byte offset {} has {} bytes, not a {}",
                    path.display(),
                    r.offset,
                    r.payload.len(),
                    std::any::type_name::<T>()
                ))
            })
        })
        .collect()
}

/// Read and decode a run file. A damaged or cut-short file is read up to the problem,
/// which is reported on stderr with its byte offset.
pub fn load(path: &Path) -> Result<Run, Failure> {
    let bytes = std::fs::read(path)
        .map_err(|e| Failure::Input(format!("{}: cannot read: {e}", path.display())))?;
    let file = crane_runfile::read(&bytes)
        .map_err(|e| Failure::Input(format!("{}: {e}", path.display())))?;
    if let Some(problem) = &file.problem {
        eprintln!(
            "warning: {}: {problem}; reading the {} whole records before it",
            path.display(),
            file.records.len()
        );
    } else if !file.is_closed() {
        eprintln!(
            "warning: {}: no end record (the logger did not close it); reading all {} records",
            path.display(),
            file.records.len()
        );
    }
    let config = Config::from_toml_str(
        &file.header.config_toml,
        &format!("{} (the configuration in its header)", path.display()),
    )?;
    Ok(Run {
        path: path.to_path_buf(),
        sensors: decoded(&file, channel::SENSOR, path)?,
        commands: decoded(&file, channel::COMMAND, path)?,
        verdicts: decoded(&file, channel::SUPERVISOR, path)?,
        setpoints: decoded(&file, channel::SETPOINT, path)?,
        requests: decoded(&file, channel::REQUEST, path)?,
        statuses: decoded(&file, channel::STATUS, path)?,
        config,
        file,
    })
}

/// Column names and values of one CSV row, kept together so they cannot drift apart.
type Row = Vec<(&'static str, String)>;

fn sensor_row(s: &SensorSample) -> Row {
    vec![
        ("seq", s.seq.to_string()),
        ("stamp_ns", s.stamp_ns.to_string()),
        ("deadline_ns", s.deadline_ns.to_string()),
        ("x_m", s.x_m.to_string()),
        ("v_m_per_s", s.v_m_per_s.to_string()),
        ("theta_rad", s.theta_rad.to_string()),
        ("omega_rad_per_s", s.omega_rad_per_s.to_string()),
        ("position_counts", s.position_counts.to_string()),
        ("angle_counts", s.angle_counts.to_string()),
        ("applied_force_n", s.applied_force_n.to_string()),
        ("applied_command_seq", s.applied_command_seq.to_string()),
        ("truth_x_m", s.truth[0].to_string()),
        ("truth_v_m_per_s", s.truth[1].to_string()),
        ("truth_theta_rad", s.truth[2].to_string()),
        ("truth_omega_rad_per_s", s.truth[3].to_string()),
        ("flags", s.flags.to_string()),
        ("missed_in_a_row", s.missed_in_a_row.to_string()),
    ]
}

fn command_row(c: &CommandSample) -> Row {
    let mut row = vec![
        ("seq", c.seq.to_string()),
        ("stamp_ns", c.stamp_ns.to_string()),
        ("sensor_stamp_ns", c.sensor_stamp_ns.to_string()),
        ("force_n", c.force_n.to_string()),
        ("raw_force_n", c.raw_force_n.to_string()),
        ("target_m", c.target_m.to_string()),
        ("feedforward_n", c.feedforward_n.to_string()),
        ("sliding_surface", c.sliding_surface.to_string()),
    ];
    const ERRORS: [&str; 4] = ["error_1", "error_2", "error_3", "error_4"];
    const ESTIMATES: [&str; 5] = [
        "estimate_1",
        "estimate_2",
        "estimate_3",
        "estimate_4",
        "estimate_5",
    ];
    row.extend(
        ERRORS
            .iter()
            .zip(c.errors)
            .map(|(n, v)| (*n, v.to_string())),
    );
    row.extend(
        ESTIMATES
            .iter()
            .zip(c.estimates)
            .map(|(n, v)| (*n, v.to_string())),
    );
    row.extend([
        ("performance_bound", c.performance_bound.to_string()),
        ("compute_ns", c.compute_ns.to_string()),
        ("flags", c.flags.to_string()),
    ]);
    row
}

fn verdict_row(v: &SupervisorSample) -> Row {
    vec![
        ("seq", v.seq.to_string()),
        ("stamp_ns", v.stamp_ns.to_string()),
        ("state", v.state.to_string()),
        ("reason", v.reason.to_string()),
        ("value", v.value.to_string()),
        ("limit", v.limit.to_string()),
        ("trips", v.trips.to_string()),
        ("trip_seq", v.trip_seq.to_string()),
        ("last_reason", v.last_reason.to_string()),
        ("last_value", v.last_value.to_string()),
        ("last_limit", v.last_limit.to_string()),
        ("refusal", v.refusal.to_string()),
        ("refusal_value", v.refusal_value.to_string()),
        ("refusal_limit", v.refusal_limit.to_string()),
        ("resets", v.resets.to_string()),
        ("refusals", v.refusals.to_string()),
        ("verdict", v.verdict.to_string()),
        ("estops", v.estops.to_string()),
        ("eq15_warnings", v.warnings.to_string()),
        ("eq15_warning", v.warning.to_string()),
    ]
}

fn setpoint_row(s: &SetpointSample) -> Row {
    vec![
        ("seq", s.seq.to_string()),
        ("stamp_ns", s.stamp_ns.to_string()),
        ("target_m", s.target_m.to_string()),
    ]
}

fn request_row(q: &RequestSample) -> Row {
    vec![
        ("seq", q.seq.to_string()),
        ("stamp_ns", q.stamp_ns.to_string()),
        ("kind", q.kind.to_string()),
        ("target_process", q.target_process.to_string()),
    ]
}

fn status_row(s: &StatusSample) -> Row {
    let mut row = vec![
        ("process", s.process.to_string()),
        ("pid", s.pid.to_string()),
        ("stamp_ns", s.stamp_ns.to_string()),
        ("ticks", s.ticks.to_string()),
        ("overruns", s.overruns.to_string()),
        ("missed", s.missed.to_string()),
        ("policy", s.policy.to_string()),
        ("priority", s.priority.to_string()),
    ];
    const NAMES: [[&str; 4]; 3] = [
        [
            "lateness_p50_ns",
            "lateness_p99_ns",
            "lateness_p999_ns",
            "lateness_max_ns",
        ],
        [
            "compute_p50_ns",
            "compute_p99_ns",
            "compute_p999_ns",
            "compute_max_ns",
        ],
        [
            "latency_p50_ns",
            "latency_p99_ns",
            "latency_p999_ns",
            "latency_max_ns",
        ],
    ];
    for (names, p) in NAMES.iter().zip([s.lateness, s.compute, s.latency]) {
        row.extend(
            names
                .iter()
                .zip([p.p50_ns, p.p99_ns, p.p999_ns, p.max_ns])
                .map(|(n, v)| (*n, v.to_string())),
        );
    }
    row
}

fn write_csv<T>(
    dir: &Path,
    name: &str,
    items: &[T],
    row: impl Fn(&T) -> Row,
    empty_header: Row,
) -> Result<(PathBuf, usize), Failure> {
    let path = dir.join(format!("{name}.csv"));
    let fail = |e: &dyn std::fmt::Display| {
        Failure::Runtime(format!("{}: cannot write: {e}", path.display()))
    };
    let mut w = csv::Writer::from_path(&path).map_err(|e| fail(&e))?;
    let header: Vec<&str> = items
        .first()
        .map_or(empty_header, &row)
        .iter()
        .map(|(n, _)| *n)
        .collect();
    w.write_record(&header).map_err(|e| fail(&e))?;
    for item in items {
        w.write_record(row(item).iter().map(|(_, v)| v.as_str()))
            .map_err(|e| fail(&e))?;
    }
    w.flush().map_err(|e| fail(&e))?;
    Ok((path, items.len()))
}

/// `cranectl export RUN --csv DIR`.
pub fn export(run: &Path, dir: &Path) -> Result<(), Failure> {
    let r = load(run)?;
    std::fs::create_dir_all(dir)
        .map_err(|e| Failure::Runtime(format!("{}: cannot create: {e}", dir.display())))?;
    let written = [
        write_csv(
            dir,
            "sensor",
            &r.sensors,
            sensor_row,
            sensor_row(&SensorSample::default()),
        )?,
        write_csv(
            dir,
            "command",
            &r.commands,
            command_row,
            command_row(&CommandSample::default()),
        )?,
        write_csv(
            dir,
            "supervisor",
            &r.verdicts,
            verdict_row,
            verdict_row(&SupervisorSample::default()),
        )?,
        write_csv(
            dir,
            "setpoint",
            &r.setpoints,
            setpoint_row,
            setpoint_row(&SetpointSample::default()),
        )?,
        write_csv(
            dir,
            "request",
            &r.requests,
            request_row,
            request_row(&RequestSample::default()),
        )?,
        write_csv(
            dir,
            "status",
            &r.statuses,
            status_row,
            status_row(&StatusSample::default()),
        )?,
        write_csv(
            dir,
            "gaps",
            &r.file.gaps,
            |g| {
                vec![
                    ("channel", g.channel.to_string()),
                    ("from_seq", g.from_seq.to_string()),
                    ("to_seq", g.to_seq.to_string()),
                ]
            },
            vec![
                ("channel", String::new()),
                ("from_seq", String::new()),
                ("to_seq", String::new()),
            ],
        )?,
    ];
    for (path, rows) in written {
        println!("{} ({rows} rows)", path.display());
    }
    Ok(())
}

/// What `report --json` prints.
#[derive(Debug, Serialize)]
struct Report {
    path: String,
    run_id: String,
    host: String,
    git_revision: String,
    closed: bool,
    problem: Option<String>,
    #[serde(flatten)]
    summary: RunSummary,
    records: Vec<(String, u64)>,
    gaps: Vec<(String, u64)>,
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

fn build_report(r: &Run) -> Result<Report, Failure> {
    let period_ns = (r.config.control.period_s * 1e9).round() as u64;
    // A simulated run's samples carry the true state; a board's do not.
    let scored = match r.sensors.first() {
        Some(s) if s.flags & crane_ipc::sensor_flags::TRUTH_VALID == 0 => Scored::MeasuredState,
        _ => Scored::TrueState,
    };
    let mut score = Score::new(&r.config, r.sensors.len() as u64, scored);
    for c in &r.commands {
        score.command(*c);
    }
    let mut none = Trajectory::create(None)?;
    for s in &r.sensors {
        score.sensor(*s, &mut none);
    }
    let mut stats = TimingStats::new();
    let mut overruns = 0;
    let mut missed = 0;
    let mut safe = 0;
    for (i, s) in r.sensors.iter().enumerate() {
        if s.deadline_ns > 0 && s.stamp_ns >= s.deadline_ns {
            stats.lateness.record_ns(s.stamp_ns - s.deadline_ns);
        }
        if let Some(next) = r.sensors.get(i + 1)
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
    for c in &r.commands {
        stats
            .latency
            .record_ns(c.stamp_ns.saturating_sub(c.sensor_stamp_ns));
    }
    let mut trips = Vec::new();
    let mut armed = false;
    for v in &r.verdicts {
        let now_armed = v.state == supervisor_state::ARMED;
        if armed && !now_armed {
            trips.push(Trip {
                tick: v.trip_seq,
                reason: reason_text(v.reason, v.value, v.limit),
            });
        }
        armed = now_armed;
    }
    let target_m = r
        .commands
        .iter()
        .rev()
        .find(|c| c.flags & command_flags::HOLDING == 0)
        .map_or(r.config.control.target_m, |c| c.target_m);
    let t = stats.summary();
    Ok(Report {
        path: r.path.display().to_string(),
        run_id: r.file.header.run_id.clone(),
        host: r.file.header.host.clone(),
        git_revision: r.file.header.git_revision.clone(),
        closed: r.file.is_closed(),
        problem: r.file.problem.as_ref().map(ToString::to_string),
        summary: {
            let start_m = score.start_m().unwrap_or(r.config.plant.initial.x_m);
            RunSummary::new(&r.config, start_m, target_m, score.metrics(), scored)
        },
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
        timing: TimingFigures {
            lateness: t.lateness,
            latency: t.latency,
            overruns,
            missed,
            safe_state: safe,
        },
        trips,
    })
}

/// `cranectl report RUN [--plot DIR] [--json]`.
pub fn report(run: &Path, plot: Option<&Path>, json: bool) -> Result<(), Failure> {
    let r = load(run)?;
    let rep = build_report(&r)?;
    if let Some(dir) = plot {
        for written in plots(&r, dir)? {
            if !json {
                println!("figure: {} and .svg", written.png.display());
            }
        }
    }
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(&rep).map_err(|e| Failure::Runtime(e.to_string()))?
        );
        return Ok(());
    }
    let h = &r.file.header;
    println!(
        "run {} on {} (build {}), {}",
        h.run_id,
        h.host,
        h.git_revision,
        humantime::format_rfc3339_seconds(
            std::time::UNIX_EPOCH + std::time::Duration::from_nanos(h.start_unix_ns)
        )
    );
    println!(
        "file {}: {}",
        rep.path,
        match (&rep.problem, rep.closed) {
            (Some(p), _) => format!("read up to a problem: {p}"),
            (None, true) => "closed cleanly".to_string(),
            (None, false) => "not closed (no end record)".to_string(),
        }
    );
    println!();
    print!("{}", report::table(&rep.summary, &r.config));
    println!();
    println!("timing (from the record):");
    if rep.timing.lateness.count > 0 {
        println!("  tick lateness             {}", rep.timing.lateness);
    }
    println!("  sensor-to-command latency {}", rep.timing.latency);
    println!(
        "  {} overruns, {} ticks without a fresh command, {} ticks in the safe state",
        rep.timing.overruns, rep.timing.missed, rep.timing.safe_state
    );
    let records: Vec<String> = rep
        .records
        .iter()
        .map(|(c, n)| format!("{c} {n}"))
        .collect();
    println!("records: {}", records.join(", "));
    let gaps: Vec<String> = rep.gaps.iter().map(|(c, n)| format!("{c} {n}")).collect();
    println!(
        "seq gaps (not received by the logger; on command and supervisor also ticks never \
         answered, docs/run-file.md): {}",
        if gaps.is_empty() {
            "none".to_string()
        } else {
            gaps.join(", ")
        }
    );
    if rep.trips.is_empty() {
        println!("supervisor: no trip after arming");
    }
    for t in &rep.trips {
        println!("supervisor trip at tick {}: {}", t.tick, t.reason);
    }
    Ok(())
}

fn plots(r: &Run, dir: &Path) -> Result<Vec<crane_plot::Written>, Failure> {
    use crane_plot::{Figure, Panel, Rgb, Series, decimate};
    std::fs::create_dir_all(dir)
        .map_err(|e| Failure::Runtime(format!("{}: cannot create: {e}", dir.display())))?;
    let period = r.config.control.period_s;
    let t = |seq: u64| seq as f64 * period;
    let first = r.sensors.first().map_or(0, |s| s.seq);
    let ts = |seq: u64| t(seq.saturating_sub(first));
    const MAX: usize = 4000;
    let blue = Rgb(31, 119, 180);
    let orange = Rgb(255, 127, 14);
    let green = Rgb(44, 160, 44);
    let red = Rgb(214, 39, 40);
    let x: Vec<_> = r.sensors.iter().map(|s| (ts(s.seq), s.x_m)).collect();
    let xd: Vec<_> = r.commands.iter().map(|c| (ts(c.seq), c.target_m)).collect();
    let theta: Vec<_> = r
        .sensors
        .iter()
        .map(|s| (ts(s.seq), s.theta_rad.to_degrees()))
        .collect();
    let u: Vec<_> = r
        .sensors
        .iter()
        .map(|s| (ts(s.seq.saturating_sub(1)), s.applied_force_n))
        .collect();
    let state: Vec<_> = r
        .verdicts
        .iter()
        .map(|v| (ts(v.seq), f64::from(v.state)))
        .collect();
    // The eq. (15) bounds from the first set-point the controller worked to.
    let env = r.config.metrics.envelope;
    let start = r
        .commands
        .iter()
        .find(|c| c.flags & command_flags::HOLDING == 0)
        .map(|c| c.seq);
    let mut error_panel = Panel::new("|x - x_d| (m)");
    let mut theta_panel =
        Panel::new("theta (deg)").series(Series::line("theta", decimate(&theta, MAX), blue));
    if let Some(k0) = start {
        let end = r.sensors.last().map_or(0, |s| s.seq);
        let span = t(end.saturating_sub(k0));
        let e: Vec<_> = r
            .commands
            .iter()
            .filter(|c| c.seq >= k0)
            .filter_map(|c| {
                r.sensors
                    .binary_search_by_key(&c.seq, |s| s.seq)
                    .ok()
                    .map(|i| (ts(c.seq), (r.sensors[i].x_m - c.target_m).abs()))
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
    let figure = Figure::new(
        format!(
            "run {}: {}",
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
    let stem = dir.join(format!("run-{}", r.file.header.run_id));
    let written = figure
        .write(&stem)
        .map_err(|e| Failure::Runtime(e.to_string()))?;
    Ok(vec![written])
}

/// `cranectl replay RUN`: the recorded sensor samples through the recorded controller
/// configuration, in-process; the forces compared with the recorded ones.
pub fn replay(run: &Path, overrides: Option<&Path>, json: bool) -> Result<(), Failure> {
    let r = load(run)?;
    let config = match overrides {
        None => r.config.clone(),
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .map_err(|e| Failure::Input(format!("{}: cannot read: {e}", p.display())))?;
            let layer: toml::Table = text
                .parse()
                .map_err(|e| Failure::Input(format!("{}: {e}", p.display())))?;
            r.config.with_overrides(layer, &p.display().to_string())?
        }
    };
    let mut law = config.control.build(&config.source_name)?;
    // The controller answered these ticks, in this order; it saw nothing else. A gap
    // in the record ends the comparison: the controller stepped on a sample the replay
    // does not have.
    let mut sensors = r.sensors.iter();
    let mut compared = 0u64;
    let mut first: Option<Divergence> = None;
    let mut differing = 0u64;
    let mut cut_at = None;
    let period_ns = (config.control.period_s * 1e9).round() as u64;
    let mut last: Option<&SensorSample> = None;
    for c in &r.commands {
        let Some(s) = sensors.find(|s| s.seq >= c.seq).filter(|s| s.seq == c.seq) else {
            cut_at = Some(c.seq);
            break;
        };
        // Ticks the controller skipped (it answered the newest sample), and a stalled
        // board's plant time, pass for the law as they did in the run.
        if let Some(l) = last {
            law.skip(s.periods_since(l, period_ns).saturating_sub(1));
        }
        last = Some(s);
        let measured = State {
            x_m: s.x_m,
            v_m_per_s: s.v_m_per_s,
            theta_rad: s.theta_rad,
            omega_rad_per_s: s.omega_rad_per_s,
        };
        law.observe_applied(s.applied_force_n);
        let out = law.step(
            &measured,
            &Setpoint {
                target_m: c.target_m,
            },
        );
        compared += 1;
        if out.force_n.to_bits() != c.force_n.to_bits() {
            differing += 1;
            if first.is_none() {
                first = Some(Divergence {
                    tick: c.seq,
                    recorded_n: c.force_n,
                    replayed_n: out.force_n,
                });
            }
        }
    }
    if let Some(k) = cut_at {
        eprintln!(
            "warning: {}: the record has no sensor sample of tick {k}, which the controller \
             answered (a gap): compared the {compared} commands before it",
            r.path.display()
        );
    }
    let outcome = ReplayOutcome {
        compared,
        differing,
        first_divergence: first,
        stopped_at_gap: cut_at,
    };
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(&outcome).map_err(|e| Failure::Runtime(e.to_string()))?
        );
    }
    match first {
        None => {
            if !json {
                println!(
                    "replayed {compared} commands with {}: identical to the record, bit for bit",
                    config.control.kind.name()
                );
            }
            Ok(())
        }
        Some(d) => Err(Failure::Runtime(format!(
            "replay diverges from the record: first at tick {}: recorded {} N, replayed {} N \
             (difference {:e} N); {differing} of {compared} commands differ",
            d.tick,
            d.recorded_n,
            d.replayed_n,
            d.replayed_n - d.recorded_n
        ))),
    }
}

#[derive(Debug, Clone, Copy, Serialize)]
struct Divergence {
    tick: u64,
    recorded_n: f64,
    replayed_n: f64,
}

#[derive(Debug, Serialize)]
struct ReplayOutcome {
    compared: u64,
    differing: u64,
    first_divergence: Option<Divergence>,
    stopped_at_gap: Option<u64>,
}
