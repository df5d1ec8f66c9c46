//! What `sim` and `compare` share: command-line values as layers over the
//! configuration, the duration check, and one simulated move.
//!
//! Both commands score a move through [`simulate`], so a `compare` run and a `sim` run
//! with the same configuration give identical metrics.

use crate::Failure;
use crate::cli::{ControllerArg, OnOff};
use crane_config::{Config, control_layer};
use crane_control::Setpoint;
use crane_metrics::Metrics;
use crane_simulator::{SimulatedCrane, TickRecord, run_closed_loop};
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

/// `config` with each layer laid over it in turn ([`Config::with_layers`]).
pub fn apply_layers<'a>(
    config: &Config,
    layers: impl IntoIterator<Item = (&'a str, toml::Table)>,
) -> Result<Config, Failure> {
    Ok(config.with_layers(layers)?)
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

/// Control periods in `duration_s`.
pub fn ticks(config: &Config, duration_s: f64) -> u64 {
    config.ticks(duration_s)
}

/// One move of the configured controller on the configured simulated crane, from the
/// configured initial state to `control.target_m`, for `ticks` control periods, calling
/// `observe` on every tick. Long runs show a progress bar on a terminal.
pub fn simulate(
    config: &Config,
    ticks: u64,
    mut observe: impl FnMut(&TickRecord),
) -> Result<Metrics, Failure> {
    let mut controller = config.control.build(&config.source_name)?;
    let mut crane =
        SimulatedCrane::new(config.plant_model(), config.plant.initial, &config.sensors);
    let setpoint = Setpoint {
        target_m: config.control.target_m,
    };
    let progress = (ticks >= PROGRESS_MIN_TICKS).then(|| progress_bar(ticks));
    let metrics = run_closed_loop(
        &mut crane,
        &mut controller,
        setpoint,
        ticks,
        config.metrics.spec,
        |rec| {
            observe(rec);
            if let Some(p) = &progress
                && rec.tick % PROGRESS_EVERY == 0
            {
                p.set_position(rec.tick);
            }
        },
    );
    if let Some(p) = progress {
        p.finish_and_clear();
    }
    Ok(metrics)
}

fn progress_bar(ticks: u64) -> ProgressBar {
    let bar = ProgressBar::new(ticks);
    bar.set_style(
        ProgressStyle::with_template("simulating {bar:40} {percent:>3}% ({eta} left)")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar
}
