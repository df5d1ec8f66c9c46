//! The state and disturbance observer of `planned-tracking`: what the controller is not
//! told, estimated from the quantised encoder positions.
//!
//! Two discrete observers run once per tick on the positions the encoders give (the
//! velocities the I/O process estimates are not used: the observers' models make better
//! ones):
//!
//! - **The trolley**, an extended-state observer on `(x, x-dot, f)`, whose model is the
//!   trolley's equation of motion with the nominal masses and the friction model of
//!   eq. (3) at the estimated velocity,
//!
//!   ```text
//!   x-ddot = (u + m_p-hat sin theta (g cos theta + l theta-dot²) + F_r-hat(x-dot)) / D-hat(theta) + f,
//!   D-hat = M-hat + m_p-hat sin² theta,   F_r-hat = -f1-hat tanh(x-dot / v) + f2 |x-dot| x-dot,
//!   ```
//!
//!   and `f` (m/s²) the acceleration the model does not explain, held constant over a
//!   tick. Its three poles sit at `trolley_rad_per_s`. The friction is part of the model
//!   because below the smoothing velocity `v` of eq. (3) (1 cm/s, one encoder count per
//!   tick) it acts like a viscous damping of `f1 / v` (440 N s/m at f1 = 4.4 N), faster
//!   than any observer at 1 kHz could follow as an unknown `f`; with it in the model,
//!   `f` is only what the model gets wrong.
//! - **The swing**, a second-order observer on `(theta, theta-dot)` whose model is the
//!   pendulum driven by the trolley's acceleration, `l theta-ddot = -x-ddot cos theta -
//!   g sin theta`, exact and free of the masses (the paper's Assumption 1: `l` and `g`
//!   are known). Its two poles sit at `swing_rad_per_s`, low, so that between encoder
//!   counts (one count is 0.045 deg) it follows the model and does not pass the
//!   quantisation on to the feedback — a residual swing of a fraction of a count is what
//!   decides whether the payload is at rest; when the reading departs from the
//!   prediction by more than `swing_fast_above_rad` (a kick, not quantisation) it
//!   corrects with poles at `swing_fast_rad_per_s` instead.
//!
//! What `f` says about the model is fed back into it slowly, by gradient adaptation:
//! `f` correlated with the acceleration corrects the trolley mass `M-hat`, `f`
//! correlated with `tanh(x-dot / v)` corrects the Coulomb level `f1-hat`. Both start at
//! the configured priors (`[control.model]`, `[control.identified_friction]`) and are
//! kept inside bounds by projection.
//!
//! Both observers are current estimators (the sample of tick `k` corrects the prediction
//! for tick `k`); the gains are placed at construction for the discrete model, so the
//! error dynamics have exactly the configured poles mapped by `z = e^{-omega T}`.

use crane_plant::{CraneParams, Friction};
use nalgebra::{Matrix2, Matrix3, RowVector2, RowVector3, Vector2, Vector3};

/// The observer's tuning.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObserverGains {
    /// The three poles of the trolley observer, rad/s.
    pub trolley_rad_per_s: f64,
    /// The two poles of the swing observer, rad/s.
    pub swing_rad_per_s: f64,
    /// Its poles when the reading departs from the prediction by more than
    /// `swing_fast_above_rad`, rad/s.
    pub swing_fast_rad_per_s: f64,
    /// That departure, rad.
    pub swing_fast_above_rad: f64,
    /// Adaptation gain of the trolley mass, 1/s per (m/s²)² of excitation.
    pub mass_adaptation: f64,
    /// Adaptation gain of the Coulomb friction level, 1/s.
    pub friction_adaptation: f64,
}

impl ObserverGains {
    /// The defaults of `config/sim.toml`.
    pub const DEFAULT: ObserverGains = ObserverGains {
        trolley_rad_per_s: 300.0,
        swing_rad_per_s: 12.0,
        swing_fast_rad_per_s: 60.0,
        swing_fast_above_rad: 0.1 * core::f64::consts::PI / 180.0,
        mass_adaptation: 2.0,
        friction_adaptation: 4.0,
    };
}

/// The acceleration at which the mass adaptation's drive stops growing: the regressor
/// is `a / (1 + (a / A_REF)²)`, so a large acceleration cannot make the update unstable.
const A_REF_M_PER_S2: f64 = 5.0;

/// The estimates at one tick.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Estimate {
    /// Trolley position, m.
    pub x_m: f64,
    /// Trolley velocity, m/s.
    pub v_m_per_s: f64,
    /// Swing angle, rad.
    pub theta_rad: f64,
    /// Swing rate, rad/s.
    pub omega_rad_per_s: f64,
    /// The unexplained trolley acceleration `f`, m/s².
    pub residual_m_per_s2: f64,
    /// Adapted trolley mass `M-hat`, kg.
    pub trolley_mass_kg: f64,
    /// Payload mass used by the model (the prior), kg.
    pub payload_mass_kg: f64,
    /// Adapted Coulomb friction level `f1-hat`, N.
    pub coulomb_n: f64,
}

/// The observer (see the module docs). Allocation-free per tick.
#[derive(Debug, Clone, PartialEq)]
pub struct CraneObserver {
    period_s: f64,
    rope_length_m: f64,
    gravity_m_per_s2: f64,
    gains: ObserverGains,
    trolley_gain: Vector3<f64>,
    swing_gain: Vector2<f64>,
    swing_fast_gain: Vector2<f64>,
    prior: CraneParams,
    prior_friction: Friction,
    /// `[x, x-dot, f]`.
    trolley: Vector3<f64>,
    /// `[theta, theta-dot]`.
    swing: Vector2<f64>,
    trolley_mass_kg: f64,
    coulomb_n: f64,
    /// The force applied over the last tick, the model's input for this one.
    last_force_n: f64,
    started: bool,
}

/// The gain `L` of a current estimator `x+ = x- + L (y - C x-)` whose error
/// `(I - L C) Phi` has every eigenvalue at `z` (Ackermann's formula on the dual pair).
fn current_estimator_gain3(phi: Matrix3<f64>, c: RowVector3<f64>, z: f64) -> Vector3<f64> {
    let a = phi.transpose();
    let b = (c * phi).transpose();
    let ctrb = Matrix3::from_columns(&[b, a * b, a * a * b]);
    let shifted = a - Matrix3::identity() * z;
    let k = RowVector3::new(0.0, 0.0, 1.0)
        * ctrb.try_inverse().unwrap_or_else(Matrix3::zeros)
        * shifted
        * shifted
        * shifted;
    k.transpose()
}

fn current_estimator_gain2(phi: Matrix2<f64>, c: RowVector2<f64>, z: f64) -> Vector2<f64> {
    let a = phi.transpose();
    let b = (c * phi).transpose();
    let ctrb = Matrix2::from_columns(&[b, a * b]);
    let shifted = a - Matrix2::identity() * z;
    let k = RowVector2::new(0.0, 1.0)
        * ctrb.try_inverse().unwrap_or_else(Matrix2::zeros)
        * shifted
        * shifted;
    k.transpose()
}

impl CraneObserver {
    /// An observer for ticks of `period_s`, with the nominal model `prior` (its rope
    /// length and gravity are taken as exact, its masses as starting estimates) and the
    /// prior friction. The caller guarantees positive, finite values.
    pub fn new(
        prior: CraneParams,
        prior_friction: Friction,
        gains: ObserverGains,
        period_s: f64,
    ) -> Self {
        let t = period_s;
        #[rustfmt::skip]
        let phi3 = Matrix3::new(
            1.0, t,   0.5 * t * t,
            0.0, 1.0, t,
            0.0, 0.0, 1.0,
        );
        let trolley_gain = current_estimator_gain3(
            phi3,
            RowVector3::new(1.0, 0.0, 0.0),
            (-gains.trolley_rad_per_s * t).exp(),
        );
        let w2 = prior.gravity_m_per_s2 / prior.rope_length_m;
        let phi2 = Matrix2::new(1.0, t, -w2 * t, 1.0);
        let c2 = RowVector2::new(1.0, 0.0);
        let swing_gain = current_estimator_gain2(phi2, c2, (-gains.swing_rad_per_s * t).exp());
        let swing_fast_gain =
            current_estimator_gain2(phi2, c2, (-gains.swing_fast_rad_per_s * t).exp());
        CraneObserver {
            period_s,
            rope_length_m: prior.rope_length_m,
            gravity_m_per_s2: prior.gravity_m_per_s2,
            gains,
            trolley_gain,
            swing_gain,
            swing_fast_gain,
            prior,
            prior_friction,
            trolley: Vector3::zeros(),
            swing: Vector2::zeros(),
            trolley_mass_kg: prior.trolley_mass_kg,
            coulomb_n: prior_friction.coulomb_n,
            last_force_n: 0.0,
            started: false,
        }
    }

    /// Back to the state at construction (estimates at their priors).
    pub fn reset(&mut self) {
        *self = CraneObserver::new(self.prior, self.prior_friction, self.gains, self.period_s);
    }

    /// The force that was applied over the tick before the next sample (default: the
    /// one [`CraneObserver::force_for`] asked for, limited by the caller).
    pub fn set_applied_force(&mut self, force_n: f64) {
        if force_n.is_finite() {
            self.last_force_n = force_n;
        }
    }

    fn d_hat(&self, theta: f64) -> f64 {
        let s = theta.sin();
        self.trolley_mass_kg + self.prior.payload_mass_kg * s * s
    }

    /// The rope's pull on the trolley per kilogram of payload, `sin theta (g cos theta +
    /// l theta-dot²)`.
    fn rope_pull(&self, theta: f64, omega: f64) -> f64 {
        let (s, c) = theta.sin_cos();
        s * (self.gravity_m_per_s2 * c + self.rope_length_m * omega * omega)
    }

    fn friction_hat(&self, v: f64) -> f64 {
        Friction {
            coulomb_n: self.coulomb_n,
            ..self.prior_friction
        }
        .force_n(v)
    }

    /// The trolley acceleration the model expects for `force_n` at the current
    /// estimates.
    fn model_accel(&self, force_n: f64) -> f64 {
        let [_, v, f] = [self.trolley[0], self.trolley[1], self.trolley[2]];
        let (theta, omega) = (self.swing[0], self.swing[1]);
        (force_n + self.prior.payload_mass_kg * self.rope_pull(theta, omega) + self.friction_hat(v))
            / self.d_hat(theta)
            + f
    }

    /// Take the encoder readings of this tick; returns the estimates.
    #[inline]
    pub fn update(&mut self, x_m: f64, theta_rad: f64) -> Estimate {
        if !self.started {
            self.trolley = Vector3::new(x_m, 0.0, 0.0);
            self.swing = Vector2::new(theta_rad, 0.0);
            self.started = true;
            return self.estimate();
        }
        let t = self.period_s;
        let accel = self.model_accel(self.last_force_n);
        // Adapt the model from the residual before it is corrected again.
        let d = self.d_hat(self.swing[0]);
        let f = self.trolley[2];
        let v = self.trolley[1];
        let friction_regressor = (v / self.prior_friction.coulomb_velocity_m_per_s).tanh();
        self.coulomb_n = (self.coulomb_n
            - self.gains.friction_adaptation * t * d * f * friction_regressor)
            .clamp(0.0, 10.0 * self.prior_friction.coulomb_n + 20.0);
        let a_n = accel / (1.0 + (accel / A_REF_M_PER_S2).powi(2));
        self.trolley_mass_kg =
            (self.trolley_mass_kg - self.gains.mass_adaptation * t * d * f * a_n).clamp(
                0.25 * self.prior.trolley_mass_kg,
                4.0 * self.prior.trolley_mass_kg,
            );
        // Predict over the tick with the force held, then correct with the readings.
        let (trolley, swing) = self.predicted(accel);
        self.trolley = trolley + self.trolley_gain * (x_m - trolley[0]);
        let innovation = theta_rad - swing[0];
        let gain = if innovation.abs() > self.gains.swing_fast_above_rad {
            self.swing_fast_gain
        } else {
            self.swing_gain
        };
        self.swing = swing + gain * innovation;
        self.estimate()
    }

    /// The state one tick on, with the trolley acceleration `accel` held.
    fn predicted(&self, accel: f64) -> (Vector3<f64>, Vector2<f64>) {
        let t = self.period_s;
        let (l, g) = (self.rope_length_m, self.gravity_m_per_s2);
        let x = self.trolley;
        let trolley = Vector3::new(
            x[0] + x[1] * t + 0.5 * accel * t * t,
            x[1] + accel * t,
            x[2],
        );
        let (theta, omega) = (self.swing[0], self.swing[1]);
        let alpha = -(accel * theta.cos() + g * theta.sin()) / l;
        let swing = Vector2::new(theta + omega * t + 0.5 * alpha * t * t, omega + alpha * t);
        (trolley, swing)
    }

    /// A tick passed without a reading (the sample never reached the controller): move
    /// the estimates on by the model alone, with the last applied force.
    pub fn coast(&mut self) {
        if self.started {
            let accel = self.model_accel(self.last_force_n);
            (self.trolley, self.swing) = self.predicted(accel);
        }
    }

    /// The current estimates.
    pub fn estimate(&self) -> Estimate {
        Estimate {
            x_m: self.trolley[0],
            v_m_per_s: self.trolley[1],
            theta_rad: self.swing[0],
            omega_rad_per_s: self.swing[1],
            residual_m_per_s2: self.trolley[2],
            trolley_mass_kg: self.trolley_mass_kg,
            payload_mass_kg: self.prior.payload_mass_kg,
            coulomb_n: self.coulomb_n,
        }
    }

    /// The force that gives the trolley the acceleration `accel_m_per_s2` according to
    /// the model and the current estimates (the inverse of the trolley's equation).
    #[inline]
    pub fn force_for(&self, accel_m_per_s2: f64) -> f64 {
        let (v, f) = (self.trolley[1], self.trolley[2]);
        let (theta, omega) = (self.swing[0], self.swing[1]);
        self.d_hat(theta) * (accel_m_per_s2 - f)
            - self.prior.payload_mass_kg * self.rope_pull(theta, omega)
            - self.friction_hat(v)
    }

    /// The force the nominal model needs for the trolley acceleration `accel`, at the
    /// swing angle `theta`, rate `omega` and trolley velocity `v` of a reference (the
    /// feed-forward part of the force, for the diagnostics).
    pub fn model_force(&self, accel: f64, v: f64, theta: f64, omega: f64) -> f64 {
        self.d_hat(theta) * accel
            - self.prior.payload_mass_kg * self.rope_pull(theta, omega)
            - self.friction_hat(v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crane_plant::{Disturbance, Plant, State};

    /// The error dynamics of the trolley observer have the configured poles: a step of
    /// the unexplained force decays to nothing, at the rate the poles give.
    #[test]
    fn the_trolley_observer_finds_an_unmodelled_force() {
        let params = CraneParams::PAPER;
        let mut obs = CraneObserver::new(
            params,
            Friction::NONE,
            ObserverGains {
                mass_adaptation: 0.0,
                friction_adaptation: 0.0,
                ..ObserverGains::DEFAULT
            },
            0.001,
        );
        // The plant is pushed by 2 N that the model does not know of.
        let plant = Plant::new(params, Friction::NONE, Disturbance::None, 0.001, 4);
        let mut s = State::REST;
        let mut e = obs.update(0.0, 0.0);
        // (0.6 s: the swing observer's slow poles take a while to forget that the first
        // ticks' acceleration was wrong, before the unmodelled force was found.)
        for k in 0..600 {
            let u = 1.0;
            obs.set_applied_force(u);
            s = plant.advance(s, k as f64 * 0.001, u + 2.0);
            e = obs.update(s.x_m, s.theta_rad);
        }
        let d = params.d(s.theta_rad);
        assert!(
            (e.residual_m_per_s2 * d - 2.0).abs() < 0.01,
            "residual force {}",
            e.residual_m_per_s2 * d
        );
        assert!((e.v_m_per_s - s.v_m_per_s).abs() < 1e-4, "{e:?} vs {s:?}");
        assert!(
            (e.omega_rad_per_s - s.omega_rad_per_s).abs() < 1e-3,
            "{e:?} vs {s:?}"
        );
    }

    /// With the trolley mass and the Coulomb level wrong by 30 % and a factor 4.4, the
    /// adaptation moves both toward the truth while the trolley moves back and forth.
    #[test]
    fn mass_and_friction_estimates_move_toward_the_truth() {
        let truth = CraneParams {
            trolley_mass_kg: 2.08,
            ..CraneParams::PAPER
        };
        let friction = Friction {
            coulomb_n: 4.4,
            coulomb_velocity_m_per_s: 0.01,
            quadratic_n_s2_per_m2: -0.5,
        };
        let prior_friction = Friction {
            coulomb_n: 1.0,
            ..friction
        };
        let mut obs = CraneObserver::new(
            CraneParams::PAPER,
            prior_friction,
            ObserverGains::DEFAULT,
            0.001,
        );
        let plant = Plant::new(truth, friction, Disturbance::None, 0.001, 4);
        let mut s = State::REST;
        obs.update(0.0, 0.0);
        for k in 0..6000 {
            let t = k as f64 * 0.001;
            // A force that moves the trolley to and fro at a few m/s².
            let u = 12.0 * (2.0 * std::f64::consts::PI * 0.5 * t).sin();
            obs.set_applied_force(u);
            s = plant.advance(s, t, u);
            obs.update(s.x_m, s.theta_rad);
        }
        let e = obs.estimate();
        assert!(
            (e.trolley_mass_kg - 2.08).abs() < 0.15,
            "M-hat {}",
            e.trolley_mass_kg
        );
        assert!((e.coulomb_n - 4.4).abs() < 0.6, "f1-hat {}", e.coulomb_n);
    }
}
