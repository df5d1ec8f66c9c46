//! The runs of an experiment: its configuration, every controller on it, and what is
//! kept of each run for the tables and the plots.

use crate::ExperimentsError;
use crate::paper::{Experiment, PaperFigures, PaperLaw, paper_law};
use crate::simulate::simulate;
use crane_config::{Config, ControllerKind, control_layer};
use crane_plant::Disturbance;
use crane_runs::{RunSummary, Scored};
use serde::Serialize;

/// The paper's Experiment 2 disturbance, used when the configuration has none.
const EXPERIMENT2_TOML: &str = include_str!("../../../config/scenarios/experiment2-kick.toml");
/// How that layer is named in messages.
const EXPERIMENT2_SOURCE: &str = "config/scenarios/experiment2-kick.toml (built in)";

/// Longest trajectory kept per run for the plots; longer runs keep every n-th tick.
const MAX_TRACE_POINTS: u64 = 200_000;

/// `x`, `theta` and `u` over time, for the plots, and the reference of a planning law.
#[derive(Debug, Default)]
pub(crate) struct Trace {
    pub(crate) t_s: Vec<f64>,
    pub(crate) x_m: Vec<f64>,
    pub(crate) theta_rad: Vec<f64>,
    pub(crate) force_n: Vec<f64>,
    /// `(t, x_r, theta_r)` where the law has a reference.
    pub(crate) reference: Vec<(f64, f64, f64)>,
}

impl Trace {
    /// `(t, f(i))` for every kept tick `i`.
    pub(crate) fn series(&self, f: impl Fn(usize) -> f64) -> Vec<(f64, f64)> {
        (0..self.t_s.len()).map(|i| (self.t_s[i], f(i))).collect()
    }
}

/// One scored run.
pub(crate) struct Run {
    /// `lqr`, `lqr-ff`, ...: names its figures.
    pub(crate) name: String,
    pub(crate) law: &'static PaperLaw,
    pub(crate) summary: RunSummary,
    pub(crate) trace: Trace,
}

/// All runs of one experiment, on one configuration. Its [`std::fmt::Display`] is the
/// plain-text table; [`ExperimentRuns::json`] the same runs as JSON.
pub struct ExperimentRuns {
    pub(crate) experiment: Experiment,
    /// The configuration before the controller layers (plant, sensors, disturbance).
    pub(crate) config: Config,
    pub(crate) runs: Vec<Run>,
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

impl ExperimentRuns {
    /// Which experiment these runs are.
    pub fn experiment(&self) -> Experiment {
        self.experiment
    }

    /// One JSON object: the experiment's number and every run's summary (the fields of
    /// `cranectl sim --json`) with the paper's figures beside it.
    pub fn json(&self) -> String {
        let report = JsonReport {
            experiment: self.experiment.number(),
            runs: self
                .runs
                .iter()
                .map(|run| JsonRun {
                    summary: &run.summary,
                    paper: PaperFigures::of(run.law, self.experiment),
                })
                .collect(),
        };
        serde_json::to_string_pretty(&report).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"))
    }
}

/// The configuration of an experiment: Experiment 1 without any disturbance, 2 with
/// the configured one or else the paper's kick.
fn experiment_config(base: &Config, experiment: Experiment) -> Result<Config, ExperimentsError> {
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
            let t: toml::Table =
                EXPERIMENT2_TOML
                    .parse()
                    .map_err(|source| ExperimentsError::Scenario {
                        name: EXPERIMENT2_SOURCE,
                        source,
                    })?;
            (EXPERIMENT2_SOURCE, t)
        }
    };
    Ok(base.with_layers([layer])?)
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

/// Every run of `experiment` on `base`, each `duration_s` long; with `record`, their
/// trajectories for the plots. `progress` is called on every tick with the run's tick
/// and its number of ticks.
pub(crate) fn run_experiment(
    base: &Config,
    experiment: Experiment,
    duration_s: f64,
    record: bool,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<ExperimentRuns, ExperimentsError> {
    let config = experiment_config(base, experiment)?;
    let mut runs = Vec::new();
    for (kind, ff) in plan() {
        let run_config = config.with_layers([
            (
                "compare: control.controller",
                control_layer("controller", kind.name().into()),
            ),
            (
                "compare: control.friction_feedforward",
                control_layer("friction_feedforward", ff.into()),
            ),
        ])?;
        let ticks = run_config.ticks(duration_s);
        let stride = ticks.div_ceil(MAX_TRACE_POINTS).max(1);
        let mut trace = Trace::default();
        let metrics = simulate(&run_config, ticks, |rec| {
            if record && rec.tick % stride == 0 {
                trace.t_s.push(rec.t_s);
                trace.x_m.push(rec.truth.x_m);
                trace.theta_rad.push(rec.truth.theta_rad);
                trace.force_n.push(rec.command.force_n);
                if let Some(r) = rec.command.diagnostics.reference {
                    trace.reference.push((rec.t_s, r.x_m, r.theta_rad));
                }
            }
            progress(rec.tick, ticks);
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

#[cfg(test)]
mod tests {
    use super::*;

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
