//! `[supervisor]`: the safety envelope, the reset rule and the supervised recovery
//! (docs/safety.md).

use super::checker::{At, Checker, at, field_path};
use super::range::{POSITION, closed, open_closed};
use crate::echo::{bound, value};
use crate::raw::RawSupervisor;
use crane_envelope::{Eq15Mode, Limits, RecoveryLimits, ResetLimits};
use crane_plant::CraneParams;

/// `[supervisor]`: the envelope and the reset rule (docs/safety.md).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SupervisorConfig {
    /// The envelope's limits.
    pub limits: Limits,
    /// When an operator's reset is accepted.
    pub reset: ResetLimits,
    /// The restricted mode of a supervised recovery (`cranectl reset --recover`).
    pub recovery: RecoveryLimits,
    /// The optional eq. (15) check (bounds from `[metrics]`): off, warn or trip.
    pub eq15: Eq15Mode,
}

/// The checked `[supervisor]`. The envelope takes gravity and rope length from `model`
/// (`[control.model]`) and the force limit from `[control]`; `period_s` turns the
/// recovery's settling time into ticks.
pub(super) fn check(
    c: &mut Checker,
    s: At<&RawSupervisor>,
    model: &CraneParams,
    max_force_n: f64,
    period_s: f64,
) -> SupervisorConfig {
    let limits = limits(c, &s, model, max_force_n);
    let reset = ResetLimits {
        max_speed_m_per_s: c.f(&at!(s.reset_max_speed_m_per_s), open_closed(0.0, 1.0)),
        max_swing_rad: c
            .f(&at!(s.reset_max_swing_deg), open_closed(0.0, 10.0))
            .to_radians(),
        max_swing_rate_rad_per_s: c
            .f(
                &at!(s.reset_max_swing_rate_deg_per_s),
                open_closed(0.0, 100.0),
            )
            .to_radians(),
    };
    let recovery = recovery(c, &s, max_force_n, period_s);
    let eq15 = c.one_of(
        &at!(&s.eq15),
        &[
            ("off", Eq15Mode::Off),
            ("warn", Eq15Mode::Warn),
            ("trip", Eq15Mode::Trip),
        ],
        "\"off\", \"warn\" or \"trip\"",
    );
    SupervisorConfig {
        limits,
        reset,
        recovery,
        eq15,
    }
}

/// The envelope: swing, rail, stopping distance, force and the sensor and command
/// deadlines.
fn limits(
    c: &mut Checker,
    s: &At<&RawSupervisor>,
    model: &CraneParams,
    max_force_n: f64,
) -> Limits {
    let rail_min = at!(s.rail_min_m);
    let rail_max = at!(s.rail_max_m);
    let rail_min_m = c.f(&rail_min, POSITION);
    let rail_max_m = c.f(&rail_max, POSITION);
    if rail_min_m >= rail_max_m {
        c.other(
            &rail_max.path,
            value(rail_max_m),
            &format!("> {} = {}", rail_min.path, bound(rail_min_m)),
        );
    }
    Limits {
        max_swing_rad: c
            .f(&at!(s.max_swing_deg), open_closed(0.0, 80.0))
            .to_radians(),
        x4_margin: c.f(&at!(s.x4_margin), open_closed(0.0, 1.0)),
        gravity_m_per_s2: model.gravity_m_per_s2,
        rope_length_m: model.rope_length_m,
        rail_min_m,
        rail_max_m,
        stop_deceleration_m_per_s2: c
            .f(&at!(s.stop_deceleration_m_per_s2), open_closed(0.0, 1.0e3)),
        max_force_n,
        max_sensor_gap_ticks: c.int(&at!(s.max_sensor_gap_ticks), 1, 1000) as u64,
        max_sensor_interval_ns: c.int(&at!(s.max_sensor_interval_ms), 1, 10_000) as u64 * 1_000_000,
        max_command_age_ticks: c.int(&at!(s.max_command_age_ticks), 0, 1000) as u64,
    }
}

/// The restricted mode of a supervised recovery; its force limit at most the
/// actuator's.
fn recovery(
    c: &mut Checker,
    s: &At<&RawSupervisor>,
    max_force_n: f64,
    period_s: f64,
) -> RecoveryLimits {
    let force = at!(s.recovery_max_force_n);
    let recovery = RecoveryLimits {
        max_force_n: c.f(&force, open_closed(0.0, 1.0e4)),
        max_speed_m_per_s: c.f(&at!(s.recovery_max_speed_m_per_s), open_closed(0.0, 10.0)),
        settle_ticks: (c.int(&at!(s.recovery_settle_ms), 1, 60_000) as f64 * 1e-3 / period_s)
            .round()
            .max(1.0) as u64,
        swing_margin_rad: c
            .f(&at!(s.recovery_swing_margin_deg), closed(0.0, 10.0))
            .to_radians(),
    };
    // Against a valid force limit only (an invalid one is reported already).
    if max_force_n > 0.0 && max_force_n.is_finite() && recovery.max_force_n > max_force_n {
        c.other(
            &force.path,
            value(recovery.max_force_n),
            &format!(
                "<= {} = {}",
                field_path!(control.max_force_n),
                bound(max_force_n)
            ),
        );
    }
    recovery
}
