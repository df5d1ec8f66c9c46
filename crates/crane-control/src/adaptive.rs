//! The adaptive anti-swing controller with guaranteed transient performance: the
//! paper's Section III, eq. (15)-(38), with the printed typos corrected.
//!
//! The law works only from the measured state, the target and the rope geometry
//! ([`RopeGeometry`]: `l` and `g`); it never sees `M`, `m_p` or the friction, which enter
//! only through the adapted estimates. `docs/control-law.md` derives every line.
//!
//! It regulates to the fixed target as the paper does. ([`ErrorDynamics`] also takes the
//! errors about a moving payload reference, for analysis. The variant that tracked a
//! planned path, `adaptive-plus`, is retired: `planned-tracking` does what it was for,
//! better on every plant; `docs/control-law.md` has the comparison.)

use crate::funnel::Funnel;
use crate::planner::PathPoint;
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
        if !transform::in_domain(state.theta_rad) {
            return None;
        }
        let z = transform::transform(rope, state, reference.p);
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
    started: bool,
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

    /// The reference: the paper regulates to the fixed target.
    fn reference(&self) -> PathPoint {
        PathPoint {
            p: self.run.target_m,
            ..PathPoint::default()
        }
    }

    /// Start the performance function and the filters afresh (a new move).
    fn restart_funnel(&mut self) {
        self.run.t_s = 0.0;
        self.run.fresh = true;
        self.run.kappa0 = self.params.funnels.kappa0;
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
            started: false,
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
            self.restart_funnel();
        }
        let out = match self.law(measured) {
            Some(o) => o,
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
        "adaptive"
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

    /// The law at the current time, updating filters and estimates; `None` (and no
    /// update) when the state is outside the funnels or a value is not finite.
    fn law(&mut self, m: &State) -> Option<Output> {
        let g = self.params.gains;
        let rope = self.params.rope;
        let (kappa, kappa_dot) = self.kappa();
        let reference = self.reference();
        let ed = ErrorDynamics::at(&rope, &self.funnels, m, &reference, kappa, kappa_dot)?;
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
        let alpha2 = -k2 * z2 - gamma1 * z1 + a1f_dot - ref2;
        let target2 = alpha2 / gamma2;
        let (a2f, a2f_dot) = self.filter_output(1, target2, eps2);
        // Step 3.
        let z3 = e3 - a2f;
        let alpha3 = -k3 * z3 - gamma2 * z2 + lambda2 * e3 + a2f_dot - ref3;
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
        let chi = (-g.chi_rate_per_s * self.run.move_t_s).exp();
        let l3sq = lambda3 * lambda3;
        let robust_theta = z4 * l3sq * ftf / (z4 * z4 * l3sq * ftf + chi * chi).sqrt();
        let robust_d = z4 * l3sq / (z4 * z4 * l3sq + chi * chi).sqrt();
        let alpha_u = k4 * z4
            + gamma3 * z3
            + self.run.theta_hat * robust_theta
            + lambda3 * psi
            + self.run.d_hat * robust_d
            - a3f_dot;
        let dt = self.period_s;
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
        self.run.p_hat = leaky(p_hat, g.kp, z4 * alpha_u, dt);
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
