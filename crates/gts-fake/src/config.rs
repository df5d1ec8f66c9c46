//! The fake board's configuration: a TOML file named by `GTS_FAKE_CONFIG`.

use crane_plant::{CraneParams, Friction};
use serde::Deserialize;

use crate::{DACS, ENCODERS};

/// Scale, wiring, limit switches and plant of the fake board.
///
/// Every key is optional; [`Config::default`] holds the defaults. Unknown keys are an
/// error (a misspelt key would otherwise be silently ignored).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    /// Encoder counts per metre of trolley travel.
    pub counts_per_m: f64,
    /// Encoder counts per radian of rope angle.
    pub counts_per_rad: f64,
    /// Trolley force per volt of DAC output.
    pub newton_per_volt: f64,
    /// Encoder index (1..=8) reading the trolley position.
    pub position_encoder: i64,
    /// Encoder index (1..=8) reading the rope angle.
    pub angle_encoder: i64,
    /// DAC index (1..=4) driving the trolley.
    pub dac: i64,
    /// The negative limit switch is active at and below this position.
    pub limit_negative_m: f64,
    /// The positive limit switch is active at and above this position.
    pub limit_positive_m: f64,
    /// Trolley mass `M`.
    pub trolley_mass_kg: f64,
    /// Payload mass `m_p`.
    pub payload_mass_kg: f64,
    /// Rope length `l`.
    pub rope_length_m: f64,
    /// Gravitational acceleration `g`.
    pub gravity_m_per_s2: f64,
    /// Coulomb friction level `f1` of the rail.
    pub coulomb_n: f64,
    /// Smoothing velocity of the Coulomb friction.
    pub coulomb_velocity_m_per_s: f64,
    /// Quadratic friction coefficient `f2` (`<= 0`).
    pub quadratic_n_s2_per_m2: f64,
    /// Coulomb friction added while the drive is off, like a brake.
    pub brake_n: f64,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            counts_per_m: 100_000.0,
            counts_per_rad: 1_273.239_544_735_162_8,
            newton_per_volt: 3.0,
            position_encoder: 1,
            angle_encoder: 2,
            dac: 1,
            limit_negative_m: -0.15,
            limit_positive_m: 0.75,
            trolley_mass_kg: CraneParams::PAPER.trolley_mass_kg,
            payload_mass_kg: CraneParams::PAPER.payload_mass_kg,
            rope_length_m: CraneParams::PAPER.rope_length_m,
            gravity_m_per_s2: CraneParams::PAPER.gravity_m_per_s2,
            coulomb_n: 1.0,
            coulomb_velocity_m_per_s: 0.01,
            quadratic_n_s2_per_m2: -0.5,
            brake_n: 10.0,
        }
    }
}

impl Config {
    /// Parse and check a configuration text.
    pub fn parse(text: &str) -> Result<Config, String> {
        let config: Config = toml::from_str(text).map_err(|e| e.to_string())?;
        config.check()?;
        Ok(config)
    }

    /// The configuration named by the environment variable `GTS_FAKE_CONFIG`, or the
    /// defaults when it is unset or empty.
    pub fn from_env() -> Result<Config, String> {
        match std::env::var_os(crate::CONFIG_ENV) {
            Some(path) if !path.is_empty() => {
                let text = std::fs::read_to_string(&path).map_err(|e| {
                    format!(
                        "cannot read {} = {}: {e}",
                        crate::CONFIG_ENV,
                        path.display()
                    )
                })?;
                Config::parse(&text).map_err(|e| format!("{}: {e}", path.display()))
            }
            _ => Ok(Config::default()),
        }
    }

    fn check(&self) -> Result<(), String> {
        let positive = [
            ("trolley_mass_kg", self.trolley_mass_kg),
            ("payload_mass_kg", self.payload_mass_kg),
            ("rope_length_m", self.rope_length_m),
            ("gravity_m_per_s2", self.gravity_m_per_s2),
            ("coulomb_velocity_m_per_s", self.coulomb_velocity_m_per_s),
        ];
        for (name, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(format!("{name} = {value} must be positive and finite"));
            }
        }
        let finite = [
            ("counts_per_m", self.counts_per_m),
            ("counts_per_rad", self.counts_per_rad),
            ("newton_per_volt", self.newton_per_volt),
            ("limit_negative_m", self.limit_negative_m),
            ("limit_positive_m", self.limit_positive_m),
        ];
        for (name, value) in finite {
            if !value.is_finite() {
                return Err(format!("{name} = {value} must be finite"));
            }
        }
        if self.counts_per_m == 0.0 || self.counts_per_rad == 0.0 {
            return Err("counts_per_m and counts_per_rad must not be 0".into());
        }
        if !(self.coulomb_n.is_finite() && self.coulomb_n >= 0.0) {
            return Err(format!("coulomb_n = {} must be >= 0", self.coulomb_n));
        }
        if !(self.brake_n.is_finite() && self.brake_n >= 0.0) {
            return Err(format!("brake_n = {} must be >= 0", self.brake_n));
        }
        if !(self.quadratic_n_s2_per_m2.is_finite() && self.quadratic_n_s2_per_m2 <= 0.0) {
            return Err(format!(
                "quadratic_n_s2_per_m2 = {} must be <= 0 (a positive value pushes the trolley)",
                self.quadratic_n_s2_per_m2
            ));
        }
        if self.limit_negative_m >= self.limit_positive_m {
            return Err(format!(
                "limit_negative_m = {} must be below limit_positive_m = {}",
                self.limit_negative_m, self.limit_positive_m
            ));
        }
        for (name, value) in [
            ("position_encoder", self.position_encoder),
            ("angle_encoder", self.angle_encoder),
        ] {
            if !(1..=ENCODERS as i64).contains(&value) {
                return Err(format!("{name} = {value} must be in 1..={ENCODERS}"));
            }
        }
        if self.position_encoder == self.angle_encoder {
            return Err(format!(
                "position_encoder and angle_encoder are both {}",
                self.angle_encoder
            ));
        }
        if !(1..=DACS as i64).contains(&self.dac) {
            return Err(format!("dac = {} must be in 1..={DACS}", self.dac));
        }
        Ok(())
    }

    /// The rigid-body parameters of the plant.
    pub fn params(&self) -> CraneParams {
        CraneParams {
            trolley_mass_kg: self.trolley_mass_kg,
            payload_mass_kg: self.payload_mass_kg,
            rope_length_m: self.rope_length_m,
            gravity_m_per_s2: self.gravity_m_per_s2,
        }
    }

    /// The rail friction, plus the brake when `braked`.
    pub fn friction(&self, braked: bool) -> Friction {
        Friction {
            coulomb_n: self.coulomb_n + if braked { self.brake_n } else { 0.0 },
            coulomb_velocity_m_per_s: self.coulomb_velocity_m_per_s,
            quadratic_n_s2_per_m2: self.quadratic_n_s2_per_m2,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_empty_file_is_the_defaults() {
        assert_eq!(Config::parse("").unwrap(), Config::default());
    }

    #[test]
    fn keys_override_the_defaults() {
        let c =
            Config::parse("counts_per_m = 2000.0\ndac = 2\nlimit_positive_m = -0.01\n").unwrap();
        assert_eq!(c.counts_per_m, 2000.0);
        assert_eq!(c.dac, 2);
        assert_eq!(c.limit_positive_m, -0.01);
        assert_eq!(c.angle_encoder, 2);
    }

    #[test]
    fn bad_files_are_refused_with_a_reason() {
        for (text, word) in [
            ("countz_per_m = 1.0", "countz_per_m"),
            ("dac = 5", "dac"),
            ("position_encoder = 2", "both"),
            ("limit_negative_m = 1.0", "limit_negative_m"),
            ("quadratic_n_s2_per_m2 = 0.5", "quadratic"),
            ("trolley_mass_kg = 0.0", "trolley_mass_kg"),
            ("counts_per_m = \"many\"", "counts_per_m"),
            ("not toml", ""),
        ] {
            let err = Config::parse(text).unwrap_err();
            assert!(err.contains(word), "{text}: {err}");
        }
    }
}
