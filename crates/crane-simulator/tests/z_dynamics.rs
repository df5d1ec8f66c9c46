//! The z-dynamics of the closed loop, eq. (24)-(35): along a closed-loop run of the
//! paper's law (ideal sensors, so the law sees the true state), the rates of the
//! published `z_i` match
//!
//! ```text
//! z1-dot = gamma1 e2 - lambda1 e1
//! z2-dot = gamma2 e3 - alpha_{1,f}-dot                  (28)
//! z3-dot = gamma3 e4 - lambda2 e3 - alpha_{2,f}-dot     (32)
//! z4-dot = lambda3 x4-dot - alpha_{3,f}-dot             (35)
//! ```
//!
//! with `alpha_{i,f} = e_{i+1} - z_{i+1}` (24), `alpha_{i,f}-dot = (alpha_i/gamma_i -
//! alpha_{i,f})/epsilon_i` (23) and the virtual controls `alpha_1..3` rebuilt from the
//! published `z` and the gains: a check that the law implements the design it documents.

use crane_config::{Config, ControllerKind};
use crane_control::funnel::Funnel;
use crane_control::planner::PathPoint;
use crane_control::{ErrorDynamics, Setpoint};
use crane_plant::State;
use crane_plant::transform::{Eq14Terms, RopeGeometry};
use crane_simulator::SimulatedCrane;

#[test]
fn closed_loop_z_rates_match_eq_28_to_35() {
    let mut cfg = Config::default_sim();
    cfg.control.kind = ControllerKind::Adaptive;
    cfg.sensors.ideal = true;
    let p = cfg.control.adaptive;
    let mut crane = SimulatedCrane::new(cfg.plant_model(), cfg.plant.initial, &cfg.sensors);
    let mut ctl = cfg.control.build("test").expect("design");
    let target = 0.3;
    let period = cfg.control.period_s;
    let rope = RopeGeometry::from(&cfg.plant.params);
    let x4_max = p.funnels.x4_fraction * rope.x4_bound();
    let funnels = [
        Funnel::new(p.funnels.s1[0], p.funnels.s1[1]),
        Funnel::new(p.funnels.s2[0], p.funnels.s2[1]),
        Funnel::new(x4_max, x4_max),
    ];
    let kappa = |t: f64| {
        let d = (-p.funnels.kappa_rate_per_s * t).exp();
        let span = p.funnels.kappa0 - p.funnels.kappa_inf;
        (
            span * d + p.funnels.kappa_inf,
            -p.funnels.kappa_rate_per_s * span * d,
        )
    };
    let mut log: Vec<(State, [f64; 4], f64)> = Vec::new();
    for _ in 0..3000 {
        let m = crane.sample();
        let cmd = ctl.step(&m.estimate, &Setpoint { target_m: target });
        // The force may saturate at first: the z-dynamics hold for the force applied.
        assert!(!cmd.diagnostics.envelope_lost);
        log.push((crane.state(), cmd.diagnostics.errors, cmd.force_n));
        crane.advance(cmd.force_n);
    }
    let [k1, k2, k3, _] = p.gains.k;
    let [eps1, eps2, eps3] = p.gains.filter_eps_s;
    let mut checked = 0;
    // Skip the first ticks (the filters start in equilibrium, the rates jump there).
    for k in 50..log.len() - 1 {
        let t = k as f64 * period;
        let (s, z, u) = log[k];
        let (kap, kap_dot) = kappa(t);
        let reference = PathPoint {
            p: target,
            ..PathPoint::default()
        };
        let d = ErrorDynamics::at(&rope, &funnels, &s, &reference, kap, kap_dot).expect("inside");
        let [e1, e2, e3, e4] = d.e;
        let [g1, g2, g3, _] = d.gamma;
        let [l1, l2, l3] = d.lambda;
        let a1 = (-k1 + l1) * z[0];
        let a1f = e2 - z[1];
        let a1f_dot = (a1 / g1 - a1f) / eps1;
        let a2 = -k2 * z[1] - g1 * z[0] + a1f_dot;
        let a2f = e3 - z[2];
        let a2f_dot = (a2 / g2 - a2f) / eps2;
        let a3 = -k3 * z[2] - g2 * z[1] + l2 * e3 + a2f_dot;
        let a3f = e4 - z[3];
        let a3f_dot = (a3 / g3 - a3f) / eps3;
        let x4_dot = Eq14Terms::at(&cfg.plant.params, &cfg.plant.friction, &s, 0.0).x4_dot(u);
        let predicted = [
            g1 * e2 - l1 * e1,
            g2 * e3 - a1f_dot,
            g3 * e4 - l2 * e3 - a2f_dot,
            l3 * x4_dot - a3f_dot,
        ];
        let next = log[k + 1].1;
        for i in 0..4 {
            // Forward difference over one tick: the force is held over it, the filter
            // states move exactly, the rest is smooth: first-order agreement in T.
            let rate = (next[i] - z[i]) / period;
            let scale = predicted[i].abs().max(1.0);
            assert!(
                (rate - predicted[i]).abs() < 0.05 * scale,
                "tick {k}, z{}: rate {rate}, eq. (28)-(35) {}",
                i + 1,
                predicted[i]
            );
        }
        checked += 1;
    }
    assert!(checked > 2000);
}
