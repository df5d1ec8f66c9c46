//! Closed-loop behaviour of the adaptive controllers on the default simulated rig
//! (quantised sensors, estimated velocities, friction f1 = 1 N, parameters unknown to
//! the controller).

use crane_config::{Config, ControllerKind};
use crane_control::Setpoint;
use crane_metrics::{MetricSample, Metrics, PerformanceEnvelope};
use crane_simulator::{SimulatedCrane, run_closed_loop};

/// The eq. (15) envelope `adaptive-plus` is claimed to keep on every plant below: the
/// paper's rate `alpha = 0.4`, with `x0 = 0.5 m`, `beta_x = 3 mm`, `theta0 = 5 deg`,
/// `beta_theta = 0.3 deg` (the paper's `theta0 = 2 deg`, `beta = 0.05` are not kept).
const CLAIMED: PerformanceEnvelope = PerformanceEnvelope {
    alpha_per_s: 0.4,
    x0_m: 0.5,
    beta_x_m: 0.003,
    theta0_rad: 5.0 * std::f64::consts::PI / 180.0,
    beta_theta_rad: 0.3 * std::f64::consts::PI / 180.0,
};

struct Run {
    metrics: Metrics,
    /// Samples outside the claimed eq. (15) envelope, and outside the paper's.
    outside_claimed: u64,
    outside_paper: u64,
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
    let (mut outside_claimed, mut outside_paper) = (0, 0);
    let metrics = run_closed_loop(
        &mut crane,
        &mut ctl,
        Setpoint { target_m: target },
        (seconds / cfg.control.period_s) as u64,
        cfg.metrics.spec,
        |r| {
            lost_ticks += u64::from(r.command.diagnostics.envelope_lost);
            let sample = MetricSample {
                t_s: r.t_s,
                x_m: r.truth.x_m,
                theta_rad: r.truth.theta_rad,
                force_n: r.command.force_n,
            };
            outside_claimed += u64::from(!CLAIMED.contains(&sample, target));
            outside_paper += u64::from(!PerformanceEnvelope::PAPER.contains(&sample, target));
            finite &= r.command.force_n.is_finite();
            let c = r.truth.theta_rad.cos();
            max_abs_x4 = max_abs_x4.max((g * r.truth.omega_rad_per_s / (c * c)).abs());
        },
    );
    Run {
        metrics,
        outside_claimed,
        outside_paper,
        lost_ticks,
        max_abs_x4,
        finite,
    }
}

/// The plants of the issue, none of which the controllers know: nominal, `M` and `m_p`
/// each at -30 % and +30 %, and the high-friction rail.
type PlantEdit = Box<dyn Fn(&mut Config)>;

fn plants() -> Vec<(&'static str, PlantEdit)> {
    vec![
        ("nominal", Box::new(|_: &mut Config| {})),
        (
            "M -30%",
            Box::new(|c: &mut Config| c.plant.params.trolley_mass_kg *= 0.7),
        ),
        (
            "M +30%",
            Box::new(|c: &mut Config| c.plant.params.trolley_mass_kg *= 1.3),
        ),
        (
            "m_p -30%",
            Box::new(|c: &mut Config| c.plant.params.payload_mass_kg *= 0.7),
        ),
        (
            "m_p +30%",
            Box::new(|c: &mut Config| c.plant.params.payload_mass_kg *= 1.3),
        ),
        (
            "f1 = 4.4 N",
            Box::new(|c: &mut Config| c.plant.friction.coulomb_n = 4.4),
        ),
    ]
}

fn assert_arrives(kind: ControllerKind, label: &str, r: &Run) {
    let m = &r.metrics;
    eprintln!(
        "{kind} on {label}: {m:?}, lost {}, max |x4| {:.2}",
        r.lost_ticks, r.max_abs_x4
    );
    assert!(r.finite, "{kind} on {label}: non-finite force");
    assert_eq!(
        r.lost_ticks, 0,
        "{kind} on {label}: the state left the funnels"
    );
    assert!(
        m.transport_time_s.is_some(),
        "{kind} on {label}: did not arrive: {m:?}"
    );
    assert!(m.final_position_error_m < 0.003, "{kind} on {label}: {m:?}");
    // Eq. (17): |x4| below sqrt(g^3/l) = 34.3 m/s^3, so k_eta > 0 throughout.
    assert!(
        r.max_abs_x4 < 34.3,
        "{kind} on {label}: max |x4| {}",
        r.max_abs_x4
    );
}

#[test]
fn paper_variant_arrives_on_every_plant() {
    for (label, edit) in plants() {
        let r = run(ControllerKind::Adaptive, edit, 0.4, 12.0);
        assert_arrives(ControllerKind::Adaptive, label, &r);
    }
}

#[test]
fn plus_variant_arrives_on_every_plant_and_faster_than_the_paper_variant() {
    let nominal = run(ControllerKind::AdaptivePlus, |_| {}, 0.4, 12.0)
        .metrics
        .transport_time_s
        .expect("nominal arrives");
    for (label, edit) in plants() {
        let paper = run(ControllerKind::Adaptive, &edit, 0.4, 12.0).metrics;
        let plus = run(ControllerKind::AdaptivePlus, &edit, 0.4, 12.0);
        assert_arrives(ControllerKind::AdaptivePlus, label, &plus);
        let (tp, tq) = (
            paper.transport_time_s.expect("paper arrives"),
            plus.metrics.transport_time_s.expect("plus arrives"),
        );
        assert!(tq < tp, "{label}: plus {tq} s, paper {tp} s");
        // The robustness bar: within 20 % of the nominal transport time across
        // the +-30 % mass plants.
        if label.starts_with('M') || label.starts_with("m_p") {
            assert!(
                (tq - nominal).abs() <= 0.2 * nominal,
                "{label}: {tq} s against {nominal} s nominal"
            );
        }
        // Eq. (15) with the claimed envelope, over the whole run.
        assert_eq!(
            plus.outside_claimed, 0,
            "{label}: left the claimed eq. (15) envelope"
        );
        // And, honestly, not the paper's own envelope.
        assert!(
            plus.outside_paper > 0,
            "{label}: unexpectedly inside the paper's eq. (15)"
        );
        // No force bursts: well below the force limit.
        assert!(
            plus.metrics.peak_force_n < 15.0,
            "{label}: {:?}",
            plus.metrics
        );
    }
}

#[test]
fn plus_variant_survives_the_experiment_2_kick_and_the_paper_variant_does_not() {
    let kick = |c: &mut Config| {
        c.plant.disturbance = crane_plant::Disturbance::PayloadKick {
            time_s: 4.0,
            delta_omega_rad_per_s: 0.3,
        }
    };
    let plus = run(ControllerKind::AdaptivePlus, kick, 0.4, 12.0);
    assert_arrives(ControllerKind::AdaptivePlus, "kick at 4 s", &plus);
    let paper = run(ControllerKind::Adaptive, kick, 0.4, 12.0);
    eprintln!(
        "adaptive on kick: {:?}, lost {}",
        paper.metrics, paper.lost_ticks
    );
    assert!(
        paper.lost_ticks > 0,
        "the kick takes the paper's law out of its funnels"
    );
    assert!(paper.metrics.transport_time_s.is_none());
}
