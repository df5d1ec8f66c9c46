//! `crane-controller`: the configured control law as a process.
//!
//! Wakes on each new sensor sample, publishes `command[seq]`, follows the `setpoint`
//! channel. Prints one JSON line with its counters and timing on stdout when it stops.

use clap::Parser;
use crane_node::hop::{HopRole, run_hop};
use crane_node::process::{CommonArgs, finish, finish_hop, start};
use crane_node::run_controller;
use std::process::ExitCode;

/// The controller process of a crane-rt rig (the law in control.controller).
#[derive(Debug, Parser)]
#[command(name = "crane-controller", version)]
struct Args {
    #[command(flatten)]
    common: CommonArgs,
    /// Not the law: the echo of the bare hop that `cranectl bench` measures beside the
    /// rig (answers each sample at once, stops at the closing one; crane_node::hop).
    #[arg(long)]
    bare_hop: bool,
}

const NAME: &str = "crane-controller";

fn main() -> ExitCode {
    let args = Args::parse();
    let (config, shutdown) = match start(NAME, &args.common) {
        Ok(started) => started,
        Err(code) => return code,
    };
    if args.bare_hop {
        return finish_hop(NAME, run_hop(&config, HopRole::Echo, &shutdown));
    }
    finish(NAME, run_controller(&config, &shutdown))
}
