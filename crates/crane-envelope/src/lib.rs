//! The safety envelope the supervisor checks on every tick, pure: it
//! knows nothing of channels, threads or files. The supervisor process feeds it one
//! [`Observation`] per sensor sample and publishes the [`Verdict`].
//!
//! Every check is written as "the value is inside its range", so a NaN fails it. The
//! checks, in the order they are made (the first that fails names the verdict):
//!
//! 1. every measured value is finite;
//! 2. the sensor samples are fresh: `seq` never goes back (an I/O restart), advances by
//!    at most `max_sensor_gap_ticks`, the timestamps advance, and (real time) they are
//!    at most `max_sensor_interval_ns` apart (an I/O stall);
//! 3. no hardware stop input is active (e-stop button, limit switch, drive alarm, as
//!    the I/O process reports them: it has already stopped the crane, the supervisor
//!    latches the trip so that releasing the button does not re-arm);
//! 4. once the controller has answered, its newest command answers a recent tick (at
//!    most `max_command_age_ticks` old). Before its first answer nothing is checked
//!    here: the I/O process applies no force without a command;
//! 5. `|theta| <= max_swing_rad`;
//! 6. `|x4| = |g theta_dot / cos^2 theta| < x4_margin * sqrt(g^3 / l)` (the paper's
//!    eq. 17 bound, with a margin);
//! 7. the trolley is within the rail limits;
//! 8. it approaches a rail end no faster than it can stop: `v^2 / (2 a_max)` is less than
//!    the distance left in the direction of motion;
//! 9. `|u| <= max_force_n` for the commanded and the applied force.
//!
//! Optionally (off by default) the [`Latch`] also holds an armed crane to the paper's
//! prescribed-performance envelope of eq. (15) from each new set-point on
//! ([`Transient`]): a violation is then counted as a warning, or trips.
//!
//! After a trip the latch re-arms by an operator's reset once the crane is at rest, or,
//! on an undamped rig where the payload would swing on for minutes, by a supervised
//! recovery ([`Latch::recover`]): force is allowed again under tighter limits
//! ([`RecoveryLimits`]) while the controller holds the trolley and damps the swing, with
//! the whole envelope still checked, and the latch arms by itself once the crane has
//! been at rest for a while.

// Every check is `!(inside)` on purpose: the negated comparison is what makes NaN fail.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub use crane_metrics::PerformanceEnvelope;
use std::fmt;

/// The limits of the envelope.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Largest allowed swing angle, rad.
    pub max_swing_rad: f64,
    /// Fraction of the eq. (17) bound `sqrt(g^3/l)` that `|x4|` must stay below, `(0, 1]`.
    pub x4_margin: f64,
    /// Gravity, m/s^2 (for `x4` and its bound).
    pub gravity_m_per_s2: f64,
    /// Rope length, m (for the bound).
    pub rope_length_m: f64,
    /// The trolley's allowed travel: `rail_min_m <= x <= rail_max_m`.
    pub rail_min_m: f64,
    /// See `rail_min_m`.
    pub rail_max_m: f64,
    /// The deceleration the trolley can be stopped with, m/s^2 (for the stopping check).
    pub stop_deceleration_m_per_s2: f64,
    /// Largest allowed force, N.
    pub max_force_n: f64,
    /// Largest allowed step of `seq` between two sensor samples (1 = no gap allowed).
    pub max_sensor_gap_ticks: u64,
    /// Real time: the largest allowed time between two sensor samples' stamps, ns (the
    /// I/O process stalled); not checked on samples flagged lockstep.
    pub max_sensor_interval_ns: u64,
    /// Oldest command accepted: the command must answer a tick `k - age` with
    /// `age <= max_command_age_ticks`.
    pub max_command_age_ticks: u64,
}

impl Limits {
    /// The eq. (17) bound on `|x4|`, `sqrt(g^3 / l)`, times the margin.
    pub fn x4_limit(&self) -> f64 {
        self.x4_margin * (self.gravity_m_per_s2.powi(3) / self.rope_length_m).sqrt()
    }
}

/// What the supervisor knows at tick `seq`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation {
    /// The sensor sample's tick.
    pub seq: u64,
    /// Its CLOCK_MONOTONIC stamp, ns.
    pub stamp_ns: u64,
    /// The I/O process runs on the wall clock (not lockstep): the time between stamps
    /// is checked.
    pub wall_clock: bool,
    /// Trolley position, m.
    pub x_m: f64,
    /// Trolley velocity, m/s.
    pub v_m_per_s: f64,
    /// Swing angle, rad.
    pub theta_rad: f64,
    /// Swing rate, rad/s.
    pub omega_rad_per_s: f64,
    /// The force applied over the previous tick, N.
    pub applied_force_n: f64,
    /// The newest command seen: `(answers_tick, force_n)`; `None` if there is none.
    pub command: Option<(u64, f64)>,
    /// Non-zero while a hardware stop input is active: the e-stop button, a limit
    /// switch or a drive alarm (the I/O process's sensor flags, as it reports them).
    pub hardware_stop: u32,
}

/// Which check a verdict is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Check {
    /// A measured value is NaN or infinite (the value is the field's index: x, v, theta,
    /// theta-dot, applied force, commanded force).
    NonFinite,
    /// `seq` jumped by more than allowed.
    SensorGap,
    /// The timestamp did not advance.
    SensorClock,
    /// The controller's newest command is too old.
    CommandStale,
    /// A hardware stop input is active (the value is the sensor flags).
    HardwareStop,
    /// `|theta|` too large.
    Swing,
    /// `|x4|` at or beyond its bound.
    X4,
    /// Beyond the low rail limit.
    RailLow,
    /// Beyond the high rail limit.
    RailHigh,
    /// Too fast toward a rail end to stop before it.
    StoppingDistance,
    /// A force beyond the limit.
    Force,
    /// `|x - x_d|` beyond the eq. (15) bound (optional check).
    Eq15Position,
    /// `|theta|` beyond the eq. (15) bound (optional check).
    Eq15Swing,
    /// `seq` went back: the I/O process restarted (the value is the new `seq`, the
    /// limit the last one before it).
    SensorRestart,
    /// Two sensor samples further apart in time than allowed: the I/O process stalled
    /// (value and limit in ms).
    SensorStall,
    /// Recovering: a force beyond the recovery's limit.
    RecoveryForce,
    /// Recovering: the trolley faster than the recovery's limit.
    RecoverySpeed,
}

impl Check {
    /// A stable number for the `reason` field of the supervisor sample (0 = armed).
    pub fn code(self) -> u32 {
        match self {
            Check::NonFinite => 1,
            Check::SensorGap => 2,
            Check::SensorClock => 3,
            Check::CommandStale => 4,
            Check::Swing => 5,
            Check::X4 => 6,
            Check::RailLow => 7,
            Check::RailHigh => 8,
            Check::StoppingDistance => 9,
            Check::Force => 10,
            Check::HardwareStop => 11,
            Check::Eq15Position => 12,
            Check::Eq15Swing => 13,
            Check::SensorRestart => 14,
            Check::SensorStall => 15,
            Check::RecoveryForce => 16,
            Check::RecoverySpeed => 17,
        }
    }

    /// The check of a `reason` code.
    pub fn from_code(code: u32) -> Option<Check> {
        ALL.iter().copied().find(|c| c.code() == code)
    }

    /// Its name, as printed.
    pub fn name(self) -> &'static str {
        match self {
            Check::NonFinite => "non-finite value",
            Check::SensorGap => "sensor samples missing",
            Check::SensorClock => "sensor clock not advancing",
            Check::CommandStale => "command stale",
            Check::Swing => "swing angle",
            Check::X4 => "x4 bound (eq. 17)",
            Check::RailLow => "rail low limit",
            Check::RailHigh => "rail high limit",
            Check::StoppingDistance => "stopping distance to the rail end",
            Check::Force => "force limit",
            Check::HardwareStop => "hardware stop input",
            Check::Eq15Position => "eq. (15) position bound",
            Check::Eq15Swing => "eq. (15) swing bound",
            Check::SensorRestart => "I/O process restarted",
            Check::SensorStall => "I/O process stalled",
            Check::RecoveryForce => "force limit of the recovery",
            Check::RecoverySpeed => "speed limit of the recovery",
        }
    }
}

/// Every check.
pub const ALL: [Check; 17] = [
    Check::NonFinite,
    Check::SensorRestart,
    Check::SensorGap,
    Check::SensorClock,
    Check::SensorStall,
    Check::HardwareStop,
    Check::CommandStale,
    Check::Swing,
    Check::X4,
    Check::RailLow,
    Check::RailHigh,
    Check::StoppingDistance,
    Check::Force,
    Check::Eq15Position,
    Check::Eq15Swing,
    Check::RecoveryForce,
    Check::RecoverySpeed,
];

/// A failed check: which, the offending value and the limit it broke.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Violation {
    /// The check.
    pub check: Check,
    /// The value found.
    pub value: f64,
    /// The limit.
    pub limit: f64,
}

impl fmt::Display for Violation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}: value {} outside limit {}",
            self.check.name(),
            self.value,
            self.limit
        )
    }
}

/// The outcome of one tick's checks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Verdict {
    /// Every check passed.
    Inside,
    /// The first check that failed.
    Outside(Violation),
}

/// The envelope with the little it remembers between ticks (the previous sample).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Envelope {
    limits: Limits,
    /// `(seq, stamp)` of the latest sample checked, and of the one before it.
    previous: Option<(u64, u64)>,
    earlier: Option<(u64, u64)>,
}

/// `lo <= v <= hi`, false for NaN.
#[inline]
fn within(v: f64, lo: f64, hi: f64) -> bool {
    v >= lo && v <= hi
}

impl Envelope {
    /// An envelope with these limits and no history.
    pub fn new(limits: Limits) -> Self {
        Envelope {
            limits,
            previous: None,
            earlier: None,
        }
    }

    /// The limits.
    pub fn limits(&self) -> &Limits {
        &self.limits
    }

    /// Check one tick. Allocation-free; the first failing check is returned.
    pub fn check(&mut self, o: &Observation) -> Verdict {
        self.check_with_swing_limit(o, self.limits.max_swing_rad)
    }

    /// [`Envelope::check`] with `max_swing_rad` in place of the limit's (a recovery that
    /// began with the payload swinging wider).
    pub fn check_with_swing_limit(&mut self, o: &Observation, max_swing_rad: f64) -> Verdict {
        let previous = self.previous.replace((o.seq, o.stamp_ns));
        self.earlier = previous;
        match self.first_violation(o, previous, max_swing_rad) {
            Some(v) => Verdict::Outside(v),
            None => Verdict::Inside,
        }
    }

    /// The verdict the latest sample checked, `o`, would have had with `max_swing_rad`
    /// as the swing limit (nothing remembered changes).
    pub fn recheck_latest(&self, o: &Observation, max_swing_rad: f64) -> Verdict {
        match self.first_violation(o, self.earlier, max_swing_rad) {
            Some(v) => Verdict::Outside(v),
            None => Verdict::Inside,
        }
    }

    /// The swing amplitude the payload's state `(theta, theta_dot)` has as a free
    /// pendulum, rad: the angle where its energy `g l (1 - cos theta) + (l theta_dot)^2 / 2`
    /// would be all potential. `pi` for a state that would go over the top; NaN in,
    /// NaN out.
    pub fn swing_amplitude_rad(&self, theta_rad: f64, omega_rad_per_s: f64) -> f64 {
        let l = &self.limits;
        let cos_amplitude = theta_rad.cos()
            - l.rope_length_m * omega_rad_per_s * omega_rad_per_s / (2.0 * l.gravity_m_per_s2);
        cos_amplitude.clamp(-1.0, 1.0).acos()
    }

    fn first_violation(
        &self,
        o: &Observation,
        previous: Option<(u64, u64)>,
        max_swing_rad: f64,
    ) -> Option<Violation> {
        let l = &self.limits;
        let out = |check, value, limit| {
            Some(Violation {
                check,
                value,
                limit,
            })
        };
        let commanded = o.command.map_or(0.0, |(_, f)| f);
        let values = [
            o.x_m,
            o.v_m_per_s,
            o.theta_rad,
            o.omega_rad_per_s,
            o.applied_force_n,
            commanded,
        ];
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return out(Check::NonFinite, i as f64, f64::MAX);
        }
        if let Some((seq, stamp)) = previous {
            if o.seq < seq {
                return out(Check::SensorRestart, o.seq as f64, seq as f64);
            }
            let step = o.seq - seq;
            if !(1..=l.max_sensor_gap_ticks).contains(&step) {
                return out(Check::SensorGap, step as f64, l.max_sensor_gap_ticks as f64);
            }
            if o.stamp_ns <= stamp {
                return out(Check::SensorClock, o.stamp_ns as f64, stamp as f64);
            }
            if o.wall_clock && o.stamp_ns - stamp > l.max_sensor_interval_ns {
                return out(
                    Check::SensorStall,
                    (o.stamp_ns - stamp) as f64 / 1e6,
                    l.max_sensor_interval_ns as f64 / 1e6,
                );
            }
        }
        if o.hardware_stop != 0 {
            return out(Check::HardwareStop, f64::from(o.hardware_stop), 0.0);
        }
        if let Some((answers, _)) = o.command {
            let age = o.seq.checked_sub(answers);
            if age.is_none_or(|a| a > l.max_command_age_ticks) {
                let shown = age.map_or(-1.0, |a| a as f64);
                return out(Check::CommandStale, shown, l.max_command_age_ticks as f64);
            }
        }
        if !within(o.theta_rad.abs(), 0.0, max_swing_rad) {
            return out(Check::Swing, o.theta_rad, max_swing_rad);
        }
        let cos = o.theta_rad.cos();
        let x4 = l.gravity_m_per_s2 * o.omega_rad_per_s / (cos * cos);
        let x4_limit = l.x4_limit();
        if !(x4.abs() < x4_limit) {
            return out(Check::X4, x4, x4_limit);
        }
        if !(o.x_m >= l.rail_min_m) {
            return out(Check::RailLow, o.x_m, l.rail_min_m);
        }
        if !(o.x_m <= l.rail_max_m) {
            return out(Check::RailHigh, o.x_m, l.rail_max_m);
        }
        let stopping = o.v_m_per_s * o.v_m_per_s / (2.0 * l.stop_deceleration_m_per_s2);
        let room = if o.v_m_per_s > 0.0 {
            l.rail_max_m - o.x_m
        } else {
            o.x_m - l.rail_min_m
        };
        if !(stopping < room || o.v_m_per_s == 0.0) {
            return out(Check::StoppingDistance, stopping, room);
        }
        for force in [o.applied_force_n, commanded] {
            if !within(force.abs(), 0.0, l.max_force_n) {
                return out(Check::Force, force, l.max_force_n);
            }
        }
        None
    }
}

/// What the latch does with the eq. (15) check.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Eq15Mode {
    /// Not checked (the default).
    #[default]
    Off,
    /// A violation is counted and reported, nothing more.
    Warn,
    /// A violation trips, like any other check.
    Trip,
}

/// The prescribed-performance envelope of the paper's eq. (15) as a check, timed from
/// the latest set-point:
/// `|x - x_d| <= (x0' - beta_x) e^(-alpha t) + beta_x` and
/// `|theta| <= (theta0 - beta_theta) e^(-alpha t) + beta_theta`, where `t` counts from
/// the tick the set-point was taken (or the latch was reset) and
/// `x0' = max(x0, |x - x_d|)` at that tick, so that a move longer than the paper's `x0`
/// starts inside its bound. Before the first set-point nothing is checked.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transient {
    bounds: PerformanceEnvelope,
    period_s: f64,
    target: Option<f64>,
    /// The tick the clock starts from, and the bounds scaled to the move.
    start: Option<(u64, PerformanceEnvelope)>,
}

impl Transient {
    /// The check with `bounds`, at a tick of `period_s`.
    pub fn new(bounds: PerformanceEnvelope, period_s: f64) -> Self {
        Transient {
            bounds,
            period_s,
            target: None,
            start: None,
        }
    }

    /// A set-point `target_m` taken at tick `seq`, the trolley at `x_m`: the clock
    /// restarts.
    pub fn set_target(&mut self, seq: u64, target_m: f64, x_m: f64) {
        self.target = Some(target_m);
        self.restart(seq, x_m);
    }

    /// Restart the clock at tick `seq` toward the current target, the trolley at `x_m`.
    pub fn restart(&mut self, seq: u64, x_m: f64) {
        if let Some(target) = self.target {
            let mut b = self.bounds;
            // Written so that a NaN position keeps the configured x0.
            if (x_m - target).abs() > b.x0_m {
                b.x0_m = (x_m - target).abs();
            }
            self.start = Some((seq, b));
        }
    }

    /// The first eq. (15) bound `o` breaks, if any.
    pub fn check(&self, o: &Observation) -> Option<Violation> {
        let (target, (start, b)) = (self.target?, self.start?);
        let t_s = o.seq.saturating_sub(start) as f64 * self.period_s;
        let x_bound = b.x_bound_m(t_s);
        if !((o.x_m - target).abs() <= x_bound) {
            return Some(Violation {
                check: Check::Eq15Position,
                value: o.x_m - target,
                limit: x_bound,
            });
        }
        let th_bound = b.theta_bound_rad(t_s);
        if !(o.theta_rad.abs() <= th_bound) {
            return Some(Violation {
                check: Check::Eq15Swing,
                value: o.theta_rad,
                limit: th_bound,
            });
        }
        None
    }
}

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

/// The restricted mode of a supervised recovery.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecoveryLimits {
    /// `|u|` at most this while recovering (applied and commanded), N.
    pub max_force_n: f64,
    /// `|x_dot|` at most this while recovering, m/s; a recovery is only begun below it.
    pub max_speed_m_per_s: f64,
    /// Ticks in a row at rest (the [`ResetLimits`]) after which the latch arms.
    pub settle_ticks: u64,
    /// Added to the swing amplitude a recovery begins with, when that is beyond the
    /// envelope's swing limit (the swing limit of the recovery), rad.
    pub swing_margin_rad: f64,
}

/// Ticks after a recovery begins whose commands are not held to its force limit (only
/// the applied force is): the controller learns of the recovery from the verdict of the
/// tick it began at, and answers the next sample with the recovery law.
pub const COMMAND_GRACE_TICKS: u64 = 3;

/// A recovery under way.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Recovery {
    /// The tick it began at.
    since: u64,
    /// The swing limit while it lasts: the envelope's, or the amplitude it began with
    /// plus the margin if that is more.
    max_swing_rad: f64,
    /// The first tick of the current run of ticks at rest.
    at_rest_since: Option<u64>,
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
            .map_or(self.envelope.limits.max_swing_rad, |r| r.max_swing_rad);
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
        let max_swing = self.envelope.limits.max_swing_rad;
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

#[cfg(test)]
mod tests;
