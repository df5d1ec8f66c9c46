//! Automatic tuning of a controller's gains (`cranectl tune`, docs/tuning.md): the
//! gains searched for each controller, the robustness set they are judged on, the
//! objective and its constraints, and the search ([`search`]: a scan of each gain
//! across its range, then Nelder-Mead, in the logarithms of the gains). Pure: the caller runs the cases of an evaluation (on its cores) through
//! [`run_case`].
//!
//! **Objective**: the worst settled time over the robustness set (a case that never
//! settles counts as twice the move's duration). **Constraints**, on every case: the
//! largest swing, the peak force, the final position error, and (unless turned off) no
//! tick outside the eq. (15) envelopes of `[metrics]`. A gain set that breaks one, or
//! that the configuration's checks refuse (a range, the controller's design), is
//! infeasible: its cost is [`INFEASIBLE`] plus how far it is off, so the search leaves
//! it, and it is never the result.

use crate::paper::envelopes;
use crate::simulate;
use crane_config::{Config, ControllerKind};
use serde::Serialize;
use std::fmt;

/// The cost floor of an infeasible gain set: above any worst settled time.
pub const INFEASIBLE: f64 = 1e3;

/// How one gain of the search maps onto the configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Knob {
    /// A number: `key = g`.
    Scalar,
    /// An array of `n` equal entries: `key = [g, g, ...]`.
    Uniform(usize),
    /// Entry `i` of an array of `n`, each entry its own gain.
    Element(usize, usize),
    /// A negative number searched by its size: `key = -g`.
    Negated,
}

/// One searched gain: positive, between `lo` and `hi`, searched in its logarithm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gain {
    /// Its name in the path and the table.
    pub name: &'static str,
    /// The configuration key.
    pub key: &'static str,
    /// How the value is written.
    pub knob: Knob,
    /// Smallest value searched.
    pub lo: f64,
    /// Largest value searched.
    pub hi: f64,
}

const fn gain(name: &'static str, key: &'static str, knob: Knob, lo: f64, hi: f64) -> Gain {
    Gain {
        name,
        key,
        knob,
        lo,
        hi,
    }
}

const PLANNED_TRACKING: [Gain; 3] = [
    gain(
        "poles",
        "control.tracking.poles_rad_per_s",
        Knob::Uniform(4),
        0.2,
        50.0,
    ),
    gain(
        "swing observer",
        "control.tracking.swing_observer_rad_per_s",
        Knob::Scalar,
        1.0,
        200.0,
    ),
    gain(
        "trolley observer",
        "control.tracking.trolley_observer_rad_per_s",
        Knob::Scalar,
        20.0,
        2000.0,
    ),
];
const LQR: [Gain; 5] = [
    gain("q_x", "control.lqr.q_diag", Knob::Element(0, 4), 1e-3, 1e4),
    gain("q_v", "control.lqr.q_diag", Knob::Element(1, 4), 1e-3, 1e4),
    gain(
        "q_theta",
        "control.lqr.q_diag",
        Knob::Element(2, 4),
        1e-3,
        1e4,
    ),
    gain(
        "q_omega",
        "control.lqr.q_diag",
        Knob::Element(3, 4),
        1e-4,
        1e3,
    ),
    gain("r", "control.lqr.r", Knob::Scalar, 1e-4, 1e2),
];
const SMC: [Gain; 4] = [
    gain("lambda11", "control.smc.lambda11", Knob::Scalar, 0.01, 50.0),
    gain(
        "-lambda21",
        "control.smc.lambda21",
        Knob::Negated,
        0.01,
        50.0,
    ),
    gain("alpha21", "control.smc.alpha21", Knob::Scalar, 0.001, 0.79),
    gain("ks", "control.smc.ks", Knob::Scalar, 0.01, 50.0),
];

/// What `tune` refuses.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum TuneError {
    /// A controller without a gain set here.
    #[error(
        "tune: {0} has no gain set to search (tune planned-tracking, lqr or smc): its gains are the paper's, set in [control.adaptive]"
    )]
    NoGains(&'static str),
    /// The configuration lacks a gain's key, or holds something else there.
    #[error("tune: {key} is not a number (or an array of {n}) in the configuration")]
    Key {
        /// The key.
        key: &'static str,
        /// The entries expected.
        n: usize,
    },
    /// No feasible gain set was found, not even the start.
    #[error(
        "tune: no gain set met the constraints in {evals} evaluations (the start broke: {why}); relax a limit or start elsewhere"
    )]
    Infeasible {
        /// Evaluations made.
        evals: usize,
        /// What the start broke.
        why: String,
    },
}

/// The gains searched for `kind`.
pub fn gains(kind: ControllerKind) -> Result<&'static [Gain], TuneError> {
    match kind {
        ControllerKind::PlannedTracking => Ok(&PLANNED_TRACKING),
        ControllerKind::Lqr => Ok(&LQR),
        ControllerKind::Smc => Ok(&SMC),
        other => Err(TuneError::NoGains(other.name())),
    }
}

/// The `--set` arguments of gain values `x`.
pub fn settings(gains: &[Gain], x: &[f64]) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    let mut arrays: Vec<(&str, Vec<f64>)> = Vec::new();
    for (g, &v) in gains.iter().zip(x) {
        match g.knob {
            Knob::Scalar => out.push(format!("{}={v:?}", g.key)),
            Knob::Negated => out.push(format!("{}={:?}", g.key, -v)),
            Knob::Uniform(n) => out.push(format!("{}={}", g.key, array(&vec![v; n]))),
            Knob::Element(i, n) => {
                let slot = match arrays.iter().position(|(k, _)| *k == g.key) {
                    Some(p) => p,
                    None => {
                        arrays.push((g.key, vec![0.0; n]));
                        arrays.len() - 1
                    }
                };
                arrays[slot].1[i] = v;
            }
        }
    }
    out.extend(arrays.iter().map(|(k, a)| format!("{k}={}", array(a))));
    out
}

fn array(values: &[f64]) -> String {
    let items: Vec<String> = values.iter().map(|v| format!("{v:?}")).collect();
    format!("[{}]", items.join(", "))
}

/// The gains' values in `config`.
pub fn current(config: &Config, gains: &[Gain]) -> Result<Vec<f64>, TuneError> {
    let table: toml::Table = config.to_toml().parse().unwrap_or_default();
    gains
        .iter()
        .map(|g| {
            let (i, n) = match g.knob {
                Knob::Uniform(n) => (Some(0), n),
                Knob::Element(i, n) => (Some(i), n),
                Knob::Scalar | Knob::Negated => (None, 1),
            };
            let bad = || TuneError::Key { key: g.key, n };
            let mut v = toml::Value::Table(table.clone());
            for part in g.key.split('.') {
                v = v.get(part).cloned().ok_or_else(bad)?;
            }
            let v = match i {
                Some(i) => v
                    .as_array()
                    .and_then(|a| a.get(i).cloned())
                    .ok_or_else(bad)?,
                None => v,
            };
            let x = v
                .as_float()
                .or_else(|| v.as_integer().map(|i| i as f64))
                .ok_or_else(bad)?;
            Ok(if g.knob == Knob::Negated { -x } else { x })
        })
        .collect()
}

/// One plant of the robustness set: a name and the settings that make it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Case {
    /// What differs from the configured plant.
    pub name: String,
    /// The `--set` arguments that make it.
    pub settings: Vec<String>,
}

/// The robustness set of the physical-limit work (docs/control-law.md, "Where it
/// stands"): the configured plant, and each alone, none told to the controller,
/// payload mass and trolley mass -30 % and +30 %, Coulomb friction 4.4 N, and sensor
/// noise (2e-5 m, 5e-4 rad).
pub fn robustness_set(config: &Config) -> Vec<Case> {
    let p = &config.plant.params;
    let case = |name: &str, settings: &[String]| Case {
        name: name.to_string(),
        settings: settings.to_vec(),
    };
    let set = |key: &str, v: f64| format!("{key}={v:?}");
    vec![
        case("nominal", &[]),
        case(
            "payload mass -30%",
            &[set("plant.payload_mass_kg", p.payload_mass_kg * 0.7)],
        ),
        case(
            "payload mass +30%",
            &[set("plant.payload_mass_kg", p.payload_mass_kg * 1.3)],
        ),
        case(
            "trolley mass -30%",
            &[set("plant.trolley_mass_kg", p.trolley_mass_kg * 0.7)],
        ),
        case(
            "trolley mass +30%",
            &[set("plant.trolley_mass_kg", p.trolley_mass_kg * 1.3)],
        ),
        case("f1 = 4.4 N", &[set("plant.friction.coulomb_n", 4.4)]),
        case(
            "sensor noise",
            &[
                set("sensors.position_noise_std_m", 2e-5),
                set("sensors.angle_noise_std_rad", 5e-4),
            ],
        ),
    ]
}

/// The constraints every case must meet.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Limits {
    /// Largest swing, rad.
    pub max_swing_rad: f64,
    /// Peak force, N.
    pub max_force_n: f64,
    /// Final position error, m.
    pub max_final_error_m: f64,
    /// No tick outside the eq. (15) envelopes.
    pub eq15: bool,
}

/// One case of one evaluation.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CaseResult {
    /// [`Case::name`].
    pub case: String,
    /// Settled time, s (`None`: never settled).
    pub settled_s: Option<f64>,
    /// Largest swing, rad.
    pub max_swing_rad: f64,
    /// Peak force, N.
    pub peak_force_n: f64,
    /// Final position error, m.
    pub final_error_m: f64,
    /// Ticks outside the eq. (15) envelopes (position or swing).
    pub eq15_outside: u64,
    /// Why the configuration of this case was refused, if it was.
    pub refused: Option<String>,
}

impl CaseResult {
    /// What it breaks of `limits`, in words (empty: nothing).
    pub fn violations(&self, limits: &Limits) -> Vec<String> {
        if let Some(why) = &self.refused {
            return vec![format!("{}: refused: {why}", self.case)];
        }
        let mut v = Vec::new();
        if self.max_swing_rad > limits.max_swing_rad {
            v.push(format!(
                "{}: swing {:.3} deg > {:.3} deg",
                self.case,
                self.max_swing_rad.to_degrees(),
                limits.max_swing_rad.to_degrees()
            ));
        }
        if self.peak_force_n > limits.max_force_n {
            v.push(format!(
                "{}: force {:.2} N > {:.2} N",
                self.case, self.peak_force_n, limits.max_force_n
            ));
        }
        if self.final_error_m > limits.max_final_error_m {
            v.push(format!(
                "{}: final error {:.3} mm > {:.3} mm",
                self.case,
                self.final_error_m * 1e3,
                limits.max_final_error_m * 1e3
            ));
        }
        if limits.eq15 && self.eq15_outside > 0 {
            v.push(format!(
                "{}: {} ticks outside the eq. (15) envelopes",
                self.case, self.eq15_outside
            ));
        }
        v
    }

    /// How far it is off `limits`, relative (0 when within).
    fn excess(&self, limits: &Limits) -> f64 {
        if self.refused.is_some() {
            return 10.0;
        }
        let over = |v: f64, max: f64| (v / max - 1.0).max(0.0);
        over(self.max_swing_rad, limits.max_swing_rad)
            + over(self.peak_force_n, limits.max_force_n)
            + over(self.final_error_m, limits.max_final_error_m)
            + if limits.eq15 {
                self.eq15_outside as f64 / 1000.0
            } else {
                0.0
            }
    }
}

/// Case `case` with gain settings `gains` over `base`, simulated for `duration_s` as
/// `cranectl sim` simulates it, scored on the true state.
pub fn run_case(base: &Config, gains: &[String], case: &Case, duration_s: f64) -> CaseResult {
    let refused = |why: String| CaseResult {
        case: case.name.clone(),
        settled_s: None,
        max_swing_rad: 0.0,
        peak_force_n: 0.0,
        final_error_m: 0.0,
        eq15_outside: 0,
        refused: Some(why),
    };
    let all: Vec<String> = case.settings.iter().chain(gains).cloned().collect();
    let config = match base.with_settings(&all) {
        Ok(c) => c,
        Err(e) => return refused(e.to_string()),
    };
    let (pos, swing) = envelopes(&config);
    let start_m = config.plant.initial.x_m;
    let target_m = config.control.target_m;
    let mut outside = 0u64;
    let metrics = simulate(&config, config.ticks(duration_s), |r| {
        let t = r.t_s;
        let x_err = (r.truth.x_m - target_m).abs();
        // The envelope of the position error scales with the distance of the move.
        let scale = ((target_m - start_m).abs() / pos.start.max(1e-9)).max(1.0);
        let x_bound = scale * ((pos.start - pos.floor) * (-pos.rate_per_s * t).exp() + pos.floor);
        let th_bound = (swing.start - swing.floor) * (-swing.rate_per_s * t).exp() + swing.floor;
        if x_err > x_bound || r.truth.theta_rad.to_degrees().abs() > th_bound {
            outside += 1;
        }
    });
    match metrics {
        Ok(m) => CaseResult {
            case: case.name.clone(),
            settled_s: m.settled_time_s,
            max_swing_rad: m.max_swing_rad,
            peak_force_n: m.peak_force_n,
            final_error_m: m.final_position_error_m.abs(),
            eq15_outside: outside,
            refused: None,
        },
        Err(e) => refused(e.to_string()),
    }
}

/// One evaluation of the search: the gains, every case, the cost.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Evaluation {
    /// 1-based.
    pub eval: usize,
    /// The gain values.
    pub gains: Vec<f64>,
    /// Every case.
    pub cases: Vec<CaseResult>,
    /// The worst settled time (`None`: a case never settled).
    pub worst_settled_s: Option<f64>,
    /// What it breaks.
    pub violations: Vec<String>,
    /// The objective, with the infeasibility penalty.
    pub cost: f64,
}

impl Evaluation {
    /// The evaluation of `cases`' results for `gains`, a move of `duration_s`.
    pub fn new(
        eval: usize,
        gains: Vec<f64>,
        cases: Vec<CaseResult>,
        limits: &Limits,
        duration_s: f64,
    ) -> Self {
        let worst_settled_s = cases
            .iter()
            .map(|c| c.settled_s)
            .try_fold(0.0f64, |w, s| s.map(|s| w.max(s)));
        let violations: Vec<String> = cases.iter().flat_map(|c| c.violations(limits)).collect();
        let excess: f64 = cases.iter().map(|c| c.excess(limits)).sum();
        let objective = worst_settled_s.unwrap_or(2.0 * duration_s);
        let cost = if violations.is_empty() {
            objective
        } else {
            INFEASIBLE + excess + objective
        };
        Evaluation {
            eval,
            gains,
            cases,
            worst_settled_s,
            violations,
            cost,
        }
    }

    /// Whether it meets every constraint.
    pub fn feasible(&self) -> bool {
        self.violations.is_empty()
    }
}

impl fmt::Display for Evaluation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let g: Vec<String> = self.gains.iter().map(|v| format!("{v:.4}")).collect();
        write!(
            f,
            "eval {:3}: [{}] -> worst settled ",
            self.eval,
            g.join(", ")
        )?;
        match self.worst_settled_s {
            Some(s) => write!(f, "{s:.3} s")?,
            None => write!(f, "never")?,
        }
        match self.violations.first() {
            None => Ok(()),
            Some(v) => write!(
                f,
                "; infeasible ({} breaks, first: {v})",
                self.violations.len()
            ),
        }
    }
}

/// Scan points per gain in [`search`]'s first stage.
pub const SCAN_POINTS: usize = 5;

/// The search: a coordinate scan, then Nelder-Mead, within `max_evals` evaluations of
/// `cost` in all.
///
/// 1. **Scan**: for each gain in turn, [`SCAN_POINTS`] values spaced evenly in its
///    logarithm from its lower to its upper bound, the others at the best point so far;
///    the best of them is kept. A detuned start can sit in a flat or infeasible region
///    where a local method finds no way down; the scan looks across the whole range of
///    each gain first.
/// 2. **Nelder-Mead** ([`nelder_mead`]) from the best point of the scan, with the
///    evaluations left.
///
/// Returns the best point evaluated.
pub fn search(
    gains: &[Gain],
    start: &[f64],
    step: f64,
    max_evals: usize,
    mut cost: impl FnMut(&[f64]) -> f64,
) -> Vec<f64> {
    let mut evals = 0;
    let mut best = start.to_vec();
    let mut best_cost = cost(&best);
    evals += 1;
    for (i, g) in gains.iter().enumerate() {
        for k in 0..SCAN_POINTS {
            if evals >= max_evals {
                return best;
            }
            let t = k as f64 / (SCAN_POINTS - 1) as f64;
            let mut x = best.clone();
            x[i] = significant((g.lo.ln() + t * (g.hi.ln() - g.lo.ln())).exp(), 8);
            let c = cost(&x);
            evals += 1;
            if c < best_cost {
                (best, best_cost) = (x, c);
            }
        }
    }
    if evals >= max_evals {
        return best;
    }
    // Nelder-Mead's best includes its start (the scan's best), so it is never worse.
    nelder_mead(gains, &best, step, max_evals - evals, &mut cost)
}

/// Nelder-Mead (Nelder and Mead 1965, with the standard coefficients: reflection 1,
/// expansion 2, contraction 1/2, shrink 1/2) over the logarithms of the gains, each
/// kept within its bounds, for at most `max_evals` evaluations of `cost`. The start is
/// one vertex; the others are it with one gain multiplied by `step` (or divided, at
/// the upper bound). Returns the best point found.
pub fn nelder_mead(
    gains: &[Gain],
    start: &[f64],
    step: f64,
    max_evals: usize,
    mut cost: impl FnMut(&[f64]) -> f64,
) -> Vec<f64> {
    let n = start.len();
    let clamp = |u: &mut [f64]| {
        for (u, g) in u.iter_mut().zip(gains) {
            *u = u.clamp(g.lo.ln(), g.hi.ln());
        }
    };
    // Eight significant digits: the start evaluates as given (not e^ln x), and the
    // gains written are the ones evaluated.
    let to_x = |u: &[f64]| {
        u.iter()
            .map(|u| significant(u.exp(), 8))
            .collect::<Vec<f64>>()
    };
    let mut evals = 0;
    let mut f = |u: &[f64], evals: &mut usize| {
        *evals += 1;
        cost(&to_x(u))
    };
    let mut u0: Vec<f64> = start.iter().map(|x| x.ln()).collect();
    clamp(&mut u0);
    let mut simplex: Vec<(Vec<f64>, f64)> = Vec::with_capacity(n + 1);
    let c0 = f(&u0, &mut evals);
    simplex.push((u0.clone(), c0));
    for i in 0..n {
        if evals >= max_evals {
            break;
        }
        let mut u = u0.clone();
        let up = u[i] + step.ln();
        u[i] = if up <= gains[i].hi.ln() {
            up
        } else {
            u[i] - step.ln()
        };
        clamp(&mut u);
        let c = f(&u, &mut evals);
        simplex.push((u, c));
    }
    while evals < max_evals && simplex.len() == n + 1 {
        simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
        let worst = simplex[n].clone();
        let centroid: Vec<f64> = (0..n)
            .map(|j| simplex[..n].iter().map(|(u, _)| u[j]).sum::<f64>() / n as f64)
            .collect();
        let along = |t: f64| {
            let mut u: Vec<f64> = centroid
                .iter()
                .zip(&worst.0)
                .map(|(c, w)| c + t * (c - w))
                .collect();
            clamp(&mut u);
            u
        };
        let ur = along(1.0);
        let cr = f(&ur, &mut evals);
        if cr < simplex[0].1 {
            if evals >= max_evals {
                simplex[n] = (ur, cr);
                break;
            }
            let ue = along(2.0);
            let ce = f(&ue, &mut evals);
            simplex[n] = if ce < cr { (ue, ce) } else { (ur, cr) };
        } else if cr < simplex[n - 1].1 {
            simplex[n] = (ur, cr);
        } else {
            if evals >= max_evals {
                break;
            }
            // Contract: outside if the reflection was better than the worst, else inside.
            let (uc, cc) = if cr < worst.1 {
                let u = along(0.5);
                let c = f(&u, &mut evals);
                (u, c)
            } else {
                let u = along(-0.5);
                let c = f(&u, &mut evals);
                (u, c)
            };
            if cc < worst.1.min(cr) {
                simplex[n] = (uc, cc);
            } else {
                // Shrink towards the best.
                let best = simplex[0].0.clone();
                for v in simplex.iter_mut().skip(1) {
                    if evals >= max_evals {
                        break;
                    }
                    let mut u: Vec<f64> = best
                        .iter()
                        .zip(&v.0)
                        .map(|(b, x)| b + 0.5 * (x - b))
                        .collect();
                    clamp(&mut u);
                    let c = f(&u, &mut evals);
                    *v = (u, c);
                }
            }
        }
    }
    simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
    to_x(&simplex[0].0)
}

/// `x` rounded to `digits` significant digits.
fn significant(x: f64, digits: i32) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    let scale = 10f64.powi(digits - 1 - x.abs().log10().floor() as i32);
    (x * scale).round() / scale
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settings_write_scalars_uniform_arrays_elements_and_negated_gains() {
        assert_eq!(
            settings(&PLANNED_TRACKING, &[5.0, 12.0, 300.0]),
            vec![
                "control.tracking.poles_rad_per_s=[5.0, 5.0, 5.0, 5.0]",
                "control.tracking.swing_observer_rad_per_s=12.0",
                "control.tracking.trolley_observer_rad_per_s=300.0"
            ]
        );
        assert_eq!(
            settings(&LQR, &[10.0, 10.0, 50.0, 0.1, 0.1]),
            vec![
                "control.lqr.r=0.1",
                "control.lqr.q_diag=[10.0, 10.0, 50.0, 0.1]"
            ]
        );
        assert_eq!(
            settings(&SMC, &[1.2, 2.0, 0.2, 1.2])[1],
            "control.smc.lambda21=-2.0"
        );
    }

    #[test]
    fn the_current_gains_are_read_from_the_configuration_and_written_back_the_same() {
        let c = Config::default_sim();
        for kind in [
            ControllerKind::PlannedTracking,
            ControllerKind::Lqr,
            ControllerKind::Smc,
        ] {
            let g = gains(kind).unwrap();
            let x = current(&c, g).unwrap();
            let again = c.with_settings(&settings(g, &x)).unwrap();
            assert_eq!(again.to_toml(), c.to_toml(), "{kind:?}");
        }
        assert_eq!(current(&c, &SMC).unwrap(), vec![1.2, 2.0, 0.2, 1.2]);
        assert!(gains(ControllerKind::Adaptive).is_err());
    }

    #[test]
    fn nelder_mead_finds_the_minimum_of_a_bowl_in_the_logarithms() {
        let g = [
            gain("a", "x.a", Knob::Scalar, 1e-3, 1e3),
            gain("b", "x.b", Knob::Scalar, 1e-3, 1e3),
        ];
        let mut evals = 0;
        let best = nelder_mead(&g, &[100.0, 0.01], 2.0, 400, |x| {
            evals += 1;
            (x[0].ln() - 2f64.ln()).powi(2) + (x[1].ln() - 5f64.ln()).powi(2)
        });
        assert!(evals <= 400);
        assert!(
            (best[0] - 2.0).abs() < 0.01 && (best[1] - 5.0).abs() < 0.03,
            "{best:?}"
        );
    }

    #[test]
    fn the_search_scans_each_gain_before_it_polishes_and_keeps_to_its_budget() {
        // A cost that is flat (and high) near the start: a local method alone stays.
        let g = [gain("a", "x.a", Knob::Scalar, 0.1, 100.0)];
        let cost = |x: &[f64]| {
            if x[0] < 2.0 {
                50.0
            } else {
                (x[0].ln() - 10f64.ln()).powi(2)
            }
        };
        let mut evals = 0;
        let best = search(&g, &[0.2], 2.0, 40, |x| {
            evals += 1;
            cost(x)
        });
        assert_eq!(evals, 40);
        assert!((best[0] - 10.0).abs() < 0.2, "{best:?}");
        let stuck = nelder_mead(&g, &[0.2], 1.2, 40, cost);
        assert!(stuck[0] < 2.0, "without the scan: {stuck:?}");
    }

    #[test]
    fn bounds_hold_and_an_infeasible_evaluation_costs_more_than_any_feasible_one() {
        let g = [gain("a", "x.a", Knob::Scalar, 1.0, 10.0)];
        let best = nelder_mead(&g, &[5.0], 2.0, 60, |x| -x[0]);
        assert!((best[0] - 10.0).abs() < 1e-9, "{best:?}");
        let limits = Limits {
            max_swing_rad: 0.03,
            max_force_n: 30.0,
            max_final_error_m: 1e-3,
            eq15: true,
        };
        let case = |swing: f64, settled: Option<f64>| CaseResult {
            case: "c".into(),
            settled_s: settled,
            max_swing_rad: swing,
            peak_force_n: 10.0,
            final_error_m: 0.0,
            eq15_outside: 0,
            refused: None,
        };
        let ok = Evaluation::new(1, vec![1.0], vec![case(0.02, Some(5.0))], &limits, 6.0);
        let never = Evaluation::new(2, vec![1.0], vec![case(0.02, None)], &limits, 6.0);
        let bad = Evaluation::new(3, vec![1.0], vec![case(0.04, Some(2.0))], &limits, 6.0);
        assert!(ok.feasible() && never.feasible() && !bad.feasible());
        assert_eq!(never.cost, 12.0);
        assert!(bad.cost > INFEASIBLE && bad.cost > never.cost);
        assert!(
            bad.violations[0].contains("swing 2.292 deg > 1.719 deg"),
            "{:?}",
            bad.violations
        );
    }
}
