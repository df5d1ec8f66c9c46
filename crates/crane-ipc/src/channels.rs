//! The iceoryx2 services of one rig, opened with one set of settings.
//!
//! Every process opens its services through [`Rig`], so all of them ask for the same
//! quality of service (iceoryx2 treats the settings of an existing service as minimum
//! requirements; a process asking for more is refused). The settings, and why:
//!
//! | channel | publishers | subscribers | max buffer | history | overflow |
//! |---|---|---|---|---|---|
//! | `sensor` | 1 | 16 | 2048 | 0 | overwrite oldest |
//! | `command` | 1 | 16 | 2048 | 0 | overwrite oldest |
//! | `supervisor` | 1 | 16 | 2048 | 0 | overwrite oldest |
//! | `setpoint` | 8 | 16 | 16 | 1 | overwrite oldest |
//! | `request` | 8 | 16 | 16 | 0 | overwrite oldest |
//! | `status` | 8 | 16 | 64 | 0 | overwrite oldest |
//! | `action` | 16 | 16 | 64 | 0 | overwrite oldest |
//! | `logged` | 8 | 16 | 16 | 0 | overwrite oldest |
//!
//! - **A slow subscriber never stalls the loop**: safe overflow is on everywhere, so a
//!   publisher writing into a full subscriber buffer overwrites that subscriber's oldest
//!   sample instead of waiting (iceoryx2's `RetryUntilDelivered` would block the tick).
//!   The subscriber sees the loss as a gap in `seq`.
//! - **No half-written sample is ever read**: a sample is written into a loaned slot
//!   that no subscriber can see, and published by handing over its offset in one step;
//!   readers only ever get whole, sent samples.
//! - **One publisher** on `sensor`, `command` and `supervisor`: exactly one I/O process,
//!   one controller, one supervisor per rig. A second simulator is refused when it asks
//!   for the `sensor` publisher ([`IpcError::AlreadyPublished`]).
//! - **Buffers of 2048** (2 s at 1 kHz) are the most a subscriber may ask for: the
//!   logger asks for all of it, to ride out a disk stall; the controller and the
//!   supervisor ask for 2 and read the newest sample.
//! - **Slots for the safety chain**: of each channel's 16 subscriber slots,
//!   [`SAFETY_SLOTS`] are kept for the processes the rig cannot run without (I/O
//!   process, controller, supervisor, and the `cranectl run` that drives them).
//!   Observers (loggers, monitors, bridges, `cranectl status`) join with
//!   [`Channel::observer`], which refuses when only the reserved slots are left
//!   ([`IpcError::ObserverLimit`]); so a flood of observers never locks a restarted
//!   supervisor out. The same holds for the publishers of `status` (every process
//!   publishes its own; observers with [`Channel::observer_publisher`]) and of
//!   `request` (an operator's e-stop and reset always get one). (Two observers joining
//!   in the same instant could both pass the count: the reserve is several slots deep
//!   for that.)
//! - **History 1 on `setpoint`**: a controller restarted mid-run gets the target of a
//!   still-running `cranectl run` or `cranectl move --hold`.
//! - **`action` answers the operator**: the process that acts on a set-point (the
//!   controller) or a request (the supervisor) publishes what it did, for whom, and
//!   why not if it refused. A `cranectl move` exits once answered, and the sample it
//!   sent lives in its memory, gone with it; the answer lives on in a long-lived
//!   publisher, so the logger records every operator action (docs/run-file.md).
//! - **`logged` paces a lockstep run by its loggers**: each logger says after every
//!   drain how far it has read the sensor channel; a lockstep simulator, which ticks
//!   far faster than 1 kHz, holds its next tick while it is more than
//!   [`LOCKSTEP_LOGGER_LAG`] ticks ahead of a live logger, so a starved logger never
//!   loses samples to the overflow. Real time never waits for it.
//! - The events `sensor-ready` (the I/O process wakes the controller and supervisor)
//!   and `answer` (they wake the I/O process) carry no data; the channels do.
//!
//! Service names are `<prefix>/<channel>`: tests and two rigs on one machine use
//! different prefixes and never share a channel.

// The errors were defined here; `crane_ipc::channels::IpcError` and the like still name
// them.
pub use crate::errors::{EventError, Iceoryx2Error, IpcError, PortError};
use crate::samples::{
    ActionSample, CommandSample, LoggedSample, RequestSample, SensorSample, SetpointSample,
    StatusSample, SupervisorSample,
};
use iceoryx2::node::NodeView;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::{Publisher, PublisherCreateError};
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::event::PortFactory as EventFactory;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;
use nix::errno::Errno;
use nix::poll::{PollFd, PollFlags, ppoll};
use nix::sys::time::TimeSpec;
use std::error::Error;
use std::fmt::Debug;
use std::os::fd::BorrowedFd;
use std::time::Duration;

/// The iceoryx2 service variant every crane process uses (inter-process, single-threaded
/// ports: each port is used by one thread only).
pub type Ipc = ipc::Service;

/// A publisher of `T` on one channel, which it names in its errors.
pub struct Pub<T: Debug + ZeroCopySend + 'static> {
    port: Publisher<Ipc, T, ()>,
    channel: &'static str,
}

/// A subscriber of `T` on one channel, which it names in its errors.
pub struct Sub<T: Debug + ZeroCopySend + 'static> {
    port: Subscriber<Ipc, T, ()>,
    channel: &'static str,
}

impl<T: Debug + Copy + ZeroCopySend + 'static> Pub<T> {
    /// The channel's name.
    pub fn channel(&self) -> &'static str {
        self.channel
    }

    /// Connect subscribers that joined since the last send, so that a channel with
    /// history hands them its samples without waiting for the next one.
    pub fn update_connections(&self) -> Result<(), PortError> {
        use iceoryx2::port::update_connections::UpdateConnections;
        self.port
            .update_connections()
            .map_err(|e| PortError::Connections(self.channel, e))
    }

    /// Publish one sample (loaned, written, sent: subscribers never see it
    /// half-written).
    #[inline]
    pub fn send(&self, value: T) -> Result<(), PortError> {
        let slot = self
            .port
            .loan_uninit()
            .map_err(|e| PortError::Loan(self.channel, e))?;
        slot.write_payload(value)
            .send()
            .map(|_| ())
            .map_err(|e| PortError::Send(self.channel, e))
    }
}

impl<T: Debug + Copy + ZeroCopySend + 'static> Sub<T> {
    /// The channel's name.
    pub fn channel(&self) -> &'static str {
        self.channel
    }

    /// Receive every waiting sample, calling `each` on each in order; returns how many.
    #[inline]
    pub fn drain(&self, mut each: impl FnMut(T)) -> Result<usize, PortError> {
        let mut n = 0;
        loop {
            match self.port.receive() {
                Ok(Some(sample)) => {
                    each(*sample);
                    n += 1;
                }
                Ok(None) => return Ok(n),
                Err(e) => return Err(PortError::Receive(self.channel, e)),
            }
        }
    }
}

/// The notifier of one event, which it names in its errors.
pub struct Notify {
    port: Notifier<Ipc>,
    event: &'static str,
}

impl Notify {
    /// Wake every listener.
    #[inline]
    pub fn notify(&self) -> Result<(), PortError> {
        self.port
            .notify()
            .map(|_| ())
            .map_err(|e| PortError::Event(self.event, EventError::Notify(e)))
    }
}

/// A listener of one event, which it names in its errors.
pub struct Listen {
    port: Listener<Ipc>,
    event: &'static str,
}

impl Listen {
    /// Wait up to `timeout` for the event (returns at once if one is pending); `true`
    /// if one came. All pending notifications are consumed.
    ///
    /// The timeout is kept to the microsecond: the wait is a `ppoll` on the listener's
    /// socket, whose timeout is an hrtimer. iceoryx2's own `timed_wait` sets
    /// `SO_RCVTIMEO`, which the kernel counts in jiffies (1 to 4 ms), and its WaitSet
    /// rounds to whole milliseconds: either would turn a 0.5 ms budget inside a 1 ms
    /// tick into several ms.
    #[inline]
    pub fn wait(&self, timeout: Duration) -> Result<bool, PortError> {
        // SAFETY: the descriptor belongs to `self.port`, which is borrowed for this
        // whole call and never closes or replaces its descriptor while it lives; the
        // raw value is only wrapped in a `BorrowedFd` bound to that borrow, never stored
        // or closed.
        #[allow(unsafe_code)]
        let fd = unsafe { BorrowedFd::borrow_raw(self.port.file_descriptor().native_handle()) };
        let mut fds = [PollFd::new(fd, PollFlags::POLLIN)];
        let ready = match ppoll(&mut fds, Some(TimeSpec::from_duration(timeout)), None) {
            Ok(n) => n > 0,
            Err(Errno::EINTR) => false,
            Err(e) => return Err(PortError::Event(self.event, EventError::Poll(e))),
        };
        if !ready {
            return Ok(false);
        }
        let mut woke = false;
        self.port
            .try_wait(|_| woke = true)
            .map_err(|e| PortError::Event(self.event, EventError::Collect(e)))?;
        Ok(woke)
    }

    /// Consume pending notifications without waiting.
    #[inline]
    pub fn clear(&self) -> Result<(), PortError> {
        self.port
            .try_wait(|_| {})
            .map(|_| ())
            .map_err(|e| PortError::Event(self.event, EventError::Collect(e)))
    }
}

/// Settings of one publish-subscribe channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ChannelSpec {
    /// The last segment of the service name.
    pub name: &'static str,
    /// Publishers allowed at once.
    pub max_publishers: usize,
    /// Subscribers allowed at once.
    pub max_subscribers: usize,
    /// The largest buffer a subscriber may ask for.
    pub max_buffer: usize,
    /// Samples a late subscriber may get from before it connected.
    pub history: usize,
}

/// The largest subscriber buffer on the per-tick channels (2 s at 1 kHz).
pub const TICK_BUFFER: usize = 2048;

/// `sensor`.
pub const SENSOR: ChannelSpec = tick_channel("sensor");
/// `command`.
pub const COMMAND: ChannelSpec = tick_channel("command");
/// `supervisor`.
pub const SUPERVISOR: ChannelSpec = tick_channel("supervisor");
/// Subscriber slots on every channel, and publisher slots on `request` and `status`.
pub const MAX_SUBSCRIBERS: usize = 16;
/// Of them, the slots observers may not take.
pub const SAFETY_SLOTS: usize = 6;

/// `setpoint`.
pub const SETPOINT: ChannelSpec = ChannelSpec {
    name: "setpoint",
    max_publishers: 8,
    max_subscribers: MAX_SUBSCRIBERS,
    max_buffer: 16,
    history: 1,
};
/// `request`.
pub const REQUEST: ChannelSpec = ChannelSpec {
    name: "request",
    max_publishers: MAX_SUBSCRIBERS,
    max_subscribers: MAX_SUBSCRIBERS,
    max_buffer: 16,
    history: 0,
};
/// `status`.
pub const STATUS: ChannelSpec = ChannelSpec {
    name: "status",
    max_publishers: MAX_SUBSCRIBERS,
    max_subscribers: MAX_SUBSCRIBERS,
    max_buffer: 64,
    history: 0,
};

/// `action`.
pub const ACTION: ChannelSpec = ChannelSpec {
    name: "action",
    max_publishers: MAX_SUBSCRIBERS,
    max_subscribers: MAX_SUBSCRIBERS,
    max_buffer: 64,
    history: 0,
};

/// `logged`.
pub const LOGGED: ChannelSpec = ChannelSpec {
    name: "logged",
    max_publishers: 8,
    max_subscribers: MAX_SUBSCRIBERS,
    max_buffer: 16,
    history: 0,
};

/// How many ticks a lockstep simulator may run ahead of the sensor `seq` a live logger
/// last said it had drained: half a tick buffer, so the other half covers the time
/// until the logger's next word (one drain period).
pub const LOCKSTEP_LOGGER_LAG: u64 = TICK_BUFFER as u64 / 2;

const fn tick_channel(name: &'static str) -> ChannelSpec {
    ChannelSpec {
        name,
        max_publishers: 1,
        max_subscribers: MAX_SUBSCRIBERS,
        max_buffer: TICK_BUFFER,
        history: 0,
    }
}

/// Event `sensor-ready`: a new sensor sample is there.
pub const SENSOR_READY: &str = "sensor-ready";
/// Event `answer`: a command or verdict is there.
pub const ANSWER: &str = "answer";

/// One publish-subscribe channel of a rig.
pub struct Channel<T: Debug + ZeroCopySend + 'static> {
    spec: ChannelSpec,
    service_name: String,
    factory: PubSubFactory<Ipc, T, ()>,
}

impl<T: Debug + Copy + ZeroCopySend + 'static> Channel<T> {
    /// The full service name.
    pub fn service_name(&self) -> &str {
        &self.service_name
    }

    /// The channel's settings.
    pub fn spec(&self) -> ChannelSpec {
        self.spec
    }

    /// A publisher; for single-publisher channels, refused while another live process
    /// holds it.
    pub fn publisher(&self, rig: &Rig) -> Result<Pub<T>, IpcError> {
        match self.factory.publisher_builder().create() {
            Ok(port) => Ok(Pub {
                port,
                channel: self.spec.name,
            }),
            Err(e) => {
                let too_many = e == PublisherCreateError::ExceedsMaxSupportedPublishers;
                if too_many && self.spec.max_publishers == 1 {
                    Err(IpcError::AlreadyPublished {
                        service: self.service_name.clone(),
                        holder: rig.publisher_holder(&self.factory),
                    })
                } else {
                    Err(IpcError::Port {
                        port: "publisher",
                        service: self.service_name.clone(),
                        source: Box::new(e),
                    })
                }
            }
        }
    }

    /// A subscriber keeping up to `buffer` samples (1 to the channel's maximum), with
    /// the channel's history if it has one.
    pub fn subscriber(&self, buffer: usize) -> Result<Sub<T>, IpcError> {
        let buffer = buffer.clamp(1, self.spec.max_buffer);
        self.factory
            .subscriber_builder()
            .buffer_size(buffer)
            .create()
            .map(|port| Sub {
                port,
                channel: self.spec.name,
            })
            .map_err(|e| IpcError::Port {
                port: "subscriber",
                service: self.service_name.clone(),
                source: Box::new(e),
            })
    }

    /// A subscriber for an observer (logger, monitor, bridge, status): as
    /// [`Channel::subscriber`], but refused while no more than [`SAFETY_SLOTS`] slots
    /// are free, so the safety chain can always join.
    pub fn observer(&self, buffer: usize) -> Result<Sub<T>, IpcError> {
        self.room_for_an_observer("subscribers", self.subscribers(), self.spec.max_subscribers)?;
        self.subscriber(buffer)
    }

    /// A publisher for an observer (a logger's status, a monitor's report requests): as
    /// [`Channel::publisher`], but refused while no more than [`SAFETY_SLOTS`] publisher
    /// slots are free, so the safety chain (every process publishes its status; an
    /// operator's e-stop and reset publish requests) can always join.
    pub fn observer_publisher(&self, rig: &Rig) -> Result<Pub<T>, IpcError> {
        self.room_for_an_observer("publishers", self.publishers(), self.spec.max_publishers)?;
        self.publisher(rig)
    }

    /// `Ok` while more than [`SAFETY_SLOTS`] of the `max` slots of `ports` are free.
    fn room_for_an_observer(
        &self,
        ports: &'static str,
        connected: usize,
        max: usize,
    ) -> Result<(), IpcError> {
        let allowed = max.saturating_sub(SAFETY_SLOTS);
        if connected < allowed {
            return Ok(());
        }
        Err(IpcError::ObserverLimit {
            service: self.service_name.clone(),
            ports,
            connected,
            allowed,
            max,
            reserved: SAFETY_SLOTS,
        })
    }

    /// Publishers connected now.
    pub fn publishers(&self) -> usize {
        self.factory.dynamic_config().number_of_publishers()
    }

    /// Subscribers connected now.
    pub fn subscribers(&self) -> usize {
        self.factory.dynamic_config().number_of_subscribers()
    }
}

/// One event service of a rig.
pub struct Event {
    name: &'static str,
    service_name: String,
    factory: EventFactory<Ipc>,
}

impl Event {
    /// A notifier.
    pub fn notifier(&self) -> Result<Notify, IpcError> {
        self.factory
            .notifier_builder()
            .create()
            .map(|port| Notify {
                port,
                event: self.name,
            })
            .map_err(|e| IpcError::Port {
                port: "notifier",
                service: self.service_name.clone(),
                source: Box::new(e),
            })
    }

    /// A listener.
    pub fn listener(&self) -> Result<Listen, IpcError> {
        self.factory
            .listener_builder()
            .create()
            .map(|port| Listen {
                port,
                event: self.name,
            })
            .map_err(|e| IpcError::Port {
                port: "listener",
                service: self.service_name.clone(),
                source: Box::new(e),
            })
    }
}

/// Open or create a service. Two processes starting at once may both try to create it;
/// the loser sees it half-created for a moment, so this retries briefly (0.5 s) before
/// giving up with the last error.
fn retrying<F, E: Error + Send + Sync + 'static>(
    service_name: &str,
    mut open: impl FnMut() -> Result<F, E>,
) -> Result<F, IpcError> {
    const ATTEMPTS: u32 = 50;
    let mut attempt = 1;
    loop {
        match open() {
            Ok(factory) => return Ok(factory),
            Err(e) if attempt == ATTEMPTS => {
                return Err(IpcError::Service {
                    service: service_name.to_string(),
                    source: Box::new(e),
                });
            }
            Err(_) => {
                attempt += 1;
                std::thread::sleep(Duration::from_millis(10));
            }
        }
    }
}

/// The directory where iceoryx2 keeps its state (nodes, services, sockets), from the
/// configuration in use.
pub fn iceoryx2_root() -> String {
    Config::global_config().global.root_path().to_string()
}

/// Make the iceoryx2 configuration file at `path` the one this process uses. Call it
/// before anything else touches iceoryx2: a process that already uses a configuration
/// cannot switch, and this says so instead of going on with the wrong one.
pub fn use_iceoryx2_config(path: &std::path::Path) -> Result<(), IpcError> {
    let shown = path.display().to_string();
    let fail = |doing: &'static str, source: Iceoryx2Error| IpcError::Iceoryx2Config {
        path: shown.clone(),
        doing,
        source,
    };
    let file =
        FilePath::new(shown.as_bytes()).map_err(|e| fail("not a valid path", Box::new(e)))?;
    let wanted = Config::from_file(&file).map_err(|e| fail("cannot be loaded", Box::new(e)))?;
    let used = Config::setup_global_config_from_file(&file)
        .map_err(|e| fail("cannot be loaded", Box::new(e)))?;
    if *used != wanted {
        return Err(IpcError::Iceoryx2ConfigInUse { path: shown });
    }
    Ok(())
}

/// A process's handle on the services of one rig (one service prefix).
pub struct Rig {
    node: Node<Ipc>,
    prefix: String,
}

/// What a process left behind when it died, as found and removed at start-up.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Cleanup {
    /// Dead nodes whose resources were removed.
    pub removed: u64,
    /// Dead nodes that could not be removed (permissions, or being removed by another).
    pub failed: u64,
}

impl Rig {
    /// Join the rig `prefix` as `process` (the node is named `process@prefix`), first
    /// removing what dead processes left behind, so a process killed with SIGKILL does
    /// not block its replacement. iceoryx2's own signal handling is off: the processes
    /// handle SIGINT/SIGTERM themselves.
    pub fn open(prefix: &str, process: &str) -> Result<(Rig, Cleanup), IpcError> {
        let node_name = format!("{process}@{prefix}");
        let name = NodeName::new(&node_name).map_err(|e| IpcError::Name {
            name: node_name.clone(),
            source: Box::new(e),
        })?;
        let node = NodeBuilder::new()
            .name(&name)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<Ipc>()
            .map_err(|e| IpcError::Node {
                node: node_name.clone(),
                source: e,
            })?;
        let state = node.try_cleanup_dead_nodes();
        let cleanup = Cleanup {
            removed: state.cleanups,
            failed: state.failed_cleanups,
        };
        Ok((
            Rig {
                node,
                prefix: prefix.to_string(),
            },
            cleanup,
        ))
    }

    /// The service prefix.
    pub fn prefix(&self) -> &str {
        &self.prefix
    }

    /// The iceoryx2 node.
    pub fn node(&self) -> &Node<Ipc> {
        &self.node
    }

    /// Full service name of a channel.
    pub fn service_name(&self, channel: &str) -> String {
        format!("{}/{channel}", self.prefix)
    }

    /// The full service name of a channel, and as an iceoryx2 `ServiceName`.
    fn iceoryx2_name(&self, channel: &str) -> Result<(String, ServiceName), IpcError> {
        let service_name = self.service_name(channel);
        let name = ServiceName::new(&service_name).map_err(|e| IpcError::Name {
            name: service_name.clone(),
            source: Box::new(e),
        })?;
        Ok((service_name, name))
    }

    fn channel<T: Debug + Copy + ZeroCopySend + 'static>(
        &self,
        spec: ChannelSpec,
    ) -> Result<Channel<T>, IpcError> {
        let (service_name, name) = self.iceoryx2_name(spec.name)?;
        let factory = retrying(&service_name, || {
            self.node
                .service_builder(&name)
                .publish_subscribe::<T>()
                .enable_safe_overflow(true)
                .max_publishers(spec.max_publishers)
                .max_subscribers(spec.max_subscribers)
                .subscriber_max_buffer_size(spec.max_buffer)
                .subscriber_max_borrowed_samples(2)
                .history_size(spec.history)
                .max_nodes(32)
                .open_or_create()
        })?;
        Ok(Channel {
            spec,
            service_name,
            factory,
        })
    }

    fn event(&self, channel: &'static str) -> Result<Event, IpcError> {
        let (service_name, name) = self.iceoryx2_name(channel)?;
        let factory = retrying(&service_name, || {
            self.node
                .service_builder(&name)
                .event()
                .max_notifiers(8)
                .max_listeners(8)
                .max_nodes(32)
                .disable_notifier_created_event()
                .disable_notifier_dropped_event()
                .disable_notifier_dead_event()
                .open_or_create()
        })?;
        Ok(Event {
            name: channel,
            service_name,
            factory,
        })
    }

    /// `sensor`.
    pub fn sensor(&self) -> Result<Channel<SensorSample>, IpcError> {
        self.channel(SENSOR)
    }
    /// `command`.
    pub fn command(&self) -> Result<Channel<CommandSample>, IpcError> {
        self.channel(COMMAND)
    }
    /// `supervisor`.
    pub fn supervisor(&self) -> Result<Channel<SupervisorSample>, IpcError> {
        self.channel(SUPERVISOR)
    }
    /// `setpoint`.
    pub fn setpoint(&self) -> Result<Channel<SetpointSample>, IpcError> {
        self.channel(SETPOINT)
    }
    /// `request`.
    pub fn request(&self) -> Result<Channel<RequestSample>, IpcError> {
        self.channel(REQUEST)
    }
    /// `status`.
    pub fn status(&self) -> Result<Channel<StatusSample>, IpcError> {
        self.channel(STATUS)
    }
    /// `action`.
    pub fn action(&self) -> Result<Channel<ActionSample>, IpcError> {
        self.channel(ACTION)
    }
    /// `logged`.
    pub fn logged(&self) -> Result<Channel<LoggedSample>, IpcError> {
        self.channel(LOGGED)
    }
    /// Event `sensor-ready`.
    pub fn sensor_ready(&self) -> Result<Event, IpcError> {
        self.event(SENSOR_READY)
    }
    /// Event `answer`.
    pub fn answer(&self) -> Result<Event, IpcError> {
        self.event(ANSWER)
    }

    /// Who holds the publisher of a channel: "crane-sim@prefix (pid 1234)".
    fn publisher_holder<T: Debug + ZeroCopySend + 'static>(
        &self,
        factory: &PubSubFactory<Ipc, T, ()>,
    ) -> String {
        let mut owners = Vec::new();
        factory.dynamic_config().list_publishers(|p| {
            owners.push(p.node_id);
            CallbackProgression::Continue
        });
        let mut found = Vec::new();
        let _ = Node::<Ipc>::list(self.node.config(), |state| {
            if let NodeState::Alive(view) = &state
                && owners.contains(view.id())
                && let Some(d) = view.details()
            {
                found.push(format!("{} (pid {})", d.name(), d.process_id().value()));
            }
            CallbackProgression::Continue
        });
        if found.is_empty() {
            "another process".to_string()
        } else {
            found.join(", ")
        }
    }

    /// The crane processes alive on this rig now: `(process name, pid)`.
    pub fn alive_processes(&self) -> Vec<(String, i32)> {
        let suffix = format!("@{}", self.prefix);
        let mut out = Vec::new();
        let _ = Node::<Ipc>::list(self.node.config(), |state| {
            if let NodeState::Alive(view) = &state
                && let Some(d) = view.details()
            {
                let name = d.name().as_str().to_string();
                if let Some(process) = name.strip_suffix(&suffix) {
                    out.push((process.to_string(), d.process_id().value()));
                }
            }
            CallbackProgression::Continue
        });
        out.sort();
        out
    }
}
