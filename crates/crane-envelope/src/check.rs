//! Which check a verdict is about, the violation it found, and the verdict of a tick.

use std::fmt;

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
