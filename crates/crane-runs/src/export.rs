//! `cranectl export RUN --csv DIR`: a run file as tables for analysis.
//!
//! Each channel becomes `<channel>.csv`, and the tick channels together `ticks.csv`
//! (one row per tick: the sensor sample, the command that answered it and the verdict
//! on it, aligned by `seq` within one lifetime of the I/O process). Every table has
//! `t_s`, seconds from the start of the run; codes and flags are written as names
//! ([`crate::codes`]); "none" is an empty cell. `run.json` says what the run was and
//! `config.toml` is its effective configuration. Column names and units:
//! docs/run-file.md, "Export files".
//!
//! A channel's table is one function from its sample to a [`Row`] and one line in
//! [`export`].

use crate::RunsError;
use crate::cell::Cell;
use crate::codes;
use crate::columns as col;
use crate::load::{Run, lifetimes};
use crane_config::ControllerKind;
use crane_ipc::channels;
use crane_ipc::{
    ActionKind, ActionSample, CommandSample, NO_COMMAND, NO_STATE, NO_TICK, Outcome, RequestSample,
    SensorSample, SetpointSample, StatusSample, SupervisorSample, command_flags, sensor_flags,
};
use crane_runfile::{Gap, GapRecord};
use serde::Serialize;
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Column names and values of one row, kept together so they cannot drift apart: a CSV
/// row of the export, a message of the MCAP export and of the live view (crane-foxglove).
pub type Row = Vec<(&'static str, Cell)>;

/// The name of the merged per-tick table.
pub const TICKS: &str = "ticks";

/// What every row function needs to know about the run: its timebase, its lifetimes
/// and its controller (which names the diagnostic columns).
pub struct Context {
    start_monotonic_ns: u64,
    /// The stamps at which lifetimes 2, 3, ... of the I/O process begin.
    lifetime_starts_ns: Vec<u64>,
    diagnostics: DiagnosticColumns,
    channel_names: Vec<(u16, String)>,
}

impl Context {
    /// The context of the run `r`.
    pub fn of(r: &Run) -> Self {
        let lifetime_starts_ns = lifetimes(r)
            .iter()
            .skip(1)
            .filter_map(|l| l.sensors.first().map(|s| s.stamp_ns))
            .collect();
        Context {
            start_monotonic_ns: r.file.header.start_monotonic_ns,
            lifetime_starts_ns,
            diagnostics: DiagnosticColumns::of(r.config.control.kind),
            channel_names: r
                .file
                .header
                .channels
                .iter()
                .map(|c| (c.id, c.name.clone()))
                .collect(),
        }
    }

    /// The context of a live view that started at the monotonic `start_ns`: one
    /// lifetime, the diagnostics of `controller`, the channels of this build.
    pub fn live(start_ns: u64, controller: ControllerKind) -> Self {
        Context {
            start_monotonic_ns: start_ns,
            lifetime_starts_ns: Vec::new(),
            diagnostics: DiagnosticColumns::of(controller),
            channel_names: Vec::new(),
        }
    }

    /// Seconds from the start of the run to the monotonic `stamp_ns` (negative before
    /// it).
    fn t_s(&self, stamp_ns: u64) -> Cell {
        let ns = i128::from(stamp_ns) - i128::from(self.start_monotonic_ns);
        Cell::from(ns as f64 / 1e9)
    }

    /// The lifetime of the I/O process (1, 2, ...) a monotonic stamp falls in.
    fn lifetime(&self, stamp_ns: u64) -> Cell {
        Cell::from((self.lifetime_starts_ns.partition_point(|&b| b <= stamp_ns) + 1) as u64)
    }
}

/// A `seq` that may be "none": a missing value for the sentinel.
fn seq_or_empty(seq: u64, none: u64) -> Cell {
    Cell::Integer((seq != none).then_some(seq))
}

/// The names of [`CommandSample::errors`], `estimates` and `performance_bound` for the
/// run's controller (their meaning depends on it, `crane_control::Diagnostics`). Slots
/// the controller never fills are left out.
pub struct DiagnosticColumns {
    errors: [&'static str; 4],
    estimates: &'static [&'static str],
    performance_bound: Option<&'static str>,
}

impl DiagnosticColumns {
    /// The columns of `kind`'s diagnostics.
    pub fn of(kind: ControllerKind) -> Self {
        match kind {
            ControllerKind::Lqr | ControllerKind::Smc => DiagnosticColumns {
                errors: [
                    "error_x_m",
                    "error_v_m_per_s",
                    "error_theta_rad",
                    "error_omega_rad_per_s",
                ],
                estimates: &[],
                performance_bound: None,
            },
            ControllerKind::Adaptive => DiagnosticColumns {
                errors: ["z1", "z2", "z3", "z4"],
                estimates: &["theta_hat", "d_hat", "p_hat"],
                performance_bound: Some("kappa"),
            },
            ControllerKind::PlannedTracking => DiagnosticColumns {
                errors: [
                    "payload_error_m",
                    "payload_error_m_per_s",
                    "payload_error_m_per_s2",
                    "payload_error_m_per_s3",
                ],
                estimates: &[
                    "trolley_mass_hat_kg",
                    "payload_mass_kg",
                    "coulomb_friction_hat_n",
                    "unexplained_force_n",
                    "funnel_gain",
                ],
                performance_bound: Some("funnel_rho_m"),
            },
        }
    }
}

/// `sensor.csv`: what the I/O process measured.
pub fn sensor_row(cx: &Context, s: &SensorSample) -> Row {
    let truth = s.flags & sensor_flags::TRUTH_VALID != 0;
    let t = |v: f64| Cell::Number(truth.then_some(v));
    vec![
        (col::SEQ, Cell::from(s.seq)),
        ("lifetime", cx.lifetime(s.stamp_ns)),
        (col::T_S, cx.t_s(s.stamp_ns)),
        ("stamp_ns", Cell::from(s.stamp_ns)),
        (
            "deadline_ns",
            seq_or_empty(s.deadline_ns, 0), // 0: lockstep, no deadline
        ),
        (col::X_MEASURED_M, Cell::from(s.x_m)),
        (col::V_ESTIMATED_M_PER_S, Cell::from(s.v_m_per_s)),
        (col::THETA_MEASURED_RAD, Cell::from(s.theta_rad)),
        (
            col::OMEGA_ESTIMATED_RAD_PER_S,
            Cell::from(s.omega_rad_per_s),
        ),
        ("position_counts", Cell::from(s.position_counts)),
        ("angle_counts", Cell::from(s.angle_counts)),
        ("applied_force_n", Cell::from(s.applied_force_n)),
        (
            "applied_command_seq",
            seq_or_empty(s.applied_command_seq, NO_COMMAND),
        ),
        (col::X_TRUE_M, t(s.truth[0])),
        (col::V_TRUE_M_PER_S, t(s.truth[1])),
        (col::THETA_TRUE_RAD, t(s.truth[2])),
        (col::OMEGA_TRUE_RAD_PER_S, t(s.truth[3])),
        (
            "flags",
            Cell::Text(codes::flags(s.flags, &codes::SENSOR_FLAGS)),
        ),
        ("flags_raw", Cell::from(s.flags)),
        ("missed_in_a_row", Cell::from(s.missed_in_a_row)),
        // The stage stamps (docs/realtime.md, "Where the time goes"); 0: not stamped.
        ("woke_ns", seq_or_empty(s.woke_ns, 0)),
        ("prev_notified_ns", seq_or_empty(s.prev_notified_ns, 0)),
        ("prev_answered_ns", seq_or_empty(s.prev_answered_ns, 0)),
        ("prev_applied_ns", seq_or_empty(s.prev_applied_ns, 0)),
    ]
}

/// `command.csv`: the controller's answers.
pub fn command_row(cx: &Context, c: &CommandSample) -> Row {
    let d = &cx.diagnostics;
    let mut row = vec![
        (col::SEQ, Cell::from(c.seq)),
        ("lifetime", cx.lifetime(c.sensor_stamp_ns)),
        (col::T_S, cx.t_s(c.sensor_stamp_ns)),
        ("stamp_ns", Cell::from(c.stamp_ns)),
        ("sensor_stamp_ns", Cell::from(c.sensor_stamp_ns)),
        (col::FORCE_N, Cell::from(c.force_n)),
        (col::RAW_FORCE_N, Cell::from(c.raw_force_n)),
        (
            col::SATURATED,
            Cell::from(c.flags & command_flags::SATURATED != 0),
        ),
        ("target_m", Cell::from(c.target_m)),
        (col::FEEDFORWARD_N, Cell::from(c.feedforward_n)),
        (col::SLIDING_SURFACE, Cell::from(c.sliding_surface)),
    ];
    row.extend(
        d.errors
            .iter()
            .zip(c.errors)
            .map(|(n, v)| (*n, Cell::from(v))),
    );
    row.extend(
        d.estimates
            .iter()
            .zip(c.estimates)
            .map(|(n, v)| (*n, Cell::from(v))),
    );
    if let Some(n) = d.performance_bound {
        row.push((n, Cell::from(c.performance_bound)));
    }
    row.extend([
        ("compute_ns", Cell::from(c.compute_ns)),
        (
            "flags",
            Cell::Text(codes::flags(c.flags, &codes::COMMAND_FLAGS)),
        ),
        ("flags_raw", Cell::from(c.flags)),
        ("woke_ns", seq_or_empty(c.woke_ns, 0)),
    ]);
    row
}

/// `supervisor.csv`: the verdicts.
pub fn verdict_row(cx: &Context, v: &SupervisorSample) -> Row {
    vec![
        (col::SEQ, Cell::from(v.seq)),
        ("lifetime", cx.lifetime(v.stamp_ns)),
        (col::T_S, cx.t_s(v.stamp_ns)),
        ("stamp_ns", Cell::from(v.stamp_ns)),
        ("state", codes::state(v.state).into()),
        ("reason", codes::reason(v.reason).into()),
        ("value", Cell::from(v.value)),
        ("limit", Cell::from(v.limit)),
        ("trips", Cell::from(v.trips)),
        ("trip_seq", seq_or_empty(v.trip_seq, NO_TICK)),
        ("last_reason", codes::reason(v.last_reason).into()),
        ("last_value", Cell::from(v.last_value)),
        ("last_limit", Cell::from(v.last_limit)),
        ("refusal", codes::reason(v.refusal).into()),
        ("refusal_value", Cell::from(v.refusal_value)),
        ("refusal_limit", Cell::from(v.refusal_limit)),
        ("resets", Cell::from(v.resets)),
        ("refusals", Cell::from(v.refusals)),
        ("verdict", codes::reason(v.verdict).into()),
        ("estops", Cell::from(v.estops)),
        ("eq15_warnings", Cell::from(v.warnings)),
        ("eq15_warning", codes::reason(v.warning).into()),
        ("woke_ns", seq_or_empty(v.woke_ns, 0)),
        ("sensor_stamp_ns", seq_or_empty(v.sensor_stamp_ns, 0)),
    ]
}

/// `setpoint.csv`: the targets sent.
pub fn setpoint_row(cx: &Context, s: &SetpointSample) -> Row {
    vec![
        (col::SEQ, Cell::from(s.seq)),
        (col::T_S, cx.t_s(s.stamp_ns)),
        ("stamp_ns", Cell::from(s.stamp_ns)),
        ("target_m", Cell::from(s.target_m)),
        ("sender_pid", pid_or_empty(s.sender_pid)),
    ]
}

/// A sender's pid: empty when not known (0: a record of version 1).
fn pid_or_empty(pid: u32) -> Cell {
    Cell::Integer((pid != 0).then_some(u64::from(pid)))
}

/// `request.csv`: the operator requests.
pub fn request_row(cx: &Context, q: &RequestSample) -> Row {
    vec![
        (col::SEQ, Cell::from(q.seq)),
        (col::T_S, cx.t_s(q.stamp_ns)),
        ("stamp_ns", Cell::from(q.stamp_ns)),
        ("kind", codes::request_kind(q.kind).into()),
        (
            "target_process",
            codes::target_process(q.target_process).into(),
        ),
        ("sender_pid", pid_or_empty(q.sender_pid)),
    ]
}

/// `action.csv`: what the controller and the supervisor did with each set-point and
/// request, for whom; the refused ones with why.
pub fn action_row(cx: &Context, a: &ActionSample) -> Row {
    let refused = a.outcome == Outcome::Refused.code();
    let number = |v: f64| Cell::Number(refused.then_some(v));
    vec![
        (col::SEQ, Cell::from(a.seq)),
        (col::T_S, cx.t_s(a.stamp_ns)),
        ("stamp_ns", Cell::from(a.stamp_ns)),
        ("kind", codes::action_kind(a.kind).into()),
        ("answered_by", codes::process(a.by).into()),
        ("sender_pid", pid_or_empty(a.sender_pid)),
        ("request_seq", Cell::from(a.request_seq)),
        ("request_t_s", cx.t_s(a.request_stamp_ns)),
        ("tick", seq_or_empty(a.tick, NO_TICK)),
        (
            "target_m",
            Cell::Number((a.kind == ActionKind::Move.code()).then_some(a.target_m)),
        ),
        ("outcome", codes::outcome(a.outcome).into()),
        ("reason", codes::reason(a.reason).into()),
        ("value", number(a.value)),
        ("limit", number(a.limit)),
        (
            "supervisor_state",
            if a.state == NO_STATE {
                Cell::Text(String::new())
            } else {
                codes::state(a.state).into()
            },
        ),
    ]
}

/// `status.csv`: the processes' counters and timing.
pub fn status_row(cx: &Context, s: &StatusSample) -> Row {
    let mut row = vec![
        ("process", codes::process(s.process).into()),
        ("pid", Cell::from(s.pid)),
        (col::T_S, cx.t_s(s.stamp_ns)),
        ("stamp_ns", Cell::from(s.stamp_ns)),
        ("ticks", Cell::from(s.ticks)),
        ("overruns", Cell::from(s.overruns)),
        ("missed", Cell::from(s.missed)),
        ("policy", codes::policy(s.policy).into()),
        ("priority", Cell::from(s.priority)),
    ];
    const NAMES: [[&str; 5]; 3] = [
        [
            "lateness_count",
            "lateness_p50_ns",
            "lateness_p99_ns",
            "lateness_p999_ns",
            "lateness_max_ns",
        ],
        [
            "compute_count",
            "compute_p50_ns",
            "compute_p99_ns",
            "compute_p999_ns",
            "compute_max_ns",
        ],
        [
            "latency_count",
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
                .zip([p.count, p.p50_ns, p.p99_ns, p.p999_ns, p.max_ns])
                .map(|(n, v)| (*n, Cell::from(v))),
        );
    }
    row
}

/// A gap, for the header of an empty `gaps.csv`.
const NO_GAP: Gap = Gap {
    offset: 0,
    in_block: None,
    record: GapRecord {
        channel: 0,
        from_seq: 0,
        to_seq: 0,
    },
};

/// `gaps.csv`: the samples the logger lost.
pub fn gap_row(cx: &Context, g: &Gap) -> Row {
    let r = &g.record;
    let channel = cx
        .channel_names
        .iter()
        .find(|(id, _)| *id == r.channel)
        .map_or_else(|| format!("unknown-{}", r.channel), |(_, n)| n.clone())
        .into();
    vec![
        ("channel", channel),
        ("from_seq", Cell::from(r.from_seq)),
        ("to_seq", Cell::from(r.to_seq)),
        ("lost", Cell::from(r.lost())),
        ("offset", Cell::from(g.offset)),
        ("offset_in_block", Cell::Integer(g.in_block)),
    ]
}

/// The names of a part of the merged table: `row`'s columns without those in `skip`,
/// renamed by `rename`, and its values, or empty cells if the sample is missing.
fn part(
    row: Row,
    present: bool,
    skip: &[&str],
    rename: &[(&str, &'static str)],
) -> impl Iterator<Item = (&'static str, Cell)> {
    let skip: Vec<&str> = skip.to_vec();
    let rename: Vec<(&str, &'static str)> = rename.to_vec();
    row.into_iter()
        .filter(move |(n, _)| !skip.contains(n))
        .map(move |(n, v)| {
            let name = rename
                .iter()
                .find(|(from, _)| *from == n)
                .map_or(n, |r| r.1);
            (name, if present { v } else { v.missing() })
        })
}

/// `ticks.csv`: one row per tick of one lifetime of the I/O process: its sensor
/// sample, the command that answered it and the verdict on it; the cells of a sample
/// the record lacks are empty.
pub fn tick_row(
    cx: &Context,
    seq: u64,
    lifetime: usize,
    s: Option<&SensorSample>,
    c: Option<&CommandSample>,
    v: Option<&SupervisorSample>,
) -> Row {
    let stamp = s
        .map(|s| s.stamp_ns)
        .or(c.map(|c| c.sensor_stamp_ns))
        .or(v.map(|v| v.stamp_ns))
        .unwrap_or(cx.start_monotonic_ns);
    let common = [col::SEQ, "lifetime", col::T_S];
    let mut row: Row = vec![
        (col::SEQ, Cell::from(seq)),
        ("lifetime", Cell::from(lifetime as u64)),
        (col::T_S, cx.t_s(stamp)),
    ];
    row.extend(part(
        sensor_row(cx, s.unwrap_or(&SensorSample::default())),
        s.is_some(),
        &common,
        &[
            ("stamp_ns", "sensor_stamp_ns"),
            ("flags", "sensor_flags"),
            ("flags_raw", "sensor_flags_raw"),
            ("woke_ns", "io_woke_ns"),
        ],
    ));
    row.extend(part(
        command_row(cx, c.unwrap_or(&CommandSample::default())),
        c.is_some(),
        &[col::SEQ, "lifetime", col::T_S, "sensor_stamp_ns"],
        &[
            ("stamp_ns", "command_stamp_ns"),
            ("flags", "command_flags"),
            ("flags_raw", "command_flags_raw"),
            ("woke_ns", "controller_woke_ns"),
        ],
    ));
    row.extend(part(
        verdict_row(cx, v.unwrap_or(&SupervisorSample::default())),
        v.is_some(),
        &[col::SEQ, "lifetime", col::T_S, "sensor_stamp_ns"],
        &[
            ("stamp_ns", "verdict_stamp_ns"),
            ("woke_ns", "supervisor_woke_ns"),
        ],
    ));
    row
}

/// Write `rows` as CSV to `w` (`header` names the columns when there are no rows).
fn write_rows<W: Write>(
    w: W,
    header: Row,
    rows: impl Iterator<Item = Row>,
) -> Result<usize, csv::Error> {
    let mut w = csv::Writer::from_writer(w);
    w.write_record(header.iter().map(|(n, _)| *n))?;
    let mut n = 0;
    for row in rows {
        debug_assert!(row.iter().map(|c| c.0).eq(header.iter().map(|c| c.0)));
        w.write_record(row.iter().map(|(_, v)| v.to_string()))?;
        n += 1;
    }
    w.flush()?;
    Ok(n)
}

/// One channel's table as `dir/<name>.csv`, its header that of `row`.
fn table<T: Default>(
    dir: &Path,
    name: &str,
    cx: &Context,
    items: &[T],
    row: impl Fn(&Context, &T) -> Row,
) -> Result<(PathBuf, usize), RunsError> {
    table_of(dir, name, cx, items, row, &T::default())
}

/// [`table`] for a type without a default: `empty` gives the header.
fn table_of<T>(
    dir: &Path,
    name: &str,
    cx: &Context,
    items: &[T],
    row: impl Fn(&Context, &T) -> Row,
    empty: &T,
) -> Result<(PathBuf, usize), RunsError> {
    let path = dir.join(format!("{name}.csv"));
    let file = std::fs::File::create(&path).map_err(|e| RunsError::write(&path, e))?;
    let n = write_rows(
        std::io::BufWriter::new(file),
        row(cx, empty),
        items.iter().map(|i| row(cx, i)),
    )
    .map_err(|e| RunsError::write(&path, e))?;
    Ok((path, n))
}

/// The merged per-tick table of `r` ([`tick_row`]) written to `w`; its row count.
pub fn write_ticks<W: Write>(r: &Run, w: W) -> Result<usize, csv::Error> {
    let cx = Context::of(r);
    let mut rows: Vec<Row> = Vec::with_capacity(r.sensors.len());
    for life in lifetimes(r) {
        type Slots<'a> = (
            Option<&'a SensorSample>,
            Option<&'a CommandSample>,
            Option<&'a SupervisorSample>,
        );
        let mut by_seq: BTreeMap<u64, Slots> = BTreeMap::new();
        for s in &life.sensors {
            by_seq.entry(s.seq).or_default().0 = Some(s);
        }
        for c in &life.commands {
            by_seq.entry(c.seq).or_default().1 = Some(c);
        }
        for v in &life.verdicts {
            by_seq.entry(v.seq).or_default().2 = Some(v);
        }
        rows.extend(
            by_seq
                .into_iter()
                .map(|(seq, (s, c, v))| tick_row(&cx, seq, life.number, s, c, v)),
        );
    }
    write_rows(w, tick_row(&cx, 0, 1, None, None, None), rows.into_iter())
}

/// `run.json`: what the run was, for the analysis beside the tables.
#[derive(Debug, Serialize)]
pub struct Metadata {
    /// The run id of the header.
    pub run_id: String,
    /// The run file exported.
    pub run_file: PathBuf,
    /// Host name of the machine that ran it.
    pub host: String,
    /// Git revision of the binaries that ran it.
    pub git_revision: String,
    /// Version of the `cranectl` that exported it (the run file does not record the
    /// binaries' version, only their revision).
    pub exported_by_version: &'static str,
    /// The controller.
    pub controller: String,
    /// Its gains, as the run described them.
    pub controller_detail: String,
    /// Wall-clock start, RFC 3339 UTC.
    pub start_utc: String,
    /// Wall-clock start, ns since the Unix epoch.
    pub start_unix_ns: u64,
    /// Monotonic-clock start, ns: `t_s` counts from it.
    pub start_monotonic_ns: u64,
    /// Wall-clock end, RFC 3339 UTC (none if the file was not closed).
    pub end_utc: Option<String>,
    /// Why the run ended (the end record's note; none if the file was not closed).
    pub end_note: Option<String>,
    /// Lifetimes of the I/O process in the file.
    pub lifetimes: usize,
    /// Per channel: records and losses.
    pub channels: Vec<ChannelMeta>,
    /// What the reader had to say about the file.
    pub warnings: Vec<String>,
    /// The files of the export.
    pub files: Vec<String>,
}

/// One channel in [`Metadata`].
#[derive(Debug, Serialize)]
pub struct ChannelMeta {
    /// Its id in the file.
    pub id: u16,
    /// Its name (the CSV file's).
    pub name: String,
    /// The sample type of its records.
    pub type_name: String,
    /// Records read from the file.
    pub records: usize,
    /// Records the logger says it wrote (its end record; none if not closed).
    pub records_written: Option<u64>,
    /// Gap records (runs of lost samples) in the file.
    pub gap_records: usize,
    /// Samples lost, the sum of the gap records' ranges.
    pub lost: u64,
}

fn utc(unix_ns: u64) -> String {
    humantime::format_rfc3339_millis(
        std::time::UNIX_EPOCH + std::time::Duration::from_nanos(unix_ns),
    )
    .to_string()
}

/// The metadata of `r`, listing `files`.
pub fn metadata(r: &Run, files: Vec<String>) -> Metadata {
    let h = &r.file.header;
    let footer = r.file.footer.as_ref();
    Metadata {
        run_id: h.run_id.clone(),
        run_file: r.path.clone(),
        host: h.host.clone(),
        git_revision: h.git_revision.clone(),
        exported_by_version: env!("CARGO_PKG_VERSION"),
        controller: h.controller.clone(),
        controller_detail: h.controller_detail.clone(),
        start_utc: utc(h.start_unix_ns),
        start_unix_ns: h.start_unix_ns,
        start_monotonic_ns: h.start_monotonic_ns,
        end_utc: footer.map(|f| utc(f.end_unix_ns)),
        end_note: footer.map(|f| f.note.clone()),
        lifetimes: lifetimes(r).len(),
        channels: h
            .channels
            .iter()
            .map(|c| {
                let gaps = r.file.gaps.iter().filter(|g| g.record.channel == c.id);
                ChannelMeta {
                    id: c.id,
                    name: c.name.clone(),
                    type_name: c.type_name.clone(),
                    records: r.file.channel(c.id).count(),
                    records_written: footer
                        .and_then(|f| f.records.iter().find(|(id, _)| *id == c.id).map(|p| p.1)),
                    gap_records: gaps.clone().count(),
                    lost: gaps.map(|g| g.record.lost()).fold(0, u64::saturating_add),
                }
            })
            .collect(),
        warnings: r.warnings.clone(),
        files,
    }
}

/// `cranectl export RUN --csv DIR`: the run `r` written to `dir` as one table per
/// channel, the merged `ticks.csv`, `run.json` and `config.toml`. The files written,
/// with their row counts (none for the last two).
pub fn export(r: &Run, dir: &Path) -> Result<Vec<(PathBuf, Option<usize>)>, RunsError> {
    std::fs::create_dir_all(dir).map_err(|source| RunsError::CreateDir {
        path: dir.to_path_buf(),
        source,
    })?;
    let cx = Context::of(r);
    let mut written = vec![
        table(dir, channels::SENSOR.name, &cx, &r.sensors, sensor_row)?,
        table(dir, channels::COMMAND.name, &cx, &r.commands, command_row)?,
        table(
            dir,
            channels::SUPERVISOR.name,
            &cx,
            &r.verdicts,
            verdict_row,
        )?,
        table(
            dir,
            channels::SETPOINT.name,
            &cx,
            &r.setpoints,
            setpoint_row,
        )?,
        table(dir, channels::REQUEST.name, &cx, &r.requests, request_row)?,
        table(dir, channels::STATUS.name, &cx, &r.statuses, status_row)?,
        table(dir, channels::ACTION.name, &cx, &r.actions, action_row)?,
        table_of(dir, "gaps", &cx, &r.file.gaps, gap_row, &NO_GAP)?,
    ];
    let ticks = dir.join(format!("{TICKS}.csv"));
    let file = std::fs::File::create(&ticks).map_err(|e| RunsError::write(&ticks, e))?;
    let n =
        write_ticks(r, std::io::BufWriter::new(file)).map_err(|e| RunsError::write(&ticks, e))?;
    written.push((ticks, n));

    let config = dir.join("config.toml");
    std::fs::write(&config, &r.file.header.config_toml)
        .map_err(|e| RunsError::write(&config, e))?;
    let meta = dir.join("run.json");
    let mut files: Vec<String> = written
        .iter()
        .filter_map(|(p, _)| p.file_name().map(|n| n.to_string_lossy().into_owned()))
        .collect();
    files.extend(["config.toml".into(), "run.json".into()]);
    let json = serde_json::to_string_pretty(&metadata(r, files))?;
    std::fs::write(&meta, json + "\n").map_err(|e| RunsError::write(&meta, e))?;

    let mut out: Vec<(PathBuf, Option<usize>)> =
        written.into_iter().map(|(p, n)| (p, Some(n))).collect();
    out.extend([(config, None), (meta, None)]);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cx() -> Context {
        Context {
            start_monotonic_ns: 1_000_000_000,
            lifetime_starts_ns: vec![5_000_000_000],
            diagnostics: DiagnosticColumns::of(ControllerKind::PlannedTracking),
            channel_names: vec![(1, "sensor".into())],
        }
    }

    fn cell(row: &Row, name: &str) -> String {
        row.iter().find(|c| c.0 == name).expect(name).1.to_string()
    }

    #[test]
    fn rows_have_time_names_and_empty_cells_for_none() {
        let cx = cx();
        let s = SensorSample {
            seq: 7,
            stamp_ns: 1_500_000_000,
            applied_command_seq: NO_COMMAND,
            flags: sensor_flags::LOCKSTEP,
            truth: [1.0; 4],
            ..SensorSample::default()
        };
        let row = sensor_row(&cx, &s);
        assert_eq!(cell(&row, "t_s"), "0.5");
        assert_eq!(cell(&row, "lifetime"), "1");
        assert_eq!(cell(&row, "applied_command_seq"), "");
        assert_eq!(cell(&row, "x_true_m"), "", "truth not valid");
        assert_eq!(cell(&row, "flags"), "lockstep");
        assert_eq!(cell(&row, "flags_raw"), "64");
        let v = SupervisorSample {
            stamp_ns: 6_000_000_000,
            state: crane_ipc::SupervisorState::Armed.code(),
            trip_seq: NO_TICK,
            ..SupervisorSample::default()
        };
        let row = verdict_row(&cx, &v);
        assert_eq!(cell(&row, "lifetime"), "2");
        assert_eq!(cell(&row, "state"), "armed");
        assert_eq!(cell(&row, "reason"), "");
        assert_eq!(cell(&row, "trip_seq"), "");
        let row = command_row(&cx, &CommandSample::default());
        assert!(row.iter().any(|c| c.0 == "funnel_rho_m"));
        assert!(!row.iter().any(|c| c.0.starts_with("estimate_")));
        for (_, v) in row {
            assert_ne!(v.to_string(), u64::MAX.to_string());
        }
    }

    #[test]
    fn a_tick_without_a_command_has_empty_command_cells_and_unique_names() {
        let cx = cx();
        let s = SensorSample {
            seq: 3,
            stamp_ns: 2_000_000_000,
            ..SensorSample::default()
        };
        let row = tick_row(&cx, 3, 1, Some(&s), None, None);
        assert_eq!(cell(&row, "t_s"), "1");
        assert_eq!(cell(&row, "sensor_stamp_ns"), "2000000000");
        assert_eq!(cell(&row, "force_n"), "");
        assert_eq!(cell(&row, "state"), "");
        let mut names: Vec<&str> = row.iter().map(|c| c.0).collect();
        let n = names.len();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), n, "every column name once");
    }
}
