//! Friction feed-forward for the baselines.

use crane_plant::Friction;

/// Compensation of rail friction with offline-identified parameters: adds
/// `-F_r(x-dot)` (eq. 3 evaluated at the measured velocity) to the force, so the
/// trolley sees, ideally, no friction at all.
///
/// Hardware experiments with LQR and SMC baselines do this; without it a linear gain
/// cannot overcome ~1 N of Coulomb friction near the target. The compensation is only as
/// good as the identified parameters and the velocity estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrictionFeedForward {
    /// The identified friction model.
    pub identified: Friction,
}

impl FrictionFeedForward {
    /// The feed-forward force at measured trolley velocity `v_m_per_s`.
    #[inline]
    pub fn force_n(&self, v_m_per_s: f64) -> f64 {
        -self.identified.force_n(v_m_per_s)
    }
}
