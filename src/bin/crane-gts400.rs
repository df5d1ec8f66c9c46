//! `crane-gts400`: the GTS-400-PV(G)-PCI board as the I/O process (docs/rig.md).
//!
//! A drop-in for `crane-sim`: the same channels, tick and fail-safe rules, with the
//! board behind the I/O loop. Start-up: load the vendor library from `gts400.library`
//! (every symbol resolved, a missing one named), open the board, load its configuration
//! if set, clear the status, zero the encoders if configured, and stay in the safe state
//! (DAC 0, axis off, brake on) until the supervisor arms. On every exit (stop request,
//! SIGINT, SIGTERM, an error, a panic) the DAC goes to 0, the axis off, and the board is
//! closed. Prints one JSON line with its counters and timing on stdout when it stops.

use clap::Parser;
use crane_gts400::Gts;
use crane_node::process::{CommonArgs, bad_input, failed, finish, start};
use crane_node::{GtsDevice, IoOptions, Mode, run_io};
use std::process::ExitCode;
use std::sync::Arc;

/// The GTS-400 board as the I/O process of a crane-rt rig.
#[derive(Debug, Parser)]
#[command(name = "crane-gts400", version)]
struct Args {
    #[command(flatten)]
    common: CommonArgs,
    /// Stop after this many ticks (default: run until SIGINT/SIGTERM or a stop request).
    #[arg(long, value_name = "N")]
    ticks: Option<u64>,
}

const NAME: &str = "crane-gts400";

fn main() -> ExitCode {
    let args = Args::parse();
    let (config, shutdown) = match start(NAME, &args.common) {
        Ok(started) => started,
        Err(code) => return code,
    };
    if !config.faults.is_none() {
        return bad_input(
            NAME,
            "[faults] is set: fault injection is for crane-sim only, never on the board",
        );
    }
    let g = config.gts400.clone();
    let gts = match Gts::load(&g.library) {
        Ok(gts) => Arc::new(gts),
        Err(e) => return failed(NAME, &e.to_string()),
    };
    // A panic aborts the process (the release profile): zero the output first.
    {
        let gts = gts.clone();
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            let _ = gts.set_dac(g.dac, &[0]);
            let _ = gts.axis_off(g.axis);
            previous(info);
        }));
    }
    let mut device = match GtsDevice::start(gts.clone(), &config) {
        Ok(d) => d,
        Err(e) => {
            let _ = gts.close();
            return failed(NAME, &format!("starting the board: {e}"));
        }
    };
    tracing::info!(library = %gts.path().display(), "board open, in the safe state");
    let opts = IoOptions {
        mode: Mode::Realtime,
        ticks: args.ticks,
    };
    let result = run_io(&mut device, &config, opts, &shutdown);
    match gts.close() {
        Ok(()) => tracing::info!("board closed"),
        Err(e) => tracing::error!("closing the board: {e}"),
    }
    finish(NAME, result)
}
