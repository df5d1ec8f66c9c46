//! `[metrics]`: how moves are scored, and the eq. (15) envelope.

use super::checker::{At, Checker, at};
use super::range::{closed, open, open_closed};
use crate::raw::RawMetrics;
use crane_metrics::{MetricsSpec, PerformanceEnvelope};

/// `[metrics]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MetricsConfig {
    /// The thresholds of `crane-metrics`.
    pub spec: MetricsSpec,
    /// The eq. (15) envelope drawn beside the runs.
    pub envelope: PerformanceEnvelope,
}

/// The checked `[metrics]`.
pub(super) fn check(c: &mut Checker, m: At<&RawMetrics>) -> MetricsConfig {
    let angle = open(0.0, 90.0);
    let length = open_closed(0.0, 1.0e3);
    MetricsConfig {
        spec: MetricsSpec {
            position_tolerance_m: c.f(&at!(m.position_tolerance_m), open_closed(0.0, 1.0)),
            settle_swing_rad: c
                .f(&at!(m.settle_swing_deg), open_closed(0.0, 10.0))
                .to_radians(),
        },
        envelope: PerformanceEnvelope {
            alpha_per_s: c.f(&at!(m.eq15_alpha_per_s), closed(0.0, 100.0)),
            x0_m: c.f(&at!(m.eq15_x0_m), length),
            beta_x_m: c.f(&at!(m.eq15_beta_x_m), length),
            theta0_rad: c.f(&at!(m.eq15_theta0_deg), angle).to_radians(),
            beta_theta_rad: c.f(&at!(m.eq15_beta_theta_deg), angle).to_radians(),
        },
    }
}
