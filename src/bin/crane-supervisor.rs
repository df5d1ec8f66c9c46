//! `crane-supervisor`: the safety envelope as a process (docs/safety.md).
//!
//! Judges every sensor sample against `[supervisor]`, publishes `supervisor[seq]`
//! (armed or tripped, with the reason, value and limit), latches a trip until an
//! operator's reset that the state allows. Starts tripped. Prints one JSON line with
//! its counters and timing on stdout when it stops.

use clap::Parser;
use crane_node::process::{CommonArgs, bad_input, failed, start};
use crane_node::{NodeError, run_supervisor};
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
    match run_supervisor(&config, &shutdown) {
        Ok(report) => {
            println!("{}", report.to_json_line());
            tracing::info!(judged = report.ticks, lost = report.missed, "stopped");
            ExitCode::SUCCESS
        }
        Err(
            e @ (NodeError::Config(_)
            | NodeError::Realtime(crane_tick::RealtimeError::InvalidConfig { .. })),
        ) => bad_input(NAME, &e.to_string()),
        Err(e) => failed(NAME, &e.to_string()),
    }
}
