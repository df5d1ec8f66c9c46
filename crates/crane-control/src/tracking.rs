//! `planned-tracking`: a swing-limited, near time-optimal reference for the payload
//! ([`crate::planner`]), tracked with feed-forward and feedback on the tracking error,
//! through an observer that estimates what the controller is not told
//! ([`crate::observer`]), inside a prescribed-performance funnel of the paper's eq. (15)
//! form.
//!
//! # The law, per tick
//!
//! 1. **Observe**: `(x, x-dot, theta, theta-dot)`, the unexplained acceleration `f`, the
//!    trolley mass and the Coulomb friction level, from the encoder positions.
//! 2. **Plan** on a new set-point (mid-move too, continuous): the payload path `p_r(t)`
//!    and from it the trolley reference. The swing angle that gives the payload the
//!    path's acceleration is `theta_r = -atan(p_r'' / g)`, the trolley sits at
//!    `x_r = p_r - l sin theta_r`; `x_r'`, `x_r''`, `theta_r'` follow exactly from the
//!    path's jerk and snap.
//! 3. **Track** in the paper's coordinates about the reference, linearised: the payload
//!    position, velocity, acceleration and jerk errors
//!    `xi = (dx + l dtheta, dx' + l dtheta', -g dtheta, -g dtheta')` (the paper's
//!    `eta1, eta2, x3, x4` taken about the reference instead of about the target) form a
//!    chain of four integrators whose input is `x4-dot`. The feedback
//!    `x4-dot = -phi K xi` places the chain's poles at the configured values
//!    (`(s + p1)(s + p2)(s + p3)(s + p4) = s⁴ + k3 s³ + k2 s² + k1 s + k0`); it is mapped
//!    back to a trolley acceleration through the pendulum,
//!    `dx'' = (l / g) x4-dot - g dtheta`, and added to the reference's `x_r''`.
//! 4. **Force**: the observer's model inverted for that acceleration (nominal masses
//!    adapted, friction at the estimated velocity, minus the unexplained part `f`).
//!
//! # The funnel (the paper's guaranteed transient performance)
//!
//! The weighted tracking error `s = K xi / k0` (metres: the payload position error plus
//! weighted derivatives) is kept inside `rho(t) = (rho0 - rho_inf) e^{-alpha t} +
//! rho_inf`, eq. (15)'s shape, with `t` counted from the last (re-)plan: the feedback is
//! scaled by `phi = 1 / (1 - (s / rho)²)`, which grows without bound as `s` nears the
//! funnel's edge. `s` has relative degree one (its rate contains `x4-dot` with the
//! positive gain `k3 / k0`), so a bounded disturbance cannot carry it across: this is
//! funnel control. Scaling the gain is safe: a chain of integrators with real
//! closed-loop poles is the LQR optimum of some diagonal `Q >= 0` (`p(s) p(-s)` has
//! coefficients of alternating sign), and an LQR gain multiplied by any `phi >= 1/2`
//! keeps `V = xi' P xi` decreasing (`V-dot = -xi' (Q + (2 phi - 1) K' R K) xi`).
//!
//! # Leaving the reference
//!
//! A payload kick or a blocked trolley can take the state far from the reference. When
//! the swing error amplitude `sqrt(dtheta² + (dtheta' / omega0)²)` exceeds its threshold
//! (or the payload position error its own), the law waits `replan_delay_s` for the
//! observer to converge on the new state, then re-plans from the *estimated* payload
//! state (position, velocity, acceleration and jerk, [`SwingPlanner::restart_from`]) to
//! the target, with the recovery swing limit; the funnel restarts with it. Until then
//! the feedback damps the swing on its own.

use crate::observer::{CraneObserver, Estimate, ObserverGains};
use crate::planner::{PathLimits, PathPoint, RAMP_SNAP_FACTOR, SwingPlanner};
use crate::{Controller, Diagnostics, Output, ReferencePoint, Setpoint};
use crane_plant::{CraneParams, Friction, State};

/// What the planner may use.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlannerSpec {
    /// The swing bound of a move, rad: the reference plans to this less
    /// `swing_margin_rad`.
    pub max_swing_rad: f64,
    /// Left between the reference's swing and `max_swing_rad` for the tracking error.
    pub swing_margin_rad: f64,
    /// The largest payload speed, m/s.
    pub max_speed_m_per_s: f64,
    /// The shortest ramp of the swing angle, s.
    pub ramp_s: f64,
    /// The largest force the nominal model may need for the planned path, N: the ramp
    /// is lengthened when `ramp_s` would need more.
    pub max_force_n: f64,
    /// The swing bound of a re-plan after the state left the reference, rad.
    pub recovery_swing_rad: f64,
}

/// The funnel around the weighted tracking error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FunnelSpec {
    /// `rho0`, m.
    pub start_m: f64,
    /// `rho_inf`, m.
    pub end_m: f64,
    /// `alpha`, 1/s.
    pub rate_per_s: f64,
}

/// When the state counts as having left the reference.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReplanSpec {
    /// Swing error amplitude, rad.
    pub swing_error_rad: f64,
    /// Payload position error, m.
    pub position_error_m: f64,
    /// Wait this long after detecting it before re-planning, s.
    pub delay_s: f64,
    /// No new detection this long after a re-plan, s.
    pub holdoff_s: f64,
}

/// Everything `planned-tracking` is built from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackingParams {
    /// The nominal model: `l` and `g` taken as exact, the masses as priors.
    pub model: CraneParams,
    /// The friction prior (its `v` and `f2` are used as they are, `f1` is adapted).
    pub friction: Friction,
    /// The planner.
    pub planner: PlannerSpec,
    /// Closed-loop poles of the tracking-error chain, rad/s (all positive).
    pub poles_rad_per_s: [f64; 4],
    /// The observer.
    pub observer: ObserverGains,
    /// The funnel.
    pub funnel: FunnelSpec,
    /// Leaving the reference.
    pub replan: ReplanSpec,
    /// The actuator limit the force is clamped to (as [`crate::Limited`] does), N: the
    /// observer's model needs the force actually applied.
    pub force_limit_n: f64,
}

/// Why a [`TrackingParams`] cannot be built into a controller.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TrackingDesignError {
    /// A value outside its range (the configuration checks these first).
    #[error("{field} = {value} is not allowed: {allowed}")]
    OutOfRange {
        /// Which value.
        field: &'static str,
        /// Its value.
        value: f64,
        /// What is allowed.
        allowed: &'static str,
    },
}

impl TrackingParams {
    /// The payload-acceleration bound and the ramp the planner uses for a move: the
    /// configured ramp, lengthened until the nominal feed-forward's peak,
    /// `(M + m_p) A + M (l / g) A S''_max / t_r² + f1 + |f2| v_max²`, fits `max_force_n`.
    pub fn path_limits(&self) -> Result<PathLimits, TrackingDesignError> {
        let p = &self.planner;
        let swing = p.max_swing_rad - p.swing_margin_rad;
        if !(swing > 0.0 && swing < 1.0) {
            return Err(TrackingDesignError::OutOfRange {
                field: "planner max_swing less swing_margin",
                value: swing,
                allowed: "0 < value < 1 rad",
            });
        }
        let g = self.model.gravity_m_per_s2;
        let accel = g * swing.tan();
        let (big_m, m, l) = (
            self.model.trolley_mass_kg,
            self.model.payload_mass_kg,
            self.model.rope_length_m,
        );
        let v = p.max_speed_m_per_s.min(10.0);
        let room = p.max_force_n
            - (big_m + m) * accel
            - self.friction.coulomb_n
            - self.friction.quadratic_n_s2_per_m2.abs() * v * v;
        if room.is_nan() || room <= 0.0 {
            return Err(TrackingDesignError::OutOfRange {
                field: "planner max_force_n",
                value: p.max_force_n,
                allowed: "more than (M + m_p) g tan(max swing) + the friction at full speed",
            });
        }
        let ramp_for_force = (big_m * l * accel * RAMP_SNAP_FACTOR / (g * room)).sqrt();
        Ok(PathLimits {
            max_accel_m_per_s2: accel,
            max_speed_m_per_s: p.max_speed_m_per_s,
            ramp_s: p.ramp_s.max(ramp_for_force),
        })
    }

    /// The feedback gains `(k0, k1, k2, k3)` of the configured poles.
    pub fn chain_gains(&self) -> [f64; 4] {
        // Coefficients of prod (s + p_i), lowest first.
        let mut c = [1.0, 0.0, 0.0, 0.0, 0.0];
        for (n, &p) in self.poles_rad_per_s.iter().enumerate() {
            for i in (0..=n + 1).rev() {
                let lower = if i > 0 { c[i - 1] } else { 0.0 };
                c[i] = c[i] * p + lower;
            }
        }
        [c[0], c[1], c[2], c[3]]
    }
}

/// The trolley reference that puts the payload on the path point `r`, and the trolley's
/// acceleration along it.
fn trolley_reference(r: &PathPoint, l: f64, g: f64) -> (ReferencePoint, f64) {
    // theta_r = -atan(q), q = p'' / g, and its exact derivatives.
    let q = r.a / g;
    let (q1, q2) = (r.j / g, r.s / g);
    let den = 1.0 + q * q;
    let theta = -q.atan();
    let omega = -q1 / den;
    let alpha = -q2 / den + 2.0 * q * q1 * q1 / (den * den);
    let (s, c) = theta.sin_cos();
    let x = r.p - l * s;
    let v = r.v - l * c * omega;
    let accel = r.a - l * (c * alpha - s * omega * omega);
    (
        ReferencePoint {
            payload_m: r.p,
            x_m: x,
            v_m_per_s: v,
            theta_rad: theta,
            omega_rad_per_s: omega,
        },
        accel,
    )
}

/// The `planned-tracking` controller.
#[derive(Debug, Clone)]
pub struct PlannedTracking {
    params: TrackingParams,
    limits: PathLimits,
    gains: [f64; 4],
    period_s: f64,
    observer: CraneObserver,
    planner: Option<SwingPlanner>,
    tick: u64,
    target_m: f64,
    funnel_start_s: f64,
    funnel_rho0_m: f64,
    /// A detected departure waits for the observer until this time.
    replan_at_s: Option<f64>,
    last_replan_s: f64,
    replans: u64,
}

impl PlannedTracking {
    /// Build the controller for ticks of `period_s`.
    pub fn new(params: TrackingParams, period_s: f64) -> Result<Self, TrackingDesignError> {
        let check = |field: &'static str, value: f64, ok: bool, allowed: &'static str| {
            if ok {
                Ok(())
            } else {
                Err(TrackingDesignError::OutOfRange {
                    field,
                    value,
                    allowed,
                })
            }
        };
        check(
            "period_s",
            period_s,
            period_s > 0.0 && period_s.is_finite(),
            "0 < value",
        )?;
        for p in params.poles_rad_per_s {
            check("poles_rad_per_s", p, p > 0.0 && p.is_finite(), "0 < value")?;
        }
        let f = params.funnel;
        check("funnel end_m", f.end_m, f.end_m > 0.0, "0 < value")?;
        check(
            "funnel start_m",
            f.start_m,
            f.start_m >= f.end_m,
            "value >= funnel end_m",
        )?;
        check(
            "funnel rate_per_s",
            f.rate_per_s,
            f.rate_per_s >= 0.0,
            "0 <= value",
        )?;
        let limits = params.path_limits()?;
        Ok(PlannedTracking {
            observer: CraneObserver::new(params.model, params.friction, params.observer, period_s),
            gains: params.chain_gains(),
            params,
            limits,
            period_s,
            planner: None,
            tick: 0,
            target_m: f64::NAN,
            funnel_start_s: 0.0,
            funnel_rho0_m: f.start_m,
            replan_at_s: None,
            last_replan_s: f64::NEG_INFINITY,
            replans: 0,
        })
    }

    /// The configuration it was built from.
    pub fn params(&self) -> &TrackingParams {
        &self.params
    }

    /// The limits of its moves (the ramp possibly lengthened for the force limit).
    pub fn path_limits(&self) -> PathLimits {
        self.limits
    }

    /// How many times the state left the reference and the move was re-planned.
    pub fn replans(&self) -> u64 {
        self.replans
    }

    /// The funnel's bound at `t_s`.
    fn rho(&self, t_s: f64) -> f64 {
        let f = self.params.funnel;
        (self.funnel_rho0_m - f.end_m) * (-f.rate_per_s * (t_s - self.funnel_start_s)).exp()
            + f.end_m
    }

    fn restart_funnel(&mut self, t_s: f64, s_m: f64) {
        self.funnel_start_s = t_s;
        self.funnel_rho0_m = self.params.funnel.start_m.max(1.5 * s_m.abs());
    }

    /// The flat tracking errors `xi` of the estimate against the reference.
    fn errors(&self, e: &Estimate, r: &ReferencePoint) -> [f64; 4] {
        let (l, g) = (
            self.params.model.rope_length_m,
            self.params.model.gravity_m_per_s2,
        );
        let dtheta = e.theta_rad - r.theta_rad;
        let domega = e.omega_rad_per_s - r.omega_rad_per_s;
        [
            e.x_m - r.x_m + l * dtheta,
            e.v_m_per_s - r.v_m_per_s + l * domega,
            -g * dtheta,
            -g * domega,
        ]
    }

    fn weighted(&self, xi: &[f64; 4]) -> f64 {
        let k = &self.gains;
        (k[0] * xi[0] + k[1] * xi[1] + k[2] * xi[2] + k[3] * xi[3]) / k[0]
    }

    /// Has the state left the reference? (swing error amplitude or payload position)
    fn departed(&self, e: &Estimate, r: &ReferencePoint, xi: &[f64; 4]) -> bool {
        let (l, g) = (
            self.params.model.rope_length_m,
            self.params.model.gravity_m_per_s2,
        );
        let omega0 = (g / l).sqrt();
        let dtheta = e.theta_rad - r.theta_rad;
        let domega = (e.omega_rad_per_s - r.omega_rad_per_s) / omega0;
        let rp = self.params.replan;
        (dtheta * dtheta + domega * domega).sqrt() > rp.swing_error_rad
            || xi[0].abs() > rp.position_error_m
    }
}

impl Controller for PlannedTracking {
    fn reset(&mut self) {
        self.observer.reset();
        self.planner = None;
        self.tick = 0;
        self.target_m = f64::NAN;
        self.funnel_start_s = 0.0;
        self.funnel_rho0_m = self.params.funnel.start_m;
        self.replan_at_s = None;
        self.last_replan_s = f64::NEG_INFINITY;
        self.replans = 0;
    }

    fn step(&mut self, measured: &State, setpoint: &Setpoint) -> Output {
        let t = self.tick as f64 * self.period_s;
        self.tick += 1;
        let (l, g) = (
            self.params.model.rope_length_m,
            self.params.model.gravity_m_per_s2,
        );
        if !(measured.x_m.is_finite() && measured.theta_rad.is_finite()) {
            // Nothing trustworthy to act on; the supervisor trips on the same sample.
            return Output {
                force_n: 0.0,
                diagnostics: Diagnostics {
                    envelope_lost: true,
                    ..Diagnostics::default()
                },
            };
        }
        let e = self.observer.update(measured.x_m, measured.theta_rad);
        let planner = self.planner.get_or_insert_with(|| {
            SwingPlanner::new(self.limits, t, measured.x_m + l * measured.theta_rad.sin())
        });
        if setpoint.target_m.is_finite() && setpoint.target_m != self.target_m {
            self.target_m = setpoint.target_m;
            planner.plan(t, setpoint.target_m);
            self.funnel_start_s = t;
            self.funnel_rho0_m = self.params.funnel.start_m;
        }
        planner.fold(t);
        let (mut reference, mut accel_r) = trolley_reference(&planner.at(t), l, g);
        let mut xi = self.errors(&e, &reference);

        // Leaving the reference: detect, let the observer converge, re-plan.
        let rp = self.params.replan;
        if self.replan_at_s.is_none()
            && t - self.last_replan_s > rp.holdoff_s
            && self.departed(&e, &reference, &xi)
        {
            self.replan_at_s = Some(t + rp.delay_s);
            let s = self.weighted(&xi);
            self.restart_funnel(t, s);
        }
        if self.replan_at_s.is_some_and(|at| t >= at) {
            self.replan_at_s = None;
            self.last_replan_s = t;
            self.replans += 1;
            let (s, c) = e.theta_rad.sin_cos();
            let p = e.x_m + l * s;
            let v = e.v_m_per_s + l * c * e.omega_rad_per_s;
            let a = -g * s / c;
            let j = -g * e.omega_rad_per_s / (c * c);
            let recovery = g * self.params.planner.recovery_swing_rad.tan();
            // Back to the target (or, before any set-point, to where the payload is).
            let target = if self.target_m.is_finite() {
                self.target_m
            } else {
                p
            };
            if let Some(planner) = self.planner.as_mut() {
                planner.restart_from(t, p, v, a, j);
                planner.plan_with(t, target, recovery.max(1.2 * a.abs()));
                (reference, accel_r) = trolley_reference(&planner.at(t), l, g);
            }
            xi = self.errors(&e, &reference);
            let s = self.weighted(&xi);
            self.restart_funnel(t, s);
        }

        // The funnel.
        let mut s = self.weighted(&xi);
        let mut left = false;
        if s.abs() >= 0.95 * self.rho(t) {
            left = true;
            self.restart_funnel(t, s);
            s = self.weighted(&xi);
        }
        let rho = self.rho(t);
        let q = (s / rho).clamp(-0.95, 0.95);
        let phi = 1.0 / (1.0 - q * q);

        let k = &self.gains;
        let x4_dot = -phi * (k[0] * xi[0] + k[1] * xi[1] + k[2] * xi[2] + k[3] * xi[3]);
        let dtheta = e.theta_rad - reference.theta_rad;
        let accel = accel_r + l / g * x4_dot - g * dtheta;
        let force = self.observer.force_for(accel);
        let limit = self.params.force_limit_n;
        let applied = if force.is_finite() {
            force.clamp(-limit, limit)
        } else {
            0.0
        };
        self.observer.set_applied_force(applied);
        Output {
            force_n: force,
            diagnostics: Diagnostics {
                feedforward_n: self.observer.model_force(
                    accel_r,
                    reference.v_m_per_s,
                    reference.theta_rad,
                    reference.omega_rad_per_s,
                ),
                sliding_surface: s,
                errors: xi,
                estimates: [
                    e.trolley_mass_kg,
                    e.payload_mass_kg,
                    e.coulomb_n,
                    e.residual_m_per_s2 * e.trolley_mass_kg,
                    phi,
                ],
                performance_bound: rho,
                envelope_lost: left,
                reference: Some(reference),
            },
        }
    }

    fn observe_applied(&mut self, force_n: f64) {
        self.observer.set_applied_force(force_n);
    }

    /// The clock (and with it the reference) moves on by `ticks`; the observer coasts on
    /// its model through the first hundred of them (beyond that it would only drift: it
    /// takes the next reading as it comes, its gains pull it in).
    fn skip(&mut self, ticks: u64) {
        for _ in 0..ticks.min(100) {
            self.observer.coast();
        }
        self.tick += ticks;
    }

    fn period_s(&self) -> f64 {
        self.period_s
    }

    fn name(&self) -> &'static str {
        "planned-tracking"
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chain_gains_are_the_coefficients_of_the_pole_polynomial() {
        let p = TrackingParams {
            poles_rad_per_s: [1.0, 2.0, 3.0, 4.0],
            ..params()
        };
        // (s+1)(s+2)(s+3)(s+4) = s^4 + 10 s^3 + 35 s^2 + 50 s + 24
        assert_eq!(p.chain_gains(), [24.0, 50.0, 35.0, 10.0]);
    }

    pub(crate) fn params() -> TrackingParams {
        TrackingParams {
            model: CraneParams::PAPER,
            friction: Friction {
                coulomb_n: 1.0,
                coulomb_velocity_m_per_s: 0.01,
                quadratic_n_s2_per_m2: -0.5,
            },
            planner: PlannerSpec {
                max_swing_rad: 1.69_f64.to_radians(),
                swing_margin_rad: 0.04_f64.to_radians(),
                max_speed_m_per_s: 1.0,
                ramp_s: 0.15,
                max_force_n: 15.0,
                recovery_swing_rad: 4.0_f64.to_radians(),
            },
            poles_rad_per_s: [5.0; 4],
            observer: ObserverGains::DEFAULT,
            funnel: FunnelSpec {
                start_m: 0.03,
                end_m: 0.015,
                rate_per_s: 1.0,
            },
            replan: ReplanSpec {
                swing_error_rad: 1.0_f64.to_radians(),
                position_error_m: 0.02,
                delay_s: 0.1,
                holdoff_s: 0.3,
            },
            force_limit_n: 30.0,
        }
    }

    #[test]
    fn the_reference_puts_the_payload_on_its_path() {
        let (l, g) = (0.8, 9.8);
        let r = PathPoint {
            p: 0.2,
            v: 0.3,
            a: -0.25,
            j: 1.0,
            s: 20.0,
            c: 0.0,
        };
        let (x, accel) = trolley_reference(&r, l, g);
        assert!((x.x_m + l * x.theta_rad.sin() - r.p).abs() < 1e-15);
        assert!(
            (g * x.theta_rad.tan() + r.a).abs() < 1e-12,
            "p'' = -g tan theta_r"
        );
        // The trolley acceleration is the second derivative of x_r: central differences
        // of x_r along a path with constant snap.
        let at = |h: f64| {
            let p = PathPoint {
                p: r.p
                    + r.v * h
                    + r.a * h * h / 2.0
                    + r.j * h.powi(3) / 6.0
                    + r.s * h.powi(4) / 24.0,
                v: r.v + r.a * h + r.j * h * h / 2.0 + r.s * h.powi(3) / 6.0,
                a: r.a + r.j * h + r.s * h * h / 2.0,
                j: r.j + r.s * h,
                s: r.s,
                c: 0.0,
            };
            trolley_reference(&p, l, g).0
        };
        let h = 1e-4;
        let (lo, hi) = (at(-h), at(h));
        assert!(((hi.x_m - 2.0 * x.x_m + lo.x_m) / (h * h) - accel).abs() < 1e-5);
        assert!(((hi.x_m - lo.x_m) / (2.0 * h) - x.v_m_per_s).abs() < 1e-7);
        assert!(((hi.theta_rad - lo.theta_rad) / (2.0 * h) - x.omega_rad_per_s).abs() < 1e-7);
    }

    #[test]
    fn the_ramp_is_lengthened_when_the_force_limit_needs_it() {
        let mut p = params();
        assert_eq!(p.path_limits().map(|l| l.ramp_s), Ok(0.15));
        p.planner.max_force_n = 5.0;
        let l = p.path_limits().expect("feasible");
        assert!(l.ramp_s > 0.15, "{l:?}");
        p.planner.max_force_n = 1.5;
        assert!(p.path_limits().is_err());
    }
}
