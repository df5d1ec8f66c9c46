//! Why a run of the rig, or an operator's request, failed.

/// A failure of this crate's work. [`RigError::is_input`] tells a request that cannot
/// work as asked (the user's input) from a failure of the rig or of the request.
#[derive(Debug, thiserror::Error)]
pub enum RigError {
    /// The request cannot work as asked: a value out of range, a mode this I/O process
    /// does not have, a missing binary (exit code 2).
    #[error("{0}")]
    Input(String),
    /// The rig or the request failed, in words (exit code 1).
    #[error("{0}")]
    Failed(String),
    /// A configuration, or a layer over it (the user's input).
    #[error(transparent)]
    Config(#[from] crane_config::ConfigError),
    /// The rig's iceoryx2 services or ports could not be opened.
    #[error(transparent)]
    Ipc(#[from] crane_ipc::IpcError),
    /// A port failed while in use.
    #[error(transparent)]
    Port(#[from] crane_ipc::PortError),
    /// Scoring the move (the trajectory CSV, the time-optimal reference).
    #[error(transparent)]
    Runs(#[from] crane_runs::RunsError),
    /// A child process could not be started.
    #[error("cannot start {binary}: {source}")]
    Spawn {
        /// Its binary.
        binary: String,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The monitor's terminal (raw mode, the alternate screen, drawing, reading keys)
    /// failed.
    #[error("the terminal failed: {0}")]
    Terminal(#[source] std::io::Error),
    /// The signal handlers that stop the rig in order could not be installed.
    #[error(transparent)]
    Signals(#[from] crane_tick::ShutdownError),
}

impl RigError {
    /// The user's input was at fault (exit code 2), not the rig.
    pub fn is_input(&self) -> bool {
        match self {
            RigError::Input(_) | RigError::Config(_) => true,
            RigError::Runs(e) => e.is_input(),
            RigError::Failed(_)
            | RigError::Ipc(_)
            | RigError::Port(_)
            | RigError::Spawn { .. }
            | RigError::Terminal(_)
            | RigError::Signals(_) => false,
        }
    }
}
