//! The fixed-size samples on the channels.
//!
//! Every sample is `#[repr(C)]`, `Copy`, made of fixed-width integers and `f64` only,
//! and carries `seq` (the tick number of the sensor sample it belongs to) and a
//! CLOCK_MONOTONIC timestamp in nanoseconds. iceoryx2 matches a service's payload type
//! by its type name, size and alignment: the names carry a version (`.v1`), and a change
//! of layout must bump it, so a process built from older code is refused at connection
//! instead of misreading the bytes. The size assertions at the bottom of this file make
//! an accidental layout change a compile error.

use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// Bits of [`SensorSample::flags`].
pub mod sensor_flags {
    /// `truth` holds the true state (simulation only).
    pub const TRUTH_VALID: u32 = 1 << 0;
    /// The positive rail-end limit switch is active.
    pub const LIMIT_POSITIVE: u32 = 1 << 1;
    /// The negative rail-end limit switch is active.
    pub const LIMIT_NEGATIVE: u32 = 1 << 2;
    /// The servo drive reports an alarm.
    pub const DRIVE_ALARM: u32 = 1 << 3;
    /// The hardware e-stop input is active.
    pub const ESTOP_INPUT: u32 = 1 << 4;
    /// The force of the previous tick was held at zero (no fresh command).
    pub const FORCE_HELD_ZERO: u32 = 1 << 5;
    /// The I/O process runs in lockstep (simulation) rather than on the wall clock.
    pub const LOCKSTEP: u32 = 1 << 6;
    /// The closing sample of a run: the state after the last tick and that tick's
    /// force; no command is waited for.
    pub const FINAL: u32 = 1 << 7;
}

/// Bits of [`CommandSample::flags`].
pub mod command_flags {
    /// The law asked for more than the force limit.
    pub const SATURATED: u32 = 1 << 0;
    /// The law produced NaN or infinity (the force was replaced by 0).
    pub const NON_FINITE: u32 = 1 << 1;
    /// The state left the domain of the adaptive law's transforms.
    pub const ENVELOPE_LOST: u32 = 1 << 2;
    /// The controller has no set-point from an operator yet and holds its first position.
    pub const HOLDING: u32 = 1 << 3;
}

/// [`SensorSample::applied_command_seq`] when no command was applied.
pub const NO_COMMAND: u64 = u64::MAX;

/// `sensor`: what the I/O process measured at tick `seq`. Published every tick.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("crane_rt::SensorSample.v1")]
#[repr(C)]
pub struct SensorSample {
    /// Tick number, contiguous from 0 for the life of the I/O process.
    pub seq: u64,
    /// CLOCK_MONOTONIC when the sensors were read, ns.
    pub stamp_ns: u64,
    /// The absolute deadline of this tick, ns (0 in lockstep).
    pub deadline_ns: u64,
    /// Trolley position, m (from the encoder).
    pub x_m: f64,
    /// Trolley velocity, m/s (estimated).
    pub v_m_per_s: f64,
    /// Swing angle, rad (from the angle encoder).
    pub theta_rad: f64,
    /// Swing rate, rad/s (estimated).
    pub omega_rad_per_s: f64,
    /// Raw trolley encoder count.
    pub position_counts: i64,
    /// Raw angle encoder count.
    pub angle_counts: i64,
    /// The force applied over the previous tick (`seq - 1`), N.
    pub applied_force_n: f64,
    /// The `seq` of the command whose force that was ([`NO_COMMAND`] if zero force was
    /// held for want of a fresh command).
    pub applied_command_seq: u64,
    /// Simulation only (flag `TRUTH_VALID`): the true `(x, x_dot, theta, theta_dot)`.
    pub truth: [f64; 4],
    /// [`sensor_flags`].
    pub flags: u32,
    /// Ticks in a row so far without a fresh command (0 when the last one was fresh).
    pub missed_in_a_row: u32,
}

/// `command`: the controller's answer to `sensor[seq]`.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("crane_rt::CommandSample.v1")]
#[repr(C)]
pub struct CommandSample {
    /// The sensor tick this answers.
    pub seq: u64,
    /// CLOCK_MONOTONIC when it was published, ns.
    pub stamp_ns: u64,
    /// `stamp_ns` of the sensor sample it answers, ns.
    pub sensor_stamp_ns: u64,
    /// Force set-point, N (limited, finite).
    pub force_n: f64,
    /// What the law asked for before the limit, N.
    pub raw_force_n: f64,
    /// The target position the law worked to, m.
    pub target_m: f64,
    /// Friction feed-forward part of the force, N.
    pub feedforward_n: f64,
    /// Sliding variable (SMC).
    pub sliding_surface: f64,
    /// Error coordinates (see `crane_control::Diagnostics::errors`).
    pub errors: [f64; 4],
    /// Adaptive estimates (see `crane_control::Diagnostics::estimates`).
    pub estimates: [f64; 5],
    /// Performance function `kappa(t)` (adaptive law).
    pub performance_bound: f64,
    /// Time the control step took, ns.
    pub compute_ns: u32,
    /// [`command_flags`].
    pub flags: u32,
}

/// Supervisor states of [`SupervisorSample::state`].
pub mod supervisor_state {
    /// Safe state: no force may be applied.
    pub const TRIPPED: u32 = 0;
    /// Force may be applied.
    pub const ARMED: u32 = 1;
}

/// `supervisor`: the verdict on `sensor[seq]`.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("crane_rt::SupervisorSample.v1")]
#[repr(C)]
pub struct SupervisorSample {
    /// The sensor tick judged.
    pub seq: u64,
    /// CLOCK_MONOTONIC when it was published, ns.
    pub stamp_ns: u64,
    /// [`supervisor_state`].
    pub state: u32,
    /// Why it tripped (a check code; 0 when armed).
    pub reason: u32,
    /// The offending value.
    pub value: f64,
    /// The limit it broke.
    pub limit: f64,
    /// Trips since start-up.
    pub trips: u64,
}

/// `setpoint`: a target position from an operator.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("crane_rt::SetpointSample.v1")]
#[repr(C)]
pub struct SetpointSample {
    /// Counter of the publisher.
    pub seq: u64,
    /// CLOCK_MONOTONIC when it was published, ns.
    pub stamp_ns: u64,
    /// Target trolley position, m.
    pub target_m: f64,
}

/// What an operator request asks for ([`RequestSample::kind`]).
pub mod request_kind {
    /// Lockstep: begin ticking.
    pub const START: u32 = 1;
    /// Stop the process cleanly (zero force, then exit).
    pub const STOP: u32 = 2;
    /// Trip the supervisor at once.
    pub const ESTOP: u32 = 3;
    /// Re-arm the supervisor if the state allows.
    pub const RESET: u32 = 4;
    /// Publish a [`super::StatusSample`] with the timing percentiles.
    pub const REPORT: u32 = 5;
}

/// Operator requests from `cranectl`.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("crane_rt::RequestSample.v1")]
#[repr(C)]
pub struct RequestSample {
    /// Counter of the publisher.
    pub seq: u64,
    /// CLOCK_MONOTONIC when it was published, ns.
    pub stamp_ns: u64,
    /// [`request_kind`].
    pub kind: u32,
    /// The process kind it is for ([`process_kind`]; 0 = every process).
    pub target_process: u32,
}

/// Which process a status belongs to ([`StatusSample::process`]).
pub mod process_kind {
    /// `crane-sim`.
    pub const SIMULATOR: u32 = 1;
    /// `crane-controller`.
    pub const CONTROLLER: u32 = 2;
    /// `crane-supervisor`.
    pub const SUPERVISOR: u32 = 3;
    /// `crane-gts400`.
    pub const GTS400: u32 = 4;

    /// The binary name of a process kind.
    pub fn name(kind: u32) -> &'static str {
        match kind {
            SIMULATOR => "crane-sim",
            CONTROLLER => "crane-controller",
            SUPERVISOR => "crane-supervisor",
            GTS400 => "crane-gts400",
            _ => "unknown",
        }
    }
}

/// Percentiles of a timing distribution, ns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend, Serialize, Deserialize)]
#[type_name("crane_rt::Percentiles.v1")]
#[repr(C)]
pub struct PercentilesNs {
    /// Number of values recorded.
    pub count: u64,
    /// Median.
    pub p50_ns: u64,
    /// 99th percentile.
    pub p99_ns: u64,
    /// 99.9th percentile.
    pub p999_ns: u64,
    /// Largest value.
    pub max_ns: u64,
}

/// Scheduling policy codes of [`StatusSample::policy`].
pub mod policy {
    /// SCHED_OTHER (no real-time privilege, or not asked for).
    pub const OTHER: u32 = 0;
    /// SCHED_FIFO.
    pub const FIFO: u32 = 1;
}

/// `status`: a process's counters and timing, on request and at shutdown.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("crane_rt::StatusSample.v1")]
#[repr(C)]
pub struct StatusSample {
    /// [`process_kind`].
    pub process: u32,
    /// Its process id.
    pub pid: u32,
    /// CLOCK_MONOTONIC when it was published, ns.
    pub stamp_ns: u64,
    /// Ticks (I/O process) or control steps (controller) so far.
    pub ticks: u64,
    /// Deadlines missed because a tick ran late (I/O process, poll-mode controller).
    pub overruns: u64,
    /// I/O process: ticks with no fresh command (zero force held); controller: sensor
    /// samples lost (gaps in `seq`).
    pub missed: u64,
    /// [`policy`].
    pub policy: u32,
    /// SCHED_FIFO priority obtained (0 under SCHED_OTHER).
    pub priority: u32,
    /// Wake-up lateness after the tick deadline (I/O process) or after the sensor
    /// sample's stamp (controller).
    pub lateness: PercentilesNs,
    /// Work done in one tick.
    pub compute: PercentilesNs,
    /// I/O process: sensor sample stamp to command publication (the controller's
    /// latency as the actuator sees it).
    pub latency: PercentilesNs,
}

// A layout change must bump the `.vN` of the type name: these fail to compile first.
const _: () = assert!(size_of::<SensorSample>() == 128);
const _: () = assert!(size_of::<CommandSample>() == 152);
const _: () = assert!(size_of::<SupervisorSample>() == 48);
const _: () = assert!(size_of::<SetpointSample>() == 24);
const _: () = assert!(size_of::<RequestSample>() == 24);
const _: () = assert!(size_of::<PercentilesNs>() == 40);
const _: () = assert!(size_of::<StatusSample>() == 168);
const _: () = assert!(align_of::<SensorSample>() == 8);
