//! Closed-loop behaviour of the adaptive controllers on the default simulated rig
//! (quantised sensors, estimated velocities, friction f1 = 1 N, parameters unknown to
//! the controller).

use crane_config::{Config, ControllerKind};
use crane_control::Setpoint;
use crane_metrics::Metrics;
use crane_simulator::{SimulatedCrane, run_closed_loop};

struct Run {
    metrics: Metrics,
    lost_ticks: u64,
    max_abs_x4: f64,
    finite: bool,
}

fn run(kind: ControllerKind, edit: impl Fn(&mut Config), target: f64, seconds: f64) -> Run {
    let mut cfg = Config::default_sim();
    cfg.control.kind = kind;
    edit(&mut cfg);
    let mut crane = SimulatedCrane::new(cfg.plant_model(), cfg.plant.initial, &cfg.sensors);
    let mut ctl = cfg.control.build("test").expect("design");
    let g = cfg.plant.params.gravity_m_per_s2;
    let (mut lost_ticks, mut max_abs_x4, mut finite) = (0, 0.0_f64, true);
    let metrics = run_closed_loop(
        &mut crane,
        &mut ctl,
        Setpoint { target_m: target },
        (seconds / cfg.control.period_s) as u64,
        cfg.metrics.spec,
        |r| {
            lost_ticks += u64::from(r.command.diagnostics.envelope_lost);
            finite &= r.command.force_n.is_finite();
            let c = r.truth.theta_rad.cos();
            max_abs_x4 = max_abs_x4.max((g * r.truth.omega_rad_per_s / (c * c)).abs());
        },
    );
    Run {
        metrics,
        lost_ticks,
        max_abs_x4,
        finite,
    }
}

#[test]
fn paper_variant_reaches_the_target_within_its_funnels() {
    let r = run(ControllerKind::Adaptive, |_| {}, 0.4, 12.0);
    let m = r.metrics;
    eprintln!(
        "adaptive: {m:?}, lost {}, max |x4| {}",
        r.lost_ticks, r.max_abs_x4
    );
    assert!(r.finite);
    assert_eq!(r.lost_ticks, 0, "the state stayed inside the funnels");
    assert!(m.transport_time_s.is_some(), "arrived: {m:?}");
    assert!(m.final_position_error_m < 0.003);
    // Eq. (17): |x4| below sqrt(g^3/l) = 34.3.
    assert!(r.max_abs_x4 < 34.3);
}

#[test]
fn plus_variant_is_faster_than_the_paper_variant() {
    let paper = run(ControllerKind::Adaptive, |_| {}, 0.4, 12.0).metrics;
    let plus = run(ControllerKind::AdaptivePlus, |_| {}, 0.4, 12.0);
    let m = plus.metrics;
    eprintln!(
        "adaptive-plus: {m:?}, lost {}, max |x4| {}",
        plus.lost_ticks, plus.max_abs_x4
    );
    assert!(plus.finite);
    let (tp, tq) = (
        paper.transport_time_s.expect("paper arrives"),
        m.transport_time_s.expect("plus arrives"),
    );
    assert!(tq < tp, "plus {tq} s, paper {tp} s");
    assert!(m.final_position_error_m < 0.003);
    assert!(plus.max_abs_x4 < 34.3);
}
