//! The minimum time of a rest-to-rest crane move, computed numerically on the nonlinear
//! plant with friction, under a force limit and a swing limit.
//!
//! # What "minimum time" means here
//!
//! The plant is [`crane_plant::Plant`] (the paper's eq. (1)-(3): trolley, payload on a
//! rope, rail friction `F_r = -f1 tanh(x'/v) + f2 |x'| x'`), without disturbance. A move
//! of `D` starts at rest at `x = 0` (`x' = theta = theta' = 0`) and must end at rest at
//! `x = D` with the payload settled (`x' = theta = theta' = 0`). [`minimum_time`]
//! returns the smallest `T` for which a force exists that is
//!
//! - **piecewise constant on `N` equal intervals** of length `h = T / N`
//!   ([`SolverOptions::intervals`], 100 by default), `|u_k| <= u_max`;
//! - applied to the nonlinear plant **exactly as `Plant::advance` integrates it**:
//!   classical RK4 with [`SolverOptions::substeps`] steps per interval and the force
//!   held over the interval (`Plant::new(params, friction, Disturbance::None, h,
//!   substeps)`);
//! - such that the simulated state at `T` is the target rest state to a relative
//!   tolerance ([`SolverOptions::terminal_tolerance`]), and
//! - `|theta| <= theta_max` at **every grid point `t_k = k h` and every interval
//!   midpoint `t_k + h/2`** of that simulation.
//!
//! This is the minimum over a finite-dimensional family of forces, so it is (up to the
//! sampling of the swing constraint) an upper bound of the continuous-time minimum and
//! converges to it as `N` grows: for the rig's parameters and 0.3 m or 0.4 m moves,
//! `N = 100` is within 0.25 % of the values at `N = 400`, `N = 200` within 0.05 %, and
//! the default tolerances move `T` by at most about 2e-4 relative. Between the sampled
//! instants the swing can exceed `theta_max` by a little (second order in `h`). Up to
//! that discretisation error it is a lower bound of the transport time any controller
//! can achieve on this plant with these limits, and it is always longer than the swing
//! bound `2 sqrt(|D| / (g tan theta_max))` ([`swing_bound_s`]):
//! the payload's horizontal acceleration is about `g tan theta`, and `theta` cannot
//! jump. The result carries the optimal force, so the claim can be checked by
//! simulating it (the tests do, with `Plant::advance`).
//!
//! # Method
//!
//! 1. **Least swing for a fixed time.** For a fixed `T`, `s*(T)` is the least
//!    achievable `max |theta|` over the grid points and midpoints. It is computed by
//!    sequential linear programming: the force sequence is simulated on the nonlinear
//!    plant, each interval's map is linearised by central finite differences (the
//!    Jacobians `A_k`, `B_k` of the interval and of its first half), and the linear
//!    program "minimise `s` subject to the linearised dynamics, `|theta| <= s` at every
//!    grid point and midpoint, `|u_k| <= u_max`, the four terminal conditions (with an
//!    exact l1 penalty on their violation) and a trust region `|du_k| <= Delta`" is
//!    solved with the interior-point solver [Clarabel](https://docs.rs/clarabel). The LP
//!    is sparse and banded: the state changes at all grid points are variables and the
//!    linearised dynamics are equality constraints (about 6 N variables and 11 N rows,
//!    45 nonzeros per interval), not a dense condensed matrix. The linearisation is
//!    about the simulated trajectory, so every iterate is a true trajectory of the
//!    nonlinear plant. After each step the
//!    terminal conditions are restored by a few Gauss-Newton steps on the forces (a
//!    second-order correction), the step is accepted if the actual decrease of the merit
//!    function `max |theta| + sum w_i |terminal error_i|` is at least a tenth of the
//!    predicted one, and the trust radius is adapted. It stops when the predicted
//!    decrease is below [`SolverOptions::swing_tolerance`]` / 3` of `theta_max`.
//! 2. **The time.** `s*(T)` decreases with `T`; the minimum time is the root of
//!    `ln(s*(T) / theta_max) = 0`, found by extrapolation (`s* ~ T^-2`) until bracketed
//!    and then by the Illinois variant of regula falsi (next to a time too short to
//!    reach the target at all, by a secant on the least terminal error, see below).
//!    Each `T` starts from the forces found for the nearest `T` before.
//! 3. **Start.** The first forces come from a 7th-order rest-to-rest polynomial payload
//!    path (flatness of the linearised plant, friction compensated). The search is run
//!    first on the frictionless plant, whose problem is almost linear and converges in a
//!    few LPs; its optimum, with the friction along it compensated, starts the search on
//!    the real plant, where the steep `tanh` friction near zero trolley velocity (which
//!    the optimal move crosses several times) makes the linear model poor far from the
//!    optimum.
//!
//! Where the force limit binds rather than the swing limit (holding the rope at
//! `theta_max` takes about `(M + m_p) g tan theta_max` plus the friction, more than
//! `u_max` beyond about 45 degrees on the rig), the minimum time is the shortest time in
//! which the target can be reached at all; the search then closes in on it from both
//! sides (a secant on the least terminal error of the times that are too short) and takes
//! seconds rather than tenths of a second.
//!
//! A negative `D` is solved as `|D|` and mirrored (the plant is odd in `x`, `theta` and
//! `u`). `D = 0` returns `T = 0`.
//!
//! The method finds a local optimum of the minimum-swing problem; for a linear plant
//! that problem is a convex LP, and this plant is nearly linear at the swings of
//! interest, so in practice it is the global one.
//!
//! ```
//! use crane_optimal::{minimum_time, MoveSpec, SolverOptions};
//! use crane_plant::{CraneParams, Friction};
//!
//! let friction = Friction { coulomb_n: 1.0, coulomb_velocity_m_per_s: 0.01, quadratic_n_s2_per_m2: -0.5 };
//! let spec = MoveSpec::new(0.3, 3f64.to_radians());
//! let opts = SolverOptions { intervals: 40, ..SolverOptions::default() };
//! let best = minimum_time(&CraneParams::PAPER, &friction, &spec, &opts).unwrap();
//! assert!(best.time_s > best.swing_bound_s);
//! assert!((best.time_s - 1.627).abs() < 0.05);
//! ```

mod fixed_time;
mod lp;

use crane_plant::{CraneParams, Friction, State};

/// The LP solver's termination status ([`clarabel::solver::SolverStatus`]), kept in
/// [`OptimalError::LpFailed`].
pub use clarabel::solver::SolverStatus as LpStatus;

use fixed_time::{FixedTime, Setup};

/// The default actuator limit of the rig's servo amplifier, N.
pub const DEFAULT_MAX_FORCE_N: f64 = 30.0;

/// The largest swing limit accepted, 60 degrees.
pub const MAX_SWING_LIMIT_RAD: f64 = std::f64::consts::FRAC_PI_3;

/// What the move is and its limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MoveSpec {
    /// Signed travel `D` of the trolley, from rest at 0 to rest at `D`.
    pub distance_m: f64,
    /// Swing limit `theta_max`, in `(0, 60 deg)`: `|theta| <= theta_max` throughout.
    pub max_swing_rad: f64,
    /// Force limit `u_max > 0`: `|u| <= u_max` throughout.
    pub max_force_n: f64,
}

impl MoveSpec {
    /// A move of `distance_m` with the swing limit `max_swing_rad` and the rig's force
    /// limit [`DEFAULT_MAX_FORCE_N`].
    pub fn new(distance_m: f64, max_swing_rad: f64) -> Self {
        MoveSpec {
            distance_m,
            max_swing_rad,
            max_force_n: DEFAULT_MAX_FORCE_N,
        }
    }
}

/// Solver resolution and tolerances.
///
/// The [`Default`] reproduces the minimum times of the rig (0.3 m and 0.4 m moves,
/// 1.5 to 3 degrees) within 0.25 % of the fine-grid values, in 0.1 to 0.6 s per call in
/// a release build on a two-core machine.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolverOptions {
    /// Number `N` of control intervals (4 to 10 000; default 100). The force is
    /// constant on each; the error of `T` falls roughly like `1 / N`.
    pub intervals: usize,
    /// RK4 steps per interval, an even number (2 to 1000; default 4): the swing is also
    /// checked at the interval midpoints, after half of them.
    pub substeps: u32,
    /// Relative tolerance of the terminal conditions (default 1e-8): the position
    /// within `tol |D|`, the trolley velocity within `tol |D| / T`, the angle within
    /// `tol theta_max`, the angular rate within `tol theta_max / T`.
    pub terminal_tolerance: f64,
    /// Relative tolerance of the swing (default 1e-4): each fixed-time solve stops when
    /// its linear model predicts a further decrease of less than a third of this times
    /// `theta_max`, and the search for `T` accepts a solution whose largest swing is
    /// within `[1 - tol, 1 + 1e-6] theta_max`.
    pub swing_tolerance: f64,
    /// The search for `T` also stops when the bracket on `T` is narrower than this
    /// (default 1e-6 s), with the feasible end.
    pub time_tolerance_s: f64,
    /// The most LPs per fixed-time solve (default 40).
    pub max_lp_iterations: usize,
    /// The most move times tried, in each of the two searches (default 40).
    pub max_time_iterations: usize,
}

impl Default for SolverOptions {
    fn default() -> Self {
        SolverOptions {
            intervals: 100,
            substeps: 4,
            terminal_tolerance: 1e-8,
            swing_tolerance: 1e-4,
            time_tolerance_s: 1e-6,
            max_lp_iterations: 40,
            max_time_iterations: 40,
        }
    }
}

/// The minimum-time move.
#[derive(Debug, Clone, PartialEq)]
pub struct TimeOptimal {
    /// The minimum time `T`.
    pub time_s: f64,
    /// The swing bound `2 sqrt(|D| / (g tan theta_max))`, a strict lower bound of `T`.
    pub swing_bound_s: f64,
    /// The optimal piecewise-constant force, one value per interval (empty for `D = 0`).
    pub force_n: Vec<f64>,
    /// The interval length `h = T / N` (0 for `D = 0`).
    pub interval_s: f64,
    /// The nonlinear simulation of `force_n` from rest at 0 with `Plant::advance`
    /// (period `h`, [`SolverOptions::substeps`] RK4 steps), at the grid points `k h`,
    /// `k = 0..=N`.
    pub trajectory: Vec<State>,
    /// The largest `|theta|` of that simulation over the grid points and the interval
    /// midpoints: at most `theta_max (1 + 1e-6)`.
    pub max_swing_rad: f64,
    /// The state at `T` minus the target rest state `(D, 0, 0, 0)`:
    /// `[x, x', theta, theta']`.
    pub terminal_error: [f64; 4],
    /// LPs solved in all (a measure of the work).
    pub lp_solves: usize,
}

/// Why [`minimum_time`] gave no result.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OptimalError {
    /// An input is out of its range; `field` names it (`params.rope_length_m`,
    /// `spec.max_swing_rad`, `opts.intervals`, ...).
    #[error("invalid input: {field} = {value}: {reason}")]
    InvalidInput {
        /// The offending field.
        field: &'static str,
        /// Its value (integers converted).
        value: f64,
        /// What it must be.
        reason: &'static str,
    },
    /// The LP solver stopped without a solution (after a retry with iterative
    /// refinement).
    #[error(
        "the LP solver stopped with status {status:?} (move time {time_s} s, SLP iteration {iteration})"
    )]
    LpFailed {
        /// Clarabel's status.
        status: LpStatus,
        /// The move time being solved.
        time_s: f64,
        /// The SLP iteration (from 1).
        iteration: usize,
    },
    /// The LP solver refused the problem (not expected: the problem is built valid).
    #[error("the LP solver refused the problem at move time {time_s} s: {message}")]
    LpSetup {
        /// The move time being solved.
        time_s: f64,
        /// Clarabel's message, or what was wrong with the data.
        message: String,
    },
    /// The search for the move time did not converge within
    /// [`SolverOptions::max_time_iterations`].
    #[error(
        "no convergence after {iterations} move times: the shortest time found feasible within the swing limit is {shortest_feasible_s:?} s, the longest found too short {longest_infeasible_s:?} s; the last tried, {last_time_s} s, had a swing of {last_swing_rad} rad and a terminal error of {last_terminal_error:?}"
    )]
    NoConvergence {
        /// Move times tried.
        iterations: usize,
        /// The shortest `T` whose solution met the terminal conditions within the swing
        /// limit, if any.
        shortest_feasible_s: Option<f64>,
        /// The longest `T` that was too short (swing above the limit, or the target not
        /// reached), if any.
        longest_infeasible_s: Option<f64>,
        /// The last `T` tried.
        last_time_s: f64,
        /// The least swing found for it.
        last_swing_rad: f64,
        /// Its terminal error `[x, x', theta, theta']`.
        last_terminal_error: [f64; 4],
    },
}

/// The swing bound `2 sqrt(|D| / (g tan theta_max))`: the time of a bang-bang payload
/// acceleration of `g tan theta_max`, a lower bound of every rest-to-rest move time
/// under the swing limit.
pub fn swing_bound_s(distance_m: f64, max_swing_rad: f64, g: f64) -> f64 {
    2.0 * (distance_m.abs() / (g * max_swing_rad.tan())).sqrt()
}

/// The minimum time of the move `spec` on the plant `params`, `friction`
/// (see the crate documentation for what exactly is minimised and how).
///
/// Never panics; every input is checked first ([`OptimalError::InvalidInput`]).
pub fn minimum_time(
    params: &CraneParams,
    friction: &Friction,
    spec: &MoveSpec,
    opts: &SolverOptions,
) -> Result<TimeOptimal, OptimalError> {
    validate(params, friction, spec, opts)?;
    let d = spec.distance_m.abs();
    let sign = if spec.distance_m < 0.0 { -1.0 } else { 1.0 };
    let theta_max = spec.max_swing_rad;
    let tsb = swing_bound_s(d, theta_max, params.gravity_m_per_s2);
    if d == 0.0 {
        return Ok(TimeOptimal {
            time_s: 0.0,
            swing_bound_s: 0.0,
            force_n: Vec::new(),
            interval_s: 0.0,
            trajectory: vec![State::REST],
            max_swing_rad: 0.0,
            terminal_error: [0.0; 4],
            lp_solves: 0,
        });
    }
    let setup = Setup {
        params: *params,
        friction: *friction,
        intervals: opts.intervals,
        substeps: opts.substeps,
        distance_m: d,
        max_force_n: spec.max_force_n,
        swing_scale_rad: theta_max,
        terminal_tolerance: opts.terminal_tolerance,
        step_tolerance: opts.swing_tolerance / 3.0,
        max_iterations: opts.max_lp_iterations,
    };
    // First guess: the swing bound plus the time to swing the rope to theta_max and
    // back at full force, twice.
    let force = (spec.max_force_n - friction.coulomb_n).max(0.1 * spec.max_force_n);
    let tau = 2.0 * (theta_max * params.trolley_mass_kg * params.rope_length_m / force).sqrt();
    let t0 = tsb + tau;
    let u0 = initial_force(&setup, t0);
    let mut lp_solves = 0;
    let frictionless = Setup {
        friction: Friction::NONE,
        ..setup
    };
    let start = if *friction == Friction::NONE {
        None
    } else {
        match search_time(
            &frictionless,
            t0,
            u0.clone(),
            spec.max_force_n,
            1e-3,
            1e-3 * t0,
            opts,
        ) {
            Ok(s) => {
                lp_solves += s.lp_solves;
                // Compensate the friction along the frictionless optimum, so that the
                // real plant starts near that trajectory.
                let sol = &s.point.sol;
                let u: Vec<f64> = sol
                    .force_n
                    .iter()
                    .zip(&sol.sim.mid)
                    .map(|(u, m)| u - friction.force_n(m[1]))
                    .collect();
                Some((s.point.t, u, sol.trust_n))
            }
            Err(OptimalError::NoConvergence { .. }) => None,
            Err(e) => return Err(e),
        }
    };
    let (t1, u1, trust1) = start.unwrap_or((t0, u0, spec.max_force_n));
    let s = search_time(
        &setup,
        t1,
        u1,
        trust1,
        opts.swing_tolerance,
        opts.time_tolerance_s,
        opts,
    )?;
    lp_solves += s.lp_solves;
    Ok(finish(&s.point, tsb, sign, lp_solves))
}

fn validate(
    params: &CraneParams,
    friction: &Friction,
    spec: &MoveSpec,
    opts: &SolverOptions,
) -> Result<(), OptimalError> {
    let bad = |field, value: f64, reason| {
        Err(OptimalError::InvalidInput {
            field,
            value,
            reason,
        })
    };
    let positive = "must be finite and > 0";
    for (field, value) in [
        ("params.trolley_mass_kg", params.trolley_mass_kg),
        ("params.payload_mass_kg", params.payload_mass_kg),
        ("params.rope_length_m", params.rope_length_m),
        ("params.gravity_m_per_s2", params.gravity_m_per_s2),
        (
            "friction.coulomb_velocity_m_per_s",
            friction.coulomb_velocity_m_per_s,
        ),
        ("spec.max_force_n", spec.max_force_n),
        ("opts.terminal_tolerance", opts.terminal_tolerance),
        ("opts.swing_tolerance", opts.swing_tolerance),
        ("opts.time_tolerance_s", opts.time_tolerance_s),
    ] {
        if !(value.is_finite() && value > 0.0) {
            return bad(field, value, positive);
        }
    }
    if !(friction.coulomb_n.is_finite() && friction.coulomb_n >= 0.0) {
        return bad(
            "friction.coulomb_n",
            friction.coulomb_n,
            "must be finite and >= 0",
        );
    }
    let f2 = friction.quadratic_n_s2_per_m2;
    if !(f2.is_finite() && f2 <= 0.0) {
        return bad(
            "friction.quadratic_n_s2_per_m2",
            f2,
            "must be finite and <= 0 (a positive value feeds energy in)",
        );
    }
    if !spec.distance_m.is_finite() {
        return bad("spec.distance_m", spec.distance_m, "must be finite");
    }
    let s = spec.max_swing_rad;
    if !(s > 0.0 && s < MAX_SWING_LIMIT_RAD) {
        return bad(
            "spec.max_swing_rad",
            s,
            "must be in (0, 60 deg) = (0, 1.0472 rad)",
        );
    }
    if opts.swing_tolerance >= 0.1 {
        return bad(
            "opts.swing_tolerance",
            opts.swing_tolerance,
            "must be < 0.1 (it is relative)",
        );
    }
    if !(4..=10_000).contains(&opts.intervals) {
        return bad(
            "opts.intervals",
            opts.intervals as f64,
            "must be in 4..=10000",
        );
    }
    if !(2..=1000).contains(&opts.substeps) || !opts.substeps.is_multiple_of(2) {
        return bad(
            "opts.substeps",
            f64::from(opts.substeps),
            "must be even and in 2..=1000",
        );
    }
    for (field, value) in [
        ("opts.max_lp_iterations", opts.max_lp_iterations),
        ("opts.max_time_iterations", opts.max_time_iterations),
    ] {
        if !(1..=10_000).contains(&value) {
            return bad(field, value as f64, "must be in 1..=10000");
        }
    }
    Ok(())
}

/// One evaluated move time.
struct Point {
    t: f64,
    /// `ln(swing / theta_max)` if the terminal conditions were met, positive if not.
    g: f64,
    sol: FixedTime,
}

/// The search's result: the point, and the LP solves it took.
struct Search {
    point: Point,
    lp_solves: usize,
}

/// Finds `T` with `s*(T) = theta_max`: extrapolation with `s* ~ T^-2` until the root is
/// bracketed, then the Illinois method (bisection next to a `T` too short to reach the
/// target). Accepts a point with `g` in `[-g_tol, 1e-6]`, or the feasible end of a
/// bracket narrower than the time tolerance.
fn search_time(
    setup: &Setup,
    mut t: f64,
    mut u0: Vec<f64>,
    mut trust: f64,
    g_tol: f64,
    time_tol: f64,
    opts: &SolverOptions,
) -> Result<Search, OptimalError> {
    let theta_max = setup.swing_scale_rad;
    let mut points: Vec<Point> = Vec::new();
    let mut lp_solves = 0;
    let mut lp = lp::Lp::default();
    // Illinois: the bracket ends (point index, possibly halved g), `b` the latest.
    let mut ends: Option<((usize, f64), (usize, f64))> = None;
    let mut lo: Option<usize> = None; // the largest T with g > 0
    let mut hi: Option<usize> = None; // the smallest T with g <= 0
    for _ in 0..opts.max_time_iterations {
        let sol =
            fixed_time::min_swing(&mut lp, setup, t, &u0, trust).map_err(|e| match e.failure {
                lp::LpFailure::Status(status) => OptimalError::LpFailed {
                    status,
                    time_s: t,
                    iteration: e.iteration,
                },
                lp::LpFailure::Setup(message) => OptimalError::LpSetup { time_s: t, message },
            })?;
        lp_solves += sol.lp_solves;
        let g = if !sol.swing_rad.is_finite() {
            f64::INFINITY
        } else if sol.feasible {
            (sol.swing_rad / theta_max).ln()
        } else {
            // Too short to reach the target: positive, and falling continuously to 0
            // with the least relative terminal error as `T` grows to the shortest
            // reachable time (where the force limit, not the swing limit, binds).
            (sol.swing_rad / theta_max).ln().max(0.0) + sol.relative_terminal_error
        };
        trust = sol.trust_n.max(1e-3 * setup.max_force_n);
        points.push(Point { t, g, sol });
        let idx = points.len() - 1;
        if g > 0.0 {
            if lo.is_none_or(|l| points[l].t < t) {
                lo = Some(idx);
            }
        } else if hi.is_none_or(|h| points[h].t > t) {
            hi = Some(idx);
        }
        if points[idx].sol.feasible && (-g_tol..=1e-6_f64.ln_1p()).contains(&g) {
            return Ok(Search {
                point: points.swap_remove(idx),
                lp_solves,
            });
        }
        if let (Some(l), Some(h)) = (lo, hi)
            && points[h].t - points[l].t <= time_tol
        {
            return Ok(Search {
                point: points.swap_remove(h),
                lp_solves,
            });
        }
        // Illinois bookkeeping, while both ends of the bracket met the terminal
        // conditions (g is continuous there).
        let feasible_bracket = lo.is_some_and(|l| points[l].sol.feasible) && hi.is_some();
        ends = match (ends, feasible_bracket) {
            (_, false) => None,
            (Some((a, b)), true) => {
                if (g > 0.0) != (b.1 > 0.0) {
                    Some((b, (idx, g)))
                } else {
                    Some(((a.0, 0.5 * a.1), (idx, g)))
                }
            }
            (None, true) => match (lo, hi) {
                (Some(l), Some(h)) => {
                    let other = if idx == l { h } else { l };
                    Some(((other, points[other].g), (idx, g)))
                }
                _ => None,
            },
        };
        t = match (lo, hi) {
            (Some(l), Some(h)) => {
                let (tl, th) = (points[l].t, points[h].t);
                let w = th - tl;
                let inside = |c: f64| {
                    if c.is_finite() {
                        c.clamp(tl + 0.01 * w, th - 0.01 * w)
                    } else {
                        0.5 * (tl + th)
                    }
                };
                match ends {
                    Some(((ia, fa), (ib, fb))) if fa.is_finite() && fb.is_finite() && fa != fb => {
                        let (ta, tb) = (points[ia].t, points[ib].t);
                        inside((ta * fb - tb * fa) / (fb - fa))
                    }
                    Some(_) => 0.5 * (tl + th),
                    None => inside(reachability_step(&points, th)),
                }
            }
            (Some(l), None) => {
                let pl = &points[l];
                if pl.g.is_finite() {
                    (pl.t * (0.5 * pl.g).exp()).clamp(pl.t * 1.0005, pl.t * 1.5)
                } else {
                    pl.t * 1.25
                }
            }
            (None, Some(h)) => {
                let ph = &points[h];
                // At most 2 % down: far below the limit the swing limit is not what
                // binds (the force limit is), and the extrapolation means nothing.
                (ph.t * (0.5 * ph.g).exp()).clamp(ph.t * 0.98, ph.t * 0.9995)
            }
            (None, None) => t,
        };
        if let Some(p) = points
            .iter()
            .min_by(|p, q| (p.t - t).abs().total_cmp(&(q.t - t).abs()))
        {
            u0.clone_from(&p.sol.force_n);
        }
    }
    let last = points.last();
    Err(OptimalError::NoConvergence {
        iterations: opts.max_time_iterations,
        shortest_feasible_s: hi.map(|h| points[h].t),
        longest_infeasible_s: lo.map(|l| points[l].t),
        last_time_s: last.map_or(f64::NAN, |p| p.t),
        last_swing_rad: last.map_or(f64::NAN, |p| p.sol.swing_rad),
        last_terminal_error: last.map_or([f64::NAN; 4], |p| p.sol.terminal_error),
    })
}

/// The next time to try when the longest time tried below the bracket's feasible end
/// `th` could not reach the target: the zero of the secant through the relative
/// terminal errors of the two longest such times (the shortest reachable time, where
/// the force limit binds), a twentieth of the way on towards `th` so that it is likely
/// reachable; the midpoint if there is no such secant.
fn reachability_step(points: &[Point], th: f64) -> f64 {
    let mut short: Vec<&Point> = points
        .iter()
        .filter(|p| !p.sol.feasible && p.t < th && p.sol.relative_terminal_error.is_finite())
        .collect();
    short.sort_by(|p, q| q.t.total_cmp(&p.t));
    match short.as_slice() {
        [a, b, ..] if a.sol.relative_terminal_error < b.sol.relative_terminal_error => {
            let (ra, rb) = (a.sol.relative_terminal_error, b.sol.relative_terminal_error);
            let c = a.t + ra * (a.t - b.t) / (rb - ra);
            c + 0.05 * (th - c)
        }
        [a, ..] => 0.5 * (a.t + th),
        [] => th,
    }
}

fn finish(p: &Point, tsb: f64, sign: f64, lp_solves: usize) -> TimeOptimal {
    let s = &p.sol;
    TimeOptimal {
        time_s: p.t,
        swing_bound_s: tsb,
        force_n: s.force_n.iter().map(|u| sign * u).collect(),
        interval_s: p.t / s.force_n.len() as f64,
        trajectory: s
            .sim
            .grid
            .iter()
            .map(|x| State::from_array(x.map(|v| sign * v)))
            .collect(),
        max_swing_rad: s.swing_rad,
        terminal_error: s.terminal_error.map(|e| sign * e),
        lp_solves,
    }
}

/// The first guess of the force for move time `t`: the payload on the rest-to-rest
/// polynomial `x_p = D p(t'/t)`, `p = 35 s^4 - 84 s^5 + 70 s^6 - 20 s^7`, and the force
/// that makes the linearised plant follow it with the friction compensated,
/// `u = (M + m_p) x_p'' + (M l / g) x_p'''' - F_r(x_p' + (l / g) x_p''')` (from
/// `theta = -x_p'' / g` and `x = x_p - l theta`), at the interval midpoints.
fn initial_force(setup: &Setup, t: f64) -> Vec<f64> {
    let p = &setup.params;
    let (m_t, m_p, l, g) = (
        p.trolley_mass_kg,
        p.payload_mass_kg,
        p.rope_length_m,
        p.gravity_m_per_s2,
    );
    let d = setup.distance_m;
    let n = setup.intervals;
    (0..n)
        .map(|k| {
            let s = (k as f64 + 0.5) / n as f64;
            let (s2, s3) = (s * s, s * s * s);
            let (s4, s5, s6) = (s2 * s2, s2 * s3, s3 * s3);
            let p1 = 140.0 * s3 - 420.0 * s4 + 420.0 * s5 - 140.0 * s6;
            let p2 = 420.0 * s2 - 1680.0 * s3 + 2100.0 * s4 - 840.0 * s5;
            let p3 = 840.0 * s - 5040.0 * s2 + 8400.0 * s3 - 4200.0 * s4;
            let p4 = 840.0 - 10080.0 * s + 25200.0 * s2 - 16800.0 * s3;
            let v = d / t * p1 + l / g * d / t.powi(3) * p3;
            let u = (m_t + m_p) * d / (t * t) * p2 + m_t * l / g * d / t.powi(4) * p4
                - setup.friction.force_n(v);
            if u.is_finite() {
                u.clamp(-setup.max_force_n, setup.max_force_n)
            } else {
                0.0
            }
        })
        .collect()
}
