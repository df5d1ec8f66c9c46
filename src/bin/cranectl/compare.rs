//! `cranectl compare`: every control law on the same simulated crane, beside the
//! paper's hardware figures (Sec. V), with the paper's plots (Fig. 2-10) and the
//! Markdown tables of `docs/results.md`.
//!
//! Every run is one [`moves::simulate`] call on the configuration with the controller
//! and the friction feed-forward laid over it as layers (the same mechanism, checks and
//! code path as `cranectl sim`), so a run here and `cranectl sim` with the same
//! controller and feed-forward give identical metrics.

use crate::Failure;
use crate::cli::CompareArgs;
use crate::moves;
use crane_config::control_layer;
use crane_config::{Config, ControllerKind};
use crane_plant::Disturbance;
use crane_plot::{Corner, Figure, Panel, PlotError, Rgb, Series, exponential_bound};
use crane_runs::{RunSummary, Scored};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The paper's Experiment 2 disturbance, used when the configuration has none.
const EXPERIMENT2_TOML: &str = include_str!("../../../config/scenarios/experiment2-kick.toml");
/// How that layer is named in messages.
const EXPERIMENT2_SOURCE: &str = "config/scenarios/experiment2-kick.toml (built in)";

/// The markers of `--update-doc`: the text between them is replaced.
const DOC_BEGIN: &str = "<!-- compare:begin -->";
/// See [`DOC_BEGIN`].
const DOC_END: &str = "<!-- compare:end -->";

/// Longest trajectory kept per run for the plots; longer runs keep every n-th tick.
const MAX_TRACE_POINTS: u64 = 200_000;

/// The envelope `(start - floor) e^{-rate t} + floor` of eq. (15) for one signal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Envelope {
    /// Width at `t = 0`.
    pub start: f64,
    /// Width as `t` grows.
    pub floor: f64,
    /// Decay rate, 1/s.
    pub rate_per_s: f64,
}

/// The eq. (15) envelopes of the configuration (`[metrics] eq15_*`, the paper's values
/// by default): position in metres, swing in degrees.
fn envelopes(c: &Config) -> (Envelope, Envelope) {
    let e = c.metrics.envelope;
    (
        Envelope {
            start: e.x0_m,
            floor: e.beta_x_m,
            rate_per_s: e.alpha_per_s,
        },
        Envelope {
            start: e.theta0_rad.to_degrees(),
            floor: e.beta_theta_rad.to_degrees(),
            rate_per_s: e.alpha_per_s,
        },
    )
}

/// One controller of the paper and what the paper reports for it.
#[derive(Debug)]
struct PaperLaw {
    /// The paper's name for it.
    label: &'static str,
    /// A baseline: run without and with friction feed-forward.
    baseline: bool,
    /// The figure of x, theta and u in Experiment 1 and in Experiment 2.
    figures: [&'static str; 2],
    /// Experiment 1, Sec. V-A: consumed control time, s.
    transport_time_s: f64,
    /// Maximum swing amplitude, deg.
    max_swing_deg: f64,
    /// Residual swing amplitude, deg.
    residual_swing_deg: f64,
    /// Final position error, mm.
    final_error_mm: f64,
    /// The paper states only an upper bound ("within 3mm").
    final_error_is_bound: bool,
}

const PAPER_LQR: PaperLaw = PaperLaw {
    label: "LQR",
    baseline: true,
    figures: ["Fig. 2", "Fig. 8"],
    transport_time_s: 2.78,
    max_swing_deg: 3.32,
    residual_swing_deg: 0.96,
    final_error_mm: 3.0,
    final_error_is_bound: true,
};
const PAPER_SMC: PaperLaw = PaperLaw {
    label: "SMC",
    baseline: true,
    figures: ["Fig. 3", "Fig. 9"],
    transport_time_s: 4.61,
    max_swing_deg: 1.85,
    residual_swing_deg: 0.16,
    final_error_mm: 3.0,
    final_error_is_bound: true,
};
const PAPER_PROPOSED: PaperLaw = PaperLaw {
    label: "proposed",
    baseline: false,
    figures: ["Fig. 4", "Fig. 10"],
    transport_time_s: 2.12,
    max_swing_deg: 1.69,
    residual_swing_deg: 0.03,
    final_error_mm: 3.0,
    final_error_is_bound: false,
};

/// The paper's law a controller kind is set beside: the two baselines by name; the
/// paper's adaptive law and planned-tracking beside the paper's proposed controller.
fn paper_law(kind: ControllerKind) -> &'static PaperLaw {
    match kind {
        ControllerKind::Lqr => &PAPER_LQR,
        ControllerKind::Smc => &PAPER_SMC,
        ControllerKind::Adaptive | ControllerKind::PlannedTracking => &PAPER_PROPOSED,
    }
}

/// The paper's two experiments.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Experiment {
    /// Sec. V-A: a transport, no disturbance.
    One,
    /// Sec. V-B: the payload is struck during the transport.
    Two,
}

impl Experiment {
    fn number(self) -> u8 {
        match self {
            Experiment::One => 1,
            Experiment::Two => 2,
        }
    }
}

/// The paper's figures for one run, in SI units; `None` where the paper gives none.
#[derive(Debug, Serialize)]
struct PaperFigures {
    controller: &'static str,
    figure: &'static str,
    transport_time_s: Option<f64>,
    max_swing_rad: Option<f64>,
    residual_swing_rad: Option<f64>,
    final_position_error_m: Option<f64>,
    /// The paper gives the final error only as "within" this value.
    final_position_error_is_bound: bool,
}

impl PaperFigures {
    fn of(law: &PaperLaw, experiment: Experiment) -> Self {
        let one = experiment == Experiment::One;
        let given = |v: f64| one.then_some(v);
        PaperFigures {
            controller: law.label,
            figure: law.figures[usize::from(!one)],
            transport_time_s: given(law.transport_time_s),
            max_swing_rad: given(law.max_swing_deg.to_radians()),
            residual_swing_rad: given(law.residual_swing_deg.to_radians()),
            final_position_error_m: given(law.final_error_mm * 1e-3),
            final_position_error_is_bound: one && law.final_error_is_bound,
        }
    }
}

/// `x`, `theta` and `u` over time, for the plots, and the reference of a planning law.
#[derive(Debug, Default)]
struct Trace {
    t_s: Vec<f64>,
    x_m: Vec<f64>,
    theta_rad: Vec<f64>,
    force_n: Vec<f64>,
    /// `(t, x_r, theta_r)` where the law has a reference.
    reference: Vec<(f64, f64, f64)>,
}

impl Trace {
    fn series(&self, f: impl Fn(usize) -> f64) -> Vec<(f64, f64)> {
        (0..self.t_s.len()).map(|i| (self.t_s[i], f(i))).collect()
    }
}

/// One scored run.
struct Run {
    /// `lqr`, `lqr-ff`, ...: names its figures.
    name: String,
    law: &'static PaperLaw,
    summary: RunSummary,
    trace: Trace,
}

/// All runs of one experiment, on one configuration.
struct ExperimentRuns {
    experiment: Experiment,
    /// The configuration before the controller layers (plant, sensors, disturbance).
    config: Config,
    runs: Vec<Run>,
}

#[derive(Serialize)]
struct JsonRun<'a> {
    #[serde(flatten)]
    summary: &'a RunSummary,
    paper: PaperFigures,
}

#[derive(Serialize)]
struct JsonReport<'a> {
    experiment: u8,
    runs: Vec<JsonRun<'a>>,
}

pub fn run(config: &Config, args: &CompareArgs) -> Result<(), Failure> {
    moves::check_duration(args.run.duration)?;
    let base = moves::apply_layers(
        config,
        args.run
            .target
            .map(|t| ("--target", control_layer("target_m", t.into()))),
    )?;
    // The document is checked before anything runs, so a wrong file fails at once.
    let doc = match &args.update_doc {
        Some(path) => Some((path, read_doc(path)?)),
        None => None,
    };
    if let Some(dir) = &args.plot {
        std::fs::create_dir_all(dir).map_err(|e| {
            Failure::Runtime(format!("--plot {}: cannot create: {e}", dir.display()))
        })?;
    }
    let experiments: &[Experiment] = if args.update_doc.is_some() {
        &[Experiment::One, Experiment::Two]
    } else if args.disturbance {
        &[Experiment::Two]
    } else {
        &[Experiment::One]
    };
    let record = args.plot.is_some();
    let results = experiments
        .iter()
        .map(|&e| run_experiment(&base, e, args.run.duration, record))
        .collect::<Result<Vec<_>, _>>()?;

    let mut written = Vec::new();
    if let Some(dir) = &args.plot {
        for r in &results {
            written.extend(plot_experiment(dir, r).map_err(plot_failure)?);
        }
    }
    if let (Some((path, text)), Some(dir)) = (doc, &args.plot) {
        let section = doc_section(&results, &doc_link_base(path, dir), args);
        write_doc(path, &text, &section)?;
        written.push(path.clone());
    }

    if args.json {
        // One experiment (--json excludes --update-doc).
        for r in &results {
            println!("{}", json(r));
        }
    } else {
        for (i, r) in results.iter().enumerate() {
            if i > 0 {
                println!();
            }
            print!("{}", text_report(r));
        }
    }
    if !written.is_empty() {
        // Keep stdout one JSON object under --json.
        let mut list = String::from("files written:\n");
        for p in &written {
            let _ = writeln!(list, "  {}", p.display());
        }
        if args.json {
            eprint!("{list}");
        } else {
            print!("\n{list}");
        }
    }
    Ok(())
}

/// The configuration of an experiment: Experiment 1 without any disturbance, 2 with
/// the configured one or else the paper's kick.
fn experiment_config(base: &Config, experiment: Experiment) -> Result<Config, Failure> {
    let layer = match experiment {
        Experiment::One => {
            let mut d = toml::Table::new();
            d.insert("kind".into(), "none".into());
            let mut plant = toml::Table::new();
            plant.insert("disturbance".into(), toml::Value::Table(d));
            let mut t = toml::Table::new();
            t.insert("plant".into(), toml::Value::Table(plant));
            ("compare: Experiment 1 (no disturbance)", t)
        }
        Experiment::Two if base.plant.disturbance != Disturbance::None => return Ok(base.clone()),
        Experiment::Two => {
            let t: toml::Table = EXPERIMENT2_TOML.parse().map_err(|e| {
                Failure::Runtime(format!("{EXPERIMENT2_SOURCE}: not valid TOML: {e}"))
            })?;
            (EXPERIMENT2_SOURCE, t)
        }
    };
    moves::apply_layers(base, [layer])
}

/// Every kind of controller, the baselines without and with feed-forward.
fn plan() -> Vec<(ControllerKind, bool)> {
    ControllerKind::ALL
        .into_iter()
        .flat_map(|k| {
            let ff: &[bool] = if paper_law(k).baseline {
                &[false, true]
            } else {
                &[false]
            };
            ff.iter().map(move |&ff| (k, ff))
        })
        .collect()
}

fn run_experiment(
    base: &Config,
    experiment: Experiment,
    duration_s: f64,
    record: bool,
) -> Result<ExperimentRuns, Failure> {
    let config = experiment_config(base, experiment)?;
    let mut runs = Vec::new();
    for (kind, ff) in plan() {
        let run_config = moves::apply_layers(
            &config,
            [
                (
                    "compare: control.controller",
                    control_layer("controller", kind.name().into()),
                ),
                (
                    "compare: control.friction_feedforward",
                    control_layer("friction_feedforward", ff.into()),
                ),
            ],
        )?;
        let ticks = moves::ticks(&run_config, duration_s);
        let stride = ticks.div_ceil(MAX_TRACE_POINTS).max(1);
        let mut trace = Trace::default();
        let metrics = moves::simulate(&run_config, ticks, |rec| {
            if record && rec.tick % stride == 0 {
                trace.t_s.push(rec.t_s);
                trace.x_m.push(rec.truth.x_m);
                trace.theta_rad.push(rec.truth.theta_rad);
                trace.force_n.push(rec.command.force_n);
                if let Some(r) = rec.command.diagnostics.reference {
                    trace.reference.push((rec.t_s, r.x_m, r.theta_rad));
                }
            }
        })?;
        runs.push(Run {
            name: format!("{}{}", kind.name(), if ff { "-ff" } else { "" }),
            law: paper_law(kind),
            summary: RunSummary::new(
                &run_config,
                run_config.plant.initial.x_m,
                run_config.control.target_m,
                metrics,
                Scored::TrueState,
            ),
            trace,
        });
    }
    Ok(ExperimentRuns {
        experiment,
        config,
        runs,
    })
}

fn json(r: &ExperimentRuns) -> String {
    let report = JsonReport {
        experiment: r.experiment.number(),
        runs: r
            .runs
            .iter()
            .map(|run| JsonRun {
                summary: &run.summary,
                paper: PaperFigures::of(run.law, r.experiment),
            })
            .collect(),
    };
    serde_json::to_string_pretty(&report).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"))
}

// ---------------------------------------------------------------------------------
// Tables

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

fn cells(run: &Run, experiment: Experiment) -> Vec<String> {
    let m = &run.summary.metrics;
    let law = run.law;
    let deg = |r: f64| format!("{:.2}", r.to_degrees());
    let sim = [
        m.transport_time_s
            .map_or_else(|| "never".to_string(), |t| format!("{t:.2}")),
        deg(m.max_swing_rad),
        m.residual_swing_rad.map_or_else(|| "-".to_string(), deg),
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
    out.push(
        m.settled_time_s
            .map_or_else(|| "never".to_string(), |t| format!("{t:.3}")),
    );
    if experiment == Experiment::One {
        let or_dash = |v: Option<f64>| v.map_or_else(|| "-".to_string(), |v| format!("{v:.3}"));
        out.push(or_dash(s.time_optimal_s));
        out.push(or_dash(s.time_optimal_ratio));
    }
    out.push(format!("{:.2}", m.peak_force_n));
    out
}

/// The experiment's name, and what was run in it.
fn heading(r: &ExperimentRuns) -> (String, String) {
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
fn footer(r: &ExperimentRuns) -> Vec<String> {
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
            "transport time: |x - x_d| <= {:.1} mm from then on (never: not at the end); \
             residual swing: max |theta| after it; settled: besides, |theta| <= {} deg from \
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
fn capitalised(text: &str) -> String {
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
fn markdown_table(r: &ExperimentRuns) -> String {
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

// ---------------------------------------------------------------------------------
// Figures

fn plot_failure(e: PlotError) -> Failure {
    Failure::Runtime(e.to_string())
}

fn color(i: usize) -> Rgb {
    crane_plot::PALETTE[i % crane_plot::PALETTE.len()]
}

fn stem(dir: &Path, experiment: Experiment, what: &str) -> PathBuf {
    dir.join(format!("exp{}-{what}", experiment.number()))
}

/// The figures of one experiment; the written files, PNG and SVG.
fn plot_experiment(dir: &Path, r: &ExperimentRuns) -> Result<Vec<PathBuf>, PlotError> {
    let mut written = Vec::new();
    let n = r.experiment.number();
    for (i, run) in r.runs.iter().enumerate() {
        let title = format!(
            "Experiment {n}: {} ({}, friction feed-forward {}), cf. paper {}",
            run.law.label,
            run.summary.controller,
            if run.summary.friction_feedforward {
                "on"
            } else {
                "off"
            },
            run.law.figures[usize::from(r.experiment == Experiment::Two)],
        );
        let w = run_figure(&title, run, color(i)).write(&stem(dir, r.experiment, &run.name))?;
        written.extend([w.png, w.svg]);
    }
    if r.experiment == Experiment::One {
        for (what, figure) in [
            ("xi", xi_figure(r)),
            (
                "bound-x",
                bound_figure(r, BoundOf::Position, envelopes(&r.config).0),
            ),
            (
                "bound-theta",
                bound_figure(r, BoundOf::Swing, envelopes(&r.config).1),
            ),
        ] {
            let w = figure.write(&stem(dir, r.experiment, what))?;
            written.extend([w.png, w.svg]);
        }
    }
    Ok(written)
}

/// Fig. 2-4 and 8-10: x, theta and u of one run, stacked.
/// A planning law's reference is drawn dashed beside the measured trajectory.
fn run_figure(title: &str, run: &Run, c: Rgb) -> Figure {
    let tr = &run.trace;
    let t_end = tr.t_s.last().copied().unwrap_or(0.0);
    let target = run.summary.target_m;
    let mut x = Panel::new("x (m)")
        .legend_at(Corner::LowerRight)
        .series(Series::line("x", tr.series(|i| tr.x_m[i]), c))
        .series(Series::dashed(
            "x_d",
            vec![(0.0, target), (t_end, target)],
            Rgb::GREY,
        ));
    let mut theta = Panel::new("θ (deg)").series(Series::line(
        "θ",
        tr.series(|i| tr.theta_rad[i].to_degrees()),
        c,
    ));
    if !tr.reference.is_empty() {
        x = x.series(Series::dashed(
            "x_r (reference)",
            tr.reference.iter().map(|&(t, x, _)| (t, x)).collect(),
            Rgb::BLACK,
        ));
        theta = theta.legend_at(Corner::LowerRight).series(Series::dashed(
            "θ_r (reference)",
            tr.reference
                .iter()
                .map(|&(t, _, th)| (t, th.to_degrees()))
                .collect(),
            Rgb::BLACK,
        ));
    }
    Figure::new(title, "t (s)")
        .panel(x)
        .panel(theta)
        .panel(Panel::new("u (N)").series(Series::line("u", tr.series(|i| tr.force_n[i]), c)))
}

/// Fig. 5: xi = sqrt((x - x_d)^2 + theta^2), theta in rad as in the paper.
fn xi_figure(r: &ExperimentRuns) -> Figure {
    let mut panel = Panel::new("ξ (m, rad)");
    for (i, run) in r.runs.iter().enumerate() {
        let tr = &run.trace;
        let xd = run.summary.target_m;
        panel = panel.series(Series::line(
            run.name.as_str(),
            tr.series(|k| (tr.x_m[k] - xd).hypot(tr.theta_rad[k])),
            color(i),
        ));
    }
    Figure::new(
        "Experiment 1: ξ = √((x − x_d)² + θ²), x in m, θ in rad (cf. paper Fig. 5)",
        "t (s)",
    )
    .panel(panel)
}

#[derive(Clone, Copy)]
enum BoundOf {
    Position,
    Swing,
}

/// Fig. 6-7: |x - x_d| or |theta| of every run against an eq. (15) envelope.
fn bound_figure(r: &ExperimentRuns, of: BoundOf, env: Envelope) -> Figure {
    let (y_label, title, bound_label) = match of {
        BoundOf::Position => (
            "|x − x_d| (m)",
            "Experiment 1: position error against the eq. (15) bound (cf. paper Fig. 6)",
            format!(
                "({} − {}) e^(−{} t) + {}",
                env.start, env.floor, env.rate_per_s, env.floor
            ),
        ),
        BoundOf::Swing => (
            "|θ| (deg)",
            "Experiment 1: swing against the eq. (15) bound (cf. paper Fig. 7)",
            format!(
                "({}° − {}°) e^(−{} t) + {}°",
                env.start, env.floor, env.rate_per_s, env.floor
            ),
        ),
    };
    let mut panel = Panel::new(y_label);
    let mut t_end: f64 = 0.0;
    for (i, run) in r.runs.iter().enumerate() {
        let tr = &run.trace;
        let xd = run.summary.target_m;
        t_end = t_end.max(tr.t_s.last().copied().unwrap_or(0.0));
        let points = match of {
            BoundOf::Position => tr.series(|k| (tr.x_m[k] - xd).abs()),
            BoundOf::Swing => tr.series(|k| tr.theta_rad[k].to_degrees().abs()),
        };
        panel = panel.series(Series::line(run.name.as_str(), points, color(i)));
    }
    let bound = exponential_bound(env.start, env.floor, env.rate_per_s, t_end, 500);
    Figure::new(title, "t (s)").panel(panel.series(Series::bound(bound_label, bound)))
}

// ---------------------------------------------------------------------------------
// --update-doc

fn read_doc(path: &Path) -> Result<String, Failure> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        Failure::Input(format!("--update-doc {}: cannot read: {e}", path.display()))
    })?;
    markers(&text).ok_or_else(|| {
        Failure::Runtime(format!(
            "--update-doc {}: the markers {DOC_BEGIN} and {DOC_END} were not found \
             (both are needed, begin first); nothing was run or written",
            path.display()
        ))
    })?;
    Ok(text)
}

/// The byte range between the markers: after the begin marker, up to the end marker.
fn markers(text: &str) -> Option<(usize, usize)> {
    let begin = text.find(DOC_BEGIN)? + DOC_BEGIN.len();
    let end = begin + text[begin..].find(DOC_END)?;
    Some((begin, end))
}

fn write_doc(path: &Path, text: &str, section: &str) -> Result<(), Failure> {
    let fail = |e: String| Failure::Runtime(format!("--update-doc {}: {e}", path.display()));
    let (begin, end) = markers(text).ok_or_else(|| fail("the markers are gone".into()))?;
    let updated = format!(
        "{}\n{}\n{}",
        &text[..begin],
        section.trim_end(),
        &text[end..]
    );
    // Write beside it and rename, so an interrupted write leaves the old file.
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    std::fs::write(&tmp, updated).map_err(|e| fail(format!("cannot write: {e}")))?;
    std::fs::rename(&tmp, path).map_err(|e| fail(format!("cannot replace: {e}")))
}

/// How the document links to the plot directory: relative to the document's folder.
fn doc_link_base(doc: &Path, plot_dir: &Path) -> String {
    let doc_dir = doc
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let rel = match (doc_dir.canonicalize(), plot_dir.canonicalize()) {
        (Ok(from), Ok(to)) => relative(&from, &to),
        _ => plot_dir.to_path_buf(),
    };
    let s = rel
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect::<Vec<_>>()
        .join("/");
    if s.is_empty() { ".".into() } else { s }
}

/// `to` as a path relative to the directory `from` (both absolute).
fn relative(from: &Path, to: &Path) -> PathBuf {
    let f: Vec<_> = from.components().collect();
    let t: Vec<_> = to.components().collect();
    let common = f.iter().zip(&t).take_while(|(a, b)| a == b).count();
    let mut out = PathBuf::new();
    for _ in common..f.len() {
        out.push("..");
    }
    for c in &t[common..] {
        out.push(c.as_os_str());
    }
    out
}

/// The command that regenerates the section, as the user gave it.
fn invocation(args: &CompareArgs) -> String {
    let mut cmd = String::from("cargo run --release -- compare");
    if let Some(c) = &args.run.config {
        let _ = write!(cmd, " --config {}", c.display());
    }
    if let Some(t) = args.run.target {
        let _ = write!(cmd, " --target {t}");
    }
    if args.run.duration != 10.0 {
        let _ = write!(cmd, " --duration {}", args.run.duration);
    }
    if let Some(p) = &args.plot {
        let _ = write!(cmd, " --plot {}", p.display());
    }
    if let Some(d) = &args.update_doc {
        let _ = write!(cmd, " --update-doc {}", d.display());
    }
    cmd
}

/// The generated Markdown between the markers.
fn doc_section(results: &[ExperimentRuns], link_base: &str, args: &CompareArgs) -> String {
    let mut out = format!(
        "<!-- Generated by `{}`; edits between the markers are overwritten. -->\n",
        invocation(args)
    );
    for r in results {
        let n = r.experiment.number();
        let (name, what) = heading(r);
        let _ = write!(out, "\n### {name}\n\n{}.\n\n", capitalised(&what));
        out.push_str(&markdown_table(r));
        out.push('\n');
        for line in footer(r) {
            let _ = writeln!(
                out,
                "- {}",
                line.replace(
                    &r.config.source_name,
                    &format!("`{}`", r.config.source_name)
                )
            );
        }
        let paper_figs = match r.experiment {
            Experiment::One => "Fig. 2-4",
            Experiment::Two => "Fig. 8-10",
        };
        let _ = write!(
            out,
            "\nFigures of x, θ and u of each run (the paper's {paper_figs}):"
        );
        for run in &r.runs {
            let s = format!("{link_base}/exp{n}-{}", run.name);
            let _ = write!(out, " [{}]({s}.png) ([svg]({s}.svg)),", run.name);
        }
        out.pop();
        out.push_str(".\n");
        if r.experiment == Experiment::One {
            for (what, caption) in [
                ("xi", "ξ of every run (cf. paper Fig. 5)"),
                (
                    "bound-x",
                    "|x − x_d| against the eq. (15) bound (cf. Fig. 6)",
                ),
                ("bound-theta", "|θ| against the eq. (15) bound (cf. Fig. 7)"),
            ] {
                let s = format!("{link_base}/exp{n}-{what}");
                let _ = write!(
                    out,
                    "\n![{caption}]({s}.png)\n\n*{caption}* ([svg]({s}.svg))\n"
                );
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relative_paths() {
        let r = |a: &str, b: &str| relative(Path::new(a), Path::new(b));
        assert_eq!(r("/w/docs", "/w/docs/figures"), PathBuf::from("figures"));
        assert_eq!(r("/w/docs", "/w/out/figs"), PathBuf::from("../out/figs"));
        assert_eq!(r("/w", "/w"), PathBuf::new());
    }

    #[test]
    fn markers_are_found_in_order() {
        let doc = format!("a\n{DOC_BEGIN}\nold\n{DOC_END}\nb\n");
        let (b, e) = markers(&doc).expect("found");
        assert_eq!(&doc[b..e], "\nold\n");
        assert!(markers(&format!("{DOC_END}\n{DOC_BEGIN}\n")).is_none());
        assert!(markers("nothing").is_none());
    }

    #[test]
    fn every_kind_runs_and_baselines_twice() {
        let p = plan();
        for k in ControllerKind::ALL {
            let n = p.iter().filter(|(kind, _)| *kind == k).count();
            assert_eq!(n, if paper_law(k).baseline { 2 } else { 1 }, "{k}");
        }
    }

    #[test]
    fn the_embedded_kick_is_the_scenario_file() {
        let base = Config::default_sim();
        let c = experiment_config(&base, Experiment::Two).expect("kick layer checks");
        assert!(matches!(
            c.plant.disturbance,
            Disturbance::PayloadKick { .. }
        ));
        let one = experiment_config(&c, Experiment::One).expect("none layer checks");
        assert_eq!(one.plant.disturbance, Disturbance::None);
    }
}
