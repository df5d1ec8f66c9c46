//! The one shape of the process loops: a task inside a runtime (copper-rs keeps its
//! tasks pure and lets the runtime schedule them; so does this).
//!
//! [`run`] does what every loop does around its own work, in this order:
//! 1. join the rig (logging what dead processes left behind);
//! 2. let the task open its own ports ([`Task`] is built by the caller's `open`), then
//!    open the operator's ports: requests in, status out (as an observer for
//!    [`Scheduling::Observer`]);
//! 3. enter real time (or not: [`Scheduling`]) and let the task say it runs;
//! 4. loop: beat the watchdog's heartbeat, run one [`Task::step`], publish a status
//!    sample if a step saw a `report` request, tell systemd it is ready after the
//!    first step; until a step says [`Flow::Stop`] or fails;
//! 5. hand the task what its exit report needs ([`Run`]).
//!
//! The task decides when in its step to read the requests ([`Operator::requests`]),
//! because the loops read them at different points of their work (the supervisor
//! before judging, the I/O process after applying the force). The loop itself
//! allocates nothing, takes no lock and does no I/O beyond the step's.

use crate::error::NodeError;
use crate::realtime::{realtime_config, scheduling};
use crate::request::{Requests, requests};
use crate::status::{Counters, status_sample};
use crane_config::ProcessRealtime;
use crane_ipc::{ProcessKind, RequestSample, Rig, StatusSample};
use crane_tick::{SchedPolicy, TimingStats, enter_realtime};

/// Requests waiting for a process, at most (a `cranectl` burst, not a tick channel).
const REQUEST_BUFFER: usize = 16;

/// How a process is scheduled.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Scheduling<'a> {
    /// Real time with the process's `[runtime.*]` settings (refused: an error if they
    /// require it).
    Realtime(&'a ProcessRealtime),
    /// Lockstep simulation: in the safety chain, but SCHED_OTHER.
    Lockstep,
    /// An observer (the logger): SCHED_OTHER and never in the safety chain, so its
    /// operator ports are observer ports, which never take a slot the chain needs.
    Observer,
}

/// Who runs and how.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Setup<'a> {
    /// The process.
    pub process: ProcessKind,
    /// The rig's iceoryx2 service prefix.
    pub prefix: &'a str,
    /// Its scheduling.
    pub scheduling: Scheduling<'a>,
}

/// What the runner learnt on the way, for the task's log line and exit report.
#[derive(Debug, Clone, PartialEq)]
pub struct Run {
    /// The process's binary name (`crane-sim`, ...).
    pub process: &'static str,
    /// The policy in force.
    pub policy: SchedPolicy,
    /// The scheduling described for the report.
    pub scheduling: String,
    /// Dead processes' iceoryx2 resources removed at start-up.
    pub cleaned_up: u64,
}

/// What the runner does after a step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flow {
    /// Run the next step.
    Continue,
    /// The loop is over.
    Stop,
}

/// One process's own work, as the runner calls it.
pub trait Task {
    /// What the process reports when it stops.
    type Report;
    /// Once, with real time entered and before the first step: log that it runs.
    fn started(&mut self, run: &Run);
    /// One turn of the loop: wait for its trigger (a deadline, a sample, a period),
    /// do the work, read requests where the loop reads them. Called from the real-time
    /// thread: allocates nothing, takes no lock, logs nothing.
    fn step(&mut self, operator: &mut Operator) -> Result<Flow, NodeError>;
    /// The counters and timing of a status sample.
    fn status(&self) -> (Counters, &TimingStats);
    /// The loop is over: the exit report (the logger still writes its end record).
    fn finish(self, run: Run) -> Result<Self::Report, NodeError>;
}

/// The operator's side of a loop: the requests addressed to it, and whether one asked
/// for a status sample.
pub struct Operator {
    process: ProcessKind,
    requests: crane_ipc::Sub<RequestSample>,
    report_asked: bool,
}

impl Operator {
    /// The waiting requests for this process.
    #[inline]
    pub fn requests(&mut self) -> Result<Requests, NodeError> {
        self.requests_each(|_| {})
    }

    /// The waiting requests for this process, handing every request sample (for any
    /// process) to `each` on the way.
    #[inline]
    pub fn requests_each(
        &mut self,
        each: impl FnMut(&RequestSample),
    ) -> Result<Requests, NodeError> {
        let asked = requests(&self.requests, self.process, each)?;
        self.report_asked |= asked.report;
        Ok(asked)
    }
}

/// Join the rig `prefix` as `process`, logging what dead processes left behind and
/// was removed.
pub fn join(prefix: &str, process: &str) -> Result<(Rig, crane_ipc::Cleanup), NodeError> {
    let (rig, cleanup) = Rig::open(prefix, process)?;
    if cleanup.removed > 0 || cleanup.failed > 0 {
        tracing::warn!(
            removed = cleanup.removed,
            failed = cleanup.failed,
            "removed the iceoryx2 resources of dead processes"
        );
    }
    Ok((rig, cleanup))
}

/// Run the task `open` builds on the rig of `setup` until a step stops it, and return
/// its report (see the module's description for the order of things).
pub fn run<T: Task>(
    setup: Setup<'_>,
    open: impl FnOnce(&Rig) -> Result<T, NodeError>,
) -> Result<T::Report, NodeError> {
    let process = setup.process.binary();
    let (rig, cleanup) = join(setup.prefix, process)?;
    // The task's ports first: a second I/O process or supervisor stops at its own
    // publisher before it touches anything else.
    let mut task = open(&rig)?;
    let observer = setup.scheduling == Scheduling::Observer;
    let (request_ch, status_ch) = (rig.request()?, rig.status()?);
    let (request_sub, status_pub): (_, crane_ipc::Pub<StatusSample>) = if observer {
        (
            request_ch.observer(REQUEST_BUFFER)?,
            status_ch.observer_publisher(&rig)?,
        )
    } else {
        (
            request_ch.subscriber(REQUEST_BUFFER)?,
            status_ch.publisher(&rig)?,
        )
    };
    let mut operator = Operator {
        process: setup.process,
        requests: request_sub,
        report_asked: false,
    };

    let guard = match setup.scheduling {
        Scheduling::Realtime(p) => Some(enter_realtime(process, &realtime_config(p))?),
        Scheduling::Lockstep | Scheduling::Observer => None,
    };
    let (policy, described) = match &guard {
        None if observer => (
            SchedPolicy::Other,
            "SCHED_OTHER (not in the safety chain)".to_string(),
        ),
        _ => scheduling(guard.as_ref().map(|g| g.grant())),
    };
    let run = Run {
        process,
        policy,
        scheduling: described,
        cleaned_up: cleanup.removed,
    };
    task.started(&run);

    let mut ready = false;
    loop {
        crate::service::beat();
        let flow = task.step(&mut operator)?;
        if operator.report_asked {
            operator.report_asked = false;
            let (counters, stats) = task.status();
            status_pub.send(status_sample(setup.process, policy, counters, stats))?;
        }
        if flow == Flow::Stop {
            break;
        }
        if !ready {
            crate::service::ready();
            ready = true;
        }
    }
    let report = task.finish(run);
    drop(guard);
    report
}
