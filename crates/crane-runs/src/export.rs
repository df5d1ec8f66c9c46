//! `cranectl export RUN --csv DIR`: each channel of a run file as a CSV table.

use crate::RunsError;
use crate::load::Run;
use crane_ipc::channels;
use crane_ipc::{
    CommandSample, RequestSample, SensorSample, SetpointSample, StatusSample, SupervisorSample,
};
use std::path::{Path, PathBuf};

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
) -> Result<(PathBuf, usize), RunsError> {
    let path = dir.join(format!("{name}.csv"));
    let fail = |e: csv::Error| RunsError::write(&path, e);
    let mut w = csv::Writer::from_path(&path).map_err(fail)?;
    let header: Vec<&str> = items
        .first()
        .map_or(empty_header, &row)
        .iter()
        .map(|(n, _)| *n)
        .collect();
    w.write_record(&header).map_err(fail)?;
    for item in items {
        w.write_record(row(item).iter().map(|(_, v)| v.as_str()))
            .map_err(fail)?;
    }
    w.flush().map_err(|e| RunsError::write(&path, e))?;
    Ok((path, items.len()))
}

/// `cranectl export RUN --csv DIR`: each channel of the run `r` written to `dir` as
/// `<channel>.csv`. The files written, with their row counts.
pub fn export(r: &Run, dir: &Path) -> Result<Vec<(PathBuf, usize)>, RunsError> {
    std::fs::create_dir_all(dir).map_err(|source| RunsError::CreateDir {
        path: dir.to_path_buf(),
        source,
    })?;
    let written = vec![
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
    Ok(written)
}
