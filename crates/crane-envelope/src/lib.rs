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

// One module per thing the crate holds, private: callers see the one flat API
// re-exported here, so no path changes with the file layout.
mod check;
mod envelope;
mod latch;
mod recovery;
mod transient;

pub use check::{ALL, Check, Verdict, Violation};
pub use crane_metrics::PerformanceEnvelope;
pub use envelope::{Envelope, Limits, Observation};
pub use latch::{Latch, LatchState, ResetLimits, ResetRefusal, TripCause};
pub use recovery::{COMMAND_GRACE_TICKS, RecoveryLimits};
pub use transient::{Eq15Mode, Transient};

#[cfg(test)]
mod tests;
