//! The tables of an experiment: plain text (the [`std::fmt::Display`] of
//! [`ExperimentRuns`]) and Markdown (the results page), with the heading and the notes
//! under them.

use crate::ExperimentRuns;
use crate::experiment::Run;
use crate::paper::Experiment;
use crane_metrics::NOT_REACHED;
use crane_plant::Disturbance;
use std::fmt::Write as _;

/// One column: the group it belongs to (a metric) and its own heading under it.
struct Column {
    group: &'static str,
    sub: &'static str,
    /// Left-aligned (names) instead of right-aligned (numbers).
    left: bool,
}

const fn col(group: &'static str, sub: &'static str, left: bool) -> Column {
    Column { group, sub, left }
}

/// The columns of an experiment's table, in order.
fn columns(experiment: Experiment) -> Vec<Column> {
    let metrics = [
        "transport (s)",
        "max swing (deg)",
        "residual (deg)",
        "final error (mm)",
    ];
    let mut cols = vec![col("run", "", true), col("paper's law", "", true)];
    for m in metrics {
        match experiment {
            Experiment::One => {
                cols.push(col(m, "sim", false));
                cols.push(col(m, "paper", false));
            }
            Experiment::Two => cols.push(col(m, "", false)),
        }
    }
    let sim = if experiment == Experiment::One {
        "sim"
    } else {
        ""
    };
    cols.push(col("settled (s)", sim, false));
    // A kicked run's settled time is the recovery's, not the move's: no ratio.
    if experiment == Experiment::One {
        cols.push(col("T_opt (s)", sim, false));
        cols.push(col("T_s / T_opt", sim, false));
    }
    cols.push(col("peak |u| (N)", sim, false));
    cols
}

/// A metric with `digits` decimals, or [`NOT_REACHED`].
fn or_not_reached(v: Option<f64>, digits: usize) -> String {
    v.map_or_else(|| NOT_REACHED.to_string(), |v| format!("{v:.digits$}"))
}

/// One run's row, in the order of [`columns`].
fn cells(run: &Run, experiment: Experiment) -> Vec<String> {
    let m = &run.summary.metrics;
    let law = run.law;
    let deg = |r: f64| format!("{:.2}", r.to_degrees());
    let sim = [
        or_not_reached(m.transport_time_s, 2),
        deg(m.max_swing_rad),
        m.residual_swing_rad
            .map_or_else(|| NOT_REACHED.to_string(), deg),
        format!("{:.1}", m.final_position_error_m * 1e3),
    ];
    let paper = [
        format!("{:.2}", law.transport_time_s),
        format!("{:.2}", law.max_swing_deg),
        format!("{:.2}", law.residual_swing_deg),
        if law.final_error_is_bound {
            format!("<= {:.0}", law.final_error_mm)
        } else {
            format!("{:.0}", law.final_error_mm)
        },
    ];
    let mut out = vec![run.name.clone(), law.label.to_string()];
    for (s, p) in sim.into_iter().zip(paper) {
        out.push(s);
        if experiment == Experiment::One {
            out.push(p);
        }
    }
    let s = &run.summary;
    out.push(or_not_reached(m.settled_time_s, 3));
    if experiment == Experiment::One {
        out.push(or_not_reached(s.time_optimal_s, 3));
        out.push(or_not_reached(s.time_optimal_ratio, 3));
    }
    out.push(format!("{:.2}", m.peak_force_n));
    out
}

/// The experiment's name, and what was run in it.
pub(crate) fn heading(r: &ExperimentRuns) -> (String, String) {
    let c = &r.config;
    let from = c.plant.initial.x_m;
    let target = c.control.target_m;
    let duration = r
        .runs
        .first()
        .map_or(0.0, |run| run.summary.metrics.duration_s);
    let mv = format!("a move from {from:.3} m to {target:.3} m, {duration:.1} s simulated per run");
    match r.experiment {
        Experiment::One => (
            "Experiment 1 (paper Sec. V-A)".into(),
            format!("{mv}, beside the paper's hardware figures"),
        ),
        Experiment::Two => (
            "Experiment 2 (paper Sec. V-B)".into(),
            format!(
                "{mv}, disturbed: {}",
                describe_disturbance(&c.plant.disturbance)
            ),
        ),
    }
}

/// The lines under a table: what the columns mean and what was simulated.
pub(crate) fn footer(r: &ExperimentRuns) -> Vec<String> {
    let c = &r.config;
    let p = &c.plant.params;
    let f = &c.plant.friction;
    let s = &c.sensors;
    let sensors = if s.ideal {
        "ideal (true state)".to_string()
    } else {
        format!(
            "encoders of {:.0} counts/m and {:.0} counts/rev, filtered-difference velocities",
            s.position_counts_per_m,
            s.angle_counts_per_rad * std::f64::consts::TAU
        )
    };
    let mut lines = vec![
        format!(
            "transport time: |x - x_d| <= {:.1} mm from then on ({NOT_REACHED}: not inside \
             at the end, and then no residual swing, settled time or ratio); residual \
             swing: max |theta| after it; settled: besides, |theta| <= {} deg from \
             then on; T_opt: the minimum time of the move with the largest swing the run \
             used (`cranectl limit`, docs/control-law.md; Experiment 1 only: a kicked \
             run's swing and settled time are the recovery's); \"-ff\": friction \
             feed-forward on.",
            c.metrics.spec.position_tolerance_m * 1e3,
            c.metrics.spec.settle_swing_rad.to_degrees()
        ),
        format!(
            "simulated plant: M = {} kg, m_p = {} kg, l = {} m, g = {} m/s^2; rail friction \
             f1 = {} N (tanh, v = {} m/s), f2 = {} N s^2/m^2; sensors: {sensors}; \
             T = {} ms, |u| <= {} N; disturbance: {}; config {}.",
            p.trolley_mass_kg,
            p.payload_mass_kg,
            p.rope_length_m,
            p.gravity_m_per_s2,
            f.coulomb_n,
            f.coulomb_velocity_m_per_s,
            f.quadratic_n_s2_per_m2,
            c.control.period_s * 1e3,
            c.control.max_force_n,
            describe_disturbance(&c.plant.disturbance),
            c.source_name
        ),
    ];
    match r.experiment {
        Experiment::One => lines.push(
            "paper: hardware rig (same M, m_p, l), friction and servo dynamics not given; \
             final error \"within 3mm\" for all, 0.3 cm for the proposed law; \
             every kind other than lqr and smc is compared with the proposed law."
                .into(),
        ),
        Experiment::Two => lines.push(
            "paper: Experiment 2 gives plots only (Fig. 8-10), no figures for these metrics."
                .into(),
        ),
    }
    lines
}

/// A disturbance in words, for the headings and notes.
fn describe_disturbance(d: &Disturbance) -> String {
    match *d {
        Disturbance::None => "none".into(),
        Disturbance::TrolleyPulse {
            start_s,
            duration_s,
            force_n,
        } => format!("trolley pulse of {force_n} N for {duration_s} s at t = {start_s} s"),
        Disturbance::PayloadKick {
            time_s,
            delta_omega_rad_per_s,
        } => format!(
            "payload kick at t = {time_s} s changing the swing rate by {delta_omega_rad_per_s} rad/s"
        ),
        Disturbance::Sinusoid {
            start_s,
            amplitude_n,
            frequency_hz,
            phase_rad,
        } => format!(
            "sinusoidal force of {amplitude_n} N at {frequency_hz} Hz (phase {phase_rad} rad) \
             from t = {start_s} s"
        ),
    }
}

impl std::fmt::Display for ExperimentRuns {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&text_report(self))
    }
}

/// The plain-text table: metric names over their sim and paper columns.
fn text_report(r: &ExperimentRuns) -> String {
    let cols = columns(r.experiment);
    let rows: Vec<Vec<String>> = r.runs.iter().map(|run| cells(run, r.experiment)).collect();
    const GAP: usize = 2;
    let len = |s: &str| s.chars().count();
    let mut widths: Vec<usize> = cols
        .iter()
        .enumerate()
        .map(|(i, c)| {
            rows.iter()
                .map(|row| len(&row[i]))
                .chain([len(c.sub)])
                .max()
                .unwrap_or(0)
        })
        .collect();
    // Groups of adjacent columns under one heading; widen the last column of a group
    // whose heading is longer than its columns.
    let mut groups: Vec<(usize, usize)> = Vec::new(); // (first column, count)
    for (i, c) in cols.iter().enumerate() {
        match groups.last_mut() {
            Some((first, n)) if cols[*first].group == c.group => *n += 1,
            _ => groups.push((i, 1)),
        }
    }
    for &(first, n) in &groups {
        let span: usize = widths[first..first + n].iter().sum::<usize>() + GAP * (n - 1);
        let need = len(cols[first].group);
        for k in 0..need.saturating_sub(span) {
            widths[first + n - 1 - k % n] += 1;
        }
    }
    let pad = |s: &str, w: usize, left: bool| {
        let fill = " ".repeat(w.saturating_sub(len(s)));
        if left {
            format!("{s}{fill}")
        } else {
            format!("{fill}{s}")
        }
    };
    let gap = " ".repeat(GAP);
    let (name, what) = heading(r);
    let mut out = format!("{}\n", wrap(&format!("{name}: {what}"), 100));
    let line1: Vec<String> = groups
        .iter()
        .map(|&(first, n)| {
            let span = widths[first..first + n].iter().sum::<usize>() + GAP * (n - 1);
            pad(cols[first].group, span, true)
        })
        .collect();
    let line2: Vec<String> = cols
        .iter()
        .zip(&widths)
        .map(|(c, &w)| pad(c.sub, w, c.left))
        .collect();
    for line in [line1, line2] {
        let line = line.join(&gap);
        if !line.trim().is_empty() {
            let _ = writeln!(out, "  {}", line.trim_end());
        }
    }
    for row in &rows {
        let cells: Vec<String> = row
            .iter()
            .zip(cols.iter().zip(&widths))
            .map(|(s, (c, &w))| pad(s, w, c.left))
            .collect();
        let _ = writeln!(out, "  {}", cells.join(&gap).trim_end());
    }
    out.push('\n');
    for line in footer(r) {
        out.push_str(&wrap(&line, 100));
    }
    out
}

/// `text` with its first letter upper-case.
pub(crate) fn capitalised(text: &str) -> String {
    let mut chars = text.chars();
    chars
        .next()
        .map(|c| c.to_uppercase().chain(chars).collect())
        .unwrap_or_default()
}

/// `text` broken at spaces into lines of at most `width` characters (longer words
/// stay whole), continuation lines indented by two.
fn wrap(text: &str, width: usize) -> String {
    let mut out = String::new();
    let mut line = String::new();
    for word in text.split(' ') {
        if !line.trim().is_empty() && line.chars().count() + 1 + word.chars().count() > width {
            out.push_str(line.trim_end());
            out.push('\n');
            line = "  ".into();
        } else if !line.trim().is_empty() {
            line.push(' ');
        }
        line.push_str(word);
    }
    out.push_str(line.trim_end());
    out.push('\n');
    out
}

/// The same table in Markdown.
pub(crate) fn markdown_table(r: &ExperimentRuns) -> String {
    let cols = columns(r.experiment);
    let md = |s: &str| s.replace('|', "\\|");
    let head: Vec<String> = cols
        .iter()
        .map(|c| match c.sub {
            "paper" => "paper".to_string(),
            _ => md(c.group),
        })
        .collect();
    let align: Vec<&str> = cols
        .iter()
        .map(|c| if c.left { "---" } else { "---:" })
        .collect();
    let mut out = format!("| {} |\n|{}|\n", head.join(" | "), align.join("|"));
    for run in &r.runs {
        let row: Vec<String> = cells(run, r.experiment).iter().map(|s| md(s)).collect();
        let _ = writeln!(out, "| {} |", row.join(" | "));
    }
    out
}
