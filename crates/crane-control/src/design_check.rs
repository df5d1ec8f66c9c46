//! Checks of design inputs shared by the laws: a value that fails is returned as
//! [`Invalid`] and turned into the law's own error type.

use crate::FrictionFeedForward;
use crane_plant::CraneParams;

/// A rejected parameter, shared by the design errors of the baselines.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Invalid {
    pub(crate) name: &'static str,
    pub(crate) value: f64,
    pub(crate) requirement: &'static str,
}

pub(crate) fn check(
    name: &'static str,
    value: f64,
    ok: bool,
    requirement: &'static str,
) -> Result<(), Invalid> {
    if ok {
        Ok(())
    } else {
        Err(Invalid {
            name,
            value,
            requirement,
        })
    }
}

pub(crate) fn check_period(period_s: f64) -> Result<(), Invalid> {
    check(
        "period_s",
        period_s,
        period_s.is_finite() && period_s > 0.0,
        "finite and > 0",
    )
}

/// The nominal model: positive finite masses, length and gravity (a zero payload mass
/// is allowed: the trolley alone).
pub(crate) fn check_model(model: &CraneParams) -> Result<(), Invalid> {
    let pos = |v: f64| v.is_finite() && v > 0.0;
    check(
        "trolley_mass_kg",
        model.trolley_mass_kg,
        pos(model.trolley_mass_kg),
        "finite and > 0",
    )?;
    check(
        "payload_mass_kg",
        model.payload_mass_kg,
        model.payload_mass_kg.is_finite() && model.payload_mass_kg >= 0.0,
        "finite and >= 0",
    )?;
    check(
        "rope_length_m",
        model.rope_length_m,
        pos(model.rope_length_m),
        "finite and > 0",
    )?;
    check(
        "gravity_m_per_s2",
        model.gravity_m_per_s2,
        pos(model.gravity_m_per_s2),
        "finite and > 0",
    )
}

/// Identified friction parameters in the domain of eq. (3) (see `crane_plant::Friction`).
pub(crate) fn check_feedforward(ff: &FrictionFeedForward) -> Result<(), Invalid> {
    let f = &ff.identified;
    check(
        "feedforward.coulomb_n",
        f.coulomb_n,
        f.coulomb_n.is_finite() && f.coulomb_n >= 0.0,
        "finite and >= 0",
    )?;
    check(
        "feedforward.coulomb_velocity_m_per_s",
        f.coulomb_velocity_m_per_s,
        f.coulomb_velocity_m_per_s.is_finite() && f.coulomb_velocity_m_per_s > 0.0,
        "finite and > 0",
    )?;
    check(
        "feedforward.quadratic_n_s2_per_m2",
        f.quadratic_n_s2_per_m2,
        f.quadratic_n_s2_per_m2.is_finite() && f.quadratic_n_s2_per_m2 <= 0.0,
        "finite and <= 0 (a positive f2 would feed energy in)",
    )
}
