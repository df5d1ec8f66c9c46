//! `cranectl replay RUN`: the recorded sensor samples through a controller, in-process,
//! its forces compared with the recorded ones, bit for bit.

use crate::RunsError;
use crate::load::{Run, lifetimes};
use crane_control::Setpoint;
use crane_ipc::SensorSample;
use serde::Serialize;
use std::path::{Path, PathBuf};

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
/// to compare is an error ([`NothingToReplay`]); a replay that differs from the record is
/// not: [`Replayed::divergence`] says where.
pub fn replay(r: &Run, overrides: Option<&Path>) -> Result<Replayed, RunsError> {
    let mut warnings = Vec::new();
    let config = match overrides {
        None => r.config.clone(),
        Some(p) => {
            let text = std::fs::read_to_string(p).map_err(|source| RunsError::Read {
                path: p.to_path_buf(),
                source,
            })?;
            let layer: toml::Table = text.parse().map_err(|source| RunsError::Layer {
                path: p.to_path_buf(),
                source,
            })?;
            r.config.with_overrides(layer, &p.display().to_string())?
        }
    };
    let lives = lifetimes(r);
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
            let measured = s.estimate();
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
        return Err(e.into());
    }
    for &(n, k, before) in &cuts {
        warnings.push(format!(
            "{}: the record has no sensor sample of tick {k}{}, which the controller \
             answered (a gap): compared the {before} commands before it",
            r.path.display(),
            in_lifetime(lives.len(), n)
        ));
    }
    let outcome = ReplayOutcome {
        compared,
        differing,
        first_divergence: first,
        stopped_at_gap: cuts.first().map(|c| c.1),
        lifetimes: lives.len(),
    };
    Ok(Replayed {
        outcome,
        controller: config.control.kind.name(),
        warnings,
    })
}

/// What a replay found.
#[derive(Debug)]
pub struct Replayed {
    /// The comparison, as `replay --json` prints it.
    pub outcome: ReplayOutcome,
    /// The controller replayed.
    pub controller: &'static str,
    /// Gaps that cut the comparison short.
    pub warnings: Vec<String>,
}

impl Replayed {
    /// Where the replay first differs from the record, in words (none: identical).
    pub fn divergence(&self) -> Option<String> {
        let o = &self.outcome;
        let d = o.first_divergence?;
        Some(format!(
            "replay diverges from the record: first at tick {}{}: recorded {} N, replayed {} N \
             (difference {:e} N); {} of {} commands differ",
            d.tick,
            in_lifetime(o.lifetimes, d.lifetime),
            d.recorded_n,
            d.replayed_n,
            d.replayed_n - d.recorded_n,
            o.differing,
            o.compared
        ))
    }

    /// The outcome as JSON.
    pub fn json(&self) -> Result<String, RunsError> {
        Ok(serde_json::to_string_pretty(&self.outcome)?)
    }
}

impl std::fmt::Display for Replayed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let o = &self.outcome;
        write!(
            f,
            "replayed {} commands with {}: identical to the record, bit for bit{}",
            o.compared,
            self.controller,
            if o.lifetimes > 1 {
                format!(
                    " ({} lifetimes of the I/O process, each from a fresh controller)",
                    o.lifetimes
                )
            } else {
                String::new()
            }
        )
    }
}

/// " in lifetime n of the I/O process" where the file has several.
fn in_lifetime(lifetimes: usize, n: usize) -> String {
    if lifetimes > 1 {
        format!(" in lifetime {n} of the I/O process")
    } else {
        String::new()
    }
}

/// The first command that differs.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Divergence {
    /// The lifetime of the I/O process it is in (1, 2, ...).
    pub lifetime: usize,
    /// Its tick.
    pub tick: u64,
    /// The recorded force.
    pub recorded_n: f64,
    /// The replayed force.
    pub replayed_n: f64,
}

/// The comparison of a replay with its record.
#[derive(Debug, Serialize)]
pub struct ReplayOutcome {
    /// Commands compared.
    pub compared: u64,
    /// Of them, those that differ in any bit.
    pub differing: u64,
    /// The first that differs.
    pub first_divergence: Option<Divergence>,
    /// The tick of the first gap that cut the comparison short.
    pub stopped_at_gap: Option<u64>,
    /// Lifetimes of the I/O process in the file, each replayed from a fresh controller.
    pub lifetimes: usize,
}
