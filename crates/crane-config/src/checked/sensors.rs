//! `[sensors]`: the simulated encoders, their noise and the velocity filters.

use super::checker::{At, Checker, at};
use super::range::{Range, closed, open_closed};
use crate::raw::RawSensors;
use crane_sensing::SensorSpec;

const COUNTS: Range = open_closed(0.0, 1.0e12);
const NOISE: Range = closed(0.0, 1.0);
const TAU: Range = closed(0.0, 10.0);

/// The checked `[sensors]`.
pub(super) fn check(c: &mut Checker, s: At<&RawSensors>) -> SensorSpec {
    SensorSpec {
        ideal: s.value.ideal,
        position_counts_per_m: c.f(&at!(s.position_counts_per_m), COUNTS),
        angle_counts_per_rad: c.f(&at!(s.angle_counts_per_rad), COUNTS),
        position_noise_std_m: c.f(&at!(s.position_noise_std_m), NOISE),
        angle_noise_std_rad: c.f(&at!(s.angle_noise_std_rad), NOISE),
        noise_seed: c.int(&at!(s.noise_seed), 0, i64::MAX) as u64,
        velocity_filter_tau_s: c.f(&at!(s.velocity_filter_tau_s), TAU),
        angular_rate_filter_tau_s: c.f(&at!(s.angular_rate_filter_tau_s), TAU),
    }
}
