//! The codes on the wire, typed: the supervisor's state, what an operator request asks
//! for, which process a status or request is about, and why the supervisor tripped or
//! refused a reset. Samples carry them as `u32` (a fixed layout, recorded as it is in
//! run files); everything else uses these enums, decoded once at the boundary with
//! `TryFrom<u32>` (a code this build does not know is an error that says so, never a
//! guess).

use std::fmt;

/// A code on the wire that is not one of its enum's.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("unknown {what} code {code}")]
pub struct UnknownCode {
    /// Which enum (`"supervisor state"`, `"request kind"`, ...).
    pub what: &'static str,
    /// The code received.
    pub code: u32,
}

/// Writes an enum with its wire codes, `code()`, `TryFrom<u32>` and `ALL`.
macro_rules! wire_enum {
    (
        $(#[$meta:meta])*
        $name:ident, $what:literal {
            $( $(#[$vmeta:meta])* $variant:ident = $code:literal ),+ $(,)?
        }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        #[repr(u32)]
        pub enum $name {
            $( $(#[$vmeta])* $variant = $code ),+
        }

        impl $name {
            /// Every value, in code order.
            pub const ALL: &'static [$name] = &[$($name::$variant),+];

            /// The code on the wire.
            pub const fn code(self) -> u32 {
                self as u32
            }
        }

        impl TryFrom<u32> for $name {
            type Error = UnknownCode;
            fn try_from(code: u32) -> Result<Self, UnknownCode> {
                match code {
                    $( $code => Ok($name::$variant), )+
                    _ => Err(UnknownCode { what: $what, code }),
                }
            }
        }
    };
}

wire_enum! {
    /// The supervisor's state ([`crate::SupervisorSample::state`]).
    SupervisorState, "supervisor state" {
        /// Safe state: no force may be applied.
        Tripped = 0,
        /// Force may be applied.
        Armed = 1,
        /// A supervised recovery (`cranectl reset --recover`): force may be applied
        /// within `supervisor.recovery_max_force_n` while the crane is brought to rest;
        /// armed by itself once at rest.
        Recovering = 2,
    }
}

impl SupervisorState {
    /// Its name, as operators read it.
    pub fn name(self) -> &'static str {
        match self {
            SupervisorState::Tripped => "tripped",
            SupervisorState::Armed => "armed",
            SupervisorState::Recovering => "recovering",
        }
    }

    /// Force may be applied (within the recovery's limit while recovering).
    pub fn permits_force(self) -> bool {
        self != SupervisorState::Tripped
    }
}

impl fmt::Display for SupervisorState {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

wire_enum! {
    /// What an operator request asks for ([`crate::RequestSample::kind`]).
    RequestKind, "request kind" {
        /// Lockstep: begin ticking.
        Start = 1,
        /// Stop the process cleanly (zero force, then exit).
        Stop = 2,
        /// Trip the supervisor at once.
        Estop = 3,
        /// Re-arm the supervisor if the state allows.
        Reset = 4,
        /// Publish a [`crate::StatusSample`] with the timing percentiles.
        Report = 5,
        /// Begin a supervised recovery from a trip (`cranectl reset --recover`).
        Recover = 6,
    }
}

wire_enum! {
    /// What an operator asked for, as [`crate::ActionSample::kind`] records it.
    ActionKind, "action kind" {
        /// A new target (`cranectl move`, `cranectl run`'s set-point).
        Move = 1,
        /// `cranectl estop`.
        Estop = 2,
        /// `cranectl reset`.
        Reset = 3,
        /// `cranectl reset --recover`.
        Recover = 4,
        /// A stop request.
        Stop = 5,
    }
}

impl ActionKind {
    /// Its name, as the exports and reports write it.
    pub fn name(self) -> &'static str {
        match self {
            ActionKind::Move => "move",
            ActionKind::Estop => "estop",
            ActionKind::Reset => "reset",
            ActionKind::Recover => "recover",
            ActionKind::Stop => "stop",
        }
    }
}

wire_enum! {
    /// What came of an operator's action ([`crate::ActionSample::outcome`]).
    Outcome, "outcome" {
        /// Taken (a move that waits for the supervisor to arm is taken too: the
        /// sample's `state` says so).
        Accepted = 1,
        /// Refused: the sample's `reason`, `value` and `limit` say why.
        Refused = 2,
    }
}

impl Outcome {
    /// Its name, as the exports and reports write it.
    pub fn name(self) -> &'static str {
        match self {
            Outcome::Accepted => "accepted",
            Outcome::Refused => "refused",
        }
    }
}

impl RequestKind {
    /// Its name, as the exports and reports write it.
    pub fn name(self) -> &'static str {
        match self {
            RequestKind::Start => "start",
            RequestKind::Stop => "stop",
            RequestKind::Estop => "estop",
            RequestKind::Reset => "reset",
            RequestKind::Report => "report",
            RequestKind::Recover => "recover",
        }
    }

    /// The operator action it is, if it is one (start and report are not).
    pub fn action(self) -> Option<ActionKind> {
        match self {
            RequestKind::Stop => Some(ActionKind::Stop),
            RequestKind::Estop => Some(ActionKind::Estop),
            RequestKind::Reset => Some(ActionKind::Reset),
            RequestKind::Recover => Some(ActionKind::Recover),
            RequestKind::Start | RequestKind::Report => None,
        }
    }
}

wire_enum! {
    /// Which process a status belongs to or a request is for
    /// ([`crate::StatusSample::process`], [`crate::RequestSample::target_process`],
    /// where 0 means every process).
    ProcessKind, "process kind" {
        /// `crane-sim`.
        Simulator = 1,
        /// `crane-controller`.
        Controller = 2,
        /// `crane-supervisor`.
        Supervisor = 3,
        /// `crane-gts400`.
        Gts400 = 4,
        /// `crane-logger`.
        Logger = 5,
        /// `crane-bridge` (the Foxglove live view).
        Bridge = 6,
    }
}

impl ProcessKind {
    /// The binary's name.
    pub fn binary(self) -> &'static str {
        match self {
            ProcessKind::Simulator => "crane-sim",
            ProcessKind::Controller => "crane-controller",
            ProcessKind::Supervisor => "crane-supervisor",
            ProcessKind::Gts400 => "crane-gts400",
            ProcessKind::Logger => "crane-logger",
            ProcessKind::Bridge => "crane-bridge",
        }
    }

    /// Whether it is an I/O process (owns the tick and the actuator).
    pub fn is_io(self) -> bool {
        matches!(self, ProcessKind::Simulator | ProcessKind::Gts400)
    }
}

impl fmt::Display for ProcessKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.binary())
    }
}

/// Why the supervisor is tripped ([`crate::SupervisorSample::reason`], `last_reason`)
/// or refused a reset (`refusal`). Codes 1 to 99 are the envelope's checks
/// (`crane_envelope::Check::code`), whose value and limit the sample carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Reason {
    /// Nothing (armed and never tripped; no refusal): code 0.
    None,
    /// An envelope check failed: its code, 1 to 99.
    Check(u32),
    /// Just started: the latch must be armed by an operator's reset (100).
    StartUp,
    /// An operator's e-stop, `cranectl estop` (101).
    EStop,
    /// Refusal: the trolley still moves; value: speed, m/s (200).
    NotAtRestSpeed,
    /// Refusal: the payload still swings; value: angle, rad (201).
    NotAtRestSwing,
    /// Refusal: the payload still swings; value: rate, rad/s (202).
    NotAtRestSwingRate,
    /// Refusal: no sensor sample seen yet (203).
    NoObservation,
    /// Refusal: a recovery asked of a supervisor without one (204).
    NoRecovery,
}

impl Reason {
    /// The code on the wire.
    pub const fn code(self) -> u32 {
        match self {
            Reason::None => 0,
            Reason::Check(code) => code,
            Reason::StartUp => 100,
            Reason::EStop => 101,
            Reason::NotAtRestSpeed => 200,
            Reason::NotAtRestSwing => 201,
            Reason::NotAtRestSwingRate => 202,
            Reason::NoObservation => 203,
            Reason::NoRecovery => 204,
        }
    }

    /// A refusal because the crane is not at rest yet (which waiting may cure).
    pub fn is_not_at_rest(self) -> bool {
        matches!(
            self,
            Reason::NotAtRestSpeed | Reason::NotAtRestSwing | Reason::NotAtRestSwingRate
        )
    }
}

impl TryFrom<u32> for Reason {
    type Error = UnknownCode;
    fn try_from(code: u32) -> Result<Self, UnknownCode> {
        Ok(match code {
            0 => Reason::None,
            1..=99 => Reason::Check(code),
            100 => Reason::StartUp,
            101 => Reason::EStop,
            200 => Reason::NotAtRestSpeed,
            201 => Reason::NotAtRestSwing,
            202 => Reason::NotAtRestSwingRate,
            203 => Reason::NoObservation,
            204 => Reason::NoRecovery,
            _ => {
                return Err(UnknownCode {
                    what: "reason",
                    code,
                });
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_code_decodes_to_itself_and_unknown_codes_are_errors() {
        for s in SupervisorState::ALL {
            assert_eq!(SupervisorState::try_from(s.code()), Ok(*s));
        }
        for k in RequestKind::ALL {
            assert_eq!(RequestKind::try_from(k.code()), Ok(*k));
        }
        for p in ProcessKind::ALL {
            assert_eq!(ProcessKind::try_from(p.code()), Ok(*p));
        }
        for a in ActionKind::ALL {
            assert_eq!(ActionKind::try_from(a.code()), Ok(*a));
        }
        for o in Outcome::ALL {
            assert_eq!(Outcome::try_from(o.code()), Ok(*o));
        }
        assert!(ActionKind::try_from(0).is_err());
        for code in [0, 1, 17, 99, 100, 101, 200, 201, 202, 203, 204] {
            assert_eq!(Reason::try_from(code).map(Reason::code), Ok(code));
        }
        assert_eq!(
            SupervisorState::try_from(7).unwrap_err().to_string(),
            "unknown supervisor state code 7"
        );
        assert!(RequestKind::try_from(0).is_err());
        assert_eq!(ProcessKind::try_from(6), Ok(ProcessKind::Bridge));
        assert!(ProcessKind::try_from(7).is_err());
        assert!(Reason::try_from(150).is_err());
    }
}
