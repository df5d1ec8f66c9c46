//! Launching and operating a rig of crane-rt processes, for the operator's tools
//! (`cranectl`):
//!
//! - [`session`]: one run (`cranectl run` and `bench`): the processes started as
//!   children ([`children`]: a small process supervisor that stops them in order), the
//!   supervisor armed, the set-point sent, the move scored live from the channels
//!   (`crane_runs::Score`), the outcome ([`outcome`]) with its text for people;
//! - [`operator`]: the operator protocol `move`, `estop` and `reset` speak to a running
//!   rig;
//! - [`status`]: `status` and `status --watch`, snapshots of a running rig;
//! - [`monitor`]: `monitor`, a terminal view of a running rig (charts, the supervisor's
//!   state, counters, timing) with the e-stop, reset and move keys.
//!
//! It prints only the notes an operator needs while a run goes on (on stderr); results
//! come back as data with a text form, and failures as [`RigError`].

pub mod children;
mod error;
pub mod floor;
mod launch;
pub mod monitor;
pub mod operator;
pub mod outcome;
pub mod progress;
pub mod session;
pub mod status;

pub use error::RigError;
pub use outcome::{BenchResult, RigOutcome};
pub use session::execute;

use std::path::PathBuf;

/// How the I/O process keeps time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// The I/O process owns the 1 ms clock.
    Realtime,
    /// The simulator advances as soon as the controller has answered (deterministic).
    Lockstep,
}

impl Mode {
    /// Its name on the command line and in the outcome: `realtime` or `lockstep`.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Realtime => "realtime",
            Mode::Lockstep => "lockstep",
        }
    }
}

/// How to run the rig: what `cranectl run` and `bench` take besides the configuration.
#[derive(Debug, Clone)]
pub struct RigOptions {
    /// Seconds of ticks the move runs.
    pub duration_s: f64,
    /// Real time or lockstep.
    pub mode: Mode,
    /// Where the process binaries are (default: beside the running executable).
    pub bin_dir: Option<PathBuf>,
    /// The trajectory CSV, one row per tick.
    pub csv: Option<PathBuf>,
    /// Leave the supervisor tripped after start-up: nothing moves until an operator's
    /// reset.
    pub no_arm: bool,
    /// On the board: arm the supervisor like in simulation.
    pub arm: bool,
    /// Do not start the logger: no run file.
    pub no_log: bool,
    /// The run file's directory (default: `logger.dir`).
    pub log_dir: Option<PathBuf>,
    /// Draw the progress line on stderr during the move ([`progress`]): for a
    /// terminal, not for `--json`.
    pub progress: bool,
}
