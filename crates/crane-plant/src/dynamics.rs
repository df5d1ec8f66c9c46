//! The equations of motion, eq. (1)-(2), solved for the accelerations, and the energy.
//!
//! With `D = M + m_p sin² theta` and `F = u + F_r + d` the total horizontal force on the
//! trolley, eliminating `theta-ddot` from (1) with (2) gives
//!
//! ```text
//! x-ddot     = [F + m_p sin theta (g cos theta + l theta-dot²)] / D
//! theta-ddot = -[F cos theta + m_p l theta-dot² sin theta cos theta + (M + m_p) g sin theta] / (D l)
//! ```
//!
//! The second line is the paper's eq. (6). The paper's eq. (4) is the first line solved
//! the other way round (it gives `x-ddot`, not `theta-ddot`): `docs/plant-model.md`.
//!
//! The paper's model has no damping of the swing. [`accelerations_damped`] adds a
//! viscous torque `-c theta-dot` at the rope's pivot (off, `c = 0`, unless configured):
//! with it (2) reads `m_p l² theta-ddot + m_p l x-ddot cos theta + m_p g l sin theta =
//! -c theta-dot`, and eliminating as above
//!
//! ```text
//! x-ddot     = [F + m_p sin theta (g cos theta + l theta-dot²) + (c / l) theta-dot cos theta] / D
//! theta-ddot = -(x-ddot cos theta + g sin theta) / l - c theta-dot / (m_p l²)
//! ```
//!
//! so that the energy falls by `c theta-dot²`: `dE/dt = F x-dot - c theta-dot²`.

use crate::{CraneParams, State};

/// Accelerations of the two degrees of freedom.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Accelerations {
    /// Trolley acceleration `x-ddot`.
    pub x_m_per_s2: f64,
    /// Rope angular acceleration `theta-ddot`.
    pub theta_rad_per_s2: f64,
}

/// Accelerations for the total horizontal force `force_n` (`u + F_r + d`) on the trolley.
#[inline]
pub fn accelerations(p: &CraneParams, s: &State, force_n: f64) -> Accelerations {
    accelerations_damped(p, s, force_n, 0.0)
}

/// [`accelerations`] with a viscous pivot damping `c = pivot_damping_n_m_s` (N m s/rad).
#[inline]
pub fn accelerations_damped(
    p: &CraneParams,
    s: &State,
    force_n: f64,
    pivot_damping_n_m_s: f64,
) -> Accelerations {
    let (sin, cos) = s.theta_rad.sin_cos();
    let m = p.payload_mass_kg;
    let l = p.rope_length_m;
    let g = p.gravity_m_per_s2;
    let c = pivot_damping_n_m_s;
    let w = s.omega_rad_per_s;
    let d = p.trolley_mass_kg + m * sin * sin;
    let x_dd = (force_n + m * sin * (g * cos + l * w * w) + c / l * w * cos) / d;
    // From eq. (2): l theta-ddot = -(x-ddot cos theta + g sin theta) - c theta-dot / (m l).
    let th_dd = -(x_dd * cos + g * sin) / l - c * w / (m * l * l);
    Accelerations {
        x_m_per_s2: x_dd,
        theta_rad_per_s2: th_dd,
    }
}

/// Total mechanical energy (kinetic + potential, zero with the payload hanging at rest):
///
/// `E = ½ (M + m_p) x-dot² + m_p l x-dot theta-dot cos theta + ½ m_p l² theta-dot²
///      + m_p g l (1 - cos theta)`.
///
/// Its rate of change is the power of the external forces, `dE/dt = (u + F_r + d) x-dot`.
pub fn energy_j(p: &CraneParams, s: &State) -> f64 {
    let m = p.payload_mass_kg;
    let l = p.rope_length_m;
    let (v, w) = (s.v_m_per_s, s.omega_rad_per_s);
    let cos = s.theta_rad.cos();
    0.5 * (p.trolley_mass_kg + m) * v * v
        + m * l * v * w * cos
        + 0.5 * m * l * l * w * w
        + m * p.gravity_m_per_s2 * l * (1.0 - cos)
}
