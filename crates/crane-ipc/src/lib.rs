//! The samples the crane-rt processes exchange, defined once for all of them, and the
//! iceoryx2 services they travel on (docs/architecture.md, "Channels").
//!
//! - [`samples`]: the fixed-size `#[repr(C)]` sample types, versioned by type name.
//! - [`errors`]: what can go wrong, naming the channel, with iceoryx2's error as the
//!   source.
//! - [`protocol`]: the codes the samples carry, as enums decoded at the boundary; the
//!   states a sensor sample carries, as `crane_plant::State` (`SensorSample::estimate`,
//!   `SensorSample::true_state`), converted in one module.
//! - [`channels`]: [`Rig`], one process's handle on the services of one rig, opened
//!   with one set of deliberately chosen settings; its ports know their channel, and
//!   [`Pub::send`], [`Sub::drain`], [`Notify::notify`] and [`Listen::wait`] are the
//!   per-tick path (allocation-free, errors as values that name the channel).

pub mod channels;
mod convert;
pub mod errors;
pub mod protocol;
pub mod samples;

pub use channels::{
    Channel, ChannelSpec, Cleanup, Event, Ipc, Listen, Notify, Pub, Rig, Sub, iceoryx2_root,
    use_iceoryx2_config,
};
pub use errors::{EventError, Iceoryx2Error, IpcError, PortError};
pub use protocol::{
    ActionKind, Outcome, ProcessKind, Reason, RequestKind, SupervisorState, UnknownCode,
};
pub use samples::*;
