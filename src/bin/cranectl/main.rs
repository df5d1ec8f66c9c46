//! `cranectl`, the operator's command line for crane-rt.
//!
//! Thin: parse the arguments, load and check the configuration, run the command, map
//! the result to an exit code (0 success, 1 the command failed or the rig refused it,
//! 2 bad input: a configuration value, a command-line argument or a file that cannot be
//! read); `cranectl --help` lists them (`cli.rs`, `EXIT_CODES`).

mod cli;
mod compare;
mod doctor;
mod gts;
mod install;
mod limit;
mod monitor;
mod moves;
mod operate;
mod rig;
mod runs;
mod safety;
mod sim;
mod sweep;
mod tune;

use clap::Parser;
use cli::{Cli, Command, ConfigCommand};
use crane_config::{Config, ConfigError};
use std::process::ExitCode;

/// Why a command failed, and so which exit code it gets ([`Failure::exit_code`]). The
/// typed variants keep the error they came from.
#[derive(Debug, thiserror::Error)]
pub enum Failure {
    /// Bad input from the user (exit code 2).
    #[error("{0}")]
    Input(String),
    /// The command could not do its work (exit code 1).
    #[error("{0}")]
    Runtime(String),
    /// A configuration that cannot be read or is invalid: still the user's input
    /// (exit code 2).
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// Scoring a move, or reading a run file (exit code 2 for the user's input).
    #[error(transparent)]
    Runs(#[from] crane_runs::RunsError),
    /// Running the rig, or an operator's request to it (exit code 2 for the user's
    /// input).
    #[error(transparent)]
    Rig(#[from] crane_rig::RigError),
    /// The paper's experiments or the results page (exit code 2 for the user's input).
    #[error(transparent)]
    Experiments(#[from] crane_experiments::ExperimentsError),
    /// An install, an uninstall or the doctor failed: exit code 2 when the user's input
    /// is at fault, 1 otherwise ([`crane_deploy::DeployError::is_input`]).
    #[error(transparent)]
    Deploy(#[from] crane_deploy::DeployError),
}

impl Failure {
    /// A failure of the command's work, from any error (exit code 1).
    pub fn runtime(e: impl std::fmt::Display) -> Failure {
        Failure::Runtime(e.to_string())
    }

    /// 2 for the user's input, 1 for everything else.
    pub fn exit_code(&self) -> u8 {
        match self {
            Failure::Input(_) | Failure::Config(_) => 2,
            Failure::Runs(e) if e.is_input() => 2,
            Failure::Rig(e) if e.is_input() => 2,
            Failure::Experiments(e) if e.is_input() => 2,
            Failure::Deploy(e) if e.is_input() => 2,
            Failure::Runtime(_)
            | Failure::Runs(_)
            | Failure::Rig(_)
            | Failure::Experiments(_)
            | Failure::Deploy(_) => 1,
        }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    crane_node::process::quiet_iceoryx2();
    if !drives_a_rig(&cli.command) {
        die_quietly_on_a_closed_pipe();
    }
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(failure) => {
            eprintln!("error: {failure}");
            ExitCode::from(failure.exit_code())
        }
    }
}

/// Whether the command drives or operates a rig: it must see a closed stdout as an
/// error to handle (stop the rig in order), never die of SIGPIPE.
fn drives_a_rig(command: &Command) -> bool {
    matches!(
        command,
        Command::Run(_)
            | Command::Bench(_)
            | Command::Move(_)
            | Command::Estop(_)
            | Command::Reset(_)
            | Command::Monitor(_)
            | Command::Install(_)
            | Command::Uninstall(_)
    )
}

/// `cranectl report RUN | head`: a reader that closed the pipe ends the output, as for
/// any Unix filter, instead of a panic in `println!`.
fn die_quietly_on_a_closed_pipe() {
    use nix::sys::signal::{SigHandler, Signal, signal};
    // SAFETY: restoring the default disposition installs no handler, so no code runs
    // in signal context; it is done first in main, before any thread is spawned.
    #[allow(unsafe_code)]
    let _ = unsafe { signal(Signal::SIGPIPE, SigHandler::SigDfl) };
}

/// The configuration named by `--config`, else by `CRANE_CONFIG` (the installed rig's
/// `/etc/crane/crane.toml`, docs/operations.md), else the built-in one; with its iceoryx2
/// configuration in use from here on.
fn load(path: Option<&std::path::Path>, settings: &cli::Settings) -> Result<Config, Failure> {
    let config = Config::load_or_default(path)?.with_settings(&settings.set)?;
    if let Some(iceoryx2) = &config.runtime.iceoryx2_config {
        crane_ipc::use_iceoryx2_config(iceoryx2).map_err(|e| Failure::Input(e.to_string()))?;
    }
    Ok(config)
}

fn run(cli: Cli) -> Result<(), Failure> {
    match cli.command {
        Command::Sim(args) => {
            let config = load(args.run.config.as_deref(), &args.run.settings)?;
            sim::run(&config, &args)
        }
        Command::Compare(args) => {
            let config = load(args.run.config.as_deref(), &args.run.settings)?;
            compare::run(&config, &args)
        }
        Command::Limit(args) => {
            let config = load(args.config.as_deref(), &args.settings)?;
            limit::run(&config, &args)
        }
        Command::Sweep(args) => match &args.command {
            Some(cli::SweepCommand::Merge(m)) => sweep::merge(m),
            None => {
                let config = load(args.config.as_deref(), &args.settings)?;
                sweep::run(&config, &args)
            }
        },
        Command::Tune(args) => {
            let config = load(args.config.as_deref(), &args.settings)?;
            tune::run(&config, &args)
        }
        Command::Doctor(args) => doctor::run(&args),
        Command::Install(args) => install::install(&args),
        Command::Uninstall(args) => install::uninstall(&args),
        Command::Run(args) => {
            let config = load(args.rig.run.config.as_deref(), &args.rig.run.settings)?;
            rig::run(&config, &args)
        }
        Command::Bench(args) => {
            let config = load(args.rig.run.config.as_deref(), &args.rig.run.settings)?;
            rig::bench(&config, &args)
        }
        Command::Move(args) => operate::move_to(&args),
        Command::Status(args) => operate::status(&args),
        Command::Monitor(args) => monitor::run(&args),
        Command::Estop(args) => safety::estop(&args),
        Command::Reset(args) => safety::reset(&args),
        Command::Export(args) => runs::export(&args.run, args.csv.as_deref(), args.mcap.as_deref()),
        Command::Report(args) => runs::report(&args.run, args.plot.as_deref(), args.json),
        Command::Gts {
            command: cli::GtsCommand::Probe(args),
        } => gts::probe(&args),
        Command::Replay(args) => runs::replay(
            &args.run,
            args.config.as_deref(),
            &args.settings.set,
            args.json,
        ),
        Command::Config { command } => match command {
            ConfigCommand::Show { config, settings } => {
                let config = load(config.as_deref(), &settings)?;
                print!(
                    "# effective configuration, from {}\n{}",
                    config.source_name,
                    config.to_toml()
                );
                Ok(())
            }
            ConfigCommand::Check {
                config,
                settings,
                file,
            } => {
                if file.is_some() {
                    eprintln!(
                        "warning: `cranectl config check FILE` is deprecated: use `cranectl \
                         config check --config FILE`, as every other command takes it"
                    );
                }
                let config = Config::load_or_default(config.or(file).as_deref())?
                    .with_settings(&settings.set)?;
                config.control.build(&config.source_name)?;
                config
                    .control
                    .build_recovery(&config.source_name, config.supervisor.recovery.max_force_n)?;
                println!("{}: ok", config.source_name);
                Ok(())
            }
        },
    }
}
