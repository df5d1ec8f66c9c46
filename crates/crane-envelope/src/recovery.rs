//! The limits of a supervised recovery, and the state of one under way.

/// The restricted mode of a supervised recovery.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecoveryLimits {
    /// `|u|` at most this while recovering (applied and commanded), N.
    pub max_force_n: f64,
    /// `|x_dot|` at most this while recovering, m/s; a recovery is only begun below it.
    pub max_speed_m_per_s: f64,
    /// Ticks in a row at rest (the [`ResetLimits`](crate::ResetLimits)) after which the latch arms.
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
pub(crate) struct Recovery {
    /// The tick it began at.
    pub(crate) since: u64,
    /// The swing limit while it lasts: the envelope's, or the amplitude it began with
    /// plus the margin if that is more.
    pub(crate) max_swing_rad: f64,
    /// The first tick of the current run of ticks at rest.
    pub(crate) at_rest_since: Option<u64>,
}
