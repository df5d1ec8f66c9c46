//! The supervisor's latched e-stop: trips, resets and supervised recoveries.

use crate::envelope::within;
use crate::recovery::Recovery;
use crate::{
    COMMAND_GRACE_TICKS, Check, Envelope, Eq15Mode, Observation, RecoveryLimits, Transient,
    Verdict, Violation,
};
use std::fmt;

/// Why the latch is tripped.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TripCause {
    /// Just started: like a machine's e-stop latch, it must be armed by an explicit reset.
    StartUp,
    /// An operator's e-stop.
    EStop,
    /// An envelope check failed.
    Envelope(Violation),
}

/// The state published every tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LatchState {
    /// Force may be applied.
    Armed,
    /// Force may be applied within the recovery's limits, while the crane is brought to
    /// rest; armed once it has been at rest long enough ([`Latch::recover`]).
    Recovering,
    /// Safe state until an accepted reset.
    Tripped(TripCause),
}

/// When a reset is accepted: the state inside the envelope and the crane at rest.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ResetLimits {
    /// `|x_dot|` at most this, m/s.
    pub max_speed_m_per_s: f64,
    /// `|theta|` at most this, rad.
    pub max_swing_rad: f64,
    /// `|theta_dot|` at most this, rad/s.
    pub max_swing_rate_rad_per_s: f64,
}

/// Why a reset was refused.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ResetRefusal {
    /// The latest observation is outside the envelope.
    Outside(Violation),
    /// The trolley or the payload is still moving: which quantity (`"speed"`, `"swing"`,
    /// `"swing rate"`), its value and the limit.
    NotAtRest(&'static str, f64, f64),
    /// No observation yet.
    NoObservation,
    /// A recovery was asked of a latch built without [`RecoveryLimits`].
    NoRecovery,
}

impl fmt::Display for ResetRefusal {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ResetRefusal::Outside(v) => write!(f, "still outside the envelope: {v}"),
            ResetRefusal::NotAtRest(what, value, limit) => {
                write!(f, "not at rest: {what} {value} above {limit}")
            }
            ResetRefusal::NoObservation => write!(f, "no sensor sample seen yet"),
            ResetRefusal::NoRecovery => write!(f, "no recovery configured"),
        }
    }
}

/// The supervisor's latched e-stop: it starts tripped, trips on the first violation or
/// e-stop, and stays tripped until a reset that the latest observation allows. Pure and
/// allocation-free.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Latch {
    envelope: Envelope,
    transient: Option<(Transient, Eq15Mode)>,
    warnings: u64,
    last_warning: Option<Violation>,
    reset: ResetLimits,
    state: LatchState,
    last: Option<(Observation, Verdict)>,
    trips: u64,
    last_trip: Option<(TripCause, u64)>,
    recovery_limits: Option<RecoveryLimits>,
    recovery: Option<Recovery>,
    recoveries: u64,
}

impl Latch {
    /// A latch over `envelope`, tripped (start-up).
    pub fn new(envelope: Envelope, reset: ResetLimits) -> Self {
        Latch {
            envelope,
            transient: None,
            warnings: 0,
            last_warning: None,
            reset,
            state: LatchState::Tripped(TripCause::StartUp),
            last: None,
            trips: 0,
            last_trip: None,
            recovery_limits: None,
            recovery: None,
            recoveries: 0,
        }
    }

    /// The same latch with supervised recovery ([`Latch::recover`]) under `limits`.
    pub fn with_recovery(mut self, limits: RecoveryLimits) -> Self {
        self.recovery_limits = Some(limits);
        self
    }

    /// The same latch with the eq. (15) check in `mode` (off: no check).
    pub fn with_eq15(mut self, transient: Transient, mode: Eq15Mode) -> Self {
        self.transient = (mode != Eq15Mode::Off).then_some((transient, mode));
        self
    }

    /// A new set-point, taken at the latest observation's tick (for eq. 15).
    pub fn set_target(&mut self, target_m: f64) {
        let (seq, x_m) = self.last.map_or((0, f64::NAN), |(o, _)| (o.seq, o.x_m));
        if let Some((t, _)) = self.transient.as_mut() {
            t.set_target(seq, target_m, x_m);
        }
    }

    /// Judge one tick; a violation trips (and stays latched). While armed the eq. (15)
    /// check, if on, warns or trips too.
    pub fn observe(&mut self, o: &Observation) -> LatchState {
        let swing_limit = self
            .recovery
            .map_or(self.envelope.limits().max_swing_rad, |r| r.max_swing_rad);
        let verdict = self.envelope.check_with_swing_limit(o, swing_limit);
        self.last = Some((*o, verdict));
        if self.state == LatchState::Recovering {
            self.observe_recovering(o, verdict);
            return self.state;
        }
        if self.state != LatchState::Armed {
            return self.state;
        }
        if let Verdict::Outside(v) = verdict {
            self.trip(TripCause::Envelope(v));
        } else if let Some((t, mode)) = &self.transient
            && let Some(v) = t.check(o)
        {
            if *mode == Eq15Mode::Trip {
                self.trip(TripCause::Envelope(v));
            } else {
                self.warnings += 1;
                self.last_warning = Some(v);
            }
        }
        self.state
    }

    /// A tick of a recovery: the envelope (with the recovery's swing limit) and the
    /// recovery's force and speed limits trip; enough ticks at rest in a row arm.
    fn observe_recovering(&mut self, o: &Observation, verdict: Verdict) {
        let (Some(limits), Some(mut recovery)) = (self.recovery_limits, self.recovery) else {
            return;
        };
        // A command answering one of the first ticks of the recovery was computed before
        // the controller could see it begin (by its configured law, toward the trip's
        // set-point): the I/O process holds such a force at zero, and only the applied
        // force is checked until the controller has had `COMMAND_GRACE_TICKS` to
        // answer.
        let commanded = match o.command {
            Some((answers, f)) if answers > recovery.since + COMMAND_GRACE_TICKS => f,
            _ => 0.0,
        };
        let violation = match verdict {
            Verdict::Outside(v) => Some(v),
            Verdict::Inside => {
                let too_fast = !within(o.v_m_per_s.abs(), 0.0, limits.max_speed_m_per_s);
                let force = [o.applied_force_n, commanded]
                    .into_iter()
                    .find(|f| !within(f.abs(), 0.0, limits.max_force_n));
                if too_fast {
                    Some(Violation {
                        check: Check::RecoverySpeed,
                        value: o.v_m_per_s,
                        limit: limits.max_speed_m_per_s,
                    })
                } else {
                    force.map(|f| Violation {
                        check: Check::RecoveryForce,
                        value: f,
                        limit: limits.max_force_n,
                    })
                }
            }
        };
        if let Some(v) = violation {
            self.recovery = None;
            self.trip(TripCause::Envelope(v));
            return;
        }
        if self.at_rest(o).is_ok() {
            let since = *recovery.at_rest_since.get_or_insert(o.seq);
            if o.seq.saturating_sub(since) + 1 >= limits.settle_ticks {
                self.recovery = None;
                self.recoveries += 1;
                self.arm(o);
                return;
            }
        } else {
            recovery.at_rest_since = None;
        }
        self.recovery = Some(recovery);
    }

    /// `Ok` when `o` is at rest by the reset limits; otherwise which quantity is not.
    fn at_rest(&self, o: &Observation) -> Result<(), ResetRefusal> {
        let r = &self.reset;
        for (what, value, limit) in [
            ("speed", o.v_m_per_s, r.max_speed_m_per_s),
            ("swing", o.theta_rad, r.max_swing_rad),
            ("swing rate", o.omega_rad_per_s, r.max_swing_rate_rad_per_s),
        ] {
            if !(value.abs() <= limit) {
                return Err(ResetRefusal::NotAtRest(what, value, limit));
            }
        }
        Ok(())
    }

    /// Armed from where `o` finds the crane.
    fn arm(&mut self, o: &Observation) {
        self.state = LatchState::Armed;
        // Arming begins the transient anew from where the crane stands.
        if let Some((t, _)) = self.transient.as_mut() {
            t.restart(o.seq, o.x_m);
        }
    }

    /// An operator's supervised recovery: from a trip, force is allowed again under the
    /// [`RecoveryLimits`] (the controller holds the trolley and damps the swing), and the
    /// latch arms by itself after `settle_ticks` at rest. Accepted when the latest
    /// observation is inside the envelope, or outside it only by its swing angle (an
    /// undamped payload keeps swinging: the recovery's swing limit is then the
    /// amplitude it begins with, plus the margin, and must not be exceeded), and the
    /// trolley is below the recovery's speed limit. Armed or already recovering:
    /// accepted, nothing changes.
    pub fn recover(&mut self) -> Result<(), ResetRefusal> {
        let Some(limits) = self.recovery_limits else {
            return Err(ResetRefusal::NoRecovery);
        };
        let Some((o, verdict)) = self.last else {
            return Err(ResetRefusal::NoObservation);
        };
        if matches!(self.state, LatchState::Armed | LatchState::Recovering) {
            return Ok(());
        }
        let max_swing = self.envelope.limits().max_swing_rad;
        let amplitude = self
            .envelope
            .swing_amplitude_rad(o.theta_rad, o.omega_rad_per_s);
        let swing_limit = if amplitude > max_swing {
            amplitude + limits.swing_margin_rad
        } else {
            max_swing
        };
        match verdict {
            Verdict::Inside => {}
            Verdict::Outside(v) if v.check == Check::Swing && v.value.abs() <= swing_limit => {
                // Only the swing is beyond the limit: check the rest with the wider one.
                if let Verdict::Outside(v) = self.envelope.recheck_latest(&o, swing_limit) {
                    return Err(ResetRefusal::Outside(v));
                }
            }
            Verdict::Outside(v) => return Err(ResetRefusal::Outside(v)),
        }
        if !within(o.v_m_per_s.abs(), 0.0, limits.max_speed_m_per_s) {
            return Err(ResetRefusal::NotAtRest(
                "speed",
                o.v_m_per_s,
                limits.max_speed_m_per_s,
            ));
        }
        self.state = LatchState::Recovering;
        self.recovery = Some(Recovery {
            since: o.seq,
            max_swing_rad: swing_limit,
            at_rest_since: None,
        });
        Ok(())
    }

    /// The tick the recovery under way began at, and its swing limit, rad.
    pub fn recovery(&self) -> Option<(u64, f64)> {
        self.recovery.map(|r| (r.since, r.max_swing_rad))
    }

    /// Recoveries that ended armed.
    pub fn recoveries(&self) -> u64 {
        self.recoveries
    }

    /// Ticks the eq. (15) check failed in warn mode, and the latest such violation.
    pub fn warnings(&self) -> (u64, Option<Violation>) {
        (self.warnings, self.last_warning)
    }

    /// An operator e-stop: trips at once, whatever the state.
    pub fn estop(&mut self) {
        self.recovery = None;
        if matches!(self.state, LatchState::Armed | LatchState::Recovering) {
            self.trip(TripCause::EStop);
        } else {
            self.state = LatchState::Tripped(TripCause::EStop);
        }
    }

    /// An operator reset: armed if the latest observation is inside the envelope and at
    /// rest; otherwise refused, saying why. Resetting an armed latch is accepted; so is
    /// resetting a recovering one at rest (it arms at once).
    pub fn reset(&mut self) -> Result<(), ResetRefusal> {
        let Some((o, verdict)) = self.last else {
            return Err(ResetRefusal::NoObservation);
        };
        if let Verdict::Outside(v) = verdict {
            return Err(ResetRefusal::Outside(v));
        }
        self.at_rest(&o)?;
        if self.recovery.take().is_some() {
            self.recoveries += 1;
        }
        self.arm(&o);
        Ok(())
    }

    /// The current state.
    pub fn state(&self) -> LatchState {
        self.state
    }

    /// Trips since start-up (the start-up latch not counted).
    pub fn trips(&self) -> u64 {
        self.trips
    }

    /// The latest trip since start-up and the tick it happened at (the tick of the
    /// latest observation; 0 before any).
    pub fn last_trip(&self) -> Option<(TripCause, u64)> {
        self.last_trip
    }

    /// The latest observation's verdict.
    pub fn last_verdict(&self) -> Option<Verdict> {
        self.last.map(|(_, v)| v)
    }

    fn trip(&mut self, cause: TripCause) {
        self.state = LatchState::Tripped(cause);
        self.trips += 1;
        self.last_trip = Some((cause, self.last.map_or(0, |(o, _)| o.seq)));
    }
}
