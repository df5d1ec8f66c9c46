//! Samples to and from the domain types they carry, written once: the estimated and the
//! true state of a sensor sample.

use crate::samples::{SensorSample, sensor_flags};
use crane_plant::State;

impl SensorSample {
    /// The state the I/O process's estimator reported (what the controller and the
    /// supervisor act on).
    pub fn estimate(&self) -> State {
        State {
            x_m: self.x_m,
            v_m_per_s: self.v_m_per_s,
            theta_rad: self.theta_rad,
            omega_rad_per_s: self.omega_rad_per_s,
        }
    }

    /// The simulator's true state, where the sample carries one (`TRUTH_VALID`; a
    /// board's samples do not: there is no truth to read).
    pub fn true_state(&self) -> Option<State> {
        (self.flags & sensor_flags::TRUTH_VALID != 0).then(|| State {
            x_m: self.truth[0],
            v_m_per_s: self.truth[1],
            theta_rad: self.truth[2],
            omega_rad_per_s: self.truth[3],
        })
    }

    /// Set the estimated state fields to `s`.
    pub fn set_estimate(&mut self, s: &State) {
        self.x_m = s.x_m;
        self.v_m_per_s = s.v_m_per_s;
        self.theta_rad = s.theta_rad;
        self.omega_rad_per_s = s.omega_rad_per_s;
    }

    /// Set the true state to `s` (the caller sets `TRUTH_VALID`).
    pub fn set_truth(&mut self, s: &State) {
        self.truth = [s.x_m, s.v_m_per_s, s.theta_rad, s.omega_rad_per_s];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn states_go_in_and_come_back() {
        let s = State {
            x_m: 0.1,
            v_m_per_s: -0.2,
            theta_rad: 0.03,
            omega_rad_per_s: -0.04,
        };
        let mut sample = SensorSample::default();
        sample.set_estimate(&s);
        assert_eq!(sample.estimate(), s);
        assert_eq!(sample.true_state(), None, "no truth without TRUTH_VALID");
        sample.set_truth(&s);
        sample.flags |= sensor_flags::TRUTH_VALID;
        assert_eq!(sample.true_state(), Some(s));
    }
}
