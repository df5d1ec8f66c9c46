//! One control period of the plant: RK4 with sub-steps, force held constant.

use crate::dynamics::{self, accelerations_damped};
use crate::{CraneParams, Disturbance, Friction, State};

/// The simulated crane: parameters, friction, disturbance and the integrator settings.
///
/// [`Plant::advance`] moves the state over one control period `period_s` with the
/// control force held constant (zero-order hold, as the D/A output of the board does),
/// using `substeps` classical Runge-Kutta (RK4) steps. The disturbance force is
/// evaluated at each RK4 stage time; a payload kick is applied at the start of the
/// period that contains it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plant {
    /// Rigid-body parameters.
    pub params: CraneParams,
    /// Rail friction.
    pub friction: Friction,
    /// External disturbance.
    pub disturbance: Disturbance,
    /// Viscous damping of the swing at the rope's pivot, N m s/rad (0: none, the
    /// paper's model; `crate::dynamics::accelerations_damped`).
    pub pivot_damping_n_m_s: f64,
    period_s: f64,
    substeps: u32,
}

impl Plant {
    /// A plant with control period `period_s > 0` and `substeps >= 1` RK4 steps per
    /// period (a value of 0 is treated as 1).
    pub fn new(
        params: CraneParams,
        friction: Friction,
        disturbance: Disturbance,
        period_s: f64,
        substeps: u32,
    ) -> Self {
        Plant {
            params,
            friction,
            disturbance,
            pivot_damping_n_m_s: 0.0,
            period_s,
            substeps: substeps.max(1),
        }
    }

    /// The same plant with viscous pivot damping `c` (N m s/rad) on the swing.
    pub fn with_pivot_damping(mut self, pivot_damping_n_m_s: f64) -> Self {
        self.pivot_damping_n_m_s = pivot_damping_n_m_s;
        self
    }

    /// The control period.
    pub fn period_s(&self) -> f64 {
        self.period_s
    }

    /// RK4 steps per control period.
    pub fn substeps(&self) -> u32 {
        self.substeps
    }

    /// Time derivative of the state at time `t_s` under control force `u_n`.
    #[inline]
    pub fn derivative(&self, s: &State, t_s: f64, u_n: f64) -> [f64; 4] {
        let force = u_n + self.friction.force_n(s.v_m_per_s) + self.disturbance.force_n(t_s);
        let a = accelerations_damped(&self.params, s, force, self.pivot_damping_n_m_s);
        [
            s.v_m_per_s,
            a.x_m_per_s2,
            s.omega_rad_per_s,
            a.theta_rad_per_s2,
        ]
    }

    /// The state one period after `state`, which is the state at time `t_s`, with the
    /// control force `u_n` held over the period.
    pub fn advance(&self, state: State, t_s: f64, u_n: f64) -> State {
        let mut s = state;
        if self.disturbance.kicks_in(t_s, self.period_s) {
            s = self.disturbance.apply_kick(&self.params, s);
        }
        let h = self.period_s / f64::from(self.substeps);
        for i in 0..self.substeps {
            s = self.rk4_step(s, t_s + f64::from(i) * h, h, u_n);
        }
        s
    }

    /// The state `dt_s` seconds after `state` (the state at time `t_s`), with `u_n` held:
    /// for a plant sampled at irregular instants (a board in real time). RK4 steps of at
    /// most `period / substeps`; no kick is applied (kicks belong to [`Plant::advance`]).
    /// `dt_s <= 0` (or NaN) returns `state`.
    pub fn advance_by(&self, state: State, t_s: f64, dt_s: f64, u_n: f64) -> State {
        if dt_s.is_nan() || dt_s <= 0.0 {
            return state;
        }
        let h_max = self.period_s / f64::from(self.substeps);
        let steps = (dt_s / h_max).ceil().max(1.0);
        let h = dt_s / steps;
        let mut s = state;
        for i in 0..steps as u32 {
            s = self.rk4_step(s, t_s + f64::from(i) * h, h, u_n);
        }
        s
    }

    fn rk4_step(&self, s: State, t: f64, h: f64, u: f64) -> State {
        let y = s.to_array();
        let at = |k: &[f64; 4], c: f64| {
            State::from_array([
                y[0] + c * k[0],
                y[1] + c * k[1],
                y[2] + c * k[2],
                y[3] + c * k[3],
            ])
        };
        let k1 = self.derivative(&s, t, u);
        let k2 = self.derivative(&at(&k1, 0.5 * h), t + 0.5 * h, u);
        let k3 = self.derivative(&at(&k2, 0.5 * h), t + 0.5 * h, u);
        let k4 = self.derivative(&at(&k3, h), t + h, u);
        let mut out = [0.0; 4];
        for i in 0..4 {
            out[i] = y[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        State::from_array(out)
    }

    /// Total mechanical energy of `state` (see [`dynamics::energy_j`]).
    pub fn energy_j(&self, state: &State) -> f64 {
        dynamics::energy_j(&self.params, state)
    }
}
