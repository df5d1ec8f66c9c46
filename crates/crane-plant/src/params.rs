//! Physical parameters.

/// Masses, rope length and gravity: the rigid-body part of the model (paper, Section II).
///
/// The caller guarantees positive, finite values; `crane-config` checks them at the
/// boundary.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CraneParams {
    /// Trolley (cart) mass `M`.
    pub trolley_mass_kg: f64,
    /// Payload mass `m_p`.
    pub payload_mass_kg: f64,
    /// Rope length `l` (constant: the hoist is not moved during a transport).
    pub rope_length_m: f64,
    /// Gravitational acceleration `g`.
    pub gravity_m_per_s2: f64,
}

impl CraneParams {
    /// The paper's rig (Section V): M = 1.6 kg, m_p = 1.2 kg, l = 0.8 m, g = 9.8 m/s².
    pub const PAPER: CraneParams = CraneParams {
        trolley_mass_kg: 1.6,
        payload_mass_kg: 1.2,
        rope_length_m: 0.8,
        gravity_m_per_s2: 9.8,
    };

    /// `D(theta) = M + m_p sin² theta`, the determinant factor of the mass matrix
    /// divided by `m_p l²`. Always `>= M > 0`.
    #[inline]
    pub fn d(&self, theta_rad: f64) -> f64 {
        let s = theta_rad.sin();
        self.trolley_mass_kg + self.payload_mass_kg * s * s
    }

    /// Small-angle natural frequency of the swing with the trolley free to move (no
    /// friction, no input): `omega² = g (M + m_p) / (M l)`.
    pub fn free_swing_frequency_rad_per_s(&self) -> f64 {
        (self.gravity_m_per_s2 * (self.trolley_mass_kg + self.payload_mass_kg)
            / (self.trolley_mass_kg * self.rope_length_m))
            .sqrt()
    }

    /// The paper's eq. (17) bound `sqrt(g³ / l)` on `|x4|`, below which the gain
    /// `k_eta` of eq. (16) stays positive.
    pub fn x4_bound(&self) -> f64 {
        crate::transform::RopeGeometry::from(self).x4_bound()
    }
}

/// Rail friction, the paper's eq. (3) as printed:
/// `F_r = -f1 tanh(x-dot / v) + f2 |x-dot| x-dot`.
///
/// The printed sign of the `f2` term only opposes motion when `f2 <= 0`, which is the
/// convention of the crane literature this model comes from (Sun, Fang et al. identify
/// `f2 = -0.5 N s²/m²`). We keep the printed formula, so the paper's parameter vector
/// (eq. 14) keeps its meaning, and require `f2 <= 0` (`crane-config` rejects a positive
/// value: it would feed energy into the trolley). `docs/plant-model.md` has the
/// reasoning.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Friction {
    /// Coulomb-like level `f1 >= 0`, reached for `|x-dot| >> v`.
    pub coulomb_n: f64,
    /// Smoothing velocity `v > 0` of the `tanh` (a small `v` approaches a sign function).
    pub coulomb_velocity_m_per_s: f64,
    /// Quadratic (aerodynamic-like) coefficient `f2 <= 0`.
    pub quadratic_n_s2_per_m2: f64,
}

impl Friction {
    /// No friction at all.
    pub const NONE: Friction = Friction {
        coulomb_n: 0.0,
        coulomb_velocity_m_per_s: 0.01,
        quadratic_n_s2_per_m2: 0.0,
    };

    /// The friction force on the trolley at velocity `v_m_per_s`, eq. (3).
    ///
    /// For valid parameters (`f1 >= 0`, `v > 0`, `f2 <= 0`) it always opposes the motion:
    /// `force_n(v) * v <= 0`.
    #[inline]
    pub fn force_n(&self, v_m_per_s: f64) -> f64 {
        -self.coulomb_n * tanh(v_m_per_s / self.coulomb_velocity_m_per_s)
            + self.quadratic_n_s2_per_m2 * v_m_per_s.abs() * v_m_per_s
    }
}

/// `tanh(x)` as `sign(x) (1 - 2 / (exp(2|x|) + 1))`.
///
/// The friction is evaluated at every RK4 stage, and glibc's `tanh` (through `expm1`)
/// was half the cost of a whole simulated tick. This form costs one `exp`. Its absolute
/// error is below 1e-15 everywhere (the relative error grows near 0, where the friction
/// force itself vanishes), it is exactly odd, never exceeds 1 in magnitude, and never
/// has the wrong sign, so the friction still never pushes (tested in
/// `tests/physics.rs`).
#[inline]
pub(crate) fn tanh(x: f64) -> f64 {
    let t = 1.0 - 2.0 / ((2.0 * x.abs()).exp() + 1.0);
    t.copysign(x)
}

#[cfg(test)]
mod tests {
    #[test]
    fn fast_tanh_matches_the_library_tanh() {
        let mut x = -40.0;
        while x <= 40.0 {
            let (ours, std) = (super::tanh(x), x.tanh());
            assert!((ours - std).abs() < 1e-15, "tanh({x}): {ours} vs {std}");
            assert!(ours * x >= 0.0 && ours.abs() <= 1.0);
            x += 0.000_37;
        }
        assert_eq!(super::tanh(f64::INFINITY), 1.0);
        assert_eq!(super::tanh(-1e300), -1.0);
    }
}
