//! `cranectl export`, `report` and `replay`: what a control engineer does with a run
//! file (docs/run-file.md).

use crate::Failure;
use crate::report::{self, RunSummary, Scored};
use crate::rig::Score;
use crate::safety::reason_text;
use crate::trajectory::Trajectory;
use crane_config::Config;
use crane_control::Setpoint;
use crane_ipc::channels;
use crane_ipc::{
    CommandSample, RequestSample, SensorSample, SetpointSample, StatusSample, SupervisorSample,
    command_flags,
};
use crane_node::record::{self, channel};
use crane_plant::State;
use crane_runfile::{GapBounds, Record, RunFile, Sequenced};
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
/// which is reported on stderr with its byte offset; gap records whose ranges cannot be
/// true are set apart as damage ([`gap_bounds`]) and reported there too.
pub fn load(path: &Path) -> Result<Run, Failure> {
    let bytes = std::fs::read(path)
        .map_err(|e| Failure::Input(format!("{}: cannot read: {e}", path.display())))?;
    let mut file = crane_runfile::read(&bytes)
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
    let sensors: Vec<SensorSample> = decoded(&file, channel::SENSOR, path)?;
    let commands: Vec<CommandSample> = decoded(&file, channel::COMMAND, path)?;
    let verdicts: Vec<SupervisorSample> = decoded(&file, channel::SUPERVISOR, path)?;
    let modified = std::fs::metadata(path).and_then(|m| m.modified()).ok();
    let bounds = gap_bounds(&file, &config, &sensors, &commands, &verdicts, modified);
    file.check_gaps(&bounds);
    for damage in &file.implausible_gaps {
        eprintln!("warning: {}: {damage}", path.display());
    }
    Ok(Run {
        path: path.to_path_buf(),
        setpoints: decoded(&file, channel::SETPOINT, path)?,
        requests: decoded(&file, channel::REQUEST, path)?,
        statuses: decoded(&file, channel::STATUS, path)?,
        sensors,
        commands,
        verdicts,
        config,
        file,
    })
}

/// The fastest a lockstep run can tick: one tick per microsecond (each tick is a round
/// trip through the controller and the supervisor; about 40 us on the development VM).
const LOCKSTEP_MIN_TICK_NS: u64 = 1_000;
/// Margin on the end of the run, for the wall clock against the monotonic one.
const END_MARGIN_NS: u64 = 1_000_000_000;

/// What bounds the gap records of a run file (docs/run-file.md, "Implausible gap
/// records"): the tick channels' `seq`, at the tick's deadline (a sensor sample of a
/// real-time run) or at its stamp; one tick per control period at most in real time, one
/// per microsecond in lockstep; the run ending at its end record's time, or for a file
/// that was not closed at its last modification, and no earlier than its newest stamp.
fn gap_bounds(
    file: &RunFile,
    config: &Config,
    sensors: &[SensorSample],
    commands: &[CommandSample],
    verdicts: &[SupervisorSample],
    modified: Option<std::time::SystemTime>,
) -> GapBounds<impl Fn(&Record) -> Option<Sequenced> + use<>> {
    let h = &file.header;
    let end_unix_ns = match &file.footer {
        Some(f) => Some(f.end_unix_ns),
        None => modified
            .and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok())
            .map(|d| d.as_nanos() as u64),
    };
    let end_by_wall = end_unix_ns.map_or(0, |e| {
        h.start_monotonic_ns
            .saturating_add(e.saturating_sub(h.start_unix_ns))
    });
    let newest_stamp = sensors
        .iter()
        .map(|s| s.stamp_ns)
        .chain(commands.iter().map(|c| c.stamp_ns))
        .chain(verdicts.iter().map(|v| v.stamp_ns))
        .max()
        .unwrap_or(0);
    let lockstep = sensors.is_empty()
        || sensors
            .iter()
            .any(|s| s.flags & crane_ipc::sensor_flags::LOCKSTEP != 0);
    let period_ns = (config.control.period_s * 1e9).round() as u64;
    GapBounds {
        seq_of: |r: &Record| -> Option<Sequenced> {
            match r.channel {
                channel::SENSOR => record::decode::<SensorSample>(&r.payload).map(|s| Sequenced {
                    seq: s.seq,
                    at_ns: if s.deadline_ns > 0 {
                        s.deadline_ns
                    } else {
                        s.stamp_ns
                    },
                }),
                channel::COMMAND => {
                    record::decode::<CommandSample>(&r.payload).map(|c| Sequenced {
                        seq: c.seq,
                        at_ns: c.sensor_stamp_ns,
                    })
                }
                channel::SUPERVISOR => {
                    record::decode::<SupervisorSample>(&r.payload).map(|v| Sequenced {
                        seq: v.seq,
                        at_ns: v.stamp_ns,
                    })
                }
                _ => None,
            }
        },
        end_ns: end_by_wall.max(newest_stamp).saturating_add(END_MARGIN_NS),
        min_tick_ns: if lockstep {
            LOCKSTEP_MIN_TICK_NS
        } else {
            period_ns.max(LOCKSTEP_MIN_TICK_NS)
        },
    }
}

/// One lifetime of the I/O process in a run file. The I/O process numbers its ticks
/// from 0 for its life, so a sensor `seq` that goes back (to 0, or to a few ticks if the
/// logger missed the first) starts a new lifetime: a restarted I/O process, whose plant,
/// controller and supervisor start again. Each lifetime is scored on its own.
pub struct Lifetime {
    /// 1, 2, ...
    pub number: usize,
    pub sensors: Vec<SensorSample>,
    /// The commands that answered its sensor samples (by the stamp of the sample).
    pub commands: Vec<CommandSample>,
    /// The verdicts published during it.
    pub verdicts: Vec<SupervisorSample>,
    /// Byte offset of its first sensor record.
    pub offset: Option<u64>,
}

/// The lifetimes of the I/O process in `r`, in order (one if it never restarted).
pub fn lifetimes(r: &Run) -> Vec<Lifetime> {
    let mut lives: Vec<Lifetime> = Vec::new();
    let mut starts_ns: Vec<u64> = Vec::new();
    let mut previous: Option<u64> = None;
    for (s, rec) in r.sensors.iter().zip(r.file.channel(channel::SENSOR)) {
        if lives.is_empty() || previous.is_some_and(|p| s.seq < p) {
            if !lives.is_empty() {
                starts_ns.push(s.stamp_ns);
            }
            lives.push(Lifetime {
                number: lives.len() + 1,
                sensors: Vec::new(),
                commands: Vec::new(),
                verdicts: Vec::new(),
                offset: Some(rec.offset),
            });
        }
        previous = Some(s.seq);
        lives.last_mut().expect("pushed").sensors.push(*s);
    }
    if lives.is_empty() {
        lives.push(Lifetime {
            number: 1,
            sensors: Vec::new(),
            commands: Vec::new(),
            verdicts: Vec::new(),
            offset: None,
        });
    }
    // Lifetime k + 1 begins at the stamp of its first sensor sample (the monotonic
    // clock: one for every process on the machine).
    let of = |stamp_ns: u64| starts_ns.partition_point(|&b| b <= stamp_ns);
    for c in &r.commands {
        lives[of(c.sensor_stamp_ns)].commands.push(*c);
    }
    for v in &r.verdicts {
        lives[of(v.stamp_ns)].verdicts.push(*v);
    }
    lives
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
            channels::SENSOR.name,
            &r.sensors,
            sensor_row,
            sensor_row(&SensorSample::default()),
        )?,
        write_csv(
            dir,
            channels::COMMAND.name,
            &r.commands,
            command_row,
            command_row(&CommandSample::default()),
        )?,
        write_csv(
            dir,
            channels::SUPERVISOR.name,
            &r.verdicts,
            verdict_row,
            verdict_row(&SupervisorSample::default()),
        )?,
        write_csv(
            dir,
            channels::SETPOINT.name,
            &r.setpoints,
            setpoint_row,
            setpoint_row(&SetpointSample::default()),
        )?,
        write_csv(
            dir,
            channels::REQUEST.name,
            &r.requests,
            request_row,
            request_row(&RequestSample::default()),
        )?,
        write_csv(
            dir,
            channels::STATUS.name,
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
                    ("channel", g.record.channel.to_string()),
                    ("from_seq", g.record.from_seq.to_string()),
                    ("to_seq", g.record.to_seq.to_string()),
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
    #[serde(flatten)]
    summary: RunSummary,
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

/// One lifetime scored exactly as `cranectl run` scores a live run, to the target its
/// commands worked to (that of `cranectl run --target`, or of the last `cranectl move`).
fn score_lifetime(r: &Run, l: &Lifetime) -> Result<LifetimeReport, Failure> {
    let period_ns = (r.config.control.period_s * 1e9).round() as u64;
    // A simulated run's samples carry the true state; a board's do not.
    let scored = match l.sensors.first() {
        Some(s) if s.flags & crane_ipc::sensor_flags::TRUTH_VALID == 0 => Scored::MeasuredState,
        _ => Scored::TrueState,
    };
    let target_m = l
        .commands
        .iter()
        .rev()
        .find(|c| c.flags & command_flags::HOLDING == 0)
        .map_or(r.config.control.target_m, |c| c.target_m);
    let mut config = r.config.clone();
    config.control.target_m = target_m;
    let mut score = Score::new(&config, l.sensors.len() as u64, scored);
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
        summary: {
            let start_m = score.start_m().unwrap_or(config.plant.initial.x_m);
            RunSummary::new(&config, start_m, target_m, score.metrics(), scored)
        },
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

fn build_report(r: &Run, lives: &[Lifetime]) -> Result<Report, Failure> {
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
fn report_json(rep: &Report) -> Result<serde_json::Value, Failure> {
    let fail = |e: serde_json::Error| Failure::Runtime(e.to_string());
    let mut value = serde_json::to_value(rep).map_err(fail)?;
    if let [only] = &rep.lifetimes[..]
        && let (Some(top), serde_json::Value::Object(life)) = (
            value.as_object_mut(),
            serde_json::to_value(only).map_err(fail)?,
        )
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

fn print_scoring(l: &LifetimeReport, config: &Config) {
    print!("{}", report::table(&l.summary, config));
    println!();
    println!("timing (from the record):");
    if l.timing.lateness.count > 0 {
        println!("  tick lateness             {}", l.timing.lateness);
    }
    println!("  sensor-to-command latency {}", l.timing.latency);
    println!(
        "  {} overruns, {} ticks without a fresh command, {} ticks in the safe state",
        l.timing.overruns, l.timing.missed, l.timing.safe_state
    );
    if l.trips.is_empty() {
        println!("supervisor: no trip after arming");
    }
    for t in &l.trips {
        println!("supervisor trip at tick {}: {}", t.tick, t.reason);
    }
}

/// `cranectl report RUN [--plot DIR] [--json]`.
pub fn report(run: &Path, plot: Option<&Path>, json: bool) -> Result<(), Failure> {
    let r = load(run)?;
    let lives = lifetimes(&r);
    let rep = build_report(&r, &lives)?;
    if let Some(dir) = plot {
        for l in &lives {
            let written = plots(&r, l, lives.len(), dir)?;
            if !json {
                println!("figure: {} and .svg", written.png.display());
            }
        }
    }
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(&report_json(&rep)?).map_err(Failure::runtime)?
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
        match (&rep.problem, rep.closed, &rep.end_note) {
            (Some(p), _, _) => format!("read up to a problem: {p}"),
            (None, true, Some(note)) => format!("closed ({note})"),
            (None, true, None) => "closed".to_string(),
            (None, false, _) => "not closed (no end record)".to_string(),
        }
    );
    println!();
    if let [only] = &rep.lifetimes[..] {
        print_scoring(only, &r.config);
    } else {
        println!(
            "the I/O process restarted {} time{} in this file (its sensor seq started again): \
             {} lifetimes, each scored on its own",
            rep.io_restarts,
            if rep.io_restarts == 1 { "" } else { "s" },
            rep.lifetimes.len()
        );
        for l in &rep.lifetimes {
            println!();
            println!(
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
            );
            print_scoring(l, &r.config);
        }
        println!();
    }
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
    for d in &rep.damaged_gaps {
        println!("damage: {d}");
    }
    Ok(())
}

/// The figure of lifetime `l` (of `lives`) of the I/O process in `r`.
fn plots(r: &Run, l: &Lifetime, lives: usize, dir: &Path) -> Result<crane_plot::Written, Failure> {
    use crane_plot::{Figure, Panel, Rgb, Series, decimate};
    std::fs::create_dir_all(dir)
        .map_err(|e| Failure::Runtime(format!("{}: cannot create: {e}", dir.display())))?;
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
    figure.write(&stem).map_err(Failure::runtime)
}

/// Why `replay` has nothing to compare (exit code 2: the record cannot be replayed).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum NothingToReplay {
    /// The record has no command records: the controller answered no tick in it.
    NoCommands {
        /// The run file.
        path: PathBuf,
        /// Its sensor records.
        sensors: usize,
    },
    /// The record lacks the sensor sample of the first tick each lifetime's controller
    /// answered (a gap), so no command can be recomputed.
    FirstTicksMissing {
        /// The run file.
        path: PathBuf,
        /// Its command records.
        commands: usize,
        /// The first tick answered (of the first lifetime with commands).
        tick: u64,
    },
}

impl std::fmt::Display for NothingToReplay {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            NothingToReplay::NoCommands { path, sensors } => write!(
                f,
                "{}: nothing to replay: the record has no command records (the controller \
                 answered none of its {sensors} sensor samples), so there is no force to \
                 compare",
                path.display()
            ),
            NothingToReplay::FirstTicksMissing {
                path,
                commands,
                tick,
            } => write!(
                f,
                "{}: nothing to replay: the record has {commands} command records, but not \
                 the sensor sample of tick {tick}, the first one they answer (a gap), so no \
                 force can be recomputed",
                path.display()
            ),
        }
    }
}

impl std::error::Error for NothingToReplay {}

/// `cranectl replay RUN`: the recorded sensor samples through the recorded controller
/// configuration, in-process; the forces compared with the recorded ones. Each
/// lifetime of the I/O process in the file is replayed from a fresh controller (the
/// controller restarts with its I/O process, docs/operations.md). A record with nothing
/// to compare is an error ([`NothingToReplay`]).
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
    let lives = lifetimes(&r);
    let mut compared = 0u64;
    let mut first: Option<Divergence> = None;
    let mut differing = 0u64;
    let mut cuts: Vec<(usize, u64, u64)> = Vec::new();
    let period_ns = (config.control.period_s * 1e9).round() as u64;
    for life in lives.iter().filter(|l| !l.commands.is_empty()) {
        let mut law = config.control.build(&config.source_name)?;
        // The controller answered these ticks, in this order; it saw nothing else. A
        // gap in the record ends the comparison: the controller stepped on a sample the
        // replay does not have.
        let mut sensors = life.sensors.iter();
        let mut in_life = 0u64;
        let mut last: Option<&SensorSample> = None;
        for c in &life.commands {
            let Some(s) = sensors.find(|s| s.seq >= c.seq).filter(|s| s.seq == c.seq) else {
                cuts.push((life.number, c.seq, in_life));
                break;
            };
            // Ticks the controller skipped (it answered the newest sample), and a
            // stalled board's plant time, pass for the law as they did in the run.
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
            in_life += 1;
            if out.force_n.to_bits() != c.force_n.to_bits() {
                differing += 1;
                if first.is_none() {
                    first = Some(Divergence {
                        lifetime: life.number,
                        tick: c.seq,
                        recorded_n: c.force_n,
                        replayed_n: out.force_n,
                    });
                }
            }
        }
        compared += in_life;
    }
    let in_lifetime = |n: usize| {
        if lives.len() > 1 {
            format!(" in lifetime {n} of the I/O process")
        } else {
            String::new()
        }
    };
    if compared == 0 {
        let e = match (r.commands.len(), cuts.first()) {
            (0, _) | (_, None) => NothingToReplay::NoCommands {
                path: r.path.clone(),
                sensors: r.sensors.len(),
            },
            (commands, Some(&(_, tick, _))) => NothingToReplay::FirstTicksMissing {
                path: r.path.clone(),
                commands,
                tick,
            },
        };
        return Err(Failure::Input(e.to_string()));
    }
    for &(n, k, before) in &cuts {
        eprintln!(
            "warning: {}: the record has no sensor sample of tick {k}{}, which the controller \
             answered (a gap): compared the {before} commands before it",
            r.path.display(),
            in_lifetime(n)
        );
    }
    let outcome = ReplayOutcome {
        compared,
        differing,
        first_divergence: first,
        stopped_at_gap: cuts.first().map(|c| c.1),
        lifetimes: lives.len(),
    };
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(&outcome).map_err(Failure::runtime)?
        );
    }
    match first {
        None => {
            if !json {
                println!(
                    "replayed {compared} commands with {}: identical to the record, bit for bit{}",
                    config.control.kind.name(),
                    if lives.len() > 1 {
                        format!(
                            " ({} lifetimes of the I/O process, each from a fresh controller)",
                            lives.len()
                        )
                    } else {
                        String::new()
                    }
                );
            }
            Ok(())
        }
        Some(d) => Err(Failure::Runtime(format!(
            "replay diverges from the record: first at tick {}{}: recorded {} N, replayed {} N \
             (difference {:e} N); {differing} of {compared} commands differ",
            d.tick,
            in_lifetime(d.lifetime),
            d.recorded_n,
            d.replayed_n,
            d.replayed_n - d.recorded_n
        ))),
    }
}

#[derive(Debug, Clone, Copy, Serialize)]
struct Divergence {
    /// The lifetime of the I/O process it is in (1, 2, ...).
    lifetime: usize,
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
    /// Lifetimes of the I/O process in the file, each replayed from a fresh controller.
    lifetimes: usize,
}
