//! The TOML schema, field for field as in `config/sim.toml`.
//!
//! These types only describe the file; [`crate::Config`] is what the rest of the
//! system uses, built from them by validation.
//!
//! A key is its Rust field's name: no `serde(rename)` on a field. The checker takes the
//! path in an error message from the field it reads (`at!`, `field_path!` in
//! `checked/checker.rs`), so renaming a field here renames it in every message, and a
//! field that is gone does not compile there.

use serde::{Deserialize, Serialize};

/// The whole file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct RawConfig {
    pub plant: RawPlant,
    pub simulation: RawSimulation,
    pub sensors: RawSensors,
    pub control: RawControl,
    pub metrics: RawMetrics,
    pub runtime: RawRuntime,
    pub supervisor: RawSupervisor,
    pub logger: RawLogger,
    pub gts400: RawGts400,
    #[serde(default)]
    pub faults: RawFaults,
}

/// `[gts400]`: the board.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct RawGts400 {
    pub library: String,
    pub channel: i64,
    pub param: i64,
    pub board_config: String,
    pub axis: i64,
    pub dac: i64,
    pub position_encoder: i64,
    pub angle_encoder: i64,
    pub position_sign: i64,
    pub angle_sign: i64,
    pub newton_per_volt: f64,
    pub max_volts: f64,
    pub zero_encoders_at_start: bool,
    pub servo_enable_output: i64,
    pub brake_output: i64,
}

/// `[logger]`: the run files.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct RawLogger {
    pub dir: String,
    pub flush_interval_ms: i64,
    pub min_free_mib: i64,
    pub compression: String,
    pub compression_level: i64,
}

/// Rigid-body parameters of a crane (the plant, or the controller's model of it).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct RawCrane {
    pub trolley_mass_kg: f64,
    pub payload_mass_kg: f64,
    pub rope_length_m: f64,
    pub gravity_m_per_s2: f64,
}

/// `[plant]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct RawPlant {
    pub trolley_mass_kg: f64,
    pub payload_mass_kg: f64,
    pub rope_length_m: f64,
    pub gravity_m_per_s2: f64,
    pub pivot_damping_n_m_s_per_rad: f64,
    pub friction: RawFriction,
    pub initial: RawInitial,
    pub disturbance: RawDisturbance,
}

/// Eq. (3) friction parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct RawFriction {
    pub coulomb_n: f64,
    pub coulomb_velocity_m_per_s: f64,
    pub quadratic_n_s2_per_m2: f64,
}

/// `[plant.initial]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct RawInitial {
    pub position_m: f64,
    pub velocity_m_per_s: f64,
    pub angle_rad: f64,
    pub angular_rate_rad_per_s: f64,
}

/// `[plant.disturbance]`, selected by `kind`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
#[allow(missing_docs)]
pub enum RawDisturbance {
    None,
    TrolleyPulse {
        start_s: f64,
        duration_s: f64,
        force_n: f64,
    },
    PayloadKick {
        time_s: f64,
        delta_omega_rad_per_s: f64,
    },
    Sinusoid {
        start_s: f64,
        amplitude_n: f64,
        frequency_hz: f64,
        phase_rad: f64,
    },
}

/// `[simulation]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct RawSimulation {
    pub rk4_substeps: i64,
    pub safe_state_brake_n: f64,
    pub limit_switches_m: [f64; 2],
}

/// `[sensors]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct RawSensors {
    pub ideal: bool,
    pub position_counts_per_m: f64,
    pub angle_counts_per_rad: f64,
    pub position_noise_std_m: f64,
    pub angle_noise_std_rad: f64,
    pub noise_seed: i64,
    pub velocity_filter_tau_s: f64,
    pub angular_rate_filter_tau_s: f64,
}

/// `[control]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct RawControl {
    pub controller: String,
    pub period_s: f64,
    pub max_force_n: f64,
    pub target_m: f64,
    pub friction_feedforward: bool,
    pub model: RawCrane,
    pub identified_friction: RawFriction,
    pub lqr: RawLqr,
    pub smc: RawSmc,
    pub adaptive: RawAdaptive,
    pub planner: RawPlanner,
    pub tracking: RawTracking,
    pub recovery: RawRecoveryLaw,
}

/// `[control.recovery]`: the law of a supervised recovery (an LQR design).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct RawRecoveryLaw {
    pub q_diag: [f64; 4],
    pub r: f64,
}

/// `[control.planner]`: the swing-limited path of `planned-tracking`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct RawPlanner {
    pub max_swing_deg: f64,
    pub swing_margin_deg: f64,
    pub max_speed_m_per_s: f64,
    pub ramp_s: f64,
    pub max_force_n: f64,
    pub recovery_swing_deg: f64,
}

/// `[control.tracking]`: the tracking law, observer and funnel of `planned-tracking`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct RawTracking {
    pub poles_rad_per_s: [f64; 4],
    pub trolley_observer_rad_per_s: f64,
    pub swing_observer_rad_per_s: f64,
    pub swing_observer_fast_rad_per_s: f64,
    pub swing_observer_fast_above_deg: f64,
    pub mass_adaptation: f64,
    pub friction_adaptation: f64,
    pub funnel_start_m: f64,
    pub funnel_end_m: f64,
    pub funnel_rate_per_s: f64,
    pub replan_swing_error_deg: f64,
    pub replan_position_error_m: f64,
    pub replan_delay_s: f64,
    pub replan_holdoff_s: f64,
}

/// `[control.adaptive]`: the paper's adaptive law.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct RawAdaptive {
    pub k: [f64; 4],
    pub kd: f64,
    pub ktheta: f64,
    pub kp: f64,
    pub filter_eps_s: [f64; 3],
    pub chi_rate_per_s: f64,
    pub kappa0: f64,
    pub kappa_inf: f64,
    pub kappa_rate_per_s: f64,
    pub s1: [f64; 2],
    pub s2: [f64; 2],
    pub x4_fraction: f64,
    pub theta_hat0: f64,
    pub d_hat0: f64,
    pub p_hat0: f64,
    pub filter_start: String,
}

/// `[control.lqr]`: either `q_diag` and `r`, or `gain`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct RawLqr {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub q_diag: Option<[f64; 4]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub r: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gain: Option<[f64; 4]>,
}

/// `[control.smc]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct RawSmc {
    pub lambda11: f64,
    pub lambda21: f64,
    pub alpha21: f64,
    pub ks: f64,
    pub tanh_gain: f64,
}

/// `[metrics]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct RawMetrics {
    pub position_tolerance_m: f64,
    pub settle_swing_deg: f64,
    pub eq15_alpha_per_s: f64,
    pub eq15_x0_m: f64,
    pub eq15_beta_x_m: f64,
    pub eq15_theta0_deg: f64,
    pub eq15_beta_theta_deg: f64,
}

/// `[runtime]`: the processes, their channels and their tick.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct RawRuntime {
    pub service_prefix: String,
    pub staleness_ticks: i64,
    pub verdict_staleness_ticks: i64,
    pub max_answer_age_ms: i64,
    pub max_tick_lateness_ms: i64,
    pub command_budget_us: i64,
    pub answer_spin_us: i64,
    pub lockstep_timeout_ms: i64,
    pub controller_wake: String,
    pub io_process: String,
    pub poll_offset_us: i64,
    pub iceoryx2_config: String,
    pub io: RawRealtime,
    pub controller: RawRealtime,
    pub supervisor: RawRealtime,
}

/// `[runtime.io]`, `[runtime.controller]`, `[runtime.supervisor]`: how a process's tick
/// thread is scheduled.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct RawRealtime {
    pub priority: i64,
    pub require_realtime: bool,
    pub lock_memory: bool,
    pub prefault_stack_kib: i64,
    pub pm_qos: bool,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cpu: Option<i64>,
}

/// `[supervisor]`: the safety envelope.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct RawSupervisor {
    pub max_swing_deg: f64,
    pub x4_margin: f64,
    pub rail_min_m: f64,
    pub rail_max_m: f64,
    pub stop_deceleration_m_per_s2: f64,
    pub max_sensor_gap_ticks: i64,
    pub max_sensor_interval_ms: i64,
    pub max_command_age_ticks: i64,
    pub reset_max_speed_m_per_s: f64,
    pub reset_max_swing_deg: f64,
    pub reset_max_swing_rate_deg_per_s: f64,
    pub recovery_max_force_n: f64,
    pub recovery_max_speed_m_per_s: f64,
    pub recovery_settle_ms: i64,
    pub recovery_swing_margin_deg: f64,
    pub eq15: String,
}

/// `[faults]`: fault injection in the simulator (absent keys: no fault).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct RawFaults {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nan_angle_at_tick: Option<i64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub estop_input_from_tick: Option<i64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub estop_input_ticks: Option<i64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub invert_force_from_tick: Option<i64>,
}
