//! The samples the crane-rt processes exchange, defined once for all of them, and the
//! iceoryx2 services they travel on (docs/architecture.md, "Channels").
//!
//! - [`samples`]: the fixed-size `#[repr(C)]` sample types, versioned by type name.
//! - [`channels`]: [`Rig`], one process's handle on the services of one rig, opened
//!   with one set of deliberately chosen settings; [`send`], [`drain`], [`notify`] and
//!   [`wait`] for the per-tick path (allocation-free, errors as `Copy` values).

pub mod channels;
pub mod protocol;
pub mod samples;

pub use channels::{
    Channel, ChannelSpec, Cleanup, Event, Ipc, IpcError, PortError, Pub, Rig, Sub, clear, drain,
    iceoryx2_root, notify, send, use_iceoryx2_config, wait,
};
pub use protocol::{ProcessKind, Reason, RequestKind, SupervisorState, UnknownCode};
pub use samples::*;
