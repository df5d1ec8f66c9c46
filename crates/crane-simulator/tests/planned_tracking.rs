//! The bar of `planned-tracking` on the default simulated rig (quantised sensors,
//! estimated velocities, friction f1 = 1 N): moves at the physical limit that settle,
//! on the nominal plant and on plants the controller is not told of, and the payload
//! kick of the paper's Experiment 2. Every figure is scored on the true state.

use crane_config::{Config, ControllerKind};
use crane_control::Setpoint;
use crane_metrics::Metrics;
use crane_plant::Disturbance;
use crane_simulator::{SimulatedCrane, TickRecord, run_closed_loop};

const DEG: f64 = std::f64::consts::PI / 180.0;

struct Run {
    metrics: Metrics,
    /// Ticks whose weighted tracking error reached the funnel's edge.
    funnel_left: u64,
    /// Largest |s| / rho.
    worst_funnel_ratio: f64,
    /// Largest change of the applied force from one tick to the next, N.
    largest_force_step_n: f64,
    records: Vec<TickRecord>,
}

fn run_with(
    edit: impl Fn(&mut Config),
    target: f64,
    seconds: f64,
    mid_move: Option<(f64, f64)>,
) -> Run {
    let mut cfg = Config::default_sim();
    cfg.control.kind = ControllerKind::PlannedTracking;
    edit(&mut cfg);
    let mut crane = SimulatedCrane::new(cfg.plant_model(), cfg.plant.initial, &cfg.sensors);
    let mut ctl = cfg.control.build("test").expect("design");
    let ticks = (seconds / cfg.control.period_s).round() as u64;
    let mut records = Vec::with_capacity(ticks as usize);
    let split = mid_move.map_or(ticks, |(t, _)| (t / cfg.control.period_s).round() as u64);
    let mut scored = |r: &TickRecord| records.push(*r);
    let first = run_closed_loop(
        &mut crane,
        &mut ctl,
        Setpoint { target_m: target },
        split,
        cfg.metrics.spec,
        &mut scored,
    );
    let metrics = match mid_move {
        None => first,
        Some((_, second_target)) => {
            run_closed_loop(
                &mut crane,
                &mut ctl,
                Setpoint {
                    target_m: second_target,
                },
                ticks - split,
                cfg.metrics.spec,
                &mut scored,
            );
            // Score the whole record against the final target.
            let mut acc = crane_metrics::MetricsAccumulator::new(
                cfg.metrics.spec,
                second_target,
                cfg.control.period_s,
            );
            records.iter().for_each(|r| acc.push(&r.metric_sample()));
            acc.finish()
        }
    };
    let mut funnel_left = 0;
    let mut worst_funnel_ratio: f64 = 0.0;
    let mut largest_force_step_n: f64 = 0.0;
    for w in records.windows(2) {
        let d = &w[1].command.diagnostics;
        funnel_left += u64::from(d.envelope_lost);
        worst_funnel_ratio = worst_funnel_ratio.max(d.sliding_surface.abs() / d.performance_bound);
        largest_force_step_n =
            largest_force_step_n.max((w[1].command.force_n - w[0].command.force_n).abs());
    }
    Run {
        metrics,
        funnel_left,
        worst_funnel_ratio,
        largest_force_step_n,
        records,
    }
}

fn run(edit: impl Fn(&mut Config), target: f64) -> Run {
    run_with(edit, target, 6.0, None)
}

fn describe(label: &str, target: f64, r: &Run) -> String {
    let m = &r.metrics;
    format!(
        "{label} to {target} m: settled {:?} s, max swing {:.3} deg, final error {:.3} mm, peak {:.2} N, \
         funnel left {} ticks (worst |s|/rho {:.2})",
        m.settled_time_s,
        m.max_swing_rad / DEG,
        m.final_position_error_m * 1e3,
        m.peak_force_n,
        r.funnel_left,
        r.worst_funnel_ratio
    )
}

type Edit = Box<dyn Fn(&mut Config)>;

/// The robustness set of the issue: each alone, none told to the controller.
fn robustness_cases() -> Vec<(&'static str, Edit)> {
    vec![
        (
            "payload mass -30%",
            Box::new(|c: &mut Config| c.plant.params.payload_mass_kg *= 0.7),
        ),
        (
            "payload mass +30%",
            Box::new(|c: &mut Config| c.plant.params.payload_mass_kg *= 1.3),
        ),
        (
            "trolley mass -30%",
            Box::new(|c: &mut Config| c.plant.params.trolley_mass_kg *= 0.7),
        ),
        (
            "trolley mass +30%",
            Box::new(|c: &mut Config| c.plant.params.trolley_mass_kg *= 1.3),
        ),
        (
            "f1 = 4.4 N",
            Box::new(|c: &mut Config| c.plant.friction.coulomb_n = 4.4),
        ),
        (
            "sensor noise",
            Box::new(|c: &mut Config| {
                c.sensors.position_noise_std_m = 2e-5;
                c.sensors.angle_noise_std_rad = 5e-4;
            }),
        ),
    ]
}

#[test]
fn nominal_moves_settle_near_the_physical_limit() {
    for (target, settle_bar) in [(0.3, 2.25), (0.4, 2.60)] {
        let r = run(|_| {}, target);
        let m = &r.metrics;
        let what = describe("nominal", target, &r);
        println!("{what}");
        assert!(m.max_swing_rad <= 1.69 * DEG, "{what}");
        assert!(m.settled_time_s.is_some_and(|t| t <= settle_bar), "{what}");
        assert!(m.final_position_error_m <= 0.5e-3, "{what}");
        assert!(m.peak_force_n <= 15.0, "{what}");
        assert!(m.swing_last_second_rad <= 0.03 * DEG, "{what}");
        assert_eq!(r.funnel_left, 0, "{what}");
    }
}

#[test]
fn moves_settle_on_plants_the_controller_is_not_told_of() {
    for (label, edit) in robustness_cases() {
        for (target, settle_bar) in [(0.3, 2.30), (0.4, 2.65)] {
            let r = run(&edit, target);
            let m = &r.metrics;
            let what = describe(label, target, &r);
            println!("{what}");
            assert!(m.max_swing_rad <= 1.75 * DEG, "{what}");
            assert!(m.settled_time_s.is_some_and(|t| t <= settle_bar), "{what}");
            assert!(m.final_position_error_m <= 1e-3, "{what}");
            assert_eq!(r.funnel_left, 0, "{what}");
        }
    }
}

#[test]
fn a_payload_kick_is_damped_and_the_trolley_returns() {
    let kick_s = 4.0;
    let r = run_with(
        |c| {
            c.plant.disturbance = Disturbance::PayloadKick {
                time_s: kick_s,
                delta_omega_rad_per_s: 0.3,
            }
        },
        0.4,
        10.0,
        None,
    );
    let peak = r
        .records
        .iter()
        .map(|t| t.truth.theta_rad.abs())
        .fold(0.0, f64::max);
    let last_above = |f: &dyn Fn(&TickRecord) -> bool| {
        r.records
            .iter()
            .filter(|t| f(t))
            .map(|t| t.t_s)
            .fold(f64::NEG_INFINITY, f64::max)
    };
    let swing_until = last_above(&|t| t.truth.theta_rad.abs() > 0.2 * DEG) - kick_s;
    let position_until = last_above(&|t| (t.truth.x_m - 0.4).abs() > 3e-3) - kick_s;
    let what = format!(
        "kick: peak swing {:.2} deg, swing above 0.2 deg until {swing_until:.3} s after, \
         outside 3 mm until {position_until:.3} s after; {}",
        peak / DEG,
        describe("kick", 0.4, &r)
    );
    println!("{what}");
    assert!(peak <= 6.0 * DEG, "{what}");
    assert!(swing_until <= 1.5, "{what}");
    assert!(position_until <= 2.0, "{what}");
    assert!(r.metrics.settled_time_s.is_some(), "{what}");
}

#[test]
fn a_new_set_point_mid_move_replans_without_a_jump_in_force() {
    // Reverse at 1.2 s, at full speed, from 0.4 m to 0.1 m; shorten a move; a tiny move.
    for (first, at, second) in [
        (0.4, 1.2, 0.1),
        (0.4, 0.9, 0.25),
        (0.3, 0.5, 0.5),
        (0.02, 0.3, 0.0),
    ] {
        let steady = run(|_| {}, first);
        let r = run_with(|_| {}, first, 7.0, Some((at, second)));
        let what = format!(
            "{first} m, then {second} m at {at} s: largest force step {:.3} N (steady move {:.3} N); {}",
            r.largest_force_step_n,
            steady.largest_force_step_n,
            describe("re-planned", second, &r)
        );
        println!("{what}");
        // No jump: the force moves by no more per tick than in an undisturbed move.
        assert!(
            r.largest_force_step_n <= 1.5 * steady.largest_force_step_n.max(0.5),
            "{what}"
        );
        assert!(r.metrics.settled_time_s.is_some(), "{what}");
        assert!(r.metrics.final_position_error_m <= 0.5e-3, "{what}");
        assert!(r.metrics.max_swing_rad <= 1.75 * DEG, "{what}");
    }
}

#[test]
fn moves_in_both_directions_over_the_rail_are_mirror_images() {
    let forward = run_with(|c| c.plant.initial.x_m = 0.0, 0.5, 6.0, None);
    let backward = run_with(|c| c.plant.initial.x_m = 0.5, 0.0, 6.0, None);
    let (f, b) = (&forward.metrics, &backward.metrics);
    println!(
        "{}\n{}",
        describe("forward", 0.5, &forward),
        describe("backward", 0.0, &backward)
    );
    let (tf, tb) = (
        f.settled_time_s.expect("forward settles"),
        b.settled_time_s.expect("backward settles"),
    );
    assert!((tf - tb).abs() < 0.02, "{tf} vs {tb}");
    assert!((f.max_swing_rad - b.max_swing_rad).abs() < 0.02 * DEG);
}
