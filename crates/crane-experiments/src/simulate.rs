//! One simulated move: the code path every run of `cranectl sim` and of the
//! experiments goes through, so the two give identical metrics for the same
//! configuration.

use crane_config::{Config, ConfigError};
use crane_metrics::Metrics;
use crane_runs::summary::{RunSummary, Scored};
use crane_simulator::TickRecord;

/// One move of the configured controller on the configured simulated crane, from the
/// configured initial state to `control.target_m`, for `ticks` control periods, calling
/// `observe` on every tick (a caller's trajectory file or progress display hangs there).
///
/// Fails only if the configured controller cannot be designed.
pub fn simulate(
    config: &Config,
    ticks: u64,
    observe: impl FnMut(&TickRecord),
) -> Result<Metrics, ConfigError> {
    crane_runs::simulate::simulate_moves(config, config.plant.initial, &[], ticks, observe)
}

/// The score of a simulated move as `cranectl sim` gives it: from the configured
/// initial position to `control.target_m`, on the true state, with its ratio to the
/// physically shortest move on the configured plant.
pub fn score(config: &Config, metrics: Metrics) -> RunSummary {
    RunSummary::new(
        config,
        config.plant.initial.x_m,
        config.control.target_m,
        metrics,
        Scored::TrueState,
    )
}
