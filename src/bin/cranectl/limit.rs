//! `cranectl limit`: the shortest rest-to-rest move the plant allows with the swing and
//! force limits (crane-optimal), beside planned-tracking's path for the same move.

use crate::Failure;
use crate::cli::LimitArgs;
use crane_config::Config;
use crane_runs::optimal::{self, LimitPlant};
use serde::Serialize;

#[derive(Serialize)]
struct LimitReport {
    start_m: f64,
    target_m: f64,
    distance_m: f64,
    max_swing_rad: f64,
    max_force_n: f64,
    /// The minimum time, numerical, on the nonlinear plant with friction.
    time_optimal_s: f64,
    /// `2 sqrt(D / (g tan theta_max))`.
    swing_bound_s: f64,
    /// planned-tracking's path for this move: its ramps, planned at the swing bound
    /// less the configured margin.
    planned_path_s: f64,
    planned_swing_rad: f64,
    ramp_s: f64,
    largest_swing_of_the_optimum_rad: f64,
    lp_solves: usize,
}

pub fn run(config: &Config, args: &LimitArgs) -> Result<(), Failure> {
    let start_m = config.plant.initial.x_m;
    let target_m = args.target.unwrap_or(config.control.target_m);
    let swing_deg = args
        .max_swing_deg
        .unwrap_or(config.control.tracking.planner.max_swing_rad.to_degrees());
    if !(swing_deg > 0.0 && swing_deg < 60.0) {
        return Err(Failure::Input(format!(
            "--max-swing-deg {swing_deg} is not allowed: 0 < degrees < 60"
        )));
    }
    if !(target_m.is_finite() && target_m.abs() <= 1.0e3) {
        return Err(Failure::Input(format!(
            "--target {target_m} is not allowed: -1000 <= metres <= 1000 (finite)"
        )));
    }
    let max_swing_rad = swing_deg.to_radians();
    let distance_m = target_m - start_m;
    let optimum = optimal::time_optimal(config, LimitPlant::Simulated, distance_m, max_swing_rad)?;
    let mut tracking = config.control.tracking;
    tracking.planner.max_swing_rad = max_swing_rad;
    let path = tracking
        .path_limits()
        .map_err(|e| Failure::Input(format!("control.planner: {e}")))?;
    let planned_swing_rad = max_swing_rad - tracking.planner.swing_margin_rad;
    let report = LimitReport {
        start_m,
        target_m,
        distance_m,
        max_swing_rad,
        max_force_n: config.control.max_force_n,
        time_optimal_s: optimum.time_s,
        swing_bound_s: optimum.swing_bound_s,
        planned_path_s: path.move_duration_s(distance_m),
        planned_swing_rad,
        ramp_s: path.ramp_s,
        largest_swing_of_the_optimum_rad: optimum.max_swing_rad,
        lp_solves: optimum.lp_solves,
    };
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&report).map_err(Failure::runtime)?
        );
        return Ok(());
    }
    let p = &config.plant;
    println!(
        "move {start_m:.3} m -> {target_m:.3} m ({:.3} m), |theta| <= {swing_deg} deg, |u| <= {} N",
        distance_m.abs(),
        config.control.max_force_n
    );
    println!(
        "plant: M = {} kg, m_p = {} kg, l = {} m, g = {} m/s^2, f1 = {} N, v = {} m/s, f2 = {} N s^2/m^2; config {}\n",
        p.params.trolley_mass_kg,
        p.params.payload_mass_kg,
        p.params.rope_length_m,
        p.params.gravity_m_per_s2,
        p.friction.coulomb_n,
        p.friction.coulomb_velocity_m_per_s,
        p.friction.quadratic_n_s2_per_m2,
        config.source_name
    );
    let rows = [
        (
            "minimum time T_opt (nonlinear plant, friction, numerical)".to_string(),
            format!("{:.3} s", report.time_optimal_s),
        ),
        (
            "bound 2 sqrt(D / (g tan theta_max))".to_string(),
            format!("{:.3} s", report.swing_bound_s),
        ),
        (
            format!(
                "planned-tracking's path ({:.2} deg, ramps of {:.3} s)",
                planned_swing_rad.to_degrees(),
                report.ramp_s
            ),
            format!(
                "{:.3} s  ({:.3} x T_opt)",
                report.planned_path_s,
                report.planned_path_s / report.time_optimal_s
            ),
        ),
    ];
    let width = rows.iter().map(|(k, _)| k.len()).max().unwrap_or(0);
    for (k, v) in rows {
        println!("  {k:width$}  {v}");
    }
    Ok(())
}
