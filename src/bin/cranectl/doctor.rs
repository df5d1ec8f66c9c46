//! `cranectl doctor`: the real-time preflight a rig operator runs first. The checks are
//! `crane_deploy::doctor`'s; here the configuration is loaded, the report printed (one
//! line per check, or one JSON object with `--json`), and a failed check is exit 1.

use crate::Failure;
use crate::cli::DoctorArgs;
use crane_deploy::doctor::{self, DoctorOptions};

/// Run every check, print the report, fail (exit 1) if any check failed.
pub fn run(args: &DoctorArgs) -> Result<(), Failure> {
    let config = crate::load(args.config.as_deref(), &args.settings)?;
    // iceoryx2 logs to stderr; the report says what matters.
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);
    let report = doctor::run(&config.runtime, &DoctorOptions { clean: args.clean });
    if args.json {
        println!("{}", report.to_json());
    } else {
        print!("{report}");
    }
    Ok(report.outcome()?)
}
