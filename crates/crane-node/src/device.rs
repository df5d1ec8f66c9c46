//! The I/O device behind the I/O process: the simulated crane here, the GTS-400 board
//! on the rig. The loop in [`crate::io`] is the same for both.

use crane_config::{Config, Faults};
use crane_ipc::sensor_flags;
use crane_plant::State;
use crane_sensing::Measurement;
use crane_simulator::SimulatedCrane;

use crate::fault::{DeviceFault, FaultKind};

/// One reading of the sensors at the start of a tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reading {
    /// Encoder counts and estimated state.
    pub measurement: Measurement,
    /// The true state, where the device knows it (simulation).
    pub truth: Option<State>,
    /// [`sensor_flags`] raised by the device (limit switches, alarms, e-stop input).
    pub flags: u32,
}

/// What the I/O process needs from the hardware (or its simulation). Called from the
/// tick thread: implementations allocate nothing and do not block beyond the device's
/// own access time.
pub trait IoDevice {
    /// The error of a device access, with its kind: the I/O loop rides out a
    /// retryable one for a few ticks and stops on a fatal one ([`crate::fault`]).
    type Error: std::error::Error + DeviceFault + Send + Sync + 'static;
    /// Read the sensors for the coming tick.
    fn read(&mut self) -> Result<Reading, Self::Error>;
    /// Apply `force_n` and hold it until the next call (the simulation integrates the
    /// plant over the tick with it).
    fn apply(&mut self, force_n: f64) -> Result<(), Self::Error>;
    /// Put the actuator into its safe state: zero force (the board also disables the
    /// servo and sets the brake). Called when the fail-safe rules demand it and on every
    /// stop, whatever the reason. The device starts in it.
    fn safe_state(&mut self) -> Result<(), Self::Error>;
    /// Leave the safe state (the board enables the servo): called when the supervisor
    /// has armed and no hardware stop input is active.
    fn enable(&mut self) -> Result<(), Self::Error>;
    /// The process kind it publishes as.
    fn process_kind(&self) -> crane_ipc::ProcessKind;
}

/// The simulated hardware around the plant: what `crane-sim` adds to the physics
/// (`[simulation]`, `[faults]`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SimHardware {
    /// Faults to inject.
    pub faults: Faults,
    /// The trolley brake of the safe state: Coulomb friction added to the rail's, N.
    pub brake_n: f64,
    /// The limit switches: active at or beyond `(negative, positive)` metres; `None`:
    /// no switches.
    pub limit_switches_m: Option<(f64, f64)>,
}

impl SimHardware {
    /// The simulated hardware of `config`.
    pub fn from_config(config: &Config) -> Self {
        SimHardware {
            faults: config.faults,
            brake_n: config.simulation.safe_state_brake_n,
            limit_switches_m: Some(config.simulation.limit_switches_m),
        }
    }
}

/// The simulated crane as an I/O device: the plant with its sensors, limit switches at
/// the rail ends, a trolley brake that holds while the output is in its safe state, and
/// the faults of `[faults]` injected.
#[derive(Debug, Clone)]
pub struct SimDevice {
    crane: SimulatedCrane,
    hw: SimHardware,
    /// The rail's own Coulomb friction, N.
    rail_coulomb_n: f64,
    /// The tick of the next `read` (the tick of the last read is one less).
    next_tick: u64,
    enabled: bool,
}

impl SimDevice {
    /// Wrap a simulated crane, with no fault, no brake and no limit switches.
    pub fn new(crane: SimulatedCrane) -> Self {
        Self::with_hardware(crane, SimHardware::default())
    }

    /// Wrap a simulated crane in `hw`. It starts in the safe state (brake on).
    pub fn with_hardware(crane: SimulatedCrane, hw: SimHardware) -> Self {
        let rail_coulomb_n = crane.plant().friction.coulomb_n;
        let mut d = SimDevice {
            crane,
            hw,
            rail_coulomb_n,
            next_tick: 0,
            enabled: true,
        };
        let Ok(()) = d.safe_state();
        d
    }

    fn brake(&mut self, on: bool) {
        let extra = if on { self.hw.brake_n } else { 0.0 };
        self.crane.plant_mut().friction.coulomb_n = self.rail_coulomb_n + extra;
    }

    /// The simulated crane.
    pub fn crane(&self) -> &SimulatedCrane {
        &self.crane
    }

    /// Whether the (simulated) servo is enabled: between an `enable` and a `safe_state`.
    pub fn enabled(&self) -> bool {
        self.enabled
    }
}

/// The simulation cannot fail.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Never {}

impl std::fmt::Display for Never {
    fn fmt(&self, _: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {}
    }
}

impl std::error::Error for Never {}

impl DeviceFault for Never {
    fn kind(&self) -> FaultKind {
        match *self {}
    }
}

impl IoDevice for SimDevice {
    type Error = Never;

    #[inline]
    fn read(&mut self) -> Result<Reading, Never> {
        let k = self.next_tick;
        self.next_tick += 1;
        let truth = self.crane.state();
        let mut measurement = self.crane.sample();
        let mut flags = sensor_flags::TRUTH_VALID;
        if let Some((negative, positive)) = self.hw.limit_switches_m {
            // A NaN position reads as both switches.
            if truth.x_m <= negative || truth.x_m.is_nan() {
                flags |= sensor_flags::LIMIT_NEGATIVE;
            }
            if truth.x_m >= positive || truth.x_m.is_nan() {
                flags |= sensor_flags::LIMIT_POSITIVE;
            }
        }
        let faults = &self.hw.faults;
        if faults.nan_angle_at_tick == Some(k) {
            measurement.estimate.theta_rad = f64::NAN;
        }
        if let Some((from, ticks)) = faults.estop_input
            && k >= from
            && ticks.is_none_or(|n| k - from < n)
        {
            flags |= sensor_flags::ESTOP_INPUT;
        }
        Ok(Reading {
            measurement,
            truth: Some(truth),
            flags,
        })
    }

    #[inline]
    fn apply(&mut self, force_n: f64) -> Result<(), Never> {
        let k = self.next_tick.saturating_sub(1);
        let inverted = self
            .hw
            .faults
            .invert_force_from_tick
            .is_some_and(|from| k >= from);
        self.crane
            .advance(if inverted { -force_n } else { force_n });
        Ok(())
    }

    fn safe_state(&mut self) -> Result<(), Never> {
        // The force is whatever the next `apply` says (zero in the safe state); the
        // brake engages.
        self.enabled = false;
        self.brake(true);
        Ok(())
    }

    fn enable(&mut self) -> Result<(), Never> {
        self.enabled = true;
        self.brake(false);
        Ok(())
    }

    fn process_kind(&self) -> crane_ipc::ProcessKind {
        crane_ipc::ProcessKind::Simulator
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn device(faults: Faults) -> SimDevice {
        let c = Config::default_sim();
        SimDevice::with_hardware(
            SimulatedCrane::new(c.plant_model(), c.plant.initial, &c.sensors),
            SimHardware {
                faults,
                ..SimHardware::default()
            },
        )
    }

    #[test]
    fn the_brake_holds_in_the_safe_state_only() {
        let c = Config::default_sim();
        let crane = SimulatedCrane::new(
            c.plant_model(),
            State {
                v_m_per_s: 0.3,
                ..State::REST
            },
            &c.sensors,
        );
        let hw = SimHardware {
            brake_n: 10.0,
            ..SimHardware::default()
        };
        let mut braked = SimDevice::with_hardware(crane.clone(), hw);
        let mut free = SimDevice::with_hardware(crane, hw);
        free.enable().unwrap();
        for _ in 0..200 {
            braked.apply(0.0).unwrap();
            free.apply(0.0).unwrap();
        }
        // 10 N on 2.8 kg stops 0.3 m/s in about 85 ms; the rail's 1 N alone does not.
        assert!(braked.crane().state().v_m_per_s.abs() < 0.005);
        let v_free = free.crane().state().v_m_per_s;
        assert!(v_free > 0.1, "{v_free}");
        assert!(!braked.enabled() && free.enabled());
    }

    #[test]
    fn faults_are_injected_at_their_ticks() {
        let mut d = device(Faults {
            nan_angle_at_tick: Some(2),
            estop_input: Some((3, Some(2))),
            invert_force_from_tick: Some(1),
        });
        let mut seen = Vec::new();
        for _ in 0..7 {
            let r = d.read().unwrap();
            seen.push((
                r.measurement.estimate.theta_rad.is_nan(),
                r.flags & sensor_flags::ESTOP_INPUT != 0,
            ));
            d.apply(10.0).unwrap();
        }
        let nan: Vec<bool> = seen.iter().map(|s| s.0).collect();
        let estop: Vec<bool> = seen.iter().map(|s| s.1).collect();
        assert_eq!(nan, [false, false, true, false, false, false, false]);
        assert_eq!(estop, [false, false, false, true, true, false, false]);
        // +10 N over tick 0, then -10 N: the trolley went forward, then back.
        assert!(d.crane().state().v_m_per_s < 0.0);
    }

    #[test]
    fn the_limit_switches_read_at_the_rail_ends() {
        let c = Config::default_sim();
        let at = |x_m| {
            let crane =
                SimulatedCrane::new(c.plant_model(), State { x_m, ..State::REST }, &c.sensors);
            let hw = SimHardware {
                limit_switches_m: Some((-0.15, 0.75)),
                ..SimHardware::default()
            };
            let flags = SimDevice::with_hardware(crane, hw).read().unwrap().flags;
            (
                flags & sensor_flags::LIMIT_NEGATIVE != 0,
                flags & sensor_flags::LIMIT_POSITIVE != 0,
            )
        };
        assert_eq!(at(0.0), (false, false));
        assert_eq!(at(-0.15), (true, false));
        assert_eq!(at(0.8), (false, true));
        assert_eq!(at(f64::NAN), (true, true));
    }
}
