//! The GTS-400 board as the I/O device of `crane-gts400` (docs/rig.md): the same loop,
//! channels, tick and fail-safe rules as the simulator.
//!
//! One tick: one `GT_GetEncPos` for both encoders when they are adjacent (two
//! otherwise) and one `GT_GetSts` for the axis; counts become metres and radians with
//! the configured resolutions (`[sensors]`) and signs, velocities come from the same
//! filtered differentiator the simulator's sensors use, the status bits become the
//! sensor flags (limit switches, drive alarm, e-stop input), and the force becomes a DAC
//! value from `newton_per_volt`, clamped to `max_volts`. The safe state is DAC 0, the
//! axis off, the servo-enable output off and the brake on; leaving it clears the status
//! and enables the axis.

use crane_config::Config;
use crane_gts400::{Gts, GtsError, dac_value, dout, status};
use crane_ipc::sensor_flags;
use crane_plant::State;
use crane_sensing::{Measurement, StateEstimator};
use std::sync::Arc;

use crate::device::{IoDevice, Reading};
use crate::fault::{DeviceFault, FaultKind};

/// The board behind the I/O loop.
#[derive(Debug)]
pub struct GtsDevice {
    gts: Arc<Gts>,
    g: crane_config::Gts400Config,
    counts_per_m: f64,
    counts_per_rad: f64,
    estimator: StateEstimator,
    enabled: bool,
}

impl GtsDevice {
    /// Open the board of `config` (already loaded as `gts`) and bring it into the safe
    /// state: open, load the board configuration if one is set, clear the status, zero
    /// the encoders if configured, DAC 0, axis off, brake on.
    pub fn start(gts: Arc<Gts>, config: &Config) -> Result<GtsDevice, GtsError> {
        let g = config.gts400.clone();
        gts.open(g.channel, g.param)?;
        if let Some(file) = &g.board_config {
            gts.load_config(file)?;
        }
        gts.clr_sts(g.axis, 1)?;
        if g.zero_encoders_at_start {
            gts.set_enc_pos(g.position_encoder, 0)?;
            gts.set_enc_pos(g.angle_encoder, 0)?;
        }
        let s = &config.sensors;
        let mut d = GtsDevice {
            gts,
            g,
            counts_per_m: s.position_counts_per_m,
            counts_per_rad: s.angle_counts_per_rad,
            estimator: StateEstimator::new(
                config.control.period_s,
                s.velocity_filter_tau_s,
                s.angular_rate_filter_tau_s,
            ),
            enabled: true,
        };
        d.safe_state()?;
        Ok(d)
    }

    /// The board.
    pub fn gts(&self) -> &Arc<Gts> {
        &self.gts
    }

    /// Whether the axis is enabled (between an `enable` and a `safe_state`).
    pub fn enabled(&self) -> bool {
        self.enabled
    }

    fn counts(&self) -> Result<(f64, f64), GtsError> {
        let (p, a) = (self.g.position_encoder, self.g.angle_encoder);
        if (p - a).abs() == 1 {
            let mut both = [0.0; 2];
            let first = p.min(a);
            self.gts.enc_pos(first, &mut both)?;
            Ok(if p < a {
                (both[0], both[1])
            } else {
                (both[1], both[0])
            })
        } else {
            let (mut x, mut th) = ([0.0], [0.0]);
            self.gts.enc_pos(p, &mut x)?;
            self.gts.enc_pos(a, &mut th)?;
            Ok((x[0], th[0]))
        }
    }
}

/// The sensor flags of an axis status word.
pub fn flags_of_status(word: i64) -> u32 {
    let mut flags = 0;
    for (bit, flag) in [
        (status::LIMIT_POSITIVE, sensor_flags::LIMIT_POSITIVE),
        (status::LIMIT_NEGATIVE, sensor_flags::LIMIT_NEGATIVE),
        (status::DRIVE_ALARM, sensor_flags::DRIVE_ALARM),
        (status::ESTOP, sensor_flags::ESTOP_INPUT),
    ] {
        if word & bit != 0 {
            flags |= flag;
        }
    }
    flags
}

/// The board's "busy" codes are worth another try on the next tick
/// ([`GtsError::retryable`]); everything else is fatal.
impl DeviceFault for GtsError {
    fn kind(&self) -> FaultKind {
        if self.retryable() {
            FaultKind::Retryable
        } else {
            FaultKind::Fatal
        }
    }
}

impl IoDevice for GtsDevice {
    type Error = GtsError;

    fn read(&mut self) -> Result<Reading, GtsError> {
        let (position_counts, angle_counts) = self.counts()?;
        let mut word = [0i64];
        self.gts.sts(self.g.axis, &mut word)?;
        let x_m = self.g.position_sign * position_counts / self.counts_per_m;
        let theta_rad = self.g.angle_sign * angle_counts / self.counts_per_rad;
        let estimate: State = self.estimator.update(x_m, theta_rad);
        Ok(Reading {
            measurement: Measurement {
                position_counts: position_counts.round() as i64,
                angle_counts: angle_counts.round() as i64,
                estimate,
            },
            truth: None,
            // The trolley moves while the tick thread is late or stalled.
            flags: flags_of_status(word[0]) | sensor_flags::WALL_CLOCK_PLANT,
        })
    }

    fn apply(&mut self, force_n: f64) -> Result<(), GtsError> {
        let volts = (force_n / self.g.newton_per_volt).clamp(-self.g.max_volts, self.g.max_volts);
        self.gts
            .set_dac(self.g.dac, &[dac_value(self.g.position_sign * volts)])
    }

    fn safe_state(&mut self) -> Result<(), GtsError> {
        // Every step is tried even if one fails: the first error is returned.
        let mut result = self.gts.set_dac(self.g.dac, &[0]);
        let mut also = |r: Result<(), GtsError>| {
            if result.is_ok() {
                result = r;
            }
        };
        also(self.gts.axis_off(self.g.axis));
        if let Some(i) = self.g.servo_enable_output {
            // Active-low: 1 is off.
            also(self.gts.set_do_bit(dout::SERVO_ENABLE, i, 1));
        }
        if let Some(i) = self.g.brake_output {
            // Active-low: 0 engages the brake output.
            also(self.gts.set_do_bit(dout::GENERAL, i, 0));
        }
        self.enabled = false;
        result
    }

    fn enable(&mut self) -> Result<(), GtsError> {
        self.gts.clr_sts(self.g.axis, 1)?;
        if let Some(i) = self.g.brake_output {
            self.gts.set_do_bit(dout::GENERAL, i, 1)?;
        }
        if let Some(i) = self.g.servo_enable_output {
            self.gts.set_do_bit(dout::SERVO_ENABLE, i, 0)?;
        }
        self.gts.axis_on(self.g.axis)?;
        self.enabled = true;
        Ok(())
    }

    fn process_kind(&self) -> crane_ipc::ProcessKind {
        crane_ipc::ProcessKind::Gts400
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_the_busy_codes_are_retryable() {
        let call = |code| GtsError::Call {
            call: "GT_SetDac",
            code,
        };
        assert_eq!(call(-7).kind(), FaultKind::Retryable);
        assert_eq!(call(-8).kind(), FaultKind::Retryable);
        assert_eq!(call(-10).kind(), FaultKind::Fatal);
        assert_eq!(call(1).kind(), FaultKind::Fatal);
    }

    #[test]
    fn status_bits_become_the_sensor_flags() {
        assert_eq!(flags_of_status(0), 0);
        assert_eq!(
            flags_of_status(status::ESTOP | status::ENABLED),
            sensor_flags::ESTOP_INPUT
        );
        assert_eq!(
            flags_of_status(status::LIMIT_POSITIVE | status::LIMIT_NEGATIVE | status::DRIVE_ALARM),
            sensor_flags::LIMIT_POSITIVE | sensor_flags::LIMIT_NEGATIVE | sensor_flags::DRIVE_ALARM
        );
    }
}
