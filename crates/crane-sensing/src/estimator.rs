//! Velocity estimation from sampled positions.

use crane_plant::State;

/// A first-order filtered differentiator ("dirty derivative"), `s / (tau s + 1)`.
///
/// Each sample takes the backward difference of the position over the period and passes
/// it through a first-order low-pass with time constant `tau`, discretised exactly for
/// a constant input over the period:
///
/// `v_k = a v_{k-1} + (1 - a) (p_k - p_{k-1}) / T`, with `a = exp(-T / tau)`.
///
/// The backward difference of a quantised position jumps by one count per period
/// (`1/(counts T)`); the low-pass spreads that over `tau`. The price is a lag of about
/// `tau + T/2`. With `tau = 0` it is the plain backward difference.
/// The first sample after a reset only primes the filter and returns zero velocity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VelocityEstimator {
    a: f64,
    period_s: f64,
    previous: Option<f64>,
    velocity: f64,
}

impl VelocityEstimator {
    /// An estimator for samples every `period_s > 0` seconds with filter time constant
    /// `time_constant_s >= 0`.
    pub fn new(period_s: f64, time_constant_s: f64) -> Self {
        let a = if time_constant_s > 0.0 {
            (-period_s / time_constant_s).exp()
        } else {
            0.0
        };
        VelocityEstimator {
            a,
            period_s,
            previous: None,
            velocity: 0.0,
        }
    }

    /// Feed the next position sample; returns the velocity estimate.
    #[inline]
    pub fn update(&mut self, position: f64) -> f64 {
        if let Some(p) = self.previous {
            let raw = (position - p) / self.period_s;
            self.velocity = self.a * self.velocity + (1.0 - self.a) * raw;
        }
        self.previous = Some(position);
        self.velocity
    }

    /// Forget the history (the next sample primes the filter again).
    pub fn reset(&mut self) {
        self.previous = None;
        self.velocity = 0.0;
    }
}

/// Velocity estimators for the trolley and the rope angle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StateEstimator {
    trolley: VelocityEstimator,
    rope: VelocityEstimator,
}

impl StateEstimator {
    /// Estimators for samples every `period_s`, with filter time constants for the
    /// trolley velocity and the rope angular rate.
    pub fn new(period_s: f64, trolley_tau_s: f64, rope_tau_s: f64) -> Self {
        StateEstimator {
            trolley: VelocityEstimator::new(period_s, trolley_tau_s),
            rope: VelocityEstimator::new(period_s, rope_tau_s),
        }
    }

    /// Feed the measured trolley position and rope angle; returns the state estimate.
    #[inline]
    pub fn update(&mut self, x_m: f64, theta_rad: f64) -> State {
        State {
            x_m,
            v_m_per_s: self.trolley.update(x_m),
            theta_rad,
            omega_rad_per_s: self.rope.update(theta_rad),
        }
    }

    /// Forget the history.
    pub fn reset(&mut self) {
        self.trolley.reset();
        self.rope.reset();
    }
}
