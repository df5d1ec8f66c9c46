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

use crate::checked::{
    Checker, ControlConfig, PlantConfig, SimulationConfig, SupervisorConfig, field_path,
};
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

/// The paths of the fields compared, from the schema (see [`field_path!`]).
struct Paths {
    switches: String,
    rail_min: String,
    rail_max: String,
    initial_position: String,
    initial_angle: String,
    target: String,
    max_swing: String,
    planner_max_swing: String,
    planner_recovery_swing: String,
    lqr: String,
    gain: String,
    model: String,
}

impl Paths {
    fn new() -> Paths {
        Paths {
            switches: field_path!(simulation.limit_switches_m),
            rail_min: field_path!(supervisor.rail_min_m),
            rail_max: field_path!(supervisor.rail_max_m),
            initial_position: field_path!(plant.initial.position_m),
            initial_angle: field_path!(plant.initial.angle_rad),
            target: field_path!(control.target_m),
            max_swing: field_path!(supervisor.max_swing_deg),
            planner_max_swing: field_path!(control.planner.max_swing_deg),
            planner_recovery_swing: field_path!(control.planner.recovery_swing_deg),
            lqr: field_path!(control.lqr),
            gain: field_path!(control.lqr.gain),
            model: field_path!(control.model),
        }
    }
}

/// Every cross-check; failures are added to `c`.
pub(crate) fn check(c: &mut Checker, cfg: Checked<'_>) {
    let at = Paths::new();
    // Decided before any cross-check adds its own problems: a rail outside the
    // switches is still a valid rail to check the target against.
    let switches_valid = !c.reported(&[&*at.switches]);
    let rail_valid = !c.reported(&[&*at.rail_min, &*at.rail_max]);
    let swing_valid = !c.reported(&[&*at.max_swing]);
    if switches_valid {
        inside_switches(c, cfg, &at);
    }
    if rail_valid {
        on_rail(c, cfg, &at);
    }
    if swing_valid {
        swings_inside_the_envelope(c, cfg, &at);
    }
    if let LqrGain::Direct { k: gain } = cfg.control.lqr
        && !c.reported(&[&*at.lqr, &*at.model])
    {
        gain_stabilises(c, &cfg.control.model, gain, &at);
    }
}

/// The rail ends and the initial position strictly between the limit switches.
fn inside_switches(c: &mut Checker, cfg: Checked<'_>, at: &Paths) {
    let (negative, positive) = cfg.simulation.limit_switches_m;
    let allowed = format!(
        "{0}[0] = {1} < value < {0}[1] = {2} (inside the limit switches)",
        at.switches,
        bound(negative),
        bound(positive)
    );
    for (field, x) in [
        (&*at.rail_min, cfg.supervisor.limits.rail_min_m),
        (&*at.rail_max, cfg.supervisor.limits.rail_max_m),
        (&*at.initial_position, cfg.plant.initial.x_m),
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
fn on_rail(c: &mut Checker, cfg: Checked<'_>, at: &Paths) {
    let limits = &cfg.supervisor.limits;
    let allowed = format!(
        "{} = {} <= value <= {} = {} (the travel the supervisor allows)",
        at.rail_min,
        bound(limits.rail_min_m),
        at.rail_max,
        bound(limits.rail_max_m)
    );
    for (field, x) in [
        (&*at.initial_position, cfg.plant.initial.x_m),
        (&*at.target, cfg.control.target_m),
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
fn swings_inside_the_envelope(c: &mut Checker, cfg: Checked<'_>, at: &Paths) {
    let limit_deg = cfg.raw.supervisor.max_swing_deg;
    let limit_rad = cfg.supervisor.limits.max_swing_rad;
    let theta = cfg.plant.initial.theta_rad;
    if !c.reported(&[&*at.initial_angle]) && !(theta.abs() <= limit_rad) {
        c.other(
            &at.initial_angle,
            value(theta),
            &format!(
                "|value| <= {} = {} deg = {} rad (the swing the supervisor allows)",
                at.max_swing,
                bound(limit_deg),
                approx(limit_rad)
            ),
        );
    }
    // A path planned to the limit trips the supervisor at the first tracking error.
    let planner = &cfg.raw.control.planner;
    for (field, swing_deg) in [
        (&*at.planner_max_swing, planner.max_swing_deg),
        (&*at.planner_recovery_swing, planner.recovery_swing_deg),
    ] {
        if !c.reported(&[field]) && !(swing_deg < limit_deg) {
            c.other(
                field,
                value(swing_deg),
                &format!(
                    "0 < value < {} = {} (a planned swing stays inside the supervisor's)",
                    at.max_swing,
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
fn gain_stabilises(c: &mut Checker, model: &CraneParams, gain: [f64; 4], at: &Paths) {
    let (a, b) = crane_control::care::linearise(model);
    let mut closed = a;
    for i in 0..4 {
        for j in 0..4 {
            closed[(i, j)] -= b[i] * gain[j];
        }
    }
    let margin = 1e-9 * (1.0 + closed.norm());
    let shown = format!("[{}]", gain.map(value).join(", "));
    let stable = format!(
        "a gain under which {}, linearised at the target, is stable with u = -K X: every \
         eigenvalue of A - B K with real part < 0",
        at.model
    );
    let Some(schur) = closed.try_schur(f64::EPSILON, MAX_SCHUR_ITERATIONS) else {
        c.other(
            &at.gain,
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
            &at.gain,
            shown,
            &format!("{stable} (this gain leaves the closed-loop eigenvalue {eigenvalue})"),
        );
    }
}
