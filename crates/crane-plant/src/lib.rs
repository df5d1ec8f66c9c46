//! The gantry-crane plant: a trolley of mass `M` on a rail, a payload of mass `m_p` on a
//! rope of length `l`, driven by a horizontal force `u` on the trolley.
//!
//! This crate is pure: no I/O, no clocks, no allocation on the step path. It is shared
//! by the offline simulator, the simulated I/O process, the fake GTS-400 board and the
//! controllers' tests, so all of them see the same physics.
//!
//! - [`CraneParams`] and [`Friction`] hold the physical parameters (SI units, named in
//!   the field names).
//! - [`dynamics`] solves the paper's eq. (1)-(2) for the accelerations and gives the
//!   total mechanical energy.
//! - [`Disturbance`] models external inputs: a force pulse on the trolley, a kick of the
//!   payload (a sudden swing rate, the paper's Experiment 2) and a sinusoidal force.
//! - [`Plant`] integrates the dynamics over one control period with RK4 and a force held
//!   constant over the period (zero-order hold).
//! - [`transform`] is the paper's change of variables, eq. (8), (11), (13), and the
//!   right-hand side of eq. (14), so the controller and the supervisor share one
//!   definition.
//!
//! ```
//! use crane_plant::{CraneParams, Disturbance, Friction, Plant, State};
//!
//! let plant = Plant::new(CraneParams::PAPER, Friction::NONE, Disturbance::None, 0.001, 10);
//! let mut state = State { theta_rad: 0.05, ..State::REST };
//! for k in 0..1000 {
//!     state = plant.advance(state, k as f64 * 0.001, 0.0);
//! }
//! // Without input or friction the swing keeps its energy.
//! let e0 = plant.energy_j(&State { theta_rad: 0.05, ..State::REST });
//! assert!((plant.energy_j(&state) - e0).abs() < 1e-9 * e0.abs().max(1.0));
//! ```
//!
//! Sign conventions: `x` grows along the rail, `theta` is the rope angle from the
//! downward vertical, positive when the payload is ahead of the trolley in `+x`
//! (payload position `(x + l sin theta, -l cos theta)`). See `docs/plant-model.md`.

mod disturbance;
pub mod dynamics;
mod params;
mod plant;
pub mod transform;

pub use disturbance::Disturbance;
pub use params::{CraneParams, Friction};
pub use plant::Plant;

/// The plant state `(x, x-dot, theta, theta-dot)` in SI units.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct State {
    /// Trolley position along the rail.
    pub x_m: f64,
    /// Trolley velocity.
    pub v_m_per_s: f64,
    /// Rope angle from the downward vertical.
    pub theta_rad: f64,
    /// Rope angular rate.
    pub omega_rad_per_s: f64,
}

impl State {
    /// Trolley at the rail origin, at rest, payload hanging straight down.
    pub const REST: State = State {
        x_m: 0.0,
        v_m_per_s: 0.0,
        theta_rad: 0.0,
        omega_rad_per_s: 0.0,
    };

    /// `true` when every component is finite.
    pub fn is_finite(&self) -> bool {
        self.x_m.is_finite()
            && self.v_m_per_s.is_finite()
            && self.theta_rad.is_finite()
            && self.omega_rad_per_s.is_finite()
    }

    /// The state as `[x, x-dot, theta, theta-dot]`.
    pub fn to_array(&self) -> [f64; 4] {
        [
            self.x_m,
            self.v_m_per_s,
            self.theta_rad,
            self.omega_rad_per_s,
        ]
    }

    /// The inverse of [`State::to_array`].
    pub fn from_array(a: [f64; 4]) -> Self {
        State {
            x_m: a[0],
            v_m_per_s: a[1],
            theta_rad: a[2],
            omega_rad_per_s: a[3],
        }
    }
}
