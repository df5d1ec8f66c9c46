//! The loops of the crane-rt processes, as library code the thin binaries call.
//!
//! - [`io`]: the I/O process (owns the tick; the simulated crane or the board behind
//!   the [`IoDevice`] trait), with the actuator's fail-safe decision in [`failsafe`]
//!   and [`gate`].
//! - [`controller`]: the controller process, with what it works to (set-point, hold,
//!   recovery) decided in [`intent`].
//! - [`supervisor`]: the supervisor process (the envelope of `crane-envelope`, latched).
//! - [`logger`]: the logger process (every channel into a run file), with the mapping of
//!   the samples to run-file records in [`record`].
//!
//! Everything here talks to the other processes only through `crane-ipc` channels and
//! keeps time only through `crane-tick`.

pub mod common;
pub mod controller;
pub mod device;
pub mod failsafe;
pub mod gate;
pub mod gts;
pub mod intent;
pub mod io;
pub mod logger;
pub mod process;
pub mod record;
pub mod service;
pub mod supervisor;

pub use common::{NodeError, ProcessReport};
pub use controller::run_controller;
pub use device::{IoDevice, Reading, SimDevice, SimHardware};
pub use gate::{CommandGate, Decision};
pub use gts::GtsDevice;
pub use io::{IoOptions, Mode, run_io};
pub use logger::{LoggerOptions, LoggerReport, run_logger};
pub use supervisor::run_supervisor;
