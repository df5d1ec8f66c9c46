//! `[faults]`: what the simulator injects (none by default).

use super::checker::{At, Checker, at};
use crate::raw::RawFaults;

/// `[faults]`: what the simulator injects, for the fault tests and for trying the
/// supervisor (docs/safety.md). Only `crane-sim` honours it; tick numbers count from 0.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Faults {
    /// The angle in this tick's sensor sample is NaN (a failed read).
    pub nan_angle_at_tick: Option<u64>,
    /// The hardware e-stop input reads active from this tick, for this many ticks
    /// (`None`: until the process stops).
    pub estop_input: Option<(u64, Option<u64>)>,
    /// From this tick the plant receives minus the applied force: an actuator wired
    /// the wrong way round, against which the controller's force diverges.
    pub invert_force_from_tick: Option<u64>,
}

impl Faults {
    /// No fault is configured.
    pub fn is_none(&self) -> bool {
        *self == Faults::default()
    }
}

/// An optional tick number: absent, or whole and not negative.
fn tick(c: &mut Checker, t: &At<Option<i64>>) -> Option<u64> {
    t.given().map(|t| c.int(&t, 0, i64::MAX) as u64)
}

/// The checked `[faults]`.
pub(super) fn check(c: &mut Checker, f: At<&RawFaults>) -> Faults {
    let from = at!(f.estop_input_from_tick);
    let ticks = at!(f.estop_input_ticks);
    let nan_angle_at_tick = tick(c, &at!(f.nan_angle_at_tick));
    let estop_from = tick(c, &from);
    let estop_ticks = tick(c, &ticks);
    let invert_force_from_tick = tick(c, &at!(f.invert_force_from_tick));
    if let (Some(n), None) = (estop_ticks, estop_from) {
        c.other(
            &ticks.path,
            n.to_string(),
            &format!("only with {}", from.path),
        );
    }
    Faults {
        nan_angle_at_tick,
        estop_input: estop_from.map(|f| (f, estop_ticks.filter(|&t| t > 0))),
        invert_force_from_tick,
    }
}
