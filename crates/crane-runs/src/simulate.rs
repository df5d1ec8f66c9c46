//! One simulated run in-process: the configured controller on the configured plant and
//! sensors ([`crane_simulator::run_closed_loop_with`]), from a given state, to a
//! sequence of targets. `cranectl sim` and `compare` (through
//! `crane_experiments::simulate`) and the what-if of `cranectl replay --config` run
//! through it.

use crane_config::{Config, ConfigError};
use crane_control::Setpoint;
use crane_metrics::Metrics;
use crane_plant::State;
use crane_simulator::{SimulatedCrane, TickRecord, run_closed_loop_with};

/// `ticks` control periods of `config`'s controller on its simulated crane starting at
/// `initial`; `targets` are `(tick, target_m)` in tick order, each in force from its
/// tick (before the first: the first). Scored on the true state against the last
/// target; `observe` sees every tick. Empty `targets`: `config.control.target_m`.
pub fn simulate_moves(
    config: &Config,
    initial: State,
    targets: &[(u64, f64)],
    ticks: u64,
    observe: impl FnMut(&TickRecord),
) -> Result<Metrics, ConfigError> {
    let mut controller = config.control.build(&config.source_name)?;
    let mut crane = SimulatedCrane::new(config.plant_model(), initial, &config.sensors);
    let default = [(0, config.control.target_m)];
    let targets = if targets.is_empty() {
        &default[..]
    } else {
        targets
    };
    let last = targets[targets.len() - 1].1;
    let mut next = 0;
    let mut target_m = targets[0].1;
    Ok(run_closed_loop_with(
        &mut crane,
        &mut controller,
        |tick| {
            while next < targets.len() && targets[next].0 <= tick {
                target_m = targets[next].1;
                next += 1;
            }
            Setpoint { target_m }
        },
        last,
        ticks,
        config.metrics.spec,
        observe,
    ))
}
