//! Why a process loop stopped with an error.

use crate::fault::FaultKind;
use crane_ipc::{IpcError, PortError};
use crane_tick::RealtimeError;

/// A device error kept as a value: its own type behind the box, so a caller can still
/// downcast it (a `GtsError` from the board) or walk its sources.
pub type DeviceSource = Box<dyn std::error::Error + Send + Sync + 'static>;

/// Why a process loop stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    /// Opening the channels failed.
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// Real time was required and refused.
    #[error(transparent)]
    Realtime(#[from] RealtimeError),
    /// A channel failed in the loop.
    #[error(transparent)]
    Port(#[from] PortError),
    /// The I/O device failed with an error the loop does not ride out: a fatal one
    /// (`kind` is [`FaultKind::Fatal`]), or a retryable one where riding out is not
    /// possible (the closing tick, the safe state at exit).
    #[error("I/O device: {source}")]
    Device {
        /// What the device said of the error.
        kind: FaultKind,
        /// The device's own error.
        #[source]
        source: DeviceSource,
    },
    /// The I/O device failed retryably on more ticks in a row than the loop rides out
    /// ([`crate::fault::MAX_RETRYABLE_IN_A_ROW`]).
    #[error("I/O device: {in_a_row} ticks in a row failed, the last with: {last}")]
    DeviceRetries {
        /// Ticks in a row with a retryable error, the last one included.
        in_a_row: u32,
        /// The last of those errors.
        #[source]
        last: DeviceSource,
    },
    /// The controller could not be built from the configuration.
    #[error("{0}")]
    Config(String),
    /// A file could not be created or written (the logger).
    #[error("{0}")]
    Io(String),
}

impl NodeError {
    /// A device error that ends the loop, with the kind its device gave it.
    pub fn device<E>(error: E) -> Self
    where
        E: std::error::Error + crate::fault::DeviceFault + Send + Sync + 'static,
    {
        NodeError::Device {
            kind: error.kind(),
            source: Box::new(error),
        }
    }
}
