//! A scored move: its metrics with the time-optimal reference, as a table for people and
//! JSON for scripts.

use crate::optimal::{self as limit, LimitPlant};
use crate::score::ScoredMove;
use crane_config::Config;
use crane_metrics::{Metrics, MetricsSpec};
use serde::Serialize;

/// What a move was scored on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scored {
    /// The simulator's true state.
    TrueState,
    /// The sensors' readings (the board: there is no truth). The settled swing threshold
    /// is then at least one angle-encoder count, the smallest swing the reading shows.
    MeasuredState,
}

impl Scored {
    fn name(self) -> &'static str {
        match self {
            Scored::TrueState => "true state",
            Scored::MeasuredState => "measured state",
        }
    }

    /// The thresholds a move scored on this is judged by.
    pub fn spec(self, config: &Config) -> MetricsSpec {
        let spec = config.metrics.spec;
        match self {
            Scored::TrueState => spec,
            Scored::MeasuredState => MetricsSpec {
                settle_swing_rad: spec
                    .settle_swing_rad
                    .max(1.0 / config.sensors.angle_counts_per_rad),
                ..spec
            },
        }
    }

    fn plant(self) -> LimitPlant {
        match self {
            Scored::TrueState => LimitPlant::Simulated,
            Scored::MeasuredState => LimitPlant::Model,
        }
    }
}

/// One scored move.
#[derive(Debug, Clone, Serialize)]
pub struct RunSummary {
    /// The controller's configuration name.
    pub controller: &'static str,
    /// Whether friction feed-forward was on.
    pub friction_feedforward: bool,
    /// The set-point scored against.
    pub target_m: f64,
    /// "true state" or "measured state".
    pub scored_on: &'static str,
    /// The settled time's swing threshold used.
    pub settle_swing_rad: f64,
    /// The move's metrics.
    #[serde(flatten)]
    pub metrics: Metrics,
    /// The minimum time of this move with the largest swing it used (`cranectl limit`).
    pub time_optimal_s: Option<f64>,
    /// `settled_time_s / time_optimal_s`.
    pub time_optimal_ratio: Option<f64>,
}

impl RunSummary {
    /// The summary of a move from `start_m` to `target_m` with `config`'s controller,
    /// its time-optimal figure computed on the plant `scored` implies.
    pub fn new(
        config: &Config,
        start_m: f64,
        target_m: f64,
        metrics: Metrics,
        scored: Scored,
    ) -> Self {
        let (time_optimal_s, time_optimal_ratio) = limit::score(
            config,
            scored.plant(),
            target_m - start_m,
            metrics.max_swing_rad,
            metrics.settled_time_s,
        );
        RunSummary {
            controller: config.control.kind.name(),
            friction_feedforward: config.control.friction_feedforward,
            target_m,
            scored_on: scored.name(),
            settle_swing_rad: scored.spec(config).settle_swing_rad,
            metrics,
            time_optimal_s,
            time_optimal_ratio,
        }
    }
}

/// One move of a run, scored against its own target.
#[derive(Debug, Clone, Serialize)]
pub struct MoveSummary {
    /// 1, 2, ... in the run.
    #[serde(rename = "move")]
    pub number: usize,
    /// The sensor tick it began at.
    pub start_tick: u64,
    /// Its start, s after the first move began.
    pub start_s: f64,
    /// Where it found the trolley, m.
    pub start_m: f64,
    /// Its scoring; time from its own start.
    #[serde(flatten)]
    pub summary: RunSummary,
}

/// The run's totals over its moves.
#[derive(Debug, Clone, Serialize)]
pub struct Totals {
    /// Moves scored.
    pub moves: usize,
    /// Every target, in order, m.
    pub targets_m: Vec<f64>,
    /// Moves that settled before the next began (or the run ended).
    pub settled_moves: usize,
    /// Time scored, s (from the first move's start).
    pub duration_s: f64,
    /// The largest swing of any move, rad.
    pub max_swing_rad: f64,
    /// The largest |u| of any move, N.
    pub peak_force_n: f64,
    /// The integral of u^2 dt over the run, N^2 s.
    pub control_effort_n2_s: f64,
    /// Against the last move's target, at the end of the run, m.
    pub final_position_error_m: f64,
}

/// A run's scoring: each move against its own target, and the totals. In JSON the
/// last move's figures are also at the top level (as a run of one move always had
/// them).
#[derive(Debug, Clone, Serialize)]
pub struct Scoring {
    /// The last move (the target the run ended at).
    #[serde(flatten)]
    pub last: RunSummary,
    /// Every move, in order.
    pub moves: Vec<MoveSummary>,
    /// Over all moves.
    pub totals: Totals,
}

impl Scoring {
    /// The scoring of `moves` (none scored: one empty move from `start_m` to
    /// `config`'s target, as a run that never moved is scored).
    pub fn new(config: &Config, moves: Vec<ScoredMove>, start_m: f64, scored: Scored) -> Self {
        let moves: Vec<MoveSummary> = if moves.is_empty() {
            let empty = crane_metrics::MetricsAccumulator::new(
                scored.spec(config),
                config.control.target_m,
                config.control.period_s,
            )
            .finish();
            vec![MoveSummary {
                number: 1,
                start_tick: 0,
                start_s: 0.0,
                start_m,
                summary: RunSummary::new(config, start_m, config.control.target_m, empty, scored),
            }]
        } else {
            moves
                .into_iter()
                .map(|m| {
                    let mut c = config.clone();
                    c.control.target_m = m.target_m;
                    MoveSummary {
                        number: m.number,
                        start_tick: m.start_tick,
                        start_s: m.start_s,
                        start_m: m.start_m,
                        summary: RunSummary::new(&c, m.start_m, m.target_m, m.metrics, scored),
                    }
                })
                .collect()
        };
        let metrics = || moves.iter().map(|m| &m.summary.metrics);
        let last = moves[moves.len() - 1].summary.clone();
        let totals = Totals {
            moves: moves.len(),
            targets_m: moves.iter().map(|m| m.summary.target_m).collect(),
            settled_moves: metrics().filter(|m| m.settled_time_s.is_some()).count(),
            duration_s: moves.last().map_or(0.0, |m| m.start_s) + last.metrics.duration_s,
            max_swing_rad: metrics().map(|m| m.max_swing_rad).fold(0.0, f64::max),
            peak_force_n: metrics().map(|m| m.peak_force_n).fold(0.0, f64::max),
            control_effort_n2_s: metrics().map(|m| m.control_effort_n2_s).sum(),
            final_position_error_m: last.metrics.final_position_error_m,
        };
        Scoring {
            last,
            moves,
            totals,
        }
    }
}

/// The scoring as text: with one move, its metrics table; with several, a line per
/// move against its own target and the totals, then the last move's table.
pub fn scoring_table(s: &Scoring, config: &Config) -> String {
    if s.moves.len() == 1 {
        return table(&s.last, config);
    }
    let deg = 180.0 / std::f64::consts::PI;
    let targets: Vec<String> = s
        .totals
        .targets_m
        .iter()
        .map(|t| format!("{t:.3}"))
        .collect();
    let mut out = format!(
        "{} moves, targets {} m; each scored against its own target, from its start to the \
         next one's
\n",
        s.moves.len(),
        targets.join(", ")
    );
    let rows: Vec<[String; 9]> = s
        .moves
        .iter()
        .map(|m| {
            let x = &m.summary.metrics;
            [
                m.number.to_string(),
                format!("{:.2}", m.start_s),
                format!("{:.3} -> {:.3}", m.start_m, m.summary.target_m),
                opt(x.transport_time_s, 1.0, 2, "s"),
                opt(x.settled_time_s, 1.0, 3, "s"),
                m.summary
                    .time_optimal_ratio
                    .map_or_else(|| "-".into(), |r| format!("{r:.3}")),
                format!("{:.2} deg", x.max_swing_rad * deg),
                opt(x.residual_swing_rad, deg, 2, "deg"),
                format!("{:.1} mm", x.final_position_error_m * 1e3),
            ]
        })
        .collect();
    let head = [
        "move",
        "start s",
        "from -> to m",
        "transport",
        "settled",
        "x T_opt",
        "max swing",
        "residual",
        "final error",
    ];
    let widths: Vec<usize> = (0..head.len())
        .map(|i| {
            rows.iter()
                .map(|r| r[i].len())
                .chain([head[i].len()])
                .max()
                .unwrap_or(0)
        })
        .collect();
    let line = |cells: &[&str]| {
        let mut l = String::from(" ");
        for (c, w) in cells.iter().zip(&widths) {
            l.push_str(&format!(" {c:>w$}"));
        }
        l.push('\n');
        l
    };
    out.push_str(&line(&head));
    for r in &rows {
        out.push_str(&line(&r.iter().map(String::as_str).collect::<Vec<_>>()));
    }
    let t = &s.totals;
    out.push_str(&format!(
        "  totals: {} of {} moves settled; {:.2} s scored; max swing {:.2} deg; peak |u| \
         {:.2} N; control effort {:.2} N^2 s; final error {:.1} mm against {:.3} m\n\n",
        t.settled_moves,
        t.moves,
        t.duration_s,
        t.max_swing_rad * deg,
        t.peak_force_n,
        t.control_effort_n2_s,
        t.final_position_error_m * 1e3,
        s.last.target_m
    ));
    out.push_str(&format!("the last move, move {}:\n", s.moves.len()));
    out.push_str(&table(&s.last, config));
    out
}

/// The summary as one JSON object; field names are stable, SI units in the names.
pub fn json(s: &RunSummary) -> String {
    serde_json::to_string_pretty(s).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"))
}

fn opt(v: Option<f64>, scale: f64, digits: usize, unit: &str) -> String {
    match v {
        Some(v) => format!("{:.digits$} {unit}", v * scale),
        None => "not reached".to_string(),
    }
}

/// The metrics table.
pub fn table(s: &RunSummary, config: &Config) -> String {
    let m = &s.metrics;
    let deg = 180.0 / std::f64::consts::PI;
    let tol_mm = config.metrics.spec.position_tolerance_m * 1e3;
    let settle_deg = s.settle_swing_rad * deg;
    let rows = [
        (
            format!("transport time (|x - x_d| <= {tol_mm} mm after)"),
            opt(m.transport_time_s, 1.0, 2, "s"),
        ),
        (
            format!("settled time (and |theta| <= {settle_deg:.3} deg after)"),
            opt(m.settled_time_s, 1.0, 3, "s"),
        ),
        (
            "time-optimal move at that max swing".into(),
            match (m.settled_time_s, s.time_optimal_s, s.time_optimal_ratio) {
                (_, Some(t), Some(r)) => format!("{t:.3} s (settled = {r:.3} x)"),
                (_, Some(t), None) => format!("{t:.3} s"),
                _ => "-".into(),
            },
        ),
        (
            "max swing".into(),
            format!("{:.2} deg", m.max_swing_rad * deg),
        ),
        (
            "residual swing (after transport)".into(),
            opt(m.residual_swing_rad, deg, 2, "deg"),
        ),
        (
            "swing in the last second".into(),
            format!("{:.3} deg", m.swing_last_second_rad * deg),
        ),
        (
            "final position error".into(),
            format!("{:.1} mm", m.final_position_error_m * 1e3),
        ),
        ("peak |u|".into(), format!("{:.2} N", m.peak_force_n)),
        (
            "control effort (integral of u^2 dt)".into(),
            format!("{:.2} N^2 s", m.control_effort_n2_s),
        ),
    ];
    let mut out = format!(
        "controller {} (friction feed-forward {}), target {:.3} m, {:.1} s scored on the {}\n",
        s.controller,
        if s.friction_feedforward { "on" } else { "off" },
        s.target_m,
        m.duration_s,
        s.scored_on
    );
    out.push_str(&format!(
        "plant: M = {} kg, m_p = {} kg, l = {} m, f1 = {} N; config {}\n\n",
        config.plant.params.trolley_mass_kg,
        config.plant.params.payload_mass_kg,
        config.plant.params.rope_length_m,
        config.plant.friction.coulomb_n,
        config.source_name
    ));
    let width = rows.iter().map(|(k, _)| k.len()).max().unwrap_or(0);
    out.push_str(&format!("  {:width$}  value\n", "metric"));
    for (k, v) in rows {
        out.push_str(&format!("  {k:width$}  {v}\n"));
    }
    if m.non_finite_samples > 0 {
        out.push_str(&format!(
            "  warning: {} non-finite samples\n",
            m.non_finite_samples
        ));
    }
    out
}
