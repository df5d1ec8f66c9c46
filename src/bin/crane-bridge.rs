//! `crane-bridge`: the rig live in Foxglove (docs/watching.md).
//!
//! Never in the safety chain: it only subscribes, as SCHED_OTHER, and serves every
//! channel as a topic with a JSON schema over the Foxglove WebSocket protocol. Prints
//! `crane-bridge: serving ws://ADDRESS` once it listens, and one JSON line with what it
//! received (samples and gaps per channel) on stdout when it stops.

use clap::Parser;
use crane_foxglove::bridge::{BridgeOptions, run_bridge};
use crane_node::process::{CommonArgs, failed, start};
use std::io::Write;
use std::net::SocketAddr;
use std::process::ExitCode;

/// The Foxglove live view of a crane-rt rig.
#[derive(Debug, Parser)]
#[command(name = "crane-bridge", version)]
struct Args {
    #[command(flatten)]
    common: CommonArgs,
    /// Address and port of the WebSocket server: loopback only by default; 0.0.0.0:8765
    /// serves every interface (no authentication: only on a lab network you trust);
    /// port 0 takes a free one.
    #[arg(long, value_name = "ADDRESS:PORT", default_value = "127.0.0.1:8765")]
    listen: SocketAddr,
}

const NAME: &str = "crane-bridge";

fn main() -> ExitCode {
    let args = Args::parse();
    let (config, shutdown) = match start(NAME, &args.common) {
        Ok(started) => started,
        Err(code) => return code,
    };
    let opts = BridgeOptions {
        listen: args.listen,
    };
    let serving = |addr: SocketAddr| {
        println!("{NAME}: serving ws://{addr}");
        let _ = std::io::stdout().flush();
    };
    match run_bridge(&config, &opts, &shutdown, serving) {
        Ok(report) => {
            match serde_json::to_string(&report) {
                Ok(line) => println!("{line}"),
                Err(e) => return failed(NAME, &e.to_string()),
            }
            ExitCode::SUCCESS
        }
        Err(e) => failed(NAME, &e.to_string()),
    }
}
