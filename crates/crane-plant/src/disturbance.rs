//! External disturbances: the `d(t)` of eq. (1), and a kick of the payload.

use crate::{CraneParams, State};

/// An external disturbance acting on the crane.
///
/// Times are plant time in seconds from the start of the run. The caller guarantees
/// finite values, non-negative durations and frequencies (`crane-config` checks them).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Disturbance {
    /// No disturbance.
    #[default]
    None,
    /// A constant horizontal force on the trolley during `[start_s, start_s + duration_s)`:
    /// a push, or with a short duration an impulse of `force_n * duration_s` N·s.
    TrolleyPulse {
        /// When the pulse begins.
        start_s: f64,
        /// How long it lasts.
        duration_s: f64,
        /// The force during the pulse (along `+x` when positive).
        force_n: f64,
    },
    /// A horizontal blow on the payload at `time_s` that changes the swing rate by
    /// `delta_omega_rad_per_s` at once (the paper's Experiment 2). It is applied as the
    /// horizontal impulse on the payload that produces exactly this change of
    /// `theta-dot`; at `theta = 0` such an impulse leaves `x-dot` unchanged, elsewhere it
    /// also moves the trolley a little (see [`Disturbance::apply_kick`]).
    PayloadKick {
        /// When the kick happens.
        time_s: f64,
        /// The jump of the rope angular rate.
        delta_omega_rad_per_s: f64,
    },
    /// A sinusoidal horizontal force on the trolley from `start_s` on:
    /// `amplitude_n sin(2 pi frequency_hz (t - start_s) + phase_rad)`.
    Sinusoid {
        /// When the force begins.
        start_s: f64,
        /// Peak force.
        amplitude_n: f64,
        /// Frequency.
        frequency_hz: f64,
        /// Phase at `start_s`.
        phase_rad: f64,
    },
}

impl Disturbance {
    /// The disturbance force `d(t)` on the trolley at plant time `t_s`.
    #[inline]
    pub fn force_n(&self, t_s: f64) -> f64 {
        match *self {
            Disturbance::TrolleyPulse {
                start_s,
                duration_s,
                force_n,
            } if t_s >= start_s && t_s < start_s + duration_s => force_n,
            Disturbance::Sinusoid {
                start_s,
                amplitude_n,
                frequency_hz,
                phase_rad,
            } if t_s >= start_s => {
                amplitude_n
                    * (2.0 * core::f64::consts::PI * frequency_hz * (t_s - start_s) + phase_rad)
                        .sin()
            }
            _ => 0.0,
        }
    }

    /// `true` when a payload kick falls in the control period that starts at `t0_s` and
    /// lasts `period_s`, `[t0_s, t0_s + period_s)`.
    ///
    /// Period boundaries are compared in whole periods, with a margin of a millionth of
    /// one: the callers compute `t0_s` as `tick * period_s`, and in floating point
    /// `2299 * 0.001 + 0.001` and `2300 * 0.001` differ by one rounding, so a kick at
    /// exactly 2.3 s would otherwise fall in neither period.
    #[inline]
    pub fn kicks_in(&self, t0_s: f64, period_s: f64) -> bool {
        match *self {
            Disturbance::PayloadKick { time_s, .. } if period_s > 0.0 => {
                let start = t0_s / period_s;
                let kick = time_s / period_s;
                kick >= start - 1e-6 && kick < start + 1.0 - 1e-6
            }
            _ => false,
        }
    }

    /// Apply a [`Disturbance::PayloadKick`] to `state` (identity for other kinds).
    ///
    /// A horizontal impulse `J` on the payload maps through the inverse mass matrix of
    /// eq. (1)-(2) to `delta theta-dot = J M cos theta / (m_p l D)` and
    /// `delta x-dot = J sin² theta / D`; `J` is chosen so that `delta theta-dot` is the
    /// configured value.
    pub fn apply_kick(&self, p: &CraneParams, state: State) -> State {
        let Disturbance::PayloadKick {
            delta_omega_rad_per_s,
            ..
        } = *self
        else {
            return state;
        };
        let (sin, cos) = state.theta_rad.sin_cos();
        let d = p.d(state.theta_rad);
        let impulse_n_s = delta_omega_rad_per_s * p.payload_mass_kg * p.rope_length_m * d
            / (p.trolley_mass_kg * cos);
        State {
            v_m_per_s: state.v_m_per_s + impulse_n_s * sin * sin / d,
            omega_rad_per_s: state.omega_rad_per_s + delta_omega_rad_per_s,
            ..state
        }
    }
}
