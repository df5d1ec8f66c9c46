//! `crane-supervisor`: the safety envelope as a process (docs/safety.md).
//!
//! Judges every sensor sample against `[supervisor]`, publishes `supervisor[seq]`
//! (armed or tripped, with the reason, value and limit), latches a trip until an
//! operator's reset that the state allows. Starts tripped. Prints one JSON line with
//! its counters and timing on stdout when it stops.

use clap::Parser;
use crane_node::process::{CommonArgs, finish, start};
use crane_node::run_supervisor;
use std::process::ExitCode;

/// The supervisor of a crane-rt rig: the envelope of `[supervisor]`, latched until reset.
#[derive(Debug, Parser)]
#[command(name = "crane-supervisor", version)]
struct Args {
    #[command(flatten)]
    common: CommonArgs,
}

const NAME: &str = "crane-supervisor";

fn main() -> ExitCode {
    let args = Args::parse();
    let (config, shutdown) = match start(NAME, &args.common) {
        Ok(started) => started,
        Err(code) => return code,
    };
    finish(NAME, run_supervisor(&config, &shutdown))
}
