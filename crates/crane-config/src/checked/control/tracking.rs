//! `[control.planner]` and `[control.tracking]`: the swing-limited path of
//! `planned-tracking`, and the law, observer and funnel that track it.

use super::super::checker::{At, Checker, at, field_path};
use super::super::range::{MAX_FORCE, Range, closed, open, open_closed};
use crate::echo::{bound, value};
use crate::raw::{RawPlanner, RawTracking};
use crane_control::observer::ObserverGains;
use crane_control::{FunnelSpec, PlannerSpec, ReplanSpec, TrackingParams};
use crane_plant::{CraneParams, Friction};

/// The two tables of `planned-tracking`.
pub(super) struct Tables {
    /// `[control.planner]`.
    pub(super) planner: At<RawPlanner>,
    /// `[control.tracking]`.
    pub(super) tracking: At<RawTracking>,
}

/// The checked `[control.planner]` and `[control.tracking]`; the priors are the
/// nominal model and the identified friction, the force limit the actuator's.
pub(super) fn check(
    c: &mut Checker,
    tables: Tables,
    model: CraneParams,
    friction: Friction,
    actuator_limit_n: f64,
) -> TrackingParams {
    let Tables {
        planner: p,
        tracking: t,
    } = tables;
    // The bounds that are compared with each other first, then the rest in the order
    // of the tables (the order of the messages).
    let bounds = planner_bounds(c, &p, actuator_limit_n);
    let [start_m, end_m] = funnel_width(c, &t);
    TrackingParams {
        model,
        friction,
        planner: planner(c, &p, bounds),
        poles_rad_per_s: c.array(&at!(t.poles_rad_per_s), open_closed(0.0, 200.0)),
        observer: observer(c, &t),
        funnel: FunnelSpec {
            start_m,
            end_m,
            rate_per_s: c.f(&at!(t.funnel_rate_per_s), closed(0.0, 100.0)),
        },
        replan: replan(c, &t),
        force_limit_n: actuator_limit_n,
    }
}

/// The swing of a planned path, deg.
const SWING: Range = open_closed(0.0, 30.0);

/// `[max_swing_deg, swing_margin_deg, max_force_n]` of `[control.planner]`: the margin
/// below the swing, the force limit at most the actuator's.
fn planner_bounds(c: &mut Checker, p: &At<RawPlanner>, actuator_limit_n: f64) -> [f64; 3] {
    let max_swing = at!(p.max_swing_deg);
    let margin = at!(p.swing_margin_deg);
    let max_swing_deg = c.f(&max_swing, SWING);
    let margin_deg = c.f(&margin, closed(0.0, 30.0));
    if margin_deg >= max_swing_deg {
        c.other(
            &margin.path,
            value(margin_deg),
            &format!("0 <= value < {} = {}", max_swing.path, bound(max_swing_deg)),
        );
    }
    let force = at!(p.max_force_n);
    let max_force_n = c.f(&force, MAX_FORCE);
    // Against a valid actuator limit only (a bad one is reported by itself).
    if actuator_limit_n > 0.0 && max_force_n > actuator_limit_n {
        c.other(
            &force.path,
            value(max_force_n),
            &format!(
                "0 < value <= {} = {}",
                field_path!(control.max_force_n),
                bound(actuator_limit_n)
            ),
        );
    }
    [max_swing_deg, margin_deg, max_force_n]
}

/// `[control.planner]`, its `bounds` already checked.
fn planner(c: &mut Checker, p: &At<RawPlanner>, bounds: [f64; 3]) -> PlannerSpec {
    let [max_swing_deg, margin_deg, max_force_n] = bounds;
    PlannerSpec {
        max_swing_rad: max_swing_deg.to_radians(),
        swing_margin_rad: margin_deg.to_radians(),
        max_speed_m_per_s: c.f(&at!(p.max_speed_m_per_s), open_closed(0.0, 10.0)),
        ramp_s: c.f(&at!(p.ramp_s), closed(0.01, 2.0)),
        max_force_n,
        recovery_swing_rad: c.f(&at!(p.recovery_swing_deg), SWING).to_radians(),
    }
}

/// `[funnel_start_m, funnel_end_m]` of `[control.tracking]`: the funnel narrows from
/// its start to its end.
fn funnel_width(c: &mut Checker, t: &At<RawTracking>) -> [f64; 2] {
    let width = open_closed(0.0, 10.0);
    let end = at!(t.funnel_end_m);
    let start = at!(t.funnel_start_m);
    let end_m = c.f(&end, width);
    let start_m = c.f(&start, width);
    if start_m < end_m {
        c.other(
            &start.path,
            value(start_m),
            &format!("{} = {} <= value <= 10", end.path, bound(end_m)),
        );
    }
    [start_m, end_m]
}

/// The observer of `[control.tracking]`.
fn observer(c: &mut Checker, t: &At<RawTracking>) -> ObserverGains {
    let rate = open_closed(0.0, 500.0);
    let adaptation = closed(0.0, 1.0e3);
    ObserverGains {
        trolley_rad_per_s: c.f(&at!(t.trolley_observer_rad_per_s), open_closed(0.0, 2000.0)),
        swing_rad_per_s: c.f(&at!(t.swing_observer_rad_per_s), rate),
        swing_fast_rad_per_s: c.f(&at!(t.swing_observer_fast_rad_per_s), rate),
        swing_fast_above_rad: c
            .f(
                &at!(t.swing_observer_fast_above_deg),
                open_closed(0.0, 90.0),
            )
            .to_radians(),
        mass_adaptation: c.f(&at!(t.mass_adaptation), adaptation),
        friction_adaptation: c.f(&at!(t.friction_adaptation), adaptation),
    }
}

/// When `[control.tracking]` plans the path again.
fn replan(c: &mut Checker, t: &At<RawTracking>) -> ReplanSpec {
    ReplanSpec {
        swing_error_rad: c
            .f(&at!(t.replan_swing_error_deg), open(0.0, 90.0))
            .to_radians(),
        position_error_m: c.f(&at!(t.replan_position_error_m), open_closed(0.0, 100.0)),
        delay_s: c.f(&at!(t.replan_delay_s), closed(0.0, 10.0)),
        holdoff_s: c.f(&at!(t.replan_holdoff_s), closed(0.0, 100.0)),
    }
}
