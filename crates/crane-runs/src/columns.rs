//! The column names a tick's values have wherever crane-rt writes them as CSV: the
//! trajectory of `cranectl sim --csv` and `run --csv` ([`crate::trajectory`]) and the
//! tables of `cranectl export` ([`crate::export`]) use these, so one analysis script
//! reads both. The measured (or estimated) state and the true one are named as such;
//! every name carries its unit (docs/run-file.md, "Export files").

/// The tick: the sensor sample's `seq`.
pub const SEQ: &str = "seq";
/// Seconds from the start of the run (export) or of the simulation (trajectory).
pub const T_S: &str = "t_s";
/// Trolley position as the encoder measured it, m.
pub const X_MEASURED_M: &str = "x_measured_m";
/// Trolley velocity as estimated from the encoder, m/s.
pub const V_ESTIMATED_M_PER_S: &str = "v_estimated_m_per_s";
/// Swing angle as the angle encoder measured it, rad.
pub const THETA_MEASURED_RAD: &str = "theta_measured_rad";
/// Swing rate as estimated from the angle encoder, rad/s.
pub const OMEGA_ESTIMATED_RAD_PER_S: &str = "omega_estimated_rad_per_s";
/// True trolley position (simulation only), m.
pub const X_TRUE_M: &str = "x_true_m";
/// True trolley velocity (simulation only), m/s.
pub const V_TRUE_M_PER_S: &str = "v_true_m_per_s";
/// True swing angle (simulation only), rad.
pub const THETA_TRUE_RAD: &str = "theta_true_rad";
/// True swing rate (simulation only), rad/s.
pub const OMEGA_TRUE_RAD_PER_S: &str = "omega_true_rad_per_s";
/// The force the controller commanded (limited), N.
pub const FORCE_N: &str = "force_n";
/// What the law asked for before the limit, N.
pub const RAW_FORCE_N: &str = "raw_force_n";
/// The law asked for more than the limit (`true`/`false`).
pub const SATURATED: &str = "saturated";
/// The friction feed-forward part of the force, N.
pub const FEEDFORWARD_N: &str = "feedforward_n";
/// The sliding variable `s` (SMC; planned-tracking's weighted tracking error).
pub const SLIDING_SURFACE: &str = "sliding_surface";
