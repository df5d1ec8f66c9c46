//! What the controller works to, tick by tick, pure: the operator's set-point, the
//! position it holds, and which law runs, given the supervisor's newest verdict
//! (docs/safety.md, "Supervised recovery").
//!
//! The rules:
//!
//! 1. Until an operator's first set-point the trolley is held where the first sample
//!    found it.
//! 2. **A trip cancels the move.** When the supervisor's trip count goes up, the
//!    set-point is forgotten: a crane re-armed after a trip holds the position it is
//!    re-armed at, and moves again only on a new set-point (sent after the trip).
//! 3. **Recovery** (the verdict says "recovering"): the recovery law runs, holding the
//!    position the recovery began at and damping the swing, its force within the
//!    recovery's limit. A set-point sent meanwhile waits for the recovery to end.
//! 4. Leaving a trip or a recovery for "armed", the configured law starts afresh from
//!    where the crane is (it did not drive the crane meanwhile, and its filters,
//!    estimates and plan are of before the trip). The first arming after start-up keeps
//!    the law as it is.
//!
//! Without verdicts (no supervisor yet) the configured law runs as when armed: the I/O
//! process applies nothing without an armed verdict anyway.

/// The supervisor's newest verdict, as the controller needs it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Supervision {
    /// Its state.
    pub state: SupervisorMode,
    /// Trips since its start-up.
    pub trips: u64,
}

/// The supervisor's state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SupervisorMode {
    /// Tripped (or a state this build does not know).
    Tripped,
    /// Armed.
    Armed,
    /// A supervised recovery.
    Recovering,
}

/// Which law drives the trolley this tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Law {
    /// The configured law.
    Configured,
    /// The recovery law.
    Recovery,
}

/// The controller's plan for one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plan {
    /// The position to work to, m.
    pub target_m: f64,
    /// The law to step.
    pub law: Law,
    /// No operator set-point is in force: the position is held.
    pub holding: bool,
    /// Start that law afresh before stepping it.
    pub reset_law: bool,
}

/// The rules' memory between ticks.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Intent {
    target: Option<f64>,
    hold_at: Option<f64>,
    trips: u64,
    previous: Option<SupervisorMode>,
}

impl Intent {
    /// Nothing seen yet.
    pub fn new() -> Self {
        Intent::default()
    }

    /// The I/O process restarted: a new plant lifetime; the set-point stays, the held
    /// position is taken anew.
    pub fn restart(&mut self) {
        self.hold_at = None;
    }

    /// An operator's set-point.
    pub fn set_target(&mut self, target_m: f64) {
        self.target = Some(target_m);
    }

    /// The plan for a tick whose sample finds the trolley at `x_m`, the newest verdict
    /// being `verdict`.
    pub fn plan(&mut self, x_m: f64, verdict: Option<Supervision>) -> Plan {
        let mode = verdict.map_or(SupervisorMode::Armed, |v| v.state);
        if let Some(v) = verdict
            && v.trips > self.trips
        {
            self.trips = v.trips;
            self.target = None;
        }
        let previous = self.previous.replace(mode);
        let entering = previous != Some(mode);
        match mode {
            SupervisorMode::Tripped => {
                // Taken anew when force is allowed again: the trolley slides on while
                // it brakes.
                self.hold_at = None;
                self.plan_configured(x_m, false)
            }
            SupervisorMode::Recovering => {
                if entering {
                    self.hold_at = Some(x_m);
                }
                Plan {
                    target_m: *self.hold_at.get_or_insert(x_m),
                    law: Law::Recovery,
                    holding: true,
                    reset_law: entering,
                }
            }
            SupervisorMode::Armed => {
                let after_trip = self.trips > 0
                    && matches!(
                        previous,
                        Some(SupervisorMode::Tripped | SupervisorMode::Recovering)
                    );
                self.plan_configured(x_m, after_trip)
            }
        }
    }

    fn plan_configured(&mut self, x_m: f64, reset_law: bool) -> Plan {
        match self.target {
            Some(target_m) => Plan {
                target_m,
                law: Law::Configured,
                holding: false,
                reset_law,
            },
            None => Plan {
                target_m: *self.hold_at.get_or_insert(x_m),
                law: Law::Configured,
                holding: true,
                reset_law,
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(state: SupervisorMode, trips: u64) -> Option<Supervision> {
        Some(Supervision { state, trips })
    }
    use SupervisorMode::*;

    #[test]
    fn start_up_holds_then_moves_and_the_first_arming_keeps_the_law() {
        let mut i = Intent::new();
        let p = i.plan(0.1, v(Tripped, 0));
        assert_eq!((p.target_m, p.holding, p.law), (0.1, true, Law::Configured));
        i.set_target(0.4);
        let p = i.plan(0.1, v(Armed, 0));
        assert_eq!((p.target_m, p.holding, p.reset_law), (0.4, false, false));
        // Without a supervisor: the configured law, as armed.
        let mut j = Intent::new();
        assert_eq!(j.plan(0.2, None).target_m, 0.2);
    }

    #[test]
    fn a_trip_cancels_the_move_and_the_crane_holds_where_it_is_re_armed() {
        let mut i = Intent::new();
        i.set_target(0.4);
        i.plan(0.0, v(Armed, 0));
        // Tripped mid-move at 0.2 m; the trolley brakes to 0.23 m.
        let p = i.plan(0.2, v(Tripped, 1));
        assert!(p.holding);
        i.plan(0.23, v(Tripped, 1));
        let p = i.plan(0.23, v(Armed, 1));
        assert_eq!((p.target_m, p.holding, p.reset_law), (0.23, true, true));
        let p = i.plan(0.231, v(Armed, 1));
        assert_eq!((p.target_m, p.reset_law), (0.23, false));
        // A set-point sent after the trip moves it.
        i.set_target(0.1);
        assert_eq!(i.plan(0.23, v(Armed, 1)).target_m, 0.1);
    }

    #[test]
    fn a_recovery_holds_where_it_began_with_the_recovery_law_then_hands_over() {
        let mut i = Intent::new();
        i.set_target(0.4);
        i.plan(0.0, v(Armed, 0));
        i.plan(0.25, v(Tripped, 1));
        let p = i.plan(0.26, v(Recovering, 1));
        assert_eq!(
            (p.target_m, p.law, p.holding, p.reset_law),
            (0.26, Law::Recovery, true, true)
        );
        // A set-point during the recovery waits for it to end.
        i.set_target(0.1);
        let p = i.plan(0.27, v(Recovering, 1));
        assert_eq!(
            (p.target_m, p.law, p.reset_law),
            (0.26, Law::Recovery, false)
        );
        let p = i.plan(0.26, v(Armed, 1));
        assert_eq!(
            (p.target_m, p.law, p.holding, p.reset_law),
            (0.1, Law::Configured, false, true)
        );
        // Without one, armed after a recovery holds where the recovery held.
        let mut j = Intent::new();
        j.plan(0.0, v(Tripped, 0));
        j.plan(0.0, v(Armed, 0));
        j.plan(0.3, v(Tripped, 1));
        j.plan(0.3, v(Recovering, 1));
        j.plan(0.31, v(Recovering, 1));
        let p = j.plan(0.305, v(Armed, 1));
        assert_eq!((p.target_m, p.holding, p.law), (0.3, true, Law::Configured));
    }

    #[test]
    fn a_trip_during_a_recovery_ends_it() {
        let mut i = Intent::new();
        i.plan(0.0, v(Armed, 0));
        i.plan(0.2, v(Tripped, 1));
        i.plan(0.2, v(Recovering, 1));
        let p = i.plan(0.21, v(Tripped, 2));
        assert_eq!(p.law, Law::Configured);
        // A second recovery holds where it begins.
        let p = i.plan(0.22, v(Recovering, 2));
        assert_eq!((p.target_m, p.reset_law), (0.22, true));
    }
}
