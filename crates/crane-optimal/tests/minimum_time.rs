//! The minimum-time solver against the rig's reference values, and every optimum
//! checked by an independent simulation with `Plant::advance`: force limit, swing limit,
//! rest at the target. Plus monotonicity, symmetry, a frictionless conservation check,
//! and the input checks (property-tested for panics).
//!
//! `cargo test -p crane-optimal -- --nocapture` prints the computed table.

use std::sync::OnceLock;
use std::time::{Duration, Instant};

use crane_optimal::{
    DEFAULT_MAX_FORCE_N, MAX_SWING_LIMIT_RAD, MoveSpec, OptimalError, SolverOptions, TimeOptimal,
    minimum_time, swing_bound_s,
};
use crane_plant::{CraneParams, Disturbance, Friction, Plant, State};
use proptest::prelude::*;

/// The rig's rail friction: f1 = 1 N, v = 0.01 m/s, f2 = -0.5 N s^2/m^2.
const RIG_FRICTION: Friction = Friction {
    coulomb_n: 1.0,
    coulomb_velocity_m_per_s: 0.01,
    quadratic_n_s2_per_m2: -0.5,
};

/// (D, theta_max in degrees, reference minimum time).
const REFERENCE: [(f64, f64, f64); 8] = [
    (0.3, 1.5, 2.231),
    (0.3, 1.69, 2.110),
    (0.3, 2.0, 1.952),
    (0.3, 3.0, 1.627),
    (0.4, 1.5, 2.565),
    (0.4, 1.69, 2.425),
    (0.4, 2.0, 2.242),
    (0.4, 3.0, 1.863),
];

struct Case {
    distance_m: f64,
    swing_deg: f64,
    reference_s: f64,
    result: TimeOptimal,
    elapsed: Duration,
}

/// The reference table, solved once (with the default options) for all tests.
fn table() -> &'static [Case] {
    static TABLE: OnceLock<Vec<Case>> = OnceLock::new();
    TABLE.get_or_init(|| {
        REFERENCE
            .iter()
            .map(|&(d, deg, reference_s)| {
                let spec = MoveSpec::new(d, deg.to_radians());
                let start = Instant::now();
                let result = minimum_time(
                    &CraneParams::PAPER,
                    &RIG_FRICTION,
                    &spec,
                    &SolverOptions::default(),
                )
                .unwrap_or_else(|e| panic!("D = {d}, theta_max = {deg} deg: {e}"));
                Case {
                    distance_m: d,
                    swing_deg: deg,
                    reference_s,
                    result,
                    elapsed: start.elapsed(),
                }
            })
            .collect()
    })
}

#[test]
fn reference_minimum_times_are_reproduced_within_one_percent() {
    println!("  D [m]  theta_max  reference  computed   rel. error  swing bound  LPs  time");
    for c in table() {
        let rel = c.result.time_s / c.reference_s - 1.0;
        println!(
            "  {:.1}    {:>4} deg   {:.3} s    {:.4} s   {:+.3} %    {:.4} s     {:>3}  {:.0} ms",
            c.distance_m,
            c.swing_deg,
            c.reference_s,
            c.result.time_s,
            100.0 * rel,
            c.result.swing_bound_s,
            c.result.lp_solves,
            c.elapsed.as_secs_f64() * 1e3,
        );
    }
    for c in table() {
        let rel = c.result.time_s / c.reference_s - 1.0;
        assert!(
            rel.abs() < 0.01,
            "D = {}, theta_max = {} deg: {} s against {} s",
            c.distance_m,
            c.swing_deg,
            c.result.time_s,
            c.reference_s
        );
    }
}

/// Simulates `force` with `Plant::advance` (period `h`) and, for the midpoints, with
/// half the period and half the RK4 steps.
fn resimulate(friction: &Friction, force: &[f64], h: f64, substeps: u32) -> (Vec<State>, f64) {
    let plant = Plant::new(
        CraneParams::PAPER,
        *friction,
        Disturbance::None,
        h,
        substeps,
    );
    let half = Plant::new(
        CraneParams::PAPER,
        *friction,
        Disturbance::None,
        0.5 * h,
        substeps / 2,
    );
    let mut states = vec![State::REST];
    let mut mid_swing = 0.0_f64;
    for (k, &u) in force.iter().enumerate() {
        let s = states[k];
        mid_swing = mid_swing.max(half.advance(s, k as f64 * h, u).theta_rad.abs());
        states.push(plant.advance(s, k as f64 * h, u));
    }
    (states, mid_swing)
}

/// The checks every optimum must pass, from an independent simulation of its force.
fn check_optimum(friction: &Friction, spec: &MoveSpec, r: &TimeOptimal, opts: &SolverOptions) {
    let what = format!(
        "D = {} m, theta_max = {} rad",
        spec.distance_m, spec.max_swing_rad
    );
    let n = opts.intervals;
    assert!(
        r.time_s > r.swing_bound_s,
        "{what}: T {} <= swing bound",
        r.time_s
    );
    let bound = swing_bound_s(
        spec.distance_m,
        spec.max_swing_rad,
        CraneParams::PAPER.gravity_m_per_s2,
    );
    assert!((r.swing_bound_s - bound).abs() <= 1e-12 * bound);
    assert_eq!(r.force_n.len(), n, "{what}");
    assert_eq!(r.trajectory.len(), n + 1, "{what}");
    assert!(
        (r.interval_s * n as f64 - r.time_s).abs() <= 1e-12 * r.time_s,
        "{what}"
    );
    for &u in &r.force_n {
        assert!(
            u.is_finite() && u.abs() <= spec.max_force_n,
            "{what}: force {u}"
        );
    }
    let (states, mid_swing) = resimulate(friction, &r.force_n, r.interval_s, opts.substeps);
    assert_eq!(
        states, r.trajectory,
        "{what}: the trajectory is not the force's simulation"
    );
    let grid_swing = states.iter().fold(0.0_f64, |m, s| m.max(s.theta_rad.abs()));
    let limit = spec.max_swing_rad * (1.0 + 1e-5);
    assert!(
        grid_swing <= limit,
        "{what}: swing {grid_swing} at a grid point"
    );
    assert!(
        mid_swing <= limit,
        "{what}: swing {mid_swing} at a midpoint"
    );
    assert!(grid_swing.max(mid_swing) <= r.max_swing_rad * (1.0 + 1e-12));
    let end = states[n];
    assert!(
        (end.x_m - spec.distance_m).abs() < 1e-6,
        "{what}: ends at {end:?}"
    );
    assert!(end.v_m_per_s.abs() < 1e-5, "{what}: ends at {end:?}");
    assert!(end.theta_rad.abs() < 1e-5, "{what}: ends at {end:?}");
    assert!(end.omega_rad_per_s.abs() < 1e-5, "{what}: ends at {end:?}");
    let err = [
        end.x_m - spec.distance_m,
        end.v_m_per_s,
        end.theta_rad,
        end.omega_rad_per_s,
    ];
    assert_eq!(err, r.terminal_error, "{what}");
}

#[test]
fn every_optimum_respects_the_limits_and_ends_at_rest_by_an_independent_simulation() {
    for c in table() {
        let spec = MoveSpec::new(c.distance_m, c.swing_deg.to_radians());
        check_optimum(&RIG_FRICTION, &spec, &c.result, &SolverOptions::default());
        // The largest force is used: the optimum is limited by the force too.
        let peak = c.result.force_n.iter().fold(0.0_f64, |m, u| m.max(u.abs()));
        assert!(peak > 0.99 * DEFAULT_MAX_FORCE_N, "peak force {peak}");
    }
}

#[test]
fn a_larger_swing_limit_is_faster_and_a_longer_move_slower() {
    let t = |d: f64, deg: f64| {
        table()
            .iter()
            .find(|c| c.distance_m == d && c.swing_deg == deg)
            .map_or(f64::NAN, |c| c.result.time_s)
    };
    for d in [0.3, 0.4] {
        for pair in [1.5, 1.69, 2.0, 3.0].windows(2) {
            assert!(t(d, pair[1]) < t(d, pair[0]), "D = {d}: {pair:?}");
        }
    }
    for deg in [1.5, 1.69, 2.0, 3.0] {
        assert!(t(0.4, deg) > t(0.3, deg), "theta_max = {deg}");
    }
}

#[test]
fn a_negative_distance_is_the_mirror_image() {
    let opts = SolverOptions {
        intervals: 40,
        ..SolverOptions::default()
    };
    let solve = |d: f64| {
        minimum_time(
            &CraneParams::PAPER,
            &RIG_FRICTION,
            &MoveSpec::new(d, 2f64.to_radians()),
            &opts,
        )
    };
    let (Ok(plus), Ok(minus)) = (solve(0.3), solve(-0.3)) else {
        panic!("no solution");
    };
    assert_eq!(plus.time_s, minus.time_s);
    for (p, m) in plus.force_n.iter().zip(&minus.force_n) {
        assert_eq!(*p, -m);
    }
    check_optimum(
        &RIG_FRICTION,
        &MoveSpec::new(-0.3, 2f64.to_radians()),
        &minus,
        &opts,
    );
}

#[test]
fn no_distance_takes_no_time() {
    let r = minimum_time(
        &CraneParams::PAPER,
        &RIG_FRICTION,
        &MoveSpec::new(0.0, 0.03),
        &SolverOptions::default(),
    );
    let Ok(r) = r else {
        panic!("{r:?}");
    };
    assert_eq!(r.time_s, 0.0);
    assert!(r.force_n.is_empty());
    assert_eq!(r.trajectory, vec![State::REST]);
}

/// Without friction the horizontal momentum `(M + m_p) x' + m_p l theta' cos theta`
/// changes only by the force's impulse, so a rest-to-rest force has zero net impulse:
/// a check of the result by physics, not by the solver. And with a force limit a
/// hundred times larger the time approaches the swing bound (in continuous time it
/// tends to it: the rope angle can then be switched almost instantly).
#[test]
fn frictionless_optimum_has_zero_net_impulse_and_tends_to_the_swing_bound() {
    let opts = SolverOptions {
        intervals: 60,
        ..SolverOptions::default()
    };
    let spec = MoveSpec::new(0.3, 3f64.to_radians());
    let r = minimum_time(&CraneParams::PAPER, &Friction::NONE, &spec, &opts);
    let Ok(r) = r else {
        panic!("{r:?}");
    };
    check_optimum(&Friction::NONE, &spec, &r, &opts);
    let impulse: f64 = r.force_n.iter().sum::<f64>() * r.interval_s;
    assert!(impulse.abs() < 1e-7, "net impulse {impulse} N s");

    let strong = MoveSpec {
        max_force_n: 100.0 * DEFAULT_MAX_FORCE_N,
        ..spec
    };
    let s = minimum_time(&CraneParams::PAPER, &Friction::NONE, &strong, &opts);
    let Ok(s) = s else {
        panic!("{s:?}");
    };
    check_optimum(&Friction::NONE, &strong, &s, &opts);
    println!(
        "frictionless, 0.3 m, 3 deg: T = {:.4} s at 30 N, {:.4} s at 3000 N, swing bound {:.4} s",
        r.time_s, s.time_s, s.swing_bound_s
    );
    assert!(s.time_s < r.time_s);
    // Each of the three rope transitions (0 to -theta_max, to +theta_max, to 0) still
    // needs about one interval of the piecewise-constant force.
    assert!(
        s.time_s < s.swing_bound_s + 3.0 * s.interval_s,
        "{} s",
        s.time_s
    );
}

fn field_of(r: Result<TimeOptimal, OptimalError>) -> &'static str {
    match r {
        Err(OptimalError::InvalidInput { field, .. }) => field,
        other => panic!("expected an invalid input, got {other:?}"),
    }
}

#[test]
fn invalid_inputs_are_refused_and_named() {
    let p = CraneParams::PAPER;
    let f = RIG_FRICTION;
    let o = SolverOptions::default();
    let spec = MoveSpec::new(0.3, 0.03);
    let with = |s: MoveSpec| minimum_time(&p, &f, &s, &o);
    assert_eq!(
        field_of(with(MoveSpec {
            distance_m: f64::NAN,
            ..spec
        })),
        "spec.distance_m"
    );
    assert_eq!(
        field_of(with(MoveSpec {
            distance_m: f64::INFINITY,
            ..spec
        })),
        "spec.distance_m"
    );
    for bad in [0.0, -0.01, MAX_SWING_LIMIT_RAD, 1.05, 1.2, f64::NAN] {
        assert_eq!(
            field_of(with(MoveSpec {
                max_swing_rad: bad,
                ..spec
            })),
            "spec.max_swing_rad"
        );
    }
    for bad in [0.0, -30.0, f64::NAN, f64::INFINITY] {
        assert_eq!(
            field_of(with(MoveSpec {
                max_force_n: bad,
                ..spec
            })),
            "spec.max_force_n"
        );
    }
    let params = CraneParams {
        rope_length_m: -0.8,
        ..p
    };
    assert_eq!(
        field_of(minimum_time(&params, &f, &spec, &o)),
        "params.rope_length_m"
    );
    let friction = Friction {
        quadratic_n_s2_per_m2: 0.5,
        ..f
    };
    assert_eq!(
        field_of(minimum_time(&p, &friction, &spec, &o)),
        "friction.quadratic_n_s2_per_m2"
    );
    let opts = SolverOptions { substeps: 3, ..o };
    assert_eq!(
        field_of(minimum_time(&p, &f, &spec, &opts)),
        "opts.substeps"
    );
    let opts = SolverOptions { intervals: 2, ..o };
    assert_eq!(
        field_of(minimum_time(&p, &f, &spec, &opts)),
        "opts.intervals"
    );
    let message = with(MoveSpec {
        max_swing_rad: 0.0,
        ..spec
    })
    .map(|_| String::new())
    .unwrap_or_else(|e| e.to_string());
    assert!(
        message.contains("spec.max_swing_rad") && message.contains("60 deg"),
        "{message}"
    );
}

/// Any value, including non-finite ones.
fn any_f64(lo: f64, hi: f64) -> impl Strategy<Value = f64> {
    prop_oneof![
        8 => lo..hi,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(0.0),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 12, ..ProptestConfig::default() })]

    /// Random valid and invalid inputs: a result or an error, never a panic; a result
    /// always respects the force limit and is longer than the swing bound.
    #[test]
    fn minimum_time_never_panics(
        d in any_f64(-1.0, 1.0),
        swing in any_f64(-0.1, 1.2),
        force in any_f64(-5.0, 60.0),
        coulomb in any_f64(0.0, 3.0),
        rope in any_f64(0.2, 2.0),
    ) {
        let params = CraneParams { rope_length_m: rope, ..CraneParams::PAPER };
        let friction = Friction { coulomb_n: coulomb, ..RIG_FRICTION };
        let spec = MoveSpec { distance_m: d, max_swing_rad: swing, max_force_n: force };
        let opts = SolverOptions {
            intervals: 16,
            max_lp_iterations: 15,
            max_time_iterations: 12,
            ..SolverOptions::default()
        };
        if let Ok(r) = minimum_time(&params, &friction, &spec, &opts) {
            prop_assert!(r.time_s.is_finite());
            prop_assert!(r.force_n.iter().all(|u| u.abs() <= force));
            if d != 0.0 {
                prop_assert!(r.time_s > r.swing_bound_s);
                prop_assert_eq!(r.force_n.len(), 16);
                prop_assert!(r.max_swing_rad <= swing * (1.0 + 1e-6));
            }
        }
    }
}
