//! `cranectl run` and `cranectl bench`: the simulated rig (or the board) as separate
//! processes, through `crane_rig`; here the arguments become options and the outcome is
//! printed.

use crate::Failure;
use crate::cli::{BenchArgs, ModeArg, RigArgs, RigStart};
use crate::moves;
use crane_config::Config;
use crane_rig::floor::{self, Floors};
use crane_rig::outcome::{bench_table, header, run_file_lines, timing_table};
use crane_rig::{BenchResult, Mode, RigOptions, RigOutcome};
use crane_runs::summary;
use std::io::{IsTerminal, Write};

/// Write to stdout, ignoring a closed one (the terminal hung up: SIGHUP).
fn emit(text: &str) {
    let mut out = std::io::stdout().lock();
    let _ = out.write_all(text.as_bytes());
    let _ = out.flush();
}

/// Write the run's report to stdout, or to stderr when the trajectory goes to stdout
/// (`--csv -`), so that stdout is the CSV alone.
fn report(text: &str, csv: Option<&std::path::Path>) {
    if csv.is_some_and(crane_runs::trajectory::is_stdout) {
        let mut err = std::io::stderr().lock();
        let _ = err.write_all(text.as_bytes());
    } else {
        emit(text);
    }
}

/// `cranectl run`.
pub fn run(config: &Config, args: &RigArgs) -> Result<(), Failure> {
    let log = Log {
        on: !args.no_log,
        dir: args.log_dir.clone(),
    };
    let (config, outcome) = execute(config, &args.rig, args.rig.mode, log)?;
    let csv = args.rig.csv.as_deref();
    if args.rig.json {
        report(
            &format!(
                "{}\n",
                serde_json::to_string_pretty(&outcome).map_err(Failure::runtime)?
            ),
            csv,
        );
    } else {
        report(
            &format!(
                "{}{}\n{}{}",
                header(&outcome, config.control.period_s),
                summary::scoring_table(&outcome.scoring, &config),
                timing_table(&outcome),
                run_file_lines(&outcome)
                    .map(|l| format!("\n{l}"))
                    .unwrap_or_default()
            ),
            csv,
        );
    }
    outcome.failure().map_or(Ok(()), |e| Err(e.into()))
}

/// `cranectl bench`.
pub fn bench(config: &Config, args: &BenchArgs) -> Result<(), Failure> {
    if args.rig.mode == ModeArg::Lockstep {
        return Err(Failure::Input(
            "--mode lockstep: bench measures the real-time tick; leave --mode out".into(),
        ));
    }
    let log = Log {
        on: args.log,
        dir: args.log_dir.clone(),
    };
    moves::check_duration(args.rig.run.duration)?;
    let floor_s = args.floor_duration.unwrap_or(args.rig.run.duration);
    if !(floor_s.is_finite() && (1.0..=3600.0).contains(&floor_s)) {
        return Err(Failure::Input(format!(
            "--floor-duration {floor_s}: must be 1 to 3600 seconds"
        )));
    }
    let effective_config = effective(config, &args.rig)?;
    let tell = |what: &str| {
        if !args.rig.json && std::io::stderr().is_terminal() {
            eprintln!("bench: {what}");
        }
    };
    let mut floors = Floors {
        cyclictest_before: None,
        cyclictest_after: None,
        bare_hop: None,
    };
    if !args.no_floors {
        tell(&format!("cyclictest, {floor_s} s (before)"));
        floors.cyclictest_before = floor::cyclictest(&effective_config, floor_s)?;
        if floors.cyclictest_before.is_none() {
            tell("cyclictest is not installed (rt-tests): no wake-up floor");
        }
        tell(&format!("the bare hop, {floor_s} s"));
        floors.bare_hop = Some(floor::bare_hop(
            &effective_config,
            args.rig.bin_dir.as_deref(),
            floor_s,
        )?);
        tell(&format!("the rig, {} s", args.rig.run.duration));
    }
    let (_, outcome) = execute(config, &args.rig, ModeArg::Realtime, log)?;
    if !args.no_floors && floors.cyclictest_before.is_some() {
        tell(&format!("cyclictest, {floor_s} s (after)"));
        floors.cyclictest_after = floor::cyclictest(&effective_config, floor_s)?;
    }
    let bench = BenchResult::new(&outcome, (!args.no_floors).then_some(floors));
    if args.rig.json {
        emit(&format!(
            "{}\n",
            serde_json::to_string_pretty(&bench).map_err(Failure::runtime)?
        ));
    } else {
        emit(&format!(
            "{}{}",
            bench_table(&bench, &outcome),
            run_file_lines(&outcome).unwrap_or_default()
        ));
    }
    outcome.failure().map_or(Ok(()), |e| Err(e.into()))
}

/// Whether the logger runs, and where its run file goes.
struct Log {
    on: bool,
    dir: Option<std::path::PathBuf>,
}

/// One run, with the effective configuration (returned with the outcome); the
/// trajectory file named, as it is closed.
fn execute(
    config: &Config,
    args: &RigStart,
    mode: ModeArg,
    log: Log,
) -> Result<(Config, RigOutcome), Failure> {
    moves::check_duration(args.run.duration)?;
    let config = effective(config, args)?;
    let options = RigOptions {
        duration_s: args.run.duration,
        mode: match mode {
            ModeArg::Realtime => Mode::Realtime,
            ModeArg::Lockstep => Mode::Lockstep,
        },
        bin_dir: args.bin_dir.clone(),
        csv: args.csv.clone(),
        no_arm: args.no_arm,
        arm: args.arm,
        no_log: !log.on,
        log_dir: log.dir,
        // The line is for a person watching: never in JSON output or a captured stderr.
        progress: !args.json && std::io::stderr().is_terminal(),
    };
    let outcome = crane_rig::execute(&config, &options)?;
    if let Some((path, rows)) = &outcome.trajectory
        && !args.json
        && !crane_runs::trajectory::is_stdout(path)
    {
        emit(&format!("trajectory: {} ({rows} rows)\n", path.display()));
    }
    Ok((config, outcome))
}

/// The configuration with the command-line layers and the prefix applied.
fn effective(config: &Config, args: &RigStart) -> Result<Config, Failure> {
    let mut layers = moves::overrides(args.controller, args.run.target, None);
    if let Some(prefix) = &args.prefix {
        layers.push(("--prefix", crane_config::prefix_layer(prefix)));
    }
    Ok(config.with_layers(layers)?)
}
