//! The loops of the crane-rt processes, as library code the thin binaries call.
//!
//! - [`runner`]: the shape every loop has (join the rig, open the operator's ports,
//!   enter real time, heartbeat, status samples, the exit report) around a process's
//!   own [`runner::Task`].
//! - [`io`]: the I/O process (owns the tick; the simulated crane or the board behind
//!   the [`IoDevice`] trait, whose errors are retryable or fatal: [`fault`]), with the
//!   actuator's fail-safe decision in [`failsafe`] and [`gate`].
//! - [`controller`]: the controller process, with what it works to (set-point, hold,
//!   recovery) decided in [`intent`].
//! - [`supervisor`]: the supervisor process (the envelope of `crane-envelope`, latched).
//! - [`logger`]: the logger process (every channel into a run file), with the mapping of
//!   the samples to run-file records in [`record`].
//!
//! What the loops share has a module each: [`error`], [`realtime`], [`report`],
//! [`status`], [`request`].
//!
//! Everything here talks to the other processes only through `crane-ipc` channels and
//! keeps time only through `crane-tick`.

pub mod controller;
pub mod device;
pub mod error;
pub mod failsafe;
pub mod fault;
pub mod gate;
pub mod gts;
pub mod hop;
pub mod intent;
pub mod io;
pub mod logger;
pub mod process;
pub mod realtime;
pub mod record;
pub mod report;
pub mod request;
pub mod runner;
pub mod service;
pub mod status;
pub mod supervisor;

pub use controller::run_controller;
pub use device::{IoDevice, Reading, SimDevice, SimHardware};
pub use error::NodeError;
pub use fault::{DeviceFault, FaultKind};
pub use gate::{CommandGate, Decision};
pub use gts::GtsDevice;
pub use io::{IoOptions, Mode, run_io};
pub use logger::{LoggerOptions, LoggerReport, run_logger};
pub use report::ProcessReport;
pub use supervisor::run_supervisor;
