//! `cranectl estop` and `cranectl reset`, and the supervisor's verdicts as operators
//! read them (`status`, `run`). docs/safety.md.

use crate::Failure;
use crate::cli::{ResetArgs, RigSelect};
use crane_envelope::Check;
use crane_ipc::{
    ProcessKind, Reason, RequestKind, RequestSample, Rig, SupervisorSample, SupervisorState,
};
use crane_runs::reason_text;
use crane_tick::monotonic_ns;
use serde::Serialize;
use std::time::{Duration, Instant};

/// How long to wait for the supervisor's first verdict, and for its answer.
const ANSWER_TIMEOUT: Duration = Duration::from_secs(2);

/// Publish one operator request.
pub fn request(
    publisher: &crane_ipc::Pub<RequestSample>,
    kind: RequestKind,
    target: Option<ProcessKind>,
) -> Result<(), Failure> {
    publisher.send(RequestSample::new(kind, target, monotonic_ns()))?;
    Ok(())
}

/// The newest verdict waiting on `sub`, waiting up to `timeout` for one.
pub fn latest(
    sub: &crane_ipc::Sub<SupervisorSample>,
    timeout: Duration,
) -> Result<Option<SupervisorSample>, Failure> {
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
    pub seq: u64,
    pub state: &'static str,
    /// Why it is tripped (absent when armed).
    pub reason: Option<String>,
    pub trips: u64,
    /// The latest trip, kept after a reset.
    pub last_trip: Option<String>,
    pub last_trip_tick: Option<u64>,
    pub resets: u32,
    pub refusals: u32,
    pub last_refusal: Option<String>,
    pub estops: u32,
    /// Ticks outside eq. (15) in warn mode, and the latest bound broken.
    pub eq15_warnings: u32,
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
            "  supervisor[{}]: RECOVERING (the recovery law holds the trolley and damps the \
             swing; armed once at rest)\n",
            v.seq
        ),
        None => format!("  supervisor[{}]: ARMED\n", v.seq),
        Some(r) => format!("  supervisor[{}]: TRIPPED, {r}\n", v.seq),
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
) -> Result<ResetOutcome, Failure> {
    ask_supervisor(request_pub, sub, baseline, RequestKind::Reset)
}

/// Send the supervisor a reset or a recovery request (`kind`) and wait for its answer.
fn ask_supervisor(
    request_pub: &crane_ipc::Pub<RequestSample>,
    sub: &crane_ipc::Sub<SupervisorSample>,
    baseline: &SupervisorSample,
    kind: RequestKind,
) -> Result<ResetOutcome, Failure> {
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
    Err(Failure::Runtime(format!(
        "the supervisor did not answer the reset within {} s (is the I/O process ticking?)",
        ANSWER_TIMEOUT.as_secs()
    )))
}

fn open(rig: &RigSelect, name: &str) -> Result<(String, Rig), Failure> {
    let prefix = crate::operate::prefix(rig)?;
    let (rig, _) = Rig::open(&prefix, name)?;
    Ok((prefix, rig))
}

/// `cranectl estop`: trip the supervisor at once, then confirm.
pub fn estop(args: &RigSelect) -> Result<(), Failure> {
    let (prefix, rig) = open(args, "cranectl-estop")?;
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
            println!(
                "e-stop: the supervisor on prefix {prefix} is TRIPPED at tick {} ({}); the I/O \
                 process holds its safe state. `cranectl reset` re-arms once the crane is at rest.",
                v.seq,
                reason_text(v.reason, v.value, v.limit)
            );
            return Ok(());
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
    Err(Failure::Runtime(format!(
        "no supervisor on prefix {prefix:?} confirmed the e-stop within {} s; without \
         verdicts the I/O process holds its safe state, but check the rig",
        ANSWER_TIMEOUT.as_secs()
    )))
}

/// How often `reset --wait` asks again while the crane is not at rest yet.
const RETRY_INTERVAL: Duration = Duration::from_millis(100);

/// `cranectl reset`: re-arm the supervisor if the state allows, or (`--recover`) begin
/// a supervised recovery; otherwise say why not. `--wait` waits until armed.
pub fn reset(args: &ResetArgs) -> Result<(), Failure> {
    let (prefix, rig) = open(&args.rig, "cranectl-reset")?;
    let sub = rig.supervisor()?.subscriber(64)?;
    let request_pub = rig.request()?.publisher(&rig)?;
    let Some(mut baseline) = latest(&sub, ANSWER_TIMEOUT)? else {
        return Err(Failure::Runtime(format!(
            "no supervisor verdict on prefix {prefix:?} within {} s: is crane-supervisor \
             running, and the I/O process ticking?",
            ANSWER_TIMEOUT.as_secs()
        )));
    };
    let started = Instant::now();
    let deadline = started + Duration::from_secs(args.timeout);
    let (kind, what) = if args.recover {
        (RequestKind::Recover, "recovery")
    } else {
        (RequestKind::Reset, "reset")
    };
    let accepted = loop {
        match ask_supervisor(&request_pub, &sub, &baseline, kind)? {
            ResetOutcome::Armed(v) => break v,
            ResetOutcome::Refused(v) => {
                let not_at_rest = v.refusal().is_ok_and(Reason::is_not_at_rest);
                let why = reason_text(v.refusal, v.refusal_value, v.refusal_limit);
                if args.wait && !args.recover && not_at_rest && Instant::now() < deadline {
                    baseline = v;
                    std::thread::sleep(RETRY_INTERVAL);
                    continue;
                }
                let hint = if not_at_rest && !args.recover {
                    "; `cranectl reset --recover` brings it to rest under supervision"
                } else {
                    ""
                };
                let waited = if args.wait && not_at_rest && !args.recover {
                    format!(" (still, after waiting {} s)", args.timeout)
                } else {
                    String::new()
                };
                return Err(Failure::Runtime(format!(
                    "{what} refused by the supervisor on prefix {prefix}{waited}: {why}{hint}"
                )));
            }
        }
    };
    if accepted.state() == Ok(SupervisorState::Armed) {
        println!(
            "supervisor on prefix {prefix}: ARMED at tick {}",
            accepted.seq
        );
        return Ok(());
    }
    println!(
        "supervisor on prefix {prefix}: RECOVERING from tick {}: the recovery law holds the \
         trolley and damps the swing within the recovery's force and speed limits, the \
         whole envelope watched; armed by itself once at rest",
        accepted.seq
    );
    if !args.wait {
        return Ok(());
    }
    wait_for_recovery(&prefix, &sub, &accepted, started, deadline)
}

/// `reset --recover --wait`: follow the recovery that `accepted` began until the
/// supervisor arms, trips again, or `deadline` passes.
fn wait_for_recovery(
    prefix: &str,
    sub: &crane_ipc::Sub<SupervisorSample>,
    accepted: &SupervisorSample,
    started: Instant,
    deadline: Instant,
) -> Result<(), Failure> {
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
            Some(v) if v.state() == Ok(SupervisorState::Armed) => {
                println!(
                    "supervisor on prefix {prefix}: ARMED at tick {}, after {} ticks of \
                     recovery ({:.1} s since the request)",
                    v.seq,
                    v.seq - accepted.seq,
                    started.elapsed().as_secs_f64()
                );
                return Ok(());
            }
            Some(v) => {
                return Err(Failure::Runtime(format!(
                    "the recovery on prefix {prefix} ended TRIPPED at tick {}: {}",
                    v.seq,
                    reason_text(v.reason, v.value, v.limit)
                )));
            }
            None => std::thread::sleep(Duration::from_millis(1)),
        }
    }
    Err(Failure::Runtime(format!(
        "the recovery on prefix {prefix} had not ended after {:.0} s (at tick {}: {}); the \
         supervisor is still recovering",
        started.elapsed().as_secs_f64(),
        newest.seq,
        newest.state().map_or("unknown", SupervisorState::name)
    )))
}
