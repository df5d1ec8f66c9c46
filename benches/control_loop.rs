//! Benchmarks of the per-tick work and of a whole offline run.
//!
//! `cargo bench --bench control_loop`. Targets on the 2-core development VM: a
//! baseline controller step under 1 µs, an adaptive step under 2 µs, a 10 s
//! closed-loop run (10 000 ticks) under 10 ms.

use crane_config::Config;
use crane_control::Setpoint;
use crane_plant::State;
use crane_simulator::{SimulatedCrane, run_closed_loop};
use criterion::{Criterion, criterion_group, criterion_main};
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
        ("adaptive_plus_step", "adaptive-plus", false),
    ] {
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

    // The whole offline run as `cranectl sim` does it: the default configuration
    // (RK4 sub-steps from config/sim.toml), sensors, LQR, metrics.
    let mut ctl = config.control.build("bench").expect("design");
    c.bench_function("closed_loop_10s_lqr_default_config", |b| {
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
