//! What the paper reports: its controllers with their hardware figures (Sec. V), its
//! two experiments, and the eq. (15) envelopes.

use crane_config::{Config, ControllerKind};
use serde::Serialize;

/// The envelope `(start - floor) e^{-rate t} + floor` of eq. (15) for one signal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Envelope {
    /// Width at `t = 0`.
    pub(crate) start: f64,
    /// Width as `t` grows.
    pub(crate) floor: f64,
    /// Decay rate, 1/s.
    pub(crate) rate_per_s: f64,
}

/// The eq. (15) envelopes of the configuration (`[metrics] eq15_*`, the paper's values
/// by default): position in metres, swing in degrees.
pub(crate) fn envelopes(c: &Config) -> (Envelope, Envelope) {
    let e = c.metrics.envelope;
    (
        Envelope {
            start: e.x0_m,
            floor: e.beta_x_m,
            rate_per_s: e.alpha_per_s,
        },
        Envelope {
            start: e.theta0_rad.to_degrees(),
            floor: e.beta_theta_rad.to_degrees(),
            rate_per_s: e.alpha_per_s,
        },
    )
}

/// One controller of the paper and what the paper reports for it.
#[derive(Debug)]
pub(crate) struct PaperLaw {
    /// The paper's name for it.
    pub(crate) label: &'static str,
    /// A baseline: run without and with friction feed-forward.
    pub(crate) baseline: bool,
    /// The figure of x, theta and u in Experiment 1 and in Experiment 2.
    pub(crate) figures: [&'static str; 2],
    /// Experiment 1, Sec. V-A: consumed control time, s.
    pub(crate) transport_time_s: f64,
    /// Maximum swing amplitude, deg.
    pub(crate) max_swing_deg: f64,
    /// Residual swing amplitude, deg.
    pub(crate) residual_swing_deg: f64,
    /// Final position error, mm.
    pub(crate) final_error_mm: f64,
    /// The paper states only an upper bound ("within 3mm").
    pub(crate) final_error_is_bound: bool,
}

const PAPER_LQR: PaperLaw = PaperLaw {
    label: "LQR",
    baseline: true,
    figures: ["Fig. 2", "Fig. 8"],
    transport_time_s: 2.78,
    max_swing_deg: 3.32,
    residual_swing_deg: 0.96,
    final_error_mm: 3.0,
    final_error_is_bound: true,
};
const PAPER_SMC: PaperLaw = PaperLaw {
    label: "SMC",
    baseline: true,
    figures: ["Fig. 3", "Fig. 9"],
    transport_time_s: 4.61,
    max_swing_deg: 1.85,
    residual_swing_deg: 0.16,
    final_error_mm: 3.0,
    final_error_is_bound: true,
};
const PAPER_PROPOSED: PaperLaw = PaperLaw {
    label: "proposed",
    baseline: false,
    figures: ["Fig. 4", "Fig. 10"],
    transport_time_s: 2.12,
    max_swing_deg: 1.69,
    residual_swing_deg: 0.03,
    final_error_mm: 3.0,
    final_error_is_bound: false,
};

/// The paper's law a controller kind is set beside: the two baselines by name; the
/// paper's adaptive law and planned-tracking beside the paper's proposed controller.
pub(crate) fn paper_law(kind: ControllerKind) -> &'static PaperLaw {
    match kind {
        ControllerKind::Lqr => &PAPER_LQR,
        ControllerKind::Smc => &PAPER_SMC,
        ControllerKind::Adaptive | ControllerKind::PlannedTracking => &PAPER_PROPOSED,
    }
}

/// The paper's two experiments.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Experiment {
    /// Sec. V-A: a transport, no disturbance.
    One,
    /// Sec. V-B: the payload is struck during the transport.
    Two,
}

impl Experiment {
    /// The paper's number for it: 1 or 2.
    pub fn number(self) -> u8 {
        match self {
            Experiment::One => 1,
            Experiment::Two => 2,
        }
    }
}

/// The paper's figures for one run, in SI units; `None` where the paper gives none.
#[derive(Debug, Serialize)]
pub(crate) struct PaperFigures {
    controller: &'static str,
    figure: &'static str,
    transport_time_s: Option<f64>,
    max_swing_rad: Option<f64>,
    residual_swing_rad: Option<f64>,
    final_position_error_m: Option<f64>,
    /// The paper gives the final error only as "within" this value.
    final_position_error_is_bound: bool,
}

impl PaperFigures {
    pub(crate) fn of(law: &PaperLaw, experiment: Experiment) -> Self {
        let one = experiment == Experiment::One;
        let given = |v: f64| one.then_some(v);
        PaperFigures {
            controller: law.label,
            figure: law.figures[usize::from(!one)],
            transport_time_s: given(law.transport_time_s),
            max_swing_rad: given(law.max_swing_deg.to_radians()),
            residual_swing_rad: given(law.residual_swing_deg.to_radians()),
            final_position_error_m: given(law.final_error_mm * 1e-3),
            final_position_error_is_bound: one && law.final_error_is_bound,
        }
    }
}
