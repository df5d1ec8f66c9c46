//! Every control law on the same simulated crane, beside the paper's hardware figures:
//! what to run ([`CompareOptions`]), running it ([`compare`]) and what came of it
//! ([`Comparison`]).

use crate::experiment::run_experiment;
use crate::results_page::{self, ResultsPage};
use crate::{Experiment, ExperimentRuns, ExperimentsError, plots};
use crane_config::{Config, control_layer};
use std::path::PathBuf;

/// What [`compare`] runs and writes.
#[derive(Debug, Clone, PartialEq)]
pub struct CompareOptions {
    /// The target position, m, laid over the configuration's `control.target_m`.
    pub target_m: Option<f64>,
    /// Simulated time of each run, s (the caller checks its range, as for a single
    /// simulated move).
    pub duration_s: f64,
    /// The experiments to run, in order; the results page wants both.
    pub experiments: Vec<Experiment>,
    /// Write the figures (PNG and SVG) into this directory, created if missing.
    pub plot_dir: Option<PathBuf>,
    /// Rewrite the section between the markers of this Markdown page with the tables
    /// and links to the figures of `plot_dir` (required with it).
    pub update_doc: Option<PathBuf>,
    /// The command that regenerates the page's section, named in it.
    pub invocation: String,
}

/// What [`compare`] did: the runs of each experiment (their [`std::fmt::Display`] is the
/// plain-text tables, one blank line apart) and the files it wrote.
pub struct Comparison {
    experiments: Vec<ExperimentRuns>,
    written: Vec<PathBuf>,
}

impl Comparison {
    /// The runs of each experiment, in the order asked for.
    pub fn experiments(&self) -> &[ExperimentRuns] {
        &self.experiments
    }

    /// The figures and the results page written, in the order they were written.
    pub fn written(&self) -> &[PathBuf] {
        &self.written
    }
}

impl std::fmt::Display for Comparison {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for (i, r) in self.experiments.iter().enumerate() {
            if i > 0 {
                writeln!(f)?;
            }
            write!(f, "{r}")?;
        }
        Ok(())
    }
}

/// Run the experiments of `options` on `config`: every kind of controller (the
/// baselines without and with friction feed-forward), each as one [`crate::simulate`]
/// on the configuration with the controller and the feed-forward laid over it as
/// layers, so a run here and a single simulated move with the same controller and
/// feed-forward give identical metrics. Then draw the figures and rewrite the results
/// page, if asked.
///
/// `progress` is called on every tick of every run with the tick and the run's number
/// of ticks, for a progress display of long runs.
///
/// The results page is read and the plot directory created before anything runs, so
/// a wrong path fails at once.
pub fn compare(
    config: &Config,
    options: &CompareOptions,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Comparison, ExperimentsError> {
    let base = config.with_layers(
        options
            .target_m
            .map(|t| ("--target", control_layer("target_m", t.into()))),
    )?;
    let page = match (&options.update_doc, &options.plot_dir) {
        (Some(path), Some(dir)) => Some((ResultsPage::read(path)?, dir)),
        (Some(_), None) => return Err(ExperimentsError::PageWithoutPlots),
        (None, _) => None,
    };
    if let Some(dir) = &options.plot_dir {
        std::fs::create_dir_all(dir).map_err(|source| ExperimentsError::CreatePlotDir {
            path: dir.clone(),
            source,
        })?;
    }
    let record = options.plot_dir.is_some();
    let experiments = options
        .experiments
        .iter()
        .map(|&e| run_experiment(&base, e, options.duration_s, record, &mut *progress))
        .collect::<Result<Vec<_>, _>>()?;

    let mut written = Vec::new();
    if let Some(dir) = &options.plot_dir {
        for r in &experiments {
            written.extend(plots::plot_experiment(dir, r)?);
        }
    }
    if let Some((page, dir)) = page {
        let section = results_page::section(
            &experiments,
            &results_page::link_base(&page.path, dir),
            &options.invocation,
        );
        page.write(&section)?;
        written.push(page.path);
    }
    Ok(Comparison {
        experiments,
        written,
    })
}
