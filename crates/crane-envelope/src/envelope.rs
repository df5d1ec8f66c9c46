//! The per-tick checks: the limits, what the supervisor observes, and the envelope
//! with the little it remembers between ticks.

use crate::{Check, Verdict, Violation};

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

    /// The paper's `x4 = g theta_dot / cos^2 theta` (eq. 17's left side), m/s^3, from the
    /// swing angle and rate.
    pub fn x4(&self, theta_rad: f64, omega_rad_per_s: f64) -> f64 {
        let cos = theta_rad.cos();
        self.gravity_m_per_s2 * omega_rad_per_s / (cos * cos)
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
pub(crate) fn within(v: f64, lo: f64, hi: f64) -> bool {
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
        let x4 = l.x4(o.theta_rad, o.omega_rad_per_s);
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
