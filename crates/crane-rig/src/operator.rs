//! The operator's protocol, as `cranectl move`, `estop` and `reset` speak it to a
//! running rig over its channels (docs/safety.md, docs/operations.md); `status` is
//! [`crate::status`].

use crate::RigError;
use crane_envelope::Check;
use crane_ipc::{
    Outcome, ProcessKind, Reason, RequestKind, RequestSample, Rig, SetpointSample,
    SupervisorSample, SupervisorState,
};
use crane_runs::reason_text;
use crane_tick::monotonic_ns;
use serde::Serialize;
use std::time::{Duration, Instant};

/// How long to wait for the supervisor's first verdict, and for its answer.
pub const ANSWER_TIMEOUT: Duration = Duration::from_secs(2);

/// Publish one operator request.
pub fn request(
    publisher: &crane_ipc::Pub<RequestSample>,
    kind: RequestKind,
    target: Option<ProcessKind>,
) -> Result<(), RigError> {
    publisher.send(RequestSample::new(kind, target, monotonic_ns()))?;
    Ok(())
}

/// The newest verdict waiting on `sub`, waiting up to `timeout` for one.
pub fn latest(
    sub: &crane_ipc::Sub<SupervisorSample>,
    timeout: Duration,
) -> Result<Option<SupervisorSample>, RigError> {
    let until = Instant::now() + timeout;
    loop {
        let mut newest = None;
        sub.drain(|v| newest = Some(v))?;
        if newest.is_some() || Instant::now() >= until {
            return Ok(newest);
        }
        std::thread::sleep(Duration::from_millis(1));
    }
}

/// A verdict as `status --json` shows it.
#[derive(Debug, Serialize)]
pub struct SupervisorView {
    /// The tick it judged.
    pub seq: u64,
    /// Its state's name.
    pub state: &'static str,
    /// Why it is tripped (absent when armed).
    pub reason: Option<String>,
    /// Trips since it started.
    pub trips: u64,
    /// The latest trip, kept after a reset.
    pub last_trip: Option<String>,
    /// The tick of the latest trip.
    pub last_trip_tick: Option<u64>,
    /// Resets and recoveries accepted.
    pub resets: u32,
    /// Resets and recoveries refused.
    pub refusals: u32,
    /// Why the latest was refused.
    pub last_refusal: Option<String>,
    /// Operator e-stops.
    pub estops: u32,
    /// Ticks outside eq. (15) in warn mode, and the latest bound broken.
    pub eq15_warnings: u32,
    /// The bound the latest warning broke.
    pub last_eq15_warning: Option<&'static str>,
}

impl From<&SupervisorSample> for SupervisorView {
    fn from(v: &SupervisorSample) -> Self {
        let state = v.state();
        let tripped = !v.permits_force();
        SupervisorView {
            seq: v.seq,
            state: state.map_or("unknown", SupervisorState::name),
            reason: tripped.then(|| reason_text(v.reason, v.value, v.limit)),
            trips: v.trips,
            last_trip: (v.trip_seq != crane_ipc::NO_TICK)
                .then(|| reason_text(v.last_reason, v.last_value, v.last_limit)),
            last_trip_tick: (v.trip_seq != crane_ipc::NO_TICK).then_some(v.trip_seq),
            resets: v.resets,
            refusals: v.refusals,
            last_refusal: (v.refusals > 0)
                .then(|| reason_text(v.refusal, v.refusal_value, v.refusal_limit)),
            estops: v.estops,
            eq15_warnings: v.warnings,
            last_eq15_warning: Check::from_code(v.warning).map(Check::name),
        }
    }
}

/// The supervisor lines of `status`.
pub fn supervisor_text(v: Option<&SupervisorView>) -> String {
    let Some(v) = v else {
        return "  supervisor: no verdict (none running, or no I/O process ticking): the I/O \
                process holds its safe state\n"
            .into();
    };
    let mut out = match &v.reason {
        None if v.state == "recovering" => format!(
            "  supervisor at tick {}: RECOVERING (the recovery law holds the trolley and \
             damps the swing; armed once at rest)\n",
            v.seq
        ),
        None => format!("  supervisor at tick {}: ARMED\n", v.seq),
        Some(r) => format!("  supervisor at tick {}: TRIPPED, {r}\n", v.seq),
    };
    out.push_str(&format!(
        "    {} trips, {} resets and recoveries accepted, {} refused, {} e-stops\n",
        v.trips, v.resets, v.refusals, v.estops
    ));
    if let (Some(t), Some(k)) = (&v.last_trip, v.last_trip_tick) {
        out.push_str(&format!("    last trip at tick {k}: {t}\n"));
    }
    if let Some(r) = &v.last_refusal {
        out.push_str(&format!("    last refused reset: {r}\n"));
    }
    if let Some(w) = v.last_eq15_warning {
        out.push_str(&format!(
            "    eq. (15) warnings: {} ticks, the latest on the {w}\n",
            v.eq15_warnings
        ));
    }
    out
}

/// What came of a reset.
pub enum ResetOutcome {
    /// Accepted: the verdict that shows it.
    Armed(SupervisorSample),
    /// Refused: the verdict with the reason.
    Refused(SupervisorSample),
}

/// Ask the supervisor whose verdict `baseline` is for a reset, and wait for its answer.
pub fn reset_supervisor(
    request_pub: &crane_ipc::Pub<RequestSample>,
    sub: &crane_ipc::Sub<SupervisorSample>,
    baseline: &SupervisorSample,
) -> Result<ResetOutcome, RigError> {
    ask_supervisor(request_pub, sub, baseline, RequestKind::Reset)
}

/// Send the supervisor a reset or a recovery request (`kind`) and wait for its answer.
pub fn ask_supervisor(
    request_pub: &crane_ipc::Pub<RequestSample>,
    sub: &crane_ipc::Sub<SupervisorSample>,
    baseline: &SupervisorSample,
    kind: RequestKind,
) -> Result<ResetOutcome, RigError> {
    request(request_pub, kind, Some(ProcessKind::Supervisor))?;
    let until = Instant::now() + ANSWER_TIMEOUT;
    while Instant::now() < until {
        let mut answer = None;
        sub.drain(|v| {
            if answer.is_none() {
                if v.resets > baseline.resets {
                    answer = Some(ResetOutcome::Armed(v));
                } else if v.refusals > baseline.refusals {
                    answer = Some(ResetOutcome::Refused(v));
                }
            }
        })?;
        if let Some(a) = answer {
            return Ok(a);
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    Err(RigError::Failed(format!(
        "the supervisor did not answer the reset within {} s (is the I/O process ticking?)",
        ANSWER_TIMEOUT.as_secs()
    )))
}

/// `cranectl estop`: trip the supervisor on `prefix` at once; its verdict that confirms
/// it.
pub fn estop(prefix: &str) -> Result<SupervisorSample, RigError> {
    let (rig, _) = Rig::open(prefix, "cranectl-estop")?;
    let sub = rig.supervisor()?.subscriber(64)?;
    let request_pub = rig.request()?.publisher(&rig)?;
    let sent_ns = monotonic_ns();
    request(
        &request_pub,
        RequestKind::Estop,
        Some(ProcessKind::Supervisor),
    )?;
    let until = Instant::now() + ANSWER_TIMEOUT;
    let mut resent = false;
    while Instant::now() < until {
        let mut confirmed = None;
        sub.drain(|v| {
            if v.stamp_ns > sent_ns && !v.permits_force() && v.estops > 0 {
                confirmed = Some(v);
            }
        })?;
        if let Some(v) = confirmed {
            return Ok(v);
        }
        if !resent && Instant::now() + ANSWER_TIMEOUT / 2 > until {
            // A supervisor that connected to the request channel just now may have
            // missed the first one.
            request(
                &request_pub,
                RequestKind::Estop,
                Some(ProcessKind::Supervisor),
            )?;
            resent = true;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    Err(RigError::Failed(format!(
        "no supervisor on prefix {prefix:?} confirmed the e-stop within {} s; without \
         verdicts the I/O process holds its safe state, but check the rig",
        ANSWER_TIMEOUT.as_secs()
    )))
}

/// How often `reset --wait` asks again while the crane is not at rest yet.
const RETRY_INTERVAL: Duration = Duration::from_millis(100);

/// What `cranectl reset` asks of the supervisor.
#[derive(Debug, Clone, Copy)]
pub struct ResetRequest {
    /// A supervised recovery instead of a reset.
    pub recover: bool,
    /// Wait: a reset asks again while the crane is not at rest yet; a recovery is
    /// followed until it ends.
    pub wait: bool,
    /// How long to wait, in seconds.
    pub timeout_s: u64,
}

/// A supervisor's session of `cranectl reset`: its channels and its newest verdict.
pub struct Resetting {
    /// The rig's prefix.
    pub prefix: String,
    sub: crane_ipc::Sub<SupervisorSample>,
    request_pub: crane_ipc::Pub<RequestSample>,
    baseline: SupervisorSample,
    _rig: Rig,
}

impl Resetting {
    /// Open the rig on `prefix` and wait for the supervisor's first verdict.
    pub fn open(prefix: String) -> Result<Self, RigError> {
        let (rig, _) = Rig::open(&prefix, "cranectl-reset")?;
        let sub = rig.supervisor()?.subscriber(64)?;
        let request_pub = rig.request()?.publisher(&rig)?;
        let Some(baseline) = latest(&sub, ANSWER_TIMEOUT)? else {
            return Err(RigError::Failed(format!(
                "no supervisor verdict on prefix {prefix:?} within {} s: is crane-supervisor \
                 running, and the I/O process ticking?",
                ANSWER_TIMEOUT.as_secs()
            )));
        };
        Ok(Resetting {
            prefix,
            sub,
            request_pub,
            baseline,
            _rig: rig,
        })
    }

    /// Ask for the reset or recovery until the supervisor accepts (its verdict then: armed
    /// or recovering), or refuses for good (an error that says why, and what to do).
    pub fn ask(
        &mut self,
        ask: ResetRequest,
        deadline: Instant,
    ) -> Result<SupervisorSample, RigError> {
        let prefix = &self.prefix;
        let (kind, what) = if ask.recover {
            (RequestKind::Recover, "recovery")
        } else {
            (RequestKind::Reset, "reset")
        };
        loop {
            match ask_supervisor(&self.request_pub, &self.sub, &self.baseline, kind)? {
                ResetOutcome::Armed(v) => return Ok(v),
                ResetOutcome::Refused(v) => {
                    let not_at_rest = v.refusal().is_ok_and(Reason::is_not_at_rest);
                    let why = reason_text(v.refusal, v.refusal_value, v.refusal_limit);
                    if ask.wait && !ask.recover && not_at_rest && Instant::now() < deadline {
                        self.baseline = v;
                        std::thread::sleep(RETRY_INTERVAL);
                        continue;
                    }
                    let hint = if not_at_rest && !ask.recover {
                        "; `cranectl reset --recover` brings it to rest under supervision"
                    } else {
                        ""
                    };
                    let waited = if ask.wait && not_at_rest && !ask.recover {
                        format!(" (still, after waiting {} s)", ask.timeout_s)
                    } else {
                        String::new()
                    };
                    return Err(RigError::Failed(format!(
                        "{what} refused by the supervisor on prefix {prefix}{waited}: {why}{hint}"
                    )));
                }
            }
        }
    }

    /// Follow the recovery `accepted` began ([`wait_for_recovery`]).
    pub fn follow_recovery(
        &self,
        accepted: &SupervisorSample,
        started: Instant,
        deadline: Instant,
    ) -> Result<SupervisorSample, RigError> {
        wait_for_recovery(&self.prefix, &self.sub, accepted, started, deadline)
    }
}

/// `reset --recover --wait`: follow the recovery that `accepted` began until the
/// supervisor arms (its verdict then), trips again, or `deadline` passes.
pub fn wait_for_recovery(
    prefix: &str,
    sub: &crane_ipc::Sub<SupervisorSample>,
    accepted: &SupervisorSample,
    started: Instant,
    deadline: Instant,
) -> Result<SupervisorSample, RigError> {
    let mut newest = *accepted;
    while Instant::now() < deadline {
        let mut ended = None;
        sub.drain(|v| {
            if ended.is_none() && v.seq >= accepted.seq {
                newest = v;
                if v.trips > accepted.trips || v.state() != Ok(SupervisorState::Recovering) {
                    ended = Some(v);
                }
            }
        })?;
        match ended {
            Some(v) if v.state() == Ok(SupervisorState::Armed) => return Ok(v),
            Some(v) => {
                return Err(RigError::Failed(format!(
                    "the recovery on prefix {prefix} ended TRIPPED at tick {}: {}",
                    v.seq,
                    reason_text(v.reason, v.value, v.limit)
                )));
            }
            None => std::thread::sleep(Duration::from_millis(1)),
        }
    }
    Err(RigError::Failed(format!(
        "the recovery on prefix {prefix} had not ended after {:.0} s (at tick {}: {}); the \
         supervisor is still recovering",
        started.elapsed().as_secs_f64(),
        newest.seq,
        newest.state().map_or("unknown", SupervisorState::name)
    )))
}

/// How long `move` waits for the controller to take the target.
const ACK_TIMEOUT: Duration = Duration::from_secs(5);

/// The rail's allowed travel, as the configuration gives it (`supervisor.rail_min_m`
/// and `supervisor.rail_max_m`): a target outside it is refused before it is sent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rail {
    /// Lowest position allowed, m.
    pub min_m: f64,
    /// Highest position allowed, m.
    pub max_m: f64,
}

/// What came of `cranectl move`.
#[derive(Debug, Clone, Copy)]
pub struct MoveTaken {
    /// The tick at which the controller took the target.
    pub tick: u64,
    /// The supervisor's state when it did (recovering: the move waits for the
    /// recovery to end).
    pub state: Option<SupervisorState>,
}

/// `cranectl move`: send the controller on `prefix` a new target within `rail`, and wait
/// for its answer. Refused before sending: a target outside the rail (an input error)
/// and a tripped supervisor (reset first); refused by the controller: its reason.
pub fn move_to(prefix: &str, target_m: f64, rail: Rail) -> Result<MoveTaken, RigError> {
    if !(target_m >= rail.min_m && target_m <= rail.max_m) {
        return Err(RigError::Input(format!(
            "target {target_m} m is outside the rail: supervisor.rail_min_m = {} m <= target \
             <= supervisor.rail_max_m = {} m",
            rail.min_m, rail.max_m
        )));
    }
    let (rig, _) = Rig::open(prefix, "cranectl-move")?;
    let setpoint = rig.setpoint()?;
    if setpoint.subscribers() == 0 {
        return Err(RigError::Failed(format!(
            "no controller is running on prefix {prefix:?}: nothing would follow the set-point"
        )));
    }
    let verdicts = rig.supervisor()?.observer(4)?;
    match latest(&verdicts, ANSWER_TIMEOUT)? {
        None => {
            return Err(RigError::Failed(format!(
                "no supervisor verdict on prefix {prefix:?} within {} s: without one the I/O \
                 process holds its safe state and nothing would move",
                ANSWER_TIMEOUT.as_secs()
            )));
        }
        Some(v) if !v.permits_force() => {
            return Err(RigError::Failed(format!(
                "the supervisor on prefix {prefix} is TRIPPED ({}): nothing would move; \
                 reset first (`cranectl reset`, or `cranectl reset --recover`)",
                reason_text(v.reason, v.value, v.limit)
            )));
        }
        Some(_) => {}
    }
    let answers = rig
        .action()?
        .observer(crane_ipc::channels::ACTION.max_buffer)?;
    let publisher = setpoint.publisher(&rig)?;
    let sent = SetpointSample::new(target_m, monotonic_ns());
    publisher.send(sent)?;
    // The sample lives in this publisher's memory: stay until the controller has
    // answered it (and the answer, which the logger records, lives in the controller's).
    let until = Instant::now() + ACK_TIMEOUT;
    while Instant::now() < until {
        let mut answer = None;
        answers.drain(|a| {
            if a.answers_setpoint(&sent) {
                answer = Some(a);
            }
        })?;
        match answer {
            Some(a) if a.outcome() == Ok(Outcome::Accepted) => {
                return Ok(MoveTaken {
                    tick: a.tick,
                    state: a.state(),
                });
            }
            Some(a) => {
                return Err(RigError::Failed(format!(
                    "the controller on prefix {prefix} refused the target {target_m} m: {}",
                    reason_text(a.reason, a.value, a.limit)
                )));
            }
            None => std::thread::sleep(Duration::from_millis(2)),
        }
    }
    Err(RigError::Failed(format!(
        "the controller on prefix {prefix:?} did not take the target within {} s (is the I/O process ticking?)",
        ACK_TIMEOUT.as_secs()
    )))
}
