//! The sliding-mode baseline, the paper's eq. (45) with its printed typos corrected.
//!
//! Sliding variable `s = x-dot + lambda11 (x - x_d) + alpha21 theta-dot + lambda21 theta`.
//! With the exact dynamics (`crane_plant::dynamics`), `D = M + m_p sin² theta` and
//! `F` the total force on the trolley,
//!
//! ```text
//! x-ddot       = [F + m_p sin theta (g cos theta + l theta-dot²)] / D
//! l theta-ddot = -(x-ddot cos theta + g sin theta)
//! s-dot        = x-ddot (l - alpha21 cos theta) / l + lambda11 x-dot + lambda21 theta-dot
//!                - alpha21 g sin theta / l
//! ```
//!
//! Imposing the reaching law `s-dot = -k_s tanh(c s)` (the paper's `sgn` smoothed, `c = 10`)
//! and solving for `F`:
//!
//! ```text
//! u = -(D l / (l - alpha21 cos theta)) k_s tanh(c s) - m_p sin theta (g cos theta + l theta-dot²)
//!     - (D l / (l - alpha21 cos theta)) (lambda11 x-dot + lambda21 theta-dot - alpha21 g sin theta / l)
//! ```
//!
//! The printed eq. (45) differs in two places: `sin 62θ` stands for `sin² θ`, and its
//! switching term carries `+`, which gives `s-dot = +k_s tanh(c s)` (the sliding variable
//! is pushed away from zero and the trolley runs off). `docs/control-law.md` has the
//! details; `tests/baselines.rs` checks both.

use crate::design_check::{Invalid, check, check_feedforward, check_model, check_period};
use crate::{Controller, Diagnostics, FrictionFeedForward, Output, Setpoint};
use crane_plant::{CraneParams, State};

/// Gains of the sliding-mode law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SmcGains {
    /// Weight `lambda11 > 0` of the position error in `s` (on `s = 0` with no swing,
    /// the error decays at this rate, 1/s).
    pub lambda11: f64,
    /// Weight `lambda21` of the swing angle in `s`.
    pub lambda21: f64,
    /// Weight `alpha21` of the swing rate in `s`; `|alpha21| < l` so that
    /// `l - alpha21 cos theta` never vanishes.
    pub alpha21: f64,
    /// Reaching gain `k_s >= 0`: the rate `|s-dot|` far from the surface (with `k_s = 0`
    /// only the equivalent control is left and `s` keeps its initial value).
    pub ks: f64,
    /// Slope `c > 0` of `tanh(c s)`, the smoothed `sgn(s)`.
    pub tanh_gain: f64,
}

impl SmcGains {
    /// The paper's gains (Section V-A): `lambda11 = 1.2`, `lambda21 = -2`,
    /// `alpha21 = 0.2`, `k_s = 1.2`, and `sgn(s)` replaced by `tanh(10 s)`.
    pub const PAPER: SmcGains = SmcGains {
        lambda11: 1.2,
        lambda21: -2.0,
        alpha21: 0.2,
        ks: 1.2,
        tanh_gain: 10.0,
    };
}

/// Why an [`Smc`] could not be built.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum SmcDesignError {
    /// A parameter is outside its domain.
    #[error("invalid {name} = {value}: must be {requirement}")]
    InvalidValue {
        /// The parameter, as named in the API (`"alpha21"`, `"period_s"`, ...).
        name: &'static str,
        /// The rejected value.
        value: f64,
        /// What it must be.
        requirement: &'static str,
    },
}

impl From<Invalid> for SmcDesignError {
    fn from(e: Invalid) -> Self {
        SmcDesignError::InvalidValue {
            name: e.name,
            value: e.value,
            requirement: e.requirement,
        }
    }
}

/// The sliding-mode law above, on the nominal model it is given, with optional friction
/// feed-forward `-F_r(x-dot)` added to the force.
///
/// On the exact model without friction (or with friction exactly compensated) the law
/// makes `s-dot = -k_s tanh(c s)` identically. The law is static: [`Controller::reset`]
/// has nothing to forget.
#[derive(Debug, Clone)]
pub struct Smc {
    model: CraneParams,
    gains: SmcGains,
    feedforward: Option<FrictionFeedForward>,
    period_s: f64,
}

impl Smc {
    /// A sliding-mode controller for the nominal `model` (`M`, `m_p`, `l`, `g`), gains
    /// `gains`, optional friction feed-forward and control period `period_s`.
    ///
    /// Errors: non-finite values, a non-positive period, mass, length or gravity,
    /// `lambda11 <= 0`, `k_s < 0`, `tanh_gain <= 0`, `|alpha21| >= l` (the gain
    /// `D l / (l - alpha21 cos theta)` would be unbounded), invalid feed-forward
    /// parameters.
    pub fn new(
        model: &CraneParams,
        gains: SmcGains,
        feedforward: Option<FrictionFeedForward>,
        period_s: f64,
    ) -> Result<Smc, SmcDesignError> {
        check_period(period_s)?;
        check_model(model)?;
        if let Some(ff) = &feedforward {
            check_feedforward(ff)?;
        }
        let g = &gains;
        check(
            "lambda11",
            g.lambda11,
            g.lambda11.is_finite() && g.lambda11 > 0.0,
            "finite and > 0",
        )?;
        check("lambda21", g.lambda21, g.lambda21.is_finite(), "finite")?;
        check(
            "alpha21",
            g.alpha21,
            g.alpha21.is_finite() && g.alpha21.abs() < model.rope_length_m,
            "finite with |alpha21| < rope length l",
        )?;
        check(
            "ks",
            g.ks,
            g.ks.is_finite() && g.ks >= 0.0,
            "finite and >= 0",
        )?;
        check(
            "tanh_gain",
            g.tanh_gain,
            g.tanh_gain.is_finite() && g.tanh_gain > 0.0,
            "finite and > 0",
        )?;
        Ok(Smc {
            model: *model,
            gains,
            feedforward,
            period_s,
        })
    }

    /// The gains in use.
    pub fn gains(&self) -> SmcGains {
        self.gains
    }

    /// The sliding variable `s` for a state and target.
    #[inline]
    pub fn sliding_surface(&self, measured: &State, setpoint: &Setpoint) -> f64 {
        let g = &self.gains;
        measured.v_m_per_s
            + g.lambda11 * (measured.x_m - setpoint.target_m)
            + g.alpha21 * measured.omega_rad_per_s
            + g.lambda21 * measured.theta_rad
    }
}

impl Controller for Smc {
    fn reset(&mut self) {
        // Static law: no filter, estimate or clock to forget.
    }

    #[inline]
    fn step(&mut self, measured: &State, setpoint: &Setpoint) -> Output {
        let g = &self.gains;
        let p = &self.model;
        let m = p.payload_mass_kg;
        let l = p.rope_length_m;
        let grav = p.gravity_m_per_s2;
        let (sin, cos) = measured.theta_rad.sin_cos();
        let v = measured.v_m_per_s;
        let w = measured.omega_rad_per_s;

        let s = self.sliding_surface(measured, setpoint);
        let d = p.trolley_mass_kg + m * sin * sin;
        // x-ddot enters s-dot with the factor (l - alpha21 cos theta) / l; |alpha21| < l
        // (checked at construction) keeps it >= (l - |alpha21|) / l > 0.
        let input_gain = d * l / (l - g.alpha21 * cos);
        let reaching = g.ks * (g.tanh_gain * s).tanh();
        let drift = g.lambda11 * v + g.lambda21 * w - g.alpha21 * grav * sin / l;
        let payload = m * sin * (grav * cos + l * w * w);
        let law = -input_gain * (reaching + drift) - payload;

        let feedforward_n = self.feedforward.map_or(0.0, |ff| ff.force_n(v));
        Output {
            force_n: law + feedforward_n,
            diagnostics: Diagnostics {
                feedforward_n,
                sliding_surface: s,
                errors: [measured.x_m - setpoint.target_m, v, measured.theta_rad, w],
                ..Diagnostics::default()
            },
        }
    }

    fn period_s(&self) -> f64 {
        self.period_s
    }

    fn name(&self) -> &'static str {
        "smc"
    }
}
