//! `cranectl estop` and `cranectl reset` (docs/safety.md), through `crane_rig::operator`.

use crate::Failure;
use crate::cli::{ResetArgs, RigSelect};
use crane_ipc::SupervisorState;
use crane_rig::operator::{self, ResetRequest, Resetting};
use crane_runs::reason_text;
use std::time::{Duration, Instant};

/// `cranectl estop`: trip the supervisor at once, then confirm.
pub fn estop(args: &RigSelect) -> Result<(), Failure> {
    let prefix = crate::operate::prefix(args)?;
    let v = operator::estop(&prefix)?;
    println!(
        "e-stop: the supervisor on prefix {prefix} is TRIPPED at tick {} ({}); the I/O \
         process holds its safe state. `cranectl reset` re-arms once the crane is at rest.",
        v.seq,
        reason_text(v.reason, v.value, v.limit)
    );
    Ok(())
}

/// `cranectl reset`: re-arm the supervisor if the state allows, or (`--recover`) begin
/// a supervised recovery; otherwise say why not. `--wait` waits until armed.
pub fn reset(args: &ResetArgs) -> Result<(), Failure> {
    let mut session = Resetting::open(crate::operate::prefix(&args.rig)?)?;
    let prefix = session.prefix.clone();
    let started = Instant::now();
    let deadline = started + Duration::from_secs(args.timeout);
    let ask = ResetRequest {
        recover: args.recover,
        wait: args.wait,
        timeout_s: args.timeout,
    };
    let accepted = session.ask(ask, deadline)?;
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
    let armed = session.follow_recovery(&accepted, started, deadline)?;
    println!(
        "supervisor on prefix {prefix}: ARMED at tick {}, after {} ticks of recovery ({:.1} s \
         since the request)",
        armed.seq,
        armed.seq - accepted.seq,
        started.elapsed().as_secs_f64()
    );
    Ok(())
}
