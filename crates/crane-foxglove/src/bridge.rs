//! `crane-bridge`: the rig live in Foxglove, over the Foxglove WebSocket protocol.
//!
//! Never in the safety chain: the bridge subscribes to every channel through observer
//! slots, runs SCHED_OTHER, and wakes every [`DRAIN_NS`] to take what came (the
//! channels' safe overflow means a slow bridge loses samples, never slows the tick).
//! Each sample goes to its topic ([`crate::Topics`]); a topic no client subscribed to
//! costs nothing but the drain. It answers `report` requests like the other processes,
//! outlives the runs (a stop for every process ends a run, not the live view; a stop
//! addressed to `crane-bridge`, or a signal, stops it), and reports, when it stops, the
//! samples it received and the ones it saw missing (gaps in `seq`) per channel.
//!
//! This is the crate's only module that talks to the rig's channels.

use crate::{Clock, FoxgloveError, TOPICS, Topics};
use crane_config::Config;
use crane_ipc::channels::TICK_BUFFER;
use crane_ipc::{
    ActionSample, CommandSample, ProcessKind, RequestKind, RequestSample, Rig, SensorSample,
    SetpointSample, StatusSample, SupervisorSample,
};
use crane_node::NodeError;
use crane_node::runner::{self, Flow, Operator, Run, Scheduling, Setup, Task};
use crane_node::status::Counters;
use crane_runs::export;
use crane_tick::{Shutdown, TimingStats, monotonic_ns, sleep_until_ns};
use foxglove::{Context, WebSocketServerHandle};
use serde::Serialize;
use std::net::SocketAddr;
use std::time::{SystemTime, UNIX_EPOCH};

/// How often the bridge takes what came: 10 ms, 100 frames a second at most in a
/// client, more than a plot panel draws.
pub const DRAIN_NS: u64 = 10_000_000;

/// How the bridge is started.
#[derive(Debug, Clone)]
pub struct BridgeOptions {
    /// Where the WebSocket server listens (port 0: a free one, printed when it starts).
    pub listen: SocketAddr,
}

/// Why the bridge stopped or could not start.
#[derive(Debug, thiserror::Error)]
pub enum BridgeError {
    /// The rig's side: channels, ports.
    #[error(transparent)]
    Node(#[from] NodeError),
    /// The Foxglove side: the server or a topic.
    #[error(transparent)]
    Foxglove(#[from] FoxgloveError),
}

/// One channel's tally: samples received and samples missing between them.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct Tally {
    /// Samples received.
    pub received: u64,
    /// Samples missing: gaps in `seq` between received ones (lost to overflow while
    /// the bridge was slow, or sent before it joined between two it got).
    pub missing: u64,
    #[serde(skip)]
    last_seq: Option<u64>,
}

impl Tally {
    /// Count a sample with sequence number `seq` (a restart of the publisher, a `seq`
    /// lower than the last, starts counting afresh).
    fn note(&mut self, seq: u64) {
        self.received += 1;
        if let Some(last) = self.last_seq
            && seq > last
        {
            self.missing += seq - last - 1;
        }
        self.last_seq = Some(seq);
    }
}

/// What the bridge reports when it stops: one JSON line on stdout.
#[derive(Debug, Serialize)]
pub struct BridgeReport {
    /// `crane-bridge`.
    pub process: &'static str,
    /// The address it served.
    pub listen: String,
    /// Per channel, in [`TOPICS`] order.
    pub channels: Vec<(String, Tally)>,
    /// Clients connected when it stopped.
    pub clients_at_stop: usize,
}

/// Run the bridge for the rig of `config` until a stop request or a signal.
/// `serving` is called once with the address the server listens on.
pub fn run_bridge(
    config: &Config,
    opts: &BridgeOptions,
    shutdown: &Shutdown,
    serving: impl FnOnce(SocketAddr),
) -> Result<BridgeReport, BridgeError> {
    let ctx = Context::new();
    let clock = Clock {
        monotonic_ns: monotonic_ns(),
        unix_ns: SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos() as u64),
    };
    let topics = Topics::new(
        &ctx,
        export::Context::live(clock.monotonic_ns, config.control.kind),
        clock,
    )?;
    let server = ctx
        .websocket_server()
        .name(format!("crane-bridge {}", config.runtime.service_prefix))
        .bind(opts.listen.ip().to_string(), opts.listen.port())
        .start_blocking()
        .map_err(|source| FoxgloveError::Sdk {
            what: format!("starting the WebSocket server on {}", opts.listen),
            source,
        })?;
    let listening = SocketAddr::new(opts.listen.ip(), server.port());
    serving(listening);
    let setup = Setup {
        process: ProcessKind::Bridge,
        prefix: &config.runtime.service_prefix,
        scheduling: Scheduling::Observer,
    };
    let report = runner::run(setup, |rig| {
        BridgeTask::open(rig, topics, server, listening, shutdown)
    })?;
    Ok(report)
}

/// The observer subscriptions of the bridge.
struct Subs {
    sensor: crane_ipc::Sub<SensorSample>,
    command: crane_ipc::Sub<CommandSample>,
    verdict: crane_ipc::Sub<SupervisorSample>,
    setpoint: crane_ipc::Sub<SetpointSample>,
    status: crane_ipc::Sub<StatusSample>,
    action: crane_ipc::Sub<ActionSample>,
}

struct BridgeTask<'a> {
    subs: Subs,
    topics: Topics,
    server: Option<WebSocketServerHandle>,
    listening: SocketAddr,
    shutdown: &'a Shutdown,
    tallies: [Tally; TOPICS.len()],
    next_ns: u64,
    stop: bool,
    no_timing: TimingStats,
}

impl<'a> BridgeTask<'a> {
    fn open(
        rig: &Rig,
        topics: Topics,
        server: WebSocketServerHandle,
        listening: SocketAddr,
        shutdown: &'a Shutdown,
    ) -> Result<Self, NodeError> {
        // A tick channel's buffer holds 2 s: the bridge rides out a stall of its own.
        let subs = Subs {
            sensor: rig.sensor()?.observer(TICK_BUFFER)?,
            command: rig.command()?.observer(TICK_BUFFER)?,
            verdict: rig.supervisor()?.observer(TICK_BUFFER)?,
            setpoint: rig.setpoint()?.observer(16)?,
            status: rig.status()?.observer(64)?,
            action: rig
                .action()?
                .observer(crane_ipc::channels::ACTION.max_buffer)?,
        };
        Ok(BridgeTask {
            subs,
            topics,
            server: Some(server),
            listening,
            shutdown,
            tallies: [Tally::default(); TOPICS.len()],
            next_ns: monotonic_ns(),
            stop: false,
            no_timing: TimingStats::new(),
        })
    }

    /// Take every waiting sample of every channel to its topic.
    fn drain(&mut self) -> Result<(), NodeError> {
        let (t, topics, s) = (&mut self.tallies, &self.topics, &self.subs);
        s.sensor.drain(|x| {
            t[0].note(x.seq);
            topics.sensor(&x);
        })?;
        s.command.drain(|x| {
            t[1].note(x.seq);
            topics.command(&x);
        })?;
        s.verdict.drain(|x| {
            t[2].note(x.seq);
            topics.verdict(&x);
        })?;
        s.setpoint.drain(|x| {
            t[3].note(x.seq);
            topics.setpoint(&x);
        })?;
        s.status.drain(|x| {
            // Status samples have no seq: each is a process's answer.
            t[5].received += 1;
            topics.status(&x);
        })?;
        s.action.drain(|x| {
            t[6].received += 1;
            topics.action(&x);
        })?;
        Ok(())
    }
}

/// Whether `q` stops the bridge: a stop addressed to it by name. A stop for every
/// process ends a run (`cranectl run` stops its rig so), and the live view outlives
/// runs: a Foxglove layout stays connected from one move to the next.
fn is_stop_for_the_bridge(q: &RequestSample) -> bool {
    q.kind() == Ok(RequestKind::Stop) && q.target_process == ProcessKind::Bridge.code()
}

impl Task for BridgeTask<'_> {
    type Report = BridgeReport;

    fn started(&mut self, run: &Run) {
        tracing::info!(
            listen = %self.listening,
            "{} running, {}: Foxglove WebSocket on ws://{}",
            run.process,
            run.scheduling,
            self.listening
        );
    }

    fn step(&mut self, operator: &mut Operator) -> Result<Flow, NodeError> {
        sleep_until_ns(self.next_ns);
        self.next_ns += DRAIN_NS;
        let now = monotonic_ns();
        if self.next_ns < now {
            // Stalled for more than a period: no burst of catch-up steps.
            self.next_ns = now + DRAIN_NS;
        }
        let (tally, topics) = (&mut self.tallies[4], &self.topics);
        let mut stop_for_me = false;
        operator.requests_each(|q: &RequestSample| {
            tally.note(q.seq);
            topics.request(q);
            stop_for_me |= is_stop_for_the_bridge(q);
        })?;
        self.stop |= stop_for_me || self.shutdown.requested();
        self.drain()?;
        Ok(if self.stop {
            Flow::Stop
        } else {
            Flow::Continue
        })
    }

    fn status(&self) -> (Counters, &TimingStats) {
        let counters = Counters::without_overruns(
            self.tallies[0].received,
            self.tallies.iter().map(|t| t.missing).sum(),
        );
        (counters, &self.no_timing)
    }

    fn finish(mut self, _run: Run) -> Result<BridgeReport, NodeError> {
        let clients_at_stop = self.server.as_ref().map_or(0, |s| s.client_count());
        if let Some(server) = self.server.take() {
            server.stop().wait_blocking();
        }
        Ok(BridgeReport {
            process: ProcessKind::Bridge.binary(),
            listen: self.listening.to_string(),
            channels: TOPICS
                .iter()
                .map(|n| (*n).to_string())
                .zip(self.tallies)
                .collect(),
            clients_at_stop,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_a_stop_addressed_to_the_bridge_stops_it() {
        let q = |kind, target: Option<ProcessKind>| RequestSample::new(kind, target, 1);
        assert!(is_stop_for_the_bridge(&q(
            RequestKind::Stop,
            Some(ProcessKind::Bridge)
        )));
        assert!(!is_stop_for_the_bridge(&q(RequestKind::Stop, None)));
        assert!(!is_stop_for_the_bridge(&q(
            RequestKind::Stop,
            Some(ProcessKind::Logger)
        )));
        assert!(!is_stop_for_the_bridge(&q(
            RequestKind::Estop,
            Some(ProcessKind::Bridge)
        )));
    }

    #[test]
    fn a_tally_counts_gaps_and_restarts() {
        let mut t = Tally::default();
        for seq in [0, 1, 2, 5, 6, 0, 1] {
            t.note(seq);
        }
        assert_eq!(t.received, 7);
        assert_eq!(t.missing, 2, "3 and 4; a restart at 0 is no gap");
    }
}
