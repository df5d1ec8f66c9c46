//! The default RK4 sub-step count is fine enough: a closed-loop move with it matches a
//! 200-sub-step reference far below what any sensor resolves.

use crane_config::Config;
use crane_control::Setpoint;
use crane_plant::Plant;
use crane_simulator::{SimulatedCrane, run_closed_loop};

fn trajectory(cfg: &Config, substeps: u32) -> Vec<(f64, f64)> {
    let p = cfg.plant_model();
    let plant = Plant::new(p.params, p.friction, p.disturbance, p.period_s(), substeps);
    // Ideal sensors: quantisation would turn a 1e-11 m difference into a whole count
    // now and then, and hide the integration error behind it.
    let sensors = crane_sensing::SensorSpec {
        ideal: true,
        ..cfg.sensors
    };
    let mut crane = SimulatedCrane::new(plant, cfg.plant.initial, &sensors);
    let mut ctl = cfg.control.build("test").expect("design");
    let mut out = Vec::new();
    run_closed_loop(
        &mut crane,
        &mut ctl,
        Setpoint { target_m: 0.4 },
        10_000,
        cfg.metrics.spec,
        |r| out.push((r.truth.x_m, r.truth.theta_rad)),
    );
    out
}

#[test]
fn default_substeps_match_a_fine_reference() {
    let mut cfg = Config::default_sim();
    for friction_feedforward in [false, true] {
        cfg.control.friction_feedforward = friction_feedforward;
        let fine = trajectory(&cfg, 200);
        let default = trajectory(&cfg, cfg.simulation.rk4_substeps);
        let (mut dx, mut dth) = (0.0_f64, 0.0_f64);
        for (a, b) in default.iter().zip(&fine) {
            dx = dx.max((a.0 - b.0).abs());
            dth = dth.max((a.1 - b.1).abs());
        }
        // The trolley encoder resolves 1e-5 m, the angle encoder 8e-4 rad.
        assert!(
            dx < 1e-9,
            "feed-forward {friction_feedforward}: max |dx| {dx:e} m"
        );
        assert!(
            dth < 1e-9,
            "feed-forward {friction_feedforward}: max |dtheta| {dth:e} rad"
        );
    }
}
