//! `[control]` and its sub-tables: the law, its period and force limit, and what the
//! model-based laws believe about the crane. The adaptive law and `planned-tracking`
//! have modules of their own.

mod adaptive;
mod tracking;

use super::checker::{At, Checker, at, field_path};
use super::crane;
use super::range::{MAX_FORCE, POSITION, R_WEIGHT, Range, WEIGHT, closed, open_closed};
use crate::ConfigError;
use crate::echo::{bound, string, value};
use crate::raw::{RawControl, RawCrane, RawLqr, RawRecoveryLaw, RawSmc};
use crane_control::{
    Adaptive, AdaptiveParams, AnyController, ForceLimit, FrictionFeedForward, Limited, Lqr,
    LqrGain, PlannedTracking, Smc, SmcGains, TrackingParams,
};
use crane_plant::transform::RopeGeometry;
use crane_plant::{CraneParams, Friction};
use std::fmt;

/// Which control law runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ControllerKind {
    /// Eq. (44).
    Lqr,
    /// Eq. (45).
    Smc,
    /// The paper's adaptive law (Section III), typos corrected.
    Adaptive,
    /// A swing-limited, near time-optimal path tracked in a funnel (the default).
    PlannedTracking,
}

impl ControllerKind {
    /// Every kind, in the order the CLI lists them.
    pub const ALL: [ControllerKind; 4] = [
        ControllerKind::Lqr,
        ControllerKind::Smc,
        ControllerKind::Adaptive,
        ControllerKind::PlannedTracking,
    ];

    /// The name used in the config and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            ControllerKind::Lqr => "lqr",
            ControllerKind::Smc => "smc",
            ControllerKind::Adaptive => "adaptive",
            ControllerKind::PlannedTracking => "planned-tracking",
        }
    }

    /// `true` for the model-based baselines that can use the friction feed-forward.
    pub fn is_baseline(self) -> bool {
        matches!(self, ControllerKind::Lqr | ControllerKind::Smc)
    }

    /// The kind called `name`.
    pub fn from_name(name: &str) -> Option<ControllerKind> {
        ControllerKind::ALL.into_iter().find(|k| k.name() == name)
    }
}

impl fmt::Display for ControllerKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// `[control]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlConfig {
    /// The law.
    pub kind: ControllerKind,
    /// The control period.
    pub period_s: f64,
    /// The force limit.
    pub max_force_n: f64,
    /// Default set-point.
    pub target_m: f64,
    /// Add the identified-friction feed-forward to the baselines.
    pub friction_feedforward: bool,
    /// What the model-based laws believe about the crane.
    pub model: CraneParams,
    /// Identified friction, for the feed-forward.
    pub identified_friction: Friction,
    /// LQR gain: designed or given.
    pub lqr: LqrGain,
    /// SMC gains.
    pub smc: SmcGains,
    /// The paper's adaptive law.
    pub adaptive: AdaptiveParams,
    /// `planned-tracking` (its priors are `model` and `identified_friction`).
    pub tracking: TrackingParams,
    /// The law of a supervised recovery: an LQR on `model` with these weights and the
    /// `identified_friction` feed-forward, holding where the recovery began.
    pub recovery: RecoveryLaw,
}

/// `[control.recovery]`: the LQR weights of the recovery law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecoveryLaw {
    /// Diagonal of `Q` for `[x - x_hold, x_dot, theta, theta_dot]`.
    pub q_diag: [f64; 4],
    /// `R`.
    pub r: f64,
}

impl ControlConfig {
    /// Build the configured controller, force limit included. An LQR design that has no
    /// stabilising solution is refused like an out-of-range value.
    pub fn build(&self, source_name: &str) -> Result<Limited<AnyController>, ConfigError> {
        let ff = self.friction_feedforward.then_some(FrictionFeedForward {
            identified: self.identified_friction,
        });
        let design = |field: &str, message: String| ConfigError::Design {
            source_name: source_name.to_string(),
            field: field.to_string(),
            message,
        };
        let law = match self.kind {
            ControllerKind::Lqr => AnyController::Lqr(
                Lqr::new(&self.model, self.lqr, ff, self.period_s)
                    .map_err(|e| design(&field_path!(control.lqr), e.to_string()))?,
            ),
            ControllerKind::Smc => AnyController::Smc(
                Smc::new(&self.model, self.smc, ff, self.period_s)
                    .map_err(|e| design(&field_path!(control.smc), e.to_string()))?,
            ),
            ControllerKind::Adaptive => AnyController::Adaptive(
                Adaptive::new(self.adaptive, self.period_s)
                    .map_err(|e| design(&field_path!(control.adaptive), e.to_string()))?,
            ),
            ControllerKind::PlannedTracking => AnyController::Tracking(
                PlannedTracking::new(self.tracking, self.period_s)
                    .map_err(|e| design(&field_path!(control.planner), e.to_string()))?,
            ),
        };
        Ok(Limited::new(law, ForceLimit::new(self.max_force_n)))
    }

    /// Build the law of a supervised recovery, limited to `max_force_n` (the
    /// supervisor's `recovery_max_force_n`): the LQR of `[control.recovery]` on the
    /// model, with the identified-friction feed-forward (without it the rail's Coulomb
    /// friction swallows the small forces that damp the swing).
    pub fn build_recovery(
        &self,
        source_name: &str,
        max_force_n: f64,
    ) -> Result<Limited<Lqr>, ConfigError> {
        let gain = LqrGain::Riccati {
            q_diag: self.recovery.q_diag,
            r: self.recovery.r,
        };
        let ff = FrictionFeedForward {
            identified: self.identified_friction,
        };
        let law = Lqr::new(&self.model, gain, Some(ff), self.period_s).map_err(|e| {
            ConfigError::Design {
                source_name: source_name.to_string(),
                field: field_path!(control.recovery),
                message: e.to_string(),
            }
        })?;
        Ok(Limited::new(law, ForceLimit::new(max_force_n)))
    }
}

const PERIOD: Range = closed(1.0e-5, 1.0);
const GAIN: Range = closed(-1.0e9, 1.0e9);
const SMC_GAIN: Range = closed(-1.0e4, 1.0e4);
const POSITIVE_SMC_GAIN: Range = open_closed(0.0, 1.0e4);
const TANH_GAIN: Range = open_closed(0.0, 1.0e6);

/// The checked `[control]`, sub-tables included.
pub(super) fn check(c: &mut Checker, k: At<&RawControl>) -> ControlConfig {
    let kind = kind(c, at!(&k.controller));
    let model_at = at!(&k.model);
    let model = crane::params!(c, model_at);
    let smc = smc(c, at!(k.smc), &model_at, &model);
    // The adaptive laws know the rope length and gravity, nothing else of the crane.
    let adaptive = adaptive::check(c, at!(&k.adaptive), RopeGeometry::from(&model));
    let max_force_n = c.f(&at!(k.max_force_n), MAX_FORCE);
    let identified_friction = crane::friction(c, at!(k.identified_friction));
    let tracking = tracking::check(
        c,
        tracking::Tables {
            planner: at!(k.planner),
            tracking: at!(k.tracking),
        },
        model,
        identified_friction,
        max_force_n,
    );
    ControlConfig {
        kind,
        period_s: c.f(&at!(k.period_s), PERIOD),
        max_force_n,
        target_m: c.f(&at!(k.target_m), POSITION),
        friction_feedforward: k.value.friction_feedforward,
        model,
        identified_friction,
        lqr: lqr(c, at!(k.lqr)),
        smc,
        adaptive,
        tracking,
        recovery: recovery(c, at!(k.recovery)),
    }
}

/// `control.controller`: the name of a law.
fn kind(c: &mut Checker, name: At<&String>) -> ControllerKind {
    ControllerKind::from_name(name.value).unwrap_or_else(|| {
        let names: Vec<_> = ControllerKind::ALL.iter().map(|k| k.name()).collect();
        c.other(
            &name.path,
            string(name.value),
            &format!("one of {}", names.join(", ")),
        );
        ControllerKind::Lqr
    })
}

/// `[control.smc]`; `alpha21` against the rope length of `model` (checked from
/// `model_at`).
fn smc(c: &mut Checker, s: At<RawSmc>, model_at: &At<&RawCrane>, model: &CraneParams) -> SmcGains {
    let alpha21 = at!(s.alpha21);
    let smc = SmcGains {
        lambda11: c.f(&at!(s.lambda11), POSITIVE_SMC_GAIN),
        lambda21: c.f(&at!(s.lambda21), SMC_GAIN),
        alpha21: c.f(&alpha21, SMC_GAIN),
        ks: c.f(&at!(s.ks), closed(0.0, 1.0e4)),
        tanh_gain: c.f(&at!(s.tanh_gain), TANH_GAIN),
    };
    // The SMC law divides by l - alpha21 cos(theta): it must not vanish.
    if smc.alpha21.is_finite()
        && model.rope_length_m.is_finite()
        && smc.alpha21.abs() >= model.rope_length_m
    {
        c.other(
            &alpha21.path,
            value(smc.alpha21),
            &format!(
                "|{}| < {} = {} (the law divides by l - alpha21 cos theta)",
                alpha21.name(),
                at!(model_at.rope_length_m).path,
                bound(model.rope_length_m)
            ),
        );
    }
    smc
}

/// How a key of `[control.lqr]` is shown when the combination of keys is refused.
fn given(b: bool) -> &'static str {
    if b { "given" } else { "missing" }
}

/// `[control.lqr]`: the weights of a Riccati design, or a gain as given.
fn lqr(c: &mut Checker, l: At<RawLqr>) -> LqrGain {
    let given_keys = (at!(l.q_diag).given(), at!(l.r).given(), at!(l.gain).given());
    match given_keys {
        (None, None, Some(k)) => LqrGain::Direct {
            k: c.array(&k, GAIN),
        },
        (Some(q), Some(r), None) => LqrGain::Riccati {
            q_diag: c.array(&q, WEIGHT),
            r: c.f(&r, R_WEIGHT),
        },
        (q_diag, r, gain) => {
            c.other(
                &l.path,
                format!(
                    "{{ q_diag: {}, r: {}, gain: {} }}",
                    given(q_diag.is_some()),
                    given(r.is_some()),
                    given(gain.is_some())
                ),
                "either both q_diag and r (design K by LQR), or gain alone (use K as given)",
            );
            LqrGain::Direct { k: [0.0; 4] }
        }
    }
}

/// `[control.recovery]`: the LQR weights of the recovery law.
fn recovery(c: &mut Checker, r: At<RawRecoveryLaw>) -> RecoveryLaw {
    RecoveryLaw {
        q_diag: c.array(&at!(r.q_diag), WEIGHT),
        r: c.f(&at!(r.r), R_WEIGHT),
    }
}
