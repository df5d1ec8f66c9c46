//! Control laws for the gantry crane, behind one [`Controller`] trait.
//!
//! - [`Controller`]: `reset`, and `step` from a measured state and a [`Setpoint`] to a
//!   raw force with [`Diagnostics`]. Steps allocate nothing; the control period is fixed
//!   when the controller is built.
//! - [`Lqr`]: the paper's eq. (44), its gain designed from `Q`, `R` and the plant
//!   linearised at the target by solving the continuous algebraic Riccati equation
//!   ([`care`]), or given directly.
//! - [`Smc`]: the paper's sliding-mode law, eq. (45), with its printed typos corrected.
//! - [`FrictionFeedForward`]: optional compensation of identified rail friction for the
//!   baselines (the paper's own method needs none).
//! - [`Limited`]: the one place where the force limit `|u| <= u_max` is applied and
//!   where a non-finite force is replaced by zero, so nothing else saturates twice and
//!   no NaN reaches an actuator.
//! - [`PlannedTracking`] (`planned-tracking`, the default): a swing-limited, near
//!   time-optimal payload path ([`planner`]) tracked through an observer of what the
//!   controller is not told ([`observer`]) inside a funnel of the paper's eq. (15) form
//!   ([`tracking`]).
//! - [`AnyController`]: the configured law, dispatched without allocation.
//!
//! ```
//! use crane_control::{AnyController, Controller, ForceLimit, Limited, Lqr, LqrGain, Setpoint};
//! use crane_plant::{CraneParams, State};
//!
//! let lqr = Lqr::new(&CraneParams::PAPER, LqrGain::Direct { k: [3.1623, 4.3898, -5.7902, -2.7238] }, None, 0.001)?;
//! let mut ctl = Limited::new(AnyController::Lqr(lqr), ForceLimit::new(20.0));
//! let cmd = ctl.step(&State::REST, &Setpoint { target_m: 0.4 });
//! assert!((cmd.force_n - 3.1623 * 0.4).abs() < 1e-12);
//! # Ok::<(), crane_control::LqrDesignError>(())
//! ```

mod adaptive;
pub mod care;
mod design_check;
mod friction;
pub mod funnel;
mod limit;
mod lqr;
pub mod observer;
pub mod planner;
mod smc;
pub mod tracking;

pub use adaptive::{
    Adaptive, AdaptiveDesignError, AdaptiveFunnels, AdaptiveGains, AdaptiveParams, AdaptiveStart,
    ErrorDynamics, FilterStart,
};
pub use friction::FrictionFeedForward;
pub use limit::{Command, ForceLimit, Limited};
pub use lqr::{Lqr, LqrDesignError, LqrGain};
pub use smc::{Smc, SmcDesignError, SmcGains};
pub use tracking::{
    FunnelSpec, PlannedTracking, PlannerSpec, ReplanSpec, TrackingDesignError, TrackingParams,
};

use crane_plant::State;

/// What the operator asks for: the target trolley position.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Setpoint {
    /// Target trolley position `x_d`.
    pub target_m: f64,
}

/// Where a planning law wants the crane at this tick (not published on the wire; the
/// offline tools draw it beside the measured trajectory).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ReferencePoint {
    /// The payload's planned horizontal position, m.
    pub payload_m: f64,
    /// The trolley's reference position, m.
    pub x_m: f64,
    /// The trolley's reference velocity, m/s.
    pub v_m_per_s: f64,
    /// The reference swing angle, rad.
    pub theta_rad: f64,
    /// The reference swing rate, rad/s.
    pub omega_rad_per_s: f64,
}

/// Controller internals published with every command, for the logger and the operator.
/// Fields a law does not use stay zero.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Diagnostics {
    /// The friction feed-forward part of the force (included in it).
    pub feedforward_n: f64,
    /// The sliding variable `s` (SMC).
    pub sliding_surface: f64,
    /// Error coordinates: `X = [x - x_d, x-dot, theta, theta-dot]` for LQR and SMC, the
    /// transformed errors `z1..z4` for the adaptive law, the payload tracking errors
    /// `(position m, velocity m/s, acceleration m/s², jerk m/s³)` for `planned-tracking`.
    pub errors: [f64; 4],
    /// Adaptive estimates: `(theta-hat, D-hat, p-hat, 0, 0)` for the paper's law;
    /// `(M-hat kg, m_p kg, f1-hat N, unexplained force N, funnel gain)` for
    /// `planned-tracking`.
    pub estimates: [f64; 5],
    /// The performance function `kappa(t)` (adaptive law), the funnel `rho(t)` in metres
    /// (`planned-tracking`).
    pub performance_bound: f64,
    /// The state left the domain of the law's transforms (adaptive law), the weighted
    /// tracking error reached the funnel's edge (`planned-tracking`; the funnel then
    /// restarts).
    pub envelope_lost: bool,
    /// The reference of a planning law.
    pub reference: Option<ReferencePoint>,
}

/// The raw output of one control step, before the force limit.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Output {
    /// Force on the trolley the law asks for, newtons (not yet limited; may be
    /// non-finite if the law broke down: [`Limited`] catches that).
    pub force_n: f64,
    /// What the law computed on the way.
    pub diagnostics: Diagnostics,
}

/// A control law running at a fixed period.
///
/// Contract: [`Controller::step`] is called once per period with the latest measured
/// (estimated) state; it allocates nothing, takes no lock, does no I/O and does not
/// panic. Its force is not yet limited: wrap the law in [`Limited`].
pub trait Controller {
    /// Forget all internal state (filters, estimates, time), as at construction.
    fn reset(&mut self);
    /// One control period: the force to apply until the next step.
    fn step(&mut self, measured: &State, setpoint: &Setpoint) -> Output;
    /// The force that was actually applied over the period before the next step (the I/O
    /// process may have held zero force, or the limit cut it). Laws with a model of the
    /// plant use it; by default it is ignored.
    fn observe_applied(&mut self, force_n: f64) {
        let _ = force_n;
    }
    /// `ticks` control periods passed without their samples reaching the law (the
    /// controller process skipped them): keep the law's clock with the plant's. By
    /// default nothing.
    fn skip(&mut self, ticks: u64) {
        let _ = ticks;
    }
    /// The control period the law was built for.
    fn period_s(&self) -> f64;
    /// Short name of the law, as in the config (`"lqr"`, `"smc"`, ...).
    fn name(&self) -> &'static str;
}

/// The configured control law, one variant per law, so the tick can call it without a
/// trait object or an allocation.
// The adaptive law carries its whole state inline (~600 bytes). The controller is built
// once and stepped in place, so the size costs nothing per tick, and boxing would add a
// pointer chase to every step.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum AnyController {
    /// Linear-quadratic regulator, eq. (44).
    Lqr(Lqr),
    /// Sliding-mode control, eq. (45).
    Smc(Smc),
    /// The adaptive controller of the paper's Section III.
    Adaptive(Adaptive),
    /// The planned, swing-limited path tracked in a funnel.
    Tracking(PlannedTracking),
}

impl Controller for AnyController {
    fn reset(&mut self) {
        match self {
            AnyController::Lqr(c) => c.reset(),
            AnyController::Smc(c) => c.reset(),
            AnyController::Adaptive(c) => c.reset(),
            AnyController::Tracking(c) => c.reset(),
        }
    }
    #[inline]
    fn step(&mut self, measured: &State, setpoint: &Setpoint) -> Output {
        match self {
            AnyController::Lqr(c) => c.step(measured, setpoint),
            AnyController::Smc(c) => c.step(measured, setpoint),
            AnyController::Adaptive(c) => c.step(measured, setpoint),
            AnyController::Tracking(c) => c.step(measured, setpoint),
        }
    }
    fn observe_applied(&mut self, force_n: f64) {
        match self {
            AnyController::Lqr(c) => c.observe_applied(force_n),
            AnyController::Smc(c) => c.observe_applied(force_n),
            AnyController::Adaptive(c) => c.observe_applied(force_n),
            AnyController::Tracking(c) => c.observe_applied(force_n),
        }
    }
    fn skip(&mut self, ticks: u64) {
        match self {
            AnyController::Lqr(c) => c.skip(ticks),
            AnyController::Smc(c) => c.skip(ticks),
            AnyController::Adaptive(c) => c.skip(ticks),
            AnyController::Tracking(c) => c.skip(ticks),
        }
    }
    fn period_s(&self) -> f64 {
        match self {
            AnyController::Lqr(c) => c.period_s(),
            AnyController::Smc(c) => c.period_s(),
            AnyController::Adaptive(c) => c.period_s(),
            AnyController::Tracking(c) => c.period_s(),
        }
    }
    fn name(&self) -> &'static str {
        match self {
            AnyController::Lqr(c) => c.name(),
            AnyController::Smc(c) => c.name(),
            AnyController::Adaptive(c) => c.name(),
            AnyController::Tracking(c) => c.name(),
        }
    }
}
