//! The supervisor's reason codes in words and the units an operator reads.

use crane_envelope::Check;
use crane_ipc::{Reason, sensor_flags};

/// A reason code with its value and limit, in words and the units an operator reads.
pub fn reason_text(code: u32, value: f64, limit: f64) -> String {
    let deg = f64::to_degrees;
    match Reason::try_from(code) {
        Err(_) => format!("unknown reason {code} (value {value}, limit {limit})"),
        Ok(Reason::None) => "none".into(),
        Ok(Reason::StartUp) => "start-up: armed by an operator's reset only".into(),
        Ok(Reason::EStop) => "operator e-stop".into(),
        Ok(Reason::NotAtRestSpeed) => {
            format!("not at rest: trolley speed {value:.4} m/s above {limit} m/s")
        }
        Ok(Reason::NotAtRestSwing) => format!(
            "not at rest: swing {:.3} deg above {:.3} deg",
            deg(value),
            deg(limit)
        ),
        Ok(Reason::NotAtRestSwingRate) => format!(
            "not at rest: swing rate {:.3} deg/s above {:.3} deg/s",
            deg(value),
            deg(limit)
        ),
        Ok(Reason::NoObservation) => "no sensor sample seen yet".into(),
        Ok(Reason::NoRecovery) => "this supervisor has no recovery".into(),
        Ok(Reason::Check(code)) => match Check::from_code(code) {
            Some(check) => check_text(check, value, limit),
            None => format!("unknown reason {code} (value {value}, limit {limit})"),
        },
    }
}

fn check_text(check: Check, value: f64, limit: f64) -> String {
    let name = check.name();
    match check {
        Check::NonFinite => {
            const FIELDS: [&str; 6] = [
                "x",
                "x_dot",
                "theta",
                "theta_dot",
                "applied force",
                "commanded force",
            ];
            let field = FIELDS.get(value as usize).copied().unwrap_or("?");
            format!("{name}: {field} is NaN or infinite")
        }
        Check::Swing => format!(
            "{name}: {:.3} deg beyond {:.3} deg",
            value.to_degrees(),
            limit.to_degrees()
        ),
        Check::X4 => format!(
            "{name}: |x4| = {:.4} m/s^3 at or beyond {limit:.4}",
            value.abs()
        ),
        Check::RailLow | Check::RailHigh => format!("{name}: x = {value:.4} m beyond {limit} m"),
        Check::StoppingDistance => {
            format!("{name}: needs {value:.4} m to stop, {limit:.4} m left to the rail end")
        }
        Check::Force => format!("{name}: {value:.3} N beyond {limit} N"),
        Check::Eq15Position => format!("{name}: x - x_d = {value:.4} m beyond {limit:.4} m"),
        Check::Eq15Swing => format!(
            "{name}: {:.3} deg beyond {:.3} deg",
            value.to_degrees(),
            limit.to_degrees()
        ),
        Check::HardwareStop => {
            let flags = value as u32;
            let mut inputs = Vec::new();
            for (bit, what) in [
                (sensor_flags::ESTOP_INPUT, "e-stop input"),
                (sensor_flags::LIMIT_POSITIVE, "positive limit switch"),
                (sensor_flags::LIMIT_NEGATIVE, "negative limit switch"),
                (sensor_flags::DRIVE_ALARM, "drive alarm"),
            ] {
                if flags & bit != 0 {
                    inputs.push(what);
                }
            }
            format!("{name}: {}", inputs.join(", "))
        }
        Check::CommandStale => {
            format!("{name}: the newest command is {value} ticks old, limit {limit}")
        }
        Check::SensorGap => format!("{name}: seq stepped by {value}, limit {limit}"),
        Check::SensorClock => format!("{name}: stamp {value} ns not after {limit} ns"),
        Check::SensorRestart => {
            format!("{name}: seq went back to {value} after {limit} (a new plant lifetime)")
        }
        Check::SensorStall => {
            format!("{name}: {value:.1} ms between two sensor samples, limit {limit:.0} ms")
        }
        Check::RecoveryForce => format!("{name}: {value:.3} N beyond {limit} N"),
        Check::RecoverySpeed => format!("{name}: {value:.4} m/s beyond {limit} m/s"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reasons_read_in_the_operators_units() {
        let swing = Check::Swing.code();
        assert_eq!(
            reason_text(swing, 12f64.to_radians(), 10f64.to_radians()),
            "swing angle: 12.000 deg beyond 10.000 deg"
        );
        assert_eq!(
            reason_text(Check::NonFinite.code(), 2.0, f64::MAX),
            "non-finite value: theta is NaN or infinite"
        );
        assert_eq!(
            reason_text(
                Check::HardwareStop.code(),
                f64::from(sensor_flags::ESTOP_INPUT),
                0.0
            ),
            "hardware stop input: e-stop input"
        );
        assert!(reason_text(Reason::NotAtRestSwing.code(), 0.02, 0.01).contains("deg above"));
        for code in crane_envelope::ALL.map(Check::code) {
            assert!(
                !reason_text(code, 1.0, 2.0).starts_with("unknown"),
                "{code}"
            );
        }
    }
}
