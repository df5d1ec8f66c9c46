//! The fake board's hardware: axes, DACs, encoders and I/O around the plant model,
//! advanced in real time.

use std::time::Instant;

use crane_plant::{Disturbance, Plant, State};

use crate::config::Config;
use crate::control::Control;
use crate::{AXES, DACS, ENCODERS};

/// The longest plant step: 1 ms, as the board's servo period.
const STEP_S: f64 = 0.001;
/// RK4 sub-steps per plant step (so RK4 steps of at most 0.25 ms).
const SUBSTEPS: u32 = 4;
/// At most this much time is simulated per call; older time is skipped.
const MAX_CATCH_UP_S: f64 = 1.0;

/// Status word bits (`GT_GetSts`).
pub mod sts {
    /// Drive alarm.
    pub const ALARM: i64 = 1 << 1;
    /// Following error.
    pub const FOLLOWING_ERROR: i64 = 1 << 4;
    /// Positive limit switch.
    pub const LIMIT_POSITIVE: i64 = 1 << 5;
    /// Negative limit switch.
    pub const LIMIT_NEGATIVE: i64 = 1 << 6;
    /// IO e-stop.
    pub const ESTOP: i64 = 1 << 8;
    /// Motor enabled (servo on).
    pub const SERVO_ON: i64 = 1 << 9;
}

/// The open board.
#[derive(Debug, Clone)]
pub struct Board {
    /// Its configuration.
    pub cfg: Config,
    driven: Plant,
    braked: Plant,
    /// The true plant state.
    pub state: State,
    opened: Instant,
    /// The time since `GT_Open` that `state` stands at (simulated plus skipped).
    now_s: f64,
    /// DAC outputs as last written.
    pub dac: [i16; DACS],
    /// Axis on (`GT_AxisOn`), per axis.
    pub axis_on: [bool; AXES],
    /// Servo-enable outputs active, per axis.
    pub servo_do: [bool; AXES],
    /// Alarm-clear outputs active, per axis.
    pub alarm_clear_do: [bool; AXES],
    /// General outputs active, bit `index - 1`.
    pub general_do: u16,
    /// An emergency `GT_Stop` is latched, per axis.
    pub halted: [bool; AXES],
    /// The IO e-stop has been active since the last `GT_ClrSts`.
    pub estop_latched: bool,
    /// The drive alarm of axis 1 has been active since the last `GT_ClrSts`.
    pub alarm_latched: bool,
    enc_offset: [i64; ENCODERS],
    last_kick: f64,
}

impl Board {
    /// A board opened at `now`: plant at rest, every output off.
    pub fn new(cfg: Config, now: Instant) -> Board {
        let plant = |braked| {
            Plant::new(
                cfg.params(),
                cfg.friction(braked),
                Disturbance::None,
                STEP_S,
                SUBSTEPS,
            )
        };
        Board {
            cfg,
            driven: plant(false),
            braked: plant(true),
            state: State::REST,
            opened: now,
            now_s: 0.0,
            dac: [0; DACS],
            axis_on: [false; AXES],
            servo_do: [false; AXES],
            alarm_clear_do: [false; AXES],
            general_do: 0,
            halted: [false; AXES],
            estop_latched: false,
            alarm_latched: false,
            enc_offset: [0; ENCODERS],
            last_kick: 0.0,
        }
    }

    /// Milliseconds since `GT_Open`.
    pub fn clock_ms(&self, now: Instant) -> u64 {
        u64::try_from(now.saturating_duration_since(self.opened).as_millis()).unwrap_or(u64::MAX)
    }

    /// Turn axis `index` (0-based) off, and its servo-enable output with it.
    pub fn axis_off(&mut self, index: usize) {
        self.axis_on[index] = false;
        self.servo_do[index] = false;
    }

    /// `true` while the drive of the trolley produces force.
    pub fn drive_on(&self) -> bool {
        self.axis_on[0]
            && self.servo_do[0]
            && !self.halted[0]
            && !self.estop_latched
            && !self.alarm_latched
    }

    /// The force on the trolley now: the DAC value held, zero while the drive is off or
    /// when it pushes further into an active limit switch.
    pub fn force_n(&self) -> f64 {
        if !self.drive_on() {
            return 0.0;
        }
        let volts = f64::from(self.dac[self.cfg.dac as usize - 1]) * 10.0 / 32768.0;
        let u = volts * self.cfg.newton_per_volt;
        if (u > 0.0 && self.limit_positive()) || (u < 0.0 && self.limit_negative()) {
            0.0
        } else {
            u
        }
    }

    /// The positive limit switch is active.
    pub fn limit_positive(&self) -> bool {
        self.state.x_m >= self.cfg.limit_positive_m
    }

    /// The negative limit switch is active.
    pub fn limit_negative(&self) -> bool {
        self.state.x_m <= self.cfg.limit_negative_m
    }

    /// Take the inputs of the control file, then advance the plant to `now` exactly
    /// (RK4 steps of at most 0.25 ms; at most 1 s is simulated, older time is skipped).
    /// The plant is continuous, as a real one is: a read 30 us late sees the state 30 us
    /// later, not the state of a 1 ms grid.
    pub fn advance(&mut self, control: &Control, now: Instant) {
        if control.estop {
            self.estop_latched = true;
            for a in 0..AXES {
                self.axis_off(a);
            }
        }
        if control.alarm {
            self.alarm_latched = true;
            self.axis_off(0);
        }
        if control.kick_omega_rad_per_s != self.last_kick {
            let kick = Disturbance::PayloadKick {
                time_s: 0.0,
                delta_omega_rad_per_s: control.kick_omega_rad_per_s,
            };
            self.state = kick.apply_kick(&self.driven.params, self.state);
            self.last_kick = control.kick_omega_rad_per_s;
        }
        let target_s = now.saturating_duration_since(self.opened).as_secs_f64();
        if target_s > self.now_s + MAX_CATCH_UP_S {
            self.now_s = target_s - MAX_CATCH_UP_S;
        }
        let plant = if self.drive_on() {
            &self.driven
        } else {
            &self.braked
        };
        // In pieces of at most a step, so that a limit switch reached mid-way withholds
        // the force from the next piece on.
        while self.now_s < target_s {
            let dt_s = (target_s - self.now_s).min(STEP_S);
            let force_n = self.force_n();
            self.state = plant.advance_by(self.state, self.now_s, dt_s, force_n);
            self.now_s += dt_s;
        }
    }

    /// The true (unshifted) count of encoder `index` (0-based).
    fn true_counts(&self, index: usize) -> i64 {
        let e = index as i64 + 1;
        if e == self.cfg.position_encoder {
            (self.state.x_m * self.cfg.counts_per_m).round() as i64
        } else if e == self.cfg.angle_encoder {
            (self.state.theta_rad * self.cfg.counts_per_rad).round() as i64
        } else {
            0
        }
    }

    /// Encoder `index` (0-based) in counts.
    pub fn enc_pos(&self, index: usize) -> i64 {
        self.true_counts(index).wrapping_add(self.enc_offset[index])
    }

    /// Encoder `index` (0-based) velocity in counts per millisecond.
    pub fn enc_vel(&self, index: usize) -> f64 {
        let e = index as i64 + 1;
        if e == self.cfg.position_encoder {
            self.state.v_m_per_s * self.cfg.counts_per_m / 1000.0
        } else if e == self.cfg.angle_encoder {
            self.state.omega_rad_per_s * self.cfg.counts_per_rad / 1000.0
        } else {
            0.0
        }
    }

    /// Make encoder `index` (0-based) read `value` now.
    pub fn set_enc_pos(&mut self, index: usize, value: i64) {
        self.enc_offset[index] = value.wrapping_sub(self.true_counts(index));
    }

    /// The encoder (0-based) of axis `index` (0-based): the position encoder for axis 1,
    /// encoder `k` for axis `k` otherwise.
    pub fn axis_encoder(&self, index: usize) -> usize {
        if index == 0 {
            self.cfg.position_encoder as usize - 1
        } else {
            index
        }
    }

    /// Status word of axis `index` (0-based).
    pub fn status(&self, control: &Control, index: usize) -> i64 {
        let mut s = 0;
        if index == 0 {
            if control.alarm || self.alarm_latched {
                s |= sts::ALARM;
            }
            if control.following_error {
                s |= sts::FOLLOWING_ERROR;
            }
            if self.limit_positive() {
                s |= sts::LIMIT_POSITIVE;
            }
            if self.limit_negative() {
                s |= sts::LIMIT_NEGATIVE;
            }
        }
        if control.estop || self.estop_latched {
            s |= sts::ESTOP;
        }
        if self.axis_on[index] && self.servo_do[index] {
            s |= sts::SERVO_ON;
        }
        s
    }

    /// Clear the latched stops of axis `index` (0-based) whose causes are gone.
    pub fn clear_status(&mut self, control: &Control, index: usize) {
        self.halted[index] = false;
        if !control.estop {
            self.estop_latched = false;
        }
        if index == 0 && !control.alarm {
            self.alarm_latched = false;
        }
    }

    /// `GT_Reset`: outputs and axes off, latches cleared, encoder counters read 0. The
    /// plant (the physical crane) and the clock go on.
    pub fn reset(&mut self) {
        self.dac = [0; DACS];
        for a in 0..AXES {
            self.axis_off(a);
        }
        self.alarm_clear_do = [false; AXES];
        self.general_do = 0;
        self.halted = [false; AXES];
        self.estop_latched = false;
        self.alarm_latched = false;
        for e in 0..ENCODERS {
            self.set_enc_pos(e, 0);
        }
    }
}
