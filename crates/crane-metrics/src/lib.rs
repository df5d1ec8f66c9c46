//! Transport metrics of one crane move, as defined in `docs/metrics.md`.
//!
//! [`MetricsAccumulator`] takes one [`MetricSample`] per control period, in time order,
//! and needs no buffer: the same code scores an offline simulation, a live run and a
//! recorded run file. [`MetricsAccumulator::finish`] gives the [`Metrics`].
//!
//! ```
//! use crane_metrics::{MetricSample, MetricsAccumulator, MetricsSpec};
//!
//! let mut acc = MetricsAccumulator::new(MetricsSpec::PAPER, 0.4, 0.001);
//! for k in 0..3000 {
//!     let t = k as f64 * 0.001;
//!     let x = 0.4 * (1.0 - (-3.0 * t).exp()); // a first-order approach to 0.4 m
//!     acc.push(&MetricSample { t_s: t, x_m: x, theta_rad: 0.0, force_n: 1.0 });
//! }
//! let m = acc.finish();
//! // |x - x_d| = 0.4 exp(-3 t) falls below 3 mm at t = ln(0.4/0.003)/3 = 1.63 s.
//! assert!((m.transport_time_s.unwrap() - 1.6303).abs() < 1e-3);
//! ```

use serde::Serialize;

/// How every table and text shows a metric that is absent (`None`, JSON `null`) because
/// the move did not get there: not arrived, not settled, so no residual swing and no
/// ratio to the limit (docs/metrics.md). One word for it everywhere.
pub const NOT_REACHED: &str = "not reached";

/// The thresholds that define "arrived" and "settled".
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MetricsSpec {
    /// The trolley has arrived once `|x - x_d|` stays within this until the end.
    pub position_tolerance_m: f64,
    /// The move has settled once, besides, `|theta|` stays within this until the end.
    pub settle_swing_rad: f64,
}

impl MetricsSpec {
    /// The paper's criterion, "the ultimate positioning errors are all within 3 mm", and
    /// a payload at rest to 0.03 deg (the paper's residual-swing figure for its own law).
    pub const PAPER: MetricsSpec = MetricsSpec {
        position_tolerance_m: 0.003,
        settle_swing_rad: 0.03 * core::f64::consts::PI / 180.0,
    };
}

/// Blocks of the last-second window (see [`Metrics::swing_last_second_rad`]).
const LAST_SECOND_BLOCKS: usize = 100;

/// What the metrics need of one control period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MetricSample {
    /// Time since the move began.
    pub t_s: f64,
    /// Trolley position.
    pub x_m: f64,
    /// Rope angle.
    pub theta_rad: f64,
    /// Force applied over this period.
    pub force_n: f64,
}

/// The metrics of one move. Field names are stable (they are the JSON keys of
/// `cranectl sim --json`) and carry SI units.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Metrics {
    /// Time from the start of the move after which `|x - x_d|` stays within the
    /// tolerance until the end of the record (the paper's "consumed control time");
    /// `None` if the trolley is outside the tolerance at the end.
    pub transport_time_s: Option<f64>,
    /// Largest `|theta|` over the whole record.
    pub max_swing_rad: f64,
    /// Largest `|theta|` from the transport time to the end; `None` when not arrived.
    pub residual_swing_rad: Option<f64>,
    /// Time from the start of the move after which both `|x - x_d|` and `|theta|` stay
    /// within their tolerances until the end of the record: the move is over and the
    /// payload at rest. `None` if either is outside at the end.
    pub settled_time_s: Option<f64>,
    /// Largest `|theta|` over the last second of the record (to within one hundredth of
    /// a second: the window is kept as 100 block maxima).
    pub swing_last_second_rad: f64,
    /// `|x - x_d|` at the last sample.
    pub final_position_error_m: f64,
    /// Largest `|u|`.
    pub peak_force_n: f64,
    /// `integral of u² dt` (exact for a force held over each period).
    pub control_effort_n2_s: f64,
    /// Length of the record: number of samples times the period.
    pub duration_s: f64,
    /// Samples scored.
    pub samples: u64,
    /// Samples with a non-finite position, angle or force (scored as a violation of
    /// every threshold; a healthy run has none).
    pub non_finite_samples: u64,
}

/// Streaming computation of [`Metrics`]: constant memory, no allocation.
#[derive(Debug, Clone, Copy)]
pub struct MetricsAccumulator {
    spec: MetricsSpec,
    target_m: f64,
    period_s: f64,
    samples: u64,
    non_finite: u64,
    /// Start of the current unbroken stretch within tolerance.
    arrived_at_s: Option<f64>,
    /// Start of the current unbroken stretch within both tolerances.
    settled_at_s: Option<f64>,
    /// Maxima of `|theta|` over blocks of `block_len` samples, a ring.
    blocks: [f64; LAST_SECOND_BLOCKS],
    block_len: u64,
    residual_rad: f64,
    max_swing_rad: f64,
    peak_force_n: f64,
    effort: f64,
    last_error_m: f64,
}

impl MetricsAccumulator {
    /// An accumulator for a move to `target_m` sampled every `period_s`.
    pub fn new(spec: MetricsSpec, target_m: f64, period_s: f64) -> Self {
        MetricsAccumulator {
            spec,
            target_m,
            period_s,
            samples: 0,
            non_finite: 0,
            arrived_at_s: None,
            settled_at_s: None,
            blocks: [0.0; LAST_SECOND_BLOCKS],
            block_len: ((1.0 / period_s / LAST_SECOND_BLOCKS as f64).round() as u64).max(1),
            residual_rad: 0.0,
            max_swing_rad: 0.0,
            peak_force_n: 0.0,
            effort: 0.0,
            last_error_m: f64::NAN,
        }
    }

    /// Score the next sample.
    #[inline]
    pub fn push(&mut self, s: &MetricSample) {
        self.samples += 1;
        let finite = s.x_m.is_finite() && s.theta_rad.is_finite() && s.force_n.is_finite();
        let block = ((self.samples - 1) / self.block_len) as usize % LAST_SECOND_BLOCKS;
        if (self.samples - 1).is_multiple_of(self.block_len) {
            self.blocks[block] = 0.0;
        }
        if !finite {
            self.non_finite += 1;
            self.arrived_at_s = None;
            self.settled_at_s = None;
            self.blocks[block] = f64::INFINITY;
            self.last_error_m = f64::NAN;
            return;
        }
        self.blocks[block] = self.blocks[block].max(s.theta_rad.abs());
        let error = (s.x_m - self.target_m).abs();
        let swing = s.theta_rad.abs();
        self.last_error_m = error;
        self.max_swing_rad = self.max_swing_rad.max(swing);
        self.peak_force_n = self.peak_force_n.max(s.force_n.abs());
        self.effort += s.force_n * s.force_n * self.period_s;
        // Written so that a NaN error can never count as "inside".
        if error <= self.spec.position_tolerance_m {
            if self.arrived_at_s.is_none() {
                self.arrived_at_s = Some(s.t_s);
                self.residual_rad = 0.0;
            }
            self.residual_rad = self.residual_rad.max(swing);
        } else {
            self.arrived_at_s = None;
        }
        if error <= self.spec.position_tolerance_m && swing <= self.spec.settle_swing_rad {
            self.settled_at_s.get_or_insert(s.t_s);
        } else {
            self.settled_at_s = None;
        }
    }

    /// The metrics of everything pushed so far.
    pub fn finish(&self) -> Metrics {
        Metrics {
            transport_time_s: self.arrived_at_s,
            max_swing_rad: self.max_swing_rad,
            residual_swing_rad: self.arrived_at_s.map(|_| self.residual_rad),
            settled_time_s: self.settled_at_s,
            swing_last_second_rad: self.blocks.iter().copied().fold(0.0, f64::max),
            final_position_error_m: self.last_error_m,
            peak_force_n: self.peak_force_n,
            control_effort_n2_s: self.effort,
            duration_s: self.samples as f64 * self.period_s,
            samples: self.samples,
            non_finite_samples: self.non_finite,
        }
    }
}

/// The transient-performance envelope of the paper's eq. (15):
/// `abs(x - x_d) <= (x0 - beta_x) e^{-alpha t} + beta_x` and
/// `abs(theta) <= (theta0 - beta_theta) e^{-alpha t} + beta_theta`.
///
/// The paper's values are [`PerformanceEnvelope::PAPER`] (its `theta0 = 2` and
/// `beta = 0.05` read in degrees, `beta` in metres for the position).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PerformanceEnvelope {
    /// Convergence rate `alpha`.
    pub alpha_per_s: f64,
    /// `x0`, the bound at `t = 0`.
    pub x0_m: f64,
    /// `beta` for the position.
    pub beta_x_m: f64,
    /// `theta0`.
    pub theta0_rad: f64,
    /// `beta` for the angle.
    pub beta_theta_rad: f64,
}

impl PerformanceEnvelope {
    /// The paper's Section V values: alpha = 0.4 1/s, x0 = 0.4 m, beta = 0.05 (m),
    /// theta0 = 2 deg, beta = 0.05 deg.
    pub const PAPER: PerformanceEnvelope = PerformanceEnvelope {
        alpha_per_s: 0.4,
        x0_m: 0.4,
        beta_x_m: 0.05,
        theta0_rad: 2.0 * core::f64::consts::PI / 180.0,
        beta_theta_rad: 0.05 * core::f64::consts::PI / 180.0,
    };

    /// The position bound at `t_s`.
    pub fn x_bound_m(&self, t_s: f64) -> f64 {
        (self.x0_m - self.beta_x_m) * (-self.alpha_per_s * t_s).exp() + self.beta_x_m
    }

    /// The angle bound at `t_s`.
    pub fn theta_bound_rad(&self, t_s: f64) -> f64 {
        (self.theta0_rad - self.beta_theta_rad) * (-self.alpha_per_s * t_s).exp()
            + self.beta_theta_rad
    }

    /// `true` when the sample lies inside both bounds (false for NaN).
    pub fn contains(&self, s: &MetricSample, target_m: f64) -> bool {
        (s.x_m - target_m).abs() <= self.x_bound_m(s.t_s)
            && s.theta_rad.abs() <= self.theta_bound_rad(s.t_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn score(xs: &[f64], thetas: &[f64]) -> Metrics {
        let mut acc = MetricsAccumulator::new(MetricsSpec::PAPER, 1.0, 0.5);
        for (k, (&x, &th)) in xs.iter().zip(thetas).enumerate() {
            acc.push(&MetricSample {
                t_s: k as f64 * 0.5,
                x_m: x,
                theta_rad: th,
                force_n: 2.0,
            });
        }
        acc.finish()
    }

    #[test]
    fn transport_time_is_the_start_of_the_last_stretch_in_tolerance() {
        // In tolerance at t=1.0, out again at 1.5 (overshoot), back in from 2.0 on.
        let m = score(
            &[0.0, 0.5, 0.999, 1.01, 1.002, 1.0],
            &[0.0, 0.1, 0.05, 0.3, -0.02, 0.01],
        );
        assert_eq!(m.transport_time_s, Some(2.0));
        assert_eq!(m.residual_swing_rad, Some(0.02));
        assert_eq!(m.max_swing_rad, 0.3);
        assert!((m.final_position_error_m - 0.0).abs() < 1e-12);
        assert_eq!(m.peak_force_n, 2.0);
        assert!((m.control_effort_n2_s - 6.0 * 4.0 * 0.5).abs() < 1e-12);
        assert_eq!(m.duration_s, 3.0);
    }

    #[test]
    fn settled_needs_the_swing_inside_too_and_the_last_second_is_scored() {
        // 1 ms samples: in position from 1 s on, the swing under 0.03 deg from 2.5 s on.
        let mut acc = MetricsAccumulator::new(MetricsSpec::PAPER, 1.0, 0.001);
        for k in 0..5000 {
            let t = k as f64 * 0.001;
            let x = if t < 1.0 { 0.0 } else { 1.0 };
            let swing = if t < 2.5 {
                0.01
            } else {
                1e-4 * (k % 7) as f64 / 7.0
            };
            acc.push(&MetricSample {
                t_s: t,
                x_m: x,
                theta_rad: swing,
                force_n: 0.0,
            });
        }
        let m = acc.finish();
        assert_eq!(m.transport_time_s, Some(1.0));
        assert_eq!(m.settled_time_s, Some(2.5));
        assert!(m.swing_last_second_rad < 1e-4 && m.swing_last_second_rad > 0.8e-4);
        // A swing in the last second shows; one just before it does not.
        let mut acc = MetricsAccumulator::new(MetricsSpec::PAPER, 1.0, 0.001);
        for k in 0..3000 {
            let t = k as f64 * 0.001;
            let swing = if k == 1990 {
                0.5
            } else if k == 2500 {
                0.2
            } else {
                0.0
            };
            acc.push(&MetricSample {
                t_s: t,
                x_m: 1.0,
                theta_rad: swing,
                force_n: 0.0,
            });
        }
        let m = acc.finish();
        assert_eq!(m.swing_last_second_rad, 0.2);
        assert_eq!(m.settled_time_s, Some(2.501));
    }

    #[test]
    fn not_arrived_when_the_last_sample_is_outside() {
        let m = score(&[0.0, 1.0, 1.0, 0.9], &[0.0; 4]);
        assert_eq!(m.transport_time_s, None);
        assert_eq!(m.residual_swing_rad, None);
        assert!((m.final_position_error_m - 0.1).abs() < 1e-12);
    }

    #[test]
    fn envelope_bounds_decay_from_x0_to_beta() {
        let e = PerformanceEnvelope::PAPER;
        assert!((e.x_bound_m(0.0) - 0.4).abs() < 1e-15);
        assert!((e.x_bound_m(100.0) - 0.05).abs() < 1e-12);
        assert!((e.theta_bound_rad(0.0).to_degrees() - 2.0).abs() < 1e-12);
        let inside = MetricSample {
            t_s: 0.0,
            x_m: 0.1,
            theta_rad: 0.01,
            force_n: 0.0,
        };
        assert!(e.contains(&inside, 0.4));
        let nan = MetricSample {
            theta_rad: f64::NAN,
            ..inside
        };
        assert!(!e.contains(&nan, 0.4));
    }

    #[test]
    fn a_nan_sample_is_never_inside() {
        let m = score(&[1.0, f64::NAN, 1.0], &[0.0; 3]);
        assert_eq!(m.non_finite_samples, 1);
        assert_eq!(m.transport_time_s, Some(1.0));
        let m = score(&[1.0, 1.0, f64::NAN], &[0.0; 3]);
        assert_eq!(m.transport_time_s, None);
        assert!(m.final_position_error_m.is_nan());
    }
}
