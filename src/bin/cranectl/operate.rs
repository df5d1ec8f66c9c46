//! `cranectl move` and `cranectl status`: talking to a running rig, through
//! `crane_rig::operator`.

use crate::Failure;
use crate::cli::{MoveArgs, RigSelect, StatusArgs};
use crane_rig::operator;

/// The rig's prefix: `--prefix`, else the configuration's, checked as the
/// configuration checks it.
pub fn prefix(rig: &RigSelect) -> Result<String, Failure> {
    let config = crate::load(rig.config.as_deref())?;
    let prefix = rig
        .prefix
        .clone()
        .unwrap_or_else(|| config.runtime.service_prefix.clone());
    config.with_service_prefix(&prefix)?;
    Ok(prefix)
}

/// `cranectl move TARGET`.
pub fn move_to(args: &MoveArgs) -> Result<(), Failure> {
    let prefix = prefix(&args.rig)?;
    let seq = operator::move_to(&prefix, args.target)?;
    println!(
        "target {} m taken by the controller on prefix {prefix} at tick {seq}",
        args.target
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
