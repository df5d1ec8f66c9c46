//! The linear program of one sequential-linear-programming step, solved by Clarabel.
//!
//! Variables, interval by interval so that the constraint matrix is banded:
//! `[du_k, dx_{k+1} (4), s_k]` for `k = 0..N`, then `e+ (4)`, `e- (4)`. `du_k` is the
//! change of the force on interval `k`, `dx_k` the change of the state at grid point `k`
//! (`dx_0 = 0`: the start is fixed), `s_k` the swing level (one per interval, chained
//! equal, which keeps the matrix banded instead of one column touching every swing row)
//! and `e+ - e-` the elastic slack of the four terminal conditions.
//!
//! ```text
//! minimise    s_0 + sum_i w_i (e+_i + e-_i)
//! subject to  dx_{k+1} = A_k dx_k + B_k du_k                      (linearised dynamics)
//!             s_k = s_{k+1}
//!             dx_N - e+ + e- = target - xbar_N                     (terminal conditions)
//!             |thetabar_{k+1} + dtheta_{k+1}| <= s_k               (swing at grid points)
//!             |thetabar_mid,k + C_k dx_k + D_k du_k| <= s_k        (swing at midpoints)
//!             lo_k <= du_k <= hi_k                                 (force limit, trust region)
//!             e+, e- >= 0
//! ```

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

/// The data of one step, linearised about the current trajectory.
pub(crate) struct StepData<'a> {
    /// `A_k = d x_{k+1} / d x_k`, one per interval.
    pub a: &'a [[[f64; 4]; 4]],
    /// `B_k = d x_{k+1} / d u_k`, one per interval.
    pub b: &'a [[f64; 4]],
    /// `theta` of the current trajectory at grid points `1..=N`.
    pub theta: &'a [f64],
    /// `theta` of the current trajectory at the interval midpoints.
    pub mid_theta: &'a [f64],
    /// `C_k = d theta_mid,k / d x_k`.
    pub mid_a: &'a [[f64; 4]],
    /// `D_k = d theta_mid,k / d u_k`.
    pub mid_b: &'a [f64],
    /// Lower bounds of `du_k` (`<= 0`).
    pub du_lo: &'a [f64],
    /// Upper bounds of `du_k` (`>= 0`).
    pub du_hi: &'a [f64],
    /// `target - xbar_N`.
    pub terminal_rhs: [f64; 4],
    /// Penalty weights of the terminal slacks.
    pub weights: [f64; 4],
}

/// The solution of one step.
pub(crate) struct Step {
    /// Change of the force on each interval.
    pub du: Vec<f64>,
}

/// Why the LP solver gave no usable answer.
#[derive(Debug)]
pub(crate) enum LpFailure {
    /// It ran and stopped with this status.
    Status(SolverStatus),
    /// It refused the problem or the settings, or the data were not finite.
    Setup(String),
}

/// The LP solver, kept between steps.
///
/// The constraint matrix has the same sparsity for every step with the same `N` (every
/// entry of `A_k` is stored, zero or not), so later steps only update the values and
/// reuse the solver's symbolic factorisation. Iterative refinement of the KKT solves is
/// off: the SLP re-evaluates every step on the nonlinear plant and restores the terminal
/// conditions itself, so a modestly accurate step is enough, at two thirds of the cost.
/// If the solver fails without refinement, the step is solved again with it.
#[derive(Default)]
pub(crate) struct Lp {
    solver: Option<(usize, DefaultSolver<f64>)>,
    refine: bool,
}

impl Lp {
    /// Solves the step LP.
    pub(crate) fn solve(&mut self, d: &StepData<'_>) -> Result<Step, LpFailure> {
        match self.solve_once(d) {
            Err(LpFailure::Status(_)) if !self.refine => {
                self.refine = true;
                self.solver = None;
                self.solve_once(d)
            }
            other => other,
        }
    }

    fn solve_once(&mut self, d: &StepData<'_>) -> Result<Step, LpFailure> {
        let n = d.b.len();
        let problem = build(d)?;
        let solver = match &mut self.solver {
            Some((size, solver)) if *size == n => {
                solver
                    .update_A(&problem.a)
                    .and_then(|()| solver.update_b(&problem.b))
                    .and_then(|()| solver.update_q(&problem.q))
                    .map_err(|e| LpFailure::Setup(e.to_string()))?;
                solver
            }
            slot => {
                let p = CscMatrix::<f64>::zeros((problem.q.len(), problem.q.len()));
                let cones = [
                    SupportedConeT::ZeroConeT(problem.m_eq),
                    SupportedConeT::NonnegativeConeT(problem.b.len() - problem.m_eq),
                ];
                let solver = DefaultSolver::new(
                    &p,
                    &problem.q,
                    &problem.a,
                    &problem.b,
                    &cones,
                    settings(self.refine)?,
                )
                .map_err(|e| LpFailure::Setup(e.to_string()))?;
                &mut slot.insert((n, solver)).1
            }
        };
        solver.solve();
        let sol = &solver.solution;
        match sol.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {}
            status => return Err(LpFailure::Status(status)),
        }
        let du: Vec<f64> = (0..n)
            .map(|k| sol.x.get(col_du(k)).copied().unwrap_or(f64::NAN))
            .collect();
        if du.iter().any(|x| !x.is_finite()) {
            return Err(LpFailure::Status(SolverStatus::NumericalError));
        }
        Ok(Step { du })
    }
}

fn settings(refine: bool) -> Result<DefaultSettings<f64>, LpFailure> {
    DefaultSettingsBuilder::default()
        .verbose(false)
        // Data updates need the problem as given.
        .presolve_enable(false)
        .max_iter(200)
        .iterative_refinement_enable(refine)
        // A little looser than the default 1e-8: fewer interior-point iterations, and
        // still far below the SLP's own stopping tolerance.
        .tol_gap_abs(1e-7)
        .tol_gap_rel(1e-7)
        .tol_feas(1e-7)
        .build()
        .map_err(|e| LpFailure::Setup(e.to_string()))
}

fn col_du(k: usize) -> usize {
    6 * k
}

/// The LP in Clarabel's form `A z + slack = b`, `slack` in (zero cone)^m_eq x
/// (nonnegative cone), minimising `q^T z`.
struct Problem {
    a: CscMatrix<f64>,
    b: Vec<f64>,
    q: Vec<f64>,
    m_eq: usize,
}

fn build(d: &StepData<'_>) -> Result<Problem, LpFailure> {
    let n = d.b.len();
    let finite = d.a.iter().flatten().flatten().all(|x| x.is_finite())
        && d.b.iter().flatten().all(|x| x.is_finite())
        && d.mid_a.iter().flatten().all(|x| x.is_finite())
        && [d.theta, d.mid_theta, d.mid_b, d.du_lo, d.du_hi]
            .iter()
            .all(|v| v.iter().all(|x| x.is_finite()))
        && d.terminal_rhs
            .iter()
            .chain(&d.weights)
            .all(|x| x.is_finite());
    let lengths = d.a.len() == n
        && d.theta.len() == n
        && d.mid_theta.len() == n
        && d.mid_a.len() == n
        && d.mid_b.len() == n
        && d.du_lo.len() == n
        && d.du_hi.len() == n;
    if n == 0 || !finite || !lengths {
        return Err(LpFailure::Setup(
            "the linearised problem has non-finite or inconsistent data".into(),
        ));
    }
    let nvar = 6 * n + 8;
    let col_dx = |k: usize, i: usize| 6 * (k - 1) + 1 + i; // grid point k >= 1
    let col_s = |k: usize| 6 * k + 5;
    let col_ep = |i: usize| 6 * n + i;
    let col_em = |i: usize| 6 * n + 4 + i;
    // Rows: dynamics (4 per interval), the chain s_k = s_{k+1}, the terminal conditions;
    // then six inequalities per interval, then the signs of the elastic slacks.
    let row_chain = |k: usize| 4 * n + k;
    let row_term = |i: usize| 4 * n + (n - 1) + i;
    let m_eq = 5 * n + 3;
    let row_ineq = |k: usize| m_eq + 6 * k;
    let row_el = |j: usize| m_eq + 6 * n + j;
    let m = m_eq + 6 * n + 8;

    let nnz = 45 * n + 32;
    let mut ri = Vec::with_capacity(nnz);
    let mut ci = Vec::with_capacity(nnz);
    let mut v = Vec::with_capacity(nnz);
    let mut push = |r: usize, c: usize, x: f64| {
        ri.push(r);
        ci.push(c);
        v.push(x);
    };
    let mut rhs = vec![0.0; m];

    for k in 0..n {
        for i in 0..4 {
            let r = 4 * k + i;
            push(r, col_dx(k + 1, i), 1.0);
            if k >= 1 {
                for c in 0..4 {
                    push(r, col_dx(k, c), -d.a[k][i][c]);
                }
            }
            push(r, col_du(k), -d.b[k][i]);
        }
        if k + 1 < n {
            push(row_chain(k), col_s(k), 1.0);
            push(row_chain(k), col_s(k + 1), -1.0);
        }
        let r = row_ineq(k);
        // theta at grid point k + 1 within [-s_k, s_k].
        push(r, col_dx(k + 1, 2), 1.0);
        push(r, col_s(k), -1.0);
        rhs[r] = -d.theta[k];
        push(r + 1, col_dx(k + 1, 2), -1.0);
        push(r + 1, col_s(k), -1.0);
        rhs[r + 1] = d.theta[k];
        // theta at the midpoint of interval k within [-s_k, s_k].
        for (j, sign) in [(2, 1.0), (3, -1.0)] {
            if k >= 1 {
                for c in 1..4 {
                    push(r + j, col_dx(k, c), sign * d.mid_a[k][c]);
                }
            }
            push(r + j, col_du(k), sign * d.mid_b[k]);
            push(r + j, col_s(k), -1.0);
            rhs[r + j] = -sign * d.mid_theta[k];
        }
        // The force limit and the trust region.
        push(r + 4, col_du(k), 1.0);
        rhs[r + 4] = d.du_hi[k];
        push(r + 5, col_du(k), -1.0);
        rhs[r + 5] = -d.du_lo[k];
    }
    for i in 0..4 {
        let r = row_term(i);
        push(r, col_dx(n, i), 1.0);
        push(r, col_ep(i), -1.0);
        push(r, col_em(i), 1.0);
        rhs[r] = d.terminal_rhs[i];
        push(row_el(i), col_ep(i), -1.0);
        push(row_el(4 + i), col_em(i), -1.0);
    }

    let a = CscMatrix::new_from_triplets(m, nvar, ri, ci, v);
    let mut q = vec![0.0; nvar];
    q[col_s(0)] = 1.0;
    for i in 0..4 {
        q[col_ep(i)] = d.weights[i];
        q[col_em(i)] = d.weights[i];
    }
    Ok(Problem { a, b: rhs, q, m_eq })
}
