//! The time-optimal figure beside every scored move: the shortest rest-to-rest move the
//! plant allows with the swing and force limits (crane-optimal), and the ratio of a
//! move's settled time to it.

use crate::RunsError;
use crane_config::Config;
use crane_optimal::{MoveSpec, SolverOptions, TimeOptimal, minimum_time};
use crane_plant::{CraneParams, Friction};

/// Which plant a move's limit is computed on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LimitPlant {
    /// The simulated plant (`[plant]`), whose true state was scored.
    Simulated,
    /// The controller's nominal model and identified friction: the board's plant is not
    /// known otherwise.
    Model,
}

fn plant(config: &Config, which: LimitPlant) -> (CraneParams, Friction) {
    match which {
        LimitPlant::Simulated => (config.plant.params, config.plant.friction),
        LimitPlant::Model => (config.control.model, config.control.identified_friction),
    }
}

/// The minimum time of a move of `distance_m` with `|theta| <= max_swing_rad` and the
/// configured force limit.
pub fn time_optimal(
    config: &Config,
    which: LimitPlant,
    distance_m: f64,
    max_swing_rad: f64,
) -> Result<TimeOptimal, RunsError> {
    let (params, friction) = plant(config, which);
    let spec = MoveSpec {
        distance_m,
        max_swing_rad,
        max_force_n: config.control.max_force_n,
    };
    minimum_time(&params, &friction, &spec, &SolverOptions::default())
        .map_err(RunsError::TimeOptimal)
}

/// `T_opt` for the move and the largest swing the run used, and `settled / T_opt`; both
/// `None` where they do not exist (no move, no swing, the solver failed: then a warning
/// says why).
pub fn score(
    config: &Config,
    which: LimitPlant,
    distance_m: f64,
    max_swing_rad: f64,
    settled_s: Option<f64>,
) -> (Option<f64>, Option<f64>) {
    if !(distance_m.abs() > 1e-6 && max_swing_rad > 1e-6 && max_swing_rad < 1.0) {
        return (None, None);
    }
    match time_optimal(config, which, distance_m, max_swing_rad) {
        Ok(t) => (Some(t.time_s), settled_s.map(|s| s / t.time_s)),
        Err(e) => {
            eprintln!("warning: no time-optimal figure: {e}");
            (None, None)
        }
    }
}
