//! What can go wrong opening or using the channels: each error names the service or
//! channel and what was being done, and keeps iceoryx2's own error as its source (so a
//! caller can tell one iceoryx2 failure from another by type, not by its text).

use crate::channels::iceoryx2_root;
use iceoryx2::node::NodeCreationFailure;
use iceoryx2::port::listener::ListenerWaitError;
use iceoryx2::port::notifier::NotifierNotifyError;
use iceoryx2::port::update_connections::ConnectionFailure;
use iceoryx2::port::{LoanError, ReceiveError, SendError};
use nix::errno::Errno;

/// An iceoryx2 error whose type depends on what failed (a publisher's creation fails
/// with another type than a listener's): the source of several [`IpcError`] variants.
pub type Iceoryx2Error = Box<dyn std::error::Error + Send + Sync + 'static>;

/// What can go wrong opening or using the channels.
#[derive(Debug, thiserror::Error)]
pub enum IpcError {
    /// The service prefix does not make a valid iceoryx2 node or service name.
    #[error("service name {name:?} is not valid: {source}")]
    Name {
        /// The name.
        name: String,
        /// iceoryx2's refusal (`SemanticStringError` for a node name,
        /// `ServiceNameError` for a service name).
        #[source]
        source: Iceoryx2Error,
    },
    /// The iceoryx2 node could not be created.
    #[error(
        "cannot create the iceoryx2 node {node:?}: {source} (is iceoryx2's root {} writable, and owned by this user? `cranectl doctor` checks)",
        iceoryx2_root()
    )]
    Node {
        /// The node name.
        node: String,
        /// iceoryx2's error.
        #[source]
        source: NodeCreationFailure,
    },
    /// The iceoryx2 configuration file named by `runtime.iceoryx2_config` could not be used.
    #[error("runtime.iceoryx2_config = {path:?}: {doing}: {source}")]
    Iceoryx2Config {
        /// The file.
        path: String,
        /// What failed: "not a valid path", "cannot be loaded".
        doing: &'static str,
        /// iceoryx2's error (`SemanticStringError` for the path, `ConfigCreationError`
        /// for the file).
        #[source]
        source: Iceoryx2Error,
    },
    /// The process already uses another iceoryx2 configuration than the one named by
    /// `runtime.iceoryx2_config` (iceoryx2 cannot switch once one is in use).
    #[error(
        "runtime.iceoryx2_config = {path:?}: this process already uses another iceoryx2 configuration"
    )]
    Iceoryx2ConfigInUse {
        /// The file.
        path: String,
    },
    /// A service could not be opened or created.
    #[error("cannot open the iceoryx2 service {service:?}: {source}")]
    Service {
        /// The service name.
        service: String,
        /// iceoryx2's last error (`PublishSubscribeOpenOrCreateError` or
        /// `EventOpenOrCreateError`).
        #[source]
        source: Iceoryx2Error,
    },
    /// A port could not be created.
    #[error("cannot create a {port} on {service:?}: {source}")]
    Port {
        /// "publisher", "subscriber", ...
        port: &'static str,
        /// The service name.
        service: String,
        /// iceoryx2's error (`PublisherCreateError`, `SubscriberCreateError`,
        /// `NotifierCreateError` or `ListenerCreateError`, by the port).
        #[source]
        source: Iceoryx2Error,
    },
    /// An observer was refused: only the slots kept for the safety chain are left.
    #[error(
        "{service:?} has {connected} {ports}: observers may take {allowed} of its {max} slots (the other {reserved} are kept for the I/O process, controller, supervisor and the operator's `cranectl run`, `estop` and `reset`); stop a logger, monitor or bridge first"
    )]
    ObserverLimit {
        /// The service name.
        service: String,
        /// `"subscribers"` or `"publishers"`.
        ports: &'static str,
        /// Ports of that kind connected now.
        connected: usize,
        /// Slots observers may take.
        allowed: usize,
        /// All slots.
        max: usize,
        /// Slots kept for the safety chain.
        reserved: usize,
    },
    /// The single publisher of a channel is already taken by a live process.
    #[error(
        "{service:?} already has its publisher: {holder}. Only one may run per rig: stop it first, or give this one another runtime.service_prefix"
    )]
    AlreadyPublished {
        /// The service name.
        service: String,
        /// Who holds it (process name and pid when known).
        holder: String,
    },
}

/// A failure on the per-tick path: which channel and what, with iceoryx2's error as the
/// source; `Copy`, no allocation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum PortError {
    /// No sample slot could be loaned.
    #[error("{0}: cannot loan a sample: {1}")]
    Loan(&'static str, #[source] LoanError),
    /// A sample could not be sent.
    #[error("{0}: cannot send: {1}")]
    Send(&'static str, #[source] SendError),
    /// Samples could not be received.
    #[error("{0}: cannot receive: {1}")]
    Receive(&'static str, #[source] ReceiveError),
    /// An event could not be sent or waited for.
    #[error("{0}: event failed: {1}")]
    Event(&'static str, #[source] EventError),
    /// New subscribers could not be connected.
    #[error("{0}: cannot connect new subscribers: {1}")]
    Connections(&'static str, #[source] ConnectionFailure),
}

/// Which step of an event failed, with the error of that step (`Copy`, like
/// [`PortError`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum EventError {
    /// The notifier could not wake the listeners.
    #[error("cannot notify: {0}")]
    Notify(#[source] NotifierNotifyError),
    /// Waiting on the listener's socket failed (`ppoll`).
    #[error("cannot wait for a notification: {0}")]
    Poll(#[source] Errno),
    /// The pending notifications could not be collected.
    #[error("cannot collect the notifications: {0}")]
    Collect(#[source] ListenerWaitError),
}
