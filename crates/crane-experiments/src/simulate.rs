//! One simulated move: the code path every run of `cranectl sim` and of the
//! experiments goes through, so the two give identical metrics for the same
//! configuration.

use crane_config::{Config, ConfigError};
use crane_control::Setpoint;
use crane_metrics::Metrics;
use crane_simulator::{SimulatedCrane, TickRecord, run_closed_loop};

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
    let mut controller = config.control.build(&config.source_name)?;
    let mut crane =
        SimulatedCrane::new(config.plant_model(), config.plant.initial, &config.sensors);
    let setpoint = Setpoint {
        target_m: config.control.target_m,
    };
    Ok(run_closed_loop(
        &mut crane,
        &mut controller,
        setpoint,
        ticks,
        config.metrics.spec,
        observe,
    ))
}
