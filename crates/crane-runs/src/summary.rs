//! A scored move: its metrics with the time-optimal reference, as a table for people and
//! JSON for scripts.

use crate::optimal::{self as limit, LimitPlant};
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
#[derive(Debug, Serialize)]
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
