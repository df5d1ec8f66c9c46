//! Cross-checks: values each inside their own range that do not fit together.
//!
//! Each check is made only on values that passed their own checks (a bad value is one
//! message, not several), and each failure names the field, its value and the range
//! the other fields allow, like every other check:
//!
//! - the supervisor's rail limits and the initial position lie strictly inside the
//!   limit switches (which read active *at* or beyond their positions);
//! - the initial position and the target lie on the rail the supervisor allows;
//! - the initial swing (given in radians) and the planner's swing bounds (given in
//!   degrees) lie inside the supervisor's swing limit (given in degrees): compared in
//!   one unit, reported in the field's own and the limit's;
//! - a directly given LQR gain makes the controller's model, linearised at the target,
//!   stable under the law `u = -K X` of eq. (44).

// Every check is `!(inside)` on purpose: the negated comparison is what makes NaN fail.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use crate::checked::{Checker, ControlConfig, PlantConfig, SimulationConfig, SupervisorConfig};
use crate::echo::{approx, bound, value};
use crate::raw::RawConfig;
use crane_control::LqrGain;
use crane_plant::CraneParams;

/// The validated parts the cross-checks compare, and the file for the values as given.
#[derive(Clone, Copy)]
pub(crate) struct Checked<'a> {
    pub raw: &'a RawConfig,
    pub plant: &'a PlantConfig,
    pub simulation: &'a SimulationConfig,
    pub control: &'a ControlConfig,
    pub supervisor: &'a SupervisorConfig,
}

const SWITCHES: &str = "simulation.limit_switches_m";
const RAIL_MIN: &str = "supervisor.rail_min_m";
const RAIL_MAX: &str = "supervisor.rail_max_m";
const INITIAL_POSITION: &str = "plant.initial.position_m";
const INITIAL_ANGLE: &str = "plant.initial.angle_rad";
const TARGET: &str = "control.target_m";
const MAX_SWING: &str = "supervisor.max_swing_deg";
const GAIN: &str = "control.lqr.gain";

/// Every cross-check; failures are added to `c`.
pub(crate) fn check(c: &mut Checker, cfg: Checked<'_>) {
    // Decided before any cross-check adds its own problems: a rail outside the
    // switches is still a valid rail to check the target against.
    let switches_valid = !c.reported(&[SWITCHES]);
    let rail_valid = !c.reported(&[RAIL_MIN, RAIL_MAX]);
    let swing_valid = !c.reported(&[MAX_SWING]);
    if switches_valid {
        inside_switches(c, cfg);
    }
    if rail_valid {
        on_rail(c, cfg);
    }
    if swing_valid {
        swings_inside_the_envelope(c, cfg);
    }
    if let LqrGain::Direct { k: gain } = cfg.control.lqr
        && !c.reported(&["control.lqr", "control.model"])
    {
        gain_stabilises(c, &cfg.control.model, gain);
    }
}

/// The rail ends and the initial position strictly between the limit switches.
fn inside_switches(c: &mut Checker, cfg: Checked<'_>) {
    let (negative, positive) = cfg.simulation.limit_switches_m;
    let allowed = format!(
        "{SWITCHES}[0] = {} < value < {SWITCHES}[1] = {} (inside the limit switches)",
        bound(negative),
        bound(positive)
    );
    for (field, x) in [
        (RAIL_MIN, cfg.supervisor.limits.rail_min_m),
        (RAIL_MAX, cfg.supervisor.limits.rail_max_m),
        (INITIAL_POSITION, cfg.plant.initial.x_m),
    ] {
        if c.reported(&[field]) {
            continue;
        }
        if !(x > negative && x < positive) {
            c.other(field, value(x), &allowed);
        }
    }
}

/// The initial position and the target on the rail the supervisor allows (an initial
/// position beyond a limit switch is already reported).
fn on_rail(c: &mut Checker, cfg: Checked<'_>) {
    let limits = &cfg.supervisor.limits;
    let allowed = format!(
        "{RAIL_MIN} = {} <= value <= {RAIL_MAX} = {} (the travel the supervisor allows)",
        bound(limits.rail_min_m),
        bound(limits.rail_max_m)
    );
    for (field, x) in [
        (INITIAL_POSITION, cfg.plant.initial.x_m),
        (TARGET, cfg.control.target_m),
    ] {
        if c.reported(&[field]) {
            continue;
        }
        if !(x >= limits.rail_min_m && x <= limits.rail_max_m) {
            c.other(field, value(x), &allowed);
        }
    }
}

/// The initial swing and the planned swings inside the supervisor's swing limit. The
/// limit is given in degrees; the initial angle in radians is compared with it
/// converted, and the message gives the limit in both units.
fn swings_inside_the_envelope(c: &mut Checker, cfg: Checked<'_>) {
    let limit_deg = cfg.raw.supervisor.max_swing_deg;
    let limit_rad = cfg.supervisor.limits.max_swing_rad;
    let theta = cfg.plant.initial.theta_rad;
    if !c.reported(&[INITIAL_ANGLE]) && !(theta.abs() <= limit_rad) {
        c.other(
            INITIAL_ANGLE,
            value(theta),
            &format!(
                "|value| <= {MAX_SWING} = {} deg = {} rad (the swing the supervisor allows)",
                bound(limit_deg),
                approx(limit_rad)
            ),
        );
    }
    // A path planned to the limit trips the supervisor at the first tracking error.
    let planner = &cfg.raw.control.planner;
    for (field, swing_deg) in [
        ("control.planner.max_swing_deg", planner.max_swing_deg),
        (
            "control.planner.recovery_swing_deg",
            planner.recovery_swing_deg,
        ),
    ] {
        if !c.reported(&[field]) && !(swing_deg < limit_deg) {
            c.other(
                field,
                value(swing_deg),
                &format!(
                    "0 < value < {MAX_SWING} = {} (a planned swing stays inside the supervisor's)",
                    bound(limit_deg)
                ),
            );
        }
    }
}

/// Schur iterations allowed for the four closed-loop eigenvalues (a handful suffice;
/// the bound turns a pathological matrix into a refusal, not a hang).
const MAX_SCHUR_ITERATIONS: usize = 10_000;

/// A given gain `K` makes `A - B K` Hurwitz, with `(A, B)` the model linearised at the
/// target ([`crane_control::care::linearise`]) and the law `u = -K X` of eq. (44)
/// ([`crane_control::Lqr`]). The margin is the Riccati design's: an eigenvalue within
/// rounding of the imaginary axis does not stabilise.
fn gain_stabilises(c: &mut Checker, model: &CraneParams, gain: [f64; 4]) {
    let (a, b) = crane_control::care::linearise(model);
    let mut closed = a;
    for i in 0..4 {
        for j in 0..4 {
            closed[(i, j)] -= b[i] * gain[j];
        }
    }
    let margin = 1e-9 * (1.0 + closed.norm());
    let shown = format!("[{}]", gain.map(value).join(", "));
    let stable = "a gain under which control.model, linearised at the target, is stable with \
                  u = -K X: every eigenvalue of A - B K with real part < 0";
    let Some(schur) = closed.try_schur(f64::EPSILON, MAX_SCHUR_ITERATIONS) else {
        c.other(
            GAIN,
            shown,
            &format!("{stable} (the eigenvalues could not be computed)"),
        );
        return;
    };
    let eigenvalues = schur.complex_eigenvalues();
    let Some(worst) = eigenvalues.iter().max_by(|p, q| p.re.total_cmp(&q.re)) else {
        return;
    };
    if !(worst.re < -margin) {
        let eigenvalue = if worst.im.abs() <= 1e-12 * (1.0 + worst.re.abs()) {
            approx(worst.re)
        } else {
            format!("{} ± {}i", approx(worst.re), approx(worst.im.abs()))
        };
        c.other(
            GAIN,
            shown,
            &format!("{stable} (this gain leaves the closed-loop eigenvalue {eigenvalue})"),
        );
    }
}
