//! The optional eq. (15) prescribed-performance check, timed from the latest set-point.

use crate::{Check, Observation, PerformanceEnvelope, Violation};

/// What the latch does with the eq. (15) check.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Eq15Mode {
    /// Not checked (the default).
    #[default]
    Off,
    /// A violation is counted and reported, nothing more.
    Warn,
    /// A violation trips, like any other check.
    Trip,
}

/// The prescribed-performance envelope of the paper's eq. (15) as a check, timed from
/// the latest set-point:
/// `|x - x_d| <= (x0' - beta_x) e^(-alpha t) + beta_x` and
/// `|theta| <= (theta0 - beta_theta) e^(-alpha t) + beta_theta`, where `t` counts from
/// the tick the set-point was taken (or the latch was reset) and
/// `x0' = max(x0, |x - x_d|)` at that tick, so that a move longer than the paper's `x0`
/// starts inside its bound. Before the first set-point nothing is checked.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transient {
    bounds: PerformanceEnvelope,
    period_s: f64,
    target: Option<f64>,
    /// The tick the clock starts from, and the bounds scaled to the move.
    start: Option<(u64, PerformanceEnvelope)>,
}

impl Transient {
    /// The check with `bounds`, at a tick of `period_s`.
    pub fn new(bounds: PerformanceEnvelope, period_s: f64) -> Self {
        Transient {
            bounds,
            period_s,
            target: None,
            start: None,
        }
    }

    /// A set-point `target_m` taken at tick `seq`, the trolley at `x_m`: the clock
    /// restarts.
    pub fn set_target(&mut self, seq: u64, target_m: f64, x_m: f64) {
        self.target = Some(target_m);
        self.restart(seq, x_m);
    }

    /// Restart the clock at tick `seq` toward the current target, the trolley at `x_m`.
    pub fn restart(&mut self, seq: u64, x_m: f64) {
        if let Some(target) = self.target {
            let mut b = self.bounds;
            // Written so that a NaN position keeps the configured x0.
            if (x_m - target).abs() > b.x0_m {
                b.x0_m = (x_m - target).abs();
            }
            self.start = Some((seq, b));
        }
    }

    /// The first eq. (15) bound `o` breaks, if any.
    pub fn check(&self, o: &Observation) -> Option<Violation> {
        let (target, (start, b)) = (self.target?, self.start?);
        let t_s = o.seq.saturating_sub(start) as f64 * self.period_s;
        let x_bound = b.x_bound_m(t_s);
        if !((o.x_m - target).abs() <= x_bound) {
            return Some(Violation {
                check: Check::Eq15Position,
                value: o.x_m - target,
                limit: x_bound,
            });
        }
        let th_bound = b.theta_bound_rad(t_s);
        if !(o.theta_rad.abs() <= th_bound) {
            return Some(Violation {
                check: Check::Eq15Swing,
                value: o.theta_rad,
                limit: th_bound,
            });
        }
        None
    }
}
