//! Operator requests (`cranectl`'s start, stop, report, e-stop, reset, recover) decoded
//! for one process.

use crate::error::NodeError;
use crane_ipc::{ProcessKind, RequestKind, RequestSample};

/// The operator requests addressed to one process since the last look.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Requests {
    /// `start` (lockstep).
    pub start: bool,
    /// `stop`.
    pub stop: bool,
    /// `report`.
    pub report: bool,
    /// `estop` (the supervisor).
    pub estop: bool,
    /// `reset` (the supervisor).
    pub reset: bool,
    /// `recover` (the supervisor).
    pub recover: bool,
    /// The newest sample of each kind, by [`RequestKind::code`]: who asked, and when
    /// (the supervisor answers them on the `action` channel).
    samples: [Option<RequestSample>; 7],
}

impl Requests {
    /// Note one request for `me`; requests for other processes and codes this build
    /// does not know are ignored.
    pub fn note(&mut self, q: &RequestSample, me: ProcessKind) {
        if !q.is_for(me) {
            return;
        }
        if let Ok(kind) = q.kind()
            && let Some(slot) = self.samples.get_mut(kind.code() as usize)
        {
            *slot = Some(*q);
        }
        match q.kind() {
            Ok(RequestKind::Start) => self.start = true,
            Ok(RequestKind::Stop) => self.stop = true,
            Ok(RequestKind::Report) => self.report = true,
            Ok(RequestKind::Estop) => self.estop = true,
            Ok(RequestKind::Reset) => self.reset = true,
            Ok(RequestKind::Recover) => self.recover = true,
            Err(_) => {}
        }
    }

    /// The newest request of `kind` noted, if any.
    pub fn sample(&self, kind: RequestKind) -> Option<RequestSample> {
        self.samples.get(kind.code() as usize).copied().flatten()
    }
}

/// Read the waiting requests for `me` (requests for every process included), handing
/// each sample to `each` on the way (the logger records them all).
#[inline]
pub fn requests(
    subscriber: &crane_ipc::Sub<RequestSample>,
    me: ProcessKind,
    mut each: impl FnMut(&RequestSample),
) -> Result<Requests, NodeError> {
    let mut r = Requests::default();
    subscriber.drain(|q| {
        each(&q);
        r.note(&q, me);
    })?;
    Ok(r)
}
