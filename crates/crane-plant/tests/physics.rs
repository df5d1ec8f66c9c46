//! Physics checks of the plant model: conservation laws, the analytic swing frequency,
//! friction dissipation, the payload kick as a true impulse, and the eq. (13)/(14)
//! change of variables against finite differences of simulated trajectories.

use crane_plant::transform::{self, Eq14Terms};
use crane_plant::{CraneParams, Disturbance, Friction, Plant, State};
use proptest::prelude::*;

const P: CraneParams = CraneParams::PAPER;
const T: f64 = 0.001;

/// The friction of the default simulated rig (`config/sim.toml`).
const RIG_FRICTION: Friction = Friction {
    coulomb_n: 1.0,
    coulomb_velocity_m_per_s: 0.01,
    quadratic_n_s2_per_m2: -0.5,
};

fn run(
    plant: &Plant,
    mut s: State,
    seconds: f64,
    u: f64,
    mut each: impl FnMut(f64, &State),
) -> State {
    let n = (seconds / plant.period_s()).round() as usize;
    for k in 0..n {
        let t = k as f64 * plant.period_s();
        s = plant.advance(s, t, u);
        each(t + plant.period_s(), &s);
    }
    s
}

/// Horizontal momentum of trolley plus payload: `(M + m) x-dot + m l cos theta theta-dot`.
fn momentum_x(s: &State) -> f64 {
    (P.trolley_mass_kg + P.payload_mass_kg) * s.v_m_per_s
        + P.payload_mass_kg * P.rope_length_m * s.theta_rad.cos() * s.omega_rad_per_s
}

#[test]
fn energy_is_conserved_without_input_or_friction() {
    let plant = Plant::new(P, Friction::NONE, Disturbance::None, T, 10);
    let s0 = State {
        x_m: 0.1,
        v_m_per_s: 0.3,
        theta_rad: 0.4,
        omega_rad_per_s: -0.5,
    };
    let e0 = plant.energy_j(&s0);
    let mut worst = 0.0_f64;
    run(&plant, s0, 10.0, 0.0, |_, s| {
        worst = worst.max(((plant.energy_j(s) - e0) / e0).abs());
    });
    assert!(worst < 1e-6, "relative energy drift {worst:e} over 10 s");
}

#[test]
fn momentum_changes_only_by_the_external_impulse() {
    // A 2 N pulse for 0.1 s on a frictionless crane adds exactly 0.2 N s of momentum.
    let pulse = Disturbance::TrolleyPulse {
        start_s: 0.5,
        duration_s: 0.1,
        force_n: 2.0,
    };
    let plant = Plant::new(P, Friction::NONE, pulse, T, 10);
    let s0 = State {
        theta_rad: 0.2,
        ..State::REST
    };
    let s1 = run(&plant, s0, 2.0, 0.0, |_, _| {});
    let gained = momentum_x(&s1) - momentum_x(&s0);
    assert!((gained - 0.2).abs() < 1e-9, "momentum gained {gained}");
}

#[test]
fn small_angle_swing_frequency_matches_the_cart_pendulum() {
    let plant = Plant::new(P, Friction::NONE, Disturbance::None, T, 10);
    let s0 = State {
        theta_rad: 0.002,
        ..State::REST
    };
    // Times of downward zero crossings of theta, linearly interpolated.
    let mut crossings = Vec::new();
    let mut prev = (0.0, s0.theta_rad);
    run(&plant, s0, 20.0, 0.0, |t, s| {
        if prev.1 > 0.0 && s.theta_rad <= 0.0 {
            crossings.push(prev.0 + (t - prev.0) * prev.1 / (prev.1 - s.theta_rad));
        }
        prev = (t, s.theta_rad);
    });
    let n = crossings.len() - 1;
    let period = (crossings[n] - crossings[0]) / n as f64;
    let expected = 2.0 * std::f64::consts::PI / P.free_swing_frequency_rad_per_s();
    assert!(
        ((period - expected) / expected).abs() < 1e-5,
        "period {period} s, analytic {expected} s"
    );
}

#[test]
fn the_printed_friction_sign_needs_a_negative_f2() {
    // With f2 < 0, the eq. (3) quadratic term opposes motion; a positive f2 would push.
    assert!(RIG_FRICTION.force_n(2.0) < 0.0);
    let pushing = Friction {
        coulomb_n: 0.0,
        quadratic_n_s2_per_m2: 0.5,
        ..RIG_FRICTION
    };
    assert!(pushing.force_n(2.0) > 0.0);
}

#[test]
fn payload_kick_is_a_pure_horizontal_impulse_on_the_payload() {
    let kick = Disturbance::PayloadKick {
        time_s: 0.0,
        delta_omega_rad_per_s: 0.5,
    };
    for theta in [0.0, 0.3, -0.7] {
        let s0 = State {
            x_m: 0.2,
            v_m_per_s: 0.1,
            theta_rad: theta,
            omega_rad_per_s: 0.2,
        };
        let s1 = kick.apply_kick(&P, s0);
        assert!((s1.omega_rad_per_s - s0.omega_rad_per_s - 0.5).abs() < 1e-12);
        // An impulse J at the payload adds J to p_x and J l cos(theta) to p_theta.
        let p_theta = |s: &State| {
            let m = P.payload_mass_kg;
            let l = P.rope_length_m;
            m * l * s.theta_rad.cos() * s.v_m_per_s + m * l * l * s.omega_rad_per_s
        };
        let j = momentum_x(&s1) - momentum_x(&s0);
        let expected = j * P.rope_length_m * theta.cos();
        assert!((p_theta(&s1) - p_theta(&s0) - expected).abs() < 1e-12);
        if theta == 0.0 {
            assert_eq!(s1.v_m_per_s, s0.v_m_per_s);
        }
    }
}

#[test]
fn kick_is_applied_once_in_the_period_that_contains_it() {
    let kick = Disturbance::PayloadKick {
        time_s: 0.0105,
        delta_omega_rad_per_s: 1.0,
    };
    let plant = Plant::new(P, Friction::NONE, kick, T, 1);
    let mut omegas = Vec::new();
    run(&plant, State::REST, 0.02, 0.0, |_, s| {
        omegas.push(s.omega_rad_per_s)
    });
    assert_eq!(omegas[9], 0.0, "before the kick");
    assert!(omegas[10] > 0.9 && omegas[10] < 1.0, "kicked in period 10");
    assert!(omegas[11] < omegas[10], "and only once");
}

#[test]
fn a_kick_on_a_tick_boundary_is_applied_exactly_once() {
    // The simulator computes tick times as k * T; a kick at a time that is a whole number
    // of periods must land in exactly one of them whatever the rounding.
    for k in [700_u32, 2300, 2900, 4000, 5100, 9999] {
        let time_s = f64::from(k) / 1000.0;
        let kick = Disturbance::PayloadKick {
            time_s,
            delta_omega_rad_per_s: 0.3,
        };
        let applied = (0..12_000_u32)
            .filter(|&i| kick.kicks_in(f64::from(i) * 0.001, 0.001))
            .collect::<Vec<_>>();
        assert_eq!(applied, vec![k], "kick at {time_s} s");
    }
}

/// Central finite difference of the transformed coordinates along the true trajectory,
/// Richardson-extrapolated (steps h and h/2) so its O(h²) error cancels: the friction's
/// tanh, steep near x-dot = 0, makes that error visible otherwise.
fn transformed_rates(plant: &Plant, s: State, t: f64, u: f64, target: f64) -> [f64; 4] {
    let central = |h: f64| {
        let fwd = Plant::new(plant.params, plant.friction, plant.disturbance, h, 1);
        let back = Plant::new(plant.params, plant.friction, plant.disturbance, -h, 1);
        let a = transform::transform(&(&plant.params).into(), &fwd.advance(s, t, u), target);
        let b = transform::transform(&(&plant.params).into(), &back.advance(s, t, u), target);
        [
            (a.eta1 - b.eta1) / (2.0 * h),
            (a.eta2 - b.eta2) / (2.0 * h),
            (a.x3 - b.x3) / (2.0 * h),
            (a.x4 - b.x4) / (2.0 * h),
        ]
    };
    let (coarse, fine) = (central(2e-5), central(1e-5));
    [0, 1, 2, 3].map(|i| (4.0 * fine[i] - coarse[i]) / 3.0)
}

fn close(a: f64, b: f64, what: &str) {
    let tol = 1e-6 * (1.0 + b.abs());
    assert!(
        (a - b).abs() < tol,
        "{what}: finite difference {a}, eq. (14) {b}"
    );
}

proptest! {
    #[test]
    fn friction_always_opposes_motion(v in -5.0..5.0_f64, f1 in 0.0..10.0_f64,
                                      vs in 1e-4..1.0_f64, f2 in -5.0..=0.0_f64) {
        let f = Friction { coulomb_n: f1, coulomb_velocity_m_per_s: vs, quadratic_n_s2_per_m2: f2 };
        prop_assert!(f.force_n(v) * v <= 0.0);
    }

    #[test]
    fn with_friction_energy_never_increases(v in -1.0..1.0_f64, th in -1.0..1.0_f64,
                                            w in -2.0..2.0_f64) {
        let plant = Plant::new(P, RIG_FRICTION, Disturbance::None, T, 10);
        let mut s = State { x_m: 0.0, v_m_per_s: v, theta_rad: th, omega_rad_per_s: w };
        let mut e = plant.energy_j(&s);
        for k in 0..3000 {
            s = plant.advance(s, k as f64 * T, 0.0);
            let e1 = plant.energy_j(&s);
            // RK4 truncation is far below this slack; an energy source is not.
            prop_assert!(e1 <= e + 1e-9, "energy rose from {} to {} at tick {}", e, e1, k);
            e = e1;
        }
    }

    #[test]
    fn eq14_matches_finite_differences_of_the_plant(
        x in -1.0..1.0_f64, v in -1.0..1.0_f64, th in -1.2..1.2_f64, w in -2.0..2.0_f64,
        u in -20.0..20.0_f64, dist in -5.0..5.0_f64, target in -1.0..1.0_f64,
    ) {
        let push = Disturbance::TrolleyPulse { start_s: 0.0, duration_s: 10.0, force_n: dist };
        let plant = Plant::new(P, RIG_FRICTION, push, T, 1);
        let s = State { x_m: x, v_m_per_s: v, theta_rad: th, omega_rad_per_s: w };
        let z = transform::transform(&(&P).into(), &s, target);
        let rates = transformed_rates(&plant, s, 1.0, u, target);
        close(rates[0], z.eta2, "eta1-dot = eta2");
        let eta2_dot = z.x3 - P.rope_length_m * z.x3 * z.x4 * z.x4
            / (P.gravity_m_per_s2.powi(2) + z.x3 * z.x3).powf(1.5);
        close(rates[1], eta2_dot, "eta2-dot");
        close(rates[1], transform::k_eta(&(&P).into(), z.x3, z.x4) * z.x3, "eta2-dot = k_eta x3 (16)");
        close(rates[2], z.x4, "x3-dot = x4");
        let terms = Eq14Terms::at(&P, &RIG_FRICTION, &s, dist);
        close(rates[3], terms.x4_dot(u), "x4-dot");
    }

    #[test]
    fn mu_inverse_undoes_mu(th in -1.5..1.5_f64) {
        let back = transform::mu_inverse(P.rope_length_m, transform::mu(P.rope_length_m, th));
        prop_assert!((back - th).abs() < 1e-12);
    }
}

#[test]
fn mu_is_the_printed_logarithm() {
    for th in [-1.3, -0.4, 0.0, 0.2, 1.1_f64] {
        let printed = P.rope_length_m * (1.0 / th.cos() + th.tan()).ln();
        assert!((transform::mu(P.rope_length_m, th) - printed).abs() < 1e-12);
    }
}

/// Pivot damping `c` takes energy out at exactly `c theta-dot²` and leaves the
/// horizontal momentum alone (it is an internal torque): both checked along a
/// trajectory, the energy by integrating the dissipation with the trapezoid rule.
#[test]
fn pivot_damping_dissipates_c_theta_dot_squared_and_keeps_momentum() {
    let c = 0.3;
    let plant = Plant::new(P, Friction::NONE, Disturbance::None, T, 10).with_pivot_damping(c);
    let s0 = State {
        v_m_per_s: 0.2,
        theta_rad: 0.3,
        ..State::REST
    };
    let e0 = plant.energy_j(&s0);
    let p0 = momentum_x(&s0);
    let mut dissipated = 0.0;
    let mut prev_w = s0.omega_rad_per_s;
    let s1 = run(&plant, s0, 5.0, 0.0, |_, s| {
        dissipated += c * 0.5 * (prev_w * prev_w + s.omega_rad_per_s * s.omega_rad_per_s) * T;
        prev_w = s.omega_rad_per_s;
    });
    let lost = e0 - plant.energy_j(&s1);
    assert!(lost > 0.5 * e0, "damping took only {lost} J of {e0} J");
    assert!(
        ((lost - dissipated) / dissipated).abs() < 1e-4,
        "energy lost {lost} J, integral of c theta_dot^2 {dissipated} J"
    );
    assert!((momentum_x(&s1) - p0).abs() < 1e-9);
    // And c = 0 is the undamped model exactly.
    let undamped = Plant::new(P, Friction::NONE, Disturbance::None, T, 10);
    let zero = undamped.with_pivot_damping(0.0);
    assert_eq!(undamped.advance(s0, 0.0, 1.0), zero.advance(s0, 0.0, 1.0));
}

/// A plant read at irregular instants (`advance_by`) follows the same trajectory as the
/// periodic one: 0.3 ms, 1.7 ms and 1.0 ms pieces over each 3 ms give the state of three
/// 1 ms periods to integration accuracy, and a zero or negative interval changes nothing.
#[test]
fn advancing_by_irregular_intervals_follows_the_periodic_trajectory() {
    let plant = Plant::new(P, RIG_FRICTION, Disturbance::None, T, 4);
    let start = State {
        x_m: 0.1,
        v_m_per_s: 0.3,
        theta_rad: 0.05,
        omega_rad_per_s: -0.2,
    };
    let (mut periodic, mut irregular) = (start, start);
    let mut t = 0.0;
    for _ in 0..300 {
        for _ in 0..3 {
            periodic = plant.advance(periodic, t, 4.0);
            t += T;
        }
        let t0 = t - 3.0 * T;
        irregular = plant.advance_by(irregular, t0, 0.0003, 4.0);
        irregular = plant.advance_by(irregular, t0 + 0.0003, 0.0017, 4.0);
        irregular = plant.advance_by(irregular, t0 + 0.002, 0.001, 4.0);
    }
    let (a, b) = (periodic.to_array(), irregular.to_array());
    for i in 0..4 {
        assert!(
            (a[i] - b[i]).abs() < 1e-9,
            "state {i}: {} vs {}",
            a[i],
            b[i]
        );
    }
    assert_eq!(plant.advance_by(start, 0.0, 0.0, 4.0), start);
    assert_eq!(plant.advance_by(start, 0.0, -1.0, 4.0), start);
    assert_eq!(plant.advance_by(start, 0.0, f64::NAN, 4.0), start);
}
