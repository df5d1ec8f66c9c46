//! `cranectl replay RUN`: the recorded sensor samples through a controller, in-process,
//! its forces compared with the recorded ones: bit for bit through the recorded
//! configuration, or, with a layer over it (`--config`), as a what-if ([`WhatIf`]): the
//! force difference, the force figures of both, and a closed-loop simulation of both on
//! the run's plant and targets for the metrics that need the plant's response.

use crate::RunsError;
use crate::load::{Run, lifetimes};
use crate::simulate::simulate_moves;
use crane_config::Config;
use crane_control::Setpoint;
use crane_ipc::{SensorSample, command_flags, sensor_flags};
use crane_metrics::Metrics;
use crane_plant::State;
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
/// not: [`Replayed::divergence`] says where. With `overrides` (a configuration layer
/// over the recorded one) or `settings` (`--set KEY=VALUE`, after it) the replay is a
/// what-if, [`Replayed::what_if`].
pub fn replay(
    r: &Run,
    overrides: Option<&Path>,
    settings: &[String],
) -> Result<Replayed, RunsError> {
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
    }
    .with_settings(settings)?;
    // What was laid over the record, as the what-if names it.
    let laid_over: Vec<String> = overrides
        .map(|p| p.display().to_string())
        .into_iter()
        .chain(settings.iter().map(|a| format!("--set {a}")))
        .collect();
    let lives = lifetimes(r);
    let start_ns = r.file.header.start_monotonic_ns;
    let mut forces = ForcePair::default();
    let mut compared = 0u64;
    let mut first: Option<Divergence> = None;
    let mut differing = 0u64;
    let mut cuts: Vec<(usize, u64, u64)> = Vec::new();
    let period_ns = (config.control.period_s * 1e9).round() as u64;
    for life in lives.iter().filter(|l| !l.commands.is_empty()) {
        let mut law = config.control.build(&config.source_name)?;
        let mut recovery_law = config
            .control
            .build_recovery(&config.source_name, config.supervisor.recovery.max_force_n)?;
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
            // As the controller did (crane_node::controller): the configured law sees
            // the applied force always; the law the command names answers, started
            // afresh where the command says it was.
            let measured = s.estimate();
            law.observe_applied(s.applied_force_n);
            let setpoint = Setpoint {
                target_m: c.target_m,
            };
            let fresh = c.flags & command_flags::LAW_RESET != 0;
            let out = if c.flags & command_flags::RECOVERING != 0 {
                if fresh {
                    recovery_law.reset();
                }
                recovery_law.step(&measured, &setpoint)
            } else {
                if fresh {
                    law.reset();
                }
                law.step(&measured, &setpoint)
            };
            in_life += 1;
            let at = Divergence {
                lifetime: life.number,
                tick: c.seq,
                t_s: t_s(s.stamp_ns, start_ns),
                recorded_n: c.force_n,
                replayed_n: out.force_n,
            };
            forces.push(&at, c.flags & command_flags::SATURATED != 0, out.saturated);
            if out.force_n.to_bits() != c.force_n.to_bits() {
                differing += 1;
                if first.is_none() {
                    first = Some(at);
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
    let what_if = if laid_over.is_empty() {
        None
    } else {
        Some(what_if(
            r,
            &config,
            &laid_over.join(" "),
            &forces,
            &outcome,
            period_ns,
        )?)
    };
    Ok(Replayed {
        outcome,
        controller: config.control.kind.name(),
        what_if,
        warnings,
    })
}

/// Seconds from the run's start to a monotonic stamp.
fn t_s(stamp_ns: u64, start_ns: u64) -> f64 {
    (i128::from(stamp_ns) - i128::from(start_ns)) as f64 / 1e9
}

/// The forces of the record and of the replay, tick by tick, as they are compared.
#[derive(Default)]
struct ForcePair {
    recorded: ForceSums,
    replayed: ForceSums,
    diff_sum_sq: f64,
    max_diff: Option<Divergence>,
}

impl ForcePair {
    fn push(&mut self, at: &Divergence, recorded_saturated: bool, replayed_saturated: bool) {
        self.recorded.push(at.recorded_n, recorded_saturated);
        self.replayed.push(at.replayed_n, replayed_saturated);
        let d = at.replayed_n - at.recorded_n;
        self.diff_sum_sq += d * d;
        if self
            .max_diff
            .is_none_or(|m| d.abs() > (m.replayed_n - m.recorded_n).abs())
        {
            self.max_diff = Some(*at);
        }
    }
}

/// Running sums of one set of forces.
#[derive(Default)]
struct ForceSums {
    ticks: u64,
    peak_n: f64,
    sum_sq: f64,
    saturated: u64,
}

impl ForceSums {
    fn push(&mut self, force_n: f64, saturated: bool) {
        self.ticks += 1;
        self.peak_n = self.peak_n.max(force_n.abs());
        self.sum_sq += force_n * force_n;
        self.saturated += u64::from(saturated);
    }

    fn figures(&self, period_s: f64) -> ForceFigures {
        ForceFigures {
            peak_force_n: self.peak_n,
            rms_force_n: rms(self.sum_sq, self.ticks),
            control_effort_n2_s: self.sum_sq * period_s,
            saturated_ticks: self.saturated,
        }
    }
}

fn rms(sum_sq: f64, n: u64) -> f64 {
    if n == 0 {
        0.0
    } else {
        (sum_sq / n as f64).sqrt()
    }
}

/// The what-if of `replay --config`: the comparison already made, the force figures,
/// and both configurations simulated in closed loop on the run's plant and targets.
fn what_if(
    r: &Run,
    config: &Config,
    layer: &str,
    forces: &ForcePair,
    outcome: &ReplayOutcome,
    period_ns: u64,
) -> Result<WhatIf, RunsError> {
    let period_s = period_ns as f64 / 1e9;
    let difference = ForceDifference {
        compared: outcome.compared,
        differing: outcome.differing,
        rms_n: rms(forces.diff_sum_sq, outcome.compared),
        max_abs_n: forces
            .max_diff
            .map_or(0.0, |m| (m.replayed_n - m.recorded_n).abs()),
        max_at: forces.max_diff,
        first_differing: outcome.first_divergence,
    };
    Ok(WhatIf {
        layer: layer.to_string(),
        recorded_controller: r.config.control.kind.name(),
        what_if_controller: config.control.kind.name(),
        difference,
        recorded_forces: forces.recorded.figures(period_s),
        what_if_forces: forces.replayed.figures(period_s),
        simulated: simulated(r, config)?,
    })
}

/// Both configurations in closed loop on the simulated plant of the run's own
/// configuration, from the state of its first lifetime's first sensor sample (the
/// true one where the record has it), to the targets its commands worked to (not the
/// positions they held), for as many ticks as that lifetime had (none if no lifetime has commands).
fn simulated(r: &Run, config: &Config) -> Result<Option<SimulatedPair>, RunsError> {
    let lives = lifetimes(r);
    let Some(life) = lives.iter().find(|l| !l.commands.is_empty()) else {
        return Ok(None);
    };
    let Some(first) = life.sensors.first() else {
        return Ok(None);
    };
    let initial = if first.flags & sensor_flags::TRUTH_VALID != 0 {
        State {
            x_m: first.truth[0],
            v_m_per_s: first.truth[1],
            theta_rad: first.truth[2],
            omega_rad_per_s: first.truth[3],
        }
    } else {
        State {
            x_m: first.x_m,
            v_m_per_s: first.v_m_per_s,
            theta_rad: first.theta_rad,
            omega_rad_per_s: first.omega_rad_per_s,
        }
    };
    let base = first.seq;
    let mut targets: Vec<(u64, f64)> = Vec::new();
    // The operator's targets only: a held position (start-up, a trip, a recovery) is
    // where the recorded crane happened to stand.
    for c in life
        .commands
        .iter()
        .filter(|c| c.flags & command_flags::HOLDING == 0)
    {
        if targets
            .last()
            .is_none_or(|t| t.1.to_bits() != c.target_m.to_bits())
        {
            targets.push((c.seq.saturating_sub(base), c.target_m));
        }
    }
    let ticks = life
        .sensors
        .last()
        .map_or(0, |s| s.seq.saturating_sub(base) + 1);
    let recorded = simulate_moves(&r.config, initial, &targets, ticks, |_| {})?;
    let what_if = simulate_moves(config, initial, &targets, ticks, |_| {})?;
    Ok(Some(SimulatedPair {
        lifetime: life.number,
        ticks,
        initial_x_m: initial.x_m,
        targets_m: targets.iter().map(|t| t.1).collect(),
        recorded,
        what_if,
    }))
}

/// What a replay found.
#[derive(Debug)]
pub struct Replayed {
    /// The comparison, as `replay --json` prints it.
    pub outcome: ReplayOutcome,
    /// The controller replayed.
    pub controller: &'static str,
    /// With a configuration layer: the what-if (also in [`Replayed::json`]).
    pub what_if: Option<WhatIf>,
    /// Gaps that cut the comparison short.
    pub warnings: Vec<String>,
}

impl Replayed {
    /// Where the bit-for-bit replay first differs from the record, in words (none:
    /// identical, or a what-if, which is expected to differ).
    pub fn divergence(&self) -> Option<String> {
        if self.what_if.is_some() {
            return None;
        }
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

    /// The outcome as JSON (with `what_if` for a what-if).
    pub fn json(&self) -> Result<String, RunsError> {
        #[derive(Serialize)]
        struct Json<'a> {
            #[serde(flatten)]
            outcome: &'a ReplayOutcome,
            #[serde(skip_serializing_if = "Option::is_none")]
            what_if: Option<&'a WhatIf>,
        }
        Ok(serde_json::to_string_pretty(&Json {
            outcome: &self.outcome,
            what_if: self.what_if.as_ref(),
        })?)
    }
}

impl std::fmt::Display for Replayed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let o = &self.outcome;
        if let Some(w) = &self.what_if {
            return write!(f, "{w}");
        }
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

/// A tick of the comparison: the first command that differs, or the largest
/// difference.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Divergence {
    /// The lifetime of the I/O process it is in (1, 2, ...).
    pub lifetime: usize,
    /// Its tick.
    pub tick: u64,
    /// Its time from the start of the run (its sensor sample's stamp), s.
    pub t_s: f64,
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

/// `replay --config`: what the other controller or gains would have done.
#[derive(Debug, Serialize)]
pub struct WhatIf {
    /// What was laid over the recorded configuration: the layer file, then the
    /// `--set` arguments.
    pub layer: String,
    /// The controller of the record.
    pub recorded_controller: &'static str,
    /// The controller of the what-if.
    pub what_if_controller: &'static str,
    /// Its forces against the recorded ones, open loop (on the recorded samples).
    pub difference: ForceDifference,
    /// The recorded forces' figures, over the ticks compared.
    pub recorded_forces: ForceFigures,
    /// The what-if forces' figures, over the same ticks.
    pub what_if_forces: ForceFigures,
    /// Both configurations simulated in closed loop (none: no lifetime has commands).
    pub simulated: Option<SimulatedPair>,
}

/// The what-if forces against the recorded ones on the same samples.
#[derive(Debug, Serialize)]
pub struct ForceDifference {
    /// Ticks compared.
    pub compared: u64,
    /// Of them, those whose forces differ in any bit.
    pub differing: u64,
    /// RMS of what-if minus recorded force over the ticks compared, N.
    pub rms_n: f64,
    /// Largest absolute difference, N.
    pub max_abs_n: f64,
    /// Where it is.
    pub max_at: Option<Divergence>,
    /// The first tick that differs.
    pub first_differing: Option<Divergence>,
}

/// Figures of a set of forces that need no plant: those of docs/metrics.md computed
/// from the force alone.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct ForceFigures {
    /// Largest `|u|`, N.
    pub peak_force_n: f64,
    /// RMS of `u`, N.
    pub rms_force_n: f64,
    /// `sum of u^2 T`, N^2 s.
    pub control_effort_n2_s: f64,
    /// Ticks on which the law asked for more than the force limit.
    pub saturated_ticks: u64,
}

/// The recorded and the what-if configuration in closed loop on the simulated plant of
/// the run's configuration (the in-process simulator of `cranectl sim`): simulated,
/// not measured.
#[derive(Debug, Serialize)]
pub struct SimulatedPair {
    /// The lifetime of the I/O process whose start, length and targets it follows.
    pub lifetime: usize,
    /// Ticks simulated.
    pub ticks: u64,
    /// The trolley position it starts from, m.
    pub initial_x_m: f64,
    /// The targets, in order, each from the tick the recorded commands took it up
    /// (scored against the last).
    pub targets_m: Vec<f64>,
    /// The recorded configuration's metrics.
    pub recorded: Metrics,
    /// The what-if configuration's metrics.
    pub what_if: Metrics,
}

impl std::fmt::Display for WhatIf {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let d = &self.difference;
        writeln!(
            f,
            "what-if: the recorded sensor samples through {} with {} laid over the \
             recorded {} (open loop)",
            self.what_if_controller, self.layer, self.recorded_controller
        )?;
        write!(
            f,
            "force difference (what-if - recorded): RMS {:.4} N, max {:.4} N",
            d.rms_n, d.max_abs_n
        )?;
        if let Some(m) = d.max_at {
            write!(f, " at tick {} (t = {:.3} s)", m.tick, m.t_s)?;
        }
        match d.first_differing {
            Some(x) => writeln!(
                f,
                "; first differs at tick {} (t = {:.3} s); {} of {} commands differ",
                x.tick, x.t_s, d.differing, d.compared
            )?,
            None => writeln!(f, "; none of the {} commands differs", d.compared)?,
        }
        writeln!(
            f,
            "{:<34}{:>14}{:>14}",
            "from the recorded samples", "recorded", "what-if"
        )?;
        let (a, b) = (&self.recorded_forces, &self.what_if_forces);
        let rows = [
            (
                "peak force",
                format!("{:.3} N", a.peak_force_n),
                format!("{:.3} N", b.peak_force_n),
            ),
            (
                "RMS force",
                format!("{:.3} N", a.rms_force_n),
                format!("{:.3} N", b.rms_force_n),
            ),
            (
                "control effort",
                format!("{:.3} N2s", a.control_effort_n2_s),
                format!("{:.3} N2s", b.control_effort_n2_s),
            ),
            (
                "saturated ticks",
                a.saturated_ticks.to_string(),
                b.saturated_ticks.to_string(),
            ),
        ];
        for (name, x, y) in rows {
            writeln!(f, "  {name:<32}{x:>14}{y:>14}")?;
        }
        let Some(sim) = &self.simulated else {
            return writeln!(f, "simulated: nothing (no lifetime has commands)");
        };
        let targets: Vec<String> = sim.targets_m.iter().map(|t| format!("{t:.3}")).collect();
        writeln!(
            f,
            "simulated in closed loop on the run's plant ({} ticks from x = {:.3} m, targets {} m, \
             scored to the last):",
            sim.ticks,
            sim.initial_x_m,
            targets.join(", ")
        )?;
        writeln!(f, "{:<34}{:>14}{:>14}", "simulated", "recorded", "what-if")?;
        for (name, x, y) in metric_rows(&sim.recorded, &sim.what_if) {
            writeln!(f, "  {name:<32}{x:>14}{y:>14}")?;
        }
        Ok(())
    }
}

/// The metrics of two simulated runs, row by row.
fn metric_rows(a: &Metrics, b: &Metrics) -> Vec<(&'static str, String, String)> {
    let opt = |v: Option<f64>, scale: f64, unit: &str| {
        v.map_or_else(
            || "not reached".to_string(),
            |v| format!("{:.3} {unit}", v * scale),
        )
    };
    let deg = 180.0 / std::f64::consts::PI;
    let both = |g: &dyn Fn(&Metrics) -> String| (g(a), g(b));
    let rows: [(&'static str, (String, String)); 8] = [
        (
            "transport time",
            both(&|m| opt(m.transport_time_s, 1.0, "s")),
        ),
        ("settled time", both(&|m| opt(m.settled_time_s, 1.0, "s"))),
        (
            "max swing",
            both(&|m| format!("{:.3} deg", m.max_swing_rad * deg)),
        ),
        (
            "residual swing",
            both(&|m| opt(m.residual_swing_rad, deg, "deg")),
        ),
        (
            "final position error",
            both(&|m| format!("{:.2} mm", m.final_position_error_m * 1e3)),
        ),
        ("peak force", both(&|m| format!("{:.3} N", m.peak_force_n))),
        (
            "control effort",
            both(&|m| format!("{:.3} N2s", m.control_effort_n2_s)),
        ),
        (
            "non-finite samples",
            both(&|m| m.non_finite_samples.to_string()),
        ),
    ];
    rows.into_iter().map(|(n, (x, y))| (n, x, y)).collect()
}
