//! Closed-loop behaviour of the paper's adaptive controller on the default simulated rig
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
fn the_experiment_2_kick_takes_the_paper_law_out_of_its_funnels() {
    let kick = |c: &mut Config| {
        c.plant.disturbance = crane_plant::Disturbance::PayloadKick {
            time_s: 4.0,
            delta_omega_rad_per_s: 0.3,
        }
    };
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
