//! `[control.adaptive]`: the paper's adaptive law (Section III).

use super::super::checker::{At, Checker, at};
use super::super::range::{Range, closed, open_closed};
use crate::echo::{bound, value};
use crate::raw::RawAdaptive;
use crane_control::{AdaptiveFunnels, AdaptiveGains, AdaptiveParams, AdaptiveStart, FilterStart};
use crane_plant::transform::RopeGeometry;

const POSITIVE_GAIN: Range = open_closed(0.0, 1.0e6);
const LEAKAGE: Range = closed(0.0, 1.0e6);
const FILTER_EPS: Range = closed(1.0e-4, 10.0);
const KAPPA: Range = open_closed(0.0, 1.0e3);
const FUNNEL: Range = open_closed(0.0, 1.0e3);
const FRACTION: Range = open_closed(0.0, 1.0);
const ESTIMATE: Range = closed(-1.0e6, 1.0e6);

/// The checked `[control.adaptive]`, for a crane of geometry `rope` (all the law knows
/// of it).
pub(super) fn check(c: &mut Checker, a: At<&RawAdaptive>, rope: RopeGeometry) -> AdaptiveParams {
    let filters = c.one_of(
        &at!(&a.filter_start),
        &[("steady", FilterStart::Steady), ("zero", FilterStart::Zero)],
        "one of steady, zero",
    );
    let kappa = kappa(c, &a);
    AdaptiveParams {
        rope,
        gains: AdaptiveGains {
            k: c.array(&at!(a.k), POSITIVE_GAIN),
            kd: c.f(&at!(a.kd), LEAKAGE),
            ktheta: c.f(&at!(a.ktheta), LEAKAGE),
            kp: c.f(&at!(a.kp), LEAKAGE),
            filter_eps_s: c.array(&at!(a.filter_eps_s), FILTER_EPS),
            chi_rate_per_s: c.f(&at!(a.chi_rate_per_s), LEAKAGE),
        },
        funnels: funnels(c, &a, kappa),
        start: AdaptiveStart {
            theta_hat: c.f(&at!(a.theta_hat0), ESTIMATE),
            d_hat: c.f(&at!(a.d_hat0), ESTIMATE),
            p_hat: c.f(&at!(a.p_hat0), ESTIMATE),
            filters,
        },
    }
}

/// `[kappa0, kappa_inf]` of the performance function, which shrinks from `kappa0` to
/// `kappa_inf`.
fn kappa(c: &mut Checker, a: &At<&RawAdaptive>) -> [f64; 2] {
    let kappa_inf = at!(a.kappa_inf);
    let kappa0 = at!(a.kappa0);
    let kappa_inf_value = c.f(&kappa_inf, KAPPA);
    let kappa0_value = c.f(&kappa0, KAPPA);
    if kappa0_value < kappa_inf_value {
        c.other(
            &kappa0.path,
            value(kappa0_value),
            &format!(
                "{} >= {} = {}",
                kappa0.name(),
                kappa_inf.name(),
                bound(kappa_inf_value)
            ),
        );
    }
    [kappa0_value, kappa_inf_value]
}

/// The performance function (`kappa` already checked) and the funnels.
fn funnels(c: &mut Checker, a: &At<&RawAdaptive>, kappa: [f64; 2]) -> AdaptiveFunnels {
    AdaptiveFunnels {
        kappa0: kappa[0],
        kappa_inf: kappa[1],
        kappa_rate_per_s: c.f(&at!(a.kappa_rate_per_s), LEAKAGE),
        s1: c.array(&at!(a.s1), FUNNEL),
        s2: c.array(&at!(a.s2), FUNNEL),
        x4_fraction: c.f(&at!(a.x4_fraction), FRACTION),
    }
}
