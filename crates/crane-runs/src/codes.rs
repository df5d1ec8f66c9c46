//! The codes and bit sets of the samples as the short names an export writes in its
//! cells (`armed`, `e-stop`, `truth_valid|lockstep`): one name per code, stable, with no
//! spaces, so a table can be filtered on them. "None" (reason 0, no flag set) is the
//! empty string: an empty cell.

use crane_envelope::Check;
use crane_ipc::{
    ActionKind, Outcome, ProcessKind, Reason, RequestKind, SupervisorState, command_flags,
    sensor_flags,
};
use std::borrow::Cow;

/// The name of a code this build does not know: `unknown-<code>`, never a guess.
fn unknown(code: u32) -> Cow<'static, str> {
    Cow::Owned(format!("unknown-{code}"))
}

/// A supervisor state: `tripped`, `armed`, `recovering`.
pub fn state(code: u32) -> Cow<'static, str> {
    SupervisorState::try_from(code).map_or_else(|_| unknown(code), |s| Cow::Borrowed(s.name()))
}

/// A reason code (a trip's, a refusal's, a verdict's or a warning's): the envelope
/// check's name for codes 1 to 99 (`swing-angle`, `rail-high-limit`, ...), else
/// `start-up`, `e-stop`, `not-at-rest-speed`, `not-at-rest-swing`,
/// `not-at-rest-swing-rate`, `no-observation`, `no-recovery`; empty for 0 (none).
pub fn reason(code: u32) -> Cow<'static, str> {
    let name = match Reason::try_from(code) {
        Err(_) => return unknown(code),
        Ok(Reason::None) => "",
        Ok(Reason::Check(c)) => match Check::from_code(c) {
            Some(check) => check_name(check),
            None => return unknown(code),
        },
        Ok(Reason::StartUp) => "start-up",
        Ok(Reason::EStop) => "e-stop",
        Ok(Reason::NotAtRestSpeed) => "not-at-rest-speed",
        Ok(Reason::NotAtRestSwing) => "not-at-rest-swing",
        Ok(Reason::NotAtRestSwingRate) => "not-at-rest-swing-rate",
        Ok(Reason::NoObservation) => "no-observation",
        Ok(Reason::NoRecovery) => "no-recovery",
    };
    Cow::Borrowed(name)
}

/// An envelope check's name in a cell: its [`Check::name`] in kebab case.
fn check_name(check: Check) -> &'static str {
    match check {
        Check::NonFinite => "non-finite-value",
        Check::SensorGap => "sensor-samples-missing",
        Check::SensorClock => "sensor-clock-not-advancing",
        Check::CommandStale => "command-stale",
        Check::Swing => "swing-angle",
        Check::X4 => "x4-bound",
        Check::RailLow => "rail-low-limit",
        Check::RailHigh => "rail-high-limit",
        Check::StoppingDistance => "stopping-distance",
        Check::Force => "force-limit",
        Check::HardwareStop => "hardware-stop-input",
        Check::Eq15Position => "eq15-position-bound",
        Check::Eq15Swing => "eq15-swing-bound",
        Check::SensorRestart => "io-process-restarted",
        Check::SensorStall => "io-process-stalled",
        Check::RecoveryForce => "recovery-force-limit",
        Check::RecoverySpeed => "recovery-speed-limit",
    }
}

/// An operator request's kind: `start`, `stop`, `estop`, `reset`, `report`, `recover`.
pub fn request_kind(code: u32) -> Cow<'static, str> {
    RequestKind::try_from(code).map_or_else(|_| unknown(code), |k| Cow::Borrowed(k.name()))
}

/// An operator action's kind: `move`, `estop`, `reset`, `recover`, `stop`.
pub fn action_kind(code: u32) -> Cow<'static, str> {
    ActionKind::try_from(code).map_or_else(|_| unknown(code), |k| Cow::Borrowed(k.name()))
}

/// What came of an operator action: `accepted` or `refused`.
pub fn outcome(code: u32) -> Cow<'static, str> {
    Outcome::try_from(code).map_or_else(|_| unknown(code), |o| Cow::Borrowed(o.name()))
}

/// A process kind: its binary's name (`crane-sim`, `crane-controller`, ...).
pub fn process(code: u32) -> Cow<'static, str> {
    ProcessKind::try_from(code).map_or_else(|_| unknown(code), |p| Cow::Borrowed(p.binary()))
}

/// A request's target process: its binary's name, or `all` for 0 (every process).
pub fn target_process(code: u32) -> Cow<'static, str> {
    if code == 0 {
        Cow::Borrowed("all")
    } else {
        process(code)
    }
}

/// A scheduling policy code: `other` (SCHED_OTHER) or `fifo` (SCHED_FIFO).
pub fn policy(code: u32) -> Cow<'static, str> {
    match code {
        crane_ipc::policy::OTHER => Cow::Borrowed("other"),
        crane_ipc::policy::FIFO => Cow::Borrowed("fifo"),
        _ => unknown(code),
    }
}

/// The bits of [`crane_ipc::SensorSample::flags`], by name.
pub const SENSOR_FLAGS: [(u32, &str); 10] = [
    (sensor_flags::TRUTH_VALID, "truth_valid"),
    (sensor_flags::LIMIT_POSITIVE, "limit_positive"),
    (sensor_flags::LIMIT_NEGATIVE, "limit_negative"),
    (sensor_flags::DRIVE_ALARM, "drive_alarm"),
    (sensor_flags::ESTOP_INPUT, "estop_input"),
    (sensor_flags::FORCE_HELD_ZERO, "force_held_zero"),
    (sensor_flags::LOCKSTEP, "lockstep"),
    (sensor_flags::FINAL, "final"),
    (sensor_flags::SAFE_STATE, "safe_state"),
    (sensor_flags::WALL_CLOCK_PLANT, "wall_clock_plant"),
];

/// The bits of [`crane_ipc::CommandSample::flags`], by name.
pub const COMMAND_FLAGS: [(u32, &str); 6] = [
    (command_flags::SATURATED, "saturated"),
    (command_flags::NON_FINITE, "non_finite"),
    (command_flags::ENVELOPE_LOST, "envelope_lost"),
    (command_flags::HOLDING, "holding"),
    (command_flags::RECOVERING, "recovering"),
    (command_flags::LAW_RESET, "law_reset"),
];

/// The bits set in `flags`, by the names of `known`, joined with `|`
/// (`truth_valid|lockstep`); a bit without a name as `bit<n>`; empty when none is set.
pub fn flags(flags: u32, known: &[(u32, &str)]) -> String {
    let mut out = String::new();
    for bit in 0..32 {
        let mask = 1u32 << bit;
        if flags & mask == 0 {
            continue;
        }
        if !out.is_empty() {
            out.push('|');
        }
        match known.iter().find(|(m, _)| *m == mask) {
            Some((_, name)) => out.push_str(name),
            None => out.push_str(&format!("bit{bit}")),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_read_as_names_and_none_as_an_empty_cell() {
        assert_eq!(state(SupervisorState::Armed.code()), "armed");
        assert_eq!(state(9), "unknown-9");
        assert_eq!(reason(0), "");
        assert_eq!(reason(Reason::EStop.code()), "e-stop");
        assert_eq!(reason(Check::Swing.code()), "swing-angle");
        assert_eq!(reason(150), "unknown-150");
        for check in crane_envelope::ALL {
            let name = reason(check.code());
            assert!(
                !name.is_empty() && !name.contains(' ') && !name.starts_with("unknown"),
                "{name}"
            );
        }
        assert_eq!(request_kind(RequestKind::Reset.code()), "reset");
        assert_eq!(target_process(0), "all");
        assert_eq!(
            target_process(ProcessKind::Controller.code()),
            "crane-controller"
        );
        assert_eq!(policy(crane_ipc::policy::FIFO), "fifo");
        assert_eq!(
            flags(
                sensor_flags::TRUTH_VALID | sensor_flags::LOCKSTEP,
                &SENSOR_FLAGS
            ),
            "truth_valid|lockstep"
        );
        assert_eq!(flags(0, &SENSOR_FLAGS), "");
        assert_eq!(
            flags(command_flags::HOLDING | 1 << 20, &COMMAND_FLAGS),
            "holding|bit20"
        );
    }
}
