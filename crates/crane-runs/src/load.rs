//! Reading a run file back: its samples decoded, its configuration checked, its
//! lifetimes of the I/O process told apart (docs/run-file.md).

use crate::RunsError;
use crane_config::Config;
use crane_ipc::{
    ActionSample, CommandSample, RequestSample, SensorSample, SetpointSample, StatusSample,
    SupervisorSample,
};
use crane_node::record::{self, channel};
use crane_runfile::{GapBounds, Record, RunFile, Sequenced};
use std::path::{Path, PathBuf};

/// A run file read back, its samples decoded.
pub struct Run {
    /// Where it was read from.
    pub path: PathBuf,
    /// The file's header, records, gaps and damage.
    pub file: RunFile,
    /// The configuration in its header.
    pub config: Config,
    /// The I/O process's sensor samples.
    pub sensors: Vec<SensorSample>,
    /// The controller's commands.
    pub commands: Vec<CommandSample>,
    /// The supervisor's verdicts.
    pub verdicts: Vec<SupervisorSample>,
    /// The set-points.
    pub setpoints: Vec<SetpointSample>,
    /// The operator requests.
    pub requests: Vec<RequestSample>,
    /// The processes' status samples.
    pub statuses: Vec<StatusSample>,
    /// The answers to the operator's set-points and requests, in the order they were
    /// given (by stamp: the logger receives the controller's and the supervisor's in
    /// batches, not interleaved in time); none in files written before the `action`
    /// channel was recorded.
    pub actions: Vec<ActionSample>,
    /// What the reader has to say about the file (read up to a problem, not closed,
    /// damaged gap records), for the user to see.
    pub warnings: Vec<String>,
}

fn decoded<T: bytemuck::Pod>(file: &RunFile, id: u16, path: &Path) -> Result<Vec<T>, RunsError> {
    decoded_grown::<T>(file, id, path, 0)
}

/// The records of channel `id` as `T`; a record up to `grown` bytes shorter than `T`
/// is of the version before, whose fields are the first of `T`'s (the set-point and the
/// request of version 1 lacked the sender's pid, the sensor, command and supervisor
/// samples before the stage stamps lacked those): the rest reads as zero.
fn decoded_grown<T: bytemuck::Pod>(
    file: &RunFile,
    id: u16,
    path: &Path,
    grown: usize,
) -> Result<Vec<T>, RunsError> {
    file.channel(id)
        .map(|r| {
            let len = r.payload.len();
            let full = size_of::<T>();
            let sample = if len < full && full - len <= grown {
                let mut bytes = vec![0u8; full];
                bytes[..len].copy_from_slice(&r.payload);
                record::decode::<T>(&bytes)
            } else {
                record::decode::<T>(&r.payload)
            };
            sample.ok_or_else(|| RunsError::Record {
                path: path.to_path_buf(),
                offset: r.offset,
                len,
                sample: std::any::type_name::<T>(),
            })
        })
        .collect()
}

/// Bytes the set-point and request samples grew by in version 2 (the sender's pid).
const SENDER_FIELDS: usize = 8;
/// Bytes the sensor sample grew by in version 2 (its stage stamps).
const SENSOR_STAGE_FIELDS: usize = 32;
/// Bytes the command sample grew by in version 2 (the controller's wake-up).
const COMMAND_STAGE_FIELDS: usize = 8;
/// Bytes the supervisor sample grew by in version 3 (its wake-up and the judged
/// sample's stamp).
const VERDICT_STAGE_FIELDS: usize = 16;

/// Read and decode a run file. A damaged or cut-short file is read up to the problem,
/// which is reported in [`Run::warnings`] with its byte offset; gap records whose ranges
/// cannot be true are set apart as damage (docs/run-file.md, "Implausible gap records") and reported there too.
pub fn load(path: &Path) -> Result<Run, RunsError> {
    let bytes = std::fs::read(path).map_err(|source| RunsError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let mut file = crane_runfile::read(&bytes).map_err(|source| RunsError::RunFile {
        path: path.to_path_buf(),
        source,
    })?;
    let mut warnings = Vec::new();
    if let Some(problem) = &file.problem {
        warnings.push(format!(
            "{}: {problem}; reading the {} whole records before it",
            path.display(),
            file.records.len()
        ));
    } else if !file.is_closed() {
        warnings.push(format!(
            "{}: no end record (the logger did not close it); reading all {} records",
            path.display(),
            file.records.len()
        ));
    }
    let config = Config::from_toml_str(
        &file.header.config_toml,
        &format!("{} (the configuration in its header)", path.display()),
    )?;
    let sensors: Vec<SensorSample> =
        decoded_grown(&file, channel::SENSOR, path, SENSOR_STAGE_FIELDS)?;
    let commands: Vec<CommandSample> =
        decoded_grown(&file, channel::COMMAND, path, COMMAND_STAGE_FIELDS)?;
    let verdicts: Vec<SupervisorSample> =
        decoded_grown(&file, channel::SUPERVISOR, path, VERDICT_STAGE_FIELDS)?;
    let modified = std::fs::metadata(path).and_then(|m| m.modified()).ok();
    let bounds = gap_bounds(&file, &config, &sensors, &commands, &verdicts, modified);
    file.check_gaps(&bounds);
    for damage in &file.implausible_gaps {
        warnings.push(format!("{}: {damage}", path.display()));
    }
    Ok(Run {
        path: path.to_path_buf(),
        setpoints: decoded_grown(&file, channel::SETPOINT, path, SENDER_FIELDS)?,
        requests: decoded_grown(&file, channel::REQUEST, path, SENDER_FIELDS)?,
        statuses: decoded(&file, channel::STATUS, path)?,
        actions: {
            let mut a: Vec<ActionSample> = decoded(&file, channel::ACTION, path)?;
            a.sort_by_key(|a| a.stamp_ns);
            a
        },
        sensors,
        commands,
        verdicts,
        config,
        file,
        warnings,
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
    /// Its sensor samples.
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
