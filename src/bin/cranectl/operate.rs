//! `cranectl move` and `cranectl status`: talking to a running rig, through
//! `crane_rig::operator` and `crane_rig::status`.

use crate::Failure;
use crate::cli::{MoveArgs, RigSelect, StatusArgs};
use crane_ipc::SupervisorState;
use crane_rig::operator;
use crane_rig::status::{Status, Watcher};
use std::io::{IsTerminal, Write};
use std::time::{Duration, Instant};

/// How often `status --watch` redraws.
const REFRESH: Duration = Duration::from_millis(500);
/// Between two snapshots of `status --watch` into a pipe or a file.
const SEPARATOR: &str = "----------------------------------------------------------------";

/// The rig's prefix: `--prefix`, else the configuration's, checked as the
/// configuration checks it.
pub fn prefix(rig: &RigSelect) -> Result<String, Failure> {
    Ok(selected(rig)?.0)
}

/// The rig's prefix and its configuration.
pub fn selected(rig: &RigSelect) -> Result<(String, crane_config::Config), Failure> {
    let config = crate::load(rig.config.as_deref(), &rig.settings)?;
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

/// `cranectl status`, and `status --watch` until Ctrl-C (SIGINT, SIGTERM or SIGHUP:
/// exit code 0).
pub fn status(args: &StatusArgs) -> Result<(), Failure> {
    let watcher = Watcher::open(prefix(&args.rig)?)?;
    if !args.watch {
        let status = watcher.snapshot()?;
        let mut out = std::io::stdout().lock();
        // A closed stdout (`| head`) ends the command, not as an error.
        let _ = out.write_all(text(&status, args.json, false)?.as_bytes());
        return Ok(());
    }
    let shutdown = crane_tick::Shutdown::install().map_err(Failure::runtime)?;
    let terminal = std::io::stdout().is_terminal();
    let mut first = true;
    while !shutdown.requested() {
        let started = Instant::now();
        let status = watcher.snapshot()?;
        if shutdown.requested() {
            break;
        }
        let body = text(&status, args.json, true)?;
        let frame = if terminal {
            redraw(&body)
        } else if first || args.json {
            body
        } else {
            format!("{SEPARATOR}\n{body}")
        };
        first = false;
        let mut out = std::io::stdout().lock();
        if out
            .write_all(frame.as_bytes())
            .and_then(|()| out.flush())
            .is_err()
        {
            // The reader went away (a closed pipe): nothing left to show it to.
            break;
        }
        drop(out);
        while started.elapsed() < REFRESH && !shutdown.requested() {
            std::thread::sleep(Duration::from_millis(20));
        }
    }
    Ok(())
}

/// One snapshot as text, or as JSON (`compact`: one line, for --watch).
fn text(status: &Status, json: bool, compact: bool) -> Result<String, Failure> {
    if !json {
        return Ok(status.to_string());
    }
    let body = if compact {
        serde_json::to_string(status)
    } else {
        serde_json::to_string_pretty(status)
    };
    Ok(format!("{}\n", body.map_err(Failure::runtime)?))
}

/// `body` drawn over the previous one on a terminal: the cursor home, each line cleared
/// to its end, and whatever the previous frame had below cleared.
fn redraw(body: &str) -> String {
    let mut frame = String::from("\x1b[H");
    for line in body.lines() {
        frame.push_str(line);
        frame.push_str("\x1b[K\n");
    }
    frame.push_str("\x1b[J");
    frame
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_redraw_goes_home_clears_each_line_and_what_is_below() {
        assert_eq!(
            redraw("rig on prefix crane\n  supervisor at tick 5: ARMED\n"),
            "\x1b[Hrig on prefix crane\x1b[K\n  supervisor at tick 5: ARMED\x1b[K\n\x1b[J"
        );
    }
}
