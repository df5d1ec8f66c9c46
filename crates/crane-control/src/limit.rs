//! The force limit: the single place where `|u| <= u_max` is enforced.

use crate::{Controller, Diagnostics, Setpoint};
use crane_plant::State;

/// The actuator force limit `u_max > 0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForceLimit {
    max_force_n: f64,
}

impl ForceLimit {
    /// A limit of `max_force_n`; a non-finite or non-positive value gives a limit of
    /// zero (no force at all), never an unbounded one.
    pub fn new(max_force_n: f64) -> Self {
        let ok = max_force_n.is_finite() && max_force_n > 0.0;
        ForceLimit {
            max_force_n: if ok { max_force_n } else { 0.0 },
        }
    }

    /// The limit.
    pub fn max_force_n(&self) -> f64 {
        self.max_force_n
    }

    /// The force actually allowed for `raw_n`: clamped to the limit; zero when `raw_n`
    /// is NaN or infinite.
    #[inline]
    pub fn apply(&self, raw_n: f64) -> f64 {
        if raw_n.is_finite() {
            raw_n.clamp(-self.max_force_n, self.max_force_n)
        } else {
            0.0
        }
    }
}

/// One limited control step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Command {
    /// Force to apply, within the limit and always finite.
    pub force_n: f64,
    /// What the law asked for.
    pub raw_force_n: f64,
    /// The raw force was outside the limit.
    pub saturated: bool,
    /// The raw force was NaN or infinite (the command is zero force).
    pub non_finite: bool,
    /// The law's internals.
    pub diagnostics: Diagnostics,
}

/// A control law with the force limit applied to its output.
#[derive(Debug, Clone)]
pub struct Limited<C> {
    law: C,
    limit: ForceLimit,
}

impl<C: Controller> Limited<C> {
    /// Wrap `law` with `limit`.
    pub fn new(law: C, limit: ForceLimit) -> Self {
        Limited { law, limit }
    }

    /// One control period, limited. Allocation-free.
    #[inline]
    pub fn step(&mut self, measured: &State, setpoint: &Setpoint) -> Command {
        let out = self.law.step(measured, setpoint);
        let force_n = self.limit.apply(out.force_n);
        Command {
            force_n,
            raw_force_n: out.force_n,
            saturated: out.force_n.is_finite() && force_n != out.force_n,
            non_finite: !out.force_n.is_finite(),
            diagnostics: out.diagnostics,
        }
    }

    /// Tell the law the force that was actually applied over the last period (see
    /// [`Controller::observe_applied`]).
    pub fn observe_applied(&mut self, force_n: f64) {
        self.law.observe_applied(force_n);
    }

    /// Tell the law that `ticks` periods passed without a step (see
    /// [`Controller::skip`]).
    pub fn skip(&mut self, ticks: u64) {
        self.law.skip(ticks);
    }

    /// Reset the law.
    pub fn reset(&mut self) {
        self.law.reset();
    }

    /// The wrapped law.
    pub fn law(&self) -> &C {
        &self.law
    }

    /// The limit.
    pub fn limit(&self) -> ForceLimit {
        self.limit
    }
}
