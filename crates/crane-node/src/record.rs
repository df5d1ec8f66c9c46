//! The channels as run-file channels: their ids, names, type names and sizes, the
//! header of a run file, and the samples as bytes and back (docs/run-file.md).
//!
//! The run-file format (`crane-runfile`) knows nothing of the samples; this module is
//! the one place that maps them, for the logger that writes and for `cranectl` that
//! reads.

use bytemuck::Pod;
use crane_config::Config;
use crane_ipc::channels::{self, ChannelSpec};
use crane_ipc::{
    ActionSample, CommandSample, RequestSample, SensorSample, SetpointSample, StatusSample,
    SupervisorSample,
};
use crane_runfile::{ChannelInfo, Header};
use iceoryx2::prelude::ZeroCopySend;

/// Run-file channel ids.
pub mod channel {
    /// `sensor`.
    pub const SENSOR: u16 = 1;
    /// `command`.
    pub const COMMAND: u16 = 2;
    /// `supervisor`.
    pub const SUPERVISOR: u16 = 3;
    /// `setpoint`.
    pub const SETPOINT: u16 = 4;
    /// `request`.
    pub const REQUEST: u16 = 5;
    /// `status`.
    pub const STATUS: u16 = 6;
    /// `action`.
    pub const ACTION: u16 = 7;
}

/// The iceoryx2 type name of a sample (`crane_rt::SensorSample.v1`, ...).
pub fn type_name<T: ZeroCopySend>() -> &'static str {
    // SAFETY: reading the name has no precondition; the trait's obligation (one layout
    // per name) is on its implementations, the derives in crane-ipc.
    #[allow(unsafe_code)]
    unsafe {
        <T as ZeroCopySend>::type_name()
    }
}

fn info<T: ZeroCopySend + Pod>(id: u16, name: &str) -> ChannelInfo {
    ChannelInfo {
        id,
        name: name.to_string(),
        type_name: type_name::<T>().to_string(),
        record_size: size_of::<T>() as u32,
    }
}

/// Every channel a run file records: its run-file id and the rig channel it records.
const RECORDED: [(u16, ChannelSpec); 7] = [
    (channel::SENSOR, channels::SENSOR),
    (channel::COMMAND, channels::COMMAND),
    (channel::SUPERVISOR, channels::SUPERVISOR),
    (channel::SETPOINT, channels::SETPOINT),
    (channel::REQUEST, channels::REQUEST),
    (channel::STATUS, channels::STATUS),
    (channel::ACTION, channels::ACTION),
];

/// The name of the channel with run-file id `id` (the rig channel's name), if any.
pub fn name(id: u16) -> Option<&'static str> {
    RECORDED
        .iter()
        .find(|(i, _)| *i == id)
        .map(|(_, spec)| spec.name)
}

/// Every channel a run file records.
pub fn channels() -> Vec<ChannelInfo> {
    let name = |id| name(id).unwrap_or("unknown");
    vec![
        info::<SensorSample>(channel::SENSOR, name(channel::SENSOR)),
        info::<CommandSample>(channel::COMMAND, name(channel::COMMAND)),
        info::<SupervisorSample>(channel::SUPERVISOR, name(channel::SUPERVISOR)),
        info::<SetpointSample>(channel::SETPOINT, name(channel::SETPOINT)),
        info::<RequestSample>(channel::REQUEST, name(channel::REQUEST)),
        info::<StatusSample>(channel::STATUS, name(channel::STATUS)),
        info::<ActionSample>(channel::ACTION, name(channel::ACTION)),
    ]
}

/// A sample as the bytes of its record.
#[inline]
pub fn bytes<T: Pod>(sample: &T) -> &[u8] {
    bytemuck::bytes_of(sample)
}

/// A record's bytes as a sample (`None` if the size is not the sample's).
pub fn decode<T: Pod>(payload: &[u8]) -> Option<T> {
    bytemuck::try_pod_read_unaligned(payload).ok()
}

/// The git revision this was built from (`git describe --always --dirty`).
pub const GIT_REVISION: &str = env!("CRANE_GIT_REVISION");

/// The header of a run of `config`, stored as its `logger.compression` says.
pub fn header(
    config: &Config,
    run_id: &str,
    start_unix_ns: u64,
    start_monotonic_ns: u64,
) -> Header {
    let host = nix::unistd::gethostname()
        .ok()
        .and_then(|h| h.into_string().ok())
        .unwrap_or_else(|| "unknown".to_string());
    let compression = config.logger.compression;
    Header {
        format_version: compression.format_version(),
        compression,
        run_id: run_id.to_string(),
        start_unix_ns,
        start_monotonic_ns,
        host,
        git_revision: GIT_REVISION.to_string(),
        controller: config.control.kind.name().to_string(),
        controller_detail: format!("{:?}", config.control),
        config_toml: config.to_toml(),
        channels: channels(),
    }
}
