//! The adaptive anti-swing controller with guaranteed transient performance: the
//! paper's Section III, eq. (15)-(38), with the printed typos corrected.
//!
//! The law works only from the measured state, the target and the rope geometry
//! ([`RopeGeometry`]: `l` and `g`); it never sees `M`, `m_p` or the friction, which enter
//! only through the adapted estimates. `docs/control-law.md` derives every line.
//!
//! One implementation serves both named variants: [`AdaptiveOptions::PAPER`] switches
//! every improvement off (the `adaptive` controller), [`AdaptiveOptions::PLUS`] is the
//! `adaptive-plus` controller. Each option says what it changes and why.

use crate::funnel::Funnel;
use crate::reference::{PathPoint, PayloadPath};
use crate::{Controller, Diagnostics, Output, Setpoint};
use crane_plant::State;
use crane_plant::transform::{self, RopeGeometry};

/// Gains of eq. (31)-(38). Defaults: the paper's Section V.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdaptiveGains {
    /// `k1..k4` of the virtual controls and of `alpha_u`.
    pub k: [f64; 4],
    /// Leakage `k_d` of the disturbance-bound estimate `D-hat`.
    pub kd: f64,
    /// Leakage `k_theta` of the parameter-bound estimate `theta-hat`.
    pub ktheta: f64,
    /// Leakage `k_p` of the control-gain estimate `p-hat`.
    pub kp: f64,
    /// Time constants `epsilon_1..3` of the filters (23), seconds.
    pub filter_eps_s: [f64; 3],
    /// Decay rate of `chi(t) = exp(-rate t)`.
    pub chi_rate_per_s: f64,
}

impl AdaptiveGains {
    /// The paper's gains: k = (1, 1.8, 2, 1.5), k_d = 2, k_theta = 2, k_p = 3,
    /// epsilon = (0.08, 0.03, 0.01), chi = exp(-0.5 t).
    pub const PAPER: AdaptiveGains = AdaptiveGains {
        k: [1.0, 1.8, 2.0, 1.5],
        kd: 2.0,
        ktheta: 2.0,
        kp: 3.0,
        filter_eps_s: [0.08, 0.03, 0.01],
        chi_rate_per_s: 0.5,
    };
}

/// The performance function `kappa(t) = (kappa0 - kappa_inf) e^(-a t) + kappa_inf` and
/// the bounds of the funnels `S_1` (for `eta1 / kappa`), `S_2` (for `x3 / kappa`) and
/// `S_3` (for `x4`). None of these are given in the paper.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdaptiveFunnels {
    /// `kappa(0)`.
    pub kappa0: f64,
    /// `kappa(infinity)`.
    pub kappa_inf: f64,
    /// Decay rate `a` of `kappa`, 1/s (the `alpha` of eq. 15).
    pub kappa_rate_per_s: f64,
    /// `(a_1, b_1)`: `-a_1 kappa < eta1 < b_1 kappa`.
    pub s1: [f64; 2],
    /// `(a_2, b_2)`: `-a_2 kappa < x3 < b_2 kappa`.
    pub s2: [f64; 2],
    /// `a_3 = b_3` as a fraction of the eq. (17) bound `sqrt(g³/l)`: `|x4| < fraction
    /// sqrt(g³/l)`. At most 1 (then `k_eta > 0` is guaranteed).
    pub x4_fraction: f64,
}

/// How the filter states `alpha_{i,f}` start when a move begins.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FilterStart {
    /// `alpha_{i,f}(0) = alpha_i(0) / gamma_i(0)`: `y_i(0) = 0`, the filters start in
    /// equilibrium with their inputs.
    Steady,
    /// `alpha_{i,f}(0) = 0`.
    Zero,
}

/// Initial values of the adaptive estimates and the filters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdaptiveStart {
    /// `theta-hat(0)`.
    pub theta_hat: f64,
    /// `D-hat(0)`.
    pub d_hat: f64,
    /// `p-hat(0)`.
    pub p_hat: f64,
    /// Filter initialisation.
    pub filters: FilterStart,
}

/// The improvements of `adaptive-plus` over the paper's design. All off is the paper.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdaptiveOptions {
    /// Lower bound of `chi(t)`. The paper's `chi -> 0` turns the robust terms and `u-bar`
    /// into sign functions of `z4` (chattering at 1 kHz); a floor keeps a boundary layer
    /// of this width. 0 is the paper.
    pub chi_floor: f64,
    /// Set `kappa0` at the start of each move so that the initial `eta1` and `x3` sit at
    /// this fraction of their funnels (0 is off: `kappa0` from the configuration). The
    /// paper needs `x0 > |x1(0) - x_d|` and gives no way to meet it for an arbitrary move.
    pub fit_kappa0: f64,
    /// When the state leaves a funnel (a kick, a set-point the funnel cannot hold),
    /// restart the performance function from the current state, as at a move start,
    /// instead of reporting a lost envelope until the state comes back by itself.
    pub restart_on_exit: bool,
    /// `(p_min, p_max)`: keep `p-hat` in this interval by projection, and let its leakage
    /// pull it toward `p-hat(0)` rather than 0 (sigma-modification toward a prior). The
    /// paper's leakage drives `p-hat` to 0 when `z4 alpha_u` is small, which removes the
    /// control authority. `None` is the paper.
    pub p_hat_bounds: Option<[f64; 2]>,
    /// Track a smooth rest-to-rest path of the payload ([`PayloadPath`]) instead of
    /// regulating to the target at once: the funnels then bound the tracking error,
    /// which stays small, instead of the whole move. `None` is the paper.
    pub path: Option<PathSpec>,
    /// Coupling frequencies `omega_1..3` (rad/s) of the z-subsystem. The paper cancels
    /// the cross term `gamma_i z_i z_{i+1}` of step `i` with `-gamma_i z_i` in step
    /// `i + 1`, which leaves a skew coupling of frequency `gamma_i` between `z_i` and
    /// `z_{i+1}`; the `gamma_i` scale with `1/kappa` and the funnel widths and reach
    /// hundreds of rad/s for narrow funnels, beyond what a 1 kHz loop with filtered
    /// velocities can hold. With Lyapunov weights `w_{i+1} / w_i = gamma_i² / omega_i²`
    /// the cancelling term becomes `-(omega_i² / gamma_i) z_i` and the coupling frequency
    /// is `omega_i`, a design choice. `None` is the paper.
    pub coupling_rad_per_s: Option<[f64; 3]>,
    /// Replace step 4 (eq. 36-38) by adaptation of the physical parameters, which
    /// enter the last line of eq. (14) matched with the input (see
    /// [`MatchedAdaptation`]). `None` is the paper.
    pub matched: Option<MatchedAdaptation>,
    /// Take `eta2` (to first order the payload velocity) from an observer of the payload
    /// instead of the differentiated encoders, with this bandwidth (rad/s). The
    /// kinematics are known exactly from `l` and `g`: `eta1-dot = eta2`,
    /// `eta2-dot = k_eta x3`, and `x3 = -g tan theta` is measured directly, so the
    /// observer integrates the measured angle instead of differentiating it; it is
    /// corrected by `x + mu(theta)`, a position. With the angle encoder's quantisation
    /// the differentiated `eta2` carries ±0.06 m/s of noise, which the chain of filters
    /// (23) and `1/lambda_3` amplify into force bursts of several newtons. `None` is the
    /// paper.
    pub payload_observer_rad_per_s: Option<f64>,
}

/// Step 4 of `adaptive-plus`: certainty-equivalence adaptation of the parameters that
/// enter eq. (14) together with the input.
///
/// Multiplying the last line of eq. (14) out, every unknown term carries the same
/// factor `varsigma`:
/// `x4-dot = varsigma [u + m_p l theta-dot² sin theta - (M + m_p) x3 + F_r + d] + psi`.
/// The force that makes `x4-dot = v` is therefore linear in the constants
/// `W = (M, m_p, f1, f2, d)` (`d` a slowly varying force on the trolley: a slope, a
/// cable drag, friction at rest that the `tanh` term misses) with known regressors:
///
/// ```text
/// u* = W' Y(v),  c = l cos theta / g
/// Y  = [ x3 + c (v - psi),
///        x3 - l theta-dot² sin theta + c sin² theta (v - psi),
///        tanh(x-dot / v_c),
///        -|x-dot| x-dot,
///        -1 ]
/// ```
///
/// The law applies `u = W-hat' Y(v)` with
/// `v = (alpha_{3,f}-dot - k4 z4 - cross z3) / lambda_3`, so `z4-dot = -k4 z4 - cross z3 +
/// lambda_3 varsigma Y' (W-hat - W)`, and adapts `W-hat-dot = -Gamma lambda_3 z4 Y -
/// sigma (W-hat - W-hat(0))`, projected onto `M-hat >= mass_min`, `m_p-hat >= 0`,
/// `f1-hat >= 0`, `f2-hat <= 0`. Unlike `theta-hat`, `D-hat` and `p-hat` of the paper,
/// whose drive is scaled by `lambda_3 ≈ 1/34` and barely moves, these estimates are
/// physical quantities with well-scaled regressors. `W-hat(0)` is a prior from the
/// configuration, not read from the plant. The Coulomb regressor uses the controller's
/// own smoothing velocity `v_c`; the plant's `v` stays unknown.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MatchedAdaptation {
    /// `W-hat(0) = (M, m_p, f1, f2, d)` prior.
    pub prior: [f64; 5],
    /// Adaptation gains `Gamma` per parameter.
    pub gains: [f64; 5],
    /// Leakage `sigma` toward the prior, 1/s.
    pub leakage_per_s: f64,
    /// Smoothing velocity `v_c` of the Coulomb regressor.
    pub coulomb_velocity_m_per_s: f64,
    /// Lower bound of `M-hat`, kg (keeps the input gain estimate positive).
    pub mass_min_kg: f64,
}

/// The planned payload path of `adaptive-plus`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathSpec {
    /// Peak payload acceleration, as the quasi-static swing angle it needs:
    /// `A = g tan(max_swing_rad)`.
    pub max_swing_rad: f64,
    /// Raised-cosine ramp time of the acceleration.
    pub ramp_s: f64,
}

impl AdaptiveOptions {
    /// Everything off: the paper's design with the printed typos corrected.
    pub const PAPER: AdaptiveOptions = AdaptiveOptions {
        chi_floor: 0.0,
        fit_kappa0: 0.0,
        restart_on_exit: false,
        p_hat_bounds: None,
        path: None,
        coupling_rad_per_s: None,
        matched: None,
        payload_observer_rad_per_s: None,
    };
}

/// Everything the adaptive law is built from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdaptiveParams {
    /// Rope length and gravity: all the law knows of the crane.
    pub rope: RopeGeometry,
    /// Gains.
    pub gains: AdaptiveGains,
    /// Performance function and funnels.
    pub funnels: AdaptiveFunnels,
    /// Initial estimates and filters.
    pub start: AdaptiveStart,
    /// Improvements (all off for the paper's design).
    pub options: AdaptiveOptions,
    /// Short name reported by [`Controller::name`].
    pub name: &'static str,
}

/// Why a parameter set was refused.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("invalid {name} = {value}: must be {requirement}")]
pub struct AdaptiveDesignError {
    /// The parameter.
    pub name: &'static str,
    /// Its value.
    pub value: f64,
    /// What it must satisfy.
    pub requirement: &'static str,
}

/// The error variables and gains of eq. (18)-(22) at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ErrorDynamics {
    /// `e_1..e_4` of eq. (18).
    pub e: [f64; 4],
    /// `gamma_1..gamma_4` of eq. (22) (corrected).
    pub gamma: [f64; 4],
    /// `lambda_1..lambda_3` of eq. (22) (corrected).
    pub lambda: [f64; 3],
    /// Known terms a moving reference adds to `e2-dot` and `e3-dot`:
    /// `(k_eta - 1) r_ddot` and `-q_2(y_3) r_dddot / kappa` (zero for a fixed target).
    pub reference_terms: [f64; 2],
}

impl ErrorDynamics {
    /// The transformed errors and the coefficients of their dynamics at `state`, for
    /// the performance function value `kappa` and its rate `kappa_dot`, or `None` when
    /// the state is outside a funnel (or outside `|theta| < pi/2`). The errors are
    /// taken about the payload reference `r` (position, velocity, acceleration, jerk):
    /// `eta1 = x - r + mu(theta)`, `e2 = eta2 - r_dot`, `x3 - r_ddot` in the second
    /// funnel; for the paper's fixed target `r = x_d` with zero derivatives.
    ///
    /// With `y_1 = eta1/kappa`, `y_3 = x3/kappa` and `q_i(y) = ½[1/(y + a_i) - 1/(y - b_i)]`
    /// (the inverse slope of `S_i` at `S_i^-1(y)`):
    ///
    /// ```text
    /// gamma_1 = q_1(y_1)/kappa               lambda_1 = gamma_1 kappa_dot S_1(e_1)/e_1
    /// gamma_2 = k_eta kappa S_2(e_3)/e_3
    /// gamma_3 = q_2(y_3)/kappa S_3(e_4)/e_4   lambda_2 = q_2(y_3)/kappa kappa_dot S_2(e_3)/e_3
    /// lambda_3 = q_3(x4)                      gamma_4 = lambda_3 varsigma (varsigma unknown: not returned)
    /// ```
    pub fn at(
        rope: &RopeGeometry,
        funnels: &[Funnel; 3],
        state: &State,
        reference: &PathPoint,
        kappa: f64,
        kappa_dot: f64,
    ) -> Option<ErrorDynamics> {
        ErrorDynamics::at_with_eta2(rope, funnels, state, reference, kappa, kappa_dot, None)
    }

    /// [`ErrorDynamics::at`] with `eta2` taken from `eta2` when given (an observer's
    /// estimate) instead of from the state's velocities.
    pub fn at_with_eta2(
        rope: &RopeGeometry,
        funnels: &[Funnel; 3],
        state: &State,
        reference: &PathPoint,
        kappa: f64,
        kappa_dot: f64,
        eta2: Option<f64>,
    ) -> Option<ErrorDynamics> {
        if !transform::in_domain(state.theta_rad) {
            return None;
        }
        let mut z = transform::transform(rope, state, reference.p);
        if let Some(eta2) = eta2 {
            z.eta2 = eta2;
        }
        let (y1, y3) = (z.eta1 / kappa, (z.x3 - reference.a) / kappa);
        let e1 = funnels[0].inverse(y1)?;
        let e3 = funnels[1].inverse(y3)?;
        let e4 = funnels[2].inverse(z.x4)?;
        let gamma1 = funnels[0].inverse_slope(y1) / kappa;
        let k_eta = transform::k_eta(rope, z.x3, z.x4);
        let q2 = funnels[1].inverse_slope(y3) / kappa;
        let s2 = funnels[1].s_over_x(e3);
        let lambda3 = funnels[2].inverse_slope(z.x4);
        Some(ErrorDynamics {
            e: [e1, z.eta2 - reference.v, e3, e4],
            gamma: [
                gamma1,
                k_eta * kappa * s2,
                q2 * funnels[2].s_over_x(e4),
                // gamma_4 = lambda_3 varsigma needs the unknown varsigma; the law only
                // uses lambda_3. Reported as NaN so no one mistakes it for a value.
                f64::NAN,
            ],
            lambda: [
                gamma1 * kappa_dot * funnels[0].s_over_x(e1),
                q2 * kappa_dot * s2,
                lambda3,
            ],
            reference_terms: [(k_eta - 1.0) * reference.a, -q2 * reference.j],
        })
    }
}

/// The adaptive controller (paper Section III), one instance per move sequence.
#[derive(Debug, Clone)]
pub struct Adaptive {
    params: AdaptiveParams,
    period_s: f64,
    funnels: [Funnel; 3],
    /// Filter decay per period, `exp(-T/epsilon_i)`.
    filter_decay: [f64; 3],
    run: Run,
}

/// What changes while the law runs.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Run {
    /// Time since the performance function (re)started.
    t_s: f64,
    /// Time since the move began (drives `chi`).
    move_t_s: f64,
    kappa0: f64,
    target_m: f64,
    /// The filters need initialising at the next step.
    fresh: bool,
    alpha_f: [f64; 3],
    theta_hat: f64,
    d_hat: f64,
    p_hat: f64,
    /// Matched-parameter estimates `(M, m_p, f1, f2, d)` (`adaptive-plus`).
    w_hat: [f64; 5],
    started: bool,
    /// The payload path of the current move (`adaptive-plus`).
    path: Option<PayloadPath>,
    /// Payload observer state `(x + mu(theta), eta2)` (`adaptive-plus`).
    observer: Option<[f64; 2]>,
}

impl Adaptive {
    /// Build the law for control period `period_s`.
    pub fn new(params: AdaptiveParams, period_s: f64) -> Result<Adaptive, AdaptiveDesignError> {
        let bad = |name, value, requirement| AdaptiveDesignError {
            name,
            value,
            requirement,
        };
        let positive = |v: f64| v.is_finite() && v > 0.0;
        if !positive(period_s) {
            return Err(bad("period_s", period_s, "finite and > 0"));
        }
        if !positive(params.rope.rope_length_m) || !positive(params.rope.gravity_m_per_s2) {
            return Err(bad(
                "rope_length_m",
                params.rope.rope_length_m,
                "finite and > 0, with gravity finite and > 0",
            ));
        }
        let g = &params.gains;
        for (name, v) in [
            ("k1", g.k[0]),
            ("k2", g.k[1]),
            ("k3", g.k[2]),
            ("k4", g.k[3]),
            ("filter_eps_s[0]", g.filter_eps_s[0]),
            ("filter_eps_s[1]", g.filter_eps_s[1]),
            ("filter_eps_s[2]", g.filter_eps_s[2]),
        ] {
            if !positive(v) {
                return Err(bad(name, v, "finite and > 0"));
            }
        }
        for (name, v) in [
            ("kd", g.kd),
            ("ktheta", g.ktheta),
            ("kp", g.kp),
            ("chi_rate_per_s", g.chi_rate_per_s),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(name, v, "finite and >= 0"));
            }
        }
        let f = &params.funnels;
        for (name, v) in [
            ("kappa_inf", f.kappa_inf),
            ("s1[0]", f.s1[0]),
            ("s1[1]", f.s1[1]),
            ("s2[0]", f.s2[0]),
            ("s2[1]", f.s2[1]),
        ] {
            if !positive(v) {
                return Err(bad(name, v, "finite and > 0"));
            }
        }
        if !(f.kappa0.is_finite() && f.kappa0 >= f.kappa_inf) {
            return Err(bad("kappa0", f.kappa0, "finite and >= kappa_inf"));
        }
        if !(f.kappa_rate_per_s.is_finite() && f.kappa_rate_per_s >= 0.0) {
            return Err(bad(
                "kappa_rate_per_s",
                f.kappa_rate_per_s,
                "finite and >= 0",
            ));
        }
        if !(f.x4_fraction > 0.0 && f.x4_fraction <= 1.0) {
            return Err(bad("x4_fraction", f.x4_fraction, "0 < value <= 1"));
        }
        let s = &params.start;
        for (name, v) in [
            ("theta_hat", s.theta_hat),
            ("d_hat", s.d_hat),
            ("p_hat", s.p_hat),
        ] {
            if !v.is_finite() {
                return Err(bad(name, v, "finite"));
            }
        }
        let o = &params.options;
        if !(o.chi_floor.is_finite() && o.chi_floor >= 0.0) {
            return Err(bad("chi_floor", o.chi_floor, "finite and >= 0"));
        }
        if !(o.fit_kappa0.is_finite() && (0.0..1.0).contains(&o.fit_kappa0)) {
            return Err(bad("fit_kappa0", o.fit_kappa0, "0 <= value < 1"));
        }
        if let Some([lo, hi]) = o.p_hat_bounds
            && !(lo.is_finite() && hi.is_finite() && lo > 0.0 && lo <= s.p_hat && s.p_hat <= hi)
        {
            return Err(bad(
                "p_hat_bounds",
                lo,
                "0 < p_min <= p_hat(0) <= p_max, finite",
            ));
        }
        let x4_max = f.x4_fraction * params.rope.x4_bound();
        let decay = |eps: f64| (-period_s / eps).exp();
        Ok(Adaptive {
            params,
            period_s,
            funnels: [
                Funnel::new(f.s1[0], f.s1[1]),
                Funnel::new(f.s2[0], f.s2[1]),
                Funnel::new(x4_max, x4_max),
            ],
            filter_decay: [
                decay(g.filter_eps_s[0]),
                decay(g.filter_eps_s[1]),
                decay(g.filter_eps_s[2]),
            ],
            run: Run::new(&params),
        })
    }

    /// The parameters.
    pub fn params(&self) -> &AdaptiveParams {
        &self.params
    }

    /// `kappa` and `kappa-dot` at the current time.
    fn kappa(&self) -> (f64, f64) {
        let f = &self.params.funnels;
        let decay = (-f.kappa_rate_per_s * self.run.t_s).exp();
        let span = self.run.kappa0 - f.kappa_inf;
        (
            span * decay + f.kappa_inf,
            -f.kappa_rate_per_s * span * decay,
        )
    }

    /// The reference at the current time: the planned payload path, or the target.
    fn reference(&self) -> PathPoint {
        match &self.run.path {
            Some(path) => path.at(self.run.t_s),
            None => PathPoint {
                p: self.run.target_m,
                ..PathPoint::default()
            },
        }
    }

    /// Start the performance function (and the filters, and the payload path) afresh
    /// at the current state.
    fn restart_funnel(&mut self, state: &State) {
        self.run.t_s = 0.0;
        self.run.fresh = true;
        self.run.observer = None;
        let rope = self.params.rope;
        self.run.path = match self.params.options.path {
            Some(spec) if transform::in_domain(state.theta_rad) => {
                let payload = state.x_m + transform::mu(rope.rope_length_m, state.theta_rad);
                let accel = rope.gravity_m_per_s2 * spec.max_swing_rad.tan();
                Some(PayloadPath::new(
                    payload,
                    self.run.target_m,
                    accel,
                    spec.ramp_s,
                ))
            }
            _ => None,
        };
        let f = &self.params.funnels;
        let fit = self.params.options.fit_kappa0;
        let reference = self.reference();
        self.run.kappa0 = if fit > 0.0 && transform::in_domain(state.theta_rad) {
            let mut z = transform::transform(&rope, state, reference.p);
            z.x3 -= reference.a;
            // The smallest kappa0 that puts eta1 and x3 at `fit` of their funnels.
            let side = |y: f64, s: [f64; 2]| if y < 0.0 { -y / s[0] } else { y / s[1] };
            (side(z.eta1, f.s1).max(side(z.x3, f.s2)) / fit).max(f.kappa_inf)
        } else {
            f.kappa0
        };
    }

    fn lost(&self, diagnostics: Diagnostics) -> Output {
        Output {
            force_n: 0.0,
            diagnostics: Diagnostics {
                envelope_lost: true,
                ..diagnostics
            },
        }
    }
}

impl Run {
    fn new(p: &AdaptiveParams) -> Run {
        Run {
            t_s: 0.0,
            move_t_s: 0.0,
            kappa0: p.funnels.kappa0,
            target_m: f64::NAN,
            fresh: true,
            alpha_f: [0.0; 3],
            theta_hat: p.start.theta_hat,
            d_hat: p.start.d_hat,
            p_hat: p.start.p_hat,
            w_hat: p.options.matched.map_or([0.0; 5], |m| m.prior),
            started: false,
            path: None,
            observer: None,
        }
    }
}

/// One step of a first-order system `x' = -k x + input` with the input held over the
/// period: exact for that input.
#[inline]
fn leaky(x: f64, k: f64, input: f64, dt: f64) -> f64 {
    if k > 0.0 {
        let d = (-k * dt).exp();
        d * x + (1.0 - d) / k * input
    } else {
        x + dt * input
    }
}

impl Controller for Adaptive {
    fn reset(&mut self) {
        self.run = Run::new(&self.params);
    }

    fn step(&mut self, measured: &State, setpoint: &Setpoint) -> Output {
        // A new target is a new move: the funnel of eq. (15) is defined from its start.
        if !self.run.started || setpoint.target_m != self.run.target_m {
            self.run.started = true;
            self.run.target_m = setpoint.target_m;
            self.run.move_t_s = 0.0;
            self.restart_funnel(measured);
        }
        let out = self.law(measured);
        let out = match out {
            Some(o) => o,
            None if self.params.options.restart_on_exit => {
                self.restart_funnel(measured);
                self.law(measured)
                    .unwrap_or_else(|| self.lost(Diagnostics::default()))
            }
            None => self.lost(Diagnostics {
                performance_bound: self.kappa().0,
                estimates: [self.run.theta_hat, self.run.d_hat, self.run.p_hat, 0.0, 0.0],
                ..Diagnostics::default()
            }),
        };
        self.run.t_s += self.period_s;
        self.run.move_t_s += self.period_s;
        out
    }

    /// The clock of `kappa(t)` and `chi(t)` moves on; filters and estimates hold.
    fn skip(&mut self, ticks: u64) {
        let dt = ticks as f64 * self.period_s;
        self.run.t_s += dt;
        self.run.move_t_s += dt;
    }

    fn period_s(&self) -> f64 {
        self.period_s
    }

    fn name(&self) -> &'static str {
        self.params.name
    }
}

impl Adaptive {
    /// Filter `i` of (23) at the current tick for input `target = alpha_i / gamma_i`:
    /// its output `alpha_{i,f}` and rate `(target - alpha_{i,f}) / epsilon_i`. A fresh
    /// start in `Steady` mode first sets the output to the input (`y_i = 0`).
    fn filter_output(&mut self, i: usize, target: f64, eps: f64) -> (f64, f64) {
        if self.run.fresh && self.params.start.filters == FilterStart::Steady {
            self.run.alpha_f[i] = target;
        }
        let out = self.run.alpha_f[i];
        (out, (target - out) / eps)
    }

    /// Filters (23), one period, exact for their input held over the period.
    fn advance_filters(&mut self, targets: [f64; 3], current: [f64; 3]) {
        let d = self.filter_decay;
        for i in 0..3 {
            self.run.alpha_f[i] = d[i] * current[i] + (1.0 - d[i]) * targets[i];
        }
        self.run.fresh = false;
    }

    /// One period of the payload observer (when configured): returns its `eta2`.
    fn observe_payload(&mut self, m: &State) -> Option<f64> {
        let w = self.params.options.payload_observer_rad_per_s?;
        if !m.is_finite() || !transform::in_domain(m.theta_rad) {
            self.run.observer = None;
            return None;
        }
        let rope = self.params.rope;
        let z = transform::transform(&rope, m, 0.0);
        let position = m.x_m + transform::mu(rope.rope_length_m, m.theta_rad);
        let [p, v] = *self.run.observer.get_or_insert([position, z.eta2]);
        let err = position - p;
        let dt = self.period_s;
        let accel = transform::k_eta(&rope, z.x3, z.x4) * z.x3;
        self.run.observer = Some([p + dt * (v + 2.0 * w * err), v + dt * (accel + w * w * err)]);
        Some(v)
    }

    /// The law at the current time, updating filters and estimates; `None` (and no
    /// update) when the state is outside the funnels or a value is not finite.
    fn law(&mut self, m: &State) -> Option<Output> {
        let g = self.params.gains;
        let rope = self.params.rope;
        let (kappa, kappa_dot) = self.kappa();
        let reference = self.reference();
        let eta2 = self.observe_payload(m);
        let ed = ErrorDynamics::at_with_eta2(
            &rope,
            &self.funnels,
            m,
            &reference,
            kappa,
            kappa_dot,
            eta2,
        )?;
        let [ref2, ref3] = ed.reference_terms;
        let [e1, e2, e3, e4] = ed.e;
        let [gamma1, gamma2, gamma3, _] = ed.gamma;
        let [lambda1, lambda2, lambda3] = ed.lambda;
        let [eps1, eps2, eps3] = g.filter_eps_s;
        let [k1, k2, k3, k4] = g.k;

        // Step 1.
        let z1 = e1;
        let alpha1 = -k1 * z1 + lambda1 * z1;
        let target1 = alpha1 / gamma1;
        let (a1f, a1f_dot) = self.filter_output(0, target1, eps1);
        // Step 2, eq. (31).
        let z2 = e2 - a1f;
        // Cross terms: the paper's gamma_i, or the weighted omega_i² / gamma_i.
        let coupling = self.params.options.coupling_rad_per_s;
        let cross = |i: usize, gamma: f64| match coupling {
            Some(w) => w[i] * w[i] / gamma,
            None => gamma,
        };
        let alpha2 = -k2 * z2 - cross(0, gamma1) * z1 + a1f_dot - ref2;
        let target2 = alpha2 / gamma2;
        let (a2f, a2f_dot) = self.filter_output(1, target2, eps2);
        // Step 3.
        let z3 = e3 - a2f;
        let alpha3 = -k3 * z3 - cross(1, gamma2) * z2 + lambda2 * e3 + a2f_dot - ref3;
        let target3 = alpha3 / gamma3;
        let (a3f, a3f_dot) = self.filter_output(2, target3, eps3);
        // Step 4, eq. (35)-(37).
        let z4 = e4 - a3f;
        let (sin, cos) = m.theta_rad.sin_cos();
        let tan = sin / cos;
        let grav = rope.gravity_m_per_s2;
        let w2 = m.omega_rad_per_s * m.omega_rad_per_s;
        let f = [
            grav * w2 * tan,
            grav * grav * sin / (cos * cos),
            grav / cos,
            grav * m.v_m_per_s.abs() * m.v_m_per_s / cos,
        ];
        let ftf: f64 = f.iter().map(|v| v * v).sum();
        let psi = -2.0 * grav * w2 * tan / (cos * cos);
        let chi = (-g.chi_rate_per_s * self.run.move_t_s)
            .exp()
            .max(self.params.options.chi_floor);
        let l3sq = lambda3 * lambda3;
        let robust_theta = z4 * l3sq * ftf / (z4 * z4 * l3sq * ftf + chi * chi).sqrt();
        let robust_d = z4 * l3sq / (z4 * z4 * l3sq + chi * chi).sqrt();
        let alpha_u = k4 * z4
            + cross(2, gamma3) * z3
            + self.run.theta_hat * robust_theta
            + lambda3 * psi
            + self.run.d_hat * robust_d
            - a3f_dot;
        let dt = self.period_s;
        if let Some(ma) = self.params.options.matched {
            // Step 4 by matched adaptation (see MatchedAdaptation).
            let v = (a3f_dot - k4 * z4 - cross(2, gamma3) * z3) / lambda3;
            let c = rope.rope_length_m * cos / grav;
            let vm = v - psi;
            let x3_abs = -grav * tan;
            let y = [
                x3_abs + c * vm,
                x3_abs - rope.rope_length_m * w2 * sin + c * sin * sin * vm,
                (m.v_m_per_s / ma.coulomb_velocity_m_per_s).tanh(),
                -m.v_m_per_s.abs() * m.v_m_per_s,
                -1.0,
            ];
            let w = self.run.w_hat;
            let force: f64 = w.iter().zip(y.iter()).map(|(a, b)| a * b).sum();
            if !force.is_finite() {
                return None;
            }
            self.advance_filters([target1, target2, target3], [a1f, a2f, a3f]);
            let mut next = [0.0; 5];
            for i in 0..5 {
                next[i] = w[i]
                    + dt * (-ma.gains[i] * lambda3 * z4 * y[i]
                        - ma.leakage_per_s * (w[i] - ma.prior[i]));
            }
            next[0] = next[0].max(ma.mass_min_kg);
            next[1] = next[1].max(0.0);
            next[2] = next[2].max(0.0);
            next[3] = next[3].min(0.0);
            self.run.w_hat = next;
            return Some(Output {
                force_n: force,
                diagnostics: Diagnostics {
                    errors: [z1, z2, z3, z4],
                    estimates: next,
                    performance_bound: kappa,
                    ..Diagnostics::default()
                },
            });
        }
        let p_hat = self.run.p_hat;
        let pa = z4 * p_hat * alpha_u;
        let u_bar = -z4 * p_hat * p_hat * alpha_u * alpha_u / (pa * pa + chi * chi).sqrt();
        let force = u_bar / lambda3;
        if !force.is_finite() {
            return None;
        }

        self.advance_filters([target1, target2, target3], [a1f, a2f, a3f]);
        // Adaptive laws (38).
        self.run.d_hat = leaky(self.run.d_hat, g.kd, z4 * robust_d, dt);
        self.run.theta_hat = leaky(self.run.theta_hat, g.ktheta, z4 * robust_theta, dt);
        self.run.p_hat = match self.params.options.p_hat_bounds {
            None => leaky(p_hat, g.kp, z4 * alpha_u, dt),
            Some([lo, hi]) => {
                let prior = self.params.start.p_hat;
                (prior + leaky(p_hat - prior, g.kp, z4 * alpha_u, dt)).clamp(lo, hi)
            }
        };
        Some(Output {
            force_n: force,
            diagnostics: Diagnostics {
                errors: [z1, z2, z3, z4],
                estimates: [self.run.theta_hat, self.run.d_hat, self.run.p_hat, 0.0, 0.0],
                performance_bound: kappa,
                ..Diagnostics::default()
            },
        })
    }
}
