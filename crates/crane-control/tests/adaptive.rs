//! Checks of the corrected eq. (18)-(22) and of the adaptive law's behaviour at the edge
//! of its domain.

use crane_control::funnel::Funnel;
use crane_control::planner::PathPoint;
use crane_control::{
    Adaptive, AdaptiveFunnels, AdaptiveGains, AdaptiveParams, AdaptiveStart, Controller,
    ErrorDynamics, FilterStart, Setpoint,
};
use crane_plant::transform::{Eq14Terms, RopeGeometry};
use crane_plant::{CraneParams, Disturbance, Friction, Plant, State};
use proptest::prelude::*;

const P: CraneParams = CraneParams::PAPER;
const FRICTION: Friction = Friction {
    coulomb_n: 1.0,
    coulomb_velocity_m_per_s: 0.01,
    quadratic_n_s2_per_m2: -0.5,
};
const KAPPA0: f64 = 0.6;
const KAPPA_INF: f64 = 0.1;
const RATE: f64 = 0.4;

fn kappa(t: f64) -> (f64, f64) {
    let d = (-RATE * t).exp();
    (
        (KAPPA0 - KAPPA_INF) * d + KAPPA_INF,
        -RATE * (KAPPA0 - KAPPA_INF) * d,
    )
}

fn funnels() -> [Funnel; 3] {
    let x4 = RopeGeometry::from(&P).x4_bound();
    [
        Funnel::new(1.5, 2.0),
        Funnel::new(2.5, 1.8),
        Funnel::new(x4, x4),
    ]
}

fn at(s: &State, t: f64, target: f64) -> Option<ErrorDynamics> {
    let (k, kd) = kappa(t);
    let reference = PathPoint {
        p: target,
        ..PathPoint::default()
    };
    ErrorDynamics::at(&(&P).into(), &funnels(), s, &reference, k, kd)
}

proptest! {
    // Many random states fall outside the funnels and are skipped: allow for that.
    #![proptest_config(ProptestConfig { max_global_rejects: 1_000_000, ..ProptestConfig::default() })]

    /// Eq. (22) as corrected: e-dot from central differences of e(t) along the plant
    /// equals the right-hand side with gamma_i, lambda_i computed by `ErrorDynamics`.
    #[test]
    fn eq22_matches_finite_differences_along_the_plant(
        x in -0.5..0.5_f64, v in -0.3..0.3_f64, th in -0.08..0.08_f64, w in -0.3..0.3_f64,
        u in -5.0..5.0_f64, t in 0.0..5.0_f64,
    ) {
        let target = 0.3;
        let s = State { x_m: x, v_m_per_s: v, theta_rad: th, omega_rad_per_s: w };
        let now = at(&s, t, target);
        prop_assume!(now.is_some());
        let now = now.expect("assumed");
        // Well inside the funnels: at their edges e-dot grows without bound and a
        // finite difference cannot resolve it.
        prop_assume!(now.e.iter().all(|e| e.abs() < 3.0));
        let h = 1e-6;
        let step = |dt: f64| Plant::new(P, FRICTION, Disturbance::None, dt, 1).advance(s, t, u);
        let (fwd, back) = (at(&step(h), t + h, target), at(&step(-h), t - h, target));
        prop_assume!(fwd.is_some() && back.is_some());
        let (fwd, back) = (fwd.expect("assumed"), back.expect("assumed"));
        let rate = |i: usize| (fwd.e[i] - back.e[i]) / (2.0 * h);
        let [e1, e2, e3, e4] = now.e;
        let [g1, g2, g3, _] = now.gamma;
        let [l1, l2, l3] = now.lambda;
        let x4_dot = Eq14Terms::at(&P, &FRICTION, &s, 0.0).x4_dot(u);
        let close = |a: f64, b: f64, what: &str| {
            assert!((a - b).abs() <= 1e-5 * (1.0 + b.abs()), "{what}: finite difference {a}, eq. (22) {b}");
        };
        close(rate(0), g1 * e2 - l1 * e1, "e1-dot = gamma1 e2 - lambda1 e1");
        close(rate(1), g2 * e3, "e2-dot = gamma2 e3");
        close(rate(2), g3 * e4 - l2 * e3, "e3-dot = gamma3 e4 - lambda2 e3");
        close(rate(3), l3 * x4_dot, "e4-dot = lambda3 x4-dot");
    }

    /// Outside the transforms' domain (funnel left, |theta| >= pi/2, non-finite input) the
    /// law reports the lost envelope and outputs zero force, never NaN.
    #[test]
    fn outside_the_domain_the_force_is_zero_and_the_loss_reported(
        x in -5.0..5.0_f64, v in -5.0..5.0_f64, th in -3.2..3.2_f64, w in -20.0..20.0_f64,
        nan in 0..5_usize,
    ) {
        let mut s = State { x_m: x, v_m_per_s: v, theta_rad: th, omega_rad_per_s: w };
        match nan {
            1 => s.x_m = f64::NAN,
            2 => s.theta_rad = f64::INFINITY,
            3 => s.omega_rad_per_s = f64::NAN,
            _ => {}
        }
        let mut law = Adaptive::new(params(), 0.001).expect("valid");
        for _ in 0..3 {
            let out = law.step(&s, &Setpoint { target_m: 0.3 });
            prop_assert!(out.force_n.is_finite());
            let inside = at(&s, 0.0, 0.3).is_some();
            if !inside {
                prop_assert!(out.diagnostics.envelope_lost);
                prop_assert_eq!(out.force_n, 0.0);
            }
        }
    }
}

fn params() -> AdaptiveParams {
    AdaptiveParams {
        rope: (&P).into(),
        gains: AdaptiveGains::PAPER,
        funnels: AdaptiveFunnels {
            kappa0: KAPPA0,
            kappa_inf: KAPPA_INF,
            kappa_rate_per_s: RATE,
            s1: [1.5, 2.0],
            s2: [2.5, 1.8],
            x4_fraction: 1.0,
        },
        start: AdaptiveStart {
            theta_hat: 0.0,
            d_hat: 0.0,
            p_hat: 0.2,
            filters: FilterStart::Steady,
        },
    }
}

#[test]
fn the_printed_lambda2_is_off_by_the_factor_s3_over_e4() {
    // Printed: lambda2 = gamma3 kappa-dot S2(e3)/e3, and gamma3 carries S3(e4)/e4.
    let s = State {
        x_m: 0.1,
        v_m_per_s: 0.1,
        theta_rad: 0.02,
        omega_rad_per_s: 0.1,
    };
    let (k, kd) = kappa(1.0);
    let d = at(&s, 1.0, 0.3).expect("inside");
    let f = funnels();
    let printed = d.gamma[2] * kd * f[1].s_over_x(d.e[2]);
    let ratio = printed / d.lambda[1];
    assert!((ratio - f[2].s_over_x(d.e[3])).abs() < 1e-9);
    assert!(
        ratio > 30.0,
        "the printed form is about sqrt(g^3/l) = 34 times too large: {ratio}"
    );
    let _ = k;
}

#[test]
fn s_over_e_not_s_over_epsilon() {
    // The printed S(epsilon_i)/epsilon_i would use the filter constant 0.08 instead of e_i.
    let f = Funnel::new(1.5, 2.0);
    let (e, eps) = (0.9, 0.08);
    assert!((f.s_over_x(e) - f.s_over_x(eps)).abs() > 0.05);
}

#[test]
fn filters_started_steady_make_the_first_y_zero() {
    // With alpha_f(0) = alpha(0)/gamma(0), z2(0) = e2(0) - alpha1(0)/gamma1(0): the law's
    // first output is the same whatever the filter state was before a reset.
    let mut a = Adaptive::new(params(), 0.001).expect("valid");
    let s = State::REST;
    let first = a.step(&s, &Setpoint { target_m: 0.3 });
    a.reset();
    let again = a.step(&s, &Setpoint { target_m: 0.3 });
    assert_eq!(first, again);
    assert!(first.force_n.is_finite() && first.force_n != 0.0);
}

#[test]
fn the_law_reads_only_the_rope_geometry() {
    // Two crane models with the same l and g but different masses give the same params.
    let heavy = CraneParams {
        trolley_mass_kg: 10.0,
        payload_mass_kg: 5.0,
        ..P
    };
    assert_eq!(RopeGeometry::from(&heavy), RopeGeometry::from(&P));
}
