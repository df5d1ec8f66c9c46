//! What the commands that make a move share: command-line values as layers over the
//! configuration, the duration check, and the progress bar of a long simulated move.
//!
//! `sim` and `compare` simulate through [`crane_experiments::simulate`], so a `compare`
//! run and a `sim` run with the same configuration give identical metrics.

use crate::Failure;
use crate::cli::{ControllerArg, OnOff};
use crane_config::{Config, control_layer};
use crane_metrics::Metrics;
use crane_simulator::TickRecord;
use indicatif::{ProgressBar, ProgressStyle};

/// Ticks between progress-bar updates.
const PROGRESS_EVERY: u64 = 1000;
/// Runs shorter than this many ticks finish before a progress bar would be seen.
const PROGRESS_MIN_TICKS: u64 = 200_000;

/// Longest simulated move, in seconds.
const MAX_DURATION_S: f64 = 86_400.0;

/// The command-line values common to the commands that make a move, each as a one-key
/// layer over the configuration, so they pass the same checks as the file and an error
/// names the flag.
pub fn overrides(
    controller: Option<ControllerArg>,
    target: Option<f64>,
    friction_ff: Option<OnOff>,
) -> Vec<(&'static str, toml::Table)> {
    let mut out = Vec::new();
    if let Some(c) = controller {
        out.push((
            "--controller",
            control_layer("controller", c.config_name().into()),
        ));
    }
    if let Some(t) = target {
        out.push(("--target", control_layer("target_m", t.into())));
    }
    if let Some(ff) = friction_ff {
        out.push((
            "--friction-ff",
            control_layer("friction_feedforward", (ff == OnOff::On).into()),
        ));
    }
    out
}

/// Refuse a `--duration` outside `0 < seconds <= 86400`.
pub fn check_duration(duration_s: f64) -> Result<(), Failure> {
    if duration_s > 0.0 && duration_s <= MAX_DURATION_S {
        Ok(())
    } else {
        Err(Failure::Input(format!(
            "--duration {duration_s} is not allowed: 0 < seconds <= {MAX_DURATION_S}"
        )))
    }
}

/// One move of the configured controller on the configured simulated crane
/// ([`crane_experiments::simulate`]), calling `observe` on every tick. Long runs show a
/// progress bar on a terminal.
pub fn simulate(
    config: &Config,
    ticks: u64,
    mut observe: impl FnMut(&TickRecord),
) -> Result<Metrics, Failure> {
    let mut progress = Progress::default();
    Ok(crane_experiments::simulate(config, ticks, |rec| {
        observe(rec);
        progress.update(rec.tick, ticks);
    })?)
}

/// The progress bar of a long simulated run, driven tick by tick (`sim`, and each run
/// of `compare`): shown from the first tick of a run of at least
/// [`PROGRESS_MIN_TICKS`], cleared after its last.
#[derive(Default)]
pub struct Progress(Option<ProgressBar>);

impl Progress {
    /// Tick `tick` of a run of `of` ticks.
    pub fn update(&mut self, tick: u64, of: u64) {
        if of < PROGRESS_MIN_TICKS {
            return;
        }
        if tick == 0 {
            self.0 = Some(progress_bar(of));
        }
        if let Some(p) = &self.0
            && tick.is_multiple_of(PROGRESS_EVERY)
        {
            p.set_position(tick);
        }
        if tick + 1 == of
            && let Some(p) = self.0.take()
        {
            p.finish_and_clear();
        }
    }
}

fn progress_bar(ticks: u64) -> ProgressBar {
    let bar = ProgressBar::new(ticks);
    bar.set_style(
        ProgressStyle::with_template("simulating {bar:40} {percent:>3}% ({eta} left)")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar
}
