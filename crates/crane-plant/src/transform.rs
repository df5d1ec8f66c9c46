//! The paper's change of variables, eq. (8), (11), (13), and the right-hand side of its
//! transformed dynamics, eq. (14), with the printed typos corrected.
//!
//! ```text
//! eta1 = x - x_d + mu(theta),   mu(theta) = l ln(sec theta + tan theta) = l asinh(tan theta)   (8), (11)
//! eta2 = x-dot + l theta-dot / cos theta                                                    (13)
//! x3   = -g tan theta
//! x4   = -g theta-dot / cos² theta
//! ```
//!
//! and, with `D = M + m_p sin² theta`,
//!
//! ```text
//! eta1-dot = eta2
//! eta2-dot = x3 - l x3 x4² / (g² + x3²)^1.5        (= k_eta x3, eq. 16)
//! x3-dot   = x4
//! x4-dot   = varsigma u + vartheta' f + psi + dbar
//! ```
//!
//! where, corrected from the printed eq. (14) (derivations in `docs/control-law.md`):
//! `varsigma = g / (D l cos theta)`; `psi = -2 g theta-dot² tan theta / cos² theta`
//! (printed: `2 theta-dot² tan theta`); `dbar = varsigma d` (printed: a factor counted
//! twice); and the parameter vector has four entries to match the four regressor
//! entries (printed: three), the friction getting one entry per term of eq. (3):
//!
//! ```text
//! vartheta = [ m_p/D,  (M + m_p)/(D l),  -f1 tanh(x-dot/v)/(D l),  f2/(D l) ]
//! f        = [ g theta-dot² tan theta,  g² sin theta / cos² theta,  g / cos theta,  g |x-dot| x-dot / cos theta ]
//! ```
//!
//! The transform is defined for `|theta| < pi/2` only ([`in_domain`]); outside it the
//! values are not finite and users must not rely on them.

use crate::{CraneParams, Friction, State};

/// What the change of variables needs of the crane: the rope length and gravity, and
/// nothing else. The adaptive controller works from this alone (the paper's
/// Assumption 1: `l` is known; `M`, `m_p` and the friction are not).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RopeGeometry {
    /// Rope length `l`.
    pub rope_length_m: f64,
    /// Gravitational acceleration `g`.
    pub gravity_m_per_s2: f64,
}

impl RopeGeometry {
    /// The eq. (17) bound `sqrt(g³ / l)` on `|x4|`.
    pub fn x4_bound(&self) -> f64 {
        (self.gravity_m_per_s2.powi(3) / self.rope_length_m).sqrt()
    }
}

impl From<&CraneParams> for RopeGeometry {
    fn from(p: &CraneParams) -> Self {
        RopeGeometry {
            rope_length_m: p.rope_length_m,
            gravity_m_per_s2: p.gravity_m_per_s2,
        }
    }
}

/// The transformed coordinates of eq. (8), (13).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transformed {
    /// `eta1 = x - x_d + mu(theta)`, metres.
    pub eta1: f64,
    /// `eta2 = x-dot + l theta-dot / cos theta`, m/s.
    pub eta2: f64,
    /// `x3 = -g tan theta`, m/s².
    pub x3: f64,
    /// `x4 = -g theta-dot / cos² theta`, m/s³.
    pub x4: f64,
}

/// `true` when the transform is defined at angle `theta_rad`: `|theta| < pi/2`.
#[inline]
pub fn in_domain(theta_rad: f64) -> bool {
    theta_rad.abs() < core::f64::consts::FRAC_PI_2
}

/// `mu(theta) = l ln(sec theta + tan theta)`, eq. (11), computed as `l asinh(tan theta)`
/// (the same function, the inverse Gudermannian, without the cancellation near 0).
/// Its derivative is `l / cos theta`.
#[inline]
pub fn mu(rope_length_m: f64, theta_rad: f64) -> f64 {
    rope_length_m * theta_rad.tan().asinh()
}

/// The inverse of [`mu`]: the angle whose `mu` is `mu_m` (`theta = gd(mu / l)`).
#[inline]
pub fn mu_inverse(rope_length_m: f64, mu_m: f64) -> f64 {
    (mu_m / rope_length_m).sinh().atan()
}

/// The transformed coordinates of `state` for target position `target_m`.
#[inline]
pub fn transform(p: &RopeGeometry, state: &State, target_m: f64) -> Transformed {
    let l = p.rope_length_m;
    let g = p.gravity_m_per_s2;
    let cos = state.theta_rad.cos();
    Transformed {
        eta1: state.x_m - target_m + mu(l, state.theta_rad),
        eta2: state.v_m_per_s + l * state.omega_rad_per_s / cos,
        x3: -g * state.theta_rad.tan(),
        x4: -g * state.omega_rad_per_s / (cos * cos),
    }
}

/// The gain `k_eta = 1 - l x4² / (g² + x3²)^1.5` of eq. (16): `eta2-dot = k_eta x3`.
/// Positive while `|x4| < sqrt(g³ / l)` (eq. 17).
#[inline]
pub fn k_eta(p: &RopeGeometry, x3: f64, x4: f64) -> f64 {
    let g = p.gravity_m_per_s2;
    1.0 - p.rope_length_m * x4 * x4 / (g * g + x3 * x3).powf(1.5)
}

/// The terms of the last line of eq. (14) at a state: `x4-dot = varsigma u +
/// vartheta' f + psi + dbar`. The plant knows them exactly; the adaptive controller only
/// knows their structure.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Eq14Terms {
    /// Input gain `varsigma = g / (D l cos theta)`.
    pub varsigma: f64,
    /// Unknown (time-varying) parameter vector `vartheta`.
    pub vartheta: [f64; 4],
    /// Known regressor `f`.
    pub regressor: [f64; 4],
    /// `psi = -2 g theta-dot² tan theta / cos² theta = 2 x4 theta-dot tan theta`.
    pub psi: f64,
    /// Disturbance term `dbar = varsigma d`.
    pub dbar: f64,
}

impl Eq14Terms {
    /// The terms at `state` with rail friction `friction` and disturbance force `d_n`.
    pub fn at(p: &CraneParams, friction: &Friction, state: &State, d_n: f64) -> Self {
        let m = p.payload_mass_kg;
        let l = p.rope_length_m;
        let g = p.gravity_m_per_s2;
        let (sin, cos) = state.theta_rad.sin_cos();
        let tan = sin / cos;
        let d = p.d(state.theta_rad);
        let v = state.v_m_per_s;
        let w = state.omega_rad_per_s;
        let varsigma = g / (d * l * cos);
        Eq14Terms {
            varsigma,
            vartheta: [
                m / d,
                (p.trolley_mass_kg + m) / (d * l),
                -friction.coulomb_n * (v / friction.coulomb_velocity_m_per_s).tanh() / (d * l),
                friction.quadratic_n_s2_per_m2 / (d * l),
            ],
            regressor: [
                g * w * w * tan,
                g * g * sin / (cos * cos),
                g / cos,
                g * v.abs() * v / cos,
            ],
            psi: -2.0 * g * w * w * tan / (cos * cos),
            dbar: varsigma * d_n,
        }
    }

    /// `x4-dot` for control force `u_n`.
    pub fn x4_dot(&self, u_n: f64) -> f64 {
        let vf: f64 = self
            .vartheta
            .iter()
            .zip(self.regressor.iter())
            .map(|(a, b)| a * b)
            .sum();
        self.varsigma * u_n + vf + self.psi + self.dbar
    }
}
