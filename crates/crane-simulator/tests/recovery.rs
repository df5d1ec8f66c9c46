//! The recovery law on the default simulated rig (undamped payload, quantised sensors,
//! estimated velocities, rail friction f1 = 1 N), in-process: after a trip mid-move
//! (zero force and the safe-state brake for a second) and after a payload kick beyond
//! the swing limit, the recovery law (`[control.recovery]`, limited to
//! `supervisor.recovery_max_force_n`) holds the trolley and brings the crane to rest by
//! the reset limits within a few seconds, inside the recovery's force, speed and swing
//! limits. The supervisor's side of it is crates/crane-envelope's; the whole chain over
//! the real processes is tests/faults.rs.

use crane_config::{Config, ControllerKind};
use crane_control::Setpoint;
use crane_plant::Disturbance;
use crane_simulator::SimulatedCrane;

/// What one recovery did.
#[derive(Debug)]
struct Recovery {
    /// The payload's swing amplitude as a free pendulum when the recovery began, deg.
    amplitude_at_start_deg: f64,
    /// Plant time from the recovery's start to `settle_ticks` at rest in a row, s.
    at_rest_after_s: Option<f64>,
    peak_force_n: f64,
    peak_speed_m_per_s: f64,
    peak_swing_deg: f64,
}

/// Move to 0.4 m with `planned-tracking`; at `trip_s` the output goes to its safe state
/// (zero force, brake) for `tripped_s`; then the recovery law holds where the trolley
/// stands, for up to 10 s. A non-zero `kick_rad_per_s` kicks the payload at the trip
/// (the paper's Experiment 2 disturbance).
fn recover_after(trip_s: f64, tripped_s: f64, kick_rad_per_s: f64) -> Recovery {
    let mut cfg = Config::default_sim();
    cfg.control.kind = ControllerKind::PlannedTracking;
    if kick_rad_per_s != 0.0 {
        cfg.plant.disturbance = Disturbance::PayloadKick {
            time_s: trip_s,
            delta_omega_rad_per_s: kick_rad_per_s,
        };
    }
    let limits = cfg.supervisor.recovery;
    let reset = cfg.supervisor.reset;
    let mut crane = SimulatedCrane::new(cfg.plant_model(), cfg.plant.initial, &cfg.sensors);
    let mut law = cfg.control.build("test").unwrap();
    let mut recovery = cfg
        .control
        .build_recovery("test", limits.max_force_n)
        .unwrap();
    let dt = cfg.control.period_s;
    let rail_n = crane.plant().friction.coulomb_n;
    let trip = (trip_s / dt).round() as u64;
    let begin = trip + (tripped_s / dt).round() as u64;
    let mut hold = 0.0;
    let mut r = Recovery {
        amplitude_at_start_deg: 0.0,
        at_rest_after_s: None,
        peak_force_n: 0.0,
        peak_speed_m_per_s: 0.0,
        peak_swing_deg: 0.0,
    };
    let mut at_rest_run = 0;
    for k in 0..begin + 10_000 {
        if k == trip {
            crane.plant_mut().friction.coulomb_n = rail_n + cfg.simulation.safe_state_brake_n;
        }
        let e = crane.sample().estimate;
        let force = if k < trip {
            law.step(&e, &Setpoint { target_m: 0.4 }).force_n
        } else if k < begin {
            0.0
        } else {
            if k == begin {
                crane.plant_mut().friction.coulomb_n = rail_n;
                hold = e.x_m;
                let s = crane.state();
                r.amplitude_at_start_deg = crane_envelope::Envelope::new(cfg.supervisor.limits)
                    .swing_amplitude_rad(s.theta_rad, s.omega_rad_per_s)
                    .to_degrees();
            }
            let u = recovery.step(&e, &Setpoint { target_m: hold }).force_n;
            let truth = crane.state();
            r.peak_force_n = r.peak_force_n.max(u.abs());
            r.peak_speed_m_per_s = r.peak_speed_m_per_s.max(e.v_m_per_s.abs());
            r.peak_swing_deg = r.peak_swing_deg.max(truth.theta_rad.abs().to_degrees());
            let at_rest = e.v_m_per_s.abs() <= reset.max_speed_m_per_s
                && e.theta_rad.abs() <= reset.max_swing_rad
                && e.omega_rad_per_s.abs() <= reset.max_swing_rate_rad_per_s;
            at_rest_run = if at_rest { at_rest_run + 1 } else { 0 };
            if at_rest_run == limits.settle_ticks && r.at_rest_after_s.is_none() {
                r.at_rest_after_s = Some((k - begin) as f64 * dt);
            }
            u
        };
        crane.advance(force);
    }
    r
}

#[test]
fn a_trip_mid_move_is_brought_to_rest_within_the_recovery_limits() {
    let cfg = Config::default_sim();
    let limits = cfg.supervisor.recovery;
    for trip_s in [0.6, 1.0, 1.4, 1.8, 2.2] {
        let r = recover_after(trip_s, 1.0, 0.0);
        println!("recovery after a trip at {trip_s} s: {r:?}");
        let at_rest = r.at_rest_after_s.expect("at rest");
        assert!(at_rest < 5.0, "{trip_s} s: {r:?}");
        assert!(r.peak_force_n <= limits.max_force_n, "{r:?}");
        assert!(r.peak_speed_m_per_s < limits.max_speed_m_per_s, "{r:?}");
        assert!(r.peak_swing_deg < cfg.supervisor.limits.max_swing_rad.to_degrees());
    }
}

#[test]
fn a_swing_beyond_the_limit_is_damped_without_growing() {
    let cfg = Config::default_sim();
    let limits = cfg.supervisor.recovery;
    // A kick at the trip that swings the payload beyond the 10 degree limit, where it
    // goes on swinging.
    let r = recover_after(1.0, 1.0, 0.75);
    println!("recovery after a kick: {r:?}");
    assert!(r.amplitude_at_start_deg > cfg.supervisor.limits.max_swing_rad.to_degrees());
    // The supervisor's swing limit for this recovery: the amplitude it began with, plus
    // the margin.
    let margin_deg = limits.swing_margin_rad.to_degrees();
    assert!(
        r.peak_swing_deg <= r.amplitude_at_start_deg + margin_deg,
        "{r:?}"
    );
    assert!(r.at_rest_after_s.expect("at rest") < 8.0, "{r:?}");
    assert!(r.peak_force_n <= limits.max_force_n, "{r:?}");
    assert!(r.peak_speed_m_per_s < limits.max_speed_m_per_s, "{r:?}");
}
