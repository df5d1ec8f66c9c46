//! The I/O device behind the I/O process: the simulated crane here, the GTS-400 board
//! on the rig. The loop in [`crate::io`] is the same for both.

use crane_ipc::sensor_flags;
use crane_plant::State;
use crane_sensing::Measurement;
use crane_simulator::SimulatedCrane;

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
    /// The error of a device access.
    type Error: std::fmt::Display;
    /// Read the sensors for the coming tick.
    fn read(&mut self) -> Result<Reading, Self::Error>;
    /// Apply `force_n` and hold it until the next call (the simulation integrates the
    /// plant over the tick with it).
    fn apply(&mut self, force_n: f64) -> Result<(), Self::Error>;
    /// Put the actuator into its safe state: zero force (the board also disables the
    /// servo). Called on every stop, whatever the reason.
    fn safe_state(&mut self) -> Result<(), Self::Error>;
    /// The process kind it publishes as (`crane_ipc::process_kind`).
    fn process_kind(&self) -> u32;
}

/// The simulated crane as an I/O device.
#[derive(Debug, Clone)]
pub struct SimDevice {
    crane: SimulatedCrane,
}

impl SimDevice {
    /// Wrap a simulated crane.
    pub fn new(crane: SimulatedCrane) -> Self {
        SimDevice { crane }
    }

    /// The simulated crane.
    pub fn crane(&self) -> &SimulatedCrane {
        &self.crane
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

impl IoDevice for SimDevice {
    type Error = Never;

    #[inline]
    fn read(&mut self) -> Result<Reading, Never> {
        let truth = self.crane.state();
        Ok(Reading {
            measurement: self.crane.sample(),
            truth: Some(truth),
            flags: sensor_flags::TRUTH_VALID,
        })
    }

    #[inline]
    fn apply(&mut self, force_n: f64) -> Result<(), Never> {
        self.crane.advance(force_n);
        Ok(())
    }

    fn safe_state(&mut self) -> Result<(), Never> {
        // The simulated actuator holds whatever the next `apply` says; nothing to latch.
        Ok(())
    }

    fn process_kind(&self) -> u32 {
        crane_ipc::process_kind::SIMULATOR
    }
}
