//! `cranectl move` and `cranectl status`: talking to a running rig, through
//! `crane_rig::operator`.

use crate::Failure;
use crate::cli::{MoveArgs, RigSelect, StatusArgs};
use crane_ipc::SupervisorState;
use crane_rig::operator;

/// The rig's prefix: `--prefix`, else the configuration's, checked as the
/// configuration checks it.
pub fn prefix(rig: &RigSelect) -> Result<String, Failure> {
    Ok(selected(rig)?.0)
}

/// The rig's prefix and its configuration.
fn selected(rig: &RigSelect) -> Result<(String, crane_config::Config), Failure> {
    let config = crate::load(rig.config.as_deref())?;
    let prefix = rig
        .prefix
        .clone()
        .unwrap_or_else(|| config.runtime.service_prefix.clone());
    config.with_service_prefix(&prefix)?;
    Ok((prefix, config))
}

/// `cranectl move TARGET`: within the rail of the configuration, only while the
/// supervisor permits force.
pub fn move_to(args: &MoveArgs) -> Result<(), Failure> {
    let (prefix, config) = selected(&args.rig)?;
    let limits = &config.supervisor.limits;
    let rail = operator::Rail {
        min_m: limits.rail_min_m,
        max_m: limits.rail_max_m,
    };
    let taken = operator::move_to(&prefix, args.target, rail)?;
    let waits = if taken.state == Some(SupervisorState::Recovering) {
        " (the supervisor is recovering: the move begins once it is armed)"
    } else {
        ""
    };
    println!(
        "target {} m taken by the controller on prefix {prefix} at tick {}{waits}",
        args.target, taken.tick
    );
    Ok(())
}

/// `cranectl status`.
pub fn status(args: &StatusArgs) -> Result<(), Failure> {
    let status = operator::status(prefix(&args.rig)?)?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&status).map_err(Failure::runtime)?
        );
    } else {
        print!("{status}");
    }
    Ok(())
}
