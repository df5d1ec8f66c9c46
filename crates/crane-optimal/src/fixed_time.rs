//! For a fixed move time `T`: the least achievable swing `s*(T)`, by sequential linear
//! programming (SLP) with a trust region on the nonlinear plant.

use crane_plant::{CraneParams, Disturbance, Friction, Plant, State};

use crate::lp::{Lp, LpFailure, StepData};

/// Everything the fixed-time problem needs besides `T`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Setup {
    pub params: CraneParams,
    pub friction: Friction,
    pub intervals: usize,
    /// RK4 steps per interval (even).
    pub substeps: u32,
    /// `D > 0`.
    pub distance_m: f64,
    pub max_force_n: f64,
    /// The swing limit: here only a scale (penalty weights, tolerances).
    pub swing_scale_rad: f64,
    /// Relative terminal tolerance (see [`crate::SolverOptions::terminal_tolerance`]).
    pub terminal_tolerance: f64,
    /// The SLP stops when the linear model predicts less decrease of the swing than
    /// this times the swing limit.
    pub step_tolerance: f64,
    pub max_iterations: usize,
}

/// The result for one `T`.
#[derive(Debug, Clone)]
pub(crate) struct FixedTime {
    pub force_n: Vec<f64>,
    pub sim: Sim,
    /// Largest `|theta|` over the grid points and midpoints of the simulation.
    pub swing_rad: f64,
    /// State at `T` minus the target.
    pub terminal_error: [f64; 4],
    /// `true` when every terminal error is within the tolerance.
    pub feasible: bool,
    /// The largest terminal error relative to its scale.
    pub relative_terminal_error: f64,
    /// The trust radius at the end, a good start for a nearby `T`.
    pub trust_n: f64,
    /// LPs solved.
    pub lp_solves: usize,
}

/// The failure of the fixed-time problem: the LP solver's, with the SLP iteration.
#[derive(Debug)]
pub(crate) struct LpError {
    pub failure: LpFailure,
    pub iteration: usize,
}

/// Finite-difference steps of the Jacobian (v, theta, omega, u), central differences.
const FD_STEP: [f64; 4] = [1e-6, 1e-6, 1e-6, 1e-5];

/// The plant over half an interval: `h / 2` with half the RK4 steps. Two of its periods
/// are exactly one period of `Plant::new(.., h, substeps)` (the same RK4 steps, bit for
/// bit), so the trajectory at the grid points is the one `Plant::advance` gives.
fn half_plant(setup: &Setup, h: f64) -> Plant {
    Plant::new(
        setup.params,
        setup.friction,
        Disturbance::None,
        0.5 * h,
        (setup.substeps / 2).max(1),
    )
}

/// A simulated trajectory: the states at the grid points `t_k = k h` (`N + 1`) and at
/// the interval midpoints `t_k + h / 2` (`N`).
#[derive(Debug, Clone)]
pub(crate) struct Sim {
    pub grid: Vec<[f64; 4]>,
    pub mid: Vec<[f64; 4]>,
}

fn interval(half: &Plant, x: [f64; 4], t: f64, u: f64) -> ([f64; 4], [f64; 4]) {
    let m = half.advance(State::from_array(x), t, u);
    let e = half.advance(m, t + half.period_s(), u);
    (m.to_array(), e.to_array())
}

/// The nonlinear simulation of `u` from rest at 0.
fn simulate(half: &Plant, u: &[f64]) -> Sim {
    let h = 2.0 * half.period_s();
    let mut x = State::REST.to_array();
    let mut grid = Vec::with_capacity(u.len() + 1);
    let mut mid = Vec::with_capacity(u.len());
    grid.push(x);
    for (k, &uk) in u.iter().enumerate() {
        let (m, e) = interval(half, x, k as f64 * h, uk);
        mid.push(m);
        grid.push(e);
        x = e;
    }
    Sim { grid, mid }
}

/// Largest `|theta|` at the grid points and midpoints (infinite if any is not finite).
fn swing_of(sim: &Sim) -> f64 {
    let mut swing = 0.0_f64;
    for s in sim.grid.iter().chain(&sim.mid) {
        if !s.iter().all(|x| x.is_finite()) {
            return f64::INFINITY;
        }
        swing = swing.max(s[2].abs());
    }
    swing
}

/// The state at `T` minus the target `(D, 0, 0, 0)`.
fn error_of(sim: &Sim, distance_m: f64) -> [f64; 4] {
    let last = sim.grid.last().copied().unwrap_or([f64::NAN; 4]);
    [last[0] - distance_m, last[1], last[2], last[3]]
}

/// The scales of the terminal conditions: `|D|`, `|D| / T`, `theta_max`, `theta_max / T`.
fn terminal_scales(setup: &Setup, t: f64) -> [f64; 4] {
    let (d, s) = (setup.distance_m, setup.swing_scale_rad);
    [d, d / t, s, s / t]
}

fn within(err: &[f64; 4], scales: &[f64; 4], tol: f64) -> bool {
    (0..4).all(|i| err[i].abs() <= tol * scales[i])
}

/// The l1 merit function `swing + sum_i w_i |error_i|`.
fn merit(swing: f64, err: &[f64; 4], w: &[f64; 4]) -> f64 {
    let m = swing + (0..4).map(|i| w[i] * err[i].abs()).sum::<f64>();
    if m.is_nan() { f64::INFINITY } else { m }
}

/// Penalty weights of the terminal conditions: a hundred times the natural size of
/// their Lagrange multipliers in the minimum-swing problem (`theta_max` per scale of
/// each condition, `1 / omega` for the rope rate), so that the l1 penalty is exact.
fn weights(setup: &Setup, t: f64) -> [f64; 4] {
    let s = setup.swing_scale_rad;
    let d = setup.distance_m;
    let wn = setup.params.free_swing_frequency_rad_per_s();
    const K: f64 = 100.0;
    let w = [K * s / d, K * s * t / d, K, K / wn];
    w.map(|x| if x.is_finite() { x } else { K })
}

/// The trajectory's linearisation: per interval `A_k`, `B_k` of the whole interval and
/// the `theta` row of the first half's Jacobians (the midpoint's sensitivity).
struct Lin {
    a: Vec<[[f64; 4]; 4]>,
    b: Vec<[f64; 4]>,
    mid_a: Vec<[f64; 4]>,
    mid_b: Vec<f64>,
}

/// Central finite differences of each interval's map along the trajectory.
fn linearise(half: &Plant, sim: &Sim, u: &[f64]) -> Lin {
    let n = u.len();
    let h = 2.0 * half.period_s();
    let mut lin = Lin {
        a: Vec::with_capacity(n),
        b: Vec::with_capacity(n),
        mid_a: Vec::with_capacity(n),
        mid_b: Vec::with_capacity(n),
    };
    for (k, &uk) in u.iter().enumerate() {
        let t = k as f64 * h;
        let x = sim.grid[k];
        let mut a = [[0.0; 4]; 4];
        let mut ma = [0.0; 4];
        // The dynamics do not depend on the position: its column is exactly e_0.
        a[0][0] = 1.0;
        for c in 1..4 {
            let d = FD_STEP[c - 1];
            let (mut xp, mut xm) = (x, x);
            xp[c] += d;
            xm[c] -= d;
            let (mp, ep) = interval(half, xp, t, uk);
            let (mm, em) = interval(half, xm, t, uk);
            for r in 0..4 {
                a[r][c] = (ep[r] - em[r]) / (2.0 * d);
            }
            ma[c] = (mp[2] - mm[2]) / (2.0 * d);
        }
        let d = FD_STEP[3];
        let (mp, ep) = interval(half, x, t, uk + d);
        let (mm, em) = interval(half, x, t, uk - d);
        let mut b = [0.0; 4];
        for r in 0..4 {
            b[r] = (ep[r] - em[r]) / (2.0 * d);
        }
        lin.a.push(a);
        lin.b.push(b);
        lin.mid_a.push(ma);
        lin.mid_b.push((mp[2] - mm[2]) / (2.0 * d));
    }
    lin
}

/// The least achievable swing for move time `t`, starting from the forces `u0`.
///
/// Each iteration linearises the nonlinear simulation, solves the step LP within the
/// trust region, applies the step, restores the terminal conditions (a second-order
/// correction, [`project`]) and accepts the result if the actual decrease of the merit
/// function is at least a tenth of the predicted one; the trust radius grows after good
/// steps and shrinks after poor ones.
pub(crate) fn min_swing(
    lp: &mut Lp,
    setup: &Setup,
    t: f64,
    u0: &[f64],
    trust0: f64,
) -> Result<FixedTime, LpError> {
    let n = setup.intervals;
    let umax = setup.max_force_n;
    let h = t / n as f64;
    let half = half_plant(setup, h);
    let w = weights(setup, t);
    let scales = terminal_scales(setup, t);
    let tol = setup.terminal_tolerance;
    let mut u: Vec<f64> = (0..n)
        .map(|k| u0.get(k).copied().unwrap_or(0.0).clamp(-umax, umax))
        .map(|x| if x.is_finite() { x } else { 0.0 })
        .collect();
    let mut sim = simulate(&half, &u);
    let mut err = error_of(&sim, setup.distance_m);
    for _ in 0..2 {
        if within(&err, &scales, tol) {
            break;
        }
        let lin = linearise(&half, &sim, &u);
        let jac = sensitivities(&lin);
        project(setup, &half, &scales, &jac, &mut u, &mut sim, &mut err, 6);
    }
    let mut phi = merit(swing_of(&sim), &err, &w);
    let mut trust = trust0.clamp(1e-6 * umax, 2.0 * umax);
    let eps = setup.step_tolerance * setup.swing_scale_rad;
    let mut iterations = 0;
    let mut lin = linearise(&half, &sim, &u);
    let mut jac = sensitivities(&lin);
    let mut fresh = true;
    let mut lo = vec![0.0; n];
    let mut hi = vec![0.0; n];
    while iterations < setup.max_iterations {
        if !fresh {
            lin = linearise(&half, &sim, &u);
            jac = sensitivities(&lin);
            fresh = true;
        }
        iterations += 1;
        for k in 0..n {
            lo[k] = (-umax - u[k]).max(-trust).min(0.0);
            hi[k] = (umax - u[k]).min(trust).max(0.0);
        }
        let theta: Vec<f64> = sim.grid.iter().skip(1).map(|s| s[2]).collect();
        let mid_theta: Vec<f64> = sim.mid.iter().map(|s| s[2]).collect();
        let data = StepData {
            a: &lin.a,
            b: &lin.b,
            theta: &theta,
            mid_theta: &mid_theta,
            mid_a: &lin.mid_a,
            mid_b: &lin.mid_b,
            du_lo: &lo,
            du_hi: &hi,
            terminal_rhs: [-err[0], -err[1], -err[2], -err[3]],
            weights: w,
        };
        let step = lp.solve(&data).map_err(|failure| LpError {
            failure,
            iteration: iterations,
        })?;
        let du: Vec<f64> = (0..n).map(|k| step.du[k].clamp(lo[k], hi[k])).collect();
        // The decrease the linear model predicts, from the step propagated exactly
        // through the linearisation (not the LP solver's own, less accurate, states).
        let pred = phi - linear_merit(&lin, &sim, &err, &du, &w);
        if pred.is_nan() || pred <= eps {
            break;
        }
        let step_len = du.iter().fold(0.0_f64, |m, d| m.max(d.abs()));
        let mut u_new: Vec<f64> = u
            .iter()
            .zip(&du)
            .map(|(x, d)| (x + d).clamp(-umax, umax))
            .collect();
        let mut sim_new = simulate(&half, &u_new);
        let mut err_new = error_of(&sim_new, setup.distance_m);
        project(
            setup,
            &half,
            &scales,
            &jac,
            &mut u_new,
            &mut sim_new,
            &mut err_new,
            4,
        );
        let phi_new = merit(swing_of(&sim_new), &err_new, &w);
        let rho = if phi_new.is_finite() {
            (phi - phi_new) / pred
        } else {
            -1.0
        };
        if rho >= 0.1 {
            u = u_new;
            sim = sim_new;
            err = err_new;
            phi = phi_new;
            fresh = false;
            if rho > 0.75 && step_len > 0.5 * trust {
                trust = (2.0 * trust).min(2.0 * umax);
            }
        }
        if rho < 0.25 {
            trust = 0.25 * step_len.min(trust);
        }
        if trust < 1e-10 * umax {
            break;
        }
    }
    if !within(&err, &scales, tol) {
        let lin = linearise(&half, &sim, &u);
        let jac = sensitivities(&lin);
        project(setup, &half, &scales, &jac, &mut u, &mut sim, &mut err, 6);
    }
    let feasible = within(&err, &scales, tol);
    let relative = (0..4).fold(0.0_f64, |m, i| m.max(err[i].abs() / scales[i]));
    Ok(FixedTime {
        relative_terminal_error: if relative.is_nan() {
            f64::INFINITY
        } else {
            relative
        },
        swing_rad: swing_of(&sim),
        force_n: u,
        sim,
        terminal_error: err,
        feasible,
        trust_n: trust,
        lp_solves: iterations,
    })
}

/// The merit function of the linear model after the step `du`.
fn linear_merit(lin: &Lin, sim: &Sim, err: &[f64; 4], du: &[f64], w: &[f64; 4]) -> f64 {
    let mut dx = [0.0; 4];
    let mut swing = 0.0_f64;
    for (k, &duk) in du.iter().enumerate() {
        let dmid: f64 = (0..4).map(|c| lin.mid_a[k][c] * dx[c]).sum::<f64>() + lin.mid_b[k] * duk;
        swing = swing.max((sim.mid[k][2] + dmid).abs());
        let mut next = mat_vec(&lin.a[k], &dx);
        for (r, x) in next.iter_mut().enumerate() {
            *x += lin.b[k][r] * duk;
        }
        dx = next;
        swing = swing.max((sim.grid[k + 1][2] + dx[2]).abs());
    }
    merit(swing, &[0, 1, 2, 3].map(|i| err[i] + dx[i]), w)
}

/// `J_k = d x_N / d u_k` from the interval Jacobians.
fn sensitivities(lin: &Lin) -> Vec<[f64; 4]> {
    let n = lin.b.len();
    let mut phi = [[0.0; 4]; 4];
    for (i, row) in phi.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    let mut jac = vec![[0.0; 4]; n];
    for k in (0..n).rev() {
        jac[k] = mat_vec(&phi, &lin.b[k]);
        phi = mat_mul(&phi, &lin.a[k]);
    }
    jac
}

/// Newton's method on the terminal conditions alone, with the fixed sensitivities `jac`
/// (a chord method): the least-norm change of the forces that are not at the limit
/// which zeroes the linearised terminal error, at most `max_iter` times while the error
/// falls. It removes the second-order terminal error of an SLP step (and the LP
/// solver's round-off) while changing the swing only at that order.
#[allow(clippy::too_many_arguments)]
fn project(
    setup: &Setup,
    half: &Plant,
    scales: &[f64; 4],
    jac: &[[f64; 4]],
    u: &mut Vec<f64>,
    sim: &mut Sim,
    err: &mut [f64; 4],
    max_iter: usize,
) {
    let umax = setup.max_force_n;
    let norm = |e: &[f64; 4]| (0..4).fold(0.0_f64, |m, i| m.max(e[i].abs() / scales[i]));
    for _ in 0..max_iter {
        if within(err, scales, setup.terminal_tolerance) {
            return;
        }
        let free: Vec<bool> = u.iter().map(|x| x.abs() < umax * (1.0 - 1e-12)).collect();
        let mut g = [[0.0; 4]; 4];
        for (jk, _) in jac.iter().zip(&free).filter(|(_, f)| **f) {
            for r in 0..4 {
                for c in 0..4 {
                    g[r][c] += jk[r] * jk[c];
                }
            }
        }
        let Some(lambda) = solve4(g, err.map(|e| -e)) else {
            return;
        };
        let u_new: Vec<f64> = u
            .iter()
            .zip(jac)
            .zip(&free)
            .map(|((&uk, jk), &f)| {
                if f {
                    let d: f64 = (0..4).map(|r| jk[r] * lambda[r]).sum();
                    (uk + d).clamp(-umax, umax)
                } else {
                    uk
                }
            })
            .collect();
        let sim_new = simulate(half, &u_new);
        let err_new = error_of(&sim_new, setup.distance_m);
        let (new, old) = (norm(&err_new), norm(err));
        if new.is_nan() || new >= old {
            return;
        }
        *u = u_new;
        *sim = sim_new;
        *err = err_new;
    }
}

fn mat_vec(m: &[[f64; 4]; 4], v: &[f64; 4]) -> [f64; 4] {
    m.map(|row| (0..4).map(|c| row[c] * v[c]).sum())
}

fn mat_mul(x: &[[f64; 4]; 4], y: &[[f64; 4]; 4]) -> [[f64; 4]; 4] {
    let mut out = [[0.0; 4]; 4];
    for (r, row) in out.iter_mut().enumerate() {
        for (c, v) in row.iter_mut().enumerate() {
            *v = (0..4).map(|i| x[r][i] * y[i][c]).sum();
        }
    }
    out
}

/// `g x = rhs` by Gaussian elimination with partial pivoting; `None` if singular. The
/// matrix is first scaled symmetrically to a unit diagonal (the four rows have
/// different units).
fn solve4(mut g: [[f64; 4]; 4], mut rhs: [f64; 4]) -> Option<[f64; 4]> {
    let mut d = [0.0; 4];
    for i in 0..4 {
        if !(g[i][i] > 0.0 && g[i][i].is_finite()) {
            return None;
        }
        d[i] = 1.0 / g[i][i].sqrt();
    }
    for r in 0..4 {
        for c in 0..4 {
            g[r][c] *= d[r] * d[c];
        }
        rhs[r] *= d[r];
    }
    for col in 0..4 {
        let mut piv = col;
        for r in col + 1..4 {
            if g[r][col].abs() > g[piv][col].abs() {
                piv = r;
            }
        }
        let pivot = g[piv][col].abs();
        if pivot.is_nan() || pivot <= 1e-14 {
            return None;
        }
        g.swap(col, piv);
        rhs.swap(col, piv);
        let pivot_row = g[col];
        for r in col + 1..4 {
            let f = g[r][col] / pivot_row[col];
            for (x, p) in g[r].iter_mut().zip(pivot_row).skip(col) {
                *x -= f * p;
            }
            rhs[r] -= f * rhs[col];
        }
    }
    let mut x = [0.0; 4];
    for r in (0..4).rev() {
        let s: f64 = (r + 1..4).map(|c| g[r][c] * x[c]).sum();
        x[r] = (rhs[r] - s) / g[r][r];
    }
    for r in 0..4 {
        x[r] *= d[r];
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_half_intervals_are_one_plant_period_bit_for_bit() {
        let setup = Setup {
            params: CraneParams::PAPER,
            friction: Friction {
                coulomb_n: 1.0,
                coulomb_velocity_m_per_s: 0.01,
                quadratic_n_s2_per_m2: -0.5,
            },
            intervals: 10,
            substeps: 4,
            distance_m: 0.3,
            max_force_n: 30.0,
            swing_scale_rad: 0.03,
            terminal_tolerance: 1e-8,
            step_tolerance: 3e-5,
            max_iterations: 10,
        };
        let h = 0.0193;
        let full = Plant::new(setup.params, setup.friction, Disturbance::None, h, 4);
        let half = half_plant(&setup, h);
        let u = [30.0, -12.5, 3.25, 0.0, 7.0];
        let sim = simulate(&half, &u);
        let mut s = State::REST;
        for (k, &uk) in u.iter().enumerate() {
            s = full.advance(s, k as f64 * h, uk);
            assert_eq!(s.to_array(), sim.grid[k + 1]);
        }
    }

    #[test]
    fn solve4_solves_a_badly_scaled_system() {
        let g = [
            [1e-6, 2e-5, 0.0, 1e-7],
            [2e-5, 1.0, 0.5, 0.0],
            [0.0, 0.5, 4.0, 1e-3],
            [1e-7, 0.0, 1e-3, 1e-4],
        ];
        let x = [1.0, -2.0, 0.5, 3.0];
        let rhs = mat_vec(&g, &x);
        let y = solve4(g, rhs).unwrap_or([f64::NAN; 4]);
        for i in 0..4 {
            assert!((x[i] - y[i]).abs() < 1e-8, "{x:?} vs {y:?}");
        }
        assert!(solve4([[0.0; 4]; 4], rhs).is_none());
    }
}
