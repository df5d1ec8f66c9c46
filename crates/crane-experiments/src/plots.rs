//! The paper's figures from the runs of an experiment: x, theta and u of each run
//! (Fig. 2-4, 8-10), and for Experiment 1 xi (Fig. 5) and the eq. (15) bounds
//! (Fig. 6-7), each as PNG and SVG.

use crate::ExperimentRuns;
use crate::experiment::Run;
use crate::paper::{Envelope, Experiment, envelopes};
use crane_plot::{Corner, Figure, Panel, PlotError, Rgb, Series, exponential_bound};
use std::path::{Path, PathBuf};

/// The `i`-th run's colour, the same in every figure of an experiment.
fn color(i: usize) -> Rgb {
    crane_plot::PALETTE[i % crane_plot::PALETTE.len()]
}

/// Where a figure of an experiment is written, without its extension.
fn stem(dir: &Path, experiment: Experiment, what: &str) -> PathBuf {
    dir.join(format!("exp{}-{what}", experiment.number()))
}

/// The figures of one experiment; the written files, PNG and SVG.
pub(crate) fn plot_experiment(dir: &Path, r: &ExperimentRuns) -> Result<Vec<PathBuf>, PlotError> {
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

/// Which signal a bound figure draws against its envelope.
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
