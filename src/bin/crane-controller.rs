//! `crane-controller`: the configured control law as a process.
//!
//! Wakes on each new sensor sample, publishes `command[seq]`, follows the `setpoint`
//! channel. Prints one JSON line with its counters and timing on stdout when it stops.

use clap::Parser;
use crane_node::process::{CommonArgs, finish, start};
use crane_node::run_controller;
use std::process::ExitCode;

/// The controller process of a crane-rt rig (the law in control.controller).
#[derive(Debug, Parser)]
#[command(name = "crane-controller", version)]
struct Args {
    #[command(flatten)]
    common: CommonArgs,
}

const NAME: &str = "crane-controller";

fn main() -> ExitCode {
    let args = Args::parse();
    let (config, shutdown) = match start(NAME, &args.common) {
        Ok(started) => started,
        Err(code) => return code,
    };
    finish(NAME, run_controller(&config, &shutdown))
}
