//! The fixed-size samples on the channels.
//!
//! Every sample is `#[repr(C)]`, `Copy`, made of fixed-width integers and `f64` only,
//! and carries `seq` (the tick number of the sensor sample it belongs to) and a
//! CLOCK_MONOTONIC timestamp in nanoseconds. iceoryx2 matches a service's payload type
//! by its type name, size and alignment: the names carry a version (`.v1`), and a change
//! of layout must bump it, so a process built from older code is refused at connection
//! instead of misreading the bytes. The size assertions at the bottom of this file make
//! an accidental layout change a compile error.

use crate::protocol::{
    ActionKind, Outcome, ProcessKind, Reason, RequestKind, SupervisorState, UnknownCode,
};
use bytemuck::{Pod, Zeroable};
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
    /// The output was in its safe state over the previous tick (zero force, servo
    /// disabled): the supervisor's verdict was tripped, missing or stale, or a hardware
    /// stop input was active.
    pub const SAFE_STATE: u32 = 1 << 8;
    /// The plant moves on the wall clock between reads (a board): the plant time
    /// between two samples is the difference of their `stamp_ns`, however late a tick
    /// was. Without it (crane-sim) the plant advances one period per tick.
    /// [`super::SensorSample::periods_since`].
    pub const WALL_CLOCK_PLANT: u32 = 1 << 9;
    /// The inputs that stop the crane in the I/O process itself, in the tick they are
    /// read: the e-stop input, the limit switches and the drive alarm.
    pub const HARDWARE_STOP: u32 = ESTOP_INPUT | LIMIT_POSITIVE | LIMIT_NEGATIVE | DRIVE_ALARM;
}

/// Bits of [`CommandSample::flags`].
pub mod command_flags {
    /// The law asked for more than the force limit.
    pub const SATURATED: u32 = 1 << 0;
    /// The law produced NaN or infinity (the force was replaced by 0).
    pub const NON_FINITE: u32 = 1 << 1;
    /// The state left the domain of the adaptive law's transforms.
    pub const ENVELOPE_LOST: u32 = 1 << 2;
    /// The controller has no set-point from an operator yet and holds its first position,
    /// or holds where the crane was re-armed after a trip.
    pub const HOLDING: u32 = 1 << 3;
    /// A supervised recovery: the recovery law holds the position and damps the swing,
    /// its force within the recovery's limit.
    pub const RECOVERING: u32 = 1 << 4;
    /// The law that answered (the recovery law when `RECOVERING`, else the configured
    /// one) was started afresh before this step: on entering a recovery, and on the
    /// first armed tick after a trip or a recovery (so `cranectl replay` does the same).
    pub const LAW_RESET: u32 = 1 << 5;
}

/// [`SensorSample::applied_command_seq`] when no command was applied.
pub const NO_COMMAND: u64 = u64::MAX;

/// `sensor`: what the I/O process measured at tick `seq`. Published every tick.
///
/// Version 2 added the stage stamps (`woke_ns` and the previous tick's `prev_*_ns`)
/// after the fields of version 1, which a run file of version 1 holds as 128-byte
/// records (`crane-runs` reads both; the stamps read as 0, "not stamped").
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Pod, Zeroable)]
#[type_name("crane_rt::SensorSample.v2")]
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
    /// CLOCK_MONOTONIC when the I/O process woke for this tick, ns.
    pub woke_ns: u64,
    /// The previous tick's stages, ns (0: not stamped, as in a sample of version 1
    /// or the first tick): when its sample's publish and notification returned,
    pub prev_notified_ns: u64,
    /// when the I/O process had both its command and its verdict (0: the wait ended
    /// without one of them),
    pub prev_answered_ns: u64,
    /// and when its force was put out.
    pub prev_applied_ns: u64,
}

impl SensorSample {
    /// Control periods of plant time from `previous` to this sample, for a law whose
    /// clock must follow the plant's: the `seq` step, or, when the plant moves on the
    /// wall clock ([`sensor_flags::WALL_CLOCK_PLANT`]), the stamps' difference rounded
    /// to whole periods if that is more (a tick that a stall made 4 ms late comes 4
    /// periods after its predecessor, although its `seq` is one more).
    pub fn periods_since(&self, previous: &SensorSample, period_ns: u64) -> u64 {
        let by_seq = self.seq.saturating_sub(previous.seq);
        if self.flags & sensor_flags::WALL_CLOCK_PLANT == 0 || period_ns == 0 {
            return by_seq;
        }
        let elapsed_ns = self.stamp_ns.saturating_sub(previous.stamp_ns);
        by_seq.max((elapsed_ns + period_ns / 2) / period_ns)
    }
}

/// `command`: the controller's answer to `sensor[seq]`.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Pod, Zeroable)]
#[type_name("crane_rt::CommandSample.v2")]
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
    /// CLOCK_MONOTONIC when the controller woke for the sample it answers, ns (0 in a
    /// sample of version 1, which lacked it).
    pub woke_ns: u64,
}

/// [`SupervisorSample::trip_seq`] when there was no trip.
pub const NO_TICK: u64 = u64::MAX;

/// `supervisor`: the verdict on `sensor[seq]`, and the latch's history for operators.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Pod, Zeroable)]
#[type_name("crane_rt::SupervisorSample.v3")]
#[repr(C)]
pub struct SupervisorSample {
    /// The sensor tick judged.
    pub seq: u64,
    /// CLOCK_MONOTONIC when it was published, ns.
    pub stamp_ns: u64,
    /// [`SupervisorState`] code.
    pub state: u32,
    /// Tripped: why ([`Reason`] code); armed or recovering: 0.
    pub reason: u32,
    /// The offending value of the current trip (0 for start-up and e-stop).
    pub value: f64,
    /// The limit it broke.
    pub limit: f64,
    /// Trips since start-up (the start-up latch not counted).
    pub trips: u64,
    /// The tick of the latest trip ([`NO_TICK`]: none).
    pub trip_seq: u64,
    /// The latest trip's reason, kept after a reset.
    pub last_reason: u32,
    /// The latest refused reset's reason (0: none refused).
    pub refusal: u32,
    /// The latest trip's value.
    pub last_value: f64,
    /// The latest trip's limit.
    pub last_limit: f64,
    /// The latest refused reset's value.
    pub refusal_value: f64,
    /// The latest refused reset's limit.
    pub refusal_limit: f64,
    /// Resets and recoveries accepted.
    pub resets: u32,
    /// Resets refused.
    pub refusals: u32,
    /// This tick's own verdict, armed or not: 0 inside, else the failing check's code.
    pub verdict: u32,
    /// Operator e-stops received.
    pub estops: u32,
    /// Ticks the optional eq. (15) check failed in warn mode.
    pub warnings: u32,
    /// The latest such failure's check code (0: none).
    pub warning: u32,
    /// CLOCK_MONOTONIC when the supervisor woke to judge, ns (0 in a sample of
    /// version 2, which lacked it).
    pub woke_ns: u64,
    /// The stamp of the sensor sample `seq`, ns (a verdict sent for an e-stop alone
    /// repeats the newest one judged).
    pub sensor_stamp_ns: u64,
}

impl SupervisorSample {
    /// The state.
    pub fn state(&self) -> Result<SupervisorState, UnknownCode> {
        SupervisorState::try_from(self.state)
    }

    /// Force may be applied: armed, or recovering (an unknown state may not).
    pub fn permits_force(&self) -> bool {
        self.state().is_ok_and(SupervisorState::permits_force)
    }

    /// Why it is tripped ([`Reason::None`] when it is not).
    pub fn reason(&self) -> Result<Reason, UnknownCode> {
        Reason::try_from(self.reason)
    }

    /// The latest refused reset's reason ([`Reason::None`]: none refused).
    pub fn refusal(&self) -> Result<Reason, UnknownCode> {
        Reason::try_from(self.refusal)
    }
}

/// `setpoint`: a target position from an operator.
///
/// Version 2 added `sender_pid` (and `reserved`) after the fields of version 1, which a
/// run file of version 1 holds as 24-byte records (`crane-runs` reads both).
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Pod, Zeroable)]
#[type_name("crane_rt::SetpointSample.v2")]
#[repr(C)]
pub struct SetpointSample {
    /// Counter of the publisher.
    pub seq: u64,
    /// CLOCK_MONOTONIC when it was published, ns.
    pub stamp_ns: u64,
    /// Target trolley position, m.
    pub target_m: f64,
    /// The process id of the sender (0: not known, a record of version 1).
    pub sender_pid: u32,
    /// Zero.
    pub reserved: u32,
}

impl SetpointSample {
    /// A set-point to `target_m` from this process, stamped `stamp_ns`.
    pub fn new(target_m: f64, stamp_ns: u64) -> Self {
        SetpointSample {
            seq: 0,
            stamp_ns,
            target_m,
            sender_pid: std::process::id(),
            reserved: 0,
        }
    }
}

/// Operator requests from `cranectl`.
///
/// Version 2 added `sender_pid` (and `reserved`) after the fields of version 1, as in
/// [`SetpointSample`].
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Pod, Zeroable)]
#[type_name("crane_rt::RequestSample.v2")]
#[repr(C)]
pub struct RequestSample {
    /// Counter of the publisher.
    pub seq: u64,
    /// CLOCK_MONOTONIC when it was published, ns.
    pub stamp_ns: u64,
    /// [`RequestKind`] code.
    pub kind: u32,
    /// The [`ProcessKind`] code of the process it is for; 0 = every process.
    pub target_process: u32,
    /// The process id of the sender (0: not known, a record of version 1).
    pub sender_pid: u32,
    /// Zero.
    pub reserved: u32,
}

impl RequestSample {
    /// A request of `kind` for `target` (`None`: every process) from this process,
    /// stamped `stamp_ns`.
    pub fn new(kind: RequestKind, target: Option<ProcessKind>, stamp_ns: u64) -> Self {
        RequestSample {
            seq: 0,
            stamp_ns,
            kind: kind.code(),
            target_process: target.map_or(0, ProcessKind::code),
            sender_pid: std::process::id(),
            reserved: 0,
        }
    }

    /// What it asks for.
    pub fn kind(&self) -> Result<RequestKind, UnknownCode> {
        RequestKind::try_from(self.kind)
    }

    /// Whether it is for a process of kind `me` (for it, or for every process).
    pub fn is_for(&self, me: ProcessKind) -> bool {
        self.target_process == 0 || self.target_process == me.code()
    }
}

/// `logged`: how far a logger has drained the sensor channel, published after each of
/// its drains. A lockstep simulator paces itself by it, so that it never runs further
/// ahead of a live logger than the logger's buffer holds (docs/run-file.md, "Lockstep
/// keeps its logger"); on the wall clock nothing waits for it.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Pod, Zeroable)]
#[type_name("crane_rt::LoggedSample.v1")]
#[repr(C)]
pub struct LoggedSample {
    /// The logger's process id (one entry per logger in the pacing).
    pub pid: u32,
    /// Reserved, zero.
    pub reserved: u32,
    /// The newest sensor `seq` it has taken out of its buffer.
    pub sensor_seq: u64,
    /// CLOCK_MONOTONIC when it was published, ns.
    pub stamp_ns: u64,
}

/// [`ActionSample::state`] when the answering process knew no supervisor state.
pub const NO_STATE: u32 = u32::MAX;

/// `action`: what a process did with an operator's set-point or request, published by
/// the process that acted on it (the controller for a set-point; the supervisor for an
/// e-stop, a reset, a recovery or a stop). The sender's own sample lives in the
/// sender's memory and is gone when a short-lived `cranectl move` exits; this one is
/// published by a process that lives on, so the logger cannot miss it, and it says
/// who sent what and what came of it.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Pod, Zeroable)]
#[type_name("crane_rt::ActionSample.v1")]
#[repr(C)]
pub struct ActionSample {
    /// Counter of the answering process.
    pub seq: u64,
    /// CLOCK_MONOTONIC when it acted, ns.
    pub stamp_ns: u64,
    /// The `seq` of the set-point or request answered (its publisher's counter).
    pub request_seq: u64,
    /// The `stamp_ns` of the set-point or request answered.
    pub request_stamp_ns: u64,
    /// The sensor tick it took effect at ([`NO_TICK`]: none seen yet).
    pub tick: u64,
    /// A move's target, m (0 for the other kinds).
    pub target_m: f64,
    /// Refused: the offending value (as the reason's unit says).
    pub value: f64,
    /// Refused: the limit it broke.
    pub limit: f64,
    /// The sender's process id (0: not known).
    pub sender_pid: u32,
    /// [`ActionKind`] code.
    pub kind: u32,
    /// [`ProcessKind`] code of the process that answered.
    pub by: u32,
    /// [`Outcome`] code.
    pub outcome: u32,
    /// Refused: why ([`Reason`] code); accepted: 0.
    pub reason: u32,
    /// The supervisor's [`SupervisorState`] code after it ([`NO_STATE`]: unknown).
    pub state: u32,
}

impl ActionSample {
    /// `by`'s acceptance of a `kind` sent by `sender_pid` as its sample `request_seq`
    /// stamped `request_stamp_ns`; no tick, no state, not yet numbered or stamped.
    pub fn accepted(
        kind: ActionKind,
        by: ProcessKind,
        sender_pid: u32,
        request_seq: u64,
        request_stamp_ns: u64,
    ) -> Self {
        ActionSample {
            seq: 0,
            stamp_ns: 0,
            request_seq,
            request_stamp_ns,
            tick: NO_TICK,
            target_m: 0.0,
            value: 0.0,
            limit: 0.0,
            sender_pid,
            kind: kind.code(),
            by: by.code(),
            outcome: Outcome::Accepted.code(),
            reason: Reason::None.code(),
            state: NO_STATE,
        }
    }

    /// The acceptance of the request `q` (of the action `kind`) by `by`.
    pub fn of_request(q: &RequestSample, kind: ActionKind, by: ProcessKind) -> Self {
        Self::accepted(kind, by, q.sender_pid, q.seq, q.stamp_ns)
    }

    /// The same, refused: `reason`, the offending `value` and the `limit` it broke.
    pub fn refused(self, reason: Reason, value: f64, limit: f64) -> Self {
        ActionSample {
            outcome: Outcome::Refused.code(),
            reason: reason.code(),
            value,
            limit,
            ..self
        }
    }

    /// What was asked.
    pub fn kind(&self) -> Result<ActionKind, UnknownCode> {
        ActionKind::try_from(self.kind)
    }

    /// Who answered.
    pub fn by(&self) -> Result<ProcessKind, UnknownCode> {
        ProcessKind::try_from(self.by)
    }

    /// What came of it.
    pub fn outcome(&self) -> Result<Outcome, UnknownCode> {
        Outcome::try_from(self.outcome)
    }

    /// Why it was refused ([`Reason::None`] when accepted).
    pub fn reason(&self) -> Result<Reason, UnknownCode> {
        Reason::try_from(self.reason)
    }

    /// The supervisor's state after it, if known.
    pub fn state(&self) -> Option<SupervisorState> {
        SupervisorState::try_from(self.state).ok()
    }

    /// Whether it answers the set-point `s`.
    pub fn answers_setpoint(&self, s: &SetpointSample) -> bool {
        self.kind == ActionKind::Move.code()
            && self.sender_pid == s.sender_pid
            && self.request_stamp_ns == s.stamp_ns
    }

    /// Whether it answers the request `q`.
    pub fn answers_request(&self, q: &RequestSample) -> bool {
        self.sender_pid == q.sender_pid && self.request_stamp_ns == q.stamp_ns
    }
}

/// Percentiles of a timing distribution, ns.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend, Pod, Zeroable, Serialize, Deserialize,
)]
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
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Pod, Zeroable)]
#[type_name("crane_rt::StatusSample.v1")]
#[repr(C)]
pub struct StatusSample {
    /// [`ProcessKind`] code.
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

impl StatusSample {
    /// Whose status it is.
    pub fn process(&self) -> Result<ProcessKind, UnknownCode> {
        ProcessKind::try_from(self.process)
    }
}

// A layout change must bump the `.vN` of the type name: these fail to compile first.
const _: () = assert!(size_of::<SensorSample>() == 160);
const _: () = assert!(size_of::<CommandSample>() == 160);
const _: () = assert!(size_of::<SupervisorSample>() == 136);
const _: () = assert!(size_of::<SetpointSample>() == 32);
const _: () = assert!(size_of::<RequestSample>() == 32);
const _: () = assert!(size_of::<ActionSample>() == 88);
const _: () = assert!(size_of::<PercentilesNs>() == 40);
const _: () = assert!(size_of::<StatusSample>() == 168);
const _: () = assert!(size_of::<LoggedSample>() == 24);
const _: () = assert!(align_of::<SensorSample>() == 8);

#[cfg(test)]
mod tests {
    use super::*;

    fn at(seq: u64, stamp_ns: u64, flags: u32) -> SensorSample {
        SensorSample {
            seq,
            stamp_ns,
            flags,
            ..SensorSample::default()
        }
    }

    #[test]
    fn a_board_stall_counts_the_wall_clock_periods_and_a_simulator_stall_does_not() {
        const MS: u64 = 1_000_000;
        let wall = sensor_flags::WALL_CLOCK_PLANT;
        // On time, a little early or late: one period.
        assert_eq!(
            at(41, 41_300_000, wall).periods_since(&at(40, 40 * MS, wall), MS),
            1
        );
        assert_eq!(
            at(41, 40_600_000, wall).periods_since(&at(40, 40 * MS, wall), MS),
            1
        );
        // A tick 4 ms late on a board: four periods of plant time, one seq.
        assert_eq!(
            at(41, 44 * MS, wall).periods_since(&at(40, 40 * MS, wall), MS),
            4
        );
        // The same stall in crane-sim: its plant waited for the tick.
        assert_eq!(at(41, 44 * MS, 0).periods_since(&at(40, 40 * MS, 0), MS), 1);
        // Samples the reader missed count, whatever the stamps say.
        assert_eq!(
            at(45, 41 * MS, wall).periods_since(&at(40, 40 * MS, wall), MS),
            5
        );
        assert_eq!(at(45, 41 * MS, 0).periods_since(&at(40, 40 * MS, 0), MS), 5);
        // A stamp that went backwards (a restarted process) or a zero period: the seq.
        assert_eq!(at(41, 0, wall).periods_since(&at(40, 40 * MS, wall), MS), 1);
        assert_eq!(
            at(41, 44 * MS, wall).periods_since(&at(40, 40 * MS, wall), 0),
            1
        );
    }
}
