//! Benchmarks of the per-tick work and of a whole offline run.
//!
//! `cargo bench --bench control_loop`. Targets on the 2-core development VM: a
//! baseline controller step under 1 µs, an adaptive or a planned-tracking step under
//! 2 µs, a re-plan (the planner's worst case: a short move, whose level is found by
//! bisection) well inside a tick, a 10 s closed-loop run (10 000 ticks: plant, sensors,
//! the default planned-tracking, metrics) under 20 ms. Measured on 2026-12-16: LQR step
//! 65 ns, SMC 118 ns, the paper's adaptive law 188 ns, planned-tracking mid-move 587 ns;
//! a plan from rest 130 ns, a re-plan mid-move 1.18 us, a short move's bisection 0.83 us,
//! evaluating the path 49 ns; the 10 s run 16.7 ms.

use crane_config::Config;
use crane_control::Setpoint;
use crane_control::planner::{PathLimits, SwingPlanner};
use crane_plant::State;
use crane_simulator::{SimulatedCrane, run_closed_loop};
use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let config = Config::default_sim();
    let defaults = config.plant_model();
    // The plant step as the issue states it: RK4 with 10 sub-steps per 1 ms period.
    let plant = crane_plant::Plant::new(
        defaults.params,
        defaults.friction,
        defaults.disturbance,
        defaults.period_s(),
        10,
    );
    let moving = State {
        x_m: 0.1,
        v_m_per_s: 0.2,
        theta_rad: 0.03,
        omega_rad_per_s: -0.1,
    };
    let setpoint = Setpoint { target_m: 0.4 };

    c.bench_function("plant_step_rk4_10_substeps", |b| {
        b.iter(|| plant.advance(black_box(moving), black_box(1.0), black_box(2.0)))
    });

    for (name, kind, ff) in [
        ("lqr_step", "lqr", true),
        ("smc_step", "smc", true),
        ("adaptive_step", "adaptive", false),
    ] {
        // (planned-tracking has its own benchmark below, from a state mid-move.)
        let mut layer = toml::Table::new();
        let mut control = toml::Table::new();
        control.insert("controller".into(), kind.into());
        control.insert("friction_feedforward".into(), ff.into());
        layer.insert("control".into(), toml::Value::Table(control));
        let cfg = config.with_overrides(layer, "bench").expect("valid");
        let mut ctl = cfg.control.build("bench").expect("design");
        // Steps from the same state: the adaptive laws advance their clock and
        // estimates each call, as they do in the loop.
        c.bench_function(name, |b| {
            b.iter(|| ctl.step(black_box(&moving), black_box(&setpoint)))
        });
        ctl.reset();
    }

    // planned-tracking mid-move: the law as it is 0.8 s into a 0.4 m move (observer,
    // reference from the planned steps, funnel), cloned for every step so each measured
    // step is one from that state.
    let mut mid_move = config.control.build("bench").expect("design");
    let mut crane = SimulatedCrane::new(defaults, config.plant.initial, &config.sensors);
    run_closed_loop(
        &mut crane,
        &mut mid_move,
        setpoint,
        800,
        config.metrics.spec,
        |_| {},
    );
    let measured = crane.sample().estimate;
    c.bench_function("planned_tracking_step_mid_move", |b| {
        b.iter_batched(
            || mid_move.clone(),
            |mut ctl| ctl.step(black_box(&measured), black_box(&setpoint)),
            BatchSize::SmallInput,
        )
    });

    // The planner: a plan from rest (closed form), a re-plan mid-move, and a short move
    // (whose level is found by a 60-step bisection: the planner's longest path), and
    // evaluating the path with a full step list.
    let limits = PathLimits {
        max_accel_m_per_s2: 9.8 * 1.65_f64.to_radians().tan(),
        max_speed_m_per_s: 1.0,
        ramp_s: 0.15,
    };
    let at_rest = SwingPlanner::new(limits, 0.0, 0.0);
    let mut moving = at_rest.clone();
    moving.plan(0.0, 0.4);
    moving.fold(0.62);
    for (name, start, t, target) in [
        ("planner_plan_from_rest", &at_rest, 0.0, 0.4),
        ("planner_replan_mid_move", &moving, 0.62, 0.1),
        ("planner_plan_short_move_bisection", &at_rest, 0.0, 0.005),
    ] {
        c.bench_function(name, |b| {
            b.iter_batched(
                || start.clone(),
                |mut p| {
                    p.plan(black_box(t), black_box(target));
                    p
                },
                BatchSize::SmallInput,
            )
        });
    }
    moving.plan(0.62, 0.1);
    c.bench_function("planner_evaluate", |b| b.iter(|| moving.at(black_box(0.7))));

    // The whole offline run as `cranectl sim` does it: the default configuration
    // (planned-tracking, RK4 sub-steps from config/sim.toml), sensors, metrics.
    let mut ctl = config.control.build("bench").expect("design");
    c.bench_function("closed_loop_10s_default_config", |b| {
        b.iter(|| {
            let mut crane = SimulatedCrane::new(defaults, config.plant.initial, &config.sensors);
            ctl.reset();
            run_closed_loop(
                &mut crane,
                &mut ctl,
                setpoint,
                10_000,
                config.metrics.spec,
                |_| {},
            )
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
