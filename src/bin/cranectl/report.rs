//! Printing metrics: the table for people, JSON for scripts.

use crane_config::Config;
use crane_metrics::Metrics;
use serde::Serialize;

/// One scored move.
#[derive(Debug, Serialize)]
pub struct RunSummary {
    pub controller: &'static str,
    pub friction_feedforward: bool,
    pub target_m: f64,
    #[serde(flatten)]
    pub metrics: Metrics,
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
    let rows = [
        (
            format!("transport time (|x - x_d| <= {tol_mm} mm after)"),
            opt(m.transport_time_s, 1.0, 2, "s"),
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
        "controller {} (friction feed-forward {}), target {:.3} m, {:.1} s simulated\n",
        s.controller,
        if s.friction_feedforward { "on" } else { "off" },
        s.target_m,
        m.duration_s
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
