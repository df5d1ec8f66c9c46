//! `crane-sim`: the simulated plant as the I/O process.
//!
//! Owns the 1 ms tick (real time) or advances as soon as the controller has answered
//! (lockstep), publishes `sensor[k]`, applies `command[k]` under the fail-safe rule.
//! Prints one JSON line with its counters and timing on stdout when it stops.

use clap::{Parser, ValueEnum};
use crane_node::hop::{HopRole, run_hop};
use crane_node::process::{CommonArgs, finish, finish_hop, start};
use crane_node::{IoOptions, Mode, SimDevice, SimHardware, run_io};
use crane_simulator::SimulatedCrane;
use std::process::ExitCode;

/// The simulated crane as the I/O process of a crane-rt rig.
#[derive(Debug, Parser)]
#[command(name = "crane-sim", version)]
struct Args {
    #[command(flatten)]
    common: CommonArgs,
    /// real-time: own the 1 ms clock; lockstep: wait for a start request, then advance
    /// as soon as each tick's command is in.
    #[arg(long, value_enum, default_value_t = ModeArg::Realtime)]
    mode: ModeArg,
    /// Stop after this many ticks (default: run until SIGINT/SIGTERM or a stop request).
    #[arg(long, value_name = "N")]
    ticks: Option<u64>,
    /// Not the plant: the pinger of the bare hop that `cranectl bench` measures beside
    /// the rig (`--ticks` samples, no work; crane_node::hop). Use a prefix of its own.
    #[arg(long, requires = "ticks", conflicts_with = "mode")]
    bare_hop: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum ModeArg {
    Realtime,
    Lockstep,
}

const NAME: &str = "crane-sim";

fn main() -> ExitCode {
    let args = Args::parse();
    let (config, shutdown) = match start(NAME, &args.common) {
        Ok(started) => started,
        Err(code) => return code,
    };
    if args.bare_hop {
        let role = HopRole::Ping {
            ticks: args.ticks.unwrap_or(0),
        };
        return finish_hop(NAME, run_hop(&config, role, &shutdown));
    }
    if !config.faults.is_none() {
        tracing::warn!(faults = ?config.faults, "fault injection is on ([faults] in the config)");
    }
    let mut device = SimDevice::with_hardware(
        SimulatedCrane::new(config.plant_model(), config.plant.initial, &config.sensors),
        SimHardware::from_config(&config),
    );
    let opts = IoOptions {
        mode: match args.mode {
            ModeArg::Realtime => Mode::Realtime,
            ModeArg::Lockstep => Mode::Lockstep,
        },
        ticks: args.ticks,
    };
    finish(NAME, run_io(&mut device, &config, opts, &shutdown))
}
