//! `cranectl monitor`: the terminal view of a running rig, through `crane_rig::monitor`.

use crate::Failure;
use crate::cli::MonitorArgs;
use crane_rig::monitor::{self, MonitorSettings};
use std::io::{IsTerminal, Write};
use std::time::Duration;

/// `cranectl monitor`: on this terminal until `q` (or SIGINT, SIGTERM, SIGHUP: exit
/// code 0), or `--capture`: one frame as text after that many seconds.
pub fn run(args: &MonitorArgs) -> Result<(), Failure> {
    let (prefix, config) = crate::operate::selected(&args.rig)?;
    let settings = MonitorSettings::from_config(&config);
    let shutdown = crane_tick::Shutdown::install().map_err(Failure::runtime)?;
    let stop = || shutdown.requested();
    match args.capture {
        Some(seconds) => {
            let frame = monitor::capture(
                prefix,
                settings,
                Duration::from_secs(seconds),
                args.size,
                stop,
            )?;
            // A closed stdout (`| head`) ends the command, not as an error.
            let _ = std::io::stdout().lock().write_all(frame.as_bytes());
            Ok(())
        }
        None if !std::io::stdout().is_terminal() || !std::io::stdin().is_terminal() => {
            Err(Failure::Input(
                "cranectl monitor draws on a terminal and reads its keys: run it on one, or \
                 use --capture SECONDS to print one frame as text"
                    .into(),
            ))
        }
        None => Ok(monitor::interactive(prefix, settings, stop)?),
    }
}
