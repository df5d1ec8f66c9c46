//! `crane-logger`: every channel of a rig into one run file (docs/run-file.md).
//!
//! Never in the safety chain: it only subscribes, as SCHED_OTHER. Writes
//! `<logger.dir>/<UTC time>-<run id>.cranerun`, prints one JSON line with what it wrote
//! (records and gaps per channel) on stdout when it stops.

use clap::Parser;
use crane_node::process::{CommonArgs, failed, start};
use crane_node::{LoggerOptions, run_logger};
use std::path::PathBuf;
use std::process::ExitCode;

/// The logger of a crane-rt rig: every channel into one run file.
#[derive(Debug, Parser)]
#[command(name = "crane-logger", version)]
struct Args {
    #[command(flatten)]
    common: CommonArgs,
    /// Directory of the run files (default: logger.dir in the config).
    #[arg(long, value_name = "DIR")]
    dir: Option<PathBuf>,
    /// The run id in the file's name and header (default: from the time and the pid).
    #[arg(long, value_name = "ID", value_parser = run_id)]
    run_id: Option<String>,
}

/// 1 to 32 characters of `A-Z a-z 0-9 _ -`: a run id becomes part of a file name.
fn run_id(s: &str) -> Result<String, String> {
    let ok = (1..=32).contains(&s.len())
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
    if ok {
        Ok(s.to_string())
    } else {
        Err(format!(
            "{s:?} is not allowed: 1 to 32 characters of A-Z a-z 0-9 _ -"
        ))
    }
}

const NAME: &str = "crane-logger";

fn main() -> ExitCode {
    let args = Args::parse();
    let (config, shutdown) = match start(NAME, &args.common) {
        Ok(started) => started,
        Err(code) => return code,
    };
    let opts = LoggerOptions {
        dir: args.dir.unwrap_or_else(|| config.logger.dir.clone()),
        run_id: args.run_id,
    };
    match run_logger(&config, &opts, &shutdown) {
        Ok(report) => {
            println!("{}", report.to_json_line());
            ExitCode::SUCCESS
        }
        Err(e) => failed(NAME, &e.to_string()),
    }
}
