//! The crane's rigid-body parameters and its rail friction, which `[plant]` gives for
//! the truth and `[control.model]`, `[control.identified_friction]` for what the
//! controllers believe: one check for both.

use super::checker::{At, Checker, at};
use super::range::{Range, closed, open_closed};
use crate::raw::RawFriction;
use crane_plant::Friction;

/// A mass, kg.
pub(super) const MASS: Range = open_closed(0.0, 1.0e4);
/// The rope length, m.
pub(super) const LENGTH: Range = open_closed(0.0, 100.0);
/// Gravity, m/s^2.
pub(super) const GRAVITY: Range = open_closed(0.0, 100.0);
const COULOMB: Range = closed(0.0, 1.0e4);
const COULOMB_VELOCITY: Range = open_closed(0.0, 10.0);
const QUADRATIC: Range = closed(-1.0e4, 0.0);

/// The `CraneParams` of `$t`, an [`At`] of any raw table with the four keys
/// `trolley_mass_kg`, `payload_mass_kg`, `rope_length_m`, `gravity_m_per_s2`:
/// `[plant]` has them among its own keys, `[control.model]` alone. A macro, not a
/// function of `RawCrane`, so that each table's paths come from its own fields.
macro_rules! params {
    ($c:expr, $t:ident) => {
        crane_plant::CraneParams {
            trolley_mass_kg: $c.f(
                &$crate::checked::checker::at!($t.trolley_mass_kg),
                $crate::checked::crane::MASS,
            ),
            payload_mass_kg: $c.f(
                &$crate::checked::checker::at!($t.payload_mass_kg),
                $crate::checked::crane::MASS,
            ),
            rope_length_m: $c.f(
                &$crate::checked::checker::at!($t.rope_length_m),
                $crate::checked::crane::LENGTH,
            ),
            gravity_m_per_s2: $c.f(
                &$crate::checked::checker::at!($t.gravity_m_per_s2),
                $crate::checked::crane::GRAVITY,
            ),
        }
    };
}
pub(super) use params;

/// Eq. (3) friction from the table `t`.
pub(super) fn friction(c: &mut Checker, t: At<RawFriction>) -> Friction {
    Friction {
        coulomb_n: c.f(&at!(t.coulomb_n), COULOMB),
        coulomb_velocity_m_per_s: c.f(&at!(t.coulomb_velocity_m_per_s), COULOMB_VELOCITY),
        quadratic_n_s2_per_m2: c.f(&at!(t.quadratic_n_s2_per_m2), QUADRATIC),
    }
}
