//! The linear-quadratic regulator of the paper's eq. (44).

use crate::care::{self, CareError};
use crate::design_check::{Invalid, check, check_feedforward, check_model, check_period};
use crate::{Controller, Diagnostics, FrictionFeedForward, Output, Setpoint};
use crane_plant::{CraneParams, State};
use nalgebra::Matrix4;

/// Where the LQR gain comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LqrGain {
    /// Design `K = R^-1 B' P` from the plant linearised at the target
    /// ([`care::linearise`]) and the stabilising solution `P` of the CARE with
    /// `Q = diag(q_diag)` and `R = r` ([`care::solve_care`]).
    Riccati {
        /// Diagonal of the state weight `Q` for `X = [x - x_d, x-dot, theta, theta-dot]`;
        /// each entry finite and `>= 0`.
        q_diag: [f64; 4],
        /// Input weight `R`, finite and `> 0`.
        r: f64,
    },
    /// Use this gain as it is (e.g. the paper's printed `K`).
    Direct {
        /// `[K1, K2, K3, K4]` of eq. (44), all finite.
        k: [f64; 4],
    },
}

/// Why an [`Lqr`] could not be built.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum LqrDesignError {
    /// A parameter is outside its domain.
    #[error("invalid {name} = {value}: must be {requirement}")]
    InvalidValue {
        /// The parameter, as named in the API (`"r"`, `"q_diag[2]"`, `"period_s"`, ...).
        name: &'static str,
        /// The rejected value.
        value: f64,
        /// What it must be.
        requirement: &'static str,
    },
    /// The Riccati equation has no usable stabilising solution.
    #[error("LQR design failed: {0}")]
    Care(#[from] CareError),
}

impl From<Invalid> for LqrDesignError {
    fn from(e: Invalid) -> Self {
        LqrDesignError::InvalidValue {
            name: e.name,
            value: e.value,
            requirement: e.requirement,
        }
    }
}

/// State feedback `u = -K X + u_ff`, eq. (44), with `X = [x - x_d, x-dot, theta,
/// theta-dot]` and the optional friction feed-forward `u_ff = -F_r(x-dot)` at the measured
/// velocity.
///
/// The law is static: the gain and the period are fixed at construction, a step is a dot
/// product, and [`Controller::reset`] has nothing to forget.
#[derive(Debug, Clone)]
pub struct Lqr {
    k: [f64; 4],
    feedforward: Option<FrictionFeedForward>,
    period_s: f64,
}

impl Lqr {
    /// An LQR for the nominal `model` with the given gain source, optional friction
    /// feed-forward and control period `period_s` (finite, `> 0`).
    ///
    /// Errors: any non-finite or out-of-domain value (model parameters, weights, a direct
    /// gain, feed-forward parameters, period) is rejected with its name; a Riccati design
    /// that has no stabilising solution gives [`LqrDesignError::Care`].
    pub fn new(
        model: &CraneParams,
        gain: LqrGain,
        feedforward: Option<FrictionFeedForward>,
        period_s: f64,
    ) -> Result<Lqr, LqrDesignError> {
        check_period(period_s)?;
        if let Some(ff) = &feedforward {
            check_feedforward(ff)?;
        }
        let k = match gain {
            LqrGain::Direct { k } => {
                const NAMES: [&str; 4] = ["k[0]", "k[1]", "k[2]", "k[3]"];
                for (name, &value) in NAMES.iter().zip(k.iter()) {
                    check(name, value, value.is_finite(), "finite")?;
                }
                k
            }
            LqrGain::Riccati { q_diag, r } => {
                check_model(model)?;
                const NAMES: [&str; 4] = ["q_diag[0]", "q_diag[1]", "q_diag[2]", "q_diag[3]"];
                for (name, &value) in NAMES.iter().zip(q_diag.iter()) {
                    check(
                        name,
                        value,
                        value.is_finite() && value >= 0.0,
                        "finite and >= 0",
                    )?;
                }
                check("r", r, r.is_finite() && r > 0.0, "finite and > 0")?;
                let (a, b) = care::linearise(model);
                let q = Matrix4::from_diagonal(&q_diag.into());
                let p = care::solve_care(&a, &b, &q, r)?;
                let k = care::gain(&b, r, &p);
                [k[0], k[1], k[2], k[3]]
            }
        };
        Ok(Lqr {
            k,
            feedforward,
            period_s,
        })
    }

    /// The gain `[K1, K2, K3, K4]` in use.
    pub fn gain(&self) -> [f64; 4] {
        self.k
    }
}

impl Controller for Lqr {
    fn reset(&mut self) {
        // Static law: no filter, estimate or clock to forget.
    }

    #[inline]
    fn step(&mut self, measured: &State, setpoint: &Setpoint) -> Output {
        let errors = [
            measured.x_m - setpoint.target_m,
            measured.v_m_per_s,
            measured.theta_rad,
            measured.omega_rad_per_s,
        ];
        let feedback: f64 = self.k.iter().zip(errors.iter()).map(|(k, e)| -k * e).sum();
        let feedforward_n = self
            .feedforward
            .map_or(0.0, |ff| ff.force_n(measured.v_m_per_s));
        Output {
            force_n: feedback + feedforward_n,
            diagnostics: Diagnostics {
                feedforward_n,
                errors,
                ..Diagnostics::default()
            },
        }
    }

    fn period_s(&self) -> f64 {
        self.period_s
    }

    fn name(&self) -> &'static str {
        "lqr"
    }
}
