//! The baselines of the paper's Section V: the LQR of eq. (44) (its printed gain checked
//! against its printed weights), the CARE solver and the linearisation it designs on, the
//! sliding-mode law of eq. (45) (the printed typos checked against the exact dynamics),
//! closed loops with and without friction, and the friction feed-forward.

use crane_control::care::{CareError, gain, linearise, relative_residual, solve_care};
use crane_control::{
    Controller, FrictionFeedForward, Lqr, LqrDesignError, LqrGain, Setpoint, Smc, SmcDesignError,
    SmcGains,
};
use crane_plant::dynamics::accelerations;
use crane_plant::{CraneParams, Disturbance, Friction, Plant, State};
use nalgebra::{Matrix4, SMatrix, SVector, Vector4};
use proptest::prelude::*;

/// The gain printed in Section V-A.
const PAPER_K: [f64; 4] = [3.1623, 4.3898, -5.7902, -2.7238];
/// The weights printed next to it.
const PAPER_Q: [f64; 4] = [10.0, 10.0, 50.0, 0.1];
const PAPER_R: f64 = 0.1;
const PERIOD_S: f64 = 0.001;
/// Friction of the order identified on such rigs (eq. 3).
const RIG_FRICTION: Friction = Friction {
    coulomb_n: 1.0,
    coulomb_velocity_m_per_s: 0.01,
    quadratic_n_s2_per_m2: -0.5,
};
const TARGET: Setpoint = Setpoint { target_m: 0.4 };

fn riccati_gain(a: &Matrix4<f64>, b: &Vector4<f64>, q_diag: [f64; 4], r: f64) -> [f64; 4] {
    let q = Matrix4::from_diagonal(&Vector4::from(q_diag));
    let p = solve_care(a, b, &q, r).expect("CARE solvable");
    let k = gain(b, r, &p);
    [k[0], k[1], k[2], k[3]]
}

fn designed(q_diag: [f64; 4], r: f64) -> [f64; 4] {
    Lqr::new(
        &CraneParams::PAPER,
        LqrGain::Riccati { q_diag, r },
        None,
        PERIOD_S,
    )
    .expect("design")
    .gain()
}

fn relative_difference(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

// ---------------------------------------------------------------------------------------
// 1. Does the paper's K follow from its Q and R?
// ---------------------------------------------------------------------------------------

#[test]
fn printed_q_and_r_give_a_different_gain_than_the_printed_k() {
    let k = designed(PAPER_Q, PAPER_R);
    // Regression values of the design (continuous-time LQR on the linearisation at rest).
    let expected = [10.0, 13.566291, -13.741685, -0.131443];
    for (ki, ei) in k.iter().zip(expected.iter()) {
        assert!((ki - ei).abs() < 1e-5, "K = {k:?}");
    }
    // For any plant in which u reaches x - x_d through a double integrator with nonzero
    // DC gain, the return-difference identity at s = 0 gives K1 = sqrt(q1 / r) exactly.
    assert!((k[0] - (PAPER_Q[0] / PAPER_R).sqrt()).abs() < 1e-9);
    // The printed K1 = 3.1623 is a factor sqrt(10) smaller: not the printed weights.
    assert!((k[0] / PAPER_K[0] - 10f64.sqrt()).abs() < 1e-4);
}

#[test]
fn r_equal_one_reproduces_k1_only() {
    let k = designed(PAPER_Q, 1.0);
    // K1 = sqrt(q1 / r) = sqrt(10): the paper's K1 to all printed digits.
    assert!((k[0] - PAPER_K[0]).abs() < 5e-5, "K = {k:?}");
    let expected = [3.162278, 5.385445, -2.005484, 0.052727];
    for (ki, ei) in k.iter().zip(expected.iter()) {
        assert!((ki - ei).abs() < 1e-5, "K = {k:?}");
    }
    // ... but K2..K4 are far from the printed ones (K4 even has the other sign).
    for i in 1..4 {
        assert!(relative_difference(k[i], PAPER_K[i]) > 0.2, "K = {k:?}");
    }
    // Scaling Q and R together changes nothing: Q / 10 with R = 0.1 is the same design.
    let scaled = designed(PAPER_Q.map(|q| q / 10.0), PAPER_R);
    for (a, b) in k.iter().zip(scaled.iter()) {
        assert!((a - b).abs() < 1e-9 * (1.0 + a.abs()));
    }
}

/// Inverse LQR: the diagonal `Q` for which `k` is the LQR gain with input weight `r`.
///
/// If `k = r^-1 B'P` with `A'P + PA - k' r k + Q = 0` and `Q` diagonal, then `P`
/// (10 unknowns) satisfies 4 equations `P B = r k` and 6 equations "off-diagonal of
/// `A'P + PA - k' r k` = 0": a square linear system. When it is regular, `P`, hence `Q`,
/// is unique; and `(P, Q)` scale with `r`, so the sign pattern of `Q` does not depend on
/// `r`. A negative entry of `Q`, or a `P` that is not positive semi-definite (for
/// `Q >= 0` the stabilising solution is), then proves that no diagonal `Q >= 0` and no
/// `r > 0` give `k`. Returns the diagonal of `Q` and the smallest eigenvalue of `P`.
fn inverse_lqr(a: &Matrix4<f64>, b: &Vector4<f64>, k: [f64; 4], r: f64) -> ([f64; 4], f64) {
    let pairs: Vec<(usize, usize)> = (0..4).flat_map(|i| (i..4).map(move |j| (i, j))).collect();
    let off: Vec<(usize, usize)> = pairs.iter().copied().filter(|(i, j)| i != j).collect();
    let kv = Vector4::from(k);
    let krk = kv * kv.transpose() * r;
    let mut m = SMatrix::<f64, 10, 10>::zeros();
    let mut rhs = SVector::<f64, 10>::zeros();
    for (c, &(i, j)) in pairs.iter().enumerate() {
        let mut e = Matrix4::zeros();
        e[(i, j)] = 1.0;
        e[(j, i)] = 1.0;
        let pb = e * b;
        let lyap = a.transpose() * e + e * a;
        for row in 0..4 {
            m[(row, c)] = pb[row];
        }
        for (row, &(oi, oj)) in off.iter().enumerate() {
            m[(4 + row, c)] = lyap[(oi, oj)];
        }
    }
    for row in 0..4 {
        rhs[row] = r * kv[row];
    }
    for (row, &(oi, oj)) in off.iter().enumerate() {
        rhs[4 + row] = krk[(oi, oj)];
    }
    let svd = m.svd(true, true);
    let cond = svd.singular_values.max() / svd.singular_values.min();
    assert!(cond < 1e6, "inverse LQR system is singular (cond {cond:e})");
    let x = svd.solve(&rhs, 0.0).expect("solve");
    let mut p = Matrix4::zeros();
    for (c, &(i, j)) in pairs.iter().enumerate() {
        p[(i, j)] = x[c];
        p[(j, i)] = x[c];
    }
    let q = -(a.transpose() * p + p * a - krk);
    // The off-diagonal entries vanish by construction: check the solve.
    for &(i, j) in &off {
        assert!(q[(i, j)].abs() < 1e-8 * (1.0 + q.norm()));
    }
    (
        [q[(0, 0)], q[(1, 1)], q[(2, 2)], q[(3, 3)]],
        p.symmetric_eigenvalues().min(),
    )
}

fn min4(v: [f64; 4]) -> f64 {
    v.into_iter().fold(f64::INFINITY, f64::min)
}

fn permutations() -> Vec<[usize; 4]> {
    let mut out = Vec::new();
    for a in 0..4 {
        for b in 0..4 {
            for c in 0..4 {
                for d in 0..4 {
                    let p = [a, b, c, d];
                    let mut s = p;
                    s.sort_unstable();
                    if s == [0, 1, 2, 3] {
                        out.push(p);
                    }
                }
            }
        }
    }
    out
}

#[test]
fn papers_gain_is_optimal_for_no_diagonal_weights() {
    let (a, b) = linearise(&CraneParams::PAPER);

    // The state order and sign convention as printed: the only diagonal Q is
    // r * diag(10.0001, -2.1753, 28.138, 18.976); q2 < 0, so no Q >= 0 and no R > 0 work.
    let (q, _) = inverse_lqr(&a, &b, PAPER_K, 1.0);
    let expected = [10.00014, -2.17534, 28.13823, 18.97612];
    for (qi, ei) in q.iter().zip(expected.iter()) {
        assert!((qi - ei).abs() < 1e-4, "Q = {q:?}");
    }
    // q1 = r K1²: the paper's K1 is consistent with q1 = 10 at r = 1 and nothing else.
    assert!((q[0] - PAPER_K[0] * PAPER_K[0]).abs() < 1e-9);

    // Any other order of the state (K printed for another X: a diagonal Q stays diagonal
    // under a permutation) and the other sign of theta (flips K3, K4): always a negative
    // weight, or a P that no Q >= 0 can produce (then K does not even stabilise A).
    for perm in permutations() {
        for theta_sign in [1.0, -1.0] {
            let mut k = [0.0; 4];
            for (printed, &state) in perm.iter().enumerate() {
                k[state] = PAPER_K[printed];
            }
            k[2] *= theta_sign;
            k[3] *= theta_sign;
            let (q, p_min) = inverse_lqr(&a, &b, k, 1.0);
            assert!(
                min4(q) < -0.1 || p_min < -0.1,
                "perm {perm:?}, sign {theta_sign}: Q = {q:?}, min eig P = {p_min}"
            );
            // Double check the one case with all weights positive directly: its design
            // is another gain.
            if min4(q) >= 0.0 {
                let designed = riccati_gain(&a, &b, q, 1.0);
                let gap = (Vector4::from(designed) - Vector4::from(k)).norm();
                assert!(gap > 1.0, "perm {perm:?}: {designed:?} vs {k:?}");
            }
        }
    }

    // Simplified linearisations a design might have used instead.
    let p = CraneParams::PAPER;
    let (big_m, m, l, g) = (
        p.trolley_mass_kg,
        p.payload_mass_kg,
        p.rope_length_m,
        p.gravity_m_per_s2,
    );
    let model = |a23: f64, a43: f64, b2: f64, b4: f64| {
        let mut a = Matrix4::zeros();
        a[(0, 1)] = 1.0;
        a[(2, 3)] = 1.0;
        a[(1, 2)] = a23;
        a[(3, 2)] = a43;
        (a, Vector4::new(0.0, b2, 0.0, b4))
    };
    let variants = [
        // payload reaction on the trolley neglected
        model(
            0.0,
            -(big_m + m) * g / (big_m * l),
            1.0 / big_m,
            -1.0 / (big_m * l),
        ),
        // pendulum on a trolley moved by u / M
        model(0.0, -g / l, 1.0 / big_m, -1.0 / (big_m * l)),
        // pendulum on a trolley moved by u / (M + m_p)
        model(0.0, -g / l, 1.0 / (big_m + m), -1.0 / ((big_m + m) * l)),
        // u is the trolley acceleration (servo in acceleration mode)
        model(0.0, -g / l, 1.0, -1.0 / l),
    ];
    for (a, b) in &variants {
        let (q, _) = inverse_lqr(a, b, PAPER_K, 1.0);
        assert!(min4(q) < -1.0, "Q = {q:?}");
    }
}

/// The gain of the discrete-time LQR (`dlqr`) of the plant sampled with zero-order hold
/// at period `t_s`, weights `Q`, `r` per sample, by iterating the Riccati difference
/// equation to its fixed point.
fn dlqr(a: &Matrix4<f64>, b: &Vector4<f64>, q_diag: [f64; 4], r: f64, t_s: f64) -> [f64; 4] {
    // exp([[A, B], [0, 0]] T) = [[Ad, Bd], [0, 1]].
    let mut aug = SMatrix::<f64, 5, 5>::zeros();
    aug.fixed_view_mut::<4, 4>(0, 0).copy_from(&(a * t_s));
    aug.fixed_view_mut::<4, 1>(0, 4).copy_from(&(b * t_s));
    let e = aug.exp();
    let ad: Matrix4<f64> = e.fixed_view::<4, 4>(0, 0).into_owned();
    let bd: Vector4<f64> = e.fixed_view::<4, 1>(0, 4).into_owned();
    let q = Matrix4::from_diagonal(&Vector4::from(q_diag));
    let mut p = q;
    let mut k = Vector4::zeros();
    for _ in 0..200_000 {
        let pb = p * bd;
        let s = r + (bd.transpose() * pb)[0];
        k = (ad.transpose() * pb) / s;
        let next = q + ad.transpose() * p * ad - (ad.transpose() * pb) * k.transpose();
        let next = (next + next.transpose()) * 0.5;
        let change = (next - p).norm() / next.norm();
        p = next;
        if change < 1e-14 {
            break;
        }
    }
    [k[0], k[1], k[2], k[3]]
}

#[test]
fn discrete_time_lqr_at_the_sampling_period_is_the_continuous_one() {
    let (a, b) = linearise(&CraneParams::PAPER);
    let kc = riccati_gain(&a, &b, PAPER_Q, PAPER_R);
    // dlqr(Ad, Bd, Q, R) weighs every 1 ms sample, i.e. (Q, R) / T per second: the same
    // ratio, so the same gain up to O(T).
    // Observed: [9.957, 13.513, -13.632, -0.1377] against [10, 13.566, -13.742, -0.1314].
    let kd = dlqr(&a, &b, PAPER_Q, PAPER_R, PERIOD_S);
    let (kdv, kcv) = (Vector4::from(kd), Vector4::from(kc));
    assert!(
        (kdv - kcv).norm() < 0.01 * kcv.norm(),
        "dlqr {kd:?} vs lqr {kc:?}"
    );
    assert!(relative_difference(kd[0], PAPER_K[0]) > 1.0, "dlqr {kd:?}");
}

#[test]
fn papers_gain_stabilises_the_linearised_plant() {
    let (a, b) = linearise(&CraneParams::PAPER);
    let ac = a - b * Vector4::from(PAPER_K).transpose();
    let eig = ac.complex_eigenvalues();
    // Observed: -1.763 ± 4.358i and -0.673 ± 0.802i.
    for e in eig.iter() {
        assert!(e.re < -0.6, "eigenvalues {eig:?}");
    }
}

// ---------------------------------------------------------------------------------------
// 2. The CARE solver.
// ---------------------------------------------------------------------------------------

fn assert_valid_care_solution(
    a: &Matrix4<f64>,
    b: &Vector4<f64>,
    q: &Matrix4<f64>,
    r: f64,
    p: &Matrix4<f64>,
) {
    let res = relative_residual(a, b, q, r, p);
    assert!(res < 1e-9, "relative residual {res:e}");
    assert!(
        (p - p.transpose()).norm() <= 1e-14 * p.norm(),
        "P not symmetric"
    );
    let min_eig = p.symmetric_eigenvalues().min();
    assert!(min_eig > 0.0, "P not positive definite: {min_eig}");
    assert!(p.cholesky().is_some());
    let k = gain(b, r, p);
    let ac = a - b * k.transpose();
    for e in ac.complex_eigenvalues().iter() {
        assert!(e.re < 0.0, "closed loop not Hurwitz: {e}");
    }
}

#[test]
fn care_of_the_paper_problem_is_accurate_spd_and_stabilising() {
    let (a, b) = linearise(&CraneParams::PAPER);
    for r in [PAPER_R, 1.0, 1e-4, 1e3] {
        let q = Matrix4::from_diagonal(&Vector4::from(PAPER_Q));
        let p = solve_care(&a, &b, &q, r).expect("solvable");
        assert_valid_care_solution(&a, &b, &q, r, &p);
    }
}

#[test]
fn care_double_integrator_matches_the_analytic_solution() {
    // A double integrator (x-ddot = u, Q = I, R = 1: P = [[sqrt 3, 1], [1, sqrt 3]],
    // K = [1, sqrt 3]) beside a stable uncontrolled block diag(-1, -2) with weights 3, 8,
    // whose P entries solve -2 lambda p = q: 3/2 and 8/4. Coupling blocks stay zero.
    #[rustfmt::skip]
    let a = Matrix4::new(
        0.0, 1.0, 0.0, 0.0,
        0.0, 0.0, 0.0, 0.0,
        0.0, 0.0, -1.0, 0.0,
        0.0, 0.0, 0.0, -2.0,
    );
    let b = Vector4::new(0.0, 1.0, 0.0, 0.0);
    let q = Matrix4::from_diagonal(&Vector4::new(1.0, 1.0, 3.0, 8.0));
    let p = solve_care(&a, &b, &q, 1.0).expect("solvable");
    let s3 = 3f64.sqrt();
    #[rustfmt::skip]
    let exact = Matrix4::new(
        s3,  1.0, 0.0, 0.0,
        1.0, s3,  0.0, 0.0,
        0.0, 0.0, 1.5, 0.0,
        0.0, 0.0, 0.0, 2.0,
    );
    assert!((p - exact).norm() < 1e-12, "P = {p}");
    let k = gain(&b, 1.0, &p);
    assert!((k - Vector4::new(1.0, s3, 0.0, 0.0)).norm() < 1e-12);
    assert_valid_care_solution(&a, &b, &q, 1.0, &p);

    // And with an input weight: x-ddot = u, Q = diag(q1, q2), R = r gives
    // K = [sqrt(q1/r), sqrt(q2/r + 2 sqrt(q1/r))].
    let (q1, q2, r) = (10.0, 10.0, 0.1);
    let q = Matrix4::from_diagonal(&Vector4::new(q1, q2, 1.0, 1.0));
    let p = solve_care(&a, &b, &q, r).expect("solvable");
    let k = gain(&b, r, &p);
    let k1 = (q1 / r).sqrt();
    assert!((k[0] - k1).abs() < 1e-10 * k1);
    assert!((k[1] - (q2 / r + 2.0 * k1).sqrt()).abs() < 1e-10 * k1);
}

#[test]
fn care_integrator_chain_gives_the_butterworth_gain() {
    // x'''' = u, Q = e1 e1' (only positive semi-definite), R = 1: the optimal closed loop
    // has the 4th-order Butterworth polynomial s^4 + a s^3 + (2 + sqrt 2) s^2 + a s + 1,
    // a = sqrt(4 + 2 sqrt 2), so K = [1, a, 2 + sqrt 2, a].
    let mut a = Matrix4::zeros();
    a[(0, 1)] = 1.0;
    a[(1, 2)] = 1.0;
    a[(2, 3)] = 1.0;
    let b = Vector4::new(0.0, 0.0, 0.0, 1.0);
    let mut q = Matrix4::zeros();
    q[(0, 0)] = 1.0;
    let p = solve_care(&a, &b, &q, 1.0).expect("solvable");
    let k = gain(&b, 1.0, &p);
    let s2 = 2f64.sqrt();
    let c = (4.0 + 2.0 * s2).sqrt();
    let exact = Vector4::new(1.0, c, 2.0 + s2, c);
    assert!((k - exact).norm() < 1e-10, "K = {k}");
    assert_valid_care_solution(&a, &b, &q, 1.0, &p);
}

#[test]
fn care_rejects_invalid_and_unsolvable_problems() {
    let (a, b) = linearise(&CraneParams::PAPER);
    let q = Matrix4::from_diagonal(&Vector4::from(PAPER_Q));
    for r in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            solve_care(&a, &b, &q, r),
            Err(CareError::InvalidInputWeight(_))
        ));
    }
    let mut bad = a;
    bad[(1, 2)] = f64::NAN;
    assert_eq!(
        solve_care(&bad, &b, &q, 1.0),
        Err(CareError::NonFinite("A"))
    );
    let mut bad_b = b;
    bad_b[1] = f64::INFINITY;
    assert_eq!(
        solve_care(&a, &bad_b, &q, 1.0),
        Err(CareError::NonFinite("B"))
    );
    let mut asym = q;
    asym[(0, 1)] = 1.0;
    assert!(matches!(
        solve_care(&a, &b, &asym, 1.0),
        Err(CareError::InvalidStateWeight(_))
    ));
    let indefinite = Matrix4::from_diagonal(&Vector4::new(1.0, -1.0, 1.0, 1.0));
    assert!(matches!(
        solve_care(&a, &b, &indefinite, 1.0),
        Err(CareError::InvalidStateWeight(_))
    ));

    // Q = 0: the undamped swing and the rigid-body mode are unobservable in the cost, the
    // Hamiltonian has eigenvalues on the imaginary axis, there is no stabilising solution.
    let e = solve_care(&a, &b, &Matrix4::zeros(), 1.0);
    assert!(e.is_err(), "{e:?}");

    // An unstable mode the input cannot reach: not stabilisable.
    let unstable = Matrix4::from_diagonal(&Vector4::new(1.0, -1.0, -2.0, -3.0));
    let b0 = Vector4::new(0.0, 1.0, 1.0, 1.0);
    let e = solve_care(&unstable, &b0, &Matrix4::identity(), 1.0);
    assert!(e.is_err(), "{e:?}");
    // ... and the same problem with the mode reachable is fine.
    let b1 = Vector4::new(1.0, 1.0, 1.0, 1.0);
    let p = solve_care(&unstable, &b1, &Matrix4::identity(), 1.0).expect("stabilisable");
    assert_valid_care_solution(&unstable, &b1, &Matrix4::identity(), 1.0, &p);
}

// ---------------------------------------------------------------------------------------
// 3. The linearisation.
// ---------------------------------------------------------------------------------------

/// `[x-dot, x-ddot, theta-dot, theta-ddot]` of the exact plant without friction.
fn exact_rhs(p: &CraneParams, x: [f64; 4], u: f64) -> [f64; 4] {
    let s = State::from_array(x);
    let acc = accelerations(p, &s, u);
    [x[1], acc.x_m_per_s2, x[3], acc.theta_rad_per_s2]
}

#[test]
fn linearise_matches_finite_differences_of_the_plant() {
    let other = CraneParams {
        trolley_mass_kg: 7.0,
        payload_mass_kg: 0.3,
        rope_length_m: 2.5,
        gravity_m_per_s2: 9.81,
    };
    for p in [CraneParams::PAPER, other] {
        let (a, b) = linearise(&p);
        let h = 1e-6;
        // At rest anywhere on the rail (the dynamics do not depend on x: column 0 is 0).
        let rest = [0.4, 0.0, 0.0, 0.0];
        for j in 0..4 {
            let mut plus = rest;
            let mut minus = rest;
            plus[j] += h;
            minus[j] -= h;
            let fp = exact_rhs(&p, plus, 0.0);
            let fm = exact_rhs(&p, minus, 0.0);
            for i in 0..4 {
                let fd = (fp[i] - fm[i]) / (2.0 * h);
                assert!(
                    (fd - a[(i, j)]).abs() < 1e-7 * (1.0 + a[(i, j)].abs()),
                    "A[{i},{j}] = {} vs {fd}",
                    a[(i, j)]
                );
            }
        }
        let fp = exact_rhs(&p, rest, h);
        let fm = exact_rhs(&p, rest, -h);
        for i in 0..4 {
            let fd = (fp[i] - fm[i]) / (2.0 * h);
            assert!((fd - b[i]).abs() < 1e-7 * (1.0 + b[i].abs()), "B[{i}]");
        }
        // And the closed forms of the doc comment.
        let (big_m, m, l, g) = (
            p.trolley_mass_kg,
            p.payload_mass_kg,
            p.rope_length_m,
            p.gravity_m_per_s2,
        );
        assert!((a[(1, 2)] - m * g / big_m).abs() < 1e-12);
        assert!((a[(3, 2)] + (big_m + m) * g / (big_m * l)).abs() < 1e-12);
        assert!((b[1] - 1.0 / big_m).abs() < 1e-12);
        assert!((b[3] + 1.0 / (big_m * l)).abs() < 1e-12);
    }
}

// ---------------------------------------------------------------------------------------
// 4. The sliding-mode law against the exact dynamics.
// ---------------------------------------------------------------------------------------

/// `s-dot` of the sliding variable when the total force `force_n` acts on the plant `p`.
fn sliding_rate(p: &CraneParams, g: &SmcGains, s: &State, force_n: f64) -> f64 {
    let acc = accelerations(p, s, force_n);
    acc.x_m_per_s2
        + g.lambda11 * s.v_m_per_s
        + g.alpha21 * acc.theta_rad_per_s2
        + g.lambda21 * s.omega_rad_per_s
}

fn sliding_variable(g: &SmcGains, s: &State, target_m: f64) -> f64 {
    s.v_m_per_s
        + g.lambda11 * (s.x_m - target_m)
        + g.alpha21 * s.omega_rad_per_s
        + g.lambda21 * s.theta_rad
}

/// Eq. (45) as printed, `sgn` replaced by `tanh(c s)`: the switching term with
/// `switching_sign` (`+1` as printed), its factor `M + m_p sin(62 theta)` read literally
/// when `literal_sin62`, else as `M + m_p sin² theta`.
fn printed_eq45(
    p: &CraneParams,
    g: &SmcGains,
    st: &State,
    target_m: f64,
    switching_sign: f64,
    literal_sin62: bool,
) -> f64 {
    let (big_m, m, l, grav) = (
        p.trolley_mass_kg,
        p.payload_mass_kg,
        p.rope_length_m,
        p.gravity_m_per_s2,
    );
    let (sin, cos) = st.theta_rad.sin_cos();
    let w = st.omega_rad_per_s;
    let s = sliding_variable(g, st, target_m);
    let d = big_m + m * sin * sin;
    let d_switch = if literal_sin62 {
        big_m + m * (62.0 * st.theta_rad).sin()
    } else {
        d
    };
    switching_sign * d_switch * l / (l - g.alpha21 * cos) * g.ks * (g.tanh_gain * s).tanh()
        - m * sin * (grav * cos + l * w * w)
        - d * l / (l - g.alpha21 * cos)
            * (g.lambda11 * st.v_m_per_s + g.lambda21 * w - g.alpha21 * grav / l * sin)
}

fn state_strategy() -> impl Strategy<Value = State> {
    (-1.0..1.0f64, -2.0..2.0f64, -1.4..1.4f64, -4.0..4.0f64).prop_map(|(x, v, th, w)| State {
        x_m: x,
        v_m_per_s: v,
        theta_rad: th,
        omega_rad_per_s: w,
    })
}

fn model_strategy() -> impl Strategy<Value = CraneParams> {
    (0.5..5.0f64, 0.05..5.0f64, 0.3..2.0f64).prop_map(|(big_m, m, l)| CraneParams {
        trolley_mass_kg: big_m,
        payload_mass_kg: m,
        rope_length_m: l,
        gravity_m_per_s2: 9.8,
    })
}

fn gains_strategy() -> impl Strategy<Value = (f64, f64, f64, f64, f64)> {
    // lambda11, lambda21, alpha21 as a fraction of l, ks, tanh gain
    (
        0.1..5.0f64,
        -5.0..5.0f64,
        -0.95..0.95f64,
        0.0..5.0f64,
        0.5..50.0f64,
    )
}

fn tolerance(terms: &[f64]) -> f64 {
    1e-10 * (1.0 + terms.iter().map(|t| t.abs()).sum::<f64>())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn smc_law_enforces_the_reaching_law_on_the_exact_model(
        st in state_strategy(),
        target in -1.0..1.0f64,
    ) {
        let p = CraneParams::PAPER;
        let g = SmcGains::PAPER;
        let mut smc = Smc::new(&p, g, None, PERIOD_S).expect("valid");
        let sp = Setpoint { target_m: target };
        let out = smc.step(&st, &sp);
        let s = sliding_variable(&g, &st, target);
        prop_assert!((out.diagnostics.sliding_surface - s).abs() < 1e-12);
        let s_dot = sliding_rate(&p, &g, &st, out.force_n);
        let want = -g.ks * (g.tanh_gain * s).tanh();
        prop_assert!(
            (s_dot - want).abs() < tolerance(&[out.force_n, s_dot, st.omega_rad_per_s.powi(2)]),
            "s-dot {} vs {}", s_dot, want
        );
    }

    #[test]
    fn smc_law_enforces_the_reaching_law_for_any_model_and_gains(
        st in state_strategy(),
        p in model_strategy(),
        (l11, l21, a_frac, ks, c) in gains_strategy(),
    ) {
        let g = SmcGains {
            lambda11: l11,
            lambda21: l21,
            alpha21: a_frac * p.rope_length_m,
            ks,
            tanh_gain: c,
        };
        let mut smc = Smc::new(&p, g, None, PERIOD_S).expect("valid");
        let out = smc.step(&st, &TARGET);
        let s = sliding_variable(&g, &st, TARGET.target_m);
        let s_dot = sliding_rate(&p, &g, &st, out.force_n);
        let want = -g.ks * (g.tanh_gain * s).tanh();
        // The gain l / (l - alpha21 cos) reaches 20 at |alpha21| = 0.95 l.
        prop_assert!(
            (s_dot - want).abs() < 20.0 * tolerance(&[out.force_n, s_dot, st.omega_rad_per_s.powi(2)]),
            "s-dot {} vs {}", s_dot, want
        );
    }

    #[test]
    fn printed_switching_sign_reverses_the_reaching_law(
        st in state_strategy(),
        target in -1.0..1.0f64,
    ) {
        let p = CraneParams::PAPER;
        let g = SmcGains::PAPER;
        let u = printed_eq45(&p, &g, &st, target, 1.0, false);
        let s = sliding_variable(&g, &st, target);
        let s_dot = sliding_rate(&p, &g, &st, u);
        let reversed = g.ks * (g.tanh_gain * s).tanh();
        prop_assert!(
            (s_dot - reversed).abs() < tolerance(&[u, s_dot, st.omega_rad_per_s.powi(2)]),
            "s-dot {} vs {}", s_dot, reversed
        );
        // Away from the surface the printed law pushes s away from zero.
        if s.abs() > 1e-3 {
            prop_assert!(s * s_dot > 0.0);
        }
        // The corrected law differs from it exactly by the switching term's sign.
        let mut smc = Smc::new(&p, g, None, PERIOD_S).expect("valid");
        let corrected = smc.step(&st, &Setpoint { target_m: target }).force_n;
        let corrected_local = printed_eq45(&p, &g, &st, target, -1.0, false);
        prop_assert!((corrected - corrected_local).abs() < tolerance(&[corrected, u]));
    }
}

#[test]
fn printed_sin_62_theta_breaks_the_reaching_law_off_vertical() {
    let p = CraneParams::PAPER;
    let g = SmcGains::PAPER;
    let m = p.payload_mass_kg;
    // Sign corrected, but the switching factor read as M + m_p sin(62 theta).
    for theta in [0.0, 0.01, 0.03, 0.05, -0.05, 0.2] {
        let st = State {
            x_m: 0.1,
            v_m_per_s: 0.2,
            theta_rad: theta,
            omega_rad_per_s: 0.1,
        };
        let s = sliding_variable(&g, &st, TARGET.target_m);
        let u = printed_eq45(&p, &g, &st, TARGET.target_m, -1.0, true);
        let s_dot = sliding_rate(&p, &g, &st, u);
        let want = -g.ks * (g.tanh_gain * s).tanh();
        // The error in s-dot is the misread factor times the switching term, over D.
        let sin = theta.sin();
        let error =
            -m * ((62.0 * theta).sin() - sin * sin) * g.ks * (g.tanh_gain * s).tanh() / p.d(theta);
        assert!((s_dot - want - error).abs() < 1e-12, "theta {theta}");
        if theta == 0.0 {
            assert!((s_dot - want).abs() < 1e-12);
        }
    }
    // Three degrees off vertical the reaching rate is already off by ~0.035 m/s² (3 %).
    let st = State {
        theta_rad: 0.05,
        ..State::REST
    };
    let u = printed_eq45(&p, &g, &st, TARGET.target_m, -1.0, true);
    let s = sliding_variable(&g, &st, TARGET.target_m);
    let broken = sliding_rate(&p, &g, &st, u) + g.ks * (g.tanh_gain * s).tanh();
    assert!(broken.abs() > 0.03, "{broken}");
    // With m_p > M the misread factor M + m_p sin(62 theta) even changes sign, reversing
    // the switching term at some angles.
    let heavy = CraneParams {
        payload_mass_kg: 2.0 * p.trolley_mass_kg,
        ..p
    };
    let theta = -std::f64::consts::FRAC_PI_2 / 62.0;
    assert!(heavy.trolley_mass_kg + heavy.payload_mass_kg * (62.0 * theta).sin() < 0.0);
}

#[test]
fn printed_switching_sign_drives_the_trolley_away() {
    let p = CraneParams::PAPER;
    let g = SmcGains::PAPER;
    let plant = Plant::new(p, Friction::NONE, Disturbance::None, PERIOD_S, 4);
    let mut st = State::REST;
    let steps = (3.0 / PERIOD_S) as usize;
    for k in 0..steps {
        let u = printed_eq45(&p, &g, &st, TARGET.target_m, 1.0, false);
        st = plant.advance(st, k as f64 * PERIOD_S, u);
    }
    let s = sliding_variable(&g, &st, TARGET.target_m);
    // s(0) = -lambda11 x_d = -0.48 and s-dot = +ks tanh(10 s) <= -1.2 tanh(4.8) while
    // s < -0.48: after 3 s, s <= -0.48 - 3.6 (up to the zero-order hold).
    assert!(s < -4.0, "s = {s}");
    // The trolley heads the wrong way and is past -0.5 m, nowhere near +0.4 m.
    assert!(st.x_m < -0.5, "x = {}", st.x_m);
}

// ---------------------------------------------------------------------------------------
// 5. Closed loops on the plant.
// ---------------------------------------------------------------------------------------

struct Run {
    x_m: Vec<f64>,
    last: State,
    max_swing_rad: f64,
    last_force_n: f64,
    /// First time from which the trolley stays within 3 mm of the target.
    settled_s: Option<f64>,
}

fn run(friction: Friction, duration_s: f64, mut law: impl FnMut(&State) -> f64) -> Run {
    let plant = Plant::new(
        CraneParams::PAPER,
        friction,
        Disturbance::None,
        PERIOD_S,
        10,
    );
    let steps = (duration_s / PERIOD_S).round() as usize;
    let mut st = State::REST;
    let mut out = Run {
        x_m: Vec::with_capacity(steps),
        last: st,
        max_swing_rad: 0.0,
        last_force_n: 0.0,
        settled_s: None,
    };
    for k in 0..steps {
        let u = law(&st);
        out.last_force_n = u;
        st = plant.advance(st, k as f64 * PERIOD_S, u);
        out.x_m.push(st.x_m);
        out.max_swing_rad = out.max_swing_rad.max(st.theta_rad.abs());
        if (st.x_m - TARGET.target_m).abs() > 0.003 {
            out.settled_s = None;
        } else if out.settled_s.is_none() {
            out.settled_s = Some((k + 1) as f64 * PERIOD_S);
        }
    }
    out.last = st;
    out
}

fn run_controller(c: &mut impl Controller, friction: Friction, duration_s: f64) -> Run {
    run(friction, duration_s, |s| c.step(s, &TARGET).force_n)
}

fn assert_settled(r: &Run, what: &str) {
    let e = r.last.x_m - TARGET.target_m;
    assert!(r.settled_s.is_some(), "{what}: not within 3 mm, error {e}");
    assert!(e.abs() < 0.003, "{what}: error {e}");
    assert!(
        r.max_swing_rad < 5f64.to_radians(),
        "{what}: swing {}",
        r.max_swing_rad
    );
    assert!(
        r.last.theta_rad.abs() < 0.1f64.to_radians(),
        "{what}: residual swing"
    );
    assert!(r.last.v_m_per_s.abs() < 0.005, "{what}: still moving");
}

#[test]
fn lqr_and_smc_reach_the_target_without_friction() {
    let p = CraneParams::PAPER;
    // Observed: settled (3 mm) after 5.04 s, max swing 3.63°, max force 4 N.
    let mut designed = Lqr::new(
        &p,
        LqrGain::Riccati {
            q_diag: PAPER_Q,
            r: PAPER_R,
        },
        None,
        PERIOD_S,
    )
    .expect("design");
    let r = run_controller(&mut designed, Friction::NONE, 10.0);
    assert_settled(&r, "LQR from the printed Q, R");

    // Observed: settled after 6.46 s, max swing 2.06°.
    let mut printed = Lqr::new(&p, LqrGain::Direct { k: PAPER_K }, None, PERIOD_S).expect("K");
    let r = run_controller(&mut printed, Friction::NONE, 10.0);
    assert_settled(&r, "LQR with the printed K");

    // Observed: settled after 3.51 s, max swing 4.49°, max force 2.56 N.
    let mut smc = Smc::new(&p, SmcGains::PAPER, None, PERIOD_S).expect("gains");
    let r = run_controller(&mut smc, Friction::NONE, 10.0);
    assert_settled(&r, "SMC");
}

#[test]
fn lqr_with_the_papers_gain_stalls_on_friction_without_feedforward() {
    let p = CraneParams::PAPER;
    let mut lqr = Lqr::new(&p, LqrGain::Direct { k: PAPER_K }, None, PERIOD_S).expect("K");
    let r = run_controller(&mut lqr, RIG_FRICTION, 10.0);
    // K1 (x_d - x) is the only lasting drive; it exceeds f1 = 1 N only while the error
    // is above f1 / K1 = 0.32 m, so from the start (0.4 m) the trolley barely breaks away
    // and then creeps at the few mm/s where the smooth Coulomb term f1 tanh(v / 0.01)
    // balances the drive. Observed: x(10 s) = 0.167 m, 23 cm short.
    let error = TARGET.target_m - r.last.x_m;
    assert!(error > 0.03, "error {error}");
    // It has not passed the target either, and the force it commands is below the
    // Coulomb level: the stall mechanism.
    assert!(r.x_m.iter().all(|&x| x < TARGET.target_m));
    assert!(r.last_force_n.abs() < RIG_FRICTION.coulomb_n);
}

#[test]
fn feedforward_restores_the_frictionless_response() {
    let p = CraneParams::PAPER;
    let ff = FrictionFeedForward {
        identified: RIG_FRICTION,
    };
    let mut with_ff = Lqr::new(&p, LqrGain::Direct { k: PAPER_K }, Some(ff), PERIOD_S).expect("K");
    let compensated = run_controller(&mut with_ff, RIG_FRICTION, 10.0);
    assert_settled(&compensated, "LQR with the printed K and feed-forward");
    let mut plain = Lqr::new(&p, LqrGain::Direct { k: PAPER_K }, None, PERIOD_S).expect("K");
    let frictionless = run_controller(&mut plain, Friction::NONE, 10.0);
    // The feed-forward cancels the friction up to the zero-order hold (the friction
    // changes within a period, the compensation does not), so the response is the
    // frictionless one to well under a millimetre.
    let worst = compensated
        .x_m
        .iter()
        .zip(frictionless.x_m.iter())
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(worst < 1e-3, "deviation {worst}");

    // The same for SMC.
    let mut smc_ff = Smc::new(&p, SmcGains::PAPER, Some(ff), PERIOD_S).expect("gains");
    let r = run_controller(&mut smc_ff, RIG_FRICTION, 10.0);
    assert_settled(&r, "SMC with feed-forward");
}

// ---------------------------------------------------------------------------------------
// 6. Feed-forward bookkeeping, construction checks, the trait.
// ---------------------------------------------------------------------------------------

#[test]
fn feedforward_is_reported_and_included_in_the_force() {
    let p = CraneParams::PAPER;
    let ff = FrictionFeedForward {
        identified: RIG_FRICTION,
    };
    let mut lqr_ff = Lqr::new(&p, LqrGain::Direct { k: PAPER_K }, Some(ff), PERIOD_S).unwrap();
    let mut lqr = Lqr::new(&p, LqrGain::Direct { k: PAPER_K }, None, PERIOD_S).unwrap();
    let mut smc_ff = Smc::new(&p, SmcGains::PAPER, Some(ff), PERIOD_S).unwrap();
    let mut smc = Smc::new(&p, SmcGains::PAPER, None, PERIOD_S).unwrap();
    for v in [-0.5, -0.004, 0.0, 0.002, 0.05, 1.0] {
        let st = State {
            x_m: 0.1,
            v_m_per_s: v,
            theta_rad: 0.03,
            omega_rad_per_s: -0.2,
        };
        let expected_ff = -RIG_FRICTION.force_n(v);
        // It opposes the friction: along the motion.
        assert!(expected_ff * v >= 0.0);

        let with = lqr_ff.step(&st, &TARGET);
        let without = lqr.step(&st, &TARGET);
        assert_eq!(with.diagnostics.feedforward_n, expected_ff);
        assert_eq!(without.diagnostics.feedforward_n, 0.0);
        let x = [
            st.x_m - TARGET.target_m,
            v,
            st.theta_rad,
            st.omega_rad_per_s,
        ];
        assert_eq!(with.diagnostics.errors, x);
        let feedback: f64 = PAPER_K.iter().zip(x.iter()).map(|(k, e)| -k * e).sum();
        assert!((without.force_n - feedback).abs() < 1e-12);
        assert!((with.force_n - (feedback + expected_ff)).abs() < 1e-12);

        let with = smc_ff.step(&st, &TARGET);
        let without = smc.step(&st, &TARGET);
        assert_eq!(with.diagnostics.feedforward_n, expected_ff);
        assert_eq!(without.diagnostics.feedforward_n, 0.0);
        assert_eq!(with.diagnostics.errors, x);
        assert_eq!(
            with.diagnostics.sliding_surface,
            without.diagnostics.sliding_surface
        );
        assert!((with.force_n - (without.force_n + expected_ff)).abs() < 1e-12);
    }
}

#[test]
fn design_rejects_invalid_parameters() {
    let p = CraneParams::PAPER;
    let name_of_lqr = |r: Result<Lqr, LqrDesignError>| match r {
        Err(LqrDesignError::InvalidValue { name, .. }) => name,
        other => panic!("expected InvalidValue, got {other:?}"),
    };
    let direct = LqrGain::Direct { k: PAPER_K };
    for period in [0.0, -1e-3, f64::NAN, f64::INFINITY] {
        assert_eq!(name_of_lqr(Lqr::new(&p, direct, None, period)), "period_s");
    }
    let mut k = PAPER_K;
    k[1] = f64::NAN;
    assert_eq!(
        name_of_lqr(Lqr::new(&p, LqrGain::Direct { k }, None, PERIOD_S)),
        "k[1]"
    );
    let riccati = |q_diag, r| LqrGain::Riccati { q_diag, r };
    assert_eq!(
        name_of_lqr(Lqr::new(&p, riccati(PAPER_Q, 0.0), None, PERIOD_S)),
        "r"
    );
    assert_eq!(
        name_of_lqr(Lqr::new(
            &p,
            riccati([10.0, 10.0, -50.0, 0.1], 0.1),
            None,
            PERIOD_S
        )),
        "q_diag[2]"
    );
    let bad_model = CraneParams {
        rope_length_m: 0.0,
        ..p
    };
    assert_eq!(
        name_of_lqr(Lqr::new(&bad_model, riccati(PAPER_Q, 0.1), None, PERIOD_S)),
        "rope_length_m"
    );
    let bad_ff = FrictionFeedForward {
        identified: Friction {
            coulomb_velocity_m_per_s: 0.0,
            ..RIG_FRICTION
        },
    };
    assert_eq!(
        name_of_lqr(Lqr::new(&p, direct, Some(bad_ff), PERIOD_S)),
        "feedforward.coulomb_velocity_m_per_s"
    );
    let message = Lqr::new(&p, riccati(PAPER_Q, -2.0), None, PERIOD_S)
        .unwrap_err()
        .to_string();
    assert!(message.contains("r = -2"), "{message}");
    // No weight on anything: no stabilising Riccati solution.
    assert!(matches!(
        Lqr::new(&p, riccati([0.0; 4], 1.0), None, PERIOD_S),
        Err(LqrDesignError::Care(_))
    ));

    let name_of_smc = |r: Result<Smc, SmcDesignError>| match r {
        Err(SmcDesignError::InvalidValue { name, .. }) => name,
        other => panic!("expected InvalidValue, got {other:?}"),
    };
    let with = |f: fn(&mut SmcGains)| {
        let mut g = SmcGains::PAPER;
        f(&mut g);
        g
    };
    // l - alpha21 cos(theta) vanishes for some theta as soon as |alpha21| >= l = 0.8.
    for g in [
        with(|g| g.alpha21 = 0.8),
        with(|g| g.alpha21 = -0.8),
        with(|g| g.alpha21 = 2.0),
    ] {
        assert_eq!(name_of_smc(Smc::new(&p, g, None, PERIOD_S)), "alpha21");
    }
    assert!(Smc::new(&p, with(|g| g.alpha21 = 0.79), None, PERIOD_S).is_ok());
    let message = Smc::new(&p, with(|g| g.alpha21 = 0.8), None, PERIOD_S)
        .unwrap_err()
        .to_string();
    assert!(message.contains("alpha21 = 0.8"), "{message}");
    for (g, name) in [
        (with(|g| g.lambda11 = f64::NAN), "lambda11"),
        (with(|g| g.lambda11 = 0.0), "lambda11"),
        (with(|g| g.lambda21 = f64::INFINITY), "lambda21"),
        (with(|g| g.ks = -1.0), "ks"),
        (with(|g| g.tanh_gain = 0.0), "tanh_gain"),
    ] {
        assert_eq!(name_of_smc(Smc::new(&p, g, None, PERIOD_S)), name);
    }
    assert_eq!(
        name_of_smc(Smc::new(&p, SmcGains::PAPER, None, 0.0)),
        "period_s"
    );
}

#[test]
fn laws_are_static_and_named() {
    let p = CraneParams::PAPER;
    let mut lqr = Lqr::new(&p, LqrGain::Direct { k: PAPER_K }, None, 0.002).unwrap();
    let mut smc = Smc::new(&p, SmcGains::PAPER, None, 0.004).unwrap();
    assert_eq!((lqr.name(), lqr.period_s()), ("lqr", 0.002));
    assert_eq!((smc.name(), smc.period_s()), ("smc", 0.004));
    assert_eq!(lqr.gain(), PAPER_K);
    let st = State {
        x_m: 0.2,
        v_m_per_s: 0.1,
        theta_rad: -0.02,
        omega_rad_per_s: 0.3,
    };
    let a = (lqr.step(&st, &TARGET), smc.step(&st, &TARGET));
    lqr.reset();
    smc.reset();
    let b = (lqr.step(&st, &TARGET), smc.step(&st, &TARGET));
    assert_eq!(a, b);
    // The documented Riccati helpers agree with the controller's design.
    let (a_lin, b_lin) = linearise(&p);
    assert_eq!(
        riccati_gain(&a_lin, &b_lin, PAPER_Q, PAPER_R),
        designed(PAPER_Q, PAPER_R)
    );
}
